/**
 * The relay on Redis end to end: two real Chromium peers, each on its own relay process (the
 * two share rooms through a real redis-server), relay-only as behind a firewall. Edits made in
 * one page's controls reach the other page's, and a third page that joins after both have left
 * gets the session from the room's stream alone.
 */
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { appUrl } from '../support/e2e.ts';
import { inviteFragment, newInvite, type Invite } from '../../app/shared/scene/invite.ts';
import {
  launchChromium,
  waitForApp,
  watchConsole,
  type PageLog,
  collabOf,
  untilCollab,
} from '../support/browser.ts';
import { startSignalingProcess, type SignalingProcess } from '../support/signaling.ts';
import { startRedis, type RedisProcess } from '../support/redis.ts';

let redis: RedisProcess;
let relays: SignalingProcess[] = [];
const browsers: Browser[] = [];
const logs: PageLog[] = [];

beforeAll(async () => {
  redis = await startRedis();
  relays = await Promise.all([0, 1].map(() => startSignalingProcess(['--redis', redis.url])));
}, 60_000);
afterAll(async () => {
  await Promise.all(browsers.map((b) => b.close()));
  for (const r of relays) r.stop();
  await redis?.remove();
});

const collab = collabOf;
const until = untilCollab;
async function peer(link: Invite): Promise<Page> {
  const b = await launchChromium();
  browsers.push(b);
  const page = await b.newPage({ viewport: { width: 640, height: 480 } });
  logs.push(watchConsole(page));
  // The small study: what is tested is the relay, not the anatomy.
  await page.goto(`${appUrl('small', '&transport=relay')}#${inviteFragment(link)}`);
  expect((await waitForApp(page)).ready).toBe(true);
  return page;
}

describe('relay rooms on Redis, in the browser', () => {
  it('two pages on two relay processes edit together; a later page catches up from the stream', async () => {
    const invite = await newInvite(relays[0]!.url);
    const on = (i: number): Invite => ({
      ...invite,
      signal: relays[i]!.url,
      relays: [relays[1 - i]!.url],
    });
    const [a, b] = await Promise.all([peer(on(0)), peer(on(1))]);
    await until(a, 'c.status.relayConnected && c.status.relayMembers === 2');
    await until(b, 'c.status.relayConnected && c.status.relayMembers === 2');
    await a.getByLabel('Show occluder').check();
    await a.getByLabel('MR lookup table').selectOption('greyscale');
    await until(b, "c.scene.occluder.visible && c.scene.channels.mr.lut === 'greyscale'");
    expect(await b.getByLabel('MR lookup table').inputValue()).toBe('greyscale');
    await b.getByLabel('Waist diameter (mm)').fill('22');
    await until(a, 'c.scene.occluder.waistMm === 22');
    expect((await collab(a)).status.directPeers).toBe(0);
    // Both leave; a third page finds nobody online and gets the session from the stream.
    await Promise.all(browsers.splice(0).map((x) => x.close()));
    const c = await peer(on(1));
    await until(
      c,
      "c.scene.occluder.visible && c.scene.occluder.waistMm === 22 && c.scene.channels.mr.lut === 'greyscale'",
    );
    expect((await collab(c)).status.relayMembers).toBe(1);
    expect(logs.flatMap((l) => l.errors)).toEqual([]);
  }, 120_000);
});
