// First visits alone (not a test): navigation to the first fall on screen, the app's start-up
// marks and when each file arrived, each visit in a new profile, for a quick look at the
// start-up between full runs of scripts/bench (which measures the same in benches/browser.mjs).
//   node benches/first-visit.mjs [dist] [visits] [modes, comma-separated: webgl,webgpu]
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { serve, launchProfile } from '../tests/browser/lib.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const dist = path.resolve(process.argv[2] ?? path.join(here, '..', 'dist'));
const visits = Number(process.argv[3] ?? 5);
const modes = (process.argv[4] ?? 'webgl,webgpu').split(',');

for (const mode of modes) {
  const times = [];
  for (let i = 0; i < visits; i++) {
    const host = await serve(dist);
    const context = await launchProfile(mode, { viewport: { width: 1280, height: 720 } });
    try {
      const page = await context.newPage();
      await page.goto(host.origin + '/');
      await page.waitForFunction(() => window.fallgen?.state?.().firstFallMs != null, null, { timeout: 180000, polling: 20 });
      const first = await page.evaluate(() => fallgen.state().firstFallMs);
      const marks = await page.evaluate(() => Object.fromEntries(performance.getEntriesByType('mark')
        .filter((m) => m.name.startsWith('fallgen:')).map((m) => [m.name.slice(8), Math.round(m.startTime)])));
      times.push(first);
      console.log(mode, Math.round(first), JSON.stringify(marks));
    } finally {
      await context.close();
      host.server.close();
    }
  }
  const s = [...times].sort((a, b) => a - b);
  console.log(mode, 'median', Math.round(s[Math.floor(s.length / 2)]), 'ms of', visits);
}
