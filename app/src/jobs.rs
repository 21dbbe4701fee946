//! Long work off the thread that paints: a fit that can take longer than a
//! frame is a [`Job`] (serialisable: it crosses into a Web Worker as
//! `MessagePack` bytes), run by a [`JobBackend`] — at once on this thread ([`Inline`]:
//! the tests, the command line, the headless renderer, the fuzzer), on a
//! thread of its own natively (`Threads`, the window), in a Web Worker
//! running a second instance of the same wasm in the page (`web`). The
//! answer comes back as a [`JobEvent`]; [`Jobs`] keeps one job per
//! [`Slot`], so a newer request supersedes an older one and an older
//! answer that still arrives is dropped, never shown (tested by id).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// One fit, with everything it reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Job {
    /// The Policies mode's learner on its pairs.
    PolicyFit {
        learner: lfd_core::policy::Learner,
        data: lfd_core::policy::PolicyData,
        task: lfd_core::policy::Task,
    },
    /// SEDS (Khansari-Zadeh & Billard 2011) on the resampled demos.
    SedsFit {
        demos: Vec<lfd_core::trajectory::Stroke>,
        params: lfd_core::ds::SedsParams,
    },
    /// One DAgger iteration (boxed: it is the largest job).
    Dagger(Box<DaggerJob>),
    /// The fitted learner driving a lap alone, measured.
    Lap(Box<LapJob>),
    /// A full refit of a large session (resample → align → GMM → GMR).
    Refit(Box<RefitJob>),
    /// A lap of confidence-based autonomy (the scripted expert answers),
    /// then the refitted learner's lap alone.
    Cba(Box<CbaJob>),
    /// The stroke library a taught character's demos teach (segmentation,
    /// each stroke's DMP + GMR and HMM).
    Library(Box<LibraryJob>),
    /// A movement model of the registry whose fit can take longer than a
    /// frame (`StudioModel::fits_in_background`).
    ModelFit(Box<ModelFitJob>),
    /// The session written as its autosave and read back (the check that
    /// it would load: an error otherwise).
    Autosave(Box<crate::session::Session>),
    /// For the tests of the boundary: waits `millis` (natively) or fails.
    #[doc(hidden)]
    Probe {
        millis: u64,
        fail: bool,
        panic: bool,
    },
}

/// One DAgger iteration from the fitted learner `current` (the scripted
/// expert labels; `iteration` seeds the β-mixture's draws): the lap, its
/// labels and the refit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DaggerJob {
    pub task: lfd_core::policy::Task,
    pub learner: lfd_core::policy::Learner,
    pub current: lfd_core::policy::Driver,
    pub data: lfd_core::policy::PolicyData,
    pub teacher: lfd_core::policy::PolicyData,
    pub mix: lfd_core::policy::DaggerMix,
    pub iteration: usize,
}

/// A lap of `driver` alone on `task`, measured against the teacher's pairs
/// (`teacher`, visited at `teacher_poses` where known).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LapJob {
    pub task: lfd_core::policy::Task,
    pub driver: lfd_core::policy::Driver,
    pub teacher: lfd_core::policy::PolicyData,
    pub teacher_poses: Vec<lfd_core::policy::Pose>,
}

/// A CBA lap from the pairs `data` with `learner` at confidence threshold
/// `threshold`; its lap alone measured as [`LapJob`]'s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CbaJob {
    pub task: lfd_core::policy::Task,
    pub learner: lfd_core::policy::Learner,
    pub data: lfd_core::policy::PolicyData,
    pub threshold: f64,
    pub teacher: lfd_core::policy::PolicyData,
    pub teacher_poses: Vec<lfd_core::policy::Pose>,
}

/// The demos (each with two samples or more), resampled to the fit's
/// count (`fit::resample_all`), and the fit parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RefitJob {
    pub demos: Vec<lfd_core::trajectory::Stroke>,
    pub params: crate::session::FitParams,
}

/// The taught character, its demos, its strokes' names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LibraryJob {
    pub taught: char,
    pub demos: Vec<lfd_core::trajectory::Demonstration>,
    pub names: Vec<String>,
    #[serde(default)]
    pub params: lfd_core::character::LibraryParams,
}

/// A model's fit: which model, on what, with which settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelFitJob {
    pub model: crate::models::ModelId,
    pub input: crate::models::OwnedFitInput,
    pub settings: crate::models::ModelSettings,
}

