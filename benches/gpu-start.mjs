// The browser's own start of its GPU side, without the app (not a test): in a new profile, on a
// page that holds only a canvas, how long the first call that needs the GPU process takes
// (WebGPU's requestAdapter, or a WebGL2 context where the browser has no navigator.gpu) and the
// second one after it. Whatever a page asks first pays this start, so no page reaches its first
// frame sooner than it: a floor under the first fall's time that no change to the app can lower.
//   node benches/gpu-start.mjs [visits] [modes, comma-separated: webgl,webgpu]
import { mkdtemp, rm, writeFile } from 'node:fs/promises';
import os from 'node:os';
import path from 'node:path';
import { serve, launchProfile } from '../tests/browser/lib.mjs';

const visits = Number(process.argv[2] ?? 5);
const modes = (process.argv[3] ?? 'webgl,webgpu').split(',');
const root = await mkdtemp(path.join(os.tmpdir(), 'fallgen-gpu-start-'));
await writeFile(path.join(root, 'index.html'), '<!doctype html><canvas id="c" width="64" height="64"></canvas>');

const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
const results = {};
try {
  for (const mode of modes) {
    const runs = [];
    for (let i = 0; i < visits; i++) {
      // A secure context (localhost), as the app's page is: navigator.gpu exists only there.
      const host = await serve(root);
      const context = await launchProfile(mode);
      try {
        const page = await context.newPage();
        await page.goto(host.origin + '/');
        runs.push(await page.evaluate(async () => {
          const t0 = performance.now();
          const adapter = navigator.gpu ? await navigator.gpu.requestAdapter() : null;
          const t1 = performance.now();
          const gl = document.getElementById('c').getContext('webgl2');
          const t2 = performance.now();
          return { adapter: adapter != null, adapterMs: t1 - t0, webgl2: gl != null, webgl2Ms: t2 - t1 };
        }));
      } finally {
        await context.close();
        host.server.close();
      }
    }
    const firstMs = runs.map((r) => r.adapterMs + r.webgl2Ms);
    results[mode] = {
      adapter: runs[0].adapter,
      firstGpuMsMedian: Math.round(median(firstMs)),
      firstGpuMs: firstMs.map(Math.round),
      requestAdapterMs: runs.map((r) => Math.round(r.adapterMs)),
      webgl2ContextMs: runs.map((r) => Math.round(r.webgl2Ms)),
    };
    console.log(mode, JSON.stringify(results[mode]));
  }
} finally {
  await rm(root, { recursive: true, force: true });
}
