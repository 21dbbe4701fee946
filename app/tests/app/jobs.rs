//! The job boundary (long fits off the UI thread): a newer job supersedes
//! an older one and the older answer is dropped, a cancelled job's answer
//! is dropped, an error and a panic inside a job come back as the job's
//! error (and the backend keeps working), a job crosses as JSON unchanged,
//! and the Policies mode's Clone waits for a background fit while frames
//! go on, then drives the same learner the inline fit gives.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use egui::Vec2;
use egui_kittest::kittest::Queryable as _;
use std::sync::{Arc, Mutex};

use lfd_studio::jobs::{
    self, Inline, Job, JobBackend, JobEvent, JobId, JobOutput, Jobs, Slot, Threads,
};
use lfd_studio::modes::policies;
use lfd_studio::{Session, View};

/// A backend that holds its jobs until the test releases them: what runs
/// when is the test's, not a thread scheduler's.
#[derive(Clone, Default)]
pub struct Held(pub Arc<Mutex<HeldJobs>>);

/// Held jobs, answers not yet polled, cancellations the backend was told.
#[derive(Default)]
pub struct HeldJobs {
    pub queued: Vec<(JobId, Job)>,
    answered: Vec<JobEvent>,
    cancelled: Vec<JobId>,
}

impl Held {
    /// Runs every job held (those cancelled too: their answers must be
    /// dropped by `Jobs`, as a thread's that finishes late).
    pub fn release(&self) {
        let mut held = self.0.lock().unwrap();
        let queued = std::mem::take(&mut held.queued);
        for (id, job) in queued {
            let result = jobs::run_caught(&job);
            held.answered.push(JobEvent::Done { id, result });
        }
    }

    fn cancelled(&self) -> Vec<JobId> {
        self.0.lock().unwrap().cancelled.clone()
    }
}

impl JobBackend for Held {
    fn start(&mut self, id: JobId, job: Job) {
        self.0.lock().unwrap().queued.push((id, job));
    }
    fn cancel(&mut self, id: JobId) {
        self.0.lock().unwrap().cancelled.push(id);
    }
    fn poll(&mut self) -> Vec<JobEvent> {
        std::mem::take(&mut self.0.lock().unwrap().answered)
    }
    fn is_background(&self) -> bool {
        true
    }
}

/// An empty studio (1 000 × 700) whose jobs wait in a [`Held`] backend.
pub fn held_harness() -> (egui_kittest::Harness<'static, lfd_studio::Studio>, Held) {
    let mut h = crate::support::harness(Session::default(), Vec2::new(1000.0, 700.0), 2);
    let held = Held::default();
    h.state_mut()
        .derived
        .jobs
        .set_backend(Box::new(held.clone()));
    (h, held)
}

/// Releases the held jobs, frame after frame, until nothing is under way
/// (a job's answer may start the next: the fit, then the lap).
fn drain(h: &mut egui_kittest::Harness<'static, lfd_studio::Studio>, held: &Held) {
    for _ in 0..20 {
        held.release();
        h.run_steps(2);
        if h.state().status().jobs.is_empty() {
            return;
        }
    }
    panic!("the jobs never settled");
}

/// The Policies view on an empty session, its jobs held by the test.
fn policies_in_the_background() -> (egui_kittest::Harness<'static, lfd_studio::Studio>, Held) {
    let mut h = crate::support::harness_on(
        Session::default(),
        Vec2::new(1200.0, 760.0),
        View::Policies,
        2,
    );
    let held = Held::default();
    h.state_mut()
        .derived
        .jobs
        .set_backend(Box::new(held.clone()));
    (h, held)
}

fn probe(millis: u64) -> Job {
    Job::Probe {
        millis,
        fail: false,
        panic: false,
    }
}

