// The shipped bodies pass the Khronos glTF validator with no errors.
import { it } from 'node:test';
import assert from 'node:assert/strict';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import validator from 'gltf-validator';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');

for (const body of ['male', 'female']) {
  it(`data/bodies/${body}.glb is valid glTF 2.0`, async () => {
    const bytes = new Uint8Array(await readFile(path.join(root, 'data', 'bodies', `${body}.glb`)));
    const report = await validator.validateBytes(bytes, { uri: `${body}.glb` });
    const errors = report.issues.messages.filter((m) => m.severity === 0);
    assert.equal(report.issues.numErrors, 0, JSON.stringify(errors, null, 1));
    assert.equal(report.info.animationCount ?? 0, 0);
    assert.equal(report.info.totalVertexCount > 10000, true);
  });
}

it('the validator does find errors (a broken file fails)', async () => {
  const bytes = new Uint8Array(await readFile(path.join(root, 'data', 'bodies', 'male.glb')));
  const broken = bytes.slice();
  // Point the first accessor past the end of its buffer view by changing "count" in the JSON.
  const jsonLength = new DataView(broken.buffer).getUint32(12, true);
  const text = new TextDecoder().decode(broken.subarray(20, 20 + jsonLength));
  const at = text.indexOf('"count":');
  assert.ok(at > 0);
  broken[20 + at + 8] = '9'.charCodeAt(0);
  broken[20 + at + 9] = '9'.charCodeAt(0);
  const report = await validator.validateBytes(broken, { uri: 'broken.glb' });
  assert.ok(report.issues.numErrors > 0);
});
