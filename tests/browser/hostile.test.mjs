// Hostile input never takes the page down: the 13-line BVH that claims four billion frames, a
// panic inside the wasm (the test build's deliberately failing input: a file named *.panic,
// built in by `--features test-hooks`), and the page's Content-Security-Policy (an injected
// inline script does not run; nothing the person opens leaves the page).
import { describe, it, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { serve, launch, until as waitUntil } from './lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..');
const dist = path.resolve(process.env.FALLGEN_DIST ?? path.join(root, 'dist'));
const hostile = path.join(root, 'tests/fixtures/hostile');

/** The model's first fall can take a while on a busy machine. */
const until = (page, predicate, arg, what, timeout = 120000) => waitUntil(page, predicate, arg, what, timeout);

/** Opens `bytes` as a file named `name`, as the page's file picker would. */
async function open(page, name, bytes) {
  return page.evaluate(([n, b]) => fallgen.openFile({ name: n, bytes: new Uint8Array(b) }), [name, [...bytes]]);
}

describe('hostile input', () => {
  let host, browser;
  before(async () => {
    host = await serve(dist);
    browser = await launch('webgl');
  });
  after(async () => {
    await browser?.close();
    host?.server.close();
  });

  /** A fresh page on `fragment` with its first fall on screen; CSP violations are collected.
   * The page before it is closed (SwiftShader draws every open page on the CPU). */
  let last = null;
  async function fresh(fragment) {
    await last?.close();
    last = await browser.newContext();
    const page = await last.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    await page.addInitScript(() => {
      window.cspViolations = [];
      document.addEventListener('securitypolicyviolation', (e) => window.cspViolations.push(`${e.violatedDirective} ${e.blockedURI}`));
    });
    await page.goto(`${host.origin}/#${fragment}`);
    await until(page, () => fallgen.state().ready && fallgen.state().clip.source === 'generated' && !fallgen.state().generating, null, 'the first fall');
    return { page, errors };
  }

  it('the BVH that claims four billion frames is refused by name, and the page generates after it', async () => {
    const { page, errors } = await fresh('glitch=spin&seed=2.2.2');
    const before = await page.evaluate(() => fallgen.frames());
    const bytes = await readFile(path.join(hostile, 'frames-4000000000.bvh'));
    assert.equal(await open(page, 'frames-4000000000.bvh', bytes), true);
    await until(page, () => fallgen.state().notices.some((n) => n.includes('frames-4000000000.bvh')), null, 'a notice');
    const s = await page.evaluate(() => fallgen.state());
    const notice = s.notices.find((n) => n.includes('frames-4000000000.bvh'));
    assert.match(notice, /'Frames: 4000000000': more than 100000 frames, the most fallgen reads/);
    assert.match(notice, /The clip on screen stays/);
    assert.equal(s.clip.source, 'generated');
    assert.deepEqual(await page.evaluate(() => fallgen.frames()), before);
    const answer = await page.evaluate(() => fallgen.generate('glitch=shake&seed=3.3.3'));
    assert.ok(answer.frames > 0 && answer.preset.includes('glitch=shake'), JSON.stringify(answer));
    assert.deepEqual(errors, []);
  });

  it('a panic in the wasm restarts the app with the same fall and link, answers the call in flight, and the page goes on', async () => {
    const fragment = 'impact=head.shot&glitch=stumble&fall=release&body=male&seed=7.3.12';
    const { page } = await fresh(fragment);
    const before = await page.evaluate(() => ({ frames: fallgen.frames(), hash: location.hash, preset: fallgen.state().preset }));
    // A call in flight when the instance stops: both are queued for the same frame, so the
    // instance stops after taking the call and before writing its preset into the address.
    const a = await page.evaluate(() => {
      const answer = fallgen.generate('glitch=flail&seed=1.1.1');
      const taken = fallgen.openFile({ name: 'boom.panic', bytes: new Uint8Array([1, 2, 3]) });
      return answer.then((x) => ({ ...x, taken }));
    });
    assert.equal(a.taken, true, 'the page takes the file');
    assert.equal(a.restarted, true, `the call in flight answers (dist built with --features test-hooks?): ${JSON.stringify(a)}`);
    assert.match(a.error, /internal error \(panicked at .*: a deliberate panic of the test build, opening boom\.panic\)/);
    await until(page, () => fallgen.state().restarts === 1 && fallgen.state().ready && fallgen.state().clip.source === 'generated' && !fallgen.state().generating, null, 'the app started again');
    const s = await page.evaluate(() => fallgen.state());
    assert.ok(s.notices.some((n) => /stopped on an internal error and started again; the fall and the link are kept/.test(n) && n.includes('boom.panic')), s.notices.join(' | '));
    assert.equal(await page.evaluate(() => location.hash), before.hash);
    assert.equal(s.preset, before.preset);
    assert.deepEqual(await page.evaluate(() => fallgen.frames()), before.frames, 'the same fall');
    // The canvas is live again: the new instance draws.
    const drawn = await page.evaluate(() => { fallgen.redraw(); return fallgen.state().framesDrawn; });
    await until(page, (d) => fallgen.state().framesDrawn >= d + 2, drawn, 'frames drawn');
    const next = await page.evaluate(() => fallgen.generate('glitch=shake&seed=5.5.5'));
    assert.ok(next.frames > 0 && next.preset.includes('glitch=shake'), JSON.stringify(next));
  });

  it('a file on screen when the app stops is on screen again after the restart', async () => {
    const { page } = await fresh('seed=4.4.4');
    const bytes = await readFile(path.join(root, 'tests/fixtures/trial_003.bvh'));
    await open(page, 'trial_003.bvh', bytes);
    await until(page, () => fallgen.state().clip.name === 'trial_003.bvh', null, 'the file');
    const clip = () => { const s = fallgen.state(); return { clip: s.clip, frames: s.frames, fps: s.fps, duration: s.duration }; };
    const before = await page.evaluate(clip);
    await open(page, 'again.panic', [0]);
    await until(page, () => fallgen.state().restarts === 1 && fallgen.state().clip.name === 'trial_003.bvh', null, 'the file again');
    assert.deepEqual(await page.evaluate(clip), before);
  });

  it('the Content-Security-Policy stops an injected inline script, and nothing the person opens leaves the page', async () => {
    const { page, errors } = await fresh('seed=6.6.6');
    const policy = await page.evaluate(() => document.querySelector('meta[http-equiv="Content-Security-Policy"]')?.content);
    assert.ok(policy, 'the page has a policy');
    assert.match(policy, /default-src 'self'/);
    assert.match(policy, /connect-src 'self'/);
    assert.doesNotMatch(policy, /'unsafe-inline'|'unsafe-eval'|\*/);
    // The page's own start-up broke no rule.
    assert.deepEqual(await page.evaluate(() => window.cspViolations), []);
    const ran = await page.evaluate(async () => {
      const s = document.createElement('script');
      s.textContent = 'window.injected = true;';
      document.head.append(s);
      const img = document.createElement('img');
      img.setAttribute('onerror', 'window.injectedHandler = true');
      img.src = 'data:,not-an-image';
      document.body.append(img);
      await new Promise((r) => setTimeout(r, 300));
      return { script: window.injected === true, handler: window.injectedHandler === true, violations: window.cspViolations };
    });
    assert.equal(ran.script, false, 'the injected script did not run');
    assert.equal(ran.handler, false, 'the injected handler did not run');
    assert.ok(ran.violations.some((v) => v.startsWith('script-src')), JSON.stringify(ran.violations));
    // A request to another origin is refused by the policy itself.
    const outside = await page.evaluate(() => fetch('http://127.0.0.2:9/steal', { method: 'POST', body: 'x' }).then(() => 'sent', (e) => String(e)));
    assert.notEqual(outside, 'sent');
    // Opening a file sends nothing anywhere: no request carries it.
    const requests = [];
    page.on('request', (r) => requests.push({ url: r.url(), method: r.method(), body: r.postData() }));
    const bytes = await readFile(path.join(root, 'tests/fixtures/trial_003.bvh'));
    await open(page, 'private-rehearsal.bvh', bytes);
    await until(page, () => fallgen.state().clip.name === 'private-rehearsal.bvh', null, 'the file');
    await page.setInputFiles('#fallgen_open', { name: 'private-take-2.bvh', mimeType: 'text/plain', buffer: bytes });
    await until(page, () => fallgen.state().clip.name === 'private-take-2.bvh', null, 'the picked file');
    for (const r of requests) {
      assert.equal(r.method, 'GET', JSON.stringify(r));
      assert.ok(!r.url.includes('private') && r.body === null, JSON.stringify(r));
    }
    assert.deepEqual(errors, []);
  });
});
