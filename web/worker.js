// The page's job worker: a second instance of the studio's wasm (the
// page's own build, `?module=`), answering one job at a time with
// `lfd_run_job` (MessagePack bytes in and out). A job that fails inside the wasm (a
// panic traps) is reported as the job's error and this worker closes: the
// page starts a fresh one for the next job.
const module = new URL(self.location.href).searchParams.get('module') || './lfd-studio.js';
const ready = import(new URL(module, new URL('.', self.location.href)).href).then(async (studio) => {
  await studio.default();
  return studio;
});

self.onmessage = async (event) => {
  const { id, job } = event.data;
  let studio;
  try {
    studio = await ready;
  } catch (e) {
    self.postMessage({ id, error: 'the job worker could not load the studio: ' + e, dead: true });
    self.close();
    return;
  }
  try {
    const progress = (fraction) => self.postMessage({ id, progress: fraction });
    const out = studio.lfd_run_job(job, progress);
    // The answer's buffer is handed over, not copied.
    self.postMessage({ id, out }, [out.buffer]);
  } catch (e) {
    self.postMessage({ id, error: 'the job failed inside: ' + e, dead: true });
    self.close();
  }
};
