/**
 * The Session section of the collaboration panel: start or join a shared session, the invite
 * links, your name, present, undo and redo, the connection and clock lines, the participants with
 * their colours and follow buttons; and what it and the panel share (the user's name and colour,
 * the peers with a valid presence, a colour swatch).
 */
import type { CollabHost } from './panel.ts';
import { el, safeStorage, section } from '../dom/dom.ts';
import type { Session, SessionStatus } from './session.ts';
import { inviteFragment, newInvite, viewerInvite } from '../../shared/scene/invite.ts';
import { bindStudy } from '../../shared/scene/studyBinding.ts';
import type { ClockSync } from '../../shared/scene/clock.ts';
import { readPresence, type Presence } from '../../shared/scene/presence.ts';

export const NAME_KEY = 'atrium.userName';

export type User = { name: string; color: string };
export type Peer = { id: number; p: Presence };

/** The other participants with a valid presence, by client id. */
export function peersOf(s: Session, me: number): Peer[] {
  const out: Peer[] = [];
  s.awareness.getStates().forEach((st, id) => {
    if (id === me) return;
    const p = readPresence(st);
    if (p) out.push({ id, p });
  });
  return out.sort((a, b) => a.id - b.id);
}

/** The connection line: a notice, solo, offline, unreachable, or online with its transports. */
export function connectionText(st: SessionStatus, notice: string): string {
  return notice
    ? notice
    : !st.invite
      ? 'Solo (start a shared session to invite colleagues)'
      : !st.online
        ? 'Offline: edits are kept and merge when you are back online'
        : !st.signalingConnected && !st.relayConnected
          ? `Not connected: ${signalHost(st.invite.signal)} cannot be reached. Edits are kept here and merge once it can`
          : `Online · ${st.directPeers} direct peer${st.directPeers === 1 ? '' : 's'}${st.relayConnected ? ' · relay connected' : ''}${st.largeSession ? ' · large session: viewers through the relay' : ''}${st.signalingConnected || st.transport === 'relay' || (st.largeSession && st.role === 'viewer') ? '' : ' · signaling unreachable'}`;
}

export function clockText(c: ClockSync): string {
  return c.status === 'reference'
    ? 'Clock: session reference'
    : c.status === 'synced'
      ? `Clock: synced, offset ${c.offsetMs.toFixed(1)} ms (±${((c.rttMs ?? 0) / 2).toFixed(1)} ms)`
      : c.status === 'syncing'
        ? 'Clock: syncing…'
        : 'Clock: local';
}

/** Remote values quarantined (`q`) and frames refused (`f`), or nothing. */
export function rejectedText(q: number, f: number): string {
  return [
    q ? `${q} remote value${q === 1 ? '' : 's'} rejected` : '',
    f ? `${f} frame${f === 1 ? '' : 's'} refused (not sealed for this room, or not signed)` : '',
  ]
    .filter(Boolean)
    .join(' · ');
}

/**
 * The Session section: name, start, the editor and viewer links, the role badge, online/offline,
 * present, undo and redo, the connection and clock lines, the participants with their follow
 * buttons and the following banner. `render` shows the session's status.
 */
