// The frames of a first use: a fresh page per round, `--delay` ms after the
// page has fitted the sample the first stroke (the browser test's) or the
// arm view's first opening (`--arm`), its rAF intervals counted; with
// several builds, in interleaved rounds (to A/B the compilers' warm-up,
// app/src/warm_up.rs). A measurement, not a test:
//   node web/first-use.mjs [--arm] [--delay MS] [--rounds N] [DIST ...]
// (default DIST: web/dist; CHROMIUM overrides /usr/bin/chromium.)
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { serveDist, startFrames, stopFrames } from './measure.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const option = (name, fallback) => {
  const i = args.indexOf(name);
  return i >= 0 ? Number(args.splice(i, 2)[1]) : fallback;
};
const arm = args.includes('--arm') && args.splice(args.indexOf('--arm'), 1).length > 0;
const delay = option('--delay', 0);
const rounds = option('--rounds', 5);
const dists = args.length ? args : [join(here, 'dist')];

const builds = [];
for (const dist of dists) builds.push({ ...(await serveDist(dist)), frames: 0, slow: [] });

for (let round = 0; round < rounds; round++) {
  for (const build of builds) {
    const browser = await chromium.launch({
      executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
      headless: true,
      args: ['--no-sandbox', '--disable-gpu'],
    });
    const page = await browser.newPage({ viewport: { width: 720, height: 480 } });
    await page.goto(`http://127.0.0.1:${build.port}/`);
    await page.waitForFunction(() => window.lfdStatus?.()?.fitted, null, { timeout: 60000 });
    if (delay) await page.waitForTimeout(delay);
    await startFrames(page);
    if (arm) {
      await page.keyboard.press('a');
      await page.waitForFunction(() => window.lfdStatus().arm?.duration > 0, null, { timeout: 60000 });
      await page.waitForTimeout(300);
    } else {
      await page.mouse.move(340, 310);
      await page.mouse.down();
      for (let i = 1; i <= 40; i++) {
        const s = i / 40;
        await page.mouse.move(340 + 300 * s, 310 - 70 * Math.sin(2 * Math.PI * s));
        await new Promise((r) => setTimeout(r, 16));
      }
      await page.mouse.up();
      await page.waitForFunction(() => window.lfdStatus().demos === 6);
    }
    const gaps = await stopFrames(page);
    build.frames += gaps.length;
    // rAF timestamps are vsync-aligned: beyond 34 ms is three periods or more (frame index: interval).
    build.slow.push(...gaps.flatMap((g, i) => (g > 34 ? [`${i}: ${Math.round(g)}`] : [])));
    await browser.close();
  }
}
for (const { dist, frames, slow, stop } of builds) {
  console.log(`${dist}: ${arm ? 'arm view' : 'stroke'} ${delay} ms after the fit, ${rounds} rounds: ${slow.length} of ${frames} frames over two vsync periods ${JSON.stringify(slow)}`);
  stop();
}
