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
