// The browser benchmark (not a test): in headless Chromium, for the shipped weights, under a
// WebGL2 and a WebGPU view (the model on the CPU, burn-flex, in both):
// - the time to generate a full fall and to settle it on the body (median of N after warm-up);
// - navigation to the first fall on screen on its body (the page's own `performance.now()`;
//   the median of several first visits, each in a new profile), and when each file it needed
//   had arrived and the app's start-up marks, from the visit of the median;
// - the app's own CPU time per frame while a fall plays (`fallgen.frameCost()`);
// - how generation grows with the fall's length and the falls made at once
//   (`fallgen.benchGrowth()`);
// - opening a long capture: a 4,500-frame BVH at 120 fps (CMU's 131_03 excerpt from
//   tests/fixtures/capture, its frames repeated) from `openFile` to the clip on screen;
// - the bytes a first visit transfers, the offline cache included, counted from what the
//   local static host (tests/browser/lib.mjs: validators and 304s as real hosts send them)
//   answered, each answered file at its size after GNU gzip -9.
// Prints JSON; scripts/bench writes it into docs/bench.json.
//   node benches/browser.mjs [dist] [runs] [modes, comma-separated: webgl,webgpu]
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { readFile } from 'node:fs/promises';
import { fileURLToPath } from 'node:url';
import { serve, launchProfile, MODES } from '../tests/browser/lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const dist = path.resolve(process.argv[2] ?? path.join(here, '..', 'dist'));
const runs = Number(process.argv[3] ?? 30);
const firstVisits = Number(process.env.FIRST_VISITS ?? 5);
const capture = path.join(here, '..', 'tests/fixtures/capture/cmu-131_03-3dsmax.bvh');

// A long capture as a studio records one: the excerpt's header and its 120 frames repeated
// to 4,500 (37.5 s at 120 fps).
async function longCapture(frames = 4500) {
  const text = (await readFile(capture, 'latin1'));
  const at = text.indexOf('MOTION');
  const motion = text.slice(at).split('\n').filter((l) => l.trim());
  const rows = motion.slice(3);
  const out = [];
  for (let i = 0; i < frames; i++) out.push(rows[i % rows.length]);
  return text.slice(0, at) + ['MOTION', `Frames: ${frames}`, motion[2], ...out].join('\n') + '\n';
}

const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s.length ? s[Math.floor(s.length / 2)] : null; };

// One more first visit in a profile of its own: when the first fall was on screen, the app's
// marks and when each file arrived.
async function firstVisit(mode) {
  const host = await serve(dist);
  const context = await launchProfile(mode, { viewport: { width: 1280, height: 720 } });
  try {
    const page = await context.newPage();
    await page.goto(host.origin + '/');
    return await visitTimes(page);
  } finally {
    await context.close();
    host.server.close();
  }
}

async function visitTimes(page) {
  await page.waitForFunction(() => window.fallgen?.state?.().firstFallMs != null, null, { timeout: 180000, polling: 20 });
  const first = await page.evaluate(() => fallgen.state().firstFallMs);
  const arrived = await page.evaluate(() => Object.fromEntries(performance.getEntriesByType('resource')
    .map((e) => [new URL(e.name).pathname, Math.round(e.responseEnd)])));
  // The app's own marks (src/app/generator.rs `mark`): the wasm running, eframe started, the
  // first frame painted, the body in, the model in, the first fall on screen.
  const marks = await page.evaluate(() => Object.fromEntries(performance.getEntriesByType('mark')
    .filter((m) => m.name.startsWith('fallgen:')).map((m) => [m.name.slice(8), Math.round(m.startTime)])));
  return { first, arrived, marks };
}

