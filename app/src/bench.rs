//! The studio's benchmarks, the same measurement natively (`lfd-studio
//! bench-refit`, `bench-arm`, `bench-policy`) and in the browser
//! (`lfdBenchRefit`, `lfdBenchArm`, `lfdBenchPolicy`), printed as JSON. The
//! timed work is the core's.

use crate::derived::{Derived, ModelNeed, Needs};
use crate::document::Document;
use crate::platform::clock;
use crate::session::Session;

/// Median of `runs` full refits of the session (milliseconds, JSON).
pub fn refit_json(session: &Session, runs: usize) -> String {
    serde_json::to_string(&crate::fit::benchmark_refit(&session.content, runs)).unwrap_or_default()
}

/// IK along the selected model's movement at 1000 points and a whole arm
/// run with ILC (median of `runs`, milliseconds, JSON).
pub fn arm_json(session: &Session, runs: usize) -> String {
    let doc = Document::new(session.content.clone());
    let mut derived = Derived::default();
    derived.update(
        &doc,
        Needs {
            models: ModelNeed::Selected,
            arm: false,
            characters: false,
        },
        false,
    );
    let content = doc.content();
    let movement = derived
        .selected(content)
        .and_then(|f| f.reproduction.as_ref().ok())
        .and_then(|r| r.movement().ok());
    let demos = derived
        .fitter
        .output
        .as_ref()
        .map(|o| o.alignment.aligned.clone())
        .unwrap_or_default();
    let Some(movement) = movement else {
        return serde_json::json!({ "error": "the session has no fitted model" }).to_string();
    };
    match lfd_core::arm::benchmark_writing(
        &movement,
        &demos,
        &content.arm.run_settings(),
        runs,
        &clock,
    ) {
        Ok(bench) => serde_json::to_string(&bench).unwrap_or_default(),
        Err(e) => serde_json::json!({ "error": e.to_string() }).to_string(),
    }
}

/// The Policies mode's costs on 5 000 teacher pairs (the scripted expert on
/// the sample road; median of `runs`, milliseconds, JSON): each learner's
/// fit (`bc_fit`), and one DAgger iteration with GMR and LWR as the studio
/// runs it per click (the mixture's lap and its labels, one refit, the
/// validation lap) — the core bench's stages, here also in the page.
pub fn policy_json(runs: usize) -> String {
    use lfd_core::policy::{dagger_step, DaggerMix, Driver, Learner, Task};
    use rand::SeedableRng;
    let task = Task::default();
    let mut pairs = task.expert_demos(
        5000usize.div_ceil(task.lap_steps()),
        task.lap_steps(),
        0.1,
        1,
    );
    pairs.states.truncate(5000);
    pairs.actions.truncate(5000);
    let runs = runs.clamp(1, 100);
    let median_ms = |f: &mut dyn FnMut()| {
        let mut times: Vec<f64> = (0..runs)
            .map(|_| {
                let t0 = clock();
                f();
                (clock() - t0) * 1e3
            })
            .collect();
        times.sort_by(f64::total_cmp);
        times[times.len() / 2]
    };
    let mut fits = serde_json::Map::new();
    // Nanoseconds per unit of the fit-work estimate (what MAX_FIT_WORK
    // bounds): the estimate's calibration on this machine.
    let mut ns_per_work = serde_json::Map::new();
    for learner in Learner::all() {
        let ms = median_ms(&mut || drop(Driver::new(&learner, &pairs, &task, 0)));
        fits.insert(learner.label().to_owned(), ms.into());
        let work = if learner.is_classifier() {
            learner.fit_work(&task.discretised(&pairs))
        } else {
            learner.fit_work(&pairs)
        };
        ns_per_work.insert(learner.label().to_owned(), (ms * 1e6 / work).into());
    }
    let mut dagger = serde_json::Map::new();
    for learner in [Learner::Gmr { k: 4 }, Learner::Lwr { bandwidth: 0.5 }] {
        let Ok(current) = Driver::new(&learner, &pairs, &task, 0) else {
            continue;
        };
        let mix = DaggerMix {
            beta: 0.5,
            steps: task.lap_steps(),
            seed: 0,
        };
        let ms = median_ms(&mut || {
            let mut data = pairs.clone();
            let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
            drop(dagger_step(
                &task,
                &learner,
                &current,
                &mut data,
                &pairs,
                mix,
                &mut rng,
                |pose| task.expert_action(pose),
            ));
        });
        dagger.insert(learner.label().to_owned(), ms.into());
    }
    serde_json::json!({
        "pairs": pairs.len(),
        "runs": runs,
        "bc_fit_ms": fits,
        "bc_fit_ns_per_work": ns_per_work,
        "dagger_iter_ms": dagger,
    })
    .to_string()
}

