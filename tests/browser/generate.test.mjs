// Live generation in the browser: a fall generated at once from the shipped weights, the same
// frames the native decoder makes for the same preset, re-roll and lock, regenerating only
// what changed, presets by URL (broken ones too), offline reload through the service worker,
// a corrupt weights file, generate() calls that overlap (every one answers), no console errors
// and no request to another origin.
import { describe, it, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdir, mkdtemp, readFile, writeFile } from 'node:fs/promises';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { serve, launch, launchProfile, MODES, APP_MODEL, READER, until as waitUntil } from './lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..');
const dist = path.resolve(process.env.FALLGEN_DIST ?? path.join(root, 'dist'));
const targetDir = process.env.CARGO_TARGET_DIR ?? path.join(os.homedir(), '.cache/fallgen/target');
const fallgenBin = process.env.FALLGEN_BIN ?? path.join(targetDir, 'debug', 'fallgen');

const until = (page, predicate, arg, what, timeout = 60000) => waitUntil(page, predicate, arg, what, timeout);

/** Frames the native CLI generates for a preset (the same decoder, burn-flex natively). */
async function nativeFrames(preset) {
  const dir = await mkdtemp(path.join(os.tmpdir(), 'fallgen-'));
  const out = path.join(dir, 'fall.json');
  execFileSync(fallgenBin, ['generate', '--weights', path.join(root, APP_MODEL), preset, '--out', out], { cwd: root });
  return JSON.parse(await readFile(out, 'utf8'));
}

/** The model's motion of frames [from, to): rotations and horizontal root path (settling on
 * the floor, which looks at the whole fall, may only change heights). */
function motion(clip, from, to) {
  return { rotations: clip.rotations.slice(from, to), path: clip.trans.slice(from, to).map((t) => [t[0], t[2]]) };
}

/** Largest difference between two clips' numbers (translations in metres, quaternions). */
function maxDifference(a, b) {
  assert.equal(a.trans.length, b.trans.length, 'frame counts');
  let worst = 0;
  for (let f = 0; f < a.trans.length; f++) {
    for (let k = 0; k < 3; k++) worst = Math.max(worst, Math.abs(a.trans[f][k] - b.trans[f][k]));
    for (let j = 0; j < 24; j++) {
      // q and -q are one rotation.
      const qa = a.rotations[f][j], qb = b.rotations[f][j];
      const sign = qa.reduce((s, x, i) => s + x * qb[i], 0) < 0 ? -1 : 1;
      for (let k = 0; k < 4; k++) worst = Math.max(worst, Math.abs(qa[k] - sign * qb[k]));
    }
  }
  return worst;
}

function watch(page, host, errors, foreign) {
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('request', (r) => {
    const u = r.url();
    if (!u.startsWith(host.origin + '/') && !u.startsWith('data:') && !u.startsWith('blob:')) foreign.push(u);
  });
}

const PRESET = 'impact=head.shot&glitch=stumble.medium&fall=release.back.extended&body=female&seed=7.3.12';

