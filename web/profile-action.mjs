// Where the page's main thread spends a long action: a CPU profile (the
// DevTools protocol's sampling profiler) of one action, the functions
// with the most self time printed. A measurement that prints, not a test.
//   node web/profile-action.mjs ACTION [DIST]
//   TRACE=1 node web/profile-action.mjs ACTION [DIST]
// ACTION: dagger | cba | open200 | scale-open | scale-pan
// With TRACE=1, a Chrome trace of the action instead (every process and
// thread): the longest interval between animation frames, and what each
// thread did in it — busy time and its longest events — which says
// whether the studio, the browser's compositing (the software GL's
// flush), V8's compilers or the job worker held that frame.
import { openServedFile, removeServedFile, openStudio, wavesSession, scaleSession } from './measure.mjs';
import { readFileSync, rmSync } from 'node:fs';

const action = process.argv[2] ?? 'dagger';
const { dist, page, until, close } = await openStudio(process.argv[3]);

// As a user acts: after the page's warm-up (app/src/warm_up.rs).
await until((s) => s.fitted && !s.warming_up);
let act, done;
if (action === 'dagger' || action === 'cba') {
  await page.evaluate(() => window.lfdPolicy('show'));
  for (let lap = 0; lap < 8; lap++) await page.evaluate(() => window.lfdPolicy('expert-lap'));
  await until((s) => s.policies && s.policies.teacher_pairs >= 5000);
  const learners = await page.evaluate(() => window.lfdLearners());
  await page.evaluate((i) => window.lfdSetLearner(i), learners.indexOf('LWR'));
  await until((s) => s.policies.learner === 'LWR');
  await page.evaluate(() => window.lfdPolicy('clone'));
  await until((s) => s.policies.compared.length > 0 && s.jobs.length === 0);
  const before = (await until(() => true)).policies.compared.length;
  act = () => page.evaluate((a) => window.lfdPolicy(a), action);
  done = (s) => s.policies.compared.length > before && s.policies.waiting.length === 0;
} else if (action === 'open200') {
  const text = wavesSession(200);
  await page.keyboard.press('g');
  act = () => openServedFile(page, dist, 'big.json', text);
  done = (s) => s.demos === 200 && s.fitted && s.refitting === null;
} else {
  const text = scaleSession();
  await page.keyboard.press('g');
  const open = () => openServedFile(page, dist, 'scale.json', text);
  const opened = (s) => s.demos === 1000 && s.fitted && s.refitting === null;
  if (action === 'scale-open') {
    act = open;
    done = opened;
  } else {
    await open();
    await until(opened);
    act = async () => {
      for (let i = 0; i < 10; i++) {
        await page.mouse.move(360, 240);
        await page.mouse.down({ button: 'right' });
        await page.mouse.move(360 + 40 * Math.cos(i), 240 + 30 * Math.sin(i), { steps: 4 });
        await page.mouse.up({ button: 'right' });
      }
    };
    done = () => true;
  }
}
if (process.env.TRACE) {
  await traceLongestFrame(act, done);
  await removeServedFile(dist, 'scale.json');
  await close();
  process.exit(0);
}

/** Runs the action under a Chrome trace and prints its longest frame. */
async function traceLongestFrame(act, done) {
  const browser = page.context().browser();
  const path = '/tmp/lfd-trace.json';
  await browser.startTracing(page, { path, categories: ['devtools.timeline', 'disabled-by-default-devtools.timeline', 'gpu', 'viz', 'cc', 'toplevel', 'v8.execute'] });
  await act();
  await until(done);
  await new Promise((r) => setTimeout(r, 300));
  await browser.stopTracing();
  const parsed = JSON.parse(readFileSync(path, 'utf8'));
  rmSync(path, { force: true });
  const events = parsed.traceEvents ?? parsed;
  const processes = {}, threads = {};
  for (const e of events.filter((e) => e.ph === 'M')) {
    if (e.name === 'process_name') processes[e.pid] = e.args.name;
    if (e.name === 'thread_name') threads[`${e.pid}:${e.tid}`] = e.args.name;
  }
  const frames = events.filter((e) => e.name === 'FireAnimationFrame').map((e) => e.ts).sort((a, b) => a - b);
  let [from, to] = [0, 0];
  for (let i = 1; i < frames.length; i++) if (frames[i] - frames[i - 1] > to - from) [from, to] = [frames[i - 1], frames[i]];
  console.log(`${action}: ${frames.length} animation frames; the longest interval ${((to - from) / 1000).toFixed(1)} ms. In it, per thread (busy ms: the longest events):`);
  const byThread = new Map();
  for (const e of events) {
    if (e.ph !== 'X' || !e.dur || e.ts + e.dur < from || e.ts > to) continue;
    const key = `${processes[e.pid] ?? e.pid} / ${threads[`${e.pid}:${e.tid}`] ?? e.tid}`;
    if (!byThread.has(key)) byThread.set(key, []);
    byThread.get(key).push(e);
  }
  const rows = [...byThread.entries()].map(([key, list]) => {
    // Busy time: the union of the thread's events, clipped to the interval.
    const spans = list.map((e) => [Math.max(e.ts, from), Math.min(e.ts + e.dur, to)]).sort((a, b) => a[0] - b[0]);
    let busy = 0, end = -Infinity;
    for (const [a, b] of spans) { if (b > end) { busy += b - Math.max(a, end); end = b; } }
    // Its longest nest of named events (the task runners' generic
    // wrappers left out), outermost first, and the next longest.
    const generic = /^(RunTask|ThreadControllerImpl::RunTask|ThreadPool_RunTask|SimpleWatcher::OnHandleReady|Receive mojo message|Scheduler::RunTask|EpollEvent|GpuChannel::ExecuteDeferredRequest|ProxyMain::BeginMainFrame|GPUTask)$/;
    const named = list.filter((e) => !generic.test(e.name) || e.args?.src_func).sort((a, b) => b.dur - a.dur);
    const nest = named.filter((e) => e.dur >= 0.8 * (named[0]?.dur ?? 0) && e.ts >= named[0].ts && e.ts + e.dur <= named[0].ts + named[0].dur);
    const label = (e) => {
      const where = e.args?.src_func ? ` (${e.args.src_func.replace(/\(.*$/, '').split('::').slice(-2).join('::')})` : '';
      return `${e.name}${where}`;
    };
    const others = named.filter((e) => !nest.includes(e) && (e.ts >= named[0].ts + named[0].dur || e.ts + e.dur <= named[0].ts)).slice(0, 2);
    const longest = [
      nest.length ? `${nest.map(label).join(' > ')} ${(named[0].dur / 1000).toFixed(1)}` : '',
      ...others.map((e) => `${label(e)} ${(e.dur / 1000).toFixed(1)}`),
    ].filter(Boolean);
    return { key, busy, longest };
  }).filter((r) => r.busy > 1000).sort((a, b) => b.busy - a.busy);
  for (const r of rows) console.log(`${(r.busy / 1000).toFixed(1).padStart(7)}  ${r.key}: ${r.longest.join('; ')}`);
}