/// The undo scenarios [`undo_scenario_json`] measures.
pub const UNDO_SCENARIOS: [&str; 3] = ["parameter", "label", "stroke"];

/// Resident memory of this process (bytes; Linux `/proc/self/statm`).
fn resident_bytes() -> Option<u64> {
    crate::status::memory_bytes()
}

/// What 200 undo steps of `scenario` keep (JSON): resident memory grown
/// over the steps, on a session of 100 demos × 2 000 samples and a
/// 5 000-pair policy. `parameter`: a slider's value changed 200 times;
/// `label`: 200 labelled pairs added one at a time (a CBA lap taught by
/// hand); `stroke`: 200 strokes of 2 000 samples added. Run each in a
/// fresh process (`lfd-studio bench-undo` does), so freed memory of one
/// scenario is not reused by the next.
pub fn undo_scenario_json(scenario: &str) -> String {
    use lfd_core::trajectory::{Demonstration, Stroke};
    let samples = 2000;
    let stroke = |k: usize| {
        let times: Vec<f64> = (0..samples).map(|i| i as f64 * 0.01).collect();
        let positions: Vec<f64> = (0..samples)
            .flat_map(|i| {
                let t = i as f64 / samples as f64;
                [t * 100.0, (t * 6.0 + k as f64).sin() * 20.0]
            })
            .collect();
        Stroke::new(2, times, positions).ok()
    };
    let mut content = Session::sample().content;
    let demos = (0..100)
        .filter_map(stroke)
        .map(Demonstration::single)
        .collect::<Vec<_>>();
    content.demos = crate::session::shared_demos(demos);
    let task = lfd_core::policy::Task::default();
    let mut pairs = task.expert_demos(8, task.lap_steps(), 0.1, 1);
    pairs.states.truncate(5000);
    pairs.actions.truncate(5000);
    let mut policies = content.policies.clone();
    policies.teacher = pairs;
    content.policies = policies;
    let new_stroke = stroke(7).map(Demonstration::single);
    let mut doc = Document::new(content);
    let before = resident_bytes();
    for i in 0..200 {
        doc.edit(|c| match scenario {
            "parameter" => c.params.band = 1 + i % 99,
            "label" => c
                .policies
                .aggregated
                .push(vec![0.0, i as f64 * 1e-3, 0.0], 0.1),
            _ => c.demos.extend(new_stroke.clone().map(Into::into)),
        });
    }
    let after = resident_bytes();
    let grown = before.zip(after).map(|(b, a)| a.saturating_sub(b));
    serde_json::json!({
        "scenario": scenario,
        "undo_steps": 200,
        "demos": doc.content().demos.len(),
        "policy_pairs": doc.content().policies.teacher.len() + doc.content().policies.aggregated.len(),
        "resident_mb_grown": grown.map(|b| b as f64 / 1e6),
    })
    .to_string()
}

/// A session of `demos` demonstrations × `samples` samples each (the
/// scale of the 1 000 × 1 000): the sample's settings, each demo
/// a wave of its own phase, amplitude and duration with a little seeded
/// noise, coordinates rounded as a tablet reports them (0.01 px, 1 ms).
pub fn scale_session(demos: usize, samples: usize) -> Session {
    use lfd_core::trajectory::{Demonstration, Stroke};
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let round = |v: f64, step: f64| (v / step).round() * step;
    let samples = samples.max(2);
    let strokes = (0..demos).filter_map(|k| {
        let duration = 1.0 + 0.5 * rng.random::<f64>();
        let phase = 0.6 * rng.random::<f64>();
        let amplitude = 50.0 + 20.0 * rng.random::<f64>();
        let times: Vec<f64> = (0..samples)
            .map(|i| round(duration * i as f64 / (samples - 1) as f64, 1e-3))
            .collect();
        let positions: Vec<f64> = (0..samples)
            .flat_map(|i| {
                let s = i as f64 / (samples - 1) as f64;
                let jitter = rng.random::<f64>() - 0.5;
                [
                    round(-160.0 + 320.0 * s + jitter, 0.01),
                    round(
                        amplitude * (std::f64::consts::TAU * s + phase).sin() + k as f64 * 0.01,
                        0.01,
                    ),
                ]
            })
            .collect();
        // Times rounded to 1 ms stay increasing at up to 1 000 samples a
        // second; beyond, dedupe the equal ones (as a tablet's driver does).
        Stroke::new(2, times, positions).ok()
    });
    let mut session = Session::sample();
    session.content.demos =
        crate::session::shared_demos(strokes.map(Demonstration::single).collect());
    session
}