for (const mode of ['webgl', 'webgpu']) {
  describe(`live generation (${MODES[mode].backend} renderer)`, () => {
    let host, browser, context, page;
    const errors = [], foreign = [];
    before(async () => {
      host = await serve(dist);
      browser = await launch(mode);
      context = await browser.newContext({ viewport: { width: 1280, height: 720 } });
      page = await context.newPage();
      watch(page, host, errors, foreign);
      await page.goto(`${host.origin}/#${PRESET}`);
      // firstFallMs is set a frame after the one that drew the fall (its paint then done).
      await until(page, () => fallgen.state().clip.source === 'generated' && fallgen.state().ready && fallgen.state().firstFallMs != null, null, 'the first generated fall', 120000);
    });
    after(async () => {
      await browser?.close();
      host?.server.close();
    });

    it('opens on a generated fall from the link, on the CPU backend', async () => {
      const s = await page.evaluate(() => fallgen.state());
      assert.equal(s.model, 'ready');
      assert.equal(s.body, 'female');
      assert.ok(s.clip.settled, 'the fall is settled on the body once it is in');
      assert.equal(s.clip.phases.length, 3);
      assert.ok(s.clip.phases[0].labels.includes('location=head') && s.clip.phases[1].labels.includes('glitch=stumble'));
      assert.ok(s.preset.includes('seed=7.3.12'), s.preset);
      assert.ok(s.firstFallMs > 0);
      // The side panel's words wait for the first fall (2 s at most after navigation:
      // `WORDS_WAIT_MS` in src/app/mod.rs) and are never laid out in the frame that draws it.
      await until(page, () => fallgen.state().wordsFrame != null, null, "the side panel's words");
      const words = await page.evaluate(() => fallgen.state());
      assert.notEqual(words.wordsFrame, words.firstFallFrame);
      if (words.firstFallMs < 2000) assert.equal(words.wordsFrame, words.firstFallFrame + 1, JSON.stringify(words));
      // The body and the model were read before the first fall was drawn, while eframe
      // started (`loader::start_early`), the critic only once it was on screen.
      await until(page, () => performance.getEntriesByName('fallgen:critic-read').length > 0, null, 'the critic read');
      const at = await page.evaluate(() => Object.fromEntries(performance.getEntriesByType('mark').map((m) => [m.name, m.startTime])));
      for (const m of ['body-read', 'model-read']) assert.ok(at[`fallgen:${m}`] < at['fallgen:first-fall'], JSON.stringify(at));
      assert.ok(at['fallgen:critic-read'] >= at['fallgen:first-fall'], JSON.stringify(at));
      // What reads the phases is the positions reader, not a critic the model trained against.
      const fetched = await page.evaluate(() => performance.getEntriesByType('resource').map((e) => new URL(e.name).pathname));
      assert.ok(fetched.includes(`/${READER}.bin`) && !fetched.includes('/weights/critic.bin'), fetched.join(' '));
      const b = await page.evaluate(() => fallgen.backend());
      // SwiftShader is a software adapter: the model runs on the CPU either way.
      assert.equal(b.inference, 'CPU (burn-flex)');
      assert.equal(b.renderer, MODES[mode].backend);
      // A picture of the app with its score, mid-fall, for the docs (docs/app.png is copied
      // from it).
      await page.evaluate(() => { fallgen.pause(); fallgen.seek(fallgen.state().duration * 0.7); fallgen.setCamera({ yaw: 0.9, pitch: 0.25, distance: 4.4 }); fallgen.redraw(); });
      const drawn = await page.evaluate(() => fallgen.state().framesDrawn);
      await until(page, (d) => fallgen.state().framesDrawn >= d + 2, drawn, 'the picture');
      await mkdir(path.join(here, 'out'), { recursive: true });
      await writeFile(path.join(here, 'out', `app-${mode}.png`), await page.screenshot());
    });

    it('generates the frames the native decoder generates for the same preset', async (t) => {
      const browserFrames = await page.evaluate(() => fallgen.frames());
      const native = await nativeFrames(PRESET);
      assert.deepEqual(browserFrames.phases, native.phases);
      const d = maxDifference(browserFrames, native);
      t.diagnostic(`CPU in the page against native burn-flex: largest difference ${d.toExponential(2)}`);
      assert.ok(d < 1e-3, `browser and native differ by up to ${d}`);
    });

    it('regenerates only the phase that changed and the ones after it, keeping the playhead in proportion', async () => {
      const before = await page.evaluate(() => fallgen.frames());
      await page.evaluate(() => { fallgen.pause(); });
      const s0 = await page.evaluate(() => fallgen.state());
      await page.evaluate((t) => fallgen.seek(t), s0.duration * 0.5);
      const answer = await page.evaluate(() => fallgen.generate('glitch=spin.fast'));
      assert.deepEqual(answer.phases, [1, 2], JSON.stringify(answer));
      assert.ok(answer.ms >= 0 && answer.phaseMs.length === 2);
      const after = await page.evaluate(() => fallgen.frames());
      const impactEnd = before.phases[0][1];
      assert.deepEqual(motion(after, 0, impactEnd), motion(before, 0, impactEnd), 'the impact is kept');
      assert.notDeepEqual(after.rotations.slice(impactEnd), before.rotations.slice(impactEnd));
      const s1 = await page.evaluate(() => fallgen.state());
      assert.ok(Math.abs(s1.time / s1.duration - 0.5) < 0.02, `playhead at ${s1.time} of ${s1.duration}`);
    });

    it('reads each phase with the critic beside the words asked for, and keeps the best of several candidates', async () => {
      await until(page, () => fallgen.state().reading.length === 3 && !fallgen.state().generating, null, 'the critic\'s reading');
      const words = 'impact=torso.prick&glitch=shake.fast&fall=suspend.back.crumpled&seed=5.6.7';
      const plain = await page.evaluate((w) => fallgen.generate(w), words);
      assert.equal(plain.reading.length, 3, JSON.stringify(plain));
      const s = await page.evaluate(() => fallgen.state());
      assert.deepEqual(s.reading.map((r) => r.phase), ['impact', 'glitch', 'fall']);
      assert.deepEqual(s.reading.map((r) => r.asked), [['torso', 'prick'], ['shake', 'fast'], ['suspend', 'back', 'crumpled']]);
      for (const r of s.reading) {
        assert.equal(r.read.length, r.asked.length);
        assert.ok(r.confidence.every((c) => c >= 0 && c <= 1), JSON.stringify(r));
        assert.equal(r.asAsked, r.read.every((v, i) => v === r.asked[i]));
      }
      // Four candidates a phase: the impact (which starts from the same pose either way) reads
      // at least as surely as the plain draw, and the link says how the fall was made.
      const picked = await page.evaluate((w) => fallgen.generate(`${w}&pick=4`), words);
      assert.ok(picked.preset.includes('pick=4'), picked.preset);
      const sure = (r) => r.confidence.reduce((a, b) => a * b, 1);
      assert.ok(sure(picked.reading[0]) >= sure(plain.reading[0]) - 1e-6, `${JSON.stringify(picked.reading[0])} vs ${JSON.stringify(plain.reading[0])}`);
      assert.equal((await page.evaluate(() => fallgen.state())).pick, 4);
      await page.evaluate(() => fallgen.generate('pick=1'));
      // A dataset trial on screen is not read as generated.
      await page.evaluate(() => fallgen.loadTrial('trial_003'));
      await until(page, () => fallgen.state().clip.source === 'synthetic', null, 'the trial');
      assert.deepEqual((await page.evaluate(() => fallgen.state())).reading, []);
      await page.evaluate((w) => fallgen.generate(w), PRESET);
    });

    it('re-rolls the unlocked phases and keeps the locked one', async () => {
      await page.evaluate(() => fallgen.setLock({ phase: 0, locked: true }));
      const seedsBefore = (await page.evaluate(() => fallgen.getPreset())).match(/seed=([\d.]+)/)[1].split('.');
      const framesBefore = await page.evaluate(() => fallgen.frames());
      await page.evaluate(() => fallgen.reroll());
      await until(page, (s) => !fallgen.state().generating && !fallgen.getPreset().includes(`seed=${s}`), seedsBefore.join('.'), 'the re-roll');
      const seedsAfter = (await page.evaluate(() => fallgen.getPreset())).match(/seed=([\d.]+)/)[1].split('.');
      assert.equal(seedsAfter[0], seedsBefore[0], 'the locked impact keeps its seed');
      assert.notDeepEqual(seedsAfter.slice(1), seedsBefore.slice(1));
      await until(page, () => !fallgen.state().generating, null, 'the new fall');
      const framesAfter = await page.evaluate(() => fallgen.frames());
      const impactEnd = framesBefore.phases[0][1];
      assert.deepEqual(motion(framesAfter, 0, impactEnd), motion(framesBefore, 0, impactEnd), 'the locked impact is kept');
      // Surprise keeps the locked phase's words too.
      const impactWords = (await page.evaluate(() => fallgen.getPreset())).match(/impact=[^&]+/)[0];
      await page.evaluate(() => fallgen.surprise());
      await until(page, () => !fallgen.state().generating, null, 'the surprise');
      assert.ok((await page.evaluate(() => fallgen.getPreset())).includes(impactWords));
      await page.evaluate(() => fallgen.setLock({ phase: 0, locked: false }));
    });

    it('a copied link reopens the same fall in a new browser context', async () => {
      await page.evaluate(() => fallgen.generate('impact=legs.push&glitch=shake.slow&fall=hinge.front.crumpled&seed=21.22.23&dur=0.8,auto,auto'));
      await page.evaluate(() => fallgen.copyLink());
      await until(page, () => fallgen.lastLink().includes('seed=21.22.23'), null, 'the link');
      const link = await page.evaluate(() => fallgen.lastLink());
      const mine = await page.evaluate(() => fallgen.frames());
      const other = await browser.newContext({ viewport: { width: 1280, height: 720 } });
      const p2 = await other.newPage();
      watch(p2, host, errors, foreign);
      await p2.goto(link);
      // The fall may be made before its body is in, and plays unsettled until then.
      await until(p2, () => fallgen.state().clip.source === 'generated' && fallgen.state().clip.settled && !fallgen.state().generating, null, 'the shared fall', 120000);
      const theirs = await p2.evaluate(() => fallgen.frames());
      assert.equal(maxDifference(mine, theirs), 0, 'the same frames');
      assert.equal(await p2.evaluate(() => fallgen.getPreset()), await page.evaluate(() => fallgen.getPreset()));
      await other.close();
    });

    if (mode === 'webgpu') {
      it('runs the model on the CPU in the build as served, and says so when WebGPU is asked for', async () => {
        const b = await page.evaluate(() => fallgen.backend());
        if (b.gpuInference) return;
        assert.ok(b.webgpu, 'the view runs on WebGPU');
        await page.evaluate(() => fallgen.setInference('webgpu'));
        await until(page, () => fallgen.state().notices.some((n) => n.includes('runs the model on the CPU')), null, 'the notice');
        assert.equal((await page.evaluate(() => fallgen.backend())).inference, 'CPU (burn-flex)');
        await page.evaluate(() => fallgen.setInference('auto'));
      });

      // Runs on a build made with `trunk build --features wgpu,test-hooks` (FALLGEN_DIST names
      // it); the build as served has no WebGPU inference (the README's "Speed and size").
      it('runs the model on WebGPU when asked, within float tolerance of the native decoder, and back on the CPU', async (t) => {
        if (!(await page.evaluate(() => fallgen.backend())).gpuInference) {
          t.skip('this build has no WebGPU inference (built without the wgpu feature)');
          return;
        }
        // SwiftShader is a software adapter, which "auto" leaves to the CPU; ?inference=webgpu
        // makes the page use it (burn-wgpu on the page's own device), as a user's pick would.
        const p2 = await context.newPage();
        watch(p2, host, errors, foreign);
        await p2.goto(`${host.origin}/?inference=webgpu#${PRESET}`);
        await until(p2, () => fallgen.state().clip.source === 'generated', null, 'a fall made on WebGPU', 180000);
        const b = await p2.evaluate(() => fallgen.backend());
        assert.ok(b.inference.startsWith('WebGPU (burn-wgpu'), JSON.stringify(b));
        assert.equal(b.choice, 'webgpu');
        assert.equal(b.webgpu.software, true);
        const native = await nativeFrames(PRESET);
        const onGpu = await p2.evaluate(() => fallgen.frames());
        assert.deepEqual(onGpu.phases, native.phases);
        const d = maxDifference(onGpu, native);
        t.diagnostic(`WebGPU (${b.webgpu.adapter}) against native burn-flex: largest difference ${d.toExponential(2)}`);
        assert.ok(d < 1e-2, `WebGPU and native differ by up to ${d}`);
        // A change regenerates on the GPU too, and the answer says where it ran.
        const answer = await p2.evaluate(() => fallgen.generate('glitch=flail.slow'));
        assert.ok(answer.inference.startsWith('WebGPU'), JSON.stringify(answer));
        assert.deepEqual(answer.phases, [1, 2]);
        // Back to the CPU: the whole fall is made again there, as natively.
        await p2.evaluate(() => fallgen.generate(`glitch=stumble.medium`));
        await p2.evaluate(() => fallgen.setInference('cpu'));
        await until(p2, () => fallgen.backend().inference === 'CPU (burn-flex)' && !fallgen.state().generating, null, 'the CPU again');
        await p2.evaluate(() => fallgen.redraw());
        await until(p2, () => !fallgen.state().generating, null, 'the fall on the CPU');
        const onCpu = await p2.evaluate(() => fallgen.frames());
        assert.ok(maxDifference(onCpu, native) < 1e-3, 'the CPU fall is the native one');
        await p2.close();
      });
    } else {
      it('has no WebGPU to run the model on, says so when asked, and keeps the CPU', async () => {
        const b = await page.evaluate(() => fallgen.backend());
        assert.equal(b.webgpu, null);
        await page.evaluate(() => fallgen.setInference('webgpu'));
        await until(page, () => fallgen.state().notices.some((n) => n.includes('no WebGPU')), null, 'the notice');
        assert.equal((await page.evaluate(() => fallgen.backend())).inference, 'CPU (burn-flex)');
        await page.evaluate(() => fallgen.setInference('auto'));
      });
    }

    it('logs no console errors and asks no other origin', () => {
      assert.deepEqual(errors, []);
      assert.deepEqual(foreign, []);
    });
  });
}