async function measure(mode) {
  // The first fall's time varies from visit to visit by more than its parts (SwiftShader's
  // threads and the page's share the two cores): more visits, each in a new profile and on a
  // server of its own, one at a time and before the page measured below is open (a page that
  // plays a fall keeps SwiftShader busy).
  const visits = [];
  for (let i = 1; i < firstVisits; i++) visits.push(await firstVisit(mode));
  const host = await serve(dist);
  // A profile on disk, as a visitor's browser has (its HTTP cache holds the wasm for the
  // offline cache to take).
  const context = await launchProfile(mode, { viewport: { width: 1280, height: 720 } });
  try {
    const page = await context.newPage();
    await page.goto(host.origin + '/');
    visits.push(await visitTimes(page));
    // The offline cache fills after the first fall: wait for all of it before counting bytes.
    await page.evaluate(async () => {
      const list = await (await fetch('precache.json?bench')).json();
      await navigator.serviceWorker.ready;
      for (;;) {
        const cache = await caches.open(`fallgen-${list.version}`);
        if ((await cache.keys()).length >= list.files.length) return;
        await new Promise((r) => setTimeout(r, 100));
      }
    });
    // The page's own fetches are those before it registered the service worker (after its
    // first fall); the offline cache's come after.
    const sw = host.log.findIndex((r) => r.path === '/sw.js');
    const beforeCache = sw < 0 ? host.log.length : sw;
    let raw = 0, gzip = 0, requests = 0, notModified = 0, pageGzip = 0;
    const files = {};
    for (const [i, r] of host.log.entries()) {
      requests++;
      if (r.status === 304) { notModified++; continue; }
      if (r.status !== 200 || r.query === '?bench') continue;
      const bytes = await readFile(r.file);
      // GNU gzip -9, as a static host's zlib compresses (Node's own zlib, Chromium's fork,
      // makes the bodies 8% larger).
      const g = execFileSync('gzip', ['-9c', r.file], { maxBuffer: 1 << 28 }).length;
      raw += bytes.length; gzip += g;
      if (i < beforeCache) pageGzip += g;
      const f = files[r.path] ?? { raw: bytes.length, gzip: g, times: 0 };
      f.times++;
      files[r.path] = f;
    }

    const byFirst = [...visits].sort((a, b) => a.first - b.first);
    const { first, arrived, marks } = byFirst[Math.floor(byFirst.length / 2)];

    await page.bringToFront();
    const times = [], computes = [], settles = [], reads = [];
    for (let i = 0; i < runs + 3; i++) {
      // A new seed for every phase: the whole fall is generated each time.
      const a = await page.evaluate((i) => fallgen.generate(`seed=${100 + i}.${200 + i}.${300 + i}`), i);
      if (i >= 3) { times.push(a.ms); computes.push(a.computeMs); settles.push(a.settleMs); reads.push(a.readMs); }
    }
    await page.evaluate(() => { fallgen.setLoop(true); fallgen.play(); fallgen.frameCost(); });
    const frameTimes = await page.evaluate(() => new Promise((done) => {
      const t = []; let last = performance.now();
      const tick = (now) => { t.push(now - last); last = now; if (t.length < 125) requestAnimationFrame(tick); else done(t.slice(5)); };
      requestAnimationFrame(tick);
    }));
    const cost = await page.evaluate(() => fallgen.frameCost());
    const growth = await page.evaluate(() => fallgen.benchGrowth({ runs: 5 }));
    // From `openFile` (the bytes already in the page, as a file picker gives them) to the
    // clip on screen: read, retargeted and drawn.
    const long = Buffer.from(await longCapture(), 'latin1');
    const opens = [];
    for (let i = 0; i < 5; i++) {
      opens.push(await page.evaluate(async ({ bytes, i }) => {
        const name = `capture-${i}.bvh`;
        const data = new Uint8Array(bytes);
        const t0 = performance.now();
        fallgen.openFile({ name, bytes: data });
        for (;;) {
          const c = fallgen.state().clip;
          if (c.name === name) break;
          await new Promise((r) => requestAnimationFrame(r));
        }
        await new Promise((r) => requestAnimationFrame(r));
        return performance.now() - t0;
      }, { bytes: [...long], i }));
    }
    const captureFrames = await page.evaluate(() => fallgen.state().frames);
    return {
      renderer: MODES[mode].backend,
      inference: (await page.evaluate(() => fallgen.backend())).inference,
      generateComputeMs: median(computes),
      generateWallMs: median(times),
      settleMs: median(settles),
      criticReadMs: median(reads),
      firstFallMs: first,
      firstFallVisitsMs: visits.map((v) => Math.round(v.first)),
      arrivedMs: arrived,
      marksMs: marks,
      frameCost: cost,
      frameIntervalMsMedian: median(frameTimes),
      growth,
      captureOpenMs: median(opens),
      captureOpenRunsMs: opens.map((v) => Math.round(v)),
      captureBytes: long.length,
      captureFrames,
      transferred: { raw, gzip, pageGzip, requests, notModified, files },
    };
  } finally {
    await context.close();
    host.server.close();
  }
}

const out = {};
for (const mode of (process.argv[4] ?? 'webgl,webgpu').split(',')) out[mode] = await measure(mode);
console.log(JSON.stringify(out, null, 2));
