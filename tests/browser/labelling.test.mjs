// Labelling your own fall in the page: a real capture (CMU 90_16, opened through the file
// picker) marked on the timeline (by the API and by dragging a mark with the mouse), its
// words picked, saved into my falls, kept over a reload, opened again, downloaded as
// my-falls.zip, read by Python's zipfile and numpy, and added to a dataset by `fallgen
// dataset add`.
import { describe, it, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdir, mkdtemp, readFile, writeFile } from 'node:fs/promises';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { serve, launch, until } from './lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..');
const dist = path.resolve(process.env.FALLGEN_DIST ?? path.join(root, 'dist'));
const python = process.env.FALLGEN_PYTHON ?? path.join(os.homedir(), '.cache/fallgen/venv/bin/python');
const target = process.env.CARGO_TARGET_DIR ?? path.join(os.homedir(), '.cache/fallgen/target');
const fallgenBin = process.env.FALLGEN_BIN ?? path.join(target, 'debug/fallgen');
const FILE = 'cmu-90_16-fall-mb.bvh';
const WORDS = {
  impact: { location: 'torso', quality: 'push' },
  glitch: { glitch: 'stumble', glitch_speed: 'fast' },
  fall: { fall: 'release', end_position: 'front', end_shape: 'extended' },
};
const FRAGMENT = 'impact=torso.push&glitch=stumble.fast&fall=release.front.extended';

