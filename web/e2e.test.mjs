// Browser end-to-end tests: Debian chromium (WebGL2 path) driven by
// playwright-core against web/dist served on 127.0.0.1.
//   node --test web/e2e.test.mjs     (web/build.sh must have run)
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { existsSync, mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { inflateSync } from 'node:zlib';
import net from 'node:net';
import dgram from 'node:dgram';
import { homedir } from 'node:os';
import { chromium } from 'playwright-core';
import { startFrames, stopFrames } from './measure.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const dist = join(here, 'dist');
const VIEWPORT = { width: 720, height: 480 };

let server, page, baseUrl;

function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.listen(0, '127.0.0.1', () => { const { port } = s.address(); s.close(() => resolve(port)); });
    s.on('error', reject);
  });
}

async function waitForServer(url) {
  for (let i = 0; i < 100; i++) {
    try { if ((await fetch(url)).ok) return; } catch { /* not up yet */ }
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`server at ${url} did not start`);
}

/** Waits until the app publishes a status matching `predicate`. */
async function status(predicate = () => true, timeout = 60000) {
  const handle = await page.waitForFunction(
    (src) => { const s = window.lfdStatus && window.lfdStatus(); return s && eval(src)(s) ? s : null; },
    predicate.toString(), { timeout, polling: 100 });
  return handle.jsonValue();
}

/** Like `status`, but the predicate runs in node (it may use test variables). */
async function until(predicate, timeout = 60000) {
  const end = Date.now() + timeout;
  let last = null;
  while (Date.now() < end) {
    last = await page.evaluate(() => window.lfdStatus && window.lfdStatus());
    if (last && predicate(last)) return last;
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`status never matched; last: ${JSON.stringify(last)}`);
}

/** Minimal PNG decoder (8-bit RGB/RGBA, non-interlaced): what playwright's screenshots are. */
function decodePng(buf) {
  let pos = 8, width = 0, height = 0, channels = 4;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos); const type = buf.toString('ascii', pos + 4, pos + 8);
    const data = buf.subarray(pos + 8, pos + 8 + len);
    if (type === 'IHDR') { width = data.readUInt32BE(0); height = data.readUInt32BE(4); channels = data[9] === 6 ? 4 : 3; }
    if (type === 'IDAT') idat.push(data);
    pos += 12 + len;
  }
  const raw = inflateSync(Buffer.concat(idat));
  const stride = width * channels, out = Buffer.alloc(height * stride);
  for (let y = 0; y < height; y++) {
    const filter = raw[y * (stride + 1)];
    for (let x = 0; x < stride; x++) {
      const v = raw[y * (stride + 1) + 1 + x];
      const a = x >= channels ? out[y * stride + x - channels] : 0;
      const b = y > 0 ? out[(y - 1) * stride + x] : 0;
      const c = x >= channels && y > 0 ? out[(y - 1) * stride + x - channels] : 0;
      let p = 0;
      if (filter === 1) p = a; else if (filter === 2) p = b; else if (filter === 3) p = (a + b) >> 1;
      else if (filter === 4) { const q = a + b - c; const pa = Math.abs(q - a), pb = Math.abs(q - b), pc = Math.abs(q - c); p = pa <= pb && pa <= pc ? a : pb <= pc ? b : c; }
      out[y * stride + x] = (v + p) & 255;
    }
  }
  return { width, height, channels, pixels: out };
}

/** Distinct colours and the share of pixels unlike the most common one. */
function contentOf(png) {
  const img = decodePng(png), counts = new Map();
  for (let i = 0; i < img.pixels.length; i += img.channels) {
    const key = (img.pixels[i] << 16) | (img.pixels[i + 1] << 8) | img.pixels[i + 2];
    counts.set(key, (counts.get(key) || 0) + 1);
  }
  const total = img.width * img.height, top = Math.max(...counts.values());
  return { colors: counts.size, nonBackground: 1 - top / total };
}

async function drawStroke(points) {
  await page.mouse.move(points[0][0], points[0][1]);
  await page.mouse.down();
  for (const [x, y] of points.slice(1)) await page.mouse.move(x, y);
  await page.mouse.up();
}

function wave(offsetY) {
  const pts = [];
  for (let i = 0; i <= 8; i++) {
    const s = i / 8;
    pts.push([340 + 300 * s, 250 + offsetY - 70 * Math.sin(2 * Math.PI * s)]);
  }
  return pts;
}

async function launch(options = {}) {
  // One browser at a time: the last test's would otherwise keep running
  // beside this one (and share the two cores its frame times measure).
  while (contexts.length) await contexts.pop().close();
  const dir = mkdtempSync(join(tmpdir(), 'lfd-chromium-'));
  profileDirs.push(dir);
  const ctx = await chromium.launchPersistentContext(dir, {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    viewport: VIEWPORT,
    ...options,
    args: ['--no-sandbox', ...(process.env.LFD_GPU_ARGS ?? '--disable-gpu').split(' ').filter(Boolean), '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync'],
  });
  contexts.push(ctx);
  const p = ctx.pages()[0] || await ctx.newPage();
  p.on('pageerror', (e) => console.log('page error:', e.message));
  return p;
}

const contexts = [], profileDirs = [];

before(async () => {
  const port = await freePort();
  baseUrl = `http://127.0.0.1:${port}/`;
  server = spawn('python3', [join(dirname(fileURLToPath(import.meta.url)), 'serve.py'), dist, String(port)], { stdio: 'ignore' });
  await waitForServer(baseUrl);
});

after(async () => {
  for (const c of contexts) await c.close();
  server?.kill();
  for (const d of profileDirs) rmSync(d, { recursive: true, force: true });
});

/** A fresh browser profile (empty storage) on the studio; `query` e.g. '?blank'. */
async function freshPage(query = '', options = {}) {
  page = await launch(options);
  await page.goto(baseUrl + query);
  return page;
}

// Every test starts from its own fresh profile: no test depends on another's
// state. Wait predicates say what must happen; the asserts after them check
// what the predicate did not already guarantee. Wall-clock rates are printed,
// never asserted (a loaded machine would make them flaky).

