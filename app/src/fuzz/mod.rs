//! A seeded mutation fuzzer over everything that enters the studio from
//! outside: session JSON (structured mutations of a mode's content — the
//! sample's demos, the policies' road and pairs and learner, the taught
//! character, the DS and arm settings — extreme numbers, wrong types,
//! missing and unknown keys, resized arrays — and raw byte damage), CSV
//! imports, the whole chain a loaded session drives (fit → every model →
//! every view drawn on a CPU-only egui context → the arm), and each mode's
//! actions ([`modes`]: buttons by name, pointer gestures as input events).
//! Each case must: not panic, not hang (the supervisor's timeout), and —
//! when it loads, and after every action — save and load back equal, with
//! finite fit outputs. How
//! long a case takes is measured, not asserted: cases slower than
//! [`SLOW_CASE_S`] are listed in the report (`lfd-studio fuzz` prints them,
//! and fails on them only when given `--case-budget-s`), since a test on a
//! shared, busy machine cannot tell a slow case from a slow machine.
//!
//! [`supervise`] runs the cases in child processes (`lfd-studio
//! fuzz-child`) under an address-space limit and a hang timeout, so an
//! abort or a hang is one reported case, not the end of the run.
//! `app/tests/app/fuzz.rs` runs a bounded pass in CI; the long run is
//! `lfd-studio fuzz --cases 1000000` (release build).

use rand::{Rng, SeedableRng};
use serde_json::Value;

use crate::session::Session;
use crate::studio::Studio;

pub mod modes;
pub use modes::{Mode, MODES};

/// A case slower than this is listed as slow (the bound on user-driven
/// work that the release long run measures against).
pub const SLOW_CASE_S: f64 = 1.0;

/// What a run found.
#[derive(Debug, Default)]
pub struct Report {
    pub cases: usize,
    /// Sessions that loaded (the rest were refused with an error).
    pub loaded: usize,
    /// Of those, how many drove the whole chain (fit, models, views, arm).
    pub chained: usize,
    pub csv_imported: usize,
    /// Per mode (in [`MODES`] order): cases, sessions loaded, actions run.
    pub modes: [ModeTally; MODES.len()],
    pub slowest_s: f64,
    /// Cases slower than [`SLOW_CASE_S`], with their seeds and seconds: a
    /// measurement (a busy machine makes any case slow), not a failure.
    pub slow: Vec<String>,
    /// Every property that failed, with the case's seed.
    pub failures: Vec<String>,
}

/// One mode's share of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ModeTally {
    pub cases: usize,
    pub loaded: usize,
    pub actions: usize,
}

