/** Playback, keyboard and the lookup-table editor, driven through accessible controls. */
import { afterAll, beforeAll, describe, expect, inject, it } from 'vitest';
import type { Browser, Page } from 'playwright-core';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { appUrl, openApp } from '../support/e2e.ts';
import { truthPathFor } from '../../preprocess/writePhantom.ts';
import type { ProbeWindow } from '../../app/renderer/probe/probeTypes.ts';
import { fieldAt } from '../../app/shared/schema/fields.ts';
import { parseInvite } from '../../app/shared/scene/invite.ts';
import { waitForApp, type PageLog } from '../support/browser.ts';

let browser: Browser, page: Page, log: PageLog;
const snapshot = () => page.evaluate(() => (window as unknown as ProbeWindow).__atrium.snapshot());

beforeAll(async () => {
  ({ browser, page, log } = await openApp({
    viewport: { width: 900, height: 640 },
    resident: true,
  }));
});
afterAll(async () => {
  await browser?.close();
});

const get = () =>
  page.evaluate(() => {
    const a = (window as unknown as ProbeWindow).__atrium;
    return { frame: a.frame, k0: a.mr.k0, uploads: a.uploads() };
  });

describe('playback and controls', () => {
  it('the demo ships registered by the importer: no unregistered warning', async () => {
    // Registered by the importer's registration, scored against the phantom's truth.
    const dir = inject('studyDir');
    const manifest = JSON.parse(readFileSync(join(dir, 'manifest.json'), 'utf8'));
    expect(manifest.registration.method).toBe('elastix-mattes-mi-rigid');
    expect(manifest.registration.usToMr).toHaveLength(manifest.modalities.us.phaseTimes.length);
    const truth = JSON.parse(readFileSync(truthPathFor(dir), 'utf8'));
    expect(truth.demoRegistration.unregisteredMeanMm).toBeGreaterThan(5);
    expect(truth.demoRegistration.treMeanMm).toBeLessThan(1);
    expect(truth.demoRegistration.treMaxMm).toBeLessThan(2);
    expect(await page.locator('#us-unregistered').count()).toBe(0);
    expect(await page.locator('#status').innerText()).not.toMatch(/not registered/);
  });

  it('every control has an accessible name', async () => {
    const unnamed = await page.evaluate(() =>
      [...document.querySelectorAll('input, select, button, [role="slider"]')]
        .filter(
          (e) =>
            !(
              (e as HTMLInputElement).labels?.length ||
              e.getAttribute('aria-label') ||
              (e.tagName === 'BUTTON' && e.textContent?.trim())
            ),
        )
        .map((e) => e.outerHTML.slice(0, 80)),
    );
    expect(unnamed).toEqual([]);
  });

  it('space plays the heart without uploading a byte, and pauses again', async () => {
    const before = await get();
    await page.locator('#viewport canvas').focus();
    await page.keyboard.press('Space');
    await expect
      .poll(() => page.getByRole('button', { name: 'Pause' }).getAttribute('aria-pressed'))
      .toBe('true');
    await page.waitForFunction(
      (f) => (window as unknown as ProbeWindow).__atrium.frame >= f + 12,
      before.frame,
      { timeout: 60_000 },
    );
    const after = await get();
    expect(after.uploads.bytes).toBe(before.uploads.bytes); // all phases resident: playback only rebinds
    await page.keyboard.press('Space');
    await expect
      .poll(() => page.getByRole('button', { name: 'Play' }).getAttribute('aria-pressed'))
      .toBe('false');
  });

  it('orbit: a sideways drag turns the view about the head-foot axis, an upward drag tilts it', async () => {
    const cam = () => page.evaluate(() => (window as unknown as ProbeWindow).__atrium.getCamera());
    const angles = (c: Awaited<ReturnType<typeof cam>>) => {
      const d = c.position.map((x, i) => x - c.target[i]!);
      return {
        azimuth: (Math.atan2(d[1]!, d[0]!) * 180) / Math.PI,
        elevation: (Math.atan2(d[2]!, Math.hypot(d[0]!, d[1]!)) * 180) / Math.PI,
      };
    };
    const drag = async (dx: number, dy: number) => {
      const box = (await page.locator('#viewport canvas').boundingBox())!;
      const [x, y] = [box.x + box.width / 2, box.y + box.height / 2];
      await page.mouse.move(x, y);
      await page.mouse.down();
      await page.mouse.move(x + dx, y + dy, { steps: 10 });
      await page.mouse.up();
    };
    const start = await cam();
    expect(start.up).toEqual([0, 0, 1]); // head-up: superior is up on screen
    await drag(200, 0);
    const turned = await cam();
    const a0 = angles(start),
      a1 = angles(turned);
    const dAz = Math.abs(((a1.azimuth - a0.azimuth + 540) % 360) - 180);
    expect(dAz).toBeGreaterThan(30); // it was 0.0006 mm of movement before the fix
    expect(Math.abs(a1.elevation - a0.elevation)).toBeLessThan(1);
    await drag(0, 120);
    const tilted = angles(await cam());
    expect(Math.abs(tilted.elevation - a1.elevation)).toBeGreaterThan(10);
    expect(Math.abs(((tilted.azimuth - a1.azimuth + 540) % 360) - 180)).toBeLessThan(1);
    expect((await cam()).up).toEqual([0, 0, 1]);
    await page.evaluate((c) => (window as unknown as ProbeWindow).__atrium.setCamera(c), start);
  });

  it('the header and the phase slider follow the heart; an impossible rate says why', async () => {
    const rate = page.getByLabel('Heart rate (bpm)');
    const was = await rate.inputValue();
    await rate.fill('90');
    await rate.press('Enter');
    await expect.poll(() => page.locator('#status').innerText()).toMatch(/· 90 bpm$/);
    await rate.fill('500');
    await rate.press('Enter');
    await expect
      .poll(() => page.locator('#bpm-problem').innerText())
      .toMatch(/^500 is not a heart rate here: \d+–\d+ bpm$/);
    expect(await rate.inputValue()).toBe('90');
    expect(await page.locator('#status').innerText()).toMatch(/· 90 bpm$/);
    // While playing, the phase slider moves with the phase.
    const slider = page.getByLabel('Phase', { exact: true });
    await page.getByRole('button', { name: 'Play', exact: true }).click();
    const seen = new Set<string>();
    await expect
      .poll(async () => seen.add(await slider.inputValue()).size, { timeout: 30_000 })
      .toBeGreaterThanOrEqual(3);
    await page.getByRole('button', { name: 'Pause' }).click();
    await rate.fill(was);
    await rate.press('Enter');
  });

  it('arrow keys step through the phases, wrapping', async () => {
    await page.getByLabel('Phase', { exact: true }).fill('0');
    await page.locator('#viewport canvas').focus();
    await page.keyboard.press('ArrowLeft');
    await expect.poll(async () => (await get()).k0).toBe(19);
    await page.keyboard.press('ArrowRight');
    await page.keyboard.press('ArrowRight');
    await expect.poll(async () => (await get()).k0).toBe(1);
  });

  it('the lookup-table editor changes the table and the image', async () => {
    const before = await snapshot();
    const point = page.getByRole('slider', { name: 'MR opacity point 4' });
    await point.focus();
    for (let i = 0; i < 10; i++) await point.press('Shift+ArrowUp');
    const after = await snapshot();
    expect(after.lut.slice(0, 1024)).not.toEqual(before.lut.slice(0, 1024));
    expect(after.lut.slice(1024)).toEqual(before.lut.slice(1024)); // other channels untouched
    expect(after.pixelsBase64).not.toBe(before.pixelsBase64);
    // Choosing a preset replaces the edited table.
    await page.getByLabel('MR lookup table').selectOption('blood pool');
    expect((await snapshot()).lut.slice(0, 1024)).toEqual(before.lut.slice(0, 1024));
  });

  it('a table point follows a drag to within a pixel, keeps focus under the arrow keys, and the end handles are whole', async () => {
    await page.getByLabel('MR lookup table').selectOption('blood pool');
    const editor = page.getByRole('group', { name: 'MR opacity curve' });
    await editor.scrollIntoViewIfNeeded();
    const box = (await editor.boundingBox())!;
    const point = page.getByRole('slider', { name: 'MR opacity point 2' });
    const centre = async () => {
      const b = (await point.boundingBox())!;
      return { x: b.x + b.width / 2, y: b.y + b.height / 2 };
    };
    const p0 = await centre();
    // A 30 px drag to the right and 12 px up, in small steps as a hand makes it (point 2 of
    // 'blood pool' stays between its neighbours).
    await page.mouse.move(p0.x, p0.y);
    await page.mouse.down();
    for (let k = 1; k <= 6; k++) await page.mouse.move(p0.x + 5 * k, p0.y - 2 * k);
    await page.mouse.up();
    const p1 = await centre();
    expect(Math.abs(p1.x - (p0.x + 30))).toBeLessThanOrEqual(1);
    expect(Math.abs(p1.y - (p0.y - 12))).toBeLessThanOrEqual(1);
    // The document holds the edited table.
    const stored = await page.evaluate(
      () => (window as unknown as ProbeWindow).__atrium.collab().scene.channels.mr.points,
    );
    expect(stored).not.toBeNull();
    // The table is no longer the preset, and the select says so.
    const table = page.getByLabel('MR lookup table');
    expect(await table.inputValue()).toBe('(edited)');
    expect(await table.locator('option:checked').innerText()).toBe('edited (from blood pool)');
    // Arrow keys: each press moves the point by 1 % and focus stays on it (not the phase).
    const k0 = (await get()).k0;
    await point.focus();
    const before = Number((await point.getAttribute('aria-valuetext'))!.match(/value (\d+)/)![1]);
    for (let i = 0; i < 5; i++) await page.keyboard.press('ArrowLeft');
    const focused = await page.evaluate(() => document.activeElement?.getAttribute('aria-label'));
    expect(focused).toBe('MR opacity point 2');
    const moved = Number((await point.getAttribute('aria-valuetext'))!.match(/value (\d+)/)![1]);
    expect(before - moved).toBeGreaterThanOrEqual(12); // 5 × 1 % of 255 (rounded)
    expect(before - moved).toBeLessThanOrEqual(13);
    expect((await get()).k0).toBe(k0);
    // The first and last handles lie wholly inside the editor.
    const n = await page.getByRole('slider', { name: /^MR opacity point/ }).count();
    for (const i of [1, n]) {
      const h = (await page.getByRole('slider', { name: `MR opacity point ${i}` }).boundingBox())!;
      expect(h.x).toBeGreaterThanOrEqual(box.x);
      expect(h.x + h.width).toBeLessThanOrEqual(box.x + box.width);
    }
    await page.getByLabel('MR lookup table').selectOption('blood pool');
  });

  it('hiding channels and changing blend re-renders without errors', async () => {
    const a = (await snapshot()).pixelsBase64;
    await page.getByLabel('Show Right atrium + ventricle').uncheck();
    await page.getByLabel('Left atrium + aorta blend').fill('0.2');
    const b = (await snapshot()).pixelsBase64;
    expect(b).not.toBe(a);
    await page.getByLabel('Show Right atrium + ventricle').check();
    expect(log.errors).toEqual([]);
  });

  it('Ctrl+Z undoes a table choice and a hidden channel, with focus still in their controls', async () => {
    // The document and the controls are compared here. The pixels after an undo matched the
    // pixels before in two runs of three and not in the third (left open in issue 18).
    const scene = () =>
      page.evaluate(() => (window as unknown as ProbeWindow).__atrium.collab().scene.channels);
    const table = page.getByLabel('Left atrium + aorta lookup table');
    const was = await table.inputValue();
    const other = await table.evaluate(
      (s: HTMLSelectElement, v) => [...s.options].map((o) => o.value).find((x) => x !== v)!,
      was,
    );
    await table.selectOption(other);
    await expect.poll(async () => (await scene()).laa!.lut).toBe(other);
    await table.press('Control+z'); // focus is still on the select
    await expect.poll(async () => (await scene()).laa!.lut).toBe(was);
    await expect.poll(() => table.inputValue()).toBe(was);
    const mr = page.getByLabel('Show MR');
    await mr.uncheck();
    await expect.poll(async () => (await scene()).mr!.visible).toBe(false);
    await mr.press('Control+z');
    await expect.poll(async () => (await scene()).mr!.visible).toBe(true);
    await expect.poll(() => mr.isChecked()).toBe(true);
    // Redo brings it back.
    await mr.press('Control+Shift+z');
    await expect.poll(() => mr.isChecked()).toBe(false);
    await mr.check();
  });

  it("every control bound to a scene field has the field table's min, max and step", async () => {
    // A clip plane's depth slider exists once there is a plane.
    await page.getByRole('button', { name: 'Add clip plane facing the view' }).click();
    await page.getByLabel(/^Plane 1 depth/).waitFor();
    const controls = await page.$$eval('input[data-field]', (els) =>
      els.map((e) => {
        const i = e as HTMLInputElement;
        return { path: i.dataset.field!, min: i.min, max: i.max, step: i.step };
      }),
    );
    const paths = new Set(controls.map((c) => c.path));
    // The demo study has every channel: each one's sliders, the device's, the playback bar's,
    // the crop box's, the clip offset's and the import's heart rate.
    for (const p of [
      'playback.bpm',
      'occluder.waistMm',
      'occluder.scale',
      'occluder.opacity',
      'clip.crop',
      'session.clipOffsetMm',
      'import.heartRateBpm',
      ...['mr', 'us', 'laa', 'myo', 'rav'].flatMap((id) => [
        `channels.${id}.blend`,
        `channels.${id}.brightness`,
      ]),
    ])
      expect(paths, p).toContain(p);
    for (const c of controls) {
      const f = fieldAt(c.path);
      expect(f?.kind, `${c.path} is a number field of the table`).toBe('number');
      if (f?.kind !== 'number') continue;
      expect([Number(c.min), Number(c.max), Number(c.step)], c.path).toEqual([
        f.min,
        f.max,
        f.step,
      ]);
    }

    await page.getByRole('button', { name: 'Remove clip planes' }).click();
  });
});

