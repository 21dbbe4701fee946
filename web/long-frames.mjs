// The longest frame of each long action on a fresh page (issue 29 §2): a
// measurement that prints, not a test (CI machines are shared and noisy).
//   node web/long-frames.mjs [DIST]        (default web/dist; CHROMIUM overrides /usr/bin/chromium)
//   COMPILES=1 node web/long-frames.mjs    (also what V8 compiled during each action)
// Each row: the rAF frames while the action ran (their count, the longest
// interval: how long the page's thread was away) and the longest CPU time
// the studio's own frame took (`lfdFrameCpuMs`: update + tessellation),
// which tells whether the studio or the browser (the software rasteriser,
// compositing) held the longest frame. Two floors come first: the page
// idle, and the pointer moving over the canvas (a repaint every move).
import { startFrames, stopFrames, openServedFile, removeServedFile, openStudio, wavesSession, scaleSession } from './measure.mjs';

const { dist, page, until, close, compiledBetween } = await openStudio(process.argv[2]);

const rows = [];
/** Runs `act`, waits for `done(status)`, and records the frames between. */
async function measure(name, act, done) {
  await page.evaluate(() => window.lfdFrameCpuMs());
  await startFrames(page);
  const started = Date.now();
  await act();
  const s = await until(done);
  const seconds = (Date.now() - started) / 1000;
  const compiled = process.env.COMPILES ? compiledBetween(started, Date.now()) : {};
  const frames = await stopFrames(page);
  const cpu = await page.evaluate(() => window.lfdFrameCpuMs());
  const row = {
    name,
    seconds: +seconds.toFixed(2),
    frames: frames.length,
    longest_ms: frames.length ? Math.round(Math.max(...frames)) : null,
    over_50ms: frames.filter((f) => f > 50).length,
    studio_cpu_max_ms: cpu.length ? Math.round(Math.max(...cpu)) : null,
    ...compiled,
  };
  rows.push(row);
  console.log(JSON.stringify(row));
  return s;
}

// As a user acts: after the page's warm-up (app/src/warm_up.rs), which
// compiles what the first stroke and the job worker run.
await until((s) => s.fitted && !s.warming_up && s.jobs_warm_up[0] >= s.jobs_warm_up[1]);
const idleUntil = Date.now() + 2000;
await measure('floor: the page idle, 2 s', async () => {}, () => Date.now() > idleUntil);
const moveUntil = { t: 0 };
await measure('floor: the pointer moving over the canvas, 2 s', async () => {
  moveUntil.t = Date.now() + 2000;
  for (let i = 0; Date.now() < moveUntil.t; i++) {
    await page.mouse.move(400 + 100 * Math.cos(i / 10), 300 + 60 * Math.sin(i / 10));
  }
}, () => true);

// Draw a stroke (the live refit on every pen move).
let demos = (await until((s) => s.fitted)).demos;
await measure('draw a stroke', async () => {
  await page.mouse.move(300, 250);
  await page.mouse.down();
  for (let i = 0; i <= 40; i++) await page.mouse.move(300 + 8 * i, 250 + 40 * Math.sin(i / 6), { steps: 2 });
  await page.mouse.up();
}, (s) => s.demos === demos + 1 && s.fitted && !s.drawing);
// (Undone: the DS view needs demos that end at one point.)
await page.keyboard.press('Control+z');
await until((s) => s.demos === demos && s.fitted);

// SEDS in the DS view (fitted on demand).
await page.keyboard.press('v');
await until((s) => s.view === 'ds' && s.ds && s.ds.streamlines > 0);
await measure('SEDS toggled in the DS view', () => page.evaluate(() => window.lfdDsMethod(true)),
  (s) => s.ds && s.ds.method === 'Seds' && !s.ds.error && s.ds.streamlines > 0 && s.jobs.length === 0);

// A 200-demo session opened (and refitted). The file is served and handed
// to the input as the browser's own File: Playwright's `setInputFiles`
// builds it from base64 in the page's thread (~57 ms of script for this
// 1 MB file, profiled), which is the harness, not the studio.
await page.keyboard.press('g');
await measure('open a 200-demo session', () => openServedFile(page, dist, 'big.json', wavesSession(200)),
  (s) => s.demos === 200 && s.fitted && s.refitting === null && s.fits > 0);