describe('presets and files that are broken', () => {
  let host, browser;
  before(async () => {
    host = await serve(dist);
    browser = await launch('webgl');
  });
  after(async () => {
    await browser?.close();
    host?.server.close();
  });

  it('a malformed link names what it ignored or brought to a limit, and applies the rest', async () => {
    const page = await (await browser.newContext()).newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    await page.goto(`${host.origin}/#impact=head.wobble&body=robot&glitch=spin&seed=5.x.9&dur=99,auto,auto&zoom&speed=0.5&speed=2&cam=30,170,4`);
    await until(page, () => fallgen.state().clip.source === 'generated', null, 'a fall despite the link', 120000);
    const s = await page.evaluate(() => fallgen.state());
    const notice = s.notices.join(' ');
    for (const word of ['wobble', 'robot', "'x'", 'zoom', "speed is given twice ('0.5', then '2')",
      "dur for the impact phase '99' is past the limit (0.2 to 6 s): 6 s is used",
      "cam pitch '170' is past the limit (-11 to 83 degrees): 83 degrees is used"]) {
      assert.ok(notice.includes(word), `the notice names ${word}: ${notice}`);
    }
    assert.equal(s.speed, 2);
    assert.ok(s.preset.includes('dur=6,auto,auto'), s.preset);
    assert.ok(s.preset.includes('cam=30,83,4'), s.preset);
    assert.ok(s.preset.includes('glitch=spin'), s.preset);
    assert.ok(s.preset.includes('seed=5.2.9'), s.preset);
    assert.equal(s.body, 'male');
    assert.deepEqual(errors, []);
  });

  it('a corrupt weights file is named, and the viewer still plays', async () => {
    // Requests a service worker answers are not routed: keep it out of this one.
    const page = await (await browser.newContext({ serviceWorkers: 'block' })).newPage();
    await page.route(`**/${APP_MODEL}.bin`, (route) => route.fulfill({ status: 200, body: Buffer.from('not weights at all') }));
    await page.goto(`${host.origin}/`);
    await until(page, () => fallgen.state().model === 'failed' && fallgen.state().ready, null, 'the failure to be reported');
    const s = await page.evaluate(() => fallgen.state());
    assert.ok(s.notices.some((n) => n.includes(`${APP_MODEL}.bin`)), s.notices.join(' | '));
    assert.equal(s.clip.source, 'keyframed');
    assert.equal((await page.evaluate(() => fallgen.backend())).inference, 'none (the model did not load)');
    const answer = await page.evaluate(() => fallgen.generate('impact=head.shot'));
    assert.ok(answer.error.includes(`${APP_MODEL}.bin`), JSON.stringify(answer));
  });
});