describe('the device and the session panel', () => {
  const status = () =>
    page.getByRole('region', { name: 'Occluder' }).locator('output').last().innerText();

  it('a drag is not a click: orbiting or letting a gizmo handle go off the device keeps it selected', async () => {
    await page.getByLabel('Show occluder').check();
    const at = await page.evaluate(() => {
      const a = (window as unknown as ProbeWindow).__atrium;
      return a.project(a.collab().devicePosition);
    });
    await page.mouse.click(at[0], at[1]);
    await expect.poll(status).toMatch(/^Selected/);
    // An orbit from empty space, ending on empty space.
    const canvas = (await page.locator('#viewport canvas').boundingBox())!;
    const bg = { x: canvas.x + 30, y: canvas.y + canvas.height - 30 };
    await page.mouse.move(bg.x, bg.y);
    await page.mouse.down();
    for (let k = 1; k <= 10; k++) await page.mouse.move(bg.x + 8 * k, bg.y - 3 * k);
    await page.mouse.up();
    expect(await status()).toMatch(/^Selected/);
    // A drag that starts on the device (its gizmo) and ends well off it.
    const on = await page.evaluate(() => {
      const a = (window as unknown as ProbeWindow).__atrium;
      return a.project(a.collab().devicePosition);
    });
    await page.mouse.move(on[0], on[1]);
    await page.mouse.down();
    for (let k = 1; k <= 10; k++) await page.mouse.move(on[0] + 12 * k, on[1] + 6 * k);
    await page.mouse.up();
    expect(await status()).toMatch(/^Selected/);
    await page.keyboard.press('Escape');
    await page.getByLabel('Show occluder').uncheck();
  });

  it('a mistyped study URL says why and the open study stays', async () => {
    const search = await page.evaluate(() => location.search);
    await page.getByLabel('Study URL').fill('/no/such/study/');
    await page.getByRole('button', { name: 'Open URL' }).click();
    await expect
      .poll(() => page.getByRole('region', { name: 'Study' }).locator('.study-problem').innerText())
      .toMatch(/^Cannot open \/no\/such\/study\/: manifest\.json/);
    expect(await page.evaluate(() => location.search)).toBe(search);
    expect(await page.evaluate(() => (window as unknown as ProbeWindow).__atrium.ready)).toBe(true);
  });

  it('a session whose signaling server cannot be reached says so, not "Online"; its invite names the further relays', async () => {
    const p = await browser.newPage({ viewport: { width: 900, height: 640 } });
    await p.goto(
      `${appUrl()}&signal=${encodeURIComponent('ws://127.0.0.1:9')}&relays=${encodeURIComponent('ws://127.0.0.1:10,ws://127.0.0.1:11')}`,
    );
    expect((await waitForApp(p)).ready).toBe(true);
    await p.getByRole('button', { name: 'Start shared session' }).click();
    await expect
      .poll(() => p.locator('#session-connection').innerText(), { timeout: 30_000 })
      .toMatch(/^Not connected: the signaling server 127\.0\.0\.1:9 cannot be reached/);
    // `npm start -- --relays …` (or ?relays=): members fail over to these when one relay dies.
    const invite = parseInvite((await p.evaluate(() => location.hash)).slice(1));
    expect(invite?.relays).toEqual(['ws://127.0.0.1:10', 'ws://127.0.0.1:11']);
    await p.close();
  });
});

