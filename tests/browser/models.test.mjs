// Your own model in the page: a weights pair with words of its own changes the score's menus,
// makes falls, is named in the link, survives a reload offline (IndexedDB and the service
// worker), a corrupt one is refused with the model in use kept, a link naming a model this
// browser lacks says so, and the shipped model comes back.
import { describe, it, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { serve, launch, until } from './lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..');
const dist = path.resolve(process.env.FALLGEN_DIST ?? path.join(root, 'dist'));

/** The shipped concat weights with other words for two values: a model "of one's own" that
 * `fallgen train` would make on an ontology whose impact locations and glitches are named
 * otherwise (the numbers of values, which the weights' shapes hold, are the same). */
async function renamedModel() {
  const meta = JSON.parse(await readFile(path.join(root, 'weights/concat.json'), 'utf8'));
  const rename = (phase, group, from, to) => {
    const v = meta.ontology.phases.find((p) => p.name === phase).groups.find((g) => g.name === group).values.find((x) => x.name === from);
    v.name = to;
    v.description = `${to} (renamed from ${from} for the test)`;
  };
  rename('impact', 'location', 'head', 'skull');
  rename('glitch', 'glitch', 'shake', 'quiver');
  // The durations table is keyed by phase.group.value.
  for (const [from, to] of [['impact.location.head', 'impact.location.skull'], ['glitch.glitch.shake', 'glitch.glitch.quiver']]) {
    meta.durations.value[to] = meta.durations.value[from];
    delete meta.durations.value[from];
  }
  return { json: JSON.stringify(meta), bin: Array.from(await readFile(path.join(root, 'weights/concat.bin'))) };
}

const values = (s, phase, group) => s.words.find((p) => p.phase === phase).groups.find((g) => g.group === group).values;