/// A lap and its measures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lap {
    pub drive: lfd_core::policy::Drive,
    pub metrics: lfd_core::policy::DriveMetrics,
}

/// A policy `act(pose, x) → (turn rate, confidence)`.
pub type LapPolicy<'a> = dyn Fn(Option<lfd_core::policy::Pose>, &[f64]) -> (f64, f64) + 'a;

/// The learner alone for a lap, and its measures (what the Policies mode
/// records for every method).
pub fn lap(
    task: &lfd_core::policy::Task,
    act: &LapPolicy<'_>,
    teacher: &lfd_core::policy::PolicyData,
    teacher_poses: &[lfd_core::policy::Pose],
) -> Lap {
    use lfd_core::policy::Who;
    let drive = task.drive(task.start(0.0), task.lap_steps(), |_, pose, x| {
        let (u, c) = act(Some(pose), x);
        (u, Who::Learner, c)
    });
    let metrics = task.metrics_of(
        &drive,
        &|pose, x: &[f64]| act(pose, x).0,
        teacher,
        Some(teacher_poses),
    );
    Lap { drive, metrics }
}

/// `driver`'s own lap (see [`lap`]).
fn driver_lap(
    task: &lfd_core::policy::Task,
    driver: &lfd_core::policy::Driver,
    teacher: &lfd_core::policy::PolicyData,
    teacher_poses: &[lfd_core::policy::Pose],
) -> Lap {
    let act = |_: Option<lfd_core::policy::Pose>, x: &[f64]| {
        let (u, p) = driver.act(task, x);
        (u, p.confidence)
    };
    lap(task, &act, teacher, teacher_poses)
}

/// What a job gives back.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum JobOutput {
    Policy(lfd_core::policy::Driver),
    Refit(
        Box<(
            lfd_core::pipeline::PipelineOutput,
            Option<crate::fit::BicChoice>,
        )>,
    ),
    Lap(Box<Lap>),
    /// The CBA run (its added pairs are `run.data` past the job's `data`)
    /// and its learner's lap.
    Cba {
        run: Box<lfd_core::policy::CbaRun>,
        lap: Box<Lap>,
    },
    /// The pairs the iteration added (states, actions) and the step.
    Dagger {
        states: Vec<Vec<f64>>,
        actions: Vec<f64>,
        step: Box<lfd_core::policy::DaggerStep>,
    },
    Seds(lfd_core::ds::Seds),
    Library(Box<lfd_core::character::StrokeLibrary>),
    /// An autosave's text, checked to read back as its session.
    Autosave(String),
    /// A model as its `StudioModel::fit_json` gave it.
    Model(serde_json::Value),
    Probe,
}

/// A job's number: larger is newer.
pub type JobId = u64;

/// What a backend reports.
// (Events pass through a channel one at a time: boxing the answer would
// only add an allocation.)
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum JobEvent {
    /// The job is `fraction` (0…1) done.
    Progress { id: JobId, fraction: f64 },
    /// The job finished: its output or why not (a panic inside the job is
    /// an error here, never a crash of the page).
    Done {
        id: JobId,
        result: Result<JobOutput, String>,
    },
}

/// The job's watcher inside its thread or worker: passes progress on in
/// steps of a hundredth at least (each step is a message and a repaint)
/// and asks whether the job was cancelled.
struct Watcher<P: Fn(f64), C: Fn() -> bool> {
    send: P,
    cancelled: C,
    sent: std::cell::Cell<f64>,
}

impl<P: Fn(f64), C: Fn() -> bool> lfd_core::progress::Observer for Watcher<P, C> {
    fn progress(&self, fraction: f64) {
        if fraction >= self.sent.get() + 0.01 {
            self.sent.set(fraction);
            (self.send)(fraction);
        }
    }

    fn cancelled(&self) -> bool {
        (self.cancelled)()
    }
}

/// [`run_caught`] with `progress` told how far the job is and `cancelled`
/// asked whether to stop (a cancelled job ends with an error, unheard).
pub fn run_watched(
    job: &Job,
    progress: impl Fn(f64) + 'static,
    cancelled: impl Fn() -> bool + 'static,
) -> Result<JobOutput, String> {
    let watcher = std::rc::Rc::new(Watcher {
        send: progress,
        cancelled,
        sent: std::cell::Cell::new(0.0),
    });
    lfd_core::progress::observe(watcher, || run_caught(job))
}