impl Report {
    /// The case mix, one line per mode.
    pub fn mix(&self) -> String {
        MODES
            .iter()
            .zip(&self.modes)
            .map(|(m, t)| {
                format!(
                    "{}: {} cases, {} loaded, {} actions",
                    m.name(),
                    t.cases,
                    t.loaded,
                    t.actions
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    }
}

const EXTREMES: [f64; 14] = [
    0.0, -1.0, 1.0, 2.0, 1e-9, 1e9, 1e39, -1e39, 1e150, 1e308, -1e308, 9000.0, 4e9, 1.8e19,
];

fn mutate_value(v: &mut Value, rng: &mut impl Rng, depth: usize) {
    match v {
        Value::Object(map) if !map.is_empty() => {
            let keys: Vec<String> = map.keys().cloned().collect();
            let key = &keys[rng.random_range(0..keys.len())];
            match rng.random_range(0..10) {
                0 => {
                    map.remove(key);
                }
                1 => {
                    map.insert(format!("{key}s"), Value::Null);
                }
                _ => {
                    if let Some(child) = map.get_mut(key) {
                        mutate_value(child, rng, depth + 1);
                    }
                }
            }
        }
        Value::Array(items) if !items.is_empty() => match rng.random_range(0..8) {
            0 => items.truncate(rng.random_range(0..items.len())),
            1 => {
                let i = rng.random_range(0..items.len());
                let copy = items[i].clone();
                items.insert(i, copy);
            }
            2 if depth > 0 => *v = Value::Array(Vec::new()),
            _ => {
                let i = rng.random_range(0..items.len());
                mutate_value(&mut items[i], rng, depth + 1);
            }
        },
        Value::Number(_) | Value::Bool(_) | Value::Null | Value::String(_) => {
            *v = match rng.random_range(0..10) {
                0 => Value::String("3".into()),
                1 => Value::Bool(true),
                2 => Value::Null,
                3 => serde_json::json!(u64::MAX),
                4 => serde_json::json!(-3),
                _ => serde_json::json!(EXTREMES[rng.random_range(0..EXTREMES.len())]),
            };
        }
        _ => {}
    }
}

/// A mutation that keeps the file's shape (numbers stay numbers, arrays
/// arrays): what a hand edit or a slider's extreme does to a mode's
/// content, so that most such files load and the mode's actions run on
/// them.
fn mutate_gently(v: &mut Value, rng: &mut impl Rng) {
    match v {
        Value::Object(map) if !map.is_empty() => {
            let keys: Vec<String> = map.keys().cloned().collect();
            let key = &keys[rng.random_range(0..keys.len())];
            if let Some(child) = map.get_mut(key) {
                mutate_gently(child, rng);
            }
        }
        Value::Array(items) if !items.is_empty() => match rng.random_range(0..6) {
            0 => items.truncate(rng.random_range(0..items.len())),
            1 => {
                let i = rng.random_range(0..items.len());
                let copy = items[i].clone();
                items.insert(i, copy);
            }
            2 => {
                let (i, j) = (
                    rng.random_range(0..items.len()),
                    rng.random_range(0..items.len()),
                );
                items.swap(i, j);
            }
            _ => {
                let i = rng.random_range(0..items.len());
                mutate_gently(&mut items[i], rng);
            }
        },
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(0.0);
            let y = match rng.random_range(0..6) {
                0 => x * rng.random_range(0.0..2.0),
                1 => x + rng.random_range(-1.0..1.0),
                2 => -x,
                3 => f64::from(rng.random_range(0..=20u8)),
                4 => EXTREMES[rng.random_range(0..EXTREMES.len())],
                _ => x * 10f64.powi(rng.random_range(-6..=6)),
            };
            // Integers stay integers where the file had one.
            *v = if n.is_f64() {
                serde_json::json!(y)
            } else {
                serde_json::json!(y.round().abs() as u64)
            };
        }
        Value::Bool(b) => *b = !*b,
        _ => {}
    }
}

/// A mutated session file from `seed`.
pub fn session_case(base: &Value, seed: u64) -> String {
    mode_session_case(base, Mode::Trajectories, seed)
}

/// A mutated session file of `mode`'s base from `seed` (the mutations
/// mostly in the mode's own content).
fn mode_session_case(base: &Value, mode: Mode, seed: u64) -> String {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut v = base.clone();
    for _ in 0..rng.random_range(1..4) {
        if mode == Mode::Trajectories {
            mutate_value(&mut v, &mut rng, 0);
        } else if rng.random_range(0..3) == 0 {
            mutate_value(modes::target(&mut v, mode, &mut rng), &mut rng, 1);
        } else {
            mutate_gently(modes::target(&mut v, mode, &mut rng), &mut rng);
        }
    }
    let mut text = v.to_string();
    if rng.random_range(0..8) == 0 {
        // Raw damage: a cut or a flipped byte (kept valid UTF-8).
        let mut bytes = text.into_bytes();
        let at = rng.random_range(0..bytes.len().max(1));
        if rng.random_bool(0.5) {
            bytes.truncate(at);
        } else if let Some(b) = bytes.get_mut(at) {
            *b = b"0{}[],\":e-9"[rng.random_range(0..11)];
        }
        text = String::from_utf8_lossy(&bytes).into_owned();
    }
    text
}

/// A mutated CSV of `base` (the sample's demos) from `seed`.
pub fn csv_case(base: &str, seed: u64) -> String {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mut lines: Vec<String> = base.lines().map(str::to_owned).collect();
    for _ in 0..rng.random_range(1..4) {
        let i = rng.random_range(0..lines.len());
        let mut fields: Vec<String> = lines[i].split(',').map(str::to_owned).collect();
        let f = rng.random_range(0..fields.len());
        fields[f] = match rng.random_range(0..7) {
            0 => "NaN".into(),
            1 => String::new(),
            2 => "1e308".into(),
            3 => "x".into(),
            4 => rng.random_range(0..40_000u32).to_string(),
            5 => "-1".into(),
            _ => "pressure".into(),
        };
        if rng.random_range(0..6) == 0 {
            fields.pop();
        }
        lines[i] = fields.join(",");
    }
    lines.join("\n")
}

/// What to run: `cases` cases from case index `from`, derived from `seed`;
/// about one loaded session in `chain_every` drives the whole chain (the arm
/// costs tens of milliseconds).
#[derive(Clone, Copy, Debug)]
pub struct Plan {
    pub from: u64,
    pub cases: u64,
    pub seed: u64,
    pub chain_every: u64,
}

impl Plan {
    fn case_seed(&self, case: u64) -> u64 {
        self.seed.wrapping_mul(1_000_003).wrapping_add(case)
    }
}

/// A fault the harness injects into a case, to test that the supervisor
/// catches what `catch_unwind` cannot (an abort, a hang).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    Abort(u64),
    Hang(u64),
    /// Asks for 1 GiB (dies under a smaller memory limit).
    Alloc(u64),
}

impl std::str::FromStr for Fault {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let parse = |n: &str| n.parse().map_err(|_| format!("bad case index in `{s}`"));
        match s.split_once('@') {
            Some(("abort", n)) => Ok(Self::Abort(parse(n)?)),
            Some(("hang", n)) => Ok(Self::Hang(parse(n)?)),
            Some(("alloc", n)) => Ok(Self::Alloc(parse(n)?)),
            _ => Err(format!(
                "`{s}`: expected abort@CASE, hang@CASE or alloc@CASE"
            )),
        }
    }
}

