/**
 * Collaboration between separate Chromium processes through the real signaling server process
 * (its y-webrtc signaling and its y-websocket relay) on loopback: edits made through the UI on one
 * peer appear on the others, a late joiner gets the full state, a peer that works offline merges
 * when it is back, the heart plays in phase (one peer's clock is deliberately 250 ms wrong),
 * follow-the-presenter and comments work, a relay-only peer takes part, and a hostile peer's
 * invalid values are rejected without harming anyone.
 */
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import WebSocket from 'ws';
import * as Y from 'yjs';
import { WebsocketProvider } from 'y-websocket';
import { appUrl } from '../support/e2e.ts';
import {
  launchChromium,
  waitForApp,
  waitForResident,
  watchConsole,
  type PageLog,
  collabOf,
  untilCollab,
} from '../support/browser.ts';
import {
  inviteFragment,
  inviteKeys,
  newInvite,
  viewerInvite,
  type Invite,
} from '../../app/shared/scene/invite.ts';
import { openSealedRelay } from '../../app/renderer/collab/relayProvider.ts';
import { createFrameCodec } from '../../app/shared/trust/frames.ts';
import type { SocketClass } from '../../app/shared/trust/sealedSocket.ts';
import { Awareness } from 'y-protocols/awareness';
import { startSignalingProcess, type SignalingProcess } from '../support/signaling.ts';

let signaling: SignalingProcess;
let signalUrl = '';
let invite: Invite;
const browsers: Browser[] = [];
const logs: PageLog[] = [];

const collab = collabOf;
const until = untilCollab;

async function peer(query = '', name?: string, link: Invite = invite): Promise<Page> {
  const b = await launchChromium(); // a separate browser process per peer
  browsers.push(b);
  // A small view: three SwiftShader renderers share two cores.
  const page = await b.newPage({ viewport: { width: 760, height: 520 } });
  logs.push(watchConsole(page));
  await page.goto(`${appUrl('demo', query)}#${inviteFragment(link)}`);
  expect((await waitForApp(page)).ready).toBe(true);
  if (name) {
    await page.getByLabel('Your name').fill(name);
    await page.getByLabel('Your name').press('Enter');
  }
  return page;
}

let a: Page, b: Page;

beforeAll(async () => {
  signaling = await startSignalingProcess();
  signalUrl = signaling.url;
  invite = await newInvite(signalUrl);
  [a, b] = await Promise.all([peer('', 'Dr Able'), peer('&clockSkewMs=250', 'Dr Baker')]);
  await until(b, 'c.status.directPeers >= 1 && c.participants.length === 2');
  // Two clinicians never share a colour (of two with one, the later client id moves).
  await until(
    a,
    'new Set(c.participants.map((p) => p.presence && p.presence.user.color)).size === 2',
  );
});
afterAll(async () => {
  await Promise.all(browsers.map((x) => x.close()));
  signaling?.stop();
});

