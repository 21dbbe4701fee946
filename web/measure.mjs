// What the measurement scripts (frame-cost, refit-ratio, first-use) share:
// a build served on a free port, and the page's rAF timestamps recorded.
import { spawn } from 'node:child_process';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import net from 'node:net';

const here = dirname(fileURLToPath(import.meta.url));

/** Serves `dist` (default: DIST, else web/dist) with serve.py on a free
 *  port once it answers; returns its port and a `stop`. */
export async function serveDist(dist = process.env.DIST ?? join(here, 'dist')) {
  const port = await new Promise((resolve) => {
    const s = net.createServer();
    s.listen(0, '127.0.0.1', () => { const { port } = s.address(); s.close(() => resolve(port)); });
  });
  const server = spawn('python3', [join(here, 'serve.py'), dist, String(port)], { stdio: 'ignore' });
  for (let i = 0; i < 100; i++) {
    try { if ((await fetch(`http://127.0.0.1:${port}/`)).ok) break; } catch { /* not up yet */ }
    await new Promise((r) => setTimeout(r, 100));
  }
  return { dist, port, stop: () => server.kill() };
}

/** Starts recording the page's rAF timestamps. */
export async function startFrames(page) {
  await page.evaluate(() => {
    window.lfdFrames = [];
    window.lfdFramesOn = true;
    const tick = (t) => { window.lfdFrames.push(t); if (window.lfdFramesOn) requestAnimationFrame(tick); };
    requestAnimationFrame(tick);
  });
}

/** Stops recording; returns the intervals between the frames (ms). */
export async function stopFrames(page) {
  const stamps = await page.evaluate(() => { window.lfdFramesOn = false; return window.lfdFrames; });
  return stamps.slice(1).map((t, i) => t - stamps[i]);
}

/** Opens `text` in the page as the file `name` a user picks: written beside
 *  the served build and fetched by the page (the network process reads it,
 *  as the browser reads a picked file), then handed to the studio's file
 *  input — not pushed through the DevTools protocol, whose base64 decoding
 *  on the page's main thread would be measured as the studio's. */
export async function openServedFile(page, dist, name, text) {
  const { writeFileSync } = await import('node:fs');
  writeFileSync(join(dist, name), text);
  await page.evaluate(async (name) => {
    const blob = await (await fetch(name)).blob();
    const files = new DataTransfer();
    files.items.add(new File([blob], name, { type: 'application/json' }));
    const input = document.getElementById('lfd-open');
    input.files = files.files;
    input.dispatchEvent(new Event('change'));
  }, name);
}

/** Removes what [`openServedFile`] wrote. */
export async function removeServedFile(dist, name) {
  const { rmSync } = await import('node:fs');
  rmSync(join(dist, name), { force: true });
}

/** A fresh page of the served build in headless Chromium (720×480), with
 *  `until(predicate)`: the studio's status once it matches. CHROMIUM_FLAGS
 *  adds flags (e.g. `--js-flags=--trace-wasm-compilation-times`). */
export async function openStudio(distArg) {
  const { chromium } = await import('playwright-core');
  const served = await serveDist(distArg);
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', ...(process.env.CHROMIUM_FLAGS ? process.env.CHROMIUM_FLAGS.split(' ') : [])],
  });
  const page = await browser.newPage({ viewport: { width: 720, height: 480 } });
  await page.goto(`http://127.0.0.1:${served.port}/`);
  async function until(predicate, timeout = 180000) {
    const end = Date.now() + timeout;
    let last = null;
    while (Date.now() < end) {
      last = await page.evaluate(() => window.lfdStatus && window.lfdStatus());
      if (last && predicate(last)) return last;
      await new Promise((r) => setTimeout(r, 50));
    }
    throw new Error(`status never matched; last: ${JSON.stringify(last)?.slice(0, 400)}`);
  }
  const close = async () => { await browser.close(); served.stop(); };
  return { ...served, browser, page, until, close };
}

/** A session of `count` waves of 100 samples (the 200-demo measurement). */
export function wavesSession(count) {
  const wave = (k) => {
    const t = [], pos = [];
    for (let i = 0; i < 100; i++) {
      t.push(i / 50);
      pos.push(i * 3, 40 * Math.sin(i / 12 + k / 50) + k / 10);
    }
    return { strokes: [{ dim: 2, t, pos }] };
  };
  return JSON.stringify({ format: 'lfd-studio-session', version: 3, demos: Array.from({ length: count }, (_, k) => wave(k)) });
}

/** The scale: 1 000 demos × 1 000 samples, each of its own
 *  duration and phase, rounded as a tablet reports them (0.01 px, 1 ms). */
export function scaleSession() {
  const demo = (k) => {
    const t = [], pos = [];
    const duration = 1 + 0.5 * ((k * 0.618) % 1), phase = 0.6 * ((k * 0.377) % 1);
    for (let i = 0; i < 1000; i++) {
      const s = i / 999;
      t.push(Math.round(duration * s * 1000) / 1000);
      pos.push(Math.round((-160 + 320 * s) * 100) / 100,
        Math.round((60 * Math.sin(2 * Math.PI * s + phase) + k * 0.01) * 100) / 100);
    }
    return { strokes: [{ dim: 2, t, pos }] };
  };
  return JSON.stringify({ format: 'lfd-studio-session', version: 3, demos: Array.from({ length: 1000 }, (_, k) => demo(k)) });
}
