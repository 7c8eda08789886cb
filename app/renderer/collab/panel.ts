/**
 * The session and comments panels and the presence overlay: start or join a shared session
 * (an editor link and a viewer link, keys in the fragment), the role badge, online/offline, the clock's sync state and
 * estimated skew, participants with their colours, "present" and "follow", other users' 3D
 * pointers, comment threads anchored on the anatomy (click one to restore its phase and view).
 */
import type { Comment } from '../../shared/scene/sceneDoc.ts';
import { el, safeStorage } from '../dom/dom.ts';
import type { Session } from './session.ts';
import { createCommentsSection } from './commentsSection.ts';
import type { StudyIdentity } from '../../shared/study/identity.ts';
import { PALETTE, readPresence } from '../../shared/scene/presence.ts';
import type { CameraPose } from '../../shared/scene/sceneDoc.ts';
import type { V3 } from '../../shared/math/vec3.ts';
import { createSessionSection, NAME_KEY, peersOf, type User } from './sessionSection.ts';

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