/// What one case did (or which property it broke).
pub enum Event {
    Started(u64),
    Finished {
        case: u64,
        seconds: f64,
        outcome: Result<CaseResult, String>,
    },
}

/// Runs the cases of `plan` in this process, reporting each to `on_event`.
/// A panic is caught and reported; an abort or a hang is not (that is what
/// [`supervise`] is for).
pub fn run_in_process(plan: Plan, faults: &[Fault], mut on_event: impl FnMut(Event)) {
    let bases = modes::Bases::new();
    let csv = Session::sample().content.export_csv().unwrap_or_default();
    let recordings = recording_bases();
    for case in plan.from..plan.from.saturating_add(plan.cases) {
        on_event(Event::Started(case));
        if faults.contains(&Fault::Abort(case)) {
            std::process::abort();
        }
        if faults.contains(&Fault::Alloc(case)) {
            std::hint::black_box(vec![1u8; 1 << 30]);
        }
        if faults.contains(&Fault::Hang(case)) {
            loop {
                std::thread::sleep(std::time::Duration::from_secs(1));
            }
        }
        let case_seed = plan.case_seed(case);
        let chain = case_seed % plan.chain_every.max(1) == 0;
        let started = crate::platform::clock();
        let outcome =
            std::panic::catch_unwind(|| one_case(&bases, &csv, &recordings, case_seed, chain))
                .unwrap_or_else(|_| Err("panicked".into()));
        on_event(Event::Finished {
            case,
            seconds: crate::platform::clock() - started,
            outcome,
        });
    }
}

impl Report {
    fn record(&mut self, plan: &Plan, event: Event) {
        let Event::Finished {
            case,
            seconds,
            outcome,
        } = event
        else {
            return;
        };
        let case_seed = plan.case_seed(case);
        self.cases += 1;
        self.slowest_s = self.slowest_s.max(seconds);
        match outcome {
            Ok(result) => {
                self.loaded += usize::from(result.loaded);
                self.chained += usize::from(result.chained);
                self.csv_imported += usize::from(result.csv_imported);
                let tally = &mut self.modes[result.mode.index()];
                tally.cases += 1;
                tally.loaded += usize::from(result.loaded);
                tally.actions += result.actions;
            }
            Err(failure) => self
                .failures
                .push(format!("case {case} (seed {case_seed}): {failure}")),
        }
        if seconds > SLOW_CASE_S {
            self.slow
                .push(format!("case {case} (seed {case_seed}): {seconds:.2} s"));
        }
    }
}

/// Runs `plan` in this process and collects the report.
pub fn run(plan: Plan) -> Report {
    let mut report = Report::default();
    run_in_process(plan, &[], |event| report.record(&plan, event));
    report
}

/// The child's side of [`supervise`]: every event as one line on stdout.
pub fn serve_child(plan: Plan, faults: &[Fault]) {
    use std::io::Write;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    run_in_process(plan, faults, |event| {
        let line = match event {
            Event::Started(case) => format!("started {case}"),
            Event::Finished {
                case,
                seconds,
                outcome: Ok(r),
            } => format!(
                "ok {case} {seconds} {} {} {} {} {}",
                u8::from(r.loaded),
                u8::from(r.chained),
                u8::from(r.csv_imported),
                r.mode.index(),
                r.actions
            ),
            Event::Finished {
                case,
                seconds,
                outcome: Err(failure),
            } => format!("failed {case} {seconds} {}", failure.replace('\n', " ")),
        };
        // The supervisor must see `started` before a case can abort.
        let _ = writeln!(out, "{line}").and_then(|()| out.flush());
    });
}