export function createSessionSection(
  h: CollabHost,
  user: User,
  a: {
    following(): number | null;
    follow(id: number | null): void;
    publishCamera(): void;
    notice(message: string): void;
  },
) {
  const s = h.session;
  const nameInput = el('input', { type: 'text', maxlength: '80', value: user.name });
  nameInput.addEventListener('change', () => {
    const v = nameInput.value.trim().slice(0, 80);
    if (!v) return void (nameInput.value = user.name);
    user.name = v;
    safeStorage()?.setItem(NAME_KEY, v);
    s.awareness.setLocalStateField('user', { ...user });
  });
  const start = el('button', { type: 'button' }, 'Start shared session');
  start.addEventListener('click', () => {
    start.disabled = true;
    void newInvite(h.signal, h.study, h.relays)
      .then(async (invite) => {
        history.replaceState(null, '', `#${inviteFragment(invite)}`);
        await s.join(invite);
        bindStudy(s.doc, h.study, s.origin);
      })
      .catch((e: Error) => {
        start.disabled = false;
        a.notice(`Could not start a session: ${e.message}`);
      });
  });
  const link = el('input', { type: 'text', readonly: '', value: '', id: 'session-editor-link' });
  const copy = el('button', { type: 'button' }, 'Copy editor link');
  copy.addEventListener('click', () => {
    link.select();
    void navigator.clipboard?.writeText(link.value).catch(() => undefined);
  });
  const viewLink = el('input', {
    type: 'text',
    readonly: '',
    value: '',
    id: 'session-viewer-link',
  });
  const copyView = el('button', { type: 'button' }, 'Copy viewer link');
  copyView.addEventListener('click', () => {
    viewLink.select();
    void navigator.clipboard?.writeText(viewLink.value).catch(() => undefined);
  });
  const badge = el('output', { id: 'session-role', class: 'badge', hidden: '' }, '');
  const online = el('button', { type: 'button', 'aria-pressed': 'false' }, 'Work offline');
  online.addEventListener('click', () => s.setOnline(!s.status().online));
  const present = el('button', { type: 'button', 'aria-pressed': 'false' }, 'Present');
  present.addEventListener('click', () => {
    const on = present.getAttribute('aria-pressed') !== 'true';
    present.setAttribute('aria-pressed', String(on));
    present.textContent = on ? 'Stop presenting' : 'Present';
    s.awareness.setLocalStateField('presenting', on);
    if (on) a.publishCamera();
  });
  const undo = el('button', { type: 'button' }, 'Undo');
  const redo = el('button', { type: 'button' }, 'Redo');
  undo.addEventListener('click', () => s.undo.undo());
  redo.addEventListener('click', () => s.undo.redo());
  const connection = el('output', { id: 'session-connection', 'aria-live': 'polite' }, 'Solo');
  const clockOut = el('output', { id: 'session-clock' }, '');
  const rejected = el('output', { id: 'session-rejected' }, '');
  const people = el('ul', { id: 'participants', 'aria-label': 'Participants' });
  const followBanner = el('p', { id: 'following', role: 'status', hidden: '' });
  const stopFollow = el('button', { type: 'button' }, 'Stop following');
  stopFollow.addEventListener('click', () => a.follow(null));
  const followRow = el('div', { hidden: '' }, followBanner, stopFollow);

  const linkLabel = el('label', {}, 'Editor link (can change the plan)', link);
  const viewLabel = el('label', {}, 'Viewer link (sees, cannot change)', viewLink);
  const root = section(
    'Session',
    badge,
    el('label', {}, 'Your name', nameInput),
    start,
    linkLabel,
    copy,
    viewLabel,
    copyView,
    online,
    present,
    undo,
    redo,
    connection,
    clockOut,
    rejected,
    people,
    followRow,
  );

  return {
    root,
    render(st: SessionStatus, notice: string, peers: () => Peer[]) {
      connection.textContent = connectionText(st, notice);
      const base = location.href.split('#')[0];
      const editor = st.role === 'editor';
      link.value = st.invite && editor ? `${base}#${inviteFragment(st.invite)}` : '';
      viewLink.value = st.invite ? `${base}#${inviteFragment(viewerInvite(st.invite))}` : '';
      start.hidden = !!st.invite;
      // Sharing controls appear once there is a session to share; a viewer can pass on only a
      // viewer link.
      for (const e of [viewLabel, copyView, online, present]) e.hidden = !st.invite;
      for (const e of [linkLabel, copy]) e.hidden = !st.invite || !editor;
      badge.hidden = !st.role;
      badge.textContent = st.role === 'viewer' ? 'Viewer · read-only' : st.role ? 'Editor' : '';
      badge.dataset.role = st.role ?? '';
      undo.hidden = redo.hidden = st.role === 'viewer';
      online.textContent = st.online ? 'Work offline' : 'Go online';
      online.setAttribute('aria-pressed', String(!st.online));
      clockOut.textContent = clockText(s.clock);
      rejected.textContent = rejectedText(h.quarantined(), st.rejectedUpdates);
      const following = a.following();
      people.replaceChildren(
        el('li', {}, swatch(user.color), el('bdi', {}, user.name), ' (you)'),
        ...peers().map(({ id, p }) => {
          const b = el(
            'button',
            { type: 'button' },
            following === id ? 'Following' : `Follow ${p.user.name}`,
          );
          b.addEventListener('click', () => a.follow(a.following() === id ? null : id));
          return el(
            'li',
            {},
            swatch(p.user.color),
            el('bdi', {}, p.user.name), // isolated: a name's script cannot reorder the row
            p.editor ? '' : ' (viewer)',
            p.presenting ? ' (presenting)' : '',
            b,
          );
        }),
      );
    },
    /** The banner of whom this window follows (`p`, when its presence is known). */
    showFollowing(id: number | null, p: Presence | null) {
      followRow.hidden = id === null;
      followBanner.hidden = id === null;
      followBanner.textContent = p ? `Following ${p.user.name}: move the view to stop` : '';
    },
  };
}

/**
 * The overlay's marks (other users' pointers, comment pins), kept by key: each layout places the
 * marks it shows, and the marks it did not are removed.
 */

export function swatch(color: string): HTMLElement {
  const e = el('span', { class: 'swatch', 'aria-hidden': 'true' });
  e.style.background = color;
  return e;
}

/** The signaling server as people read it: host and port, never a path or key. */
function signalHost(url: string): string {
  try {
    return `the signaling server ${new URL(url).host}`;
  } catch {
    return 'the signaling server';
  }
}