test('first start opens the sample session and fits it', async () => {
  page = await launch();
  // The GLSL the page hands WebGL, to check egui's shader as compiled.
  await page.addInitScript(() => {
    window.lfdShaderSources = [];
    const source = WebGL2RenderingContext.prototype.shaderSource;
    WebGL2RenderingContext.prototype.shaderSource = function (shader, text) {
      window.lfdShaderSources.push(text);
      return source.call(this, shader, text);
    };
  });
  await page.goto(baseUrl);
  const s = await status((s) => s.fitted);
  assert.equal(s.demos, 5, 'the embedded sample has five demos');
  assert.equal(s.k, 6, "the sample's K");
  assert.equal(s.view, 'gmr');
  assert.equal(s.tube_layer, true, 'the covariance tube goes through the half-resolution layer');
  assert.equal(s.ellipse_layer, true, 'the GMM ellipses are drawn a quad each');
  // The compilers' warm-up (app/src/warm_up.rs) runs untouched, then ends,
  // past its 60 refit frames. How many arm frames follow (its run at 2 ms a
  // frame; at most 150 frames in all) depends on how busy the machine is:
  // printed, not asserted (app/tests/app/warm_up.rs counts them exactly).
  const warmed = await status((s) => !s.warming_up, 60000);
  assert.ok(warmed.warm_up_frames > 60, `warm-up frames ${warmed.warm_up_frames}`);
  console.log(`warm-up: ${warmed.warm_up_frames} frames`);
  assert.equal(s.can_undo, false, 'a first start has nothing to undo');
  // The refit time of the sample in the browser (compare: lfd-studio bench-refit).
  const bench = await page.evaluate(() => window.lfdBenchRefit(300));
  assert.equal(bench.demos, 5);
  assert.equal(await page.evaluate(() => window.lfdSimd), true, 'Chromium runs the SIMD build');
  console.log(`browser refit of the sample session (SIMD build): ${JSON.stringify(bench)}`);
  // serve.py isolates the page, so its timer resolves the refit (5 µs steps).
  assert.equal(await page.evaluate(() => crossOriginIsolated), true);
  // The patched egui-wgpu (app/vendor): its options are shader constants, so
  // a software rasteriser runs no unused filter or dither code per pixel.
  const fragment = (await page.evaluate(() => window.lfdShaderSources)).find((t) => t.includes('sample_texture'));
  assert.ok(fragment, "egui's fragment shader was compiled");
  assert.ok(fragment.includes('const bool PREDICTABLE_TEXTURE_FILTERING = false;'), fragment);
  assert.ok(fragment.includes('const bool DITHERING = false;'), fragment);
  assert.ok(!fragment.includes('.predictable_texture_filtering'), 'no branch on the uniform');
  // The window clears to the panels' colour (they draw no fill of their own):
  // the toolbar's and the side panel's corners show egui's light panel grey.
  const img = decodePng(await page.screenshot());
  for (const [x, y] of [[2, 2], [2, img.height - 3]]) {
    const i = (y * img.width + x) * img.channels;
    assert.deepEqual([...img.pixels.subarray(i, i + 3)], [248, 248, 248], `pixel (${x}, ${y})`);
  }
});

// CI builds the SIMD page only (`web/build.sh --simd-only`, tests/run-all.sh):
// the fallback's test says so and is counted as skipped.
const scalarBuilt = existsSync(join(dist, 'scalar', 'lfd-studio.js'));
test('the scalar fallback build opens and fits the sample too', {
  skip: !scalarBuilt && 'no scalar build in web/dist (web/build.sh --simd-only); web/build.sh builds it',
}, async () => {
  await freshPage('?scalar');
  const s = await status((s) => s.fitted);
  assert.equal(s.demos, 5);
  assert.equal(await page.evaluate(() => window.lfdSimd), false);
  const bench = await page.evaluate(() => window.lfdBenchRefit(300));
  console.log(`browser refit of the sample session (scalar build): ${JSON.stringify(bench)}`);
});

test('draw three strokes: three demos, a GMM fitted, the canvas not blank, timings reported', async () => {
  await freshPage('?blank');
  let s = await status((s) => s.demos === 0);
  assert.equal(s.fitted, false);
  for (const dy of [-20, 0, 20]) await drawStroke(wave(dy));
  s = await status((s) => s.demos === 3 && s.fitted);
  assert.equal(s.k, 6, 'the default K');
  assert.ok(Number.isFinite(s.log_likelihood));
  assert.equal(s.strokes, 3);
  assert.equal(s.can_undo, true, 'each stroke is an undo step');
  const shot = await page.screenshot();
  if (process.env.LFD_E2E_SHOTS) writeFileSync(join(process.env.LFD_E2E_SHOTS, 'drawn.png'), shot);
  const content = contentOf(shot);
  assert.ok(content.colors > 50 && content.nonBackground > 0.05, `screenshot looks blank: ${JSON.stringify(content)}`);
  console.log(`browser refit (3 demos, last full refit): ${JSON.stringify(s.stages_ms)} fit_ms=${s.fit_ms.toFixed(2)}`);
});

test('reload keeps the drawn demos (autosave to browser storage)', async () => {
  await freshPage('?blank');
  await status((s) => s.demos === 0);
  await drawStroke(wave(0));
  await drawStroke(wave(30));
  const drawn = await status((s) => s.demos === 2 && s.fitted);
  await page.reload();
  const s = await status((s) => s.fitted);
  assert.equal(s.demos, 2, 'the demos came back');
  assert.equal(s.log_likelihood, drawn.log_likelihood, 'the same demos, the same fit');
});

