// Where a first visit's main-thread time goes (not a test): a V8 CPU profile of the page from
// navigation to the first fall on screen, its self time summed by function and a 100 ms
// timeline, with the app's start-up marks. The served wasm has no function names: for names,
// profile a dist whose wasm was made again with them (wasm-bindgen on the cargo output, then
// wasm-opt with tools/web/wasm-opt.flags and -g, as scripts/size does).
// Time the page spends waiting (for the GPU process, the network, the next frame) shows as
// "(idle)" or "(program)".
//   node benches/start-profile.mjs [dist] [mode: webgl|webgpu] [top]
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { serve, launchProfile } from '../tests/browser/lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const dist = path.resolve(process.argv[2] ?? path.join(here, '..', 'dist'));
const mode = process.argv[3] ?? 'webgl';
const top = Number(process.argv[4] ?? 30);

const host = await serve(dist);
const context = await launchProfile(mode, { viewport: { width: 1280, height: 720 } });
try {
  const page = await context.newPage();
  const cdp = await context.newCDPSession(page);
  await cdp.send('Profiler.enable');
  await cdp.send('Profiler.setSamplingInterval', { interval: 200 });
  await cdp.send('Profiler.start');
  await page.goto(host.origin + '/');
  await page.waitForFunction(() => window.fallgen?.state?.().firstFallMs != null, null, { timeout: 180000, polling: 20 });
  const { profile } = await cdp.send('Profiler.stop');
  const marks = await page.evaluate(() => Object.fromEntries(performance.getEntriesByType('mark')
    .filter((m) => m.name.startsWith('fallgen:')).map((m) => [m.name.slice(8), Math.round(m.startTime)])));
  console.log(mode, 'first fall', Math.round(await page.evaluate(() => fallgen.state().firstFallMs)), 'ms', JSON.stringify(marks));
  // Self time a node: the samples that landed on it, times their intervals.
  const byId = new Map(profile.nodes.map((n) => [n.id, n]));
  const self = new Map();
  profile.samples.forEach((id, i) => {
    const n = byId.get(id);
    const key = `${n.callFrame.functionName || '(anonymous)'} ${n.callFrame.url ? path.basename(n.callFrame.url) : ''}`.trim();
    self.set(key, (self.get(key) ?? 0) + (profile.timeDeltas[i] ?? 0) / 1000);
  });
  const total = [...self.values()].reduce((a, b) => a + b, 0);
  console.log(`profiled ${Math.round(total)} ms; self time by function:`);
  for (const [k, ms] of [...self].sort((a, b) => b[1] - a[1]).slice(0, top)) {
    console.log(`${ms.toFixed(1).padStart(8)} ms  ${k}`);
  }
  // Where the waiting is: each 100 ms of the profile, the busy share and its busiest function.
  // The profile starts just before navigation (the marks are against navigation).
  const bins = [];
  let t = 0;
  profile.samples.forEach((id, i) => {
    t += (profile.timeDeltas[i] ?? 0) / 1000;
    const b = Math.floor(t / 100);
    bins[b] ??= { busy: 0, all: 0, fns: new Map() };
    const dt = (profile.timeDeltas[i] ?? 0) / 1000;
    const name = byId.get(id).callFrame.functionName || '(anonymous)';
    bins[b].all += dt;
    if (name !== '(idle)') {
      bins[b].busy += dt;
      bins[b].fns.set(name, (bins[b].fns.get(name) ?? 0) + dt);
    }
  });
  console.log('each 100 ms from the profile start: busy share, its three busiest functions');
  const short = (f) => f.replace(/::h[0-9a-f]{16}$/, '').slice(-70);
  bins.forEach((b, i) => {
    if (!b) return;
    const fns = [...b.fns].sort((x, y) => y[1] - x[1]).slice(0, 3).map(([f, ms]) => `${short(f)} ${ms.toFixed(0)}`);
    console.log(`${String(i * 100).padStart(6)} ms  ${(b.busy / Math.max(b.all, 1e-9) * 100).toFixed(0).padStart(3)}%  ${fns.join(' | ')}`);
  });
} finally {
  await context.close();
  host.server.close();
}