describe('your own model', () => {
  let host, browser, context, page, model;
  before(async () => {
    model = await renamedModel();
    host = await serve(dist);
    browser = await launch('webgl');
    context = await browser.newContext({ viewport: { width: 1280, height: 720 } });
    page = await context.newPage();
    await page.goto(`${host.origin}/`);
    await until(page, () => fallgen.state().clip.source === 'generated' && !fallgen.state().generating, null, 'the first fall', 120000);
    // The service worker has cached the app (www/sw.js) before the offline reload below.
    await until(page, () => navigator.serviceWorker.controller !== null, null, 'the service worker', 60000).catch(async () => {
      await page.reload();
      await until(page, () => navigator.serviceWorker.controller !== null, null, 'the service worker');
    });
  });
  after(async () => {
    await browser?.close();
    host?.server.close();
  });

  it('a corrupt pair is refused, saying why, and the shipped model stays', async () => {
    const before = await page.evaluate(() => fallgen.state());
    const bad = model.bin.slice(0, 5000);
    const e = await page.evaluate(([json, bin]) => fallgen.openModel({ name: 'broken', json, bin: Uint8Array.from(bin) }).then(() => 'opened', (err) => String(err)), [model.json, bad]);
    assert.match(e, /broken\.bin/, e);
    const s = await page.evaluate(() => fallgen.state());
    assert.equal(s.ownModel, null);
    assert.deepEqual(s.words, before.words);
    assert.ok(values(s, 'impact', 'location').includes('head'));
    const notJson = await page.evaluate((bin) => fallgen.openModel({ name: 'x', json: 'not json', bin: Uint8Array.from(bin) }).then(() => 'opened', (err) => String(err)), model.bin.slice(0, 10));
    assert.match(notJson, /x\.json/, notJson);
  });

  it('a pair of its own changes the menus, makes falls in its words, and the link names it', async () => {
    const answer = await page.evaluate(([json, bin]) => fallgen.openModel({ name: 'mine', json, bin: Uint8Array.from(bin) }), [model.json, model.bin]);
    assert.match(answer.model, /^own-[0-9a-f]{8}$/);
    await until(page, () => fallgen.state().ownModel === 'mine', null, 'the own model in use');
    const s = await page.evaluate(() => fallgen.state());
    assert.ok(values(s, 'impact', 'location').includes('skull'), JSON.stringify(s.words[0]));
    assert.ok(!values(s, 'impact', 'location').includes('head'));
    assert.ok(values(s, 'glitch', 'glitch').includes('quiver'));
    assert.ok(s.preset.includes(`model=${answer.model}`), s.preset);
    const made = await page.evaluate(() => fallgen.generate('impact=skull.shot&glitch=quiver.fast'));
    assert.ok(made.frames > 10, JSON.stringify(made));
    assert.deepEqual(made.notices, []);
    const after = await page.evaluate(() => fallgen.state());
    assert.ok(after.clip.phases[0].labels.includes('location=skull'), JSON.stringify(after.clip.phases[0]));
    // The words of the shipped model are not this one's.
    const old = await page.evaluate(() => fallgen.generate('impact=head'));
    assert.ok(old.notices.some((n) => n.includes("'head' is not one of its values")), JSON.stringify(old.notices));
  });

  it('survives a reload offline, from this browser\'s store', async () => {
    const link = await page.evaluate(() => location.href);
    await context.setOffline(true);
    try {
      await page.goto(link);
      await until(page, () => fallgen.state().ownModel === 'mine' && fallgen.state().clip.source === 'generated' && !fallgen.state().generating, null, 'the own model after an offline reload', 120000);
      const s = await page.evaluate(() => fallgen.state());
      assert.ok(values(s, 'impact', 'location').includes('skull'));
      assert.ok(s.clip.phases[0].labels.includes('location=skull'), JSON.stringify(s.clip.phases[0]));
    } finally {
      await context.setOffline(false);
    }
  });

  it('back to the shipped model: its words again', async () => {
    await page.evaluate(() => fallgen.useShippedModel());
    await until(page, () => fallgen.state().ownModel === null && fallgen.state().model === 'ready' && !fallgen.state().generating, null, 'the shipped model');
    const s = await page.evaluate(() => fallgen.state());
    assert.ok(values(s, 'impact', 'location').includes('head'));
    assert.ok(!s.preset.includes('model='), s.preset);
  });

  it('the file picker opens a pair chosen together, as a person opens it', async () => {
    await page.setInputFiles('#fallgen_open', [
      { name: 'picked.json', mimeType: 'application/json', buffer: Buffer.from(model.json) },
      { name: 'picked.bin', mimeType: 'application/octet-stream', buffer: Buffer.from(model.bin) },
    ]);
    await until(page, () => fallgen.state().ownModel === 'picked' && !fallgen.state().generating, null, 'the picked model in use');
    const s = await page.evaluate(() => fallgen.state());
    assert.ok(values(s, 'impact', 'location').includes('skull'));
    // One file alone is not a model: said so, and the model in use stays.
    await page.setInputFiles('#fallgen_open', [{ name: 'alone.bin', mimeType: 'application/octet-stream', buffer: Buffer.from(model.bin) }]);
    await until(page, () => fallgen.state().notices.some((n) => n.includes('a model is two files')), null, 'the notice for one file');
    assert.equal((await page.evaluate(() => fallgen.state())).ownModel, 'picked');
    await page.evaluate(() => fallgen.useShippedModel());
    await until(page, () => fallgen.state().ownModel === null && fallgen.state().model === 'ready', null, 'the shipped model again');
  });

  it('a link naming a model this browser does not keep says so, and the shipped model makes the fall', async () => {
    const other = await browser.newContext({ viewport: { width: 1280, height: 720 } });
    try {
      const p = await other.newPage();
      await p.goto(`${host.origin}/#impact=skull.shot&model=own-0badc0de`);
      await until(p, () => fallgen.state().clip.source === 'generated' && !fallgen.state().generating, null, 'the fall on the shipped model', 120000);
      const s = await p.evaluate(() => fallgen.state());
      assert.ok(s.notices.some((n) => n.includes("needs the model 'own-0badc0de'")), JSON.stringify(s.notices));
      assert.ok(s.notices.some((n) => n.includes("'skull' is not one of its values")), JSON.stringify(s.notices));
      assert.equal(s.ownModel, null);
      assert.ok(!s.preset.includes('model='), s.preset);
    } finally {
      await other.close();
    }
  });
});