test('a malformed or future session file shows an error and changes nothing', async () => {
  await freshPage();
  const before = await status((s) => s.fitted);
  await page.setInputFiles('#lfd-open', { name: 'broken.json', mimeType: 'application/json', buffer: Buffer.from('{"format": "lfd-studio-session", "version": 1, "demos": [{"strokes": [{"dim": 2, "t": [0, 1], "pos": [1]}]}]}') });
  let s = await status((s) => s.notice_is_error);
  assert.match(s.notice, /could not open broken\.json/);
  assert.equal(s.demos, 5);
  assert.equal(s.revision, before.revision, 'the session was not touched');
  await page.setInputFiles('#lfd-open', { name: 'future.json', mimeType: 'application/json', buffer: Buffer.from('{"format": "lfd-studio-session", "version": 99}') });
  s = await status((s) => s.notice && s.notice.includes('future.json'));
  assert.match(s.notice, /newer lfd-studio/);
  assert.equal(s.demos, 5);
  assert.equal(s.revision, before.revision);
});

test('a session file of several MiB crosses into the page in parts: opened whole, or refused whole when cut', async () => {
  await freshPage();
  const before = await status((s) => s.fitted);
  // 150 demos of 1 000 samples (~4 MB: five parts of 1 MiB), the last one
  // shorter, so a part lost or repeated cannot parse as the same session.
  const demo = (k, n) => {
    const t = [], pos = [];
    for (let i = 0; i < n; i++) { t.push(i / 200); pos.push(i * 0.5 - 150, 50 * Math.sin(i / 40 + k / 30) + k * 0.1); }
    return { strokes: [{ dim: 2, t, pos }] };
  };
  const text = JSON.stringify({ format: 'lfd-studio-session', version: 3, demos: Array.from({ length: 150 }, (_, k) => demo(k, k === 149 ? 123 : 1000)) });
  assert.ok(text.length > 3 * 2 ** 20, `${text.length} bytes`);
  // Cut in its last part: refused, the session untouched.
  await page.setInputFiles('#lfd-open', { name: 'cut.json', mimeType: 'application/json', buffer: Buffer.from(text.slice(0, text.length - 1000)) });
  let s = await status((s) => s.notice_is_error, 120000);
  assert.match(s.notice, /could not open cut\.json/);
  assert.equal(s.demos, before.demos);
  assert.equal(s.revision, before.revision, 'the session was not touched');
  await page.setInputFiles('#lfd-open', { name: 'parts.json', mimeType: 'application/json', buffer: Buffer.from(text) });
  s = await status((s) => s.demos === 150 && s.fitted && s.refitting === null, 120000);
  assert.equal(s.strokes, 150);
  assert.ok(!s.notice_is_error, `notice: ${s.notice}`);
  assert.match(s.notice, /parts\.json/);
});

test('switch to the DMP, drag its goal: the rollout ends there; one undo puts it back', async () => {
  await freshPage();
  await status((s) => s.fitted);
  await page.mouse.click(600, 460);
  await page.keyboard.press('2');
  let s = await status((s) => s.model === 'DMP' && s.view === 'model' && s.goal_screen);
  const [gx, gy] = s.goal_screen;
  const goalBefore = s.goal;
  if (process.env.LFD_E2E_SHOTS) writeFileSync(join(process.env.LFD_E2E_SHOTS, 'dmp.png'), await page.screenshot());
  await page.mouse.move(gx, gy);
  await page.mouse.down();
  for (let k = 1; k <= 6; k++) await page.mouse.move(gx - 10 * k, gy + 8 * k);
  await page.mouse.up();
  s = await until((s) => s.goal && Math.abs(s.goal[0] - goalBefore[0]) > 20);
  assert.equal(s.demos, 5, 'dragging the handle drew nothing');
  const [ex, ey] = s.rollout_end, [tx, ty] = s.goal;
  assert.ok(Math.hypot(ex - tx, ey - ty) < 1, `rollout ends at ${s.rollout_end}, goal ${s.goal}`);
  assert.ok(Math.abs(s.goal_screen[0] - (gx - 60)) < 3 && Math.abs(s.goal_screen[1] - (gy + 48)) < 3,
    `the goal follows the pointer: ${s.goal_screen} vs ${[gx - 60, gy + 48]}`);
  // Six pointer moves, one undo step.
  await page.keyboard.press('Control+z');
  s = await until((s) => s.can_redo);
  assert.deepEqual(s.goal, goalBefore, 'one undo restores the goal');
});

/** Pixels that are the arm's red links (shaded): r high, g and b low. */
function redShare(png) {
  const img = decodePng(png);
  let red = 0;
  for (let i = 0; i < img.pixels.length; i += img.channels) {
    const [r, g, b] = [img.pixels[i], img.pixels[i + 1], img.pixels[i + 2]];
    if (r > 100 && g < 60 && b < 60) red++;
  }
  return red / (img.width * img.height);
}

test('the arm view: press play, the arm writes the model and the page shows it', async () => {
  await freshPage();
  await status((s) => s.fitted);
  await page.mouse.click(600, 460);
  await page.keyboard.press('a');
  let s = await status((s) => s.view === 'arm' && s.arm && s.arm.duration > 0);
  assert.equal(s.arm.gpu, true, 'the 3D renderer is installed');
  // A software rasteriser (SwiftShader here) draws the arm with one sample
  // a pixel, a GPU with four.
  assert.equal(s.arm.samples, s.arm.software_rasteriser ? 1 : 4, `samples ${s.arm.samples}`);
  assert.ok(s.arm.ik_max_error_mm < 1, `IK error ${s.arm.ik_max_error_mm} mm`);
  assert.ok(s.arm.rmse_last <= 0.1 * s.arm.rmse_first, `ILC ${s.arm.rmse_first} -> ${s.arm.rmse_last}`);
  const finished = await page.screenshot();
  const content = contentOf(finished);
  assert.ok(content.colors > 200 && content.nonBackground > 0.2, `blank? ${JSON.stringify(content)}`);
  assert.ok(redShare(finished) > 0.01, `the arm's links are drawn: ${redShare(finished)}`);
  await page.keyboard.press('Space');
  s = await status((s) => s.arm && s.arm.playing && s.arm.time < s.arm.duration);
  const t0 = s.arm.time, wall0 = Date.now();
  s = await until((s) => s.arm.time > t0 + 0.5 || !s.arm.playing);
  const rate = (s.arm.time - t0) / ((Date.now() - wall0) / 1000);
  console.log(`arm playback: ${rate.toFixed(2)} s of writing per second (1.0 = real time at >= 10 fps)`);
  const playing = await page.screenshot();
  assert.ok(redShare(playing) > 0.01 && contentOf(playing).colors > 200, 'not blank while playing');
  s = await until((s) => !s.arm.playing, 60000);
  assert.ok(Math.abs(s.arm.time - s.arm.duration) < 1e-9, 'playback stops at the end');
  assert.ok(s.arm.ink_points > 50, `ink on the page: ${s.arm.ink_points}`);
  if (process.env.LFD_E2E_SHOTS) writeFileSync(join(process.env.LFD_E2E_SHOTS, 'arm.png'), await page.screenshot());
  const bench = await page.evaluate(() => window.lfdBenchArm(10));
  console.log(`arm benchmark in the browser: ${JSON.stringify(bench)}`);
  assert.ok(bench.ik_max_error_mm < 1);
});