/// Runs `job` here and now (what every backend calls, in its thread or
/// worker).
pub fn run(job: &Job) -> Result<JobOutput, String> {
    match job {
        Job::PolicyFit {
            learner,
            data,
            task,
        } => lfd_core::policy::Driver::new(learner, data, task, 0)
            .map(JobOutput::Policy)
            .map_err(|e| e.to_string()),
        Job::Dagger(job) => {
            let DaggerJob {
                task,
                learner,
                current,
                data,
                teacher,
                mix,
                iteration,
            } = &**job;
            let mut data = data.clone();
            let before = data.len();
            let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(*iteration as u64);
            lfd_core::policy::dagger_step(
                task,
                learner,
                current,
                &mut data,
                teacher,
                *mix,
                &mut rng,
                |pose| task.expert_action(pose),
            )
            .map(|step| JobOutput::Dagger {
                states: data.states[before..].to_vec(),
                actions: data.actions[before..].to_vec(),
                step: Box::new(step),
            })
            .map_err(|e| e.to_string())
        }
        Job::Refit(job) => {
            crate::fit::full_fit_resampled(job.demos.clone(), &job.params, &crate::clock::clock)
                .map(|answer| JobOutput::Refit(Box::new(answer)))
                .map_err(|e| e.to_string())
        }
        Job::Lap(job) => Ok(JobOutput::Lap(Box::new(driver_lap(
            &job.task,
            &job.driver,
            &job.teacher,
            &job.teacher_poses,
        )))),
        Job::Cba(job) => lfd_core::policy::confidence_based_autonomy(
            &job.task,
            &job.learner,
            &job.data,
            job.threshold,
            1,
            0,
            |pose| job.task.expert_action(pose),
        )
        .map(|run| {
            let lap = driver_lap(&job.task, &run.driver, &job.teacher, &job.teacher_poses);
            JobOutput::Cba {
                run: Box::new(run),
                lap: Box::new(lap),
            }
        })
        .map_err(|e| e.to_string()),
        Job::SedsFit { demos, params } => lfd_core::ds::DsData::new(demos, 2)
            .and_then(|data| params.fit(&data))
            .map(|f| JobOutput::Seds(f.model))
            .map_err(|e| e.to_string()),
        Job::Library(job) => {
            crate::characters::teach_demos(job.taught, &job.demos, &job.names, &job.params)
                .map(|library| JobOutput::Library(Box::new(library)))
                .map_err(|e| e.to_string())
        }
        Job::Autosave(session) => {
            let text = session.to_json();
            match crate::session::Session::from_json(&text) {
                Ok(read) if read == **session => Ok(JobOutput::Autosave(text)),
                _ => Err("the session would not read back from its autosave".into()),
            }
        }
        Job::ModelFit(job) => crate::models::model(job.model)
            .fit_json(&job.input.input(), &job.settings)
            .map(JobOutput::Model)
            .map_err(|e| e.to_string()),
        Job::Probe {
            millis,
            fail,
            panic,
        } => {
            assert!(!*panic, "a probe job panicked on purpose");
            // A hundred steps, each reported (and so cancellable).
            #[cfg(not(target_arch = "wasm32"))]
            for step in 0..100 {
                lfd_core::progress::report(f64::from(step) / 100.0).map_err(|e| e.to_string())?;
                std::thread::sleep(std::time::Duration::from_micros(millis * 10));
            }
            #[cfg(target_arch = "wasm32")]
            let _ = millis;
            if *fail {
                Err("the probe job failed on purpose".into())
            } else {
                Ok(JobOutput::Probe)
            }
        }
    }
}

/// [`run`] with a panic caught and reported as the job's error.
pub fn run_caught(job: &Job) -> Result<JobOutput, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(job))).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| (*s).to_owned())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".to_owned());
        Err(format!("the job failed inside: {what}"))
    })
}

/// A job or its answer as the bytes that cross into and out of a worker:
/// `MessagePack` with named fields (self-describing like JSON, so every
/// serde attribute of the models holds, but floats are 9 bytes copied, not
/// text to print and parse: a 1 000-demo refit's answer decodes in
/// milliseconds).
pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>, String> {
    rmp_serde::to_vec_named(value).map_err(|e| format!("a job that cannot be written: {e}"))
}

/// [`encode`]'s bytes read back.
pub fn decode<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, String> {
    rmp_serde::from_slice(bytes).map_err(|e| format!("a job message that cannot be read: {e}"))
}

