/**
 * Open from PACS's credentials (issue 32): none, a bearer token, or a user and password, handed
 * over for the server before each call (`commit`). In the browser build they are kept in this
 * tab's sessionStorage and filled in again for the same server. In the desktop app they go to
 * main once — "Keep in the OS keychain" or "This session only" — and the fields are cleared:
 * the page never holds them again; it shows what main keeps for each server (the servers list,
 * never a secret) and a Forget button. Where the keychain cannot encrypt, main's refusal says
 * "keep them for this session only": the choice switches to that, and the next call keeps them.
 */
import type { PacsServerEntry } from '../../shared/pacsContract.ts';
import type { PacsAccess } from '../import/pacsAccess.ts';
import type { Credentials } from '../import/pacsClient.ts';
import { el } from '../dom/dom.ts';

export const textField = (label: string, attrs: Record<string, string> = {}) => {
  const input = el('input', { type: 'text', ...attrs });
  return { input, root: el('label', {}, label, input) };
};

const describe = (e: PacsServerEntry) =>
  `${e.kind === 'token' ? 'a bearer token' : 'a user and password'}, ${e.kept === 'keychain' ? 'in the OS keychain' : 'for this session only'}`;

export function createCredentialsForm(access: PacsAccess, url: HTMLInputElement) {
  const kind = el('select', { 'aria-label': 'Credentials' });
  for (const [v, t] of [
    ['none', 'none'],
    ['token', 'bearer token'],
    ['basic', 'user and password'],
  ])
    kind.add(new Option(t, v));
  const token = textField('Token', { type: 'password', autocomplete: 'off' });
  const user = textField('User', { autocomplete: 'username' });
  const password = textField('Password', { type: 'password', autocomplete: 'current-password' });
  const showKind = () => {
    token.root.hidden = kind.value !== 'token';
    user.root.hidden = password.root.hidden = kind.value !== 'basic';
  };
  kind.addEventListener('change', showKind);
  const given = (): Credentials | null =>
    kind.value === 'token' && token.input.value
      ? { token: token.input.value }
      : kind.value === 'basic' && user.input.value
        ? { user: user.input.value, password: password.input.value }
        : null;
  /** What is disabled while a retrieve runs. */
  const fields: (HTMLInputElement | HTMLSelectElement | HTMLButtonElement)[] = [
    kind,
    token.input,
    user.input,
    password.input,
  ];
  const roots: HTMLElement[] = [
    el('label', {}, 'Credentials', kind),
    token.root,
    user.root,
    password.root,
  ];
  const home = access.credentials;

  if (home.where === 'tab') {
    /** The kept credentials of the server typed, into the form. */
    const fill = () => {
      const c = home.kept(url.value);
      kind.value = !c ? 'none' : 'token' in c ? 'token' : 'basic';
      token.input.value = c && 'token' in c ? c.token : '';
      user.input.value = c && 'user' in c ? c.user : '';
      password.input.value = c && 'password' in c ? c.password : '';
      showKind();
    };
    fill();
    return {
      roots,
      fields,
      serverChanged: fill,
      commit: (server: string) => access.useCredentials(server, given(), 'session'),
    };
  }

  const keep = el('select', { 'aria-label': 'Keep credentials' });
  keep.add(new Option('Keep in the OS keychain', 'keychain'));
  keep.add(new Option('This session only', 'session'));
  const stored = el('p', { class: 'pacs-stored' });
  const forget = el('button', { type: 'button' }, 'Forget credentials');
  const list = el('ul', { 'aria-label': 'Servers with stored credentials' });
  roots.push(el('label', {}, 'Keep', keep), stored, forget, list);
  fields.push(keep, forget);

  const keyOf = () => {
    const u = access.serverUrl(url.value);
    return 'url' in u ? u.url : null;
  };
  /** What main keeps: the list, and the line for the server typed. */
  const refresh = async () => {
    let all: PacsServerEntry[] = [];
    try {
      all = await home.servers();
    } catch (e) {
      stored.textContent = `The stored credentials cannot be listed: ${(e as Error).message}`;
      return;
    }
    const mine = all.find((e) => e.server === keyOf());
    stored.textContent = mine
      ? `Stored for this server: ${describe(mine)}. New ones replace them.`
      : 'No credentials stored for this server.';
    forget.hidden = !mine;
    list.replaceChildren(
      ...all.map((e) => {
        const pick = el('button', { type: 'button' }, e.server);
        pick.addEventListener('click', () => {
          url.value = e.server;
          url.dispatchEvent(new Event('change'));
        });
        return el('li', {}, pick, ` — ${describe(e)}`);
      }),
    );
  };
  forget.addEventListener('click', () => {
    const k = keyOf();
    if (!k) return;
    home.forget(k).then(
      () => void refresh(),
      (e: unknown) => void (stored.textContent = (e as Error).message),
    );
  });
  showKind();
  void refresh();
  return {
    roots,
    fields,
    serverChanged: () => void refresh(),
    /** New credentials, where the fields hold some, to main; then the fields are cleared. */
    async commit(server: string) {
      const c = given();
      if (!c) return;
      try {
        await access.useCredentials(server, c, keep.value === 'session' ? 'session' : 'keychain');
      } catch (e) {
        const m = (e as Error).message;
        if (!/keep them for this session only/.test(m)) throw e;
        keep.value = 'session';
        throw new Error(`${m}: “This session only” is chosen now — try again`);
      }
      token.input.value = user.input.value = password.input.value = '';
      kind.value = 'none';
      showKind();
      await refresh();
    },
  };
}