test('kinesthetic teaching in the 3D arm view: a scripted drag records a demonstration on the pointer\'s page path', async () => {
  await freshPage('?blank');
  await status((s) => s.demos === 0);
  await page.mouse.click(600, 460);
  await page.keyboard.press('a');
  await status((s) => s.view === 'arm');
  await page.evaluate(() => window.lfdArm('teach'));
  let s = await status((s) => s.arm_teaching && s.arm_teaching.page_screen);
  const [centre] = s.arm_teaching.page_screen;
  // The page is some 60 points across in this small viewport: a drag of 24
  // points about its centre stays on it (and above it, while hovering).
  const at = (i) => [centre[0] - 12 + i, centre[1] + 2 * Math.sin(i / 4)];
  // Hovering: the pen is held above the page.
  await page.mouse.move(...at(0));
  s = await status((s) => s.arm_teaching.target_mm && s.arm_teaching.target_mm[2] > 19);
  await page.mouse.down();
  // Each step: the pen target under the pointer (on the page while pressed)
  // and the tip forward kinematics puts there, from the same frame. The IK
  // converges to 1e-8 m: the tip is within 1 µm of its sample's target.
  let worst = 0;
  const targets = [];
  for (let i = 1; i <= 24; i++) {
    await page.mouse.move(...at(i));
    s = await status((s) => s.arm_teaching.pen_down && s.arm_teaching.target_mm[2] === 0);
    // The posture is the last 10 ms sample's: compare its tip with where
    // the pointer held the pen then (a frame between samples moves only
    // the target).
    const [t, p] = [s.arm_teaching.sample_target_mm, s.arm_teaching.tip_mm];
    worst = Math.max(worst, Math.hypot(t[0] - p[0], t[1] - p[1], t[2] - p[2]));
    targets.push(s.arm_teaching.target_mm);
  }
  await page.mouse.up();
  await page.mouse.move(...at(24));
  s = await status((s) => !s.arm_teaching.pen_down && s.arm_teaching.target_mm[2] > 19);
  assert.ok(worst < 1e-3, `tip ${worst} mm from the pointer's page point`);
  const moved = Math.hypot(targets.at(-1)[0] - targets[0][0], targets.at(-1)[1] - targets[0][1]);
  assert.ok(moved > 20, `the pen moved ${moved} mm on the page`);
  assert.ok(s.arm_teaching.touching > 10, JSON.stringify(s.arm_teaching));
  const { samples, seconds } = s.arm_teaching;
  assert.ok(Math.abs(samples - 1 - seconds * 100) < 1e-6, '100 samples a second');
  await page.evaluate(() => window.lfdArm('keep'));
  s = await status((s) => !s.arm_teaching && s.demos === 1);
  assert.ok(s.notice.startsWith('taught demo 1 by moving the arm'), s.notice);
  assert.equal(s.strokes, 1, 'one stroke: pressed once');
  assert.equal(s.can_undo, true);
  console.log(`kinesthetic teaching: ${samples} samples over ${seconds.toFixed(2)} s, tip within ${(worst * 1e3).toFixed(4)} µm of the pointer, pen moved ${moved.toFixed(1)} mm`);
});

/** The native studio the tests built (`cargo test` builds its binary). */
function studioBinary() {
  const dir = process.env.CARGO_TARGET_DIR || join(homedir(), '.cache', 'lfd-studio', 'target');
  return process.env.LFD_STUDIO_BIN || join(dir, 'debug', 'lfd-studio');
}

