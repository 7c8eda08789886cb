/**
 * The page's collaboration session, made before the study opens (a study fetched from the peers
 * travels over it), with the transport options of the page's query, and the page's invite.
 */
import { parseInvite, type Invite } from '../../shared/scene/invite.ts';
import { createSession, type Session, type Transport } from '../collab/session.ts';

/** The window's session (joined once an invite is, before or after the study opens). */
export function newSession(params: URLSearchParams, wallNow: () => number): Session {
  const transport = (['direct', 'relay'].find((t) => t === params.get('transport')) ??
    'auto') as Transport;
  /** Tests and the sync bench: a deliberately wrong local clock, to show the session clock works. */
  const clockSkewMs = Number(params.get('clockSkewMs') ?? 0) || 0;
  return createSession({
    transport,
    iceServers: params.getAll('ice').map((urls) => ({ urls })), // none by default: host candidates
    // 'relay': TURN only (a site that allows no direct media); with no TURN server given, WebRTC
    // cannot connect and the auto transport falls back to the relay, as behind a firewall.
    iceTransportPolicy: params.get('iceTransportPolicy') === 'relay' ? 'relay' : undefined,
    relayAfterMs: Number(params.get('relayAfterMs')) || undefined,
    // Past this many peers a viewer joins through the relay only (tests lower it).
    maxDirectPeers: Number(params.get('maxDirectPeers')) || undefined,
    largeCheckMs: Number(params.get('largeCheckMs')) || undefined,
    localNow: () => wallNow() + clockSkewMs,
  });
}

/** The invite in the fragment, or null (a broken one is reported when it is joined). */
export function pageInvite(): Invite | null {
  try {
    return parseInvite(location.hash);
  } catch {
    return null;
  }
}
