/**
 * Document frames signed for the relay (relay level 3): an editor's codec seals a document update
 * with the relay's signature beside the frame's own (app/shared/trust/frames.ts sealForRelay),
 * and the relay's check (signaling/writerChecks.ts), by the write public key the relay room's
 * name carries, takes exactly those — not a frame a read-key holder signed with a key of its own,
 * not a frame changed after signing, not one in another relay room. What it passes on opens for
 * the members as the frame `seal` makes. Everything but a document update goes as `seal` gives it.
 */
import { describe, expect, it } from 'vitest';
import * as Y from 'yjs';
import * as encoding from 'lib0/encoding';
import * as syncProtocol from 'y-protocols/sync';
import { inviteKeys, newInvite, viewerInvite } from '../../app/shared/scene/invite.ts';
import { createFrameCodec, FRAME_VERSION, SIGNATURE_BYTES } from '../../app/shared/trust/frames.ts';
import { MAX_UPDATE_BYTES } from '../../app/shared/schema/limits.ts';
import { createWriterChecks } from '../../signaling/writerChecks.ts';

const update = (waist: number) => {
  const d = new Y.Doc();
  d.getMap('occluder').set('waistMm', waist);
  const e = encoding.createEncoder();
  encoding.writeVarUint(e, 0);
  syncProtocol.writeUpdate(e, Y.encodeStateAsUpdate(d));
  return encoding.toUint8Array(e);
};
const syncRequest = () => {
  const e = encoding.createEncoder();
  encoding.writeVarUint(e, 0);
  syncProtocol.writeSyncStep1(e, new Y.Doc());
  return encoding.toUint8Array(e);
};

describe('document frames signed for the relay', () => {
  it('the relay takes the writer’s, and what it passes on opens for the members', async () => {
    const invite = await newInvite('ws://127.0.0.1:4444');
    const keys = await inviteKeys(invite);
    const editor = createFrameCodec(keys);
    const viewer = createFrameCodec(await inviteKeys(viewerInvite(invite)));
    const checks = createWriterChecks(MAX_UPDATE_BYTES + 200);
    expect(checks.namesWriter(keys.relayRoom)).toBe(true);
    expect(checks.namesWriter(keys.relayRoom.slice(0, 22))).toBe(false);

    // One update for both seals: each Y.Doc's random client id varies its encoded length.
    const u = update(21);
    const sent = (await editor.sealForRelay(u))!;
    expect([sent[0], sent[1]]).toEqual([0, 6]);
    const passed = checks.update(keys.relayRoom, sent);
    expect(passed.ok).toBe(true);
    if (!passed.ok) return;
    const opened = await viewer.open(passed.frame);
    expect(opened.ok && opened.signed).toBe(true);
    // The frame inside is the shape `seal` gives (version, kind, …, trailer).
    expect([passed.frame[0], passed.frame[1]]).toEqual([FRAME_VERSION, 2]);
    expect(passed.frame.length).toBe((await editor.seal(u))!.length);

    // A viewer seals no update either way; anything but an update goes as `seal` gives it.
    expect(await viewer.sealForRelay(update(22))).toBeNull();
    const request = (await viewer.sealForRelay(syncRequest()))!;
    expect(request[0]).toBe(FRAME_VERSION);
  });

  it('refuses a read-key holder’s key, a changed frame, another room’s and a short one', async () => {
    const invite = await newInvite('ws://127.0.0.1:4444');
    const keys = await inviteKeys(invite);
    const editor = createFrameCodec(keys);
    const other = await inviteKeys(await newInvite('ws://127.0.0.1:4444'));
    const reader = await inviteKeys(viewerInvite(invite));
    const forger = createFrameCodec({ ...reader, sign: other.sign, canWrite: true });
    const checks = createWriterChecks(MAX_UPDATE_BYTES + 200);
    const why = (r: ReturnType<typeof checks.update>) => (r.ok ? 'passed' : r.why);

    expect(why(checks.update(keys.relayRoom, (await forger.sealForRelay(update(38)))!))).toBe(
      'document frame not signed by the session’s writer',
    );
    const changed = (await editor.sealForRelay(update(38)))!;
    changed[2 + 64 + 20] = changed[2 + 64 + 20]! ^ 1; // a ciphertext byte
    expect(why(checks.update(keys.relayRoom, changed))).toBe(
      'document frame not signed by the session’s writer',
    );
    // Another session's relay room (its writer's key) does not take this writer's frame.
    const elsewhere = createFrameCodec(other);
    expect(why(checks.update(other.relayRoom, (await editor.sealForRelay(update(38)))!))).toBe(
      'document frame not signed by the session’s writer',
    );
    expect(why(checks.update(other.relayRoom, (await elsewhere.sealForRelay(update(38)))!))).toBe(
      'passed',
    );
    expect(why(checks.update(keys.relayRoom, Uint8Array.of(0, 6, 1, 2, 3)))).toBe(
      'not a sealed document frame',
    );
    // The trailer is the members' signature, not the relay's: changed, the relay passes the frame
    // on, and the members refuse it.
    const trailer = (await editor.sealForRelay(update(38)))!;
    const at = trailer.length - SIGNATURE_BYTES + 3;
    trailer[at] = trailer[at]! ^ 1;
    const passed = checks.update(keys.relayRoom, trailer);
    expect(passed.ok).toBe(true);
    if (passed.ok)
      expect(await editor.open(passed.frame)).toEqual({
        ok: false,
        error: 'document update with a wrong signature',
      });
  });
});