fn parse_child_line(line: &str) -> Option<Event> {
    let mut words = line.splitn(4, ' ');
    let kind = words.next()?;
    let case: u64 = words.next()?.parse().ok()?;
    if kind == "started" {
        return Some(Event::Started(case));
    }
    let seconds: f64 = words.next()?.parse().ok()?;
    let rest = words.next().unwrap_or_default();
    let outcome = match kind {
        "ok" => {
            let word = |i: usize| rest.split(' ').nth(i);
            let flag = |i: usize| word(i) == Some("1");
            let number = |i: usize| word(i).and_then(|w| w.parse::<usize>().ok()).unwrap_or(0);
            Ok(CaseResult {
                loaded: flag(0),
                chained: flag(1),
                csv_imported: flag(2),
                mode: MODES[number(3).min(MODES.len() - 1)],
                actions: number(4),
            })
        }
        _ => Err(rest.to_owned()),
    };
    Some(Event::Finished {
        case,
        seconds,
        outcome,
    })
}

/// How the supervisor isolates cases.
#[derive(Clone, Debug)]
pub struct Isolation {
    /// The binary whose `fuzz-child` subcommand runs cases.
    pub exe: std::path::PathBuf,
    /// Address-space limit of the child (`ulimit -v`): an allocation beyond
    /// it fails, the child aborts, the case is reported.
    pub memory_limit_mb: u64,
    /// A case silent for longer is a hang: the child is killed.
    pub hang_after_s: f64,
    pub faults: Vec<Fault>,
}

/// Runs `plan` in child processes under `isolation`: a case that aborts
/// (e.g. an allocation over the memory limit) or hangs kills only its
/// child; it is reported with its seed and the run goes on from the next
/// case in a new child.
pub fn supervise(plan: Plan, isolation: &Isolation) -> Report {
    supervise_with_progress(plan, isolation, |_| {})
}

/// [`supervise`], calling `progress` with the report so far after every
/// 10 000 cases (the long run prints it).
pub fn supervise_with_progress(
    plan: Plan,
    isolation: &Isolation,
    mut progress: impl FnMut(&Report),
) -> Report {
    use std::io::BufRead;
    use std::process::{Command, Stdio};
    use std::sync::mpsc;

    let mut report = Report::default();
    let end = plan.from.saturating_add(plan.cases);
    let mut next = plan.from;
    while next < end {
        let mut command = Command::new("sh");
        command
            .arg("-c")
            .arg(format!(
                "ulimit -v {} && exec \"$0\" \"$@\"",
                isolation.memory_limit_mb * 1024
            ))
            .arg(&isolation.exe)
            .args(["fuzz-child", "--from", &next.to_string()])
            .args(["--cases", &(end - next).to_string()])
            .args(["--seed", &plan.seed.to_string()])
            .args(["--chain-every", &plan.chain_every.to_string()]);
        for fault in &isolation.faults {
            let text = match fault {
                Fault::Abort(c) => format!("abort@{c}"),
                Fault::Hang(c) => format!("hang@{c}"),
                Fault::Alloc(c) => format!("alloc@{c}"),
            };
            command.args(["--fault", &text]);
        }
        let mut child = match command.stdout(Stdio::piped()).stderr(Stdio::null()).spawn() {
            Ok(child) => child,
            Err(e) => {
                report.failures.push(format!("cannot start the child: {e}"));
                return report;
            }
        };
        let Some(stdout) = child.stdout.take() else {
            report.failures.push("the child has no stdout".into());
            return report;
        };
        let (lines_tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if lines_tx.send(line).is_err() {
                    break;
                }
            }
        });
        let timeout = std::time::Duration::from_secs_f64(isolation.hang_after_s);
        let mut current = None;
        let died = loop {
            match lines.recv_timeout(timeout) {
                Ok(line) => match parse_child_line(&line) {
                    Some(Event::Started(case)) => current = Some(case),
                    Some(event @ Event::Finished { case, .. }) => {
                        report.record(&plan, event);
                        if report.cases % 10_000 == 0 {
                            progress(&report);
                        }
                        next = case + 1;
                        current = None;
                    }
                    None => {}
                },
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    let _ = child.kill();
                    break Some(format!("hung (silent for {:.0} s)", isolation.hang_after_s));
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    break current.map(|_| match child.wait() {
                        Ok(status) => format!("the process died ({status})"),
                        Err(e) => format!("the process died ({e})"),
                    });
                }
            }
        };
        let _ = child.wait();
        match (died, current) {
            (Some(why), Some(case)) => {
                report.cases += 1;
                report.failures.push(format!(
                    "case {case} (seed {}): {why}",
                    plan.case_seed(case)
                ));
                next = case + 1;
            }
            (Some(why), None) => {
                report
                    .failures
                    .push(format!("the child {why} between cases"));
                return report;
            }
            (None, _) => {
                if next < end {
                    report
                        .failures
                        .push(format!("the child stopped early, before case {next}"));
                    return report;
                }
            }
        }
    }
    report
}