test('the page\'s robot bridge: no bridge is said so; with `lfd-studio bridge --ws` the arm\'s trajectory reaches the robot over UDP', async (t) => {
  const bin = studioBinary();
  if (!existsSync(bin)) {
    t.skip(`no native studio at ${bin} (cargo test --workspace --no-run builds it)`);
    return;
  }
  await freshPage('?blank');
  await status((s) => s.view);
  await page.evaluate(() => window.lfdCommand('write 不'));
  await status((s) => s.characters && s.characters.written && s.characters.written.length === 1);
  await page.mouse.click(600, 460);
  await page.keyboard.press('a');
  let s = await status((s) => s.view === 'arm' && s.arm && s.arm.duration > 0, 90000);
  // Nothing listening there: the page says so, and how to start a bridge.
  const closed = await freePort();
  await page.evaluate((port) => window.lfdArm(`connect ws://127.0.0.1:${port}`), closed);
  s = await status((s) => s.robot_link && s.robot_link.failed);
  assert.ok(s.robot_link.failed.startsWith(`no bridge at ws://127.0.0.1:${closed}`), s.robot_link.failed);
  assert.ok(s.robot_link.failed.includes('lfd-studio bridge --ws'), s.robot_link.failed);
  // A robot (a UDP socket here) and the bridge on this machine.
  const robot = dgram.createSocket({ type: 'udp4', recvBufferSize: 1 << 20 });
  const received = [];
  robot.on('message', (m) => received.push(m.toString()));
  await new Promise((r) => robot.bind(0, '127.0.0.1', r));
  const wsPort = await freePort();
  const bridge = spawn(bin, ['bridge', '--listen', '127.0.0.1:0', '--ws', `127.0.0.1:${wsPort}`,
    '--send', `127.0.0.1:${robot.address().port}`], { stdio: ['ignore', 'pipe', 'inherit'] });
  try {
    await new Promise((resolve, reject) => {
      let out = '';
      bridge.stdout.on('data', (d) => { out += d; if (out.includes('pages connect to')) resolve(); });
      bridge.on('exit', (code) => reject(new Error(`the bridge exited (${code}): ${out}`)));
    });
    await page.evaluate((port) => window.lfdArm(`connect ws://127.0.0.1:${port}`), wsPort);
    s = await status((s) => s.robot_link && s.robot_link.open);
    const sent = Date.now();
    await page.evaluate(() => window.lfdArm('send'));
    s = await status((s) => s.robot_link.replies.some((r) => r.startsWith('ok: forwarding')));
    const reply = s.robot_link.replies.find((r) => r.startsWith('ok: forwarding'));
    const n = Number(reply.split(' ')[2]);
    assert.ok(n > 100, reply);
    await until(() => received.length >= n, 30000).catch((e) => {
      throw new Error(`the robot got ${received.length} of ${n} samples: ${e.message.slice(0, 200)}`);
    });
    console.log(`robot bridge: ${n} samples from the page reached the robot in ${Date.now() - sent} ms (page → WebSocket → bridge → UDP)`);
    const first = JSON.parse(received[0]);
    assert.deepEqual(first.name, ['left_s0', 'left_s1', 'left_e0', 'left_e1', 'left_w0', 'left_w1', 'left_w2']);
    assert.equal(first.position.length, 7);
    const downs = received.map((m) => JSON.parse(m).pen_down);
    // 不: four strokes, so four runs of pen-down samples.
    const runs = downs.filter((d, i) => d && !downs[i - 1]).length;
    assert.equal(runs, 4, `pen-down runs: ${runs}`);
    assert.ok(received.map((m) => JSON.parse(m).time).every((t, i, a) => i === 0 || t >= a[i - 1]));
  } finally {
    bridge.kill();
    robot.close();
  }
});

test('type "write 不" in the command bar: four strokes written from 木, and the arm writes them', async () => {
  await freshPage();
  let s = await status((s) => s.fitted && s.command_bar_screen);
  const [x, y] = s.command_bar_screen;
  await page.mouse.click(x, y);
  await page.keyboard.type('write 不');
  await page.keyboard.press('Enter');
  s = await status((s) => s.characters && s.characters.written.length === 1);
  assert.equal(s.view, 'characters');
  assert.equal(s.characters.taught, '木', 'a fresh start writes from the built-in 木');
  assert.deepEqual(s.characters.written[0].strokes, ['横', '撇', '竖', '捺']);
  assert.deepEqual(s.characters.written[0].missing, []);
  console.log(`library learned in the page in ${s.characters.learn_ms.toFixed(1)} ms; 不 layout distances ${JSON.stringify(s.characters.written[0].layout_distances.map((d) => d.toFixed(3)))}`);
  const shot = contentOf(await page.screenshot());
  assert.ok(shot.colors > 50, `the characters are drawn: ${JSON.stringify(shot)}`);
  if (process.env.LFD_E2E_SHOTS) writeFileSync(join(process.env.LFD_E2E_SHOTS, 'characters.png'), await page.screenshot());
  // The arm writes the composed 不: four runs of ink, the pen lifted between.
  await page.mouse.click(600, 460);
  await page.keyboard.press('a');
  s = await status((s) => s.view === 'arm' && s.arm && s.arm.duration > 0, 90000);
  assert.equal(s.arm.ink_runs, 4, `ink runs ${s.arm.ink_runs}`);
  assert.ok(s.arm.ink_points > 50);
});

test('a spoken command goes the Web Speech API way into the same parser', async () => {
  page = await launch();
  // A stand-in recogniser with the Web Speech API's shape: it "hears" a
  // phrase and reports it through onresult, as Chromium's would.
  await page.addInitScript(() => {
    window.SpeechRecognition = class {
      start() {
        setTimeout(() => this.onresult({ results: [[{ transcript: 'write 十 大' }]] }), 50);
      }
    };
  });
  await page.goto(baseUrl);
  let s = await status((s) => s.fitted && s.speak_button_screen);
  const [x, y] = s.speak_button_screen;
  await page.mouse.click(x, y);
  s = await status((s) => s.characters && s.characters.written.length === 2);
  assert.deepEqual(s.characters.written.map((w) => w.character), ['十', '大']);
  assert.ok(s.notice.includes('heard “write 十 大”'), s.notice);
  // Without the API the page says so and the typed bar still works.
  page = await launch();
  await page.addInitScript(() => { delete window.SpeechRecognition; delete window.webkitSpeechRecognition; });
  await page.goto(baseUrl);
  s = await status((s) => s.fitted && s.speak_button_screen);
  await page.mouse.click(...s.speak_button_screen);
  s = await status((s) => s.notice && s.notice.includes('no speech recognition'));
  assert.equal(s.notice_is_error, true);
});

test('drawing with touch makes demos as the mouse does', async () => {
  await freshPage('?blank', { hasTouch: true });
  await status((s) => s.demos === 0);
  const cdp = await page.context().newCDPSession(page);
  const touch = (type, points) => cdp.send('Input.dispatchTouchEvent', {
    type, touchPoints: points.map(([x, y]) => ({ x, y, id: 1, force: 0.5 })),
  });
  for (const dy of [-20, 20]) {
    const pts = wave(dy);
    await touch('touchStart', [pts[0]]);
    for (const p of pts.slice(1)) await touch('touchMove', [p]);
    await touch('touchEnd', []);
  }
  const s = await status((s) => s.demos === 2 && s.fitted);
  assert.equal(s.strokes, 2, 'one stroke per touch');
  assert.ok(Number.isFinite(s.log_likelihood));
});