describe('generate() calls that overlap', () => {
  let host, browser;
  before(async () => {
    host = await serve(dist);
    browser = await launch('webgl');
  });
  after(async () => {
    await browser?.close();
    host?.server.close();
  });

  /** Settles every promise or gives up after `ms`: a call that never answers is a failure. */
  async function settleAll(page, presets, ms) {
    return page.evaluate(async ([list, ms]) => {
      const timeout = new Promise((r) => setTimeout(() => r('never answered'), ms));
      return Promise.all(list.map((p) => Promise.race([fallgen.generate(p), timeout])));
    }, [presets, ms]);
  }

  it('three calls fired together all answer: the last with its fall, the others with theirs or as replaced', async () => {
    const page = await (await browser.newContext()).newPage();
    await page.goto(`${host.origin}/`);
    await until(page, () => fallgen.state().model === 'ready' && !fallgen.state().generating, null, 'the model', 120000);
    const presets = ['glitch=spin&seed=1.1.1', 'glitch=flail&seed=2.2.2', 'glitch=shake&seed=3.3.3'];
    const answers = await settleAll(page, presets, 30000);
    for (const a of answers) assert.notEqual(a, 'never answered', JSON.stringify(answers));
    const last = answers[2];
    assert.ok(last.frames > 0 && last.preset.includes('glitch=shake') && last.preset.includes('seed=3.3.3'), JSON.stringify(last));
    for (const a of answers.slice(0, 2)) {
      assert.ok(a.frames > 0 || (a.superseded === true && a.by > 0 && typeof a.error === 'string'), JSON.stringify(a));
    }
    assert.ok(answers.slice(0, 2).some((a) => a.superseded), 'a call fired at once is replaced by the next');
    await until(page, () => !fallgen.state().generating, null, 'the last fall');
    assert.ok((await page.evaluate(() => fallgen.state())).preset.includes('glitch=shake'));
  });

  it('calls made while the page is still loading wait for the model', async () => {
    const page = await (await browser.newContext()).newPage();
    await page.goto(`${host.origin}/#seed=4.4.4`);
    // As soon as the API exists: the model has not arrived yet.
    await until(page, () => typeof window.fallgen?.generate === 'function', null, 'the API');
    const answers = await settleAll(page, ['glitch=stutter&seed=5.5.5', 'glitch=freeze&seed=6.6.6'], 120000);
    for (const a of answers) assert.notEqual(a, 'never answered', JSON.stringify(answers));
    assert.ok(answers[1].frames > 0 && answers[1].preset.includes('glitch=freeze'), JSON.stringify(answers[1]));
    assert.ok(answers[0].frames > 0 || answers[0].superseded === true, JSON.stringify(answers[0]));
    const s = await page.evaluate(() => fallgen.state());
    assert.equal(s.clip.source, 'generated');
  });
});