pub struct CaseResult {
    pub loaded: bool,
    pub chained: bool,
    pub csv_imported: bool,
    pub mode: Mode,
    /// The mode's actions run after loading.
    pub actions: usize,
}

/// A robot's recordings to mutate: a Baxter joint CSV (the arm writing a
/// short stroke, with the recorder's gripper column) and an end-effector
/// `time,x,y,z` of the same tips.
pub fn recording_bases() -> [String; 2] {
    let stroke = lfd_core::trajectory::Stroke::new(
        2,
        (0..40).map(|i| f64::from(i) * 0.02).collect(),
        (0..40)
            .flat_map(|i| [f64::from(i) * 3.0, 20.0 * (f64::from(i) * 0.2).sin()])
            .collect(),
    );
    let samples = stroke
        .ok()
        .and_then(|s| crate::mcap_out::joint_samples(&[s]).ok())
        .unwrap_or_default();
    let mut joints =
        String::from("time,left_s0,left_s1,left_e0,left_e1,left_w0,left_w1,left_w2,left_gripper\n");
    let mut tips = String::from("time,x,y,z\n");
    let page = lfd_core::arm::Page::default();
    for s in &samples {
        let q: Vec<String> = s.position.iter().map(f64::to_string).collect();
        joints.push_str(&format!("{},{},100\n", s.time, q.join(",")));
        let lift = if s.pen_down { 0.0 } else { 0.02 };
        let p = page.point(s.page[0], s.page[1], lift);
        tips.push_str(&format!("{},{},{},{}\n", s.time, p.x, p.y, p.z));
    }
    [joints, tips]
}

fn one_case(
    bases: &modes::Bases,
    csv: &str,
    recordings: &[String; 2],
    seed: u64,
    chain: bool,
) -> Result<CaseResult, String> {
    let mode = modes::mode_of_case(seed);
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed ^ 0x6d6f_6465);
    let base = bases.base(mode, &mut rng);
    let text = mode_session_case(&base, mode, seed);
    let mut result = CaseResult {
        loaded: false,
        chained: false,
        csv_imported: false,
        mode,
        actions: 0,
    };
    if mode == Mode::Trajectories {
        let mut studio = Studio::new(Session::sample());
        // A third of them a robot's recording (joint space, end effector).
        let base = match seed % 3 {
            0 => csv,
            k => &recordings[k as usize - 1],
        };
        result.csv_imported = studio.import_csv_text("fuzz.csv", &csv_case(base, seed));
    }
    let Ok(session) = Session::from_json(&text) else {
        return Ok(result);
    };
    result.loaded = true;
    // Save → load: the same session.
    let again = Session::from_json(&session.to_json())
        .map_err(|e| format!("a loaded session does not load back: {e}"))?;
    if again != session {
        return Err("save → load changed the session".into());
    }
    if mode != Mode::Trajectories {
        // The mode's actions, each followed by save → open.
        let mut studio = Studio::new(session);
        studio.ui.show_hud = false;
        let ctx = egui::Context::default();
        let mut done = Vec::new();
        for _ in 0..rng.random_range(1..5) {
            done.push(modes::act(&ctx, &mut studio, mode, &mut rng));
            result.actions += 1;
            modes::saves_and_opens_equal(&studio)
                .map_err(|e| format!("{} after {}: {e}", mode.name(), done.join(", ")))?;
        }
        return Ok(result);
    }
    if !chain {
        return Ok(result);
    }
    // The whole chain: every view drawn (CPU only), the arm run.
    let mut studio = Studio::new(session);
    studio.ui.show_hud = false;
    let ctx = egui::Context::default();
    for view in crate::modes::all_views() {
        let mut output = ctx.run_ui(egui::RawInput::default(), |ui| {
            studio.view_ui(ui, view);
        });
        // No renderer here: the textures (the DTW heatmap) are dropped.
        output.textures_delta.clear();
    }
    if let Some(out) = &studio.derived.fitter.output {
        let finite = out.regression.means.iter().all(|v| v.is_finite())
            && out.gmm.log_likelihood.is_finite();
        if !finite {
            return Err("the fit returned non-finite numbers as Ok".into());
        }
    }
    result.chained = true;
    Ok(result)
}