describe('undo steps, looking alone, the shortcut list', () => {
  const collab = () =>
    page.evaluate(() => {
      const c = (window as unknown as ProbeWindow).__atrium.collab();
      return { undo: c.undo, scene: c.scene, shown: c.shown, devicePosition: c.devicePosition };
    });

  it('undo restores the screen pixel for pixel, three times over', async () => {
    const table = page.getByLabel('Left atrium + aorta lookup table');
    const was = await table.inputValue();
    const other = await table.evaluate(
      (s: HTMLSelectElement, v) => [...s.options].map((o) => o.value).find((x) => x !== v)!,
      was,
    );
    for (let round = 0; round < 3; round++) {
      const before = (await snapshot()).pixelsBase64;
      await table.selectOption(other);
      await expect.poll(async () => (await collab()).scene.channels.laa!.lut).toBe(other);
      expect((await snapshot()).pixelsBase64).not.toBe(before);
      await table.press('Control+z');
      await expect.poll(async () => (await collab()).scene.channels.laa!.lut).toBe(was);
      expect((await snapshot()).pixelsBase64, `round ${round + 1}`).toBe(before);
    }
  });

  it('a click on a slider is one undo step, and Esc releasing the device is none', async () => {
    const blend = page.getByLabel('Left atrium + aorta blend');
    const before = await collab();
    await blend.click({ position: { x: 20, y: 5 } });
    await expect
      .poll(async () => (await collab()).scene.channels.laa!.blend)
      .not.toBe(before.scene.channels.laa!.blend);
    expect((await collab()).undo.undo).toBe(before.undo.undo + 1);
    await blend.press('Control+z');
    await expect
      .poll(async () => (await collab()).scene.channels.laa!.blend)
      .toBe(before.scene.channels.laa!.blend);
    // Select the device, release it with Esc: nothing shared changed, so no undo step.
    await page.getByLabel('Show occluder').check();
    const depth = (await collab()).undo.undo;
    const at = await page.evaluate(() => {
      const a = (window as unknown as ProbeWindow).__atrium;
      return a.project(a.collab().devicePosition);
    });
    await page.mouse.click(at[0], at[1]);
    const occluderStatus = () =>
      page.getByRole('region', { name: 'Occluder' }).locator('output').last().innerText();
    await expect.poll(occluderStatus).toMatch(/^Selected/);
    await page.keyboard.press('Escape');
    await expect.poll(occluderStatus).not.toMatch(/^Selected/);
    expect((await collab()).undo.undo).toBe(depth);
    await page.getByLabel('Show occluder').uncheck();
  });

  it('"Look alone" steps this window\'s phase and not the shared one; one click goes back', async () => {
    const shared = (await collab()).scene.playback.phaseAtAnchor;
    await page.getByLabel('Look alone').check();
    await page.locator('#viewport canvas').focus();
    await page.keyboard.press('ArrowRight');
    await page.keyboard.press('ArrowRight');
    await expect
      .poll(async () => (await collab()).shown.phaseAtAnchor)
      .toBe((Math.floor(shared) + 2) % 20);
    expect((await collab()).scene.playback.phaseAtAnchor).toBe(shared); // the others stay
    await expect
      .poll(() => page.locator('.alone-note').innerText())
      .toBe(`Looking alone: the others see phase ${Math.floor(shared) + 1}`);
    await expect.poll(() => page.locator('#playback').getAttribute('class')).toMatch(/alone/);
    await page.getByRole('button', { name: 'Back to the shared phase' }).click();
    await expect.poll(async () => (await collab()).shown.phaseAtAnchor).toBe(shared);
    expect(await page.getByLabel('Look alone').isChecked()).toBe(false);
    // Back in the shared phase, a step is everyone's again.
    await page.locator('#viewport canvas').focus();
    await page.keyboard.press('ArrowRight');
    await expect
      .poll(async () => (await collab()).scene.playback.phaseAtAnchor)
      .toBe((Math.floor(shared) + 1) % 20);
    await page.keyboard.press('ArrowLeft');
  });

  it('Play is the second Tab stop of the page', async () => {
    // A click on the title starts sequential focus navigation at the top of the page.
    await page.locator('header h1').click();
    const stops: string[] = [];
    for (let i = 0; i < 2; i++) {
      await page.keyboard.press('Tab');
      stops.push(await page.evaluate(() => document.activeElement?.textContent ?? ''));
    }
    expect(stops).toEqual(['Shortcuts (?)', 'Play']);
  });

  it('? lists the shortcuts; Esc closes the list', async () => {
    const open = () => page.locator('#shortcuts').evaluate((d) => (d as HTMLDialogElement).open);
    await page.locator('#viewport canvas').focus();
    await page.keyboard.press('?');
    await expect.poll(open).toBe(true);
    expect(await page.locator('#shortcuts').innerText()).toMatch(/Space\s+Play or pause the heart/);
    await page.keyboard.press('Escape');
    await expect.poll(open).toBe(false);
  });
});