/// What a worker receives and sends back (the page's `worker.js`):
/// [`encode`]'s bytes of a [`Job`] in, of its `Result<JobOutput, String>`
/// out, `progress` told how far the job is.
pub fn run_bytes(job: &[u8], progress: impl Fn(f64) + 'static) -> Vec<u8> {
    let result = decode::<Job>(job).and_then(|job| run_watched(&job, progress, || false));
    encode(&result).unwrap_or_else(|e| encode(&Err::<JobOutput, String>(e)).unwrap_or_default())
}

/// Where jobs run.
pub trait JobBackend {
    fn start(&mut self, id: JobId, job: Job);
    /// The job is not wanted any more: stop it if the backend can (a
    /// worker is terminated; a native thread runs to its end, unheard).
    fn cancel(&mut self, id: JobId);
    /// What finished since the last call.
    fn poll(&mut self) -> Vec<JobEvent>;
    /// Whether it runs jobs away from the caller's thread.
    fn is_background(&self) -> bool;
    /// Jobs to run, unheard, in every fresh runner before it is needed
    /// (the page's worker: its first job otherwise compiles, beside the
    /// page's frames, the code its messages and fits run through). A
    /// backend whose code is compiled ahead ignores them.
    fn warm_up(&mut self, _jobs: Vec<Job>) {}
    /// How many warm-up jobs have answered (never shown as a job's
    /// answer), and how many each fresh runner is given.
    fn warm_up_progress(&self) -> (usize, usize) {
        (0, 0)
    }
}

/// The id of a warm-up job (a studio job's id is 1 or more).
pub const WARM_UP_ID: JobId = 0;

/// What a backend with one runner at a time (the page's worker) sends it
/// next: the studio's jobs in order; to a fresh runner with nothing
/// waiting, the warm-up jobs ([`JobBackend::warm_up`]), under
/// [`WARM_UP_ID`], whose answers are nobody's. Platform-free, so its rules
/// are tested natively; the worker only sends and receives.
#[derive(Default)]
pub struct RunnerQueue {
    queue: std::collections::VecDeque<(JobId, Job)>,
    /// What every fresh runner runs first, unheard.
    warm_up: Vec<Job>,
    /// The warm-up jobs the current runner has still to run.
    warm_up_left: std::collections::VecDeque<Job>,
    /// Whether the current runner was given its warm-up (or a studio job,
    /// which warms it up as it goes).
    warmed: bool,
    running: Option<JobId>,
    warm_up_answers: usize,
}

impl RunnerQueue {
    /// A studio job, after those waiting.
    pub fn push(&mut self, id: JobId, job: Job) {
        self.queue.push_back((id, job));
    }

    /// The warm-up of every fresh runner from now on.
    pub fn set_warm_up(&mut self, jobs: Vec<Job>) {
        self.warm_up = jobs;
    }

    /// Drops job `id`: whether it was running (then the runner must stop,
    /// and [`Self::runner_dropped`] be called).
    pub fn cancel(&mut self, id: JobId) -> bool {
        self.queue.retain(|(queued, _)| *queued != id);
        self.running == Some(id)
    }

    /// The next job to send, when the runner is free: the studio's first,
    /// then what is left of the warm-up; it counts as running from now.
    pub fn next_to_send(&mut self) -> Option<(JobId, Job)> {
        if self.running.is_some() {
            return None;
        }
        if self.queue.is_empty() && !self.warmed && !self.warm_up.is_empty() {
            self.warmed = true;
            self.warm_up_left = self.warm_up.iter().cloned().collect();
        }
        let next = self
            .queue
            .pop_front()
            .or_else(|| self.warm_up_left.pop_front().map(|job| (WARM_UP_ID, job)))?;
        // A studio job on a fresh runner warms it up as it goes.
        self.warmed = true;
        self.running = Some(next.0);
        Some(next)
    }

    /// The job [`Self::next_to_send`] gave could not be sent: the runner is free.
    pub fn not_sent(&mut self) {
        self.running = None;
    }

    /// Job `id` answered (`dead`: its runner died doing it): whether the
    /// answer is a studio job's, to pass on. A warm-up that kills its
    /// runner is not tried again.
    pub fn answered(&mut self, id: JobId, dead: bool) -> bool {
        if self.running == Some(id) {
            self.running = None;
        }
        if dead {
            self.runner_dropped();
            if id == WARM_UP_ID {
                self.warm_up.clear();
            }
        }
        if id == WARM_UP_ID {
            self.warm_up_answers += 1;
            return false;
        }
        true
    }

