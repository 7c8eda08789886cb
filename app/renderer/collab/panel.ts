/**
 * The session and comments panels and the presence overlay: start or join a shared session
 * (an editor link and a viewer link, keys in the fragment), the role badge, online/offline, the clock's sync state and
 * estimated skew, participants with their colours, "present" and "follow", other users' 3D
 * pointers, comment threads anchored on the anatomy (click one to restore its phase and view).
 */
import type { Comment } from '../../shared/scene/sceneDoc.ts';
import { el, safeStorage, section } from '../dom/dom.ts';
import type { Session, SessionStatus } from './session.ts';
import { createCommentsSection } from './commentsSection.ts';
import { inviteFragment, newInvite, viewerInvite } from '../../shared/scene/invite.ts';
import { bindStudy } from '../../shared/scene/studyBinding.ts';
import type { StudyIdentity } from '../../shared/study/identity.ts';
import type { ClockSync } from '../../shared/scene/clock.ts';
import { PALETTE, readPresence, type Presence } from '../../shared/scene/presence.ts';
import type { CameraPose } from '../../shared/scene/sceneDoc.ts';
import type { V3 } from '../../shared/math/vec3.ts';

export interface CollabHost {
  session: Session;
  /** Default signaling server for a new session. */
  signal: string;
  /** Further relays a new session's invite names (members fail over to them). */
  relays: string[];
  viewport: HTMLElement;
  camera(): CameraPose;
  setCamera(pose: CameraPose): void;
  /** World point → viewport CSS pixels, or null when behind the camera. */
  project(p: V3): [number, number] | null;
  phase(): number;
  /** Show a comment's phase: pause there (a document write: everyone sees it). */
  showPhase(phase: number): void;
  /** The point last clicked on the anatomy, the anchor of a new comment. */
  anchor(): V3 | null;
  /** Values of the document this window refused to apply. */
  quarantined(): number;
  /** The study open here: a new session names it, and its document is bound to it. */
  study: StudyIdentity;
}

export interface CollabPanel {
  root: HTMLElement;
  comments: HTMLElement;
  /** Who this window follows (a client id), or null. */
  readonly following: number | null;
  follow(id: number | null): void;
  /** Re-place the overlay (pointers, pins) after the camera moved. */
  layout(): void;
  /** The user moved the camera: following ends. */
  cameraMovedByUser(): void;
  /** Publish this window's camera (throttled by the caller). */
  publishCamera(): void;
  /** Publish this window's pointer on the anatomy. */
  publishPointer(p: V3 | null): void;
  /** Show a problem with the session (a broken invite link). */
  notice(message: string): void;
  /** The comments this window shows, each as its author last signed it (the report's). */
  shownComments(): Record<string, Comment>;
  /** The comments as shown, how each one's authorship checked, forged changes refused. */
  commentTrust(): {
    shown: Record<string, { author: string; text: string }>;
    authorship: Record<string, string>;
    refusedChanges: number;
  };
}

const NAME_KEY = 'atrium.userName';

type User = { name: string; color: string };
type Peer = { id: number; p: Presence };

/** The other participants with a valid presence, by client id. */
function peersOf(s: Session, me: number): Peer[] {
  const out: Peer[] = [];
  s.awareness.getStates().forEach((st, id) => {
    if (id === me) return;
    const p = readPresence(st);
    if (p) out.push({ id, p });
  });
  return out.sort((a, b) => a.id - b.id);
}