test('a full browser storage: the studio says so and keeps every demo in memory', async () => {
  await freshPage('?blank');
  await status((s) => s.demos === 0);
  // Fill this origin's localStorage to its quota.
  const filled = await page.evaluate(() => {
    // Big chunks, then smaller ones, until not one more character fits.
    let i = 0;
    for (let size = 1 << 20; size >= 1; size >>= 1) {
      const chunk = 'x'.repeat(size);
      try { for (;; i++) localStorage.setItem(`junk${i}`, chunk); } catch (e) { /* next size */ }
    }
    return i;
  });
  assert.ok(filled > 0);
  await drawStroke(wave(0));
  let s = await status((s) => s.demos === 1 && s.notice_is_error);
  assert.match(s.notice, /refused the autosave \(QuotaExceededError\)/);
  await drawStroke(wave(30));
  s = await status((s) => s.demos === 2 && s.fitted);
  assert.equal(s.strokes, 2, 'the work goes on in memory');
  // Space again: the next autosave lands, and a reload has both demos.
  await page.evaluate(() => { for (const k of Object.keys(localStorage)) if (k.startsWith('junk')) localStorage.removeItem(k); });
  await drawStroke(wave(-30));
  await status((s) => s.demos === 3 && s.fitted);
  await page.reload();
  s = await status((s) => s.fitted);
  assert.equal(s.demos, 3, 'nothing was lost');
});

test('a panic is shown in the page, not a blank canvas', async () => {
  await freshPage();
  await status((s) => s.fitted);
  await page.evaluate(() => { try { window.lfdTestPanic(); } catch (e) { /* the panic unwinds into JS */ } });
  const text = await page.textContent('#lfd-message');
  assert.match(text, /crashed/);
  assert.ok(await page.isVisible('#lfd-message'));
});

test('navigation at 1280×720 and 720×480: each mode by click and by key, the toolbar in one or two rows, nothing clipped', async () => {
  const modes = ['trajectories', 'characters', 'ds', 'policies', 'arm'];
  // One key of each mode (its views' keys, as they always were).
  const keys = [['KeyK', 'trajectories'], ['KeyC', 'characters'], ['KeyV', 'ds'], ['KeyP', 'policies'], ['KeyA', 'arm'], ['KeyR', 'trajectories']];
  for (const [viewport, rows] of [[{ width: 1280, height: 720 }, 1], [VIEWPORT, 2]]) {
    await freshPage('', { viewport });
    let s = await status((s) => s.fitted && s.mode_tabs_screen && s.mode_tabs_screen.length === 5);
    for (const [i, mode] of modes.entries()) {
      const [x, y] = s.mode_tabs_screen[i];
      await page.mouse.click(x, y);
      s = await until((s) => s.mode === mode);
      assert.ok(s.toolbar_rows >= 1 && s.toolbar_rows <= rows, `${mode} at ${viewport.width}: toolbar in ${s.toolbar_rows} rows`);
      assert.ok(s.views_rows >= 1 && s.views_rows <= rows, `${mode} at ${viewport.width}: views in ${s.views_rows} rows`);
      assert.equal(s.navigation_clipped, false, `${mode} at ${viewport.width}: a widget past the edge`);
      assert.ok(s.intro, `${mode}: its first-start line`);
      // Each tab of the mode's views shows that view.
      for (const [view, [vx, vy]] of s.view_tabs_screen.slice().reverse()) {
        await page.mouse.click(vx, vy);
        await until((s) => s.view === view);
      }
      if (process.env.LFD_E2E_SHOTS) writeFileSync(join(process.env.LFD_E2E_SHOTS, `nav-${viewport.width}-${mode}.png`), await page.screenshot());
    }
    for (const [key, mode] of keys) {
      await page.keyboard.press(key);
      s = await until((s) => s.mode === mode);
    }
    console.log(`navigation at ${viewport.width}×${viewport.height}: toolbar ${s.toolbar_rows} row(s), views ${s.views_rows} row(s)`);
  }
});

test('the Policies mode: draw a road, drive it with the pointer, clone, roll out, the metrics appear', async () => {
  await freshPage('?blank');
  await status((s) => s.view);
  await page.evaluate(() => window.lfdPolicy('show'));
  let s = await status((s) => s.view === 'policies' && s.policies && s.policies.canvas_rect);
  const sampleLength = s.policies.road_length;
  // Draw a closed loop in the road canvas.
  await page.evaluate(() => window.lfdPolicy('draw-road'));
  const [x0, y0, x1, y1] = s.policies.canvas_rect;
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2, rx = (x1 - x0) * 0.35, ry = (y1 - y0) * 0.3;
  const loop = [];
  for (let i = 0; i <= 40; i++) {
    const a = (2 * Math.PI * i) / 40;
    loop.push([cx + rx * Math.cos(a), cy + ry * Math.sin(a)]);
  }
  await drawStroke(loop);
  s = await until((s) => s.policies && s.policies.road_closed && Math.abs(s.policies.road_length - sampleLength) > 1);
  // Drive: keep the pointer a little ahead on the loop while the vehicle runs.
  await page.evaluate(() => window.lfdPolicy('drive'));
  for (let i = 0; i < 60; i++) {
    const a = (2 * Math.PI * (i + 4)) / 60;
    await page.mouse.move(cx + rx * Math.cos(a), cy + ry * Math.sin(a));
    await new Promise((r) => setTimeout(r, 50));
  }
  await page.evaluate(() => window.lfdPolicy('stop'));
  s = await status((s) => s.policies && s.policies.teacher_pairs > 10);
  console.log(`drove ${s.policies.teacher_pairs} state–action pairs with the pointer`);
  // Clone and roll out: the metrics are in the status and on the page.
  await page.evaluate(() => window.lfdPolicy('clone'));
  s = await status((s) => s.policies && s.policies.compared.length === 1);
  const bc = s.policies.compared[0];
  assert.equal(bc.method, 'BC');
  assert.ok(Number.isFinite(bc.metrics.mean_lateral_error), JSON.stringify(bc));
  assert.equal(bc.labels, s.policies.teacher_pairs);
  const shot = contentOf(await page.screenshot());
  assert.ok(shot.colors > 30, `the mode is drawn: ${JSON.stringify(shot)}`);
  // The learners' costs in the page on 5 000 pairs (compare: lfd-studio
  // bench-policy), printed.
  const bench = await page.evaluate(() => window.lfdBenchPolicy(3));
  assert.equal(bench.pairs, 5000);
  console.log(`policy benchmark in the browser: ${JSON.stringify(bench)}`);
});

