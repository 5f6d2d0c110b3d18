// Where a first visit's time goes (not a test): one visit in a fresh browser, recorded with
// Chromium's tracing (its threads and processes) and V8's sampling profiler, then summed per
// stretch of the start-up the app marks: navigation to the wasm running, to eframe started, to
// the first frame painted. Prints, for each stretch, how busy each thread was and, for the
// page's main thread, the functions it spent the most samples in (wasm functions are named
// only in a build that keeps their names: docs/first-visit-profile.md says how to make one).
//   node benches/start-trace.mjs [dist] [webgl|webgpu] [trace.json]
//   node benches/start-trace.mjs trace.json      (a trace recorded before, read again)
import path from 'node:path';
import fs from 'node:fs';
import { fileURLToPath } from 'node:url';
import { serve, launch } from '../tests/browser/lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const again = process.argv[2]?.endsWith('.json');
const dist = path.resolve(again ? '' : process.argv[2] ?? path.join(here, '..', 'dist'));
const mode = process.argv[3] ?? 'webgpu';
const out = again ? process.argv[2] : process.argv[4] ?? path.join(fs.mkdtempSync('/tmp/fallgen-trace-'), `${mode}.json`);

if (!again) await record();

async function record() {
  const host = await serve(dist);
  const browser = await launch(mode);
  try {
  await browser.startTracing(undefined, {
    path: out,
    categories: ['devtools.timeline', 'toplevel', 'gpu', 'v8.execute', 'blink.user_timing', 'v8.wasm',
      'disabled-by-default-devtools.timeline', 'disabled-by-default-v8.cpu_profiler'],
  });
  const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
  await page.goto(host.origin + '/');
  await page.waitForFunction(() => window.fallgen?.state?.().firstFallMs != null, null, { timeout: 120000, polling: 20 });
  await browser.stopTracing();
  } finally {
    await browser.close();
    host.server.close();
  }
}

const trace = JSON.parse(fs.readFileSync(out, 'utf8'));
const events = Array.isArray(trace) ? trace : trace.traceEvents;
const threadName = new Map();
const processName = new Map();
for (const e of events) {
  if (e.ph !== 'M') continue;
  if (e.name === 'thread_name') threadName.set(`${e.pid}/${e.tid}`, e.args.name);
  if (e.name === 'process_name') processName.set(e.pid, e.args.name);
}
const marks = new Map();
for (const e of events) if (e.name?.startsWith('fallgen:') && !marks.has(e.name.slice(8))) marks.set(e.name.slice(8), e.ts);
const t0 = Math.min(...events.filter((e) => e.name === 'navigationStart').map((e) => e.ts));
const ms = (ts) => (ts - t0) / 1000;
const stretches = [['navigation', t0, marks.get('wasm')], ['the wasm running', marks.get('wasm'), marks.get('start')],
  ['eframe started', marks.get('start'), marks.get('first-paint')]];
console.log(again ? `the trace ${out}` : `${mode}, ${dist}; trace in ${out}`);
console.log('marks (ms after navigation):', Object.fromEntries([...marks].map(([k, v]) => [k, Math.round(ms(v))])));

// The page's main thread: the renderer's main thread that ran the app's marks.
const markEvent = events.find((e) => e.name === 'fallgen:start');
const mainKey = markEvent ? `${markEvent.pid}/${markEvent.tid}` : null;
const TASKS = new Set(['RunTask', 'ThreadControllerImpl::RunTask', 'ThreadPool_RunTask']);

// Samples of V8's profiler: nodes (call frames, parents) and sample times, per profile.
const nodes = new Map();
const starts = new Map();
const samples = [];
for (const e of events) if (e.name === 'Profile') starts.set(`${e.pid}/${e.id}`, e.args.data.startTime);
for (const e of events) {
  if (e.name !== 'ProfileChunk') continue;
  const key = `${e.pid}/${e.id}`;
  const data = e.args.data;
  for (const n of data.cpuProfile?.nodes ?? []) nodes.set(`${key}/${n.id}`, { frame: n.callFrame, parent: n.parent == null ? null : `${key}/${n.parent}` });
  // The renderer's profile is its main thread's (workers run no JavaScript here).
  if (!data.timeDeltas || !starts.has(key) || e.pid !== markEvent?.pid) continue;
  let t = starts.get(key);
  (data.cpuProfile?.samples ?? []).forEach((id, i) => {
    t += data.timeDeltas[i];
    starts.set(key, t);
    samples.push({ node: `${key}/${id}`, ts: t });
  });
}

for (const [label, from, to] of stretches) {
  if (from == null || to == null) continue;
  console.log(`\n${label} -> next mark: ${Math.round(ms(from))}-${Math.round(ms(to))} ms (${Math.round((to - from) / 1000)} ms)`);
  // Each thread's busy time: the union of its tasks (they nest), clipped to the stretch.
  const spans = new Map();
  for (const e of events) {
    if (e.ph !== 'X' || !TASKS.has(e.name)) continue;
    const [a, b] = [Math.max(e.ts, from), Math.min(e.ts + e.dur, to)];
    if (b <= a) continue;
    const k = `${e.pid}/${e.tid}`;
    if (!spans.has(k)) spans.set(k, []);
    spans.get(k).push([a, b]);
  }
  const busy = new Map();
  for (const [k, list] of spans) {
    list.sort((x, y) => x[0] - y[0]);
    let [total, end] = [0, -Infinity];
    for (const [a, b] of list) {
      if (b <= end) continue;
      total += b - Math.max(a, end);
      end = b;
    }
    const pid = Number(k.split('/')[0]);
    const name = `${processName.get(pid) ?? pid} / ${threadName.get(k) ?? k}${k === mainKey ? ' (the page)' : ''}`;
    const [sum, n] = busy.get(name) ?? [0, 0];
    busy.set(name, [sum + total / 1000, n + 1]);
  }
  for (const [name, [v, n]] of [...busy].sort((a, b) => b[1][0] - a[1][0]).slice(0, 8)) {
    console.log(`  ${String(Math.round(v)).padStart(5)} ms busy  ${name}${n > 1 ? ` (${n} threads)` : ''}`);
  }
  const within = samples.filter((s) => s.ts >= from && s.ts <= to);
  if (!within.length) continue;
  const inclusive = new Map();
  for (const s of within) {
    const seen = new Set();
    for (let k = s.node; k && nodes.has(k); k = nodes.get(k).parent) {
      const f = nodes.get(k).frame.functionName || '(anonymous)';
      if (seen.has(f)) continue;
      seen.add(f);
      inclusive.set(f, (inclusive.get(f) ?? 0) + 1);
    }
  }
  console.log(`  the page's main thread, ${within.length} samples; the most inclusive (share of samples):`);
  const skip = new Set(['(root)', 'js-to-wasm', 'real', '(anonymous)', '(program)', '(idle)']);
  const top = [...inclusive].filter(([f]) => !skip.has(f) && !/^wasm_bindgen|closures|FnOnce|vtable/.test(f))
    .sort((a, b) => b[1] - a[1]).slice(0, 25);
  for (const [f, n] of top) console.log(`  ${(100 * n / within.length).toFixed(0).padStart(4)}%  ${f.replace(/::h[0-9a-f]{16}$/, '').slice(0, 110)}`);
}