/// The 1 000 × 1 000 measurement (JSON): the file's size; reading it in
/// one go, and over frames as the studio does (the longest step at its
/// 8 ms budget); the first full fit and the subsample preview; and what
/// the studio holds with the session open and fitted (resident growth over
/// the file's text alone, Linux; run in a fresh process).
#[cfg(not(target_arch = "wasm32"))]
pub fn scale_json(demos: usize, samples: usize) -> String {
    let clock = crate::clock::clock;
    let text = scale_session(demos, samples).to_json();
    let with_text = resident_bytes();
    let started = clock();
    let one_go = Session::from_json(&text);
    let one_go_ms = (clock() - started) * 1e3;
    let mut reader = crate::session::SessionReader::new(text.clone());
    let (mut steps, mut longest, started) = (0, 0.0_f64, clock());
    let read = loop {
        let t = clock();
        let done = reader.step(0.008, &clock);
        longest = longest.max(clock() - t);
        steps += 1;
        if let Some(done) = done {
            break done;
        }
    };
    let read_ms = (clock() - started) * 1e3;
    let same = match (&read, &one_go) {
        (Ok(a), Ok(b)) => Some(a.content == b.content),
        _ => None,
    };
    drop(one_go);
    let Ok(session) = read else {
        return serde_json::json!({ "error": read.err().map(|e| e.to_string()) }).to_string();
    };
    let demo_strokes = session.content.demo_strokes();
    let params = session.content.params.clone();
    let started = clock();
    let fit = crate::fit::full_fit(&demo_strokes, &params, &clock);
    let fit_ms = (clock() - started) * 1e3;
    let every = crate::fit::preview_subsample(demo_strokes.len(), &params);
    let sub: Vec<_> = demo_strokes.iter().step_by(every).cloned().collect();
    let started = clock();
    let preview_fit = crate::fit::full_fit(&sub, &params, &clock);
    let preview_ms = (clock() - started) * 1e3;
    drop((demo_strokes, sub, fit.as_ref().ok().cloned()));
    // The studio with the session open and fitted, the text dropped.
    let file_mb = text.len() as f64 / 1e6;
    drop(text);
    let studio = crate::Studio::new(session);
    let with_studio = resident_bytes();
    let mb =
        |b: Option<u64>, a: Option<u64>| b.zip(a).map(|(b, a)| a as f64 / 1e6 - b as f64 / 1e6);
    serde_json::json!({
        "demos": demos,
        "samples": samples,
        "file_mb": file_mb,
        "read_in_one_go_ms": one_go_ms,
        "read_over_frames_ms": read_ms,
        "read_steps": steps,
        "read_longest_step_ms": longest * 1e3,
        "read_same_session": same,
        "first_fit_ms": fit_ms,
        "first_fit_error": fit.err().map(|e| e.to_string()),
        "fit_work": crate::fit::refit_work(demos, &params),
        "preview_every": every,
        "preview_demos": demos.div_ceil(every),
        "preview_fit_ms": preview_ms,
        "preview_fit_error": preview_fit.err().map(|e| e.to_string()),
        "samples_mb": (demos * samples * 3 * 8) as f64 / 1e6,
        "studio_fitted": studio.derived.fitter.output.is_some(),
        "resident_mb_with_text": with_text.map(|b| b as f64 / 1e6),
        "resident_mb_studio_over_text": mb(with_text, with_studio),
    })
    .to_string()
}
