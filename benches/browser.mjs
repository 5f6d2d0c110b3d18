// The browser benchmark (not a test): in headless Chromium, for the shipped weights, the time
// to generate a full fall (median of N after warm-up), the time from navigation to the first
// fall shown, the frame time while a fall plays, and the bytes the first visit transfers
// (raw and gzip): the model on the CPU under a WebGL2 and a WebGPU view, and on WebGPU.
// Prints JSON; scripts/bench writes it to docs/bench.json for the README's table.
//   node benches/browser.mjs [dist] [runs]
import path from 'node:path';
import zlib from 'node:zlib';
import { readFile } from 'node:fs/promises';
import { fileURLToPath } from 'node:url';
import { serve, launch, MODES } from '../tests/browser/lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const dist = path.resolve(process.argv[2] ?? path.join(here, '..', 'dist'));
const runs = Number(process.argv[3] ?? 30);
const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s.length ? s[Math.floor(s.length / 2)] : null; };
const pct = (xs, p) => { const s = [...xs].sort((a, b) => a - b); return s.length ? s[Math.min(s.length - 1, Math.floor(s.length * p))] : null; };

async function measure(mode, query = '') {
  const host = await serve(dist);
  const browser = await launch(mode);
  try {
    const context = await browser.newContext({ viewport: { width: 1280, height: 720 }, serviceWorkers: 'block' });
    const page = await context.newPage();
    const fetched = new Map();
    page.on('response', (r) => { const u = new URL(r.url()); if (u.origin === host.origin) fetched.set(u.pathname, r.status()); });
    await page.goto(host.origin + '/' + query);
    await page.waitForFunction(() => window.fallgen?.state?.().clip.source === 'generated', null, { timeout: 180000, polling: 20 });
    const first = await page.evaluate(() => fallgen.state().firstFallMs);
    const times = [], computes = [];
    for (let i = 0; i < runs + 3; i++) {
      // A new seed for every phase: the whole fall is generated each time.
      const a = await page.evaluate((i) => fallgen.generate(`seed=${100 + i}.${200 + i}.${300 + i}`), i);
      if (i >= 3) { times.push(a.ms); computes.push(a.computeMs); }
    }
    await page.evaluate(() => { fallgen.setLoop(true); fallgen.play(); });
    const frames = await page.evaluate(() => new Promise((done) => {
      const t = []; let last = performance.now();
      const tick = (now) => { t.push(now - last); last = now; if (t.length < 120) requestAnimationFrame(tick); else done(t.slice(5)); };
      requestAnimationFrame(tick);
    }));
    let raw = 0, gz = 0;
    const files = {};
    for (const [p, status] of fetched) {
      if (status !== 200) continue;
      const file = path.join(dist, decodeURIComponent(p === '/' ? '/index.html' : p));
      const bytes = await readFile(file).catch(() => null);
      if (!bytes) continue;
      const g = zlib.gzipSync(bytes, { level: 9 }).length;
      raw += bytes.length; gz += g;
      files[p] = { raw: bytes.length, gzip: g };
    }
    return {
      renderer: MODES[mode].backend,
      inference: (await page.evaluate(() => fallgen.backend())).inference,
      generateComputeMs: median(computes),
      generateWallMs: median(times),
      firstFallMs: first,
      frameMsMedian: median(frames),
      frameMsP95: pct(frames, 0.95),
      transferred: { raw, gzip: gz, files },
    };
  } finally {
    await browser.close();
    host.server.close();
  }
}

const out = {};
for (const mode of ['webgl', 'webgpu']) out[mode] = await measure(mode);
// The model on WebGPU (burn-wgpu), asked for: here the adapter is SwiftShader, a software
// one, so these numbers say the path works, not how fast a GPU is.
out['webgpu-inference'] = await measure('webgpu', '?inference=webgpu');
console.log(JSON.stringify(out, null, 2));