describe('offline', () => {
  it('after one visit the app reloads and generates with the network off', async () => {
    const host = await serve(dist);
    const context = await launchProfile('webgl');
    try {
      const page = await context.newPage();
      const errors = [];
      page.on('pageerror', (e) => errors.push(String(e)));
      await page.goto(`${host.origin}/#glitch=flail&seed=3.3.3`);
      await until(page, () => fallgen.state().clip.source === 'generated', null, 'the first fall', 120000);
      // The service worker has cached this build.
      await page.evaluate(async () => { await navigator.serviceWorker.ready; });
      const cached = await page.evaluate(async () => {
        const keys = await caches.keys();
        const c = await caches.open(keys.find((k) => k.startsWith('fallgen-')));
        return (await c.keys()).map((r) => new URL(r.url).pathname);
      });
      assert.ok(cached.some((p) => p.endsWith('.wasm')) && cached.some((p) => p.endsWith(`${APP_MODEL}.bin`)), cached.join(' '));
      // Filling the cache downloaded nothing twice: the worker took what the page had fetched
      // from the HTTP cache (a 304 at most), and fetched only what the page had not.
      const bodies = new Map();
      for (const r of host.log) if (r.status === 200) bodies.set(r.path, (bodies.get(r.path) ?? 0) + 1);
      const twice = [...bodies].filter(([, n]) => n > 1);
      assert.deepEqual(twice, [], `downloaded more than once: ${JSON.stringify(twice)}`);
      assert.ok(host.log.some((r) => r.status === 304), 'the worker revalidated what the page had');
      assert.ok(bodies.has('/bodies/female.glb'), 'the body the page did not show is cached too');
      const first = await page.evaluate(() => fallgen.frames());
      await context.setOffline(true);
      await page.reload();
      await until(page, () => fallgen.state().clip.source === 'generated' && fallgen.state().ready, null, 'the fall offline', 120000);
      const again = await page.evaluate(() => fallgen.frames());
      assert.equal(maxDifference(first, again), 0);
      await page.evaluate(() => fallgen.generate('fall=surrender'));
      assert.equal((await page.evaluate(() => fallgen.state())).model, 'ready');
      assert.deepEqual(errors, []);
    } finally {
      await context.close();
      host.server.close();
    }
  });
});