await removeServedFile(dist, 'big.json');

// The scale (§4): 1 000 demos × 1 000 samples opened from a file —
// read over frames, a subsample preview at once, the full fit in the
// worker — then panned and zoomed. (A tablet's rounding: 0.01 px, 1 ms.)
if (!process.env.SKIP_SCALE) {
  const text = scaleSession();
  console.log(`1 000 × 1 000 session: ${(text.length / 1e6).toFixed(1)} MB`);
  await page.keyboard.press('g');
  let preview = null;
  const opened = await measure('open a 1 000 × 1 000 session (read, preview, fit in the worker)',
    () => openServedFile(page, dist, 'scale.json', text),
    (s) => { if (s.preview_of) preview = s.preview_of; return s.demos === 1000 && s.fitted && s.refitting === null && s.fits > 0; });
  await removeServedFile(dist, 'scale.json');
  console.log(`preview shown meanwhile: ${JSON.stringify(preview)}; memory: ${opened.memory_mb?.toFixed(0)} MB of wasm memory`);
  await measure('pan and zoom the 1 000-demo session, 3 s', async () => {
    const until = Date.now() + 3000;
    for (let i = 0; Date.now() < until; i++) {
      await page.mouse.move(360, 240);
      await page.mouse.down({ button: 'right' });
      await page.mouse.move(360 + 40 * Math.cos(i), 240 + 30 * Math.sin(i), { steps: 4 });
      await page.mouse.up({ button: 'right' });
      await page.mouse.wheel(0, i % 2 ? 120 : -120);
    }
  }, () => true);
}

// The Policies mode: every learner fitted on 5 000 pairs, then DAgger and CBA.
await page.evaluate(() => window.lfdPolicy('show'));
for (let lap = 0; lap < 8; lap++) await page.evaluate(() => window.lfdPolicy('expert-lap'));
let s = await until((s) => s.policies && s.policies.teacher_pairs >= 5000);
console.log(`${s.policies.teacher_pairs} teacher pairs; jobs in the background: ${s.jobs_in_background}`);
const learners = await page.evaluate(() => window.lfdLearners());
for (let i = 0; i < learners.length; i++) {
  await page.evaluate((i) => window.lfdSetLearner(i), i);
  await until((s) => s.policies.learner === learners[i]);
  const before = (await until(() => true)).policies.compared.length;
  await measure(`fit ${learners[i]} on ${s.policies.teacher_pairs} pairs, clone, a lap`,
    () => page.evaluate(() => window.lfdPolicy('clone')),
    (s) => s.policies.compared.length > before || (s.policies.fit_error && s.policies.waiting.length === 0));
}
await page.evaluate((i) => window.lfdSetLearner(i), learners.indexOf('LWR'));
await until((s) => s.policies.learner === 'LWR');
let before = (await until(() => true)).policies.compared.length;
await measure('a DAgger iteration (LWR)', () => page.evaluate(() => window.lfdPolicy('dagger')),
  (s) => s.policies.compared.length > before && s.policies.waiting.length === 0);
before = (await until(() => true)).policies.compared.length;
await measure('a CBA lap (LWR)', () => page.evaluate(() => window.lfdPolicy('cba')),
  (s) => s.policies.compared.length > before && s.policies.waiting.length === 0);

const compiledColumn = process.env.COMPILES ? ' V8 compiled: Liftoff functions / TurboFan ms |' : '';
console.log(`\n| action | s | frames | longest frame (ms) | frames > 50 ms | studio frame CPU max (ms) |${compiledColumn}`);
console.log(`|---|---|---|---|---|---|${compiledColumn ? '---|' : ''}`);
for (const r of rows) {
  const compiled = compiledColumn ? ` ${r.liftoff_functions} / ${r.turbofan_ms} |` : '';
  console.log(`| ${r.name} | ${r.seconds} | ${r.frames} | ${r.longest_ms} | ${r.over_50ms} | ${r.studio_cpu_max_ms} |${compiled}`);
}
await close();