    /// The runner stopped (cancelled, or dead): the next one is fresh.
    pub fn runner_dropped(&mut self) {
        self.running = None;
        self.warmed = false;
        self.warm_up_left.clear();
    }

    /// Warm-up jobs answered, and how many each fresh runner is given.
    pub fn warm_up_progress(&self) -> (usize, usize) {
        (self.warm_up_answers, self.warm_up.len())
    }
}

/// Jobs run at once, on the caller's thread (the answer is ready on the
/// next [`JobBackend::poll`]).
#[derive(Default)]
pub struct Inline {
    done: Vec<JobEvent>,
}

impl JobBackend for Inline {
    fn start(&mut self, id: JobId, job: Job) {
        let result = run_caught(&job);
        self.done.push(JobEvent::Done { id, result });
    }

    fn cancel(&mut self, _id: JobId) {}

    fn poll(&mut self) -> Vec<JobEvent> {
        std::mem::take(&mut self.done)
    }

    fn is_background(&self) -> bool {
        false
    }
}

/// Natively: each job on a thread of its own, the answers and progress
/// over a channel; a cancelled job stops at its next progress report.
#[cfg(not(target_arch = "wasm32"))]
pub struct Threads {
    sender: std::sync::mpsc::Sender<JobEvent>,
    receiver: std::sync::mpsc::Receiver<JobEvent>,
    /// Wakes the UI when an answer arrives.
    wake: std::sync::Arc<dyn Fn() + Send + Sync>,
    /// The running jobs' cancel flags.
    running: BTreeMap<JobId, std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

#[cfg(not(target_arch = "wasm32"))]
impl Threads {
    /// `wake` is called from the job's thread when it is done (the window
    /// repaints).
    pub fn new(wake: impl Fn() + Send + Sync + 'static) -> Self {
        let (sender, receiver) = std::sync::mpsc::channel();
        Self {
            sender,
            receiver,
            wake: std::sync::Arc::new(wake),
            running: BTreeMap::new(),
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
impl JobBackend for Threads {
    fn start(&mut self, id: JobId, job: Job) {
        use std::sync::atomic::Ordering;
        let sender = self.sender.clone();
        let wake = self.wake.clone();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        self.running.insert(id, stop.clone());
        let spawned = std::thread::Builder::new()
            .name(format!("lfd-job-{id}"))
            .spawn(move || {
                let (progress_sender, progress_wake) = (sender.clone(), wake.clone());
                let result = run_watched(
                    &job,
                    move |fraction| {
                        let _ = progress_sender.send(JobEvent::Progress { id, fraction });
                        progress_wake();
                    },
                    move || stop.load(Ordering::Relaxed),
                );
                let _ = sender.send(JobEvent::Done { id, result });
                wake();
            });
        if let Err(e) = spawned {
            let _ = self.sender.send(JobEvent::Done {
                id,
                result: Err(format!("no thread for the job: {e}")),
            });
        }
    }

    fn cancel(&mut self, id: JobId) {
        if let Some(stop) = self.running.remove(&id) {
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    }

    fn poll(&mut self) -> Vec<JobEvent> {
        let events: Vec<JobEvent> = self.receiver.try_iter().collect();
        for event in &events {
            if let JobEvent::Done { id, .. } = event {
                self.running.remove(id);
            }
        }
        events
    }

    fn is_background(&self) -> bool {
        true
    }
}

/// Which derived result a job is for: one job at a time per slot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum Slot {
    Refit,
    PolicyFit,
    Dagger,
    Lap,
    Cba,
    SedsFit,
    ModelFit,
    Library,
    Autosave,
    #[doc(hidden)]
    Probe,
}

/// A job under way.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Pending {
    pub id: JobId,
    /// What the job was made from (the cache's key).
    pub key: String,
    /// The clock when it started (seconds, `platform::clock`).
    pub started: f64,
    /// How far it is (0…1), as the job last reported.
    pub progress: f64,
}

/// The jobs of the studio: one backend, one job per slot.
pub struct Jobs {
    backend: Box<dyn JobBackend>,
    next_id: JobId,
    pending: BTreeMap<Slot, Pending>,
    finished: BTreeMap<Slot, (String, Result<JobOutput, String>)>,
    /// Answers that arrived for a job superseded or cancelled since.
    pub dropped_stale: usize,
    /// Progress reports that arrived for jobs under way, per slot (what a
    /// test reads to know a worker's progress crossed, however short the
    /// job).
    pub progress_reports: BTreeMap<Slot, usize>,
}

impl Default for Jobs {
    fn default() -> Self {
        Self::new(Box::<Inline>::default())
    }
}

impl Jobs {
    pub fn new(backend: Box<dyn JobBackend>) -> Self {
        Self {
            backend,
            next_id: 1,
            pending: BTreeMap::new(),
            finished: BTreeMap::new(),
            dropped_stale: 0,
            progress_reports: BTreeMap::new(),
        }
    }

    /// Runs jobs on `backend` from now on (the platform's choice).
    pub fn set_backend(&mut self, backend: Box<dyn JobBackend>) {
        for p in self.pending.values() {
            self.backend.cancel(p.id);
        }
        self.pending.clear();
        self.backend = backend;
    }

    pub fn is_background(&self) -> bool {
        self.backend.is_background()
    }

    /// Jobs every fresh runner of the backend runs first, unheard
    /// ([`JobBackend::warm_up`]).
    pub fn warm_up(&mut self, jobs: Vec<Job>) {
        self.backend.warm_up(jobs);
    }

    /// How many warm-up jobs have answered, of how many per fresh runner.
    pub fn warm_up_progress(&self) -> (usize, usize) {
        self.backend.warm_up_progress()
    }

    /// Asks for `job` in `slot`, made from `key`: nothing new when that
    /// is already under way; otherwise the slot's older job is cancelled
    /// and its answer will be dropped.
    pub fn submit(&mut self, slot: Slot, key: &str, job: Job, now: f64) -> JobId {
        if let Some(p) = self.pending.get(&slot).filter(|p| p.key == key) {
            return p.id;
        }
        self.cancel(slot);
        let id = self.next_id;
        self.next_id += 1;
        self.pending.insert(
            slot,
            Pending {
                id,
                key: key.to_owned(),
                started: now,
                progress: 0.0,
            },
        );
        self.backend.start(id, job);
        self.collect();
        id
    }

    /// Stops the slot's job (its answer, if it comes, is dropped).
    pub fn cancel(&mut self, slot: Slot) {
        if let Some(p) = self.pending.remove(&slot) {
            self.backend.cancel(p.id);
        }
    }

    /// The job under way in `slot`.
    pub fn pending(&self, slot: Slot) -> Option<&Pending> {
        self.pending.get(&slot)
    }

    /// Every job under way.
    pub fn all_pending(&self) -> impl Iterator<Item = (Slot, &Pending)> {
        self.pending.iter().map(|(s, p)| (*s, p))
    }

    /// Takes in what the backend finished: the answer of a slot's current
    /// job is kept for [`Self::take`]; any other is stale and dropped.
    pub fn collect(&mut self) {
        for event in self.backend.poll() {
            let (id, result) = match event {
                JobEvent::Progress { id, fraction } => {
                    if let Some((slot, p)) = self.pending.iter_mut().find(|(_, p)| p.id == id) {
                        p.progress = p.progress.max(fraction.clamp(0.0, 1.0));
                        *self.progress_reports.entry(*slot).or_default() += 1;
                    }
                    continue;
                }
                JobEvent::Done { id, result } => (id, result),
            };
            let slot = self
                .pending
                .iter()
                .find(|(_, p)| p.id == id)
                .map(|(s, _)| *s);
            match slot.and_then(|s| self.pending.remove(&s).map(|p| (s, p))) {
                Some((slot, p)) => {
                    self.finished.insert(slot, (p.key, result));
                }
                None => self.dropped_stale += 1,
            }
        }
    }

    /// Whether `slot` holds an answer not taken yet (what a caller checks
    /// before building the key to take it with).
    pub fn answered(&self, slot: Slot) -> bool {
        self.finished.contains_key(&slot)
    }

    /// The answer in `slot` for `key`, once (an answer for another key is
    /// dropped: what it was made from has changed since).
    pub fn take(&mut self, slot: Slot, key: &str) -> Option<Result<JobOutput, String>> {
        self.collect();
        let (k, _) = self.finished.get(&slot)?;
        if k != key {
            self.finished.remove(&slot);
            self.dropped_stale += 1;
            return None;
        }
        self.finished.remove(&slot).map(|(_, r)| r)
    }
}