/** The connection line: a notice, solo, offline, unreachable, or online with its transports. */
function connectionText(st: SessionStatus, notice: string): string {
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

function clockText(c: ClockSync): string {
  return c.status === 'reference'
    ? 'Clock: session reference'
    : c.status === 'synced'
      ? `Clock: synced, offset ${c.offsetMs.toFixed(1)} ms (±${((c.rttMs ?? 0) / 2).toFixed(1)} ms)`
      : c.status === 'syncing'
        ? 'Clock: syncing…'
        : 'Clock: local';
}

/** Remote values quarantined (`q`) and frames refused (`f`), or nothing. */
function rejectedText(q: number, f: number): string {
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
function createSessionSection(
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
function createMarks(viewport: HTMLElement) {
  const overlay = el('div', { class: 'overlay', 'aria-hidden': 'true' });
  viewport.append(overlay);
  const marks = new Map<string, HTMLElement>();
  function mark(key: string, label: string, color: string, cls: string): HTMLElement {
    let m = marks.get(key);
    if (!m) {
      m = el('div', { class: cls }, el('span', {}, label));
      overlay.append(m);
      marks.set(key, m);
    }
    m.style.setProperty('--c', color);
    m.querySelector('span')!.textContent = label;
    return m;
  }
  return {
    /** One layout: `place` each mark shown, then `done`. */
    layout() {
      const seen = new Set<string>();
      return {
        place(key: string, label: string, color: string, cls: string, xy: [number, number]) {
          const m = mark(key, label, color, cls);
          m.style.transform = `translate(${xy[0]}px, ${xy[1]}px)`;
          seen.add(key);
        },
        done() {
          for (const [k, m] of marks)
            if (!seen.has(k)) {
              m.remove();
              marks.delete(k);
            }
        },
      };
    },
  };
}

export function createCollabPanel(h: CollabHost): CollabPanel {
  const s = h.session;
  const me = s.doc.clientID;
  const stored = safeStorage()?.getItem(NAME_KEY);
  const user: User = {
    name: stored && stored.length <= 80 ? stored : `Reviewer ${me % 1000}`,
    color: PALETTE[me % PALETTE.length]!,
  };
  s.awareness.setLocalStateField('user', user);
  s.awareness.setLocalStateField('presenting', false);
  s.awareness.setLocalStateField('pointer', null);
  s.awareness.setLocalStateField('drag', null);
  let following: number | null = null;

  // ---- session section ----
  const sessionUi = createSessionSection(h, user, {
    following: () => following,
    follow,
    publishCamera,
    notice(message) {
      noticeText = message;
      renderPeople();
    },
  });

  // ---- comments section (its own module) ----
  const commentsUi = createCommentsSection({
    session: s,
    author: () => user.name,
    host: h,
    onOpen(c) {
      h.showPhase(c.phase);
      if (c.camera) {
        follow(null);
        h.setCamera(c.camera);
      }
    },
    onChange: () => layout(),
  });
  h.viewport.append(commentsUi.notice);

  // ---- overlay: pointers and comment pins ----
  const marks = createMarks(h.viewport);
  const peers = () => peersOf(s, me);

  function layout() {
    const frame = marks.layout();
    for (const { id, p } of peers()) {
      if (!p.pointer) continue;
      const key = `ptr:${id}`;
      const xy = h.project(p.pointer.p);
      if (!xy) continue;
      const label = `${p.user.name} · phase ${Math.floor(p.pointer.phase) + 1}`;
      frame.place(key, label, p.user.color, 'pointer', xy);
    }
    // The pins of the threads as listed, numbered alike; a resolved thread's pin is put away.
    for (const { id, c, number: n, resolved } of commentsUi.threads()) {
      if (!c.anchor || resolved) continue;
      const xy = h.project(c.anchor);
      if (!xy) continue;
      frame.place(`pin:${id}`, String(n), '#ffd54f', 'pin', xy);
    }
    frame.done();
  }

  let noticeText = '';
  function renderPeople() {
    sessionUi.render(s.status(), noticeText, peers);
    if (following !== null && !s.awareness.getStates().has(following)) follow(null);
    commentsUi.showAnchor(h.anchor());
  }

  function follow(id: number | null) {
    following = id;
    const p = id === null ? null : readPresence(s.awareness.getStates().get(id));
    sessionUi.showFollowing(id, p);
    if (p?.camera) h.setCamera(p.camera);
    renderPeople();
  }
  function publishCamera() {
    s.awareness.setLocalStateField('camera', h.camera());
  }

  // Presence changes arrive in bursts (clock pings, pointers, cameras): redraw once a frame, so
  // the handlers that run before a provider sends stay short (the clock's accuracy needs that).
  let queued = false;
  const redraw = () => {
    if (queued) return;
    queued = true;
    requestAnimationFrame(() => {
      queued = false;
      renderPeople();
      layout();
    });
  };
  // Two clinicians never share a colour: of two present with one, the later client id moves
  // to the first free one (every window decides alike from the same presence).
  const recolour = () => {
    const taken = new Set<string>();
    for (const [id, st] of s.awareness.getStates())
      if (id < me) {
        const p = readPresence(st);
        if (p) taken.add(p.user.color);
      }
    if (!taken.has(user.color)) return;
    const free = PALETTE.find((c) => !taken.has(c));
    if (!free) return;
    user.color = free;
    s.awareness.setLocalStateField('user', { ...user });
  };
  s.awareness.on('change', ({ updated, added }: Record<string, number[]>) => {
    recolour();
    if (following !== null && [...updated!, ...added!].includes(following)) {
      const p = readPresence(s.awareness.getStates().get(following));
      if (p?.camera) h.setCamera(p.camera);
    }
    redraw();
  });
  s.on(redraw);
  renderPeople();
  publishCamera();

  return {
    root: sessionUi.root,
    comments: commentsUi.root,
    get following() {
      return following;
    },
    follow,
    layout,
    cameraMovedByUser() {
      if (following !== null) follow(null);
    },
    publishCamera,
    shownComments: () => commentsUi.comments,
    commentTrust: () => ({
      shown: Object.fromEntries(
        Object.entries(commentsUi.comments).map(([id, c]) => [
          id,
          { author: c.author, text: c.text },
        ]),
      ),
      authorship: commentsUi.authorship,
      refusedChanges: commentsUi.refusedChanges,
    }),
    notice(message) {
      noticeText = message;
      renderPeople();
    },
    publishPointer(p) {
      s.awareness.setLocalStateField('pointer', p ? { p, phase: h.phase() } : null);
      redraw();
    },
  };
}

function swatch(color: string): HTMLElement {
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
