// Where a frame's time goes in headless Chromium without a GPU (WebGL on
// SwiftShader): draws the browser test's stroke over the sample session
// with the canvas's layers switched on and off, and prints the rAF
// intervals beside the CPU each group of Chromium's threads spent per frame
// (from /proc, so Linux only). A measurement, not a test:
//   node web/frame-cost.mjs [--runs N] [--size 720x480,480x320] [--only all,tube]
// (web/build.sh must have run; CHROMIUM overrides /usr/bin/chromium, DIST
// the directory served, for comparing builds.)
import { readFileSync, readdirSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { serveDist, startFrames, stopFrames } from './measure.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const arg = (name, fallback) => {
  const i = process.argv.indexOf(name);
  return i > 0 ? process.argv[i + 1] : fallback;
};
const runs = Number(arg('--runs', 3));
const sizes = arg('--size', '720x480').split(',').map((s) => s.split('x').map(Number));
const only = arg('--only', '').split(',').filter(Boolean);
const sample = JSON.parse(readFileSync(join(here, '..', 'assets', 'sample-session.json'), 'utf8'));
// The canvas's layers (session `view.layers`): the sample shows all but the
// aligned demos.
const variants = {
  'all (the sample)': { raw: true, aligned: false, ellipses: true, regression: true },
  'no canvas layer': { raw: false, aligned: false, ellipses: false, regression: false },
  'demos only': { raw: true, aligned: false, ellipses: false, regression: false },
  'GMM ellipses only': { raw: false, aligned: false, ellipses: true, regression: false },
  'GMR mean + tube only': { raw: false, aligned: false, ellipses: false, regression: true },
};

const { port, stop: stopServer } = await serveDist();

/** CPU milliseconds so far of every thread of every Chromium process. */
function threadCpu() {
  const out = new Map();
  for (const pid of readdirSync('/proc').filter((x) => /^\d+$/.test(x))) {
    let cmd;
    try { cmd = readFileSync(`/proc/${pid}/cmdline`, 'utf8'); } catch { continue; }
    if (!cmd.includes('chrom')) continue;
    const type = (cmd.match(/--type=([a-z-]+)/) ?? [, 'browser'])[1];
    let tasks;
    try { tasks = readdirSync(`/proc/${pid}/task`); } catch { continue; }
    for (const t of tasks) {
      try {
        const stat = readFileSync(`/proc/${pid}/task/${t}/stat`, 'utf8');
        const name = stat.slice(stat.indexOf('(') + 1, stat.lastIndexOf(')'));
        const fields = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
        // utime + stime, in clock ticks of 10 ms.
        out.set(`${pid}/${t}`, { type, name, ms: (Number(fields[11]) + Number(fields[12])) * 10 });
      } catch { /* the thread ended */ }
    }
  }
  return out;
}

/** The thread groups a frame's work runs on. */
function group({ type, name }) {
  if (type === 'gpu-process' && /^Thread<\d+>$/.test(name)) return 'SwiftShader workers';
  if (type === 'gpu-process' && name.startsWith('chrom')) return 'GPU main (WebGL commands, blit)';
  if (type === 'renderer' && name.startsWith('chrom')) return 'page main (wasm, JS)';
  return 'other threads';
}

async function measure(layers, [width, height]) {
  const dir = mkdtempSync(join(tmpdir(), 'lfd-frame-cost-'));
  const ctx = await chromium.launchPersistentContext(dir, {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    viewport: { width, height },
    args: ['--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking'],
  });
  try {
    const page = ctx.pages()[0] || await ctx.newPage();
    const session = JSON.stringify({ ...sample, view: { ...sample.view, layers } });
    await page.addInitScript((text) => localStorage.setItem('lfd-studio-session', text), session);
    await page.goto(`http://127.0.0.1:${port}/`);
    await page.waitForFunction(() => window.lfdStatus && window.lfdStatus() && window.lfdStatus().fitted, null, { timeout: 60000 });
    await page.waitForTimeout(1000);
    await startFrames(page);
    const before = threadCpu();
    // The browser test's stroke, scaled to the viewport.
    const at = (s) => [width * (0.47 + 0.42 * s), height * 0.65 - 70 * Math.sin(2 * Math.PI * s)];
    await page.mouse.move(...at(0));
    await page.mouse.down();
    for (let i = 1; i <= 40; i++) {
      await page.mouse.move(...at(i / 40));
      await new Promise((r) => setTimeout(r, 16));
    }
    await page.mouse.up();
    const after = threadCpu();
    const gaps = (await stopFrames(page)).sort((a, b) => a - b);
    const frames = gaps.length;
    const cpu = {};
    for (const [key, now] of after) {
      const spent = now.ms - (before.get(key)?.ms ?? 0);
      if (spent > 0) cpu[group(now)] = (cpu[group(now)] ?? 0) + spent / frames;
    }
    return {
      frames,
      p50: gaps[Math.floor(0.5 * (frames - 1))],
      max: gaps[frames - 1],
      overTwoVsyncs: gaps.filter((g) => g > 34).length,
      cpu,
    };
  } finally {
    await ctx.close();
    rmSync(dir, { recursive: true, force: true });
  }
}

const median = (values) => [...values].sort((a, b) => a - b)[Math.floor((values.length - 1) / 2)];
try {
  for (const size of sizes) {
    console.log(`\n${size[0]} × ${size[1]}, median of ${runs} runs; CPU in ms per frame`);
    const groups = ['SwiftShader workers', 'GPU main (WebGL commands, blit)', 'page main (wasm, JS)', 'other threads'];
    console.log(['canvas layers', 'frames', 'interval p50', 'max', '> 2 vsyncs', ...groups, 'all'].join(' | '));
    for (const [name, layers] of Object.entries(variants)) {
      if (only.length && !only.some((o) => name.includes(o))) continue;
      const results = [];
      for (let r = 0; r < runs; r++) results.push(await measure(layers, size));
      const cpu = groups.map((g) => median(results.map((x) => x.cpu[g] ?? 0)));
      const row = [
        name,
        median(results.map((x) => x.frames)),
        median(results.map((x) => x.p50)).toFixed(1),
        median(results.map((x) => x.max)).toFixed(1),
        median(results.map((x) => x.overTwoVsyncs)),
        ...cpu.map((c) => c.toFixed(1)),
        cpu.reduce((a, b) => a + b, 0).toFixed(1),
      ];
      console.log(row.join(' | '));
    }
  }
} finally {
  stopServer();
}
