// The page's refit against native, in one run: the sample session's refit
// timed by `lfd-studio bench-refit` (natively, the kernels chosen at run
// time: AVX-512 here), by the same binary built with `--features
// portable-kernels` (the kernels' any-x86-64 version: SSE2, 2-lane f64, the
// page's vector width) when one is given, and by `window.lfdBenchRefit` in
// headless Chromium (both page builds), in interleaved rounds. A
// measurement, not a test:
//   node web/refit-ratio.mjs --native BIN [--portable BIN] [--rounds N] [--runs N]
// (web/build.sh must have run; CHROMIUM overrides /usr/bin/chromium, DIST
// the directory served.)
import { execFileSync } from 'node:child_process';
import { chromium } from 'playwright-core';
import { serveDist } from './measure.mjs';

const arg = (name, fallback) => {
  const i = process.argv.indexOf(name);
  return i > 0 ? process.argv[i + 1] : fallback;
};
const native = arg('--native');
const portable = arg('--portable');
const rounds = Number(arg('--rounds', 3));
const runs = Number(arg('--runs', 300));
if (!native) {
  console.error('usage: node web/refit-ratio.mjs --native BIN [--portable BIN] [--rounds N] [--runs N]');
  process.exit(2);
}

const { port, stop: stopServer } = await serveDist();
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--disable-gpu'],
});

async function pageRefit(query) {
  const page = await browser.newPage({ viewport: { width: 480, height: 320 } });
  await page.goto(`http://127.0.0.1:${port}/${query}`);
  await page.waitForFunction(() => window.lfdStatus?.()?.fitted, null, { timeout: 60000 });
  // A first pass lets the engine tier the kernels up (as on any page that
  // has refitted a few times).
  await page.evaluate((n) => window.lfdBenchRefit(n), runs);
  const bench = await page.evaluate((n) => window.lfdBenchRefit(n), runs);
  await page.close();
  return bench.median_refit_ms;
}
const nativeRefit = (bin) =>
  JSON.parse(execFileSync(bin, ['bench-refit'], { encoding: 'utf8' }).trim().split('\n').pop()).median_refit_ms;

const columns = { native, ...(portable ? { portable } : {}) };
const rows = [];
for (let round = 0; round < rounds; round++) {
  const row = {};
  for (const [name, bin] of Object.entries(columns)) row[name] = nativeRefit(bin);
  row['page (SIMD)'] = await pageRefit('');
  row['page (scalar)'] = await pageRefit('?scalar');
  rows.push(row);
  const ratio = (a, b) => (row[a] / row[b]).toFixed(2);
  console.log(
    `round ${round + 1}: ${Object.entries(row).map(([k, v]) => `${k} ${v.toFixed(3)} ms`).join(', ')}` +
      ` | page/native ${ratio('page (SIMD)', 'native')}` +
      (portable ? `, page/portable ${ratio('page (SIMD)', 'portable')}, portable/native ${ratio('portable', 'native')}` : ''),
  );
}
await browser.close();
stopServer();