describe('labelling your own fall into my falls', () => {
  let host, browser, page, saved;
  const errors = [];
  before(async () => {
    host = await serve(dist);
    browser = await launch('webgl');
    page = await (await browser.newContext({ viewport: { width: 1280, height: 720 }, acceptDownloads: true })).newPage();
    page.on('pageerror', (e) => errors.push(String(e)));
    await page.goto(host.origin + '/');
    await until(page, () => fallgen.state().ready && fallgen.state().clip.source === 'generated' && !fallgen.state().generating, null, 'the first fall', 120000);
    await until(page, () => fallgen.state().myFallsLoaded, null, 'my falls read from this browser');
  });
  after(async () => {
    await browser?.close();
    host?.server.close();
  });

  it('a generated fall is not labellable; an opened capture is, with nothing marked yet', async () => {
    let s = await page.evaluate(() => fallgen.state());
    assert.equal(s.labelling, null);
    assert.deepEqual(s.myFalls, []);
    const refused = await page.evaluate(() => fallgen.saveFall().then(() => 'saved', (e) => String(e)));
    assert.match(refused, /only motion you opened/, refused);
    await page.setInputFiles('#fallgen_open', path.join(root, 'tests/fixtures/capture', FILE));
    await until(page, (f) => fallgen.state().clip.name === f && fallgen.state().labelling !== null, FILE, 'the capture');
    s = await page.evaluate(() => fallgen.state());
    assert.deepEqual(s.labelling.marks, [null, null, null, null]);
    assert.match(s.labelling.missing, /mark where the impact begins/);
    const early = await page.evaluate(() => fallgen.saveFall().then(() => 'saved', (e) => String(e)));
    assert.match(early, /mark where the impact begins/, early);
  });

  it('marks at the playhead, a mark dragged on the timeline, and the words', async () => {
    for (const [k, frame] of [[0, 2], [1, 14], [2, 24], [3, 69]]) {
      await page.evaluate(([k, f]) => { fallgen.pause(); fallgen.seekFrame(f); }, [k, frame]);
      await until(page, (f) => fallgen.state().frame === f, frame, `frame ${frame}`);
      await page.evaluate((k) => fallgen.markHere(k), k);
    }
    // The end mark is past the frame it was set on.
    await until(page, () => fallgen.state().labelling.marks[3] === 70, null, 'the four marks');
    let s = await page.evaluate(() => fallgen.state());
    assert.deepEqual(s.labelling.marks, [2, 14, 24, 70]);
    // The glitch's mark, dragged with the mouse from frame 14 to frame 18.
    const [x, y, w, h] = s.timelineBar;
    const at = (f) => x + (w * f) / (s.frames - 1);
    await page.mouse.move(at(14), y + h / 2);
    await page.mouse.down();
    for (let i = 1; i <= 8; i++) await page.mouse.move(at(14 + (4 * i) / 8), y + h / 2);
    await page.mouse.up();
    await until(page, () => fallgen.state().labelling.marks[1] !== 14, null, 'the dragged mark');
    s = await page.evaluate(() => fallgen.state());
    assert.ok(Math.abs(s.labelling.marks[1] - 18) <= 1, JSON.stringify(s.labelling.marks));
    // Dragging a mark does not move the playhead.
    assert.equal(s.frame, 69);
    await page.evaluate(() => fallgen.label({ marks: [null, 14] }));
    await until(page, () => fallgen.state().labelling.marks[1] === 14, null, 'the mark back at 14');
    await page.evaluate((words) => fallgen.label({ words }), WORDS);
    await until(page, (f) => fallgen.state().labelling.words === f, FRAGMENT, 'the words');
    assert.equal((await page.evaluate(() => fallgen.state())).labelling.missing, null);
    // A picture of the labelling, for the docs (docs/labelling.png is copied from it).
    await page.mouse.move(800, 300);
    const drawn = await page.evaluate(() => { fallgen.seekFrame(30); fallgen.setCamera({ yaw: 1.1, pitch: 0.3, distance: 4.5 }); fallgen.redraw(); return fallgen.state().framesDrawn; });
    await until(page, (n) => fallgen.state().framesDrawn >= n + 2, drawn, 'the picture drawn');
    await mkdir(path.join(here, 'out'), { recursive: true });
    await writeFile(path.join(here, 'out', 'labelling.png'), await page.screenshot());
    // A word the score lacks is said, and changes nothing.
    await page.evaluate(() => fallgen.label({ words: { glitch: { glitch: 'wobble' } } }));
    await until(page, () => fallgen.state().notices.some((n) => n.includes("'wobble'")), null, 'the notice');
    assert.equal((await page.evaluate(() => fallgen.state())).labelling.words, FRAGMENT);
  });

  it('saves into my falls; the same fall trimmed and saved again is still one fall', async () => {
    saved = await page.evaluate(() => fallgen.saveFall());
    assert.match(saved.id, /^fall-[0-9a-f]{10}$/);
    // Frames 2-69 at 20 fps are 3.35 s: 101 frames at the dataset's 30.
    assert.equal(saved.frames, 101);
    assert.equal(saved.words, FRAGMENT);
    let s = await page.evaluate(() => fallgen.state());
    assert.deepEqual(s.myFalls.map((f) => [f.id, f.origin, f.words]), [[saved.id, FILE, FRAGMENT]]);
    assert.deepEqual(s.clip.phases.map((p) => [p.phase, p.start, p.end]), [['impact', 2, 14], ['glitch', 14, 24], ['fall', 24, 70]]);
    await page.evaluate(() => fallgen.trimToMarks());
    await until(page, () => fallgen.state().frames === 68, null, 'the trimmed clip');
    s = await page.evaluate(() => fallgen.state());
    assert.deepEqual(s.labelling.marks, [0, 12, 22, 68]);
    const again = await page.evaluate(() => fallgen.saveFall());
    assert.equal(again.id, saved.id);
    assert.equal((await page.evaluate(() => fallgen.state())).myFalls.length, 1);
  });

  it('is kept over a reload (a damaged record beside it is named and left alone), and opens again with its phases and words', async () => {
    await page.evaluate(() => fallgenFalls.put('fall-damaged', { id: 'fall-damaged', origin: 'x.bvh', saved: 1, entry: '{"trial": ', npz: new Uint8Array(3) }));
    await page.reload();
    await until(page, () => fallgen.state().myFallsLoaded && fallgen.state().myFalls.length === 1, null, 'my falls after the reload', 120000);
    const s = await page.evaluate(() => fallgen.state());
    assert.ok(s.notices.some((n) => n.includes("the saved fall 'fall-damaged' is damaged")), JSON.stringify(s.notices));
    // Left in the store, not deleted: it is the person's, however damaged.
    assert.equal(await page.evaluate(() => fallgenFalls.all().then((r) => r.length)), 2);
    await page.evaluate(() => fallgenFalls.remove('fall-damaged'));
    assert.equal(s.myFalls[0].id, saved.id);
    assert.equal(s.myFalls[0].frames, 101);
    await page.evaluate((id) => fallgen.openFall(id), saved.id);
    await until(page, (f) => fallgen.state().clip.name === `${f} (my falls)`, FILE, 'the saved fall');
    const o = await page.evaluate(() => fallgen.state());
    assert.equal(o.clip.source, 'imported');
    assert.equal(o.frames, 101);
    assert.equal(o.labelling.words, FRAGMENT);
    assert.deepEqual(o.clip.phases.map((p) => p.phase), ['impact', 'glitch', 'fall']);
    assert.deepEqual(o.labelling.marks, [o.clip.phases[0].start, o.clip.phases[1].start, o.clip.phases[2].start, o.clip.phases[2].end]);
    assert.ok(o.clip.phases[2].labels.includes('end_position=front'), JSON.stringify(o.clip.phases[2]));
    assert.equal(o.labelling.editing, saved.id);
    // Saved again with another word: in its place, not beside it.
    await page.evaluate(() => fallgen.label({ words: { glitch: { glitch_speed: 'slow' } } }));
    await until(page, () => fallgen.state().labelling.words.includes('stumble.slow'), null, 'the new word');
    const over = await page.evaluate(() => fallgen.saveFall());
    assert.notEqual(over.id, saved.id);
    let l = await page.evaluate(() => fallgen.state());
    assert.deepEqual(l.myFalls.map((f) => [f.id, f.origin]), [[over.id, FILE]], JSON.stringify(l.myFalls));
    assert.equal(l.labelling.editing, over.id);
    // As a new one, with the words as first saved: beside it. (Not the first fall's id: the
    // motion went through the npz and was cut and resampled again, so its bytes differ.)
    await page.evaluate(() => fallgen.label({ words: { glitch: { glitch_speed: 'fast' } } }));
    await until(page, (f) => fallgen.state().labelling.words === f, FRAGMENT, 'the word back');
    const beside = await page.evaluate(() => fallgen.saveFall({ asNew: true }));
    assert.notEqual(beside.id, over.id);
    assert.equal(beside.words, FRAGMENT);
    l = await page.evaluate(() => fallgen.state());
    assert.deepEqual(l.myFalls.map((f) => f.id), [over.id, beside.id]);
    await page.evaluate((id) => fallgen.deleteFall(id), over.id);
    await until(page, () => fallgen.state().myFalls.length === 1, null, 'the slow one deleted');
    // The store's delete is asynchronous: reloading before it commits would race it.
    await until(page, () => fallgenFalls.all().then((r) => r.length === 1), null, 'the store holding one fall');
    // After a reload only that one is there: the first (saved over) and the slow one (deleted)
    // are gone from the store too.
    await page.reload();
    await until(page, () => fallgen.state().myFallsLoaded, null, 'my falls after the reload', 120000);
    assert.deepEqual((await page.evaluate(() => fallgen.state())).myFalls.map((f) => f.id), [beside.id]);
    saved = beside;
  });

  it('downloads my-falls.zip, which zipfile and numpy read and `fallgen dataset add` adds', async () => {
    const [download] = await Promise.all([
      page.waitForEvent('download'),
      page.evaluate(() => fallgen.downloadFalls({ download: true })),
    ]);
    assert.equal(download.suggestedFilename(), 'my-falls.zip');
    const dir = await mkdtemp(path.join(os.tmpdir(), 'fallgen-my-falls-'));
    const zip = path.join(dir, 'my-falls.zip');
    await download.saveAs(zip);
    const out = JSON.parse(execFileSync(python, ['-c', `
import io, json, sys, zipfile, numpy as np
z = zipfile.ZipFile(sys.argv[1])
assert z.testzip() is None
m = json.loads(z.read("my-falls/manifest.json"))
d = np.load(io.BytesIO(z.read("my-falls/" + m["trials"][0]["file"])))
print(json.dumps({"names": z.namelist(), "manifest": m, "poses": list(d["poses"].shape), "fps": float(d["mocap_framerate"])}))
`, zip]).toString());
    assert.deepEqual(out.names, ['my-falls/manifest.json', 'my-falls/trial_000.npz']);
    assert.equal(out.manifest.synthetic, false);
    assert.equal(out.manifest.trials[0].source, 'imported');
    assert.deepEqual(out.poses, [101, 72]);
    assert.equal(out.fps, 30);
    const to = path.join(dir, 'mine');
    const said = execFileSync(fallgenBin, ['dataset', 'add', zip, '--to', to], { encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });
    assert.match(said, /added 1 trials/, said);
    const m = JSON.parse(await readFile(path.join(to, 'manifest.json'), 'utf8'));
    assert.equal(m.trials.length, 1);
    assert.equal(m.synthetic, false);
    assert.deepEqual(m.trials[0].labels.fall, WORDS.fall);
    assert.deepEqual(m.trials[0].phases.map((p) => p.phase), ['impact', 'glitch', 'fall']);
  });

  it('deleting a saved fall takes it out of the list and of the store', async () => {
    await page.evaluate((id) => fallgen.deleteFall(id), saved.id);
    await until(page, () => fallgen.state().myFalls.length === 0, null, 'the list emptied');
    await until(page, () => fallgenFalls.all().then((r) => r.length === 0), null, 'the store emptied');
    await page.reload();
    await until(page, () => fallgen.state().myFallsLoaded, null, 'my falls after the reload', 120000);
    assert.deepEqual((await page.evaluate(() => fallgen.state())).myFalls, []);
    const none = await page.evaluate(() => fallgen.downloadFalls({}).then(() => 'downloaded', (e) => String(e)));
    assert.match(none, /no saved falls/, none);
    assert.deepEqual(errors, []);
  });
});
