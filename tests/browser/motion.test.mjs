// Playing motion in the browser: the dataset browser, opening BVH / npz files by the file
// picker and by drag-and-drop, and bad files (WebGL2, the path every browser has).
import { describe, it, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdir, readFile, writeFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { serve, launch, decodePng, skinPixels, until as waitUntil } from './lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..');
const dist = path.resolve(process.env.FALLGEN_DIST ?? path.join(root, 'dist'));
const VIEWPORT = { x: 340, y: 20, w: 920, h: 560 };

const until = (page, predicate, arg, what, timeout = 30000) => waitUntil(page, predicate, arg, what, timeout);

describe('motion in the browser', () => {
  let host, browser, page;
  const errors = [];
  before(async () => {
    host = await serve(dist);
    browser = await launch('webgl');
    page = await (await browser.newContext({ viewport: { width: 1280, height: 720 } })).newPage();
    page.on('pageerror', (e) => errors.push(String(e)));
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
    await page.goto(host.origin + '/');
    await until(page, () => fallgen.state().ready && fallgen.state().trials > 0, null, 'the body and the dataset');
  });
  after(async () => {
    await browser?.close();
    host?.server.close();
  });

  it('plays a dataset trial with its phases and labels', async () => {
    const manifest = JSON.parse(await readFile(path.join(root, 'data/dataset/manifest.json'), 'utf8'));
    const trial = manifest.trials[3];
    await page.evaluate((name) => fallgen.loadTrial(name), trial.trial);
    await until(page, (name) => fallgen.state().clip.name === name, trial.trial, 'the trial');
    const s = await page.evaluate(() => fallgen.state());
    assert.equal(s.clip.source, 'synthetic');
    assert.equal(s.frames, trial.frames);
    assert.deepEqual(s.clip.phases.map((p) => [p.phase, p.start, p.end]), trial.phases.map((p) => [p.phase, p.start, p.end]));
    assert.ok(s.clip.phases[0].labels.includes(`location=${trial.labels.impact.location}`));
    await page.evaluate(() => { fallgen.pause(); fallgen.seekFrame(0); fallgen.redraw(); });
    await until(page, () => fallgen.state().frame === 0, null, 'frame 0');
    const img = decodePng(await page.screenshot());
    assert.ok(skinPixels(img, VIEWPORT) > 3000);
    // A picture of the trial mid-fall, for the docs (docs/viewer.png is copied from it).
    const mid = Math.round(trial.phases[2].start + 0.5 * (trial.phases[2].end - trial.phases[2].start));
    const drawn = await page.evaluate((f) => { fallgen.seekFrame(f); fallgen.setCamera({ yaw: 0.7, pitch: 0.25, distance: 4.2 }); fallgen.redraw(); return fallgen.state().framesDrawn; }, mid);
    await until(page, ([f, d]) => fallgen.state().frame === f && fallgen.state().framesDrawn >= d + 2, [mid, drawn], 'the mid-fall frame on screen');
    await mkdir(path.join(here, 'out'), { recursive: true });
    await writeFile(path.join(here, 'out', 'motion-trial.png'), await page.screenshot());
  });

  it('opens a BVH file from the file picker', async () => {
    await page.setInputFiles('#fallgen_open', path.join(root, 'tests/fixtures/trial_003.bvh'));
    await until(page, () => fallgen.state().clip.name === 'trial_003.bvh', null, 'the BVH clip');
    const s = await page.evaluate(() => fallgen.state());
    assert.equal(s.clip.source, 'imported');
    assert.equal(s.frames, 216);
    assert.equal(s.fps, 30);
  });

  it('opens real capture from another rig, and says the map, units and up axis it found', async () => {
    // CMU's 90_16 ("fall on face"), cgspeed's MotionBuilder conversion: CMU's names and units.
    await page.setInputFiles('#fallgen_open', path.join(root, 'tests/fixtures/capture/cmu-90_16-fall-mb.bvh'));
    await until(page, () => fallgen.state().clip.name === 'cmu-90_16-fall-mb.bvh', null, 'the capture');
    const s = await page.evaluate(() => fallgen.state());
    assert.equal(s.clip.source, 'imported');
    assert.equal(s.frames, 77);
    assert.equal(s.fps, 20);
    const notes = s.clip.notes.join('\n');
    assert.match(notes, /joint map: cmu, /);
    assert.match(notes, /CMU's units/);
    assert.match(notes, /Y up/);
    // Another rig, Z up and in inches under a Reference root: the same motion as its source.
    await page.setInputFiles('#fallgen_open', path.join(root, 'tests/fixtures/capture/humanik-apose-zup-inches.bvh'));
    await until(page, () => fallgen.state().clip.name === 'humanik-apose-zup-inches.bvh', null, 'the made rig');
    const z = await page.evaluate(() => fallgen.state());
    const said = z.clip.notes.join('\n');
    assert.match(said, /joint map: humanik,/);
    assert.match(said, /lengths in inches/);
    assert.match(said, /Z up/);
    // Any other clip clears them.
    await page.evaluate(() => fallgen.showDemo());
    await until(page, () => fallgen.state().clip.source === 'keyframed', null, 'the demo');
    assert.deepEqual((await page.evaluate(() => fallgen.state())).clip.notes, []);
  });

  it('opens a file dropped on the view', async () => {
    await page.evaluate(() => fallgen.showDemo());
    await until(page, () => fallgen.state().clip.source === 'keyframed', null, 'the demo');
    const bytes = [...await readFile(path.join(root, 'data/dataset/trial_010.npz'))];
    await page.evaluate((bytes) => {
      const dt = new DataTransfer();
      dt.items.add(new File([new Uint8Array(bytes)], 'trial_010.npz'));
      const canvas = document.getElementById('fallgen_canvas');
      canvas.dispatchEvent(new DragEvent('dragover', { dataTransfer: dt, bubbles: true, cancelable: true }));
      canvas.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
    }, bytes);
    await until(page, () => fallgen.state().clip.name === 'trial_010.npz', null, 'the dropped clip');
    // fallgen wrote this npz: it says so, and the app calls it synthetic.
    assert.equal((await page.evaluate(() => fallgen.state())).clip.source, 'synthetic');
  });

  it('a malformed file gets a notice naming it, and the clip on screen stays', async () => {
    const before = (await page.evaluate(() => fallgen.state())).clip.name;
    await page.setInputFiles('#fallgen_open', { name: 'broken.bvh', mimeType: 'text/plain', buffer: Buffer.from('HIERARCHY\nROOT pelvis\n{\n OFFSET 0 zero 0\n') });
    await until(page, () => fallgen.state().notices.some((n) => n.includes('broken.bvh')), null, 'a notice');
    const s = await page.evaluate(() => fallgen.state());
    assert.match(s.notices.find((n) => n.includes('broken.bvh')), /line 4: expected a number for OFFSET, found 'zero'/);
    assert.equal(s.clip.name, before);
    await page.evaluate(() => fallgen.openFile({ name: 'notes.txt', bytes: new Uint8Array([1, 2, 3]) }));
    await until(page, () => fallgen.state().notices.some((n) => n.includes('notes.txt')), null, 'a second notice');
    assert.equal((await page.evaluate(() => fallgen.state())).clip.name, before);
  });

  it('has logged no errors', () => {
    assert.deepEqual(errors, []);
  });
});