describe('collaboration across browser processes', () => {
  it('an invite holds an opaque room id, a ≥128-bit read key and the write key, and nothing else', () => {
    expect(invite.room).toMatch(/^[A-Za-z0-9_-]{22}$/);
    expect(invite.secret.length * 6).toBeGreaterThanOrEqual(256);
    expect(Object.keys(invite).sort()).toEqual([
      'pub',
      'room',
      'secret',
      'signal',
      'study',
      'write',
    ]);
    expect(inviteFragment(viewerInvite(invite))).not.toContain('write=');
  });

  it('edits made through the UI appear on the other peer, in its controls and its renderer', async () => {
    await a.getByLabel('Show occluder').check();
    await a.getByLabel('MR lookup table').selectOption('greyscale');
    await until(b, "c.scene.occluder.visible && c.scene.channels.mr.lut === 'greyscale'");
    expect(await b.getByLabel('Show occluder').isChecked()).toBe(true);
    expect(await b.getByLabel('MR lookup table').inputValue()).toBe('greyscale');
    const defines = await b.evaluate(
      () => (window as unknown as ProbeWindow).__atrium.compiledDefines,
    );
    expect(defines).toContain('USE_OCCLUDER');
    // And back the other way.
    await b.getByLabel('Show LV myocardium').uncheck();
    await until(a, 'c.scene.channels.myo.visible === false');
    expect(await a.getByLabel('Show LV myocardium').isChecked()).toBe(false);
  });

  it('a device placed in the defect follows the septum to the same place on every peer', async () => {
    const planned = (p: Page) =>
      p.waitForFunction(
        () => (window as unknown as ProbeWindow).__atrium.plan().largest !== null,
        null,
        {
          timeout: 120_000,
        },
      );
    const shown = (p: Page) =>
      p.evaluate(() => (window as unknown as ProbeWindow).__atrium.device().shown.position);
    const dist = (x: number[], y: number[]) => Math.hypot(...x.map((v, i) => v - y[i]!));
    await a.locator('#plan').scrollIntoViewIfNeeded(); // the plan is measured once it is shown
    await planned(a);
    await a.getByRole('button', { name: 'Place the device in the defect' }).click();
    // The document holds the offset from the septum's frame, not a place in space…
    await until(
      b,
      "c.scene.occluder.frame === 'septum' && c.scene.occluder.position.every((v) => v === 0)",
    );
    await planned(b); // …which B's own measurement of the same study turns into the same place.
    const places: number[][] = [];
    for (const k of [0, 7]) {
      await a.evaluate(
        (k) => (window as unknown as ProbeWindow).__atrium.configure({ position: k }),
        k,
      );
      await until(b, `c.scene.playback.phaseAtAnchor === ${k} && !c.scene.playback.playing`);
      await a.waitForFunction((k) => (window as unknown as ProbeWindow).__atrium.mr.k0 === k, k);
      await b.waitForFunction((k) => (window as unknown as ProbeWindow).__atrium.mr.k0 === k, k);
      const pa = await shown(a);
      await expect
        .poll(async () => dist(await shown(b), pa), { timeout: 30_000 })
        .toBeLessThan(0.01);
      places.push(pa);
    }
    expect(dist(places[0]!, places[1]!)).toBeGreaterThan(4); // it moved with the septum
  });

  it('plays in phase: the session clock corrects a 250 ms clock error', async () => {
    // Measured once both have finished loading (a main thread busy uploading delays pings).
    await Promise.all([waitForResident(a), waitForResident(b)]);
    // One of the two is the session's reference, the other follows it.
    const synced = "c.clock.status === 'synced' && c.clock.rttMs < 10";
    await Promise.race([until(a, synced, 60_000), until(b, synced, 60_000)]);
    const [ia, ib] = [await collab(a), await collab(b)];
    const follower = ia.clock.status === 'synced' ? ia : ib;
    expect([ia.clock.status, ib.clock.status].sort()).toEqual(['reference', 'synced']);
    expect(ia.clock.reference).toBe(ib.clock.reference);
    // b's clock runs 250 ms ahead: the follower's offset says so, either way round.
    expect(Math.abs(Math.abs(follower.clock.offsetMs) - 250)).toBeLessThan(5);
    await a.getByRole('button', { name: 'Play', exact: true }).click();
    await until(b, 'c.scene.playback.playing');
    expect(await b.getByRole('button', { name: 'Pause' }).isVisible()).toBe(true);
    // Session time minus wall time on each peer (same machine: one wall clock) is the skew.
    const clocks = (p: Page) =>
      p.evaluate(() => (window as unknown as ProbeWindow).__atrium.clocks());
    const skews: number[] = [];
    for (let i = 0; i < 5; i++) {
      const [ca, cb] = [await clocks(a), await clocks(b)];
      skews.push(ca.session - ca.wall - (cb.session - cb.wall));
    }
    skews.sort((x, y) => x - y);
    expect(Math.abs(skews[2]!)).toBeLessThan(3);
    await b.getByRole('button', { name: 'Pause' }).click();
    await until(a, '!c.scene.playback.playing');
  });

  it('comments carry author, phase, anchor and view; a click restores them for the reader', async () => {
    await a.getByLabel('Show occluder').uncheck(); // click the anatomy, not the device
    await a.getByLabel('Phase', { exact: true }).fill('2');
    await a.getByRole('button', { name: 'Reset view' }).click();
    const box = (await a.locator('#viewport canvas').boundingBox())!;
    await a.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
    await until(a, 'c.lastPick !== null');
    const { camera: view, lastPick } = await collab(a);
    await a.getByLabel('Comment', { exact: true }).fill('Retro-aortic rim looks deficient here');
    await a.getByRole('button', { name: 'Add comment' }).click();
    await until(b, 'Object.values(c.scene.comments).length === 1');
    const [id, c] = Object.entries((await collab(b)).scene.comments)[0]!;
    expect(c).toMatchObject({
      author: 'Dr Able',
      text: 'Retro-aortic rim looks deficient here',
      phase: 2,
      anchor: lastPick,
      parent: null,
    });
    // Its pin is drawn on the anatomy for the other reader, who is told it arrived; the writer
    // is not told of their own.
    await b.locator('.overlay .pin').first().waitFor({ state: 'attached' });
    await b.locator('#comment-notice').waitFor();
    expect(await b.locator('#comment-notice').innerText()).toMatch(
      /^New comment from Dr Able \(phase 3\): “Retro-aortic rim looks deficient here”/,
    );
    expect(await a.locator('#comment-notice').isVisible()).toBe(false);
    // A reply in the thread, from the other peer.
    await b.locator('#comment-list').getByRole('button', { name: 'Reply' }).click();
    await b.getByLabel('Comment', { exact: true }).fill('Agreed, consider a larger disc');
    await b.getByRole('button', { name: 'Add comment' }).click();
    await until(a, `Object.values(c.scene.comments).some((x) => x.parent === '${id}')`);
    // The reader moves the phase and the view away, then opens the comment: both come back.
    await b.getByLabel('Phase', { exact: true }).fill('9');
    await until(a, 'c.scene.playback.phaseAtAnchor === 9');
    const bb = (await b.locator('#viewport canvas').boundingBox())!;
    await b.mouse.move(bb.x + 100, bb.y + 100);
    await b.mouse.down();
    await b.mouse.move(bb.x + 220, bb.y + 160, { steps: 5 });
    await b.mouse.up();
    await b.locator(`[data-comment="${id}"]`).click();
    await until(a, 'c.scene.playback.phaseAtAnchor === 2');
    const cam = (await collab(b)).camera;
    cam.position.forEach((v, i) => expect(v).toBeCloseTo(view.position[i]!, 3));
    cam.target.forEach((v, i) => expect(v).toBeCloseTo(view.target[i]!, 3));
    await a.getByLabel('Show occluder').check();
  });

  it('its author edits and deletes a comment, anyone resolves a thread; every peer agrees', async () => {
    await a.getByLabel('Comment', { exact: true }).fill('Inferior rim: check');
    await a.getByRole('button', { name: 'Add comment' }).click();
    const find = `Object.entries(c.scene.comments).find(([, x]) => x.text.startsWith('Inferior rim'))`;
    await until(b, `!!${find}`);
    const id = (await b.evaluate(
      new Function(`const c = window.__atrium.collab(); return ${find}[0];`) as () => string,
    ))!;
    const row = (p: Page) => p.locator(`#comment-list li:has(> [data-comment="${id}"])`);
    await row(b).waitFor();
    // Only its author is offered Edit and Delete.
    await row(a)
      .getByRole('button', { name: /^Edit comment/ })
      .waitFor();
    expect(
      await row(b)
        .getByRole('button', { name: /^Edit comment/ })
        .count(),
    ).toBe(0);
    await row(a)
      .getByRole('button', { name: /^Edit comment/ })
      .click();
    await a.getByLabel('Comment', { exact: true }).fill('Inferior rim 4 mm: deficient');
    await a.getByRole('button', { name: 'Save edit' }).click();
    await until(
      b,
      `c.scene.comments['${id}']?.text === 'Inferior rim 4 mm: deficient' && c.scene.comments['${id}'].edited !== null`,
    );
    await row(b).getByText('(edited)').waitFor(); // verified: the author signed the edit
    // The other reader resolves the thread; the author sees it resolved, its pin put away.
    expect((await collab(a)).scene.comments[id]!.anchor).not.toBeNull();
    const pinned = await a.locator('.overlay .pin').count();
    await row(b)
      .getByRole('button', { name: /^Resolve thread/ })
      .click();
    await until(
      a,
      `Object.values(c.scene.comments).some((x) => x.parent === '${id}' && x.status === 'resolved')`,
    );
    await row(a)
      .getByRole('button', { name: /^Reopen thread/ })
      .waitFor();
    expect(await row(a).getAttribute('class')).toMatch(/thread-resolved/);
    await a.waitForFunction(
      (n) => document.querySelectorAll('.overlay .pin').length === n,
      pinned - 1,
    );
    // Its author deletes it: a signed tombstone, which the other peer does not put back; the
    // thread stays as a placeholder for its reply.
    await row(a)
      .getByRole('button', { name: /^Delete comment/ })
      .click();
    await until(b, `c.scene.comments['${id}']?.status === 'deleted'`);
    await b.getByText('(deleted by its author)').waitFor();
    await until(a, `c.scene.comments['${id}']?.status === 'deleted'`);
    expect((await collab(a)).scene.comments[id]!.text).toBe('(deleted)');
  });

  it('follow the presenter: the follower sees the presenter’s view until it moves its own', async () => {
    await a.getByRole('button', { name: 'Present' }).click();
    await until(b, 'c.participants.some((p) => p.presence.presenting)');
    await b.getByRole('button', { name: 'Follow Dr Able' }).click();
    await b.getByText('Following Dr Able').waitFor();
    const view = { position: [250, 120, -80], target: [5, 0, 10], up: [0, 0, 1] };
    await a.evaluate((v) => (window as unknown as ProbeWindow).__atrium.setCamera(v), view);
    await until(
      b,
      'Math.abs(c.camera.position[0] - 250) < 1e-6 && Math.abs(c.camera.target[2] - 10) < 1e-6',
    );
    // A manual camera move (a drag in the view) ends following, visibly.
    const box = (await b.locator('#viewport canvas').boundingBox())!;
    await b.mouse.move(box.x + 200, box.y + 200);
    await b.mouse.down();
    await b.mouse.move(box.x + 260, box.y + 230, { steps: 5 });
    await b.mouse.up();
    await until(b, 'c.following === null');
    expect(await b.locator('#following').isHidden()).toBe(true);
    await a.getByRole('button', { name: 'Stop presenting' }).click();
  });

  it('a late joiner behind a firewall gets the full state through the sealed relay and takes part', async () => {
    // TURN-only with no TURN server: WebRTC cannot connect, as behind a UDP-blocking firewall.
    // Both sides see the attempt fail and fall back to the relay (auto).
    const c = await peer('&iceTransportPolicy=relay&relayAfterMs=1000', 'Dr Cole');
    await until(
      c,
      "c.scene.occluder.visible && c.scene.channels.mr.lut === 'greyscale' && Object.keys(c.scene.comments).length === 4",
    );
    const info = await collab(c);
    expect(info.status.directPeers).toBe(0);
    expect(info.status.relayConnected).toBe(true);
    expect(info.status.relayFallback).toBe(true);
    await until(a, 'c.status.relayFallback && c.status.relayConnected');
    await c.getByLabel('Waist diameter (mm)').fill('24');
    await until(a, 'c.scene.occluder.waistMm === 24');
    await until(b, 'c.scene.occluder.waistMm === 24');
    await until(a, 'c.participants.length === 3');
  });

  it('offline review merges when the peer is back: all converge, nothing lost', async () => {
    await b.getByRole('button', { name: 'Work offline' }).click();
    await until(b, '!c.status.online && c.participants.length === 1');
    // Both sides edit while apart.
    await b.getByLabel('Comment', { exact: true }).fill('Written offline on the train');
    await b.getByRole('button', { name: 'Add comment' }).click();
    await b.getByLabel('Show Left atrium + aorta').uncheck();
    await a.getByLabel('Comment', { exact: true }).fill('Written online meanwhile');
    await a.getByRole('button', { name: 'Add comment' }).click();
    await a.getByLabel('Heart rate (bpm)').fill('84');
    await a.getByLabel('Heart rate (bpm)').press('Tab'); // commits on change
    await b.getByRole('button', { name: 'Go online' }).click();
    for (const p of [
      a,
      b,
      ...(await Promise.all(browsers.slice(2).map((x) => x.contexts()[0]!.pages()[0]!))),
    ])
      await until(
        p,
        'Object.keys(c.scene.comments).length === 6 && c.scene.playback.bpm === 84 && c.scene.channels.laa.visible === false',
      );
    const states = await Promise.all(
      [a, b].map(async (p) => JSON.stringify((await collab(p)).scene)),
    );
    expect(states[1]).toBe(states[0]);
  });

  it('a second key under a colleague’s name is shown as not that colleague, on every peer', async () => {
    await a.getByLabel('Comment', { exact: true }).fill('Dr Able’s own note');
    await a.getByRole('button', { name: 'Add comment' }).click();
    await until(b, 'Object.values(c.scene.comments).some((x) => x.text === "Dr Able’s own note")');
    // Baker (an editor, with his own key) takes Able's name and comments.
    await b.getByLabel('Your name').fill('Dr Able');
    await b.getByLabel('Your name').press('Enter');
    await b.getByLabel('Comment', { exact: true }).fill('Signed as Dr Able, by another key');
    await b.getByRole('button', { name: 'Add comment' }).click();
    const marks = (p: Page) =>
      p.evaluate(() =>
        [...document.querySelectorAll('#comment-list li')].map((li) => ({
          text: li.querySelector('p.comment-text')?.textContent ?? '',
          mark: li.querySelector('.authorship')?.textContent ?? '',
        })),
      );
    for (const p of [a, b]) {
      await p.waitForFunction(() =>
        [...document.querySelectorAll('.authorship.name-clash')].some((m) =>
          m.closest('li')?.textContent?.includes('Signed as Dr Able, by another key'),
        ),
      );
      const shown = await marks(p);
      const impostor = shown.find((x) => x.text === 'Signed as Dr Able, by another key')!;
      const own = shown.find((x) => x.text === 'Dr Able’s own note')!;
      expect(impostor.mark).toMatch(/✓ verified · key .+ · not the Dr Able of key .+/);
      expect(own.mark).toMatch(/✓ verified · key /);
      expect(own.mark).not.toContain('not the');
      // The key it names is the one Able's own comment shows.
      expect(impostor.mark).toContain(/key (.+)$/.exec(own.mark)![1]!);
    }
    await b.getByLabel('Your name').fill('Dr Baker');
    await b.getByLabel('Your name').press('Enter');
  });

  it('with only the room id an attacker reads nothing and writes nothing', async () => {
    // The room id is y-webrtc's signaling topic: an attacker who learned it joins the relay
    // under it (as the old relay accepted) and listens in the signaling topic.
    const doc = new Y.Doc();
    const evil = new WebsocketProvider(`${signalUrl}/relay`, invite.room, doc, {
      WebSocketPolyfill: WebSocket as unknown as typeof globalThis.WebSocket,
      disableBc: true,
    });
    const heard: string[] = [];
    const sig = new WebSocket(signalUrl);
    sig.on('message', (d: Buffer) => heard.push(d.toString()));
    await new Promise((ok) => sig.once('open', ok));
    sig.send(JSON.stringify({ type: 'subscribe', topics: [invite.room] }));
    await new Promise<void>((ok) => evil.once('status', () => ok()));
    doc.transact(() => {
      doc.getMap('occluder').set('waistMm', 38);
      const c = new Y.Map<unknown>();
      c.set('author', 'Dr Forger');
      c.set('text', 'forged');
      doc.getMap('comments').set('forged', c);
    });
    await a.getByLabel('Comment', { exact: true }).fill('Secret finding: aortic rim 1 mm');
    await a.getByRole('button', { name: 'Add comment' }).click();
    await until(
      b,
      "Object.values(c.scene.comments).some((x) => x.text.startsWith('Secret finding'))",
    );
    const info = await collab(b);
    expect(info.scene.occluder.waistMm).not.toBe(38);
    expect(Object.keys(info.scene.comments)).not.toContain('forged');
    // Nothing it heard, on the relay or in signaling, holds the session's content.
    expect(doc.getMap('comments').size).toBe(1); // only its own forgery
    expect(heard.join('\n')).not.toMatch(/Secret finding|Dr Able|Dr Baker/);
    evil.destroy();
    sig.close();
  });

  it('a viewer link sees everything, shares presence, and can change nothing', async () => {
    // The room is past this viewer's direct-peer cap (3 peers present, cap 2): a large session,
    // so it joins through the relay only, with no WebRTC connection to anyone.
    const v = await peer('&maxDirectPeers=2', 'Dr Viewer', viewerInvite(invite));
    await until(v, 'c.status.largeSession && c.status.relayConnected');
    expect((await collab(v)).status.directPeers).toBe(0);
    await until(v, "c.status.role === 'viewer' && Object.keys(c.scene.comments).length >= 3");
    await v.locator('#session-role').filter({ hasText: 'Viewer' }).waitFor();
    expect(await v.getByLabel('Show occluder').isDisabled()).toBe(true);
    expect(await v.getByRole('button', { name: 'Add comment' }).isDisabled()).toBe(true);
    expect(await v.getByRole('button', { name: 'Copy editor link' }).isHidden()).toBe(true);
    // Its presence reaches the editors.
    await until(a, "c.participants.some((p) => p.presence.user.name === 'Dr Viewer')");
    // A write forced past the disabled controls is refused at its own document.
    const before = (await collab(a)).scene.playback;
    await v.evaluate(() =>
      (window as unknown as ProbeWindow).__atrium.configure({ position: 7, shading: false }),
    );
    await until(v, 'c.status.refusedLocalWrites >= 1');
    expect((await collab(v)).scene.playback).toEqual(before);
    // Editors' changes still reach it.
    await a.getByLabel('Waist diameter (mm)').fill('18');
    await until(v, 'c.scene.occluder.waistMm === 18');
    expect((await collab(v)).status.directPeers).toBe(0); // all of it through the relay
    expect((await collab(a)).scene.playback).toEqual(before);
    expect((await collab(a)).scene.render.shading).toBe(true);
    await v.context().browser()!.close();
  });

  it('following another room’s invite opens that room’s own document: nothing leaks across', async () => {
    const other = await newInvite(signalUrl);
    const x = await peer('', 'Dr Xavier', other);
    await x.getByLabel('Comment', { exact: true }).fill('Only for room two');
    await x.getByRole('button', { name: 'Add comment' }).click();
    await until(x, 'Object.keys(c.scene.comments).length === 1');
    // Follow the first room's invite in the same window.
    // The page reloads into the other room.
    await Promise.all([
      x.waitForEvent('load'),
      x.evaluate((h) => void (location.hash = h), inviteFragment(invite)),
    ]);
    await waitForApp(x);
    await until(x, `c.status.invite && c.status.invite.room === ${JSON.stringify(invite.room)}`);
    await until(x, 'Object.keys(c.scene.comments).length >= 3');
    const inRoomOne = await collab(x);
    expect(Object.values(inRoomOne.scene.comments).map((c) => c.text)).not.toContain(
      'Only for room two',
    );
    expect(Object.values((await collab(a)).scene.comments).map((c) => c.text)).not.toContain(
      'Only for room two',
    );
    // And room two's own document is still there, alone, when its invite is followed back.
    await Promise.all([
      x.waitForEvent('load'),
      x.evaluate((h) => void (location.hash = h), inviteFragment(other)),
    ]);
    await waitForApp(x);
    await until(x, `c.status.invite && c.status.invite.room === ${JSON.stringify(other.room)}`);
    await until(x, 'Object.keys(c.scene.comments).length === 1');
    await x.context().browser()!.close();
  });

  it('a review alone, then a room’s invite followed in the same window: the room gets none of it', async () => {
    const b2 = await launchChromium();
    browsers.push(b2);
    const x = await b2.newPage({ viewport: { width: 760, height: 520 } });
    logs.push(watchConsole(x));
    await x.goto(appUrl('demo'));
    expect((await waitForApp(x)).ready).toBe(true);
    await x.getByLabel('Comment', { exact: true }).fill('Solo note, not for the room');
    await x.getByRole('button', { name: 'Add comment' }).click();
    await until(x, 'Object.keys(c.scene.comments).length === 1 && !c.status.invite');
    await Promise.all([
      x.waitForEvent('load'),
      x.evaluate((h) => void (location.hash = h), inviteFragment(invite)),
    ]);
    await waitForApp(x);
    await until(x, `c.status.invite && c.status.invite.room === ${JSON.stringify(invite.room)}`);
    // Synced with the room (its comments arrived), and the solo note is in neither window.
    const roomComments = Object.keys((await collab(a)).scene.comments).length;
    await until(x, `Object.keys(c.scene.comments).length === ${roomComments}`);
    for (const p of [x, a])
      expect(Object.values((await collab(p)).scene.comments).map((c) => c.text)).not.toContain(
        'Solo note, not for the room',
      );
    await b2.close();
  });

  it('an insider editor on the relay: invalid values are quarantined, nobody crashes', async () => {
    // The editor link's holder is trusted to write, not to write sense: values still checked.
    const keys = await inviteKeys(invite);
    const doc = new Y.Doc();
    const awareness = new Awareness(doc);
    const evil = openSealedRelay({
      url: `${signalUrl}/relay`,
      keys,
      codec: createFrameCodec(keys),
      doc,
      awareness,
      reject: () => undefined,
      members: () => undefined,
      WebSocket: WebSocket as unknown as SocketClass,
    });
    await until(a, 'c.status.relayConnected');
    if (!evil.synced) await new Promise<void>((ok) => evil.once('sync', () => ok()));
    doc.transact(() => {
      doc.getMap('playback').set('bpm', Number.NaN);
      doc.getMap('occluder').set('pose', [1e300, 0, 0, 0, 0, 0, 1]);
      doc.getMap('channels').set('mr.lut', 'no such table');
      doc.getMap('channels').set('us.points', '[{"x":1e9}]');
      doc.getMap('clip').set('planes', 'x'.repeat(5000));
      const c = new Y.Map<unknown>();
      c.set('author', 'x');
      c.set('text', 'y'.repeat(50_000));
      doc.getMap('comments').set('evil', c);
    });
    awareness.setLocalState({
      user: { name: 'z'.repeat(10_000), color: 'red' },
      camera: { position: [Number.NaN, 0, 0] },
      clock: { status: 'reference', joined: -1e300 },
    });
    await until(a, 'c.quarantined >= 5');
    const info = await collab(a);
    // Each rejected value keeps the last valid one.
    expect(info.scene.playback.bpm).toBe(84);
    expect(info.scene.channels.mr!.lut).toBe('greyscale');
    expect(Object.keys(info.scene.comments)).not.toContain('evil');
    await a
      .locator('#session-rejected')
      .filter({ hasText: /rejected/ })
      .waitFor(); // drawn next frame
    const nonFinite = await a.evaluate(() =>
      (window as unknown as ProbeWindow).__atrium.nonFinite(),
    );
    expect(nonFinite).toMatchObject({ nan: 0, inf: 0 });

    // Forged authorship: the insider rewrites a colleague's signed comment, removes another
    // and writes one under a colleague's name. Neither change is shown, both are put back in
    // the document, and the impostor's comment shows as unverified.
    const trust = (await collab(a)).commentTrust;
    const signedIds = Object.keys(trust.authorship).filter(
      (id) => trust.authorship[id] === 'verified',
    );
    expect(signedIds.length).toBeGreaterThanOrEqual(2);
    const [edited, removed] = signedIds as [string, string];
    const original = trust.shown[edited]!.text;
    (doc.getMap('comments').get(edited) as Y.Map<unknown>).set('text', 'Forged: rims fine');
    doc.getMap('comments').delete(removed);
    const imp = new Y.Map<unknown>();
    for (const [k, v] of Object.entries({
      author: 'Dr Able',
      text: 'Impostor',
      time: 5,
      phase: 0,
      anchor: null,
      camera: null,
      parent: null,
    }))
      imp.set(k, v);
    doc.getMap('comments').set('impostorcomment01', imp);
    for (const p of [a, b]) {
      await until(
        p,
        `c.commentTrust.refusedChanges >= 2 && c.scene.comments[${JSON.stringify(edited)}]?.text === ${JSON.stringify(original)} && ${JSON.stringify(removed)} in c.scene.comments && c.commentTrust.authorship.impostorcomment01 === 'unsigned'`,
      );
      expect((await collab(p)).commentTrust.shown[edited]!.text).toBe(original);
    }
    await a.locator('[data-comment="impostorcomment01"] [data-authorship="unsigned"]').waitFor();
    await a.locator(`[data-comment="${edited}"] [data-authorship="verified"]`).waitFor();
    evil.destroy();
    for (const l of logs)
      expect(l.errors.filter((e) => !/WebSocket|ICE|webrtc/i.test(e))).toEqual([]);
  });
});
