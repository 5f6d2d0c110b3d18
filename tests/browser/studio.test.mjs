// Taking a fall out of the page: the exported .glb played by three.js's GLTFLoader and passed by
// the Khronos validator, the BVH and the glb opened again in fallgen, the npz read by numpy,
// downloads named after the preset, mirror, variations side by side, a PNG still and a WebM
// recording played by the browser's own decoder.
import { describe, it, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdir, mkdtemp, readFile, writeFile } from 'node:fs/promises';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import validator from 'gltf-validator';
import { serve, launch, MODES, until, decodePng, skinPixels } from './lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..');
const dist = path.resolve(process.env.FALLGEN_DIST ?? path.join(root, 'dist'));
const python = process.env.FALLGEN_PYTHON ?? path.join(os.homedir(), '.cache/fallgen/venv/bin/python');
const NAMES = [
  'pelvis', 'left_hip', 'right_hip', 'spine1', 'left_knee', 'right_knee', 'spine2', 'left_ankle',
  'right_ankle', 'spine3', 'left_foot', 'right_foot', 'neck', 'left_collar', 'right_collar', 'head',
  'left_shoulder', 'right_shoulder', 'left_elbow', 'right_elbow', 'left_wrist', 'right_wrist',
  'left_hand', 'right_hand',
];
const PRESET = 'impact=torso.push&glitch=shake.fast&fall=surrender.front.crumpled&body=male&seed=5.8.2';

/** Largest distance (metres) between two lists of joint positions. */
function worst(a, b) {
  let w = 0;
  for (let j = 0; j < a.length; j++) w = Math.max(w, Math.hypot(a[j][0] - b[j][0], a[j][1] - b[j][1], a[j][2] - b[j][2]));
  return w;
}

const b64 = (u8) => Buffer.from(u8).toString('base64');

/** The bytes a page-side Uint8Array came back as (Playwright hands typed arrays over as objects). */
const bytesOf = (v) => Uint8Array.from(Object.values(v));