test('long fits run in a Web Worker: the page answers while the learner is fitted, a panic inside a job is its error, Cancel stops it', async () => {
  page = await launch();
  // Every fetch of the wasm, the workers' included: the page compiles it
  // once and hands its module to each worker, so there is one.
  const wasmFetches = [];
  page.context().on('request', (r) => { if (r.url().includes('_bg.wasm')) wasmFetches.push(r.url()); });
  await page.goto(baseUrl + '?blank');
  await status((s) => s.view);
  // A linear SVM (the page's slowest learner) on seven expert laps.
  const session = { format: 'lfd-studio-session', version: 3, policies: { learner: { kind: 'linear_svm', c: 1.0 } } };
  await page.setInputFiles('#lfd-open', { name: 'svm.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(session)) });
  await status((s) => s.notice && s.notice.startsWith('opened'));
  await page.evaluate(() => window.lfdPolicy('show'));
  for (let lap = 0; lap < 7; lap++) await page.evaluate(() => window.lfdPolicy('expert-lap'));
  let s = await status((s) => s.policies && s.policies.teacher_pairs > 4000);
  assert.equal(s.jobs_in_background, true, 'the page runs jobs in its worker');
  // Clone: the fit goes to the worker; the button's work waits for it.
  await page.evaluate(() => window.lfdPolicy('clone'));
  // (Inline, the clone would have driven in the frame that took the press.)
  const first = await status((s) => s.policies.waiting.length > 0 || s.policies.compared.length > 0);
  assert.deepEqual(first.policies.waiting, ['clone'], JSON.stringify(first.policies));
  // (Beside it, perhaps, the autosave's job.)
  const fits = (s) => s.jobs.filter(([slot]) => slot !== 'Autosave');
  assert.deepEqual(fits(first).map(([slot]) => slot), ['PolicyFit']);
  // While it fits, the page keeps answering (each status read is a turn of
  // the page's own thread) and painting.
  await startFrames(page);
  let answered = 0, progress = 0;
  s = await until((s) => {
    if (fits(s).length) { answered++; progress = Math.max(progress, fits(s)[0][2]); }
    return s.policies.compared.length === 1;
  }, 120000);
  const frames = await stopFrames(page);
  assert.equal(s.policies.compared[0].method, 'BC');
  // The worker posted the fit's progress (the SVM's passes) on the way: the
  // page received reports (counted, as a fast fit may end between two
  // status reads), and what the reads saw is a fraction.
  const reports = (s.jobs_progress_reports.PolicyFit ?? 0) - (first.jobs_progress_reports.PolicyFit ?? 0);
  assert.ok(reports > 0, `progress reports received during the fit: ${reports}`);
  assert.ok(progress >= 0 && progress <= 1, `progress seen: ${progress}`);
  assert.deepEqual(s.policies.waiting, []);
  console.log(`fitted in the worker: the page answered ${answered} status reads and drew ${frames.length} frames meanwhile (longest ${Math.max(...frames).toFixed(0)} ms); progress seen up to ${progress} (${reports} reports)`);
  // A panic inside a job is the job's error (the worker dies and is
  // replaced); the page goes on.
  await page.evaluate(() => window.lfdTestJob(true));
  s = await status((s) => s.notice && s.notice.includes('the job failed inside'));
  assert.ok(s.notice_is_error);
  assert.ok(!(await page.isVisible('#lfd-message')), 'no crash message: the page is not blank');
  await page.evaluate(() => window.lfdTestJob(false));
  await status((s) => s.notice === 'the probe job finished');
  // Cancel: a new fit (the pairs changed) stopped before it answers.
  await page.evaluate(() => window.lfdPolicy('expert-lap'));
  await page.evaluate(() => window.lfdPolicy('clone'));
  await page.evaluate(() => window.lfdPolicy('cancel-fit'));
  s = await status((s) => s.policies && s.policies.fit_cancelled);
  assert.equal(fits(s).length, 0);
  assert.deepEqual(s.policies.waiting, []);
  assert.equal(s.policies.compared.length, 1, 'the cancelled clone never ran');
  // Three workers ran (the first, the one after the panic, the one after
  // the cancel): none fetched the wasm again.
  await page.evaluate(() => window.lfdTestJob(false));
  await status((s) => s.notice === 'the probe job finished');
  assert.equal(wasmFetches.length, 1, `the wasm fetched: ${wasmFetches.join(', ')}`);
});

test('the job worker is warm before its first job: it ran the warm-up jobs unheard, and so does a fresh one after a panic', async () => {
  page = await launch();
  const wasmFetches = [];
  page.context().on('request', (r) => { if (r.url().includes('_bg.wasm')) wasmFetches.push(r.url()); });
  await page.goto(baseUrl);
  const opened = await status((s) => s.fitted);
  // The sample's refits and its autosave (app/src/warm_up.rs), all
  // answered by the worker the page started for them.
  let s = await status((s) => !s.warming_up && s.jobs_warm_up[1] > 0 && s.jobs_warm_up[0] >= s.jobs_warm_up[1], 60000);
  const [answered, perWorker] = s.jobs_warm_up;
  assert.ok(perWorker > 1, `warm-up jobs per worker: ${perWorker} (the refits and the autosave)`);
  assert.equal(answered, perWorker);
  // Unheard: no job of the studio's was under way or answered, nothing
  // stale was dropped, the session and its fit are as opened.
  assert.deepEqual(s.jobs.filter(([slot]) => slot !== 'Autosave'), []);
  assert.equal(s.jobs_dropped_stale, 0);
  assert.equal(s.demos, opened.demos);
  assert.ok(!s.notice_is_error, `notice: ${s.notice}`);
  // A panic kills the worker; the fresh one is warmed up too, and still
  // runs the studio's next job.
  await page.evaluate(() => window.lfdTestJob(true));
  await status((s) => s.notice && s.notice.includes('the job failed inside'));
  await page.evaluate(() => window.lfdTestJob(false));
  await status((s) => s.notice === 'the probe job finished');
  s = await until((s) => s.jobs_warm_up[0] >= 2 * perWorker, 60000);
  assert.equal(s.jobs_warm_up[0], 2 * perWorker, 'each worker ran the warm-up once');
  assert.equal(s.jobs_dropped_stale, 0);
  assert.equal(wasmFetches.length, 1, `the wasm fetched: ${wasmFetches.join(', ')}`);
  console.log(`warm-up jobs: ${perWorker} per worker, ${s.jobs_warm_up[0]} answered by two workers`);
});

/** Frame intervals (ms) recorded by requestAnimationFrame while `act` runs. */
async function frameTimes(act) {
  await startFrames(page);
  await page.evaluate(() => window.lfdFrameCpuMs());
  await act();
  const gaps = await stopFrames(page);
  const cpu = await page.evaluate(() => window.lfdFrameCpuMs());
  const summary = (values) => {
    const v = [...values].sort((a, b) => a - b);
    const q = (p) => v[Math.min(v.length - 1, Math.floor(p * v.length))];
    // rAF timestamps are vsync-aligned (16.7 ms here): a frame within the
    // 33 ms budget shows as 16.7 or 33.3–33.4; `overTwoVsyncs` counts the
    // ones that missed it (> 34 ms), `over33` also the 33.3s.
    return {
      frames: v.length, p50: +q(0.5).toFixed(1), p95: +q(0.95).toFixed(1), max: +v[v.length - 1].toFixed(1),
      over33: v.filter((g) => g > 33).length, overTwoVsyncs: v.filter((g) => g > 34).length,
    };
  };
  // rAF intervals are the page's frames as shown; the studio's own CPU time
  // per frame (update + tessellation) is what it controls, beside the GPU's.
  // Where the slow frames fell (frame index: interval), to tell a stroke's
  // first frames from its middle.
  const slow = gaps.flatMap((g, i) => (g > 34 ? [`${i}: ${g.toFixed(0)}`] : []));
  return { ...summary(gaps), slow, cpu: summary(cpu) };
}

// Asserts the first frame is recorded, the wasm comes precompressed and a
// ProMP via-point follows its drag; the frame intervals of drawing, the
// drags and the arm view are printed, not bounded: a frame's budget on this
// software rasteriser is measured by web/frame-cost.mjs (a measurement
// script, run alone), since a CI machine is shared and busy.
test('the first frame, the precompressed wasm and a via-point drag; frame intervals printed', async () => {
  page = await launch();
  const encodings = new Map();
  page.on('response', (r) => { if (r.url().endsWith('.wasm')) encodings.set(r.url(), r.headers()['content-encoding']); });
  await page.goto(baseUrl);
  await status((s) => s.fitted);
  const first = await page.evaluate(() => window.lfdFirstFrameMs);
  assert.ok(Number.isFinite(first), 'the page records its first frame');
  console.log(`first frame ${first.toFixed(0)} ms after navigation (fresh profile, local server, wasm served gzip-precompressed)`);
  assert.deepEqual([...encodings.values()], ['gzip'], `the wasm came precompressed: ${JSON.stringify([...encodings])}`);
  // As a user would, the stroke starts after the page's first second and a
  // half, when its warm-up (app/src/warm_up.rs) has had the optimising
  // compiler compile the per-frame and per-pen-move code.
  await status((s) => !s.warming_up, 60000);
  const drawing = await frameTimes(async () => {
    const pts = wave(60);
    await page.mouse.move(pts[0][0], pts[0][1]);
    await page.mouse.down();
    for (let i = 1; i <= 40; i++) {
      const s = i / 40;
      await page.mouse.move(340 + 300 * s, 310 - 70 * Math.sin(2 * Math.PI * s));
      await new Promise((r) => setTimeout(r, 16));
    }
    await page.mouse.up();
    await status((s) => s.demos === 6);
  });
  await page.keyboard.press('2');
  let s = await status((s) => s.model === 'DMP' && s.view === 'model' && s.goal_screen);
  const [gx, gy] = s.goal_screen;
  const dragging = await frameTimes(async () => {
    await page.mouse.move(gx, gy);
    await page.mouse.down();
    for (let k = 1; k <= 30; k++) {
      await page.mouse.move(gx - 2 * k, gy + 2 * k);
      await new Promise((r) => setTimeout(r, 16));
    }
    await page.mouse.up();
  });
  // A ProMP via-point: click on the mean's middle to add one, then drag it.
  await page.keyboard.press('4');
  s = await status((s) => s.model === 'ProMP' && s.view === 'model' && s.rollout_middle_screen);
  await page.mouse.click(...s.rollout_middle_screen);
  s = await status((s) => s.via_points === 1 && s.via_screen.length === 1);
  const [hx, hy] = s.via_screen[0];
  const viaDrag = await frameTimes(async () => {
    await page.mouse.move(hx, hy);
    await page.mouse.down();
    for (let k = 1; k <= 30; k++) {
      await page.mouse.move(hx + k, hy - 2 * k);
      await new Promise((r) => setTimeout(r, 16));
    }
    await page.mouse.up();
  });
  s = await status((s) => s.via_points === 1);
  assert.ok(Math.hypot(s.via_screen[0][0] - (hx + 30), s.via_screen[0][1] - (hy - 60)) < 3, `the via-point followed the drag: ${s.via_screen[0]}`);
  const arm = await frameTimes(async () => {
    await page.keyboard.press('a');
    await status((s) => s.view === 'arm' && s.arm && s.arm.duration > 0);
    await new Promise((r) => setTimeout(r, 300));
  });
  console.log(`frame intervals (ms): drawing ${JSON.stringify(drawing)}; DMP goal drag ${JSON.stringify(dragging)}; ProMP via-point drag ${JSON.stringify(viaDrag)}; arm view ${JSON.stringify(arm)}`);
});