/// Collects until `slot` has nothing under way (a thread's answer may take
/// a while on a busy machine: the bound is a hang bound, not a timing).
fn settle(jobs: &mut Jobs, slot: Slot) {
    for _ in 0..6000 {
        jobs.collect();
        if jobs.pending(slot).is_none() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    panic!("the job never finished");
}

#[test]
fn a_newer_job_supersedes_an_older_one_whose_answer_is_dropped() {
    let mut jobs = Jobs::new(Box::new(Threads::new(|| {})));
    let old = jobs.submit(Slot::Probe, "old", probe(300), 0.0);
    let new = jobs.submit(Slot::Probe, "new", probe(1), 0.0);
    assert!(new > old, "ids grow");
    assert_eq!(jobs.pending(Slot::Probe).unwrap().key, "new");
    settle(&mut jobs, Slot::Probe);
    // The old thread still runs to its end; wait for its answer too.
    for _ in 0..6000 {
        jobs.collect();
        if jobs.dropped_stale == 1 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert_eq!(jobs.dropped_stale, 1, "the superseded answer was dropped");
    assert_eq!(jobs.take(Slot::Probe, "old"), None, "never shown");
    // (`take` of another key drops the kept answer, so ask for the new one
    // on a fresh submission.)
    let mut jobs = Jobs::new(Box::new(Threads::new(|| {})));
    jobs.submit(Slot::Probe, "a", probe(200), 0.0);
    jobs.submit(Slot::Probe, "b", probe(1), 0.0);
    settle(&mut jobs, Slot::Probe);
    assert_eq!(jobs.take(Slot::Probe, "b"), Some(Ok(JobOutput::Probe)));
    // The same request again while it runs starts nothing new.
    let first = jobs.submit(Slot::Probe, "c", probe(50), 0.0);
    assert_eq!(jobs.submit(Slot::Probe, "c", probe(50), 0.0), first);
}

#[test]
fn a_cancelled_jobs_answer_is_dropped() {
    let mut jobs = Jobs::new(Box::new(Threads::new(|| {})));
    jobs.submit(Slot::Probe, "k", probe(50), 0.0);
    jobs.cancel(Slot::Probe);
    assert!(jobs.pending(Slot::Probe).is_none());
    for _ in 0..6000 {
        jobs.collect();
        if jobs.dropped_stale == 1 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert_eq!(jobs.dropped_stale, 1);
    assert_eq!(jobs.take(Slot::Probe, "k"), None);
}

#[test]
fn an_error_and_a_panic_inside_a_job_are_its_error_and_the_backend_goes_on() {
    for background in [false, true] {
        let mut jobs = match background {
            true => Jobs::new(Box::new(Threads::new(|| {}))),
            false => Jobs::new(Box::<Inline>::default()),
        };
        let failing = Job::Probe {
            millis: 1,
            fail: true,
            panic: false,
        };
        jobs.submit(Slot::Probe, "fail", failing, 0.0);
        settle(&mut jobs, Slot::Probe);
        let failed = jobs.take(Slot::Probe, "fail").unwrap();
        assert_eq!(failed, Err("the probe job failed on purpose".into()));
        let panicking = Job::Probe {
            millis: 1,
            fail: false,
            panic: true,
        };
        jobs.submit(Slot::Probe, "panic", panicking, 0.0);
        settle(&mut jobs, Slot::Probe);
        let panicked = jobs.take(Slot::Probe, "panic").unwrap().unwrap_err();
        assert!(panicked.contains("panicked on purpose"), "{panicked}");
        jobs.submit(Slot::Probe, "after", probe(1), 0.0);
        settle(&mut jobs, Slot::Probe);
        assert_eq!(jobs.take(Slot::Probe, "after"), Some(Ok(JobOutput::Probe)));
    }
}

/// A cancelled job on a native thread stops at its next progress report
/// (its answer is the cancellation, long before its own end: a probe of
/// 10 minutes), and its progress arrived on the way, growing.
#[test]
fn a_cancelled_native_job_stops_and_reports_progress_before() {
    let mut threads = Threads::new(|| {});
    threads.start(7, probe(600_000));
    let mut progress = Vec::new();
    let mut done = None;
    for _ in 0..60_000 {
        for event in threads.poll() {
            match event {
                JobEvent::Progress { id, fraction } => {
                    assert_eq!(id, 7);
                    progress.push(fraction);
                    if progress.len() == 2 {
                        threads.cancel(7);
                    }
                }
                JobEvent::Done { id, result } => done = Some((id, result)),
            }
        }
        if done.is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let (id, result) = done.expect("the cancelled job answered");
    assert_eq!(id, 7);
    assert_eq!(result, Err("cancelled".into()));
    // Steps of a hundredth: the probe reports 0.00, 0.01, …; the watcher
    // passes on each rise of at least 0.01.
    assert!(progress.len() >= 2, "{progress:?}");
    assert!(progress.windows(2).all(|w| w[0] < w[1]), "{progress:?}");
    assert!(
        progress.iter().all(|f| (0.0..1.0).contains(f)),
        "{progress:?}"
    );
}

/// A job's answer without the refit's stage timings (the clock's).
fn without_timings(answer: Result<JobOutput, String>) -> Result<JobOutput, String> {
    answer.map(|out| match out {
        JobOutput::Refit(mut refit) => {
            refit.0.timings = Default::default();
            JobOutput::Refit(refit)
        }
        other => other,
    })
}

/// A real fit watched: it crosses the worker's bytes unchanged, its
/// progress grows from near 0 into its last stage, the fit is the unwatched one
/// number for number, and cancelled after a few reports it ends with the
/// cancellation instead (the refit's EM, SEDS, the MLP, a DAgger
/// iteration, the stroke library's HMMs, LPV-DS).
#[test]
fn a_watched_fit_reports_its_progress_and_stops_when_cancelled() {
    use std::cell::RefCell;
    use std::rc::Rc;
    let task = lfd_core::policy::Task::default();
    let teacher = task.expert_demos(2, 300, 0.0, 1);
    let sample = Session::sample();
    let mlp = lfd_core::policy::Learner::Mlp {
        hidden: vec![8],
        epochs: 40,
        rate: 0.02,
        batch: 64,
    };
    let current = lfd_core::policy::Driver::new(&mlp, &teacher, &task, 0).unwrap();
    let fits = [
        Job::Refit(Box::new(jobs::RefitJob {
            demos: sample.content.demo_strokes(),
            params: sample.content.params.clone(),
        })),
        Job::SedsFit {
            demos: sample.content.demo_strokes(),
            params: lfd_core::ds::SedsParams::new(3),
        },
        Job::PolicyFit {
            learner: mlp.clone(),
            data: teacher.clone(),
            task: task.clone(),
        },
        Job::Dagger(Box::new(jobs::DaggerJob {
            task: task.clone(),
            learner: mlp.clone(),
            current,
            data: teacher.clone(),
            teacher: teacher.clone(),
            mix: lfd_core::policy::DaggerMix {
                beta: 0.5,
                steps: 300,
                seed: 0,
            },
            iteration: 1,
        })),
        Job::Library(Box::new(jobs::LibraryJob {
            taught: '木',
            demos: Session::from_json(lfd_studio::characters::MU_SESSION)
                .unwrap()
                .content
                .demo_list(),
            names: Vec::new(),
            params: lfd_core::character::LibraryParams::li_2018(),
        })),
        Job::ModelFit(Box::new(jobs::ModelFitJob {
            model: lfd_studio::models::ModelId::LpvDs,
            input: {
                let studio = lfd_studio::Studio::new(sample.clone());
                let out = studio.derived.fitter.output.clone().unwrap();
                lfd_studio::models::OwnedFitInput {
                    aligned: out.alignment.aligned.clone(),
                    resampled: out.resampled.clone(),
                    reference: out.alignment.reference,
                    gmm: out.gmm.model.clone(),
                    regularization: sample.content.params.regularization,
                    seed: sample.content.params.seed,
                }
            },
            settings: sample.content.models.clone(),
        })),
    ];
    // Where each job's last reporting stage starts (the stage shares in
    // the core): the refit's EM 0.1, SEDS's optimiser 0.05, the last of the
    // MLP's 5 nets 0.8, DAgger's lap 0.6, the 4th of 木's 4 strokes 0.75,
    // LPV-DS's projected gradient 0.7. A converged EM or optimiser stops
    // before its stage's end, so that start is what a last report passes.
    let last_stages = [0.1, 0.05, 0.8, 0.6, 0.75, 0.7];
    for (job, last_stage) in fits.iter().zip(last_stages) {
        // Through the worker's bytes each job and its answer cross unchanged.
        let job_bytes = jobs::encode(job).unwrap();
        assert_eq!(&jobs::decode::<Job>(&job_bytes).unwrap(), job);
        let answer: Result<JobOutput, String> =
            jobs::decode(&jobs::run_bytes(&job_bytes, |_| ())).unwrap();
        assert!(
            without_timings(answer) == without_timings(jobs::run(job)),
            "{job:.60?}: crossing changes nothing"
        );
        let seen = Rc::new(RefCell::new(Vec::new()));
        let log = seen.clone();
        let watched = jobs::run_watched(job, move |f| log.borrow_mut().push(f), || false);
        assert!(
            without_timings(watched) == without_timings(jobs::run(job)),
            "{job:.60?}: watching changes nothing"
        );
        let seen = seen.borrow().clone();
        assert!(seen.len() >= 3, "{job:.60?}: {seen:?}");
        assert!(seen.windows(2).all(|w| w[0] < w[1]), "{seen:?}");
        assert!(seen[0] < 0.2, "{job:.60?} starts near 0: {seen:?}");
        assert!(
            *seen.last().unwrap() > last_stage,
            "{job:.60?} reports into its last stage: {seen:?}"
        );
        let reports = Rc::new(RefCell::new(0));
        let count = reports.clone();
        let stopped = jobs::run_watched(
            job,
            move |_| *count.borrow_mut() += 1,
            move || *reports.borrow() >= 2,
        );
        assert_eq!(stopped, Err("cancelled".into()), "{job:.60?}");
    }
}

/// What a worker receives and sends back is `MessagePack`: the learner fitted
/// through it is the learner fitted here, number for number.
#[test]
fn a_job_crosses_as_bytes_unchanged() {
    let task = lfd_core::policy::Task::default();
    let mut data = lfd_core::policy::PolicyData::default();
    let drive = task.drive(task.start(0.0), 200, |_, pose, _| {
        (task.expert_action(pose), lfd_core::policy::Who::Expert, 1.0)
    });
    for (pose, state) in drive.poses.iter().zip(&drive.states) {
        data.push(state.clone(), task.expert_action(*pose));
    }
    let learner = lfd_core::policy::Learner::Lwr { bandwidth: 0.5 };
    let job = Job::PolicyFit {
        learner: learner.clone(),
        data: data.clone(),
        task: task.clone(),
    };
    let answer = jobs::run_bytes(&jobs::encode(&job).unwrap(), |_| ());
    let result: Result<JobOutput, String> = jobs::decode(&answer).unwrap();
    let direct = lfd_core::policy::Driver::new(&learner, &data, &task, 0).unwrap();
    assert_eq!(result, Ok(JobOutput::Policy(direct)));
    // The pipeline's whole fit crosses unchanged too (its mixture is
    // checked again when read).
    let sample = Session::sample();
    let refit = Job::Refit(Box::new(jobs::RefitJob {
        demos: sample.content.demo_strokes(),
        params: sample.content.params.clone(),
    }));
    let answer = jobs::run_bytes(&jobs::encode(&refit).unwrap(), |_| ());
    let crossed: Result<JobOutput, String> = jobs::decode(&answer).unwrap();
    let Ok(JobOutput::Refit(crossed)) = crossed else {
        panic!("not a refit: {crossed:.200?}");
    };
    let Ok(JobOutput::Refit(here)) = jobs::run(&refit) else {
        panic!("the refit failed");
    };
    assert_eq!(crossed.0.gmm.model, here.0.gmm.model);
    assert_eq!(crossed.0.regression, here.0.regression);
    assert_eq!(crossed.0.alignment, here.0.alignment);
    // A whole session crosses too (the autosave's job), and its answer is
    // the session's file.
    let autosave = Job::Autosave(Box::new(
        Session::from_json(lfd_studio::characters::MU_SESSION).unwrap(),
    ));
    assert_eq!(
        jobs::decode::<Job>(&jobs::encode(&autosave).unwrap()).unwrap(),
        autosave
    );
    let answer: Result<JobOutput, String> =
        jobs::decode(&jobs::run_bytes(&jobs::encode(&autosave).unwrap(), |_| ())).unwrap();
    let Job::Autosave(session) = &autosave else {
        unreachable!()
    };
    assert_eq!(answer, Ok(JobOutput::Autosave(session.to_json())));
    // A job the worker cannot read is an error, not a crash.
    let bad: Result<JobOutput, String> = jobs::decode(&jobs::run_bytes(b"{", |_| ())).unwrap();
    assert!(bad
        .unwrap_err()
        .starts_with("a job message that cannot be read"));
}

/// With the learner fitted in the background, Clone waits for the fit
/// (frames go on meanwhile, the view saying so) and then drives: the same
/// lap as the inline fit's.
#[test]
fn clone_waits_for_a_background_fit_and_drives_the_same_learner() {
    let inline = {
        let mut studio = lfd_studio::Studio::new(Session::default());
        policies::action(&mut studio, "expert-lap").unwrap();
        policies::action(&mut studio, "clone").unwrap();
        policies::state(&studio).unwrap().rollout.clone().unwrap()
    };
    let (mut h, held) = policies_in_the_background();
    policies::action(h.state_mut(), "expert-lap").unwrap();
    policies::action(h.state_mut(), "clone").unwrap();
    let waiting = policies::state(h.state()).unwrap().waiting.clone();
    assert_eq!(waiting, [policies::PolicyAction::Clone]);
    h.run_steps(5);
    assert!(h.state().derived.policy_fitting().is_some());
    assert!(policies::state(h.state()).unwrap().rollout.is_none());
    h.get_by_label_contains("fitting the learner in the background");
    held.release();
    h.run_steps(2);
    // The fit answered; the clone's lap is the next job.
    h.get_by_label_contains("the learner's lap in the background");
    assert!(policies::state(h.state()).unwrap().rollout.is_none());
    held.release();
    h.run_steps(2);
    let (drive, metrics) = policies::state(h.state()).unwrap().rollout.clone().unwrap();
    assert_eq!(metrics, inline.1);
    assert_eq!(drive.poses, inline.0.poses);
    assert!(policies::state(h.state()).unwrap().waiting.is_empty());
    assert!(h.state().derived.policy_fitting().is_none());
}

/// Cancel stops the fit and what waited for it (its answer, if it comes,
/// is dropped); nothing is fitted again until asked (or the pairs change).
#[test]
fn cancelling_a_background_fit_drops_it_and_what_waited() {
    let (mut h, held) = policies_in_the_background();
    policies::action(h.state_mut(), "expert-lap").unwrap();
    policies::action(h.state_mut(), "clone").unwrap();
    h.run_steps(1);
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    assert_eq!(held.cancelled().len(), 1, "the backend was told");
    assert!(h.state().derived.policy_fitting().is_none());
    assert!(h.state().derived.policy.cancelled());
    assert!(policies::state(h.state()).unwrap().waiting.is_empty());
    held.release();
    h.run_steps(3);
    assert_eq!(h.state().derived.jobs.dropped_stale, 1);
    assert!(policies::state(h.state()).unwrap().rollout.is_none());
    assert!(
        h.state().derived.policy.cancelled(),
        "not fitted again unasked"
    );
    h.get_by_label("Fit it").click();
    h.run_steps(1);
    assert!(h.state().derived.policy_fitting().is_some());
    held.release();
    h.run_steps(1);
    let policies = h.state().content().policies.clone();
    assert!(h.state_mut().derived.policy_driver(&policies).is_some());
    assert!(!h.state().derived.policy.cancelled());
}

/// A DAgger iteration in the background: the buttons pressed meanwhile
/// wait and run after it, in order; the iteration gives what the inline
/// one gives.
#[test]
fn a_background_dagger_iteration_runs_the_buttons_pressed_meanwhile_after_it() {
    let inline = {
        let mut studio = lfd_studio::Studio::new(Session::default());
        for action in ["expert-lap", "clone", "dagger", "clone"] {
            policies::action(&mut studio, action).unwrap();
        }
        policies::state(&studio).unwrap().compared.clone()
    };
    let (mut h, held) = policies_in_the_background();
    policies::action(h.state_mut(), "expert-lap").unwrap();
    policies::action(h.state_mut(), "clone").unwrap();
    drain(&mut h, &held); // the learner's fit, the clone's lap
    policies::action(h.state_mut(), "dagger").unwrap();
    policies::action(h.state_mut(), "clone").unwrap();
    h.run_steps(2);
    let waiting = policies::state(h.state()).unwrap().waiting.clone();
    assert_eq!(
        waiting,
        [policies::PolicyAction::Clone],
        "Clone waits for DAgger"
    );
    assert_eq!(h.state().status().jobs.len(), 1);
    h.get_by_label_contains("a DAgger iteration in the background");
    drain(&mut h, &held); // DAgger, then the clone's lap
    let compared = policies::state(h.state()).unwrap().compared.clone();
    let methods: Vec<&str> = compared.iter().map(|c| c.method).collect();
    assert_eq!(methods, ["BC", "DAgger", "BC"]);
    for (a, b) in compared.iter().zip(&inline) {
        assert_eq!(
            (a.method, a.labels, a.metrics),
            (b.method, b.labels, b.metrics)
        );
    }
}

/// What a background DAgger iteration was computed from changed before it
/// answered (another learner): its answer is dropped, never applied.
#[test]
fn a_stale_dagger_answer_is_dropped() {
    let (mut h, held) = policies_in_the_background();
    policies::action(h.state_mut(), "expert-lap").unwrap();
    policies::action(h.state_mut(), "dagger").unwrap();
    held.release(); // the learner's fit; DAgger is submitted next frame
    h.run_steps(2);
    assert!(h
        .state()
        .status()
        .jobs
        .iter()
        .any(|(slot, _, _)| *slot == Slot::Dagger));
    let pairs = h.state().content().policies.aggregated.len();
    h.state_mut().edit(|c| {
        c.policies.learner = lfd_core::policy::Learner::Lwr { bandwidth: 0.8 };
    });
    held.release();
    h.run_steps(2);
    assert_eq!(
        h.state().content().policies.aggregated.len(),
        pairs,
        "not applied"
    );
    assert_eq!(h.state().derived.jobs.dropped_stale, 1);
    let compared = &policies::state(h.state()).unwrap().compared;
    assert!(compared.iter().all(|c| c.method != "DAgger"));
}

/// A CBA lap in the background gives what the inline one gives: the same
/// pairs asked for, the same lap.
#[test]
fn a_background_cba_lap_is_the_inline_one() {
    let run = |background: bool| {
        let mut h = crate::support::harness_on(
            Session::default(),
            Vec2::new(1200.0, 760.0),
            View::Policies,
            2,
        );
        let held = Held::default();
        if background {
            h.state_mut()
                .derived
                .jobs
                .set_backend(Box::new(held.clone()));
        }
        policies::action(h.state_mut(), "expert-lap").unwrap();
        policies::action(h.state_mut(), "cba").unwrap();
        if background {
            h.run_steps(2);
            assert_eq!(h.state().status().jobs.len(), 1, "the CBA lap is a job");
            drain(&mut h, &held);
        }
        let compared = policies::state(h.state()).unwrap().compared.clone();
        let pairs = h.state().content().policies.clone();
        (compared, pairs)
    };
    let (inline, inline_pairs) = run(false);
    let (background, background_pairs) = run(true);
    assert_eq!(inline.len(), 1);
    assert_eq!(inline[0].method, "CBA");
    assert_eq!(background.len(), 1);
    assert_eq!(
        (background[0].labels, background[0].metrics),
        (inline[0].labels, inline[0].metrics)
    );
    assert_eq!(background_pairs, inline_pairs);
}

/// Cancel does not wait its turn: pressed behind a button that waits for
/// the fit, it stops both.
#[test]
fn cancel_does_not_queue_behind_what_it_cancels() {
    let mut studio = lfd_studio::Studio::new(Session::default());
    let held = Held::default();
    studio.derived.jobs.set_backend(Box::new(held.clone()));
    policies::action(&mut studio, "expert-lap").unwrap();
    policies::action(&mut studio, "clone").unwrap();
    policies::action(&mut studio, "cancel-fit").unwrap();
    assert!(policies::state(&studio).unwrap().waiting.is_empty());
    assert!(studio.derived.policy.cancelled());
    assert_eq!(held.cancelled().len(), 1);
}

/// A session of 40 demos (40 × 100 samples × K 6 = 24 000 units of EM
/// work, over `BACKGROUND_REFIT_WORK`) is refitted as a job: the frames go
/// on, the status says so, and the answer is the fit the UI thread makes.
/// A small session stays on the UI thread.
#[test]
fn a_large_session_is_refitted_in_the_background_and_a_small_one_is_not() {
    let wave = |k: usize| {
        let t: Vec<f64> = (0..100).map(|i| i as f64 / 50.0).collect();
        let pos: Vec<f64> = (0..100)
            .flat_map(|i| {
                let x = i as f64;
                [
                    3.0 * x,
                    40.0 * (x / 12.0 + k as f64 / 50.0).sin() + k as f64 / 10.0,
                ]
            })
            .collect();
        lfd_core::trajectory::Demonstration::single(
            lfd_core::trajectory::Stroke::new(2, t, pos).unwrap(),
        )
    };
    let mut session = Session::default();
    session.content.demos = lfd_studio::session::shared_demos((0..40).map(wave).collect());
    assert!(
        lfd_studio::fit::refit_work(40, &session.content.params)
            > lfd_studio::fit::BACKGROUND_REFIT_WORK
    );
    let inline = lfd_studio::Studio::new(session.clone());
    let expected = inline.derived.fitter.output.clone().unwrap();

    let (mut h, held) = held_harness();
    let text = session.to_json();
    assert!(h.state_mut().open_session_text("forty.json", &text));
    h.run_steps(3);
    let status = h.state().status();
    assert!(status.refitting.is_some());
    // Meanwhile a preview of every 2nd demo: 40 × 600 units is over the
    // 20 000 a preview may take, 20 × 600 is not.
    let preview = status.preview_of.unwrap();
    assert_eq!((preview.every, preview.shown, preview.of), (2, 20, 40));
    assert_eq!(
        h.state()
            .derived
            .fitter
            .output
            .as_ref()
            .unwrap()
            .resampled
            .len(),
        20
    );
    h.get_by_label_contains("refitting 40 demos in the background");
    held.release();
    h.run_steps(2);
    assert!(h.state().status().refitting.is_none());
    let got = h.state().derived.fitter.output.clone().unwrap();
    assert_eq!(got.regression, expected.regression);
    assert_eq!(got.gmm.model, expected.gmm.model);
    // A small session (the sample) is fitted in the frame that opened it.
    assert!(h
        .state_mut()
        .open_session_text("sample.json", &Session::sample().to_json()));
    h.run_steps(1);
    assert!(h.state().status().refitting.is_none());
    assert!(held.0.lock().unwrap().queued.is_empty());
    assert_eq!(
        h.state()
            .derived
            .fitter
            .output
            .as_ref()
            .unwrap()
            .resampled
            .len(),
        5
    );
}

/// LPV-DS (BIC's fits and the projected gradient: longer than a frame in
/// the page) is fitted as a job where jobs run in the background: the DS
/// view says it is being fitted, with the job's progress beside it, and
/// then shows the field the UI thread's own fit gives, number for number.
#[test]
fn lpv_ds_is_fitted_in_the_background() {
    use lfd_studio::models::ModelId;
    let inline = lfd_studio::Studio::new(Session::sample());
    let (mut h, held) = held_harness();
    assert!(h
        .state_mut()
        .open_session_text("sample.json", &Session::sample().to_json()));
    h.state_mut().show_view(View::Ds);
    h.run_steps(2);
    let status = h.state().status();
    assert!(
        status
            .jobs
            .iter()
            .any(|(slot, _, _)| *slot == Slot::ModelFit),
        "{:?}",
        status.jobs
    );
    assert_eq!(
        status.ds.unwrap().error.as_deref(),
        Some("LPV-DS is being fitted")
    );
    h.get_by_label_contains("fitting LPV-DS in the background");
    held.release();
    h.run_steps(2);
    let status = h.state().status();
    assert!(status.jobs.is_empty(), "{:?}", status.jobs);
    let ds = status.ds.unwrap();
    assert_eq!(ds.error, None);
    assert!(ds.streamlines > 0);
    let field = |s: &lfd_studio::Studio| {
        s.derived
            .model(ModelId::LpvDs)
            .unwrap()
            .concrete::<lfd_core::ds::LpvDs>()
            .unwrap()
            .unwrap()
            .clone()
    };
    let mut inline = inline;
    inline.show_view(View::Ds);
    inline.update_derived();
    assert_eq!(field(h.state()), field(&inline));
}

/// The taught library (segmentation, each stroke's DMP + GMR and HMM) is
/// learned as a job where jobs run in the background; `write 不` typed
/// meanwhile waits for it, says so, and runs when it answers — writing the
/// same strokes the inline library gives. Writing another character then
/// reuses the library (no second job).
#[test]
fn the_library_is_learned_in_the_background_and_a_command_waits_for_it() {
    let mu = Session::from_json(lfd_studio::characters::MU_SESSION).unwrap();
    assert_eq!(mu.content.characters.taught, Some('木'));
    let mut inline = lfd_studio::Studio::new(mu.clone());
    inline.run_command_line("write 不");
    let expected = inline.status().characters.unwrap().written;

    let (mut h, held) = held_harness();
    assert!(h.state_mut().open_session_text("mu.json", &mu.to_json()));
    h.run_steps(2);
    assert!(h.state().derived.library_learning().is_some());
    h.get_by_label_contains("learning the stroke library in the background");
    h.state_mut().run_command_line("write 不");
    let notice = h.state().ui.notice.clone().unwrap().text;
    assert!(
        notice.contains("being learned in the background"),
        "{notice}"
    );
    h.run_steps(1);
    let status = h.state().status().characters.unwrap();
    assert!(status.learning);
    assert_eq!(status.waiting, 1);
    held.release();
    h.run_steps(2);
    let status = h.state().status().characters.unwrap();
    assert!(!status.learning);
    assert_eq!(status.waiting, 0);
    let notice = h.state().ui.notice.clone().unwrap().text;
    assert!(notice.contains("不 (4 strokes)"), "{notice}");
    assert_eq!(
        serde_json::to_value(&status.written).unwrap(),
        serde_json::to_value(&expected).unwrap()
    );
    h.state_mut().run_command_line("write 本");
    h.run_steps(1);
    assert!(held.0.lock().unwrap().queued.is_empty(), "no second job");
    let notice = h.state().ui.notice.clone().unwrap().text;
    assert!(notice.contains("本 (5 strokes)"), "{notice}");
}

/// The page worker's queue (`RunnerQueue`): the studio's jobs go first
/// and in order; a fresh runner with nothing waiting gets the warm-up
/// once, whose answers are nobody's; after a cancel or a death the next
/// runner is warmed again; a warm-up that kills its runner is dropped.
#[test]
fn a_fresh_runner_is_warmed_up_once_behind_the_studios_jobs() {
    use jobs::{RunnerQueue, WARM_UP_ID};
    let warm = |n: u64| probe(n);
    let mut q = RunnerQueue::default();
    // Nothing to warm up with yet: nothing to send.
    assert!(q.next_to_send().is_none());
    q.set_warm_up(vec![warm(1), warm(2)]);
    assert_eq!(q.warm_up_progress(), (0, 2));
    // A fresh runner: the first warm-up job; one at a time.
    assert_eq!(q.next_to_send(), Some((WARM_UP_ID, warm(1))));
    assert!(q.next_to_send().is_none(), "one job at a time");
    // A studio job arriving meanwhile goes before the rest of the warm-up.
    q.push(7, probe(70));
    assert!(
        !q.answered(WARM_UP_ID, false),
        "a warm-up answer is nobody's"
    );
    assert_eq!(q.next_to_send(), Some((7, probe(70))));
    assert!(q.answered(7, false), "the studio's answer is passed on");
    assert_eq!(q.next_to_send(), Some((WARM_UP_ID, warm(2))));
    assert!(!q.answered(WARM_UP_ID, false));
    assert_eq!(q.warm_up_progress(), (2, 2));
    // Warmed: nothing more to send.
    assert!(q.next_to_send().is_none());
    // Cancelling the running job: the runner must stop; the next is fresh
    // and warmed again when nothing waits.
    q.push(8, probe(80));
    assert_eq!(q.next_to_send(), Some((8, probe(80))));
    assert!(q.cancel(8), "it was running");
    q.runner_dropped();
    assert_eq!(q.next_to_send(), Some((WARM_UP_ID, warm(1))));
    // A queued (not running) job's cancel leaves the runner alone.
    q.push(9, probe(90));
    assert!(!q.cancel(9));
    // A studio job that kills its runner: the next runner is warmed too.
    assert!(!q.answered(WARM_UP_ID, false));
    q.push(10, probe(100));
    assert_eq!(q.next_to_send(), Some((10, probe(100))));
    assert!(q.answered(10, true), "a death is the job's answer");
    assert_eq!(q.next_to_send(), Some((WARM_UP_ID, warm(1))));
    // A warm-up that kills its runner is not tried again.
    assert!(!q.answered(WARM_UP_ID, true));
    assert_eq!(q.warm_up_progress(), (4, 0));
    assert!(q.next_to_send().is_none());
    // A job that could not be sent frees the runner for the next.
    q.push(11, probe(110));
    q.push(12, probe(120));
    assert_eq!(q.next_to_send(), Some((11, probe(110))));
    q.not_sent();
    assert_eq!(q.next_to_send(), Some((12, probe(120))));
}