for (const mode of ['webgl', 'webgpu']) {
  describe(`studio (${MODES[mode].backend} renderer)`, () => {
    let host, clients, browser, context, page, client;
    const errors = [];
    before(async () => {
      host = await serve(dist);
      clients = await serve(here);
      browser = await launch(mode);
      context = await browser.newContext({ viewport: { width: 1280, height: 720 }, acceptDownloads: true });
      page = await context.newPage();
      page.on('pageerror', (e) => errors.push(String(e)));
      page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
      await page.goto(`${host.origin}/#${PRESET}`);
      await until(page, () => fallgen.state().clip.source === 'generated' && fallgen.state().ready && !fallgen.state().generating, null, 'the first generated fall', 120000);
      client = await context.newPage();
      await client.goto(`${clients.origin}/clients/index.html`);
      await until(client, () => window.clientsReady === true, null, 'the export clients');
      // A tab behind another draws about a frame a second: the app's tab in front.
      await page.bringToFront();
    });
    after(async () => {
      await browser?.close();
      host?.server.close();
      clients?.server.close();
    });

    it('still: a PNG of the view with the body in it', async () => {
      await page.evaluate(() => { fallgen.pause(); fallgen.seek(0.5); });
      const png = bytesOf(await page.evaluate(async () => fallgen.still()));
      const img = decodePng(Buffer.from(png));
      const s = await page.evaluate(() => fallgen.state());
      assert.ok(img.width > 600 && img.height > 400, `${img.width}x${img.height}`);
      const skin = skinPixels(img, { x: 0, y: 0, w: img.width, h: img.height });
      assert.ok(skin > 800, `only ${skin} skin-coloured pixels in the still (frame ${s.frame})`);
    });

    if (mode === 'webgpu') return;

    it('exports a .glb that the Khronos validator passes and three.js plays as fallgen shows it', async (t) => {
      const glb = bytesOf(await page.evaluate(() => fallgen.export('glb')));
      assert.equal(Buffer.from(glb.slice(0, 4)).toString(), 'glTF');
      const report = await validator.validateBytes(glb, { uri: 'fall.glb' });
      const issues = report.issues.messages.map((m) => `${m.severity} ${m.code} ${m.pointer}: ${m.message}`);
      assert.equal(report.issues.numErrors, 0, issues.join('\n'));
      assert.equal(report.issues.numWarnings, 0, issues.join('\n'));
      const s = await page.evaluate(() => fallgen.state());
      assert.equal(s.exportFps, 30);
      const frames = Math.floor(s.duration * 30 + 1e-3) + 1;
      const times = [0, Math.floor(frames / 2) / 30, (frames - 1) / 30];
      const three = await client.evaluate(([b, n, ts]) => window.readGlb(b, n, ts), [b64(glb), NAMES, times]);
      assert.equal(three.bones, 24);
      assert.equal(three.animations, 1);
      assert.ok(Math.abs(three.duration - (frames - 1) / 30) < 1e-4, `${three.duration} s in three.js, ${(frames - 1) / 30} s written`);
      assert.ok(three.extras.preset.includes('seed=5.8.2'), JSON.stringify(three.extras).slice(0, 200));
      assert.deepEqual(three.extras.phases.map((p) => p.phase), ['impact', 'glitch', 'fall']);
      let far = 0;
      for (let i = 0; i < times.length; i++) {
        const shown = await page.evaluate((tt) => fallgen.jointsAt(tt), times[i]);
        far = Math.max(far, worst(three.positions[i], shown));
      }
      t.diagnostic(`three.js against fallgen's own joints: ${(far * 1000).toFixed(3)} mm at most`);
      assert.ok(far < 0.001, `three.js puts a joint ${(far * 1000).toFixed(2)} mm from where fallgen shows it`);
    });

    it('the .bvh and the .glb open again in fallgen within a millimetre', async () => {
      const s = await page.evaluate(() => fallgen.state());
      const frames = Math.floor(s.duration * 30 + 1e-3) + 1;
      const times = [0, Math.floor(frames / 3) / 30, Math.floor((2 * frames) / 3) / 30, (frames - 1) / 30];
      const want = [];
      for (const tt of times) want.push(await page.evaluate((x) => fallgen.jointsAt(x), tt));
      for (const format of ['bvh', 'glb']) {
        const bytes = await page.evaluate((f) => fallgen.export(f).then((b) => Array.from(b)), format);
        await page.evaluate(([f, b]) => fallgen.openFile({ name: `again.${f}`, bytes: Uint8Array.from(b) }), [format, bytes]);
        await until(page, (f) => fallgen.state().clip.name.startsWith('again'), format, `the ${format} opened again`);
        const opened = await page.evaluate(() => fallgen.state());
        assert.equal(opened.fps, 30, format);
        assert.equal(opened.frames, frames, format);
        for (let i = 0; i < times.length; i++) {
          const got = await page.evaluate((x) => fallgen.jointsAt(x), times[i]);
          const d = worst(got, want[i]);
          assert.ok(d < 0.001, `${format} at ${times[i]} s: a joint ${(d * 1000).toFixed(2)} mm away`);
        }
        if (format === 'glb') assert.deepEqual(opened.clip.phases.map((p) => p.phase), ['impact', 'glitch', 'fall']);
        // Back to the fall.
        await page.evaluate((p) => fallgen.generate(p), PRESET);
        await until(page, () => fallgen.state().clip.source === 'generated', null, 'the fall again');
      }
    });

    it('exports an .npz that numpy reads with the AMASS keys and shapes', async () => {
      const npz = bytesOf(await page.evaluate(() => fallgen.export('npz', { fps: 30 })));
      const dir = await mkdtemp(path.join(os.tmpdir(), 'fallgen-npz-'));
      const file = path.join(dir, 'fall.npz');
      await writeFile(file, npz);
      const out = execFileSync(python, ['-c', `
import json, sys, numpy as np
d = np.load(sys.argv[1])
print(json.dumps({k: list(d[k].shape) for k in d.files} | {"fps": float(d["mocap_framerate"]), "gender": str(d["gender"])}))
`, file]).toString();
      const r = JSON.parse(out);
      const s = await page.evaluate(() => fallgen.state());
      const frames = Math.floor(s.duration * 30 + 1e-3) + 1;
      assert.deepEqual(r.poses, [frames, 72]);
      assert.deepEqual(r.trans, [frames, 3]);
      assert.deepEqual(r.betas, [16]);
      assert.equal(r.fps, 30);
      assert.equal(r.gender, 'male');
    });

    it('downloads each file, named after the preset', async () => {
      const s = await page.evaluate(() => fallgen.state());
      assert.ok(s.fileName.startsWith('fall_torso-push_shake-fast_surrender-front-crumpled_seed-5.8.2'), s.fileName);
      const dir = await mkdtemp(path.join(os.tmpdir(), 'fallgen-dl-'));
      const magic = { glb: 'glTF', bvh: 'HIER', npz: 'PK\u0003\u0004' };
      for (const format of ['glb', 'bvh', 'npz']) {
        const [download] = await Promise.all([
          page.waitForEvent('download'),
          page.evaluate((f) => fallgen.export(f, { download: true }), format),
        ]);
        assert.equal(download.suggestedFilename(), `${s.fileName}.${format}`);
        const file = path.join(dir, download.suggestedFilename());
        await download.saveAs(file);
        const bytes = await readFile(file);
        assert.ok(bytes.length > 1000, `${format}: ${bytes.length} bytes`);
        assert.equal(bytes.subarray(0, 4).toString('latin1'), magic[format]);
        // The very bytes the checks above opened (validator, three.js, fallgen, numpy).
        const exported = bytesOf(await page.evaluate((f) => fallgen.export(f), format));
        assert.ok(Buffer.from(exported).equals(bytes), `${format}: the download is not the export`);
      }
      // A glb downloaded passes the validator too.
      const report = await validator.validateBytes(new Uint8Array(await readFile(path.join(dir, `${s.fileName}.glb`))), { uri: 'x.glb' });
      assert.equal(report.issues.numErrors, 0);
    });

    it('mirror swaps left and right, goes into the link, and twice is the fall again', async () => {
      const before = await page.evaluate(() => fallgen.frames());
      await page.evaluate(() => fallgen.setMirror(true));
      await until(page, () => fallgen.state().mirror && fallgen.frames().rotations[0][0][1] !== undefined, null, 'the mirror');
      await until(page, (b) => JSON.stringify(fallgen.frames().trans) !== b, JSON.stringify(before.trans), 'the mirrored frames');
      const m = await page.evaluate(() => fallgen.frames());
      const s = await page.evaluate(() => fallgen.state());
      assert.ok(s.preset.includes('mirror=1'), s.preset);
      assert.ok(s.fileName.endsWith('_mirrored'), s.fileName);
      const f = Math.floor(before.rotations.length / 2);
      // Left wrist (20) mirrored is the right wrist (21) reflected: (x, -y, -z, w).
      const [x, y, z, w] = before.rotations[f][21];
      assert.deepEqual(m.rotations[f][20], [x, -y, -z, w]);
      assert.equal(m.trans[f][0], -before.trans[f][0]);
      await page.evaluate(() => fallgen.setMirror(false));
      await until(page, () => !fallgen.state().mirror, null, 'no mirror');
      await until(page, (b) => JSON.stringify(fallgen.frames()) === b, JSON.stringify(before), 'the frames as before the mirror');
    });

    it('variations: real generations side by side, and keeping one puts its seeds in the link', async () => {
      await page.evaluate(() => fallgen.setVariations(3));
      await until(page, () => fallgen.state().variations.length === 2, null, 'two variations beside the fall');
      const s = await page.evaluate(() => fallgen.state());
      const seeds = [s.preset.match(/seed=([\d.]+)/)[1], ...s.variations.map((v) => v.seeds.join('.'))];
      assert.equal(new Set(seeds).size, 3, `seeds ${seeds}`);
      await page.evaluate(() => { fallgen.pause(); fallgen.seek(fallgen.state().duration * 0.6); fallgen.redraw(); });
      const drawn = await page.evaluate(() => fallgen.state().framesDrawn);
      await until(page, (d) => fallgen.state().framesDrawn >= d + 2, drawn, 'the row drawn');
      await mkdir(path.join(here, 'out'), { recursive: true });
      await writeFile(path.join(here, 'out', 'variations.png'), await page.screenshot());
      const before = await page.evaluate(() => fallgen.frames());
      await page.evaluate(() => fallgen.keepVariation(2));
      const kept = s.variations[1].seeds.join('.');
      await until(page, (k) => fallgen.state().preset.includes(`seed=${k}`) && !fallgen.state().generating && fallgen.state().clip.source === 'generated', kept, 'the kept variation as the fall');
      const after = await page.evaluate(() => fallgen.frames());
      assert.notDeepEqual(after.rotations, before.rotations, 'the kept variation is another fall');
      const again = await page.evaluate(() => fallgen.state());
      assert.equal(again.variations.length, 2);
      await page.evaluate(() => fallgen.setVariations(1));
      await until(page, () => fallgen.state().variations.length === 0, null, 'the fall alone');
    });

    it('records the whole fall as a WebM that the browser plays, of the fall\'s duration', async (t) => {
      await page.evaluate(() => { fallgen.setSpeed(2); });
      // The frame time while playing (a software renderer draws a frame in a few hundred ms):
      // the video also holds the few frames after the fall's end that show its last pose.
      await page.evaluate(() => fallgen.play());
      const f0 = await page.evaluate(() => fallgen.state().framesDrawn);
      await new Promise((r) => setTimeout(r, 2000));
      const frameS = 2 / Math.max(1, (await page.evaluate(() => fallgen.state().framesDrawn)) - f0);
      const s = await page.evaluate(() => fallgen.state());
      const webm = bytesOf(await page.evaluate(() => fallgen.record()));
      assert.ok(webm.length > 1000, `${webm.length} bytes`);
      assert.deepEqual(Array.from(webm.slice(0, 4)), [0x1a, 0x45, 0xdf, 0xa3], 'an EBML (WebM) header');
      await client.bringToFront();
      const v = await client.evaluate((b) => window.readWebm(b), b64(webm));
      await page.bringToFront();
      const expected = s.duration / 2;
      t.diagnostic(`recording: ${v.duration.toFixed(2)} s (fall ${expected.toFixed(2)} s at 2x, frames of ${(frameS * 1000).toFixed(0)} ms), ${v.frames} frames decoded, ${v.width}x${v.height}`);
      const longest = expected + 6 * frameS + 0.5;
      assert.ok(v.duration > expected * 0.75 && v.duration < longest, `${v.duration} s for a fall of ${expected} s (at most ${longest.toFixed(2)} s with frames of ${frameS.toFixed(2)} s)`);
      // Five frames at least, or as many as the measured frame time lets the fall's length
      // hold (a software renderer on a busy machine draws one in over half a second).
      const fewest = Math.max(2, Math.min(5, Math.floor(expected / frameS)));
      assert.ok(v.frames >= fewest, `${v.frames} frames decoded (at least ${fewest})`);
      assert.ok(v.busiest > 1000, 'the decoded frames show the view, not a blank');
      await mkdir(path.join(here, 'out'), { recursive: true });
      await writeFile(path.join(here, 'out', 'recording-frames.png'), Buffer.from(v.strip.split(',')[1], 'base64'));
      const after = await page.evaluate(() => fallgen.state());
      assert.equal(after.recording, false);
      assert.equal(after.looping, s.looping, 'looping as it was');
      await page.evaluate(() => fallgen.setSpeed(1));
    });

    it('refuses what it cannot export, and keeps the fall', async () => {
      const e = await page.evaluate(() => fallgen.export('fbx').then(() => 'made', (err) => String(err)));
      assert.match(e, /glb, bvh and npz/);
      const s = await page.evaluate(() => fallgen.state());
      assert.equal(s.clip.source, 'generated');
      assert.deepEqual(errors, []);
    });
  });
}
