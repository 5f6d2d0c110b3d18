// Shared pieces of the browser tests: a static server for dist/, Chromium launch flags, PNG
// decoding and pixel measures.
import http from 'node:http';
import { readFileSync } from 'node:fs';
import { mkdtemp, readFile, rm, stat } from 'node:fs/promises';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { PNG } from 'pngjs';
import { chromium } from 'playwright-core';

/** A path `src/vae/weights.rs` defines (`weights/NAME`): one source of truth. */
const weightsConst = (name) => {
  const rs = readFileSync(path.join(path.dirname(fileURLToPath(import.meta.url)), '../../src/vae/weights.rs'), 'utf8');
  const m = rs.match(new RegExp(`pub const ${name}: &str = "([^"]+)";`));
  if (!m) throw new Error(`src/vae/weights.rs: no ${name}`);
  return m[1];
};

/** The page's model. */
export const APP_MODEL = weightsConst('APP_MODEL');

/** What the page reads each phase with: the positions reader. */
export const READER = weightsConst('READER');

const TYPES = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript', '.wasm': 'application/wasm',
  '.glb': 'model/gltf-binary', '.json': 'application/json', '.md': 'text/markdown',
  '.webmanifest': 'application/manifest+json', '.png': 'image/png', '.svg': 'image/svg+xml',
};

/** Serves `root` on 127.0.0.1 at a free port, as a plain static host would. */
export async function serve(root) {
  // Every answer, as a static host gives them: {path, query, status, file} (the benchmark counts
  // what a first visit transfers from it).
  const log = [];
  const server = http.createServer(async (req, res) => {
    const url = new URL(req.url, 'http://x');
    try {
      let file = path.join(root, decodeURIComponent(url.pathname));
      if (!file.startsWith(root)) throw new Error('outside root');
      let info = await stat(file);
      if (info.isDirectory()) {
        file = path.join(file, 'index.html');
        info = await stat(file);
      }
      // Validators as static hosts send them, so that a conditional request is answered 304.
      const etag = `"${info.size.toString(16)}-${Math.floor(info.mtimeMs).toString(16)}"`;
      const headers = { etag, 'last-modified': new Date(info.mtimeMs).toUTCString() };
      if (req.headers['if-none-match'] === etag) {
        log.push({ path: url.pathname, query: url.search, status: 304, file });
        res.writeHead(304, headers);
        res.end();
        return;
      }
      const body = await readFile(file);
      log.push({ path: url.pathname, query: url.search, status: 200, file });
      res.writeHead(200, { ...headers, 'content-type': TYPES[path.extname(file)] ?? 'application/octet-stream' });
      res.end(body);
    } catch {
      log.push({ path: url.pathname, status: 404 });
      res.writeHead(404, { 'content-type': 'text/plain' });
      res.end('not found');
    }
  });
  await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
  return { server, log, origin: `http://127.0.0.1:${server.address().port}` };
}

const BASE_FLAGS = [
  '--headless=new', '--no-sandbox', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync', '--disable-quic',
  '--disable-default-apps', '--disable-extensions',
];
export const MODES = {
  // Checked in ENVIRONMENT.md: these four flags together give a WebGPU adapter (SwiftShader)
  // that renders and computes.
  webgpu: {
    backend: 'WebGPU',
    flags: ['--enable-unsafe-webgpu', '--enable-features=Vulkan', '--use-vulkan=swiftshader', '--use-angle=swiftshader'],
  },
  // No WebGPU adapter: eframe falls back to WebGL2 (ANGLE on SwiftShader).
  webgl: {
    backend: 'WebGL2',
    flags: ['--disable-features=WebGPU', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  },
};

/** A fresh browser; Playwright gives each launch a new, empty profile directory. */
export async function launch(mode) {
  return chromium.launch({
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: [...BASE_FLAGS, ...MODES[mode].flags],
  });
}

/**
 * A browser with a profile on disk, as a visitor's is: its HTTP cache keeps large files (the
 * wasm), which a fresh in-memory context's does not. Returns the context; `close()` also
 * removes the profile.
 */
export async function launchProfile(mode, options = {}) {
  const dir = await mkdtemp(path.join(os.tmpdir(), 'fallgen-profile-'));
  const context = await chromium.launchPersistentContext(dir, {
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: [...BASE_FLAGS, ...MODES[mode].flags],
    ...options,
  });
  const close = context.close.bind(context);
  context.close = async () => { await close(); await rm(dir, { recursive: true, force: true }); };
  return context;
}

/** Decodes a PNG (Chromium's screenshots) into RGB rows, with pngjs. */
export function decodePng(buf) {
  const png = PNG.sync.read(buf);
  const { width, height, data } = png;
  const rgb = Buffer.alloc(width * height * 3);
  for (let i = 0, j = 0; i < width * height; i++, j += 4) {
    rgb[i * 3] = data[j];
    rgb[i * 3 + 1] = data[j + 1];
    rgb[i * 3 + 2] = data[j + 2];
  }
  return { width, height, rgb };
}

/** Pixels of the body's skin colour (warm: red well above blue) inside `rect`. */
export function skinPixels(img, rect) {
  let n = 0;
  for (let y = rect.y; y < rect.y + rect.h; y++) for (let x = rect.x; x < rect.x + rect.w; x++) {
    const i = (y * img.width + x) * 3;
    const [r, g, b] = [img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]];
    if (r > 90 && r - b > 35 && r >= g) n++;
  }
  return n;
}

/** Mean absolute difference (0-255) between two images inside `rect`. */
export function meanDiff(a, b, rect) {
  let s = 0;
  for (let y = rect.y; y < rect.y + rect.h; y++) for (let x = rect.x; x < rect.x + rect.w; x++) {
    const i = (y * a.width + x) * 3;
    for (let k = 0; k < 3; k++) s += Math.abs(a.rgb[i + k] - b.rgb[i + k]);
  }
  return s / (rect.w * rect.h * 3);
}

/** Waits until `predicate(arg)` holds in the page (an error inside counts as not yet); on a
 * timeout the error says what was awaited and what `fallgen.state()` was. It polls with
 * `page.evaluate` (the DevTools protocol, which the page's Content-Security-Policy does not
 * govern): Playwright's `waitForFunction` evaluates its predicate as a string in the page, which
 * the policy (rightly) refuses. */
export async function until(page, predicate, arg, what, timeout = 60000) {
  const deadline = Date.now() + timeout;
  for (;;) {
    if (await page.evaluate(predicate, arg ?? null).catch(() => false)) return;
    if (Date.now() > deadline) break;
    await new Promise((r) => setTimeout(r, 100));
  }
  const state = await page.evaluate(() => window.fallgen?.state?.() ?? null).catch(() => null);
  throw new Error(`timed out waiting for ${what}; state: ${JSON.stringify(state)?.slice(0, 800)}`);
}
