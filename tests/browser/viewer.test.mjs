// The viewer in a real browser (Debian's Chromium), once on WebGPU and once on WebGL2.
import { describe, it, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdir, writeFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { serve, launch, MODES, decodePng, skinPixels, meanDiff, until as waitUntil } from './lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const dist = path.resolve(process.env.FALLGEN_DIST ?? path.join(here, '..', '..', 'dist'));
const outDir = path.join(here, 'out');
const VIEW = { width: 1280, height: 720 };
// The 3D viewport: right of the 250 px side panel, above the timeline.
const VIEWPORT = { x: 340, y: 20, w: 920, h: 560 };

const waitFor = (page, predicate, arg, what, timeout = 30000) => waitUntil(page, predicate, arg, what, timeout);

/** Waits until the app has drawn `n` more frames, so a command has reached the screen (the
 * app draws one frame more after each command). */
async function settle(page, n = 2) {
  const start = await page.evaluate(() => { fallgen.redraw(); return fallgen.state().framesDrawn; });
  await waitFor(page, ([s, n]) => fallgen.state().framesDrawn >= s + n, [start, n], `${n} frames`);
}

async function shot(page, name) {
  const buf = await page.screenshot();
  await writeFile(path.join(outDir, `${name}.png`), buf);
  return decodePng(buf);
}

for (const mode of Object.keys(MODES)) {
  describe(`viewer on ${MODES[mode].backend}`, () => {
    let host, browser, context, page;
    const consoleErrors = [];
    const foreign = [];

    before(async () => {
      await mkdir(outDir, { recursive: true });
      host = await serve(dist);
      browser = await launch(mode);
      context = await browser.newContext({ viewport: VIEW });
      page = await context.newPage();
      page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
      page.on('pageerror', (e) => consoleErrors.push(String(e)));
      page.on('request', (r) => {
        const u = r.url();
        if (!u.startsWith(host.origin + '/') && !u.startsWith('data:') && !u.startsWith('blob:')) foreign.push(u);
      });
      await page.goto(host.origin + '/');
      await waitFor(page, () => window.fallgen?.state?.().ready === true, null, 'the body to load', 120000);
      // These tests look at the built-in demo (a known clip); generate.test.mjs looks at the model.
      // The command is applied on the app's next frame: wait for it, or a fall generated
      // before it would still be on screen when the first test looks.
      await page.evaluate(() => fallgen.showDemo());
      await waitFor(page, () => fallgen.state().clip.source === 'keyframed', null, 'the demo clip');
    });

    after(async () => {
      await browser?.close();
      host?.server.close();
    });

    it(`runs on ${MODES[mode].backend}`, async () => {
      const s = await page.evaluate(() => fallgen.state());
      assert.equal(s.backend, MODES[mode].backend);
      assert.equal(s.body, 'male');
      assert.equal(s.clip.source, 'keyframed');
      assert.ok(s.frames > 100);
    });

    it('draws the body, and two camera angles give two different pictures', async () => {
      await page.evaluate(() => { fallgen.pause(); fallgen.seekFrame(0); fallgen.setCamera({ yaw: 0, pitch: 0.15, distance: 4 }); });
      await settle(page);
      const front = await shot(page, `${mode}-front`);
      await page.evaluate(() => fallgen.setCamera({ yaw: 1.6, pitch: 0.5 }));
      await settle(page);
      const side = await shot(page, `${mode}-side`);
      const [pf, ps] = [skinPixels(front, VIEWPORT), skinPixels(side, VIEWPORT)];
      assert.ok(pf > 3000, `front view shows ${pf} body pixels`);
      assert.ok(ps > 3000, `side view shows ${ps} body pixels`);
      const d = meanDiff(front, side, VIEWPORT);
      assert.ok(d > 2, `the two angles differ by ${d.toFixed(2)} on average`);
      const s = await page.evaluate(() => fallgen.state());
      assert.ok(Math.abs(s.camera.yaw - 1.6) < 1e-4 && Math.abs(s.camera.pitch - 0.5) < 1e-4);
    });

    it('seek, play and pause change the frame shown', async () => {
      await page.evaluate(() => { fallgen.pause(); fallgen.seekFrame(0); fallgen.setCamera({ yaw: 0.5, pitch: 0.2, distance: 4.2 }); });
      await settle(page);
      const at0 = await shot(page, `${mode}-frame0`);
      await page.evaluate(() => fallgen.seekFrame(110));
      await settle(page);
      let s = await page.evaluate(() => fallgen.state());
      assert.equal(s.frame, 110);
      assert.equal(s.phase, 'fall');
      assert.equal(s.playing, false);
      const at110 = await shot(page, `${mode}-frame110`);
      assert.ok(meanDiff(at0, at110, VIEWPORT) > 1, 'frame 110 looks different from frame 0');

      // Paused: the frame holds.
      await new Promise((r) => setTimeout(r, 400));
      s = await page.evaluate(() => fallgen.state());
      assert.equal(s.frame, 110);

      await page.evaluate(() => { fallgen.seekFrame(0); fallgen.play(); });
      await waitFor(page, () => fallgen.state().frame >= 5, null, 'playback to advance');
      await page.evaluate(() => fallgen.pause());
      await settle(page);
      const held = (await page.evaluate(() => fallgen.state())).frame;
      await new Promise((r) => setTimeout(r, 400));
      s = await page.evaluate(() => fallgen.state());
      assert.equal(s.frame, held, 'pause holds the frame');
      assert.equal(s.playing, false);
    });

    it('switches between the male and the female body', async () => {
      await page.evaluate(() => { fallgen.pause(); fallgen.seekFrame(0); fallgen.setCamera({ yaw: 0, pitch: 0.15, distance: 4 }); });
      await settle(page);
      const male = await shot(page, `${mode}-male`);
      await page.evaluate(() => fallgen.setBody('female'));
      await waitFor(page, () => fallgen.state().body === 'female' && fallgen.state().ready, null, 'the female body');
      await settle(page);
      const female = await shot(page, `${mode}-female`);
      assert.ok(skinPixels(female, VIEWPORT) > 3000);
      assert.ok(meanDiff(male, female, VIEWPORT) > 0.3, 'the female body looks different');
      // The smaller body covers fewer pixels from the same camera.
      assert.ok(skinPixels(female, VIEWPORT) < skinPixels(male, VIEWPORT));
      await page.evaluate(() => fallgen.setBody('male'));
      await waitFor(page, () => fallgen.state().body === 'male', null, 'back to male');
    });

    it('logs no console errors and asks no other origin', async () => {
      await settle(page);
      assert.deepEqual(consoleErrors, []);
      assert.deepEqual(foreign, []);
    });
  });
}

describe('bad body files', () => {
  let host, browser;
  before(async () => {
    host = await serve(dist);
    browser = await launch('webgl');
  });
  after(async () => {
    await browser?.close();
    host?.server.close();
  });

  async function open(route) {
    // Requests a service worker answers are not routed: keep it out of these.
    const context = await browser.newContext({ viewport: VIEW, serviceWorkers: 'block' });
    const page = await context.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    await page.route(route.pattern, route.handler);
    await page.goto(host.origin + '/');
    return { context, page, errors };
  }

  for (const [name, handler] of [
    ['missing', (r) => r.fulfill({ status: 404, body: 'not found' })],
    ['corrupt', (r) => r.fulfill({ status: 200, contentType: 'model/gltf-binary', body: Buffer.from('glTF\x02\x00\x00\x00garbage'.repeat(40)) })],
  ]) {
    it(`a ${name} male.glb gives a clear message in the page, and no panic`, async () => {
      const { context, page, errors } = await open({ pattern: '**/bodies/male.glb', handler });
      await waitFor(page, () => (fallgen.state().notices ?? []).length > 0, null, 'a notice');
      const s = await page.evaluate(() => fallgen.state());
      assert.match(s.notices[0], /male\.glb/);
      assert.match(s.notices[0], name === 'missing' ? /HTTP 404/ : /not a readable glTF binary/);
      assert.equal(s.ready, false);
      // The page still draws its UI (not a blank screen).
      await settle(page);
      const img = decodePng(await page.screenshot());
      await writeFile(path.join(outDir, `bad-${name}.png`), await page.screenshot());
      assert.ok(meanDiff(img, { ...img, rgb: Buffer.alloc(img.rgb.length) }, { x: 0, y: 0, w: 250, h: 300 }) > 10);
      assert.deepEqual(errors, []);
      await context.close();
    });
  }

  it('a corrupt female.glb keeps the male body on screen', async () => {
    const { context, page, errors } = await open({
      pattern: '**/bodies/female.glb',
      handler: (r) => r.fulfill({ status: 200, body: Buffer.alloc(3000, 7) }),
    });
    await waitFor(page, () => fallgen.state().ready, null, 'the male body');
    await page.evaluate(() => fallgen.setBody('female'));
    await waitFor(page, () => (fallgen.state().notices ?? []).length > 0, null, 'a notice');
    const s = await page.evaluate(() => fallgen.state());
    assert.equal(s.body, 'male');
    assert.equal(s.ready, true);
    assert.match(s.notices[0], /female\.glb/);
    assert.match(s.notices[0], /male body stays on screen/);
    await settle(page);
    assert.ok(skinPixels(decodePng(await page.screenshot()), VIEWPORT) > 3000);
    assert.deepEqual(errors, []);
    await context.close();
  });
});
