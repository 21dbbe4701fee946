// What the measurement scripts (frame-cost, refit-ratio, first-use) share:
// a build served on a free port, and the page's rAF timestamps recorded.
import { spawn } from 'node:child_process';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import net from 'node:net';
import { readFileSync } from 'node:fs';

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
  const options = {
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', ...(process.env.CHROMIUM_FLAGS ? process.env.CHROMIUM_FLAGS.split(' ') : [])],
  };
  // With COMPILES=1, V8 prints every wasm function it compiles (the
  // baseline Liftoff at a function's first call, the optimising TurboFan
  // once it is hot) on the browser's stdout: kept, stamped, for
  // `compiledBetween`.
  const compiles = [];
  let browser, server = null;
  if (process.env.COMPILES) {
    options.args.push('--js-flags=--trace-wasm-compilation-times');
    server = await chromium.launchServer(options);
    let rest = '';
    server.process().stdout.on('data', (chunk) => {
      const lines = (rest + chunk).split('\n');
      rest = lines.pop();
      for (const line of lines) {
        const m = /Compiled function \S+#(\d+) using (\w+), took (\d+)/.exec(line);
        if (m) compiles.push({ at: Date.now(), index: +m[1], tier: m[2], ms: m[3] / 1000 });
      }
    });
    browser = await chromium.connect(server.wsEndpoint());
  } else {
    browser = await chromium.launch(options);
  }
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
  const close = async () => { await browser.close(); if (server) await server.close(); served.stop(); };
  /** What V8 compiled between two `Date.now()`s (COMPILES=1): the baseline
   *  compiler's functions and milliseconds, the optimising compiler's, and
   *  the functions it spent longest on, by name. */
  const compiledBetween = (from, to) => {
    const names = wasmNames(served.dist);
    const within = compiles.filter((c) => c.at >= from && c.at <= to);
    const tier = (t) => within.filter((c) => (t === 'Liftoff') === (c.tier === 'Liftoff'));
    const sum = (list) => +list.reduce((a, c) => a + c.ms, 0).toFixed(1);
    const top = tier('TurboFan').sort((a, b) => b.ms - a.ms).slice(0, 3)
      .map((c) => `${demangle(names.get(c.index) ?? `#${c.index}`)} ${c.ms.toFixed(0)} ms`);
    return { liftoff_functions: tier('Liftoff').length, liftoff_ms: sum(tier('Liftoff')), turbofan_functions: tier('TurboFan').length, turbofan_ms: sum(tier('TurboFan')), turbofan_longest: top };
  };
  return { ...served, browser, page, until, close, compiledBetween };
}

let namesOf = null;
/** The wasm's function names (its `name` section), by function index. */
function wasmNames(dist) {
  if (namesOf) return namesOf;
  namesOf = new Map();
  const bytes = readFileSync(join(dist, 'lfd-studio_bg.wasm'));
  let i = 8;
  const leb = () => { let r = 0, shift = 0, b; do { b = bytes[i++]; r += (b & 0x7f) * 2 ** shift; shift += 7; } while (b & 0x80); return r; };
  while (i < bytes.length) {
    const id = bytes[i++], size = leb(), end = i + size;
    if (id === 0) {
      const nameLength = leb();
      if (bytes.toString('utf8', i, i + nameLength) === 'name') {
        i += nameLength;
        while (i < end) {
          const sub = bytes[i++], subSize = leb(), subEnd = i + subSize;
          if (sub === 1) {
            for (let count = leb(); count > 0; count--) {
              const index = leb(), length = leb();
              namesOf.set(index, bytes.toString('utf8', i, i + length));
              i += length;
            }
          }
          i = subEnd;
        }
      }
    }
    i = end;
  }
  return namesOf;
}

/** A Rust symbol's path, roughly: `_ZN3lfd4core…17h…E` → `lfd::core::…`. */
function demangle(symbol) {
  if (!symbol.startsWith('_ZN')) return symbol;
  const parts = [];
  for (let i = 3; i < symbol.length && /\d/.test(symbol[i]);) {
    const digits = /^\d+/.exec(symbol.slice(i))[0];
    i += digits.length;
    parts.push(symbol.slice(i, i + Number(digits)));
    i += Number(digits);
  }
  return parts.filter((p) => !/^h[0-9a-f]{16}$/.test(p)).join('::');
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

/** The issue's scale: 1 000 demos × 1 000 samples, each of its own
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