const cdp = await page.context().newCDPSession(page);
await cdp.send('Profiler.enable');
await cdp.send('Profiler.setSamplingInterval', { interval: 200 });
await cdp.send('Profiler.start');
await act();
await until(done);
const { profile } = await cdp.send('Profiler.stop');
// Self time per function: samples × the interval between them.
const byId = new Map(profile.nodes.map((n) => [n.id, n]));
const self = new Map();
const dt = (profile.endTime - profile.startTime) / 1000 / profile.samples.length;
for (const id of profile.samples) {
  const f = byId.get(id).callFrame;
  const name = `${f.functionName || '(anonymous)'} ${f.url.split('/').pop()}`;
  self.set(name, (self.get(name) ?? 0) + dt);
}
// The longest run of samples in one function, and what ran around it.
let run = { name: '', from: 0, length: 0 }, best = run;
profile.samples.forEach((id, i) => {
  const f = byId.get(id).callFrame;
  const name = f.functionName || '(anonymous)';
  run = name === run.name ? { ...run, length: run.length + 1 } : { name, from: i, length: 1 };
  if (run.length > best.length) best = run;
});
const around = (i) => {
  let n = byId.get(profile.samples[Math.max(0, Math.min(profile.samples.length - 1, i))]);
  const stack = [];
  while (n) { stack.push(n.callFrame.functionName || '?'); n = profile.nodes.find((m) => m.children?.includes(n.id)); }
  return stack.slice(0, 8).join(' < ');
};
// The longest stretch of samples without idle or the GPU's wait: the
// studio's own longest stretch of work, and its top functions.
{
  let best = { from: 0, to: 0 }, from = 0;
  const busy = (id) => { const n = byId.get(id).callFrame.functionName; return n !== '(idle)' && n !== '(program)' && n !== '(garbage collector)'; };
  profile.samples.forEach((id, i) => {
    if (!busy(id)) from = i + 1;
    else if (i + 1 - from > best.to - best.from) best = { from, to: i + 1 };
  });
  const inside = new Map();
  for (const id of profile.samples.slice(best.from, best.to)) {
    const name = byId.get(id).callFrame.functionName || '(anonymous)';
    inside.set(name, (inside.get(name) ?? 0) + dt);
  }
  console.log(`longest busy stretch: ${((best.to - best.from) * dt).toFixed(0)} ms; in it:`);
  for (const [name, ms] of [...inside.entries()].sort((a, b) => b[1] - a[1]).slice(0, 12)) {
    console.log(`${ms.toFixed(1).padStart(8)} ms  ${name.slice(0, 120)}`);
  }
}
console.log(`longest run: ${(best.length * dt).toFixed(0)} ms of ${best.name}; before: ${around(best.from - 1)}; after: ${around(best.from + best.length)}`);
const total = [...self.values()].reduce((a, b) => a + b, 0);
console.log(`${action}: ${total.toFixed(0)} ms sampled on the main thread`);
for (const [name, ms] of [...self.entries()].sort((a, b) => b[1] - a[1]).slice(0, 30)) {
  console.log(`${ms.toFixed(1).padStart(8)} ms  ${name.slice(0, 140)}`);
}
await removeServedFile(dist, 'scale.json');
await close();
