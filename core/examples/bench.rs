//! The live-refit benchmark: resample 7 LASA demos to P points → DTW-align to
//! the first (band 20) → GMM K = 6 on (t, x, y), tolerance 1e-3 → GMR at P
//! times. Prints one JSON line per stage with the median over repeated runs.
//!
//! ```text
//! cargo run --release -p lfd-core --example bench -- [--json] [--points P]
//!     [--shape NAME] [--repeats R] [--peers]
//! ```
//! Without `--points` both P = 200 and P = 1000 run. `--peers` also runs the
//! same pipeline on the same data with dtaidistance, scikit-learn and gmr
//! (core/scripts/peers.sh sets up their venv; its server stays running and
//! each stage alternates ours and theirs in chunks, so both sides see the
//! same spell of the shared machine) and prints the ratio per stage and
//! round (`--rounds`, default 3).
//! The `dmp` (fit 30 basis + rollout of P points) and `promp` (fit 20 basis on
//! the 7 demos + condition on 2 via-points) stages compare with
//! `movement_primitives`. `arm_ik` solves the Baxter arm's IK (pen tip and
//! axis) along the first demo mapped onto the page, P warm-started targets;
//! its iteration count is the total over the P targets.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use lfd_core::arm::{Arm, IkOptions, Page, PageMapping};
use lfd_core::dmp::{DmpConfig, DmpParams};
use lfd_core::dtw::align;
use lfd_core::pipeline::{refit, PipelineParams};
use lfd_core::promp::{ProMpParams, ViaPoint};
use lfd_core::trajectory::{time_position_rows, Stroke};
use serde_json::{json, Value};

struct Args {
    json: bool,
    points: Vec<usize>,
    shape: String,
    repeats: Option<usize>,
    peers: bool,
    /// Rounds of the paired stages (each ratio is of one round's pair).
    rounds: usize,
    init_table: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        json: false,
        points: vec![200, 1000],
        shape: "Angle".into(),
        repeats: None,
        peers: false,
        rounds: 3,
        init_table: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--json" => args.json = true,
            "--peers" => args.peers = true,
            "--init-table" => args.init_table = true,
            "--points" => {
                let p = value("--points")?;
                args.points = vec![p
                    .parse()
                    .map_err(|_| format!("--points {p}: not a number"))?];
            }
            "--shape" => args.shape = value("--shape")?,
            "--rounds" => {
                let r = value("--rounds")?;
                args.rounds = r
                    .parse::<usize>()
                    .map_err(|_| format!("--rounds {r}: not a number"))?
                    .max(1);
            }
            "--repeats" => {
                let r = value("--repeats")?;
                args.repeats = Some(
                    r.parse()
                        .map_err(|_| format!("--repeats {r}: not a number"))?,
                );
            }
            "-h" | "--help" => {
                println!(
                    "bench [--json] [--points P] [--shape NAME] [--repeats R] [--peers [--rounds N]]"
                );
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    Ok(args)
}

fn scripts_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts")
}

/// The LASA folder, fetched by the project script when missing.
fn lasa_dir() -> Result<PathBuf, String> {
    let dir = lfd_core::lasa::default_dir();
    if dir.join("Angle.mat").exists() {
        return Ok(dir);
    }
    eprintln!("LASA data not found in {}; fetching it…", dir.display());
    let out = Command::new("bash")
        .arg(scripts_dir().join("fetch-lasa.sh"))
        .output()
        .map_err(|e| format!("cannot run fetch-lasa.sh: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "fetch-lasa.sh failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

struct StageResult {
    stage: &'static str,
    median_s: f64,
    /// The least of the repeats: what the stage costs when the shared
    /// machine lets it run undisturbed (noise only ever adds time).
    least_s: f64,
    iters: Option<usize>,
    /// The arithmetic the stage must do: floating-point operations, and
    /// (DTW) the cells of the cost matrices.
    work: Option<Work>,
    /// The Python peer's timing of the same stage, measured alternating
    /// with ours, and its reply (peer name, EM iterations, thread pools).
    peer: Option<(Timing, Value)>,
}

/// A stage's median and least repeat.
#[derive(Clone, Copy)]
struct Timing {
    median: f64,
    least: f64,
}

impl Timing {
    fn of(times: Vec<f64>) -> Self {
        let least = times.iter().copied().fold(f64::INFINITY, f64::min);
        Self {
            median: median(times),
            least,
        }
    }
}

/// Chunks of a paired stage: ours, then the peer's, this many times over.
const PAIRED_CHUNKS: usize = 5;

/// The Python peers kept running (`peers.sh serve`) and asked for one
/// stage's repeats at a time, so the benchmark alternates ours and theirs.
struct PeerServer {
    child: std::process::Child,
    input: std::process::ChildStdin,
    output: std::io::BufReader<std::process::ChildStdout>,
    spec: PathBuf,
    /// The thread pools the peers run with.
    threads: String,
}

impl PeerServer {
    fn start(demos: &[Stroke], points: usize) -> Result<Self, String> {
        use std::process::Stdio;
        let input = json!({
            "points": points,
            "band": 20,
            "k": 6,
            "tolerance": 1e-3,
            "demos": demos.iter().map(|d| json!({"t": d.times(), "pos": d.positions()})).collect::<Vec<_>>(),
        });
        let spec = std::env::temp_dir().join(format!(
            "lfd-bench-peers-{}-{points}.json",
            std::process::id()
        ));
        std::fs::write(&spec, input.to_string()).map_err(|e| e.to_string())?;
        let mut child = Command::new("bash")
            .arg(scripts_dir().join("peers.sh"))
            .arg("serve")
            .arg(&spec)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .map_err(|e| format!("cannot run peers.sh: {e}"))?;
        let (Some(input), Some(output)) = (child.stdin.take(), child.stdout.take()) else {
            return Err("peers.sh: no pipes".into());
        };
        let mut server = Self {
            child,
            input,
            output: std::io::BufReader::new(output),
            spec,
            threads: String::new(),
        };
        let ready = server.reply()?;
        server.threads = ready["threads"].as_str().unwrap_or("unknown").to_string();
        Ok(server)
    }

    /// The next JSON line the peers print (other lines are skipped).
    fn reply(&mut self) -> Result<Value, String> {
        use std::io::BufRead;
        let mut line = String::new();
        loop {
            line.clear();
            let read = self
                .output
                .read_line(&mut line)
                .map_err(|e| e.to_string())?;
            if read == 0 {
                return Err("the peers stopped (see their output above)".into());
            }
            if line.starts_with('{') {
                return serde_json::from_str(&line)
                    .map_err(|e| format!("bad peer line {line}: {e}"));
            }
        }
    }

    /// The times of `repeats` runs of the peers' `stage`, with its reply.
    fn time(&mut self, stage: &str, repeats: usize) -> Result<Value, String> {
        use std::io::Write;
        writeln!(
            self.input,
            "{}",
            json!({"stage": stage, "repeats": repeats})
        )
        .and_then(|()| self.input.flush())
        .map_err(|e| format!("the peers stopped: {e}"))?;
        self.reply()
    }
}

impl Drop for PeerServer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.spec);
    }
}

#[derive(Clone, Copy)]
struct Work {
    flops: f64,
    cells: Option<f64>,
}

/// The rate the floors assumed before they were measured: two 4-lane f64
/// operations per cycle at 3 GHz (24 GFLOP/s), one core's AVX2 peak
/// without FMA. Printed beside the measured one.
const NOMINAL_FLOPS_PER_S: f64 = 24e9;

/// Independent chains of the peak kernel: enough to cover the latency of a
/// multiply then an add on every pipe.
const PEAK_CHAINS: usize = 12;

/// `rounds` of `x = x·m + c` on [`PEAK_CHAINS`] chains of 8 lanes: separate
/// multiplies and adds (no FMA, as the kernels, which sum in the same order
/// in every build), compiled for the same targets as the kernels.
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
    "x86_64+avx2+fma"
))]
fn peak_kernel(rounds: usize, m: f64, c: f64) -> f64 {
    // One variable per chain, so each stays in a register.
    let [mut a, mut b, mut d, mut e, mut f, mut g] = [[1.0f64; 8]; 6];
    let [mut h, mut i, mut j, mut k, mut l, mut o] = [[1.0f64; 8]; 6];
    for _ in 0..rounds {
        for lane in 0..8 {
            a[lane] = a[lane] * m + c;
            b[lane] = b[lane] * m + c;
            d[lane] = d[lane] * m + c;
            e[lane] = e[lane] * m + c;
            f[lane] = f[lane] * m + c;
            g[lane] = g[lane] * m + c;
            h[lane] = h[lane] * m + c;
            i[lane] = i[lane] * m + c;
            j[lane] = j[lane] * m + c;
            k[lane] = k[lane] * m + c;
            l[lane] = l[lane] * m + c;
            o[lane] = o[lane] * m + c;
        }
    }
    [a, b, d, e, f, g, h, i, j, k, l, o].iter().flatten().sum()
}

/// This core's measured rate of separate 8-lane f64 multiplies and adds
/// (best of 20 runs of ~1 ms): the floor no real kernel reaches (loads,
/// stores, dependencies), not a target.
fn measured_peak_flops() -> f64 {
    let rounds = 20_000;
    let flops = (rounds * PEAK_CHAINS * 8 * 2) as f64;
    let best = (0..20)
        .map(|_| {
            let t0 = Instant::now();
            std::hint::black_box(peak_kernel(
                std::hint::black_box(rounds),
                std::hint::black_box(0.999_999),
                std::hint::black_box(1e-3),
            ));
            t0.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    flops / best
}

/// The policy stages (issue 13): each learner fitted on 5 000 teacher
/// pairs, a 1 000-step rollout of the LWR policy, one DAgger iteration with
/// the GMR and the LWR policy (the mixture's lap and its labels, the refit,
/// the validation lap and its measures), on the sample road with the
/// scripted expert.
fn bench_policies(repeats: usize) -> Result<(), lfd_core::Error> {
    use lfd_core::policy::{dagger_step, DaggerMix, Driver, Learner, Task};
    use rand::SeedableRng;
    let task = Task::default();
    let laps = 5000usize.div_ceil(task.lap_steps());
    let mut pairs = task.expert_demos(laps, task.lap_steps(), 0.1, 1);
    pairs.states.truncate(5000);
    pairs.actions.truncate(5000);
    let time =
        |f: &mut dyn FnMut() -> Result<(), lfd_core::Error>| -> Result<f64, lfd_core::Error> {
            let mut times = Vec::new();
            f()?;
            for _ in 0..repeats {
                let t0 = Instant::now();
                f()?;
                times.push(t0.elapsed().as_secs_f64());
            }
            Ok(median(times))
        };
    for learner in Learner::all() {
        let s = time(&mut || Driver::new(&learner, &pairs, &task, 0).map(drop))?;
        println!(
            "{}",
            serde_json::json!({"stage": "bc_fit", "learner": learner.label(), "pairs": pairs.len(), "median_ms": s * 1e3})
        );
    }
    // A rollout of 1 000 steps (1.5 laps) by learners that stay on the
    // road: trained by DAgger (5 iterations), since cloned ones leave it
    // and a drive ends once the vehicle is lost.
    for learner in [Learner::Gmr { k: 4 }, Learner::Lwr { bandwidth: 0.5 }] {
        let few = task.expert_demos(2, task.lap_steps(), 0.1, 1);
        let run = lfd_core::policy::dagger(
            &task,
            &learner,
            &few,
            &lfd_core::policy::DaggerParams::default(),
            |pose| task.expert_action(pose),
        )?;
        let mut steps = 0;
        let s = time(&mut || {
            steps = task.roll_out(&run.driver, 1000).states.len();
            Ok(())
        })?;
        println!(
            "{}",
            serde_json::json!({"stage": "rollout", "learner": learner.label(), "pairs": run.data.len(), "steps": steps, "median_ms": s * 1e3})
        );
    }
    // One iteration as the studio runs it per click: π̂ᵢ is fitted
    // already; the mixture (β = 0.5) drives a lap, the expert labels it, the
    // 5 000 + lap pairs are refitted, the new learner validates on a lap.
    for learner in [Learner::Gmr { k: 4 }, Learner::Lwr { bandwidth: 0.5 }] {
        let current = Driver::new(&learner, &pairs, &task, 0)?;
        let mix = DaggerMix {
            beta: 0.5,
            steps: task.lap_steps(),
            seed: 0,
        };
        let s = time(&mut || {
            let mut data = pairs.clone();
            let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
            dagger_step(
                &task,
                &learner,
                &current,
                &mut data,
                &pairs,
                mix,
                &mut rng,
                |pose| task.expert_action(pose),
            )
            .map(drop)
        })?;
        println!(
            "{}",
            serde_json::json!({"stage": "dagger_iter", "learner": learner.label(), "pairs": pairs.len(), "median_ms": s * 1e3})
        );
    }
    Ok(())
}

fn bench_points(
    demos: &[Stroke],
    points: usize,
    repeats: usize,
    mut peer: Option<&mut PeerServer>,
) -> Result<Vec<StageResult>, lfd_core::Error> {
    let params = PipelineParams {
        resample: points,
        regression_points: points,
        ..PipelineParams::default()
    };
    let start = Instant::now();
    let clock = move || start.elapsed().as_secs_f64();
    let stage =
        |f: &mut dyn FnMut() -> Result<(), lfd_core::Error>| -> Result<Timing, lfd_core::Error> {
            let mut times = Vec::with_capacity(repeats);
            f()?; // warm-up
            for _ in 0..repeats {
                let t0 = Instant::now();
                f()?;
                times.push(t0.elapsed().as_secs_f64());
            }
            let least = times.iter().copied().fold(f64::INFINITY, f64::min);
            Ok(Timing {
                median: median(times),
                least,
            })
        };

    // A stage the peers also run: with a peer server, ours and theirs
    // alternate in PAIRED_CHUNKS chunks, so both spread over the same few
    // seconds of the shared machine (its speed changes between minutes).
    let mut peer_timings: Vec<(&'static str, Timing, Value)> = Vec::new();
    let mut paired = |name: &'static str,
                      share: usize,
                      f: &mut dyn FnMut() -> Result<(), lfd_core::Error>|
     -> Result<Timing, lfd_core::Error> {
        let Some(server) = peer.as_deref_mut() else {
            return stage(f);
        };
        let peer_error = |e: String| lfd_core::Error::invalid("peers", e);
        let theirs_total = (repeats.min(20) / share).max(3);
        f()?; // warm-up
        let (mut ours, mut theirs, mut reply) = (Vec::new(), Vec::new(), Value::Null);
        for _ in 0..PAIRED_CHUNKS {
            for _ in 0..repeats.div_ceil(PAIRED_CHUNKS) {
                let t0 = Instant::now();
                f()?;
                ours.push(t0.elapsed().as_secs_f64());
            }
            reply = server
                .time(name, theirs_total.div_ceil(PAIRED_CHUNKS))
                .map_err(peer_error)?;
            theirs.extend(
                reply["times"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter_map(Value::as_f64),
            );
        }
        peer_timings.push((name, Timing::of(theirs), reply));
        Ok(Timing::of(ours))
    };

    // Inputs of each stage, computed once outside its timing.
    let resampled: Vec<Stroke> = demos
        .iter()
        .map(|d| d.resample_time(points))
        .collect::<Result<_, _>>()?;
    let alignment = align(&resampled, params.reference, &params.dtw)?;
    let rows = time_position_rows(&alignment.aligned)?;
    let fit = params.gmm.fit(&rows, 3)?;
    let gmr = fit.model.condition(&[0], &[1, 2])?;
    let reference = &alignment.aligned[0];
    let queries: Vec<f64> = (0..points)
        .map(|i| reference.start_time() + reference.duration() * i as f64 / (points - 1) as f64)
        .collect();

    let dtw_s = paired("dtw_align", 1, &mut || {
        align(&resampled, params.reference, &params.dtw).map(drop)
    })?;
    let gmm_s = paired("gmm_em", 1, &mut || params.gmm.fit(&rows, 3).map(drop))?;
    // The studio's refit on a pen move: EM warm-started from the last model.
    let warm = params.gmm.fit_warm(&rows, 3, &fit.model)?;
    let warm_s = stage(&mut || params.gmm.fit_warm(&rows, 3, &fit.model).map(drop))?;
    let gmr_s = paired("gmr", 1, &mut || gmr.predict_many(&queries).map(drop))?;
    let total_s = paired("total", 2, &mut || {
        refit(demos, &params, None, &clock).map(drop)
    })?;
    // The studio on a pen move: the last demo has grown by 5 raw samples
    // since the last refit, whose model warm-starts this one.
    let mut before_move = demos.to_vec();
    if let Some(last) = before_move.last_mut() {
        let keep = last.len().saturating_sub(5).max(2);
        *last = Stroke::new(
            last.dim(),
            last.times()[..keep].to_vec(),
            last.positions()[..keep * last.dim()].to_vec(),
        )?;
    }
    let previous = refit(&before_move, &params, None, &clock)?.gmm.model;
    let live_iterations = refit(demos, &params, Some(&previous), &clock)?
        .gmm
        .iterations;
    let live_s = stage(&mut || refit(demos, &params, Some(&previous), &clock).map(drop))?;
    // The work (flops) of each stage, counted from the algorithms:
    // EM per point and component per iteration — E-step d² + 2d (centre,
    // whiten, square) + 32 (the exp's reduction and polynomial) + 5 (shift,
    // sum, normalise), M-step 2(1 + d) (weights, means) + d + 3·d(d+1)/2
    // (centre, scatter) — plus the final E-step; DTW 9 per cell of the
    // band (distance 3d − 1, sqrt, min of 3, add) over the 6 alignments;
    // GMR per query and component 12 + 32 (density and exp) + 6 (means and
    // covariance of the 2 outputs); DMP per sample and basis 32 (the
    // activation's exp) + 8 (the weighted fit of 2 dimensions) for the fit,
    // 32 + 4 + 10 per step and basis for the rollout.
    let d = 3.0;
    let n_points = rows.len() as f64;
    let k = 6.0;
    let e_step = n_points * k * (d * d + 2.0 * d + 37.0);
    let m_step = n_points * k * (2.0 * (1.0 + d) + d + 3.0 * d * (d + 1.0) / 2.0);
    let em_work = |iterations: usize| Work {
        flops: iterations as f64 * (e_step + m_step) + e_step,
        cells: None,
    };
    let band = params.dtw.band.unwrap_or(points) as f64;
    let cells =
        (resampled.len() - 1) as f64 * points as f64 * (2.0 * band + 1.0).min(points as f64);
    let dtw_work = Work {
        flops: 9.0 * cells,
        cells: Some(cells),
    };
    let gmr_work = Work {
        flops: points as f64 * k * 50.0,
        cells: None,
    };
    let total_work = Work {
        flops: dtw_work.flops + em_work(fit.iterations).flops + gmr_work.flops,
        cells: Some(cells),
    };
    let live_work = Work {
        flops: dtw_work.flops + em_work(live_iterations).flops + gmr_work.flops,
        cells: Some(cells),
    };
    let dmp_work = Work {
        flops: points as f64 * 30.0 * (40.0 + 46.0),
        cells: None,
    };
    // Movement primitives on the same resampled demos.
    let dmp_params = DmpParams::new(30);
    // P samples over one τ, as the movement_primitives peer rolls out.
    let dmp_config = DmpConfig::new().horizon(1.0);
    let dmp_s = paired("dmp", 1, &mut || {
        dmp_params
            .fit(&resampled[0])?
            .rollout(&dmp_config)
            .map(drop)
    })?;
    let promp_params = ProMpParams::new(20);
    let vias = |promp: &lfd_core::promp::ProMp| -> Result<Vec<ViaPoint>, lfd_core::Error> {
        let mean = promp.trajectory(11, None)?.mean;
        Ok([(3, 0.3), (10, 1.0)]
            .iter()
            .map(|&(i, phase)| ViaPoint {
                phase,
                position: mean.point(i).iter().map(|v| v + 1.0).collect(),
                velocity: None,
                noise: 1e-4,
            })
            .collect())
    };
    let promp_s = paired("promp", 4, &mut || {
        let promp = promp_params.fit(&resampled)?;
        let v = vias(&promp)?;
        promp.condition(&v).map(drop)
    })?;
    // The arm: IK along the demo written on the page (P targets, warm-started).
    let arm = Arm::baxter_left();
    let page = Page::default();
    let mapping = PageMapping::fit(&resampled[..1], &page, 0.7, true)?;
    let targets = page.pen_targets(&resampled[0], &mapping);
    let ik_options = IkOptions::default();
    let seed = arm
        .solve_ik(&targets[0], &Arm::writing_posture(), &ik_options)
        .joints;
    let ik_s = stage(&mut || {
        let solutions = arm.follow(&targets, &seed, &ik_options);
        match solutions.iter().all(|s| s.converged) {
            true => Ok(()),
            false => Err(lfd_core::Error::numerical(
                lfd_core::NumericalFailure::Diverged("IK"),
            )),
        }
    })?;
    let ik_iterations: usize = arm
        .follow(&targets, &seed, &ik_options)
        .iter()
        .map(|s| s.iterations)
        .sum();
    // The character stages (Li et al. 2018's 木 → 不): five synthetic
    // demonstrations of 木, its layout and every shipped layout.
    let layouts =
        lfd_core::character::layouts_from_json(include_str!("../../assets/layouts/layouts.json"))?;
    let layout_of = |c: &str| {
        layouts
            .iter()
            .find(|l| l.character == c)
            .ok_or_else(|| lfd_core::Error::Dataset(format!("no layout for {c}")))
    };
    let (mu, bu) = (layout_of("木")?, layout_of("不")?);
    let placement = lfd_core::character::Placement {
        origin: [-150.0, -150.0],
        scale: 300.0,
    };
    let mu_demos = lfd_core::character::synthetic_demos(
        mu,
        5,
        2018,
        placement,
        &lfd_core::character::HandVariation::default(),
    )?;
    let library_params = lfd_core::character::LibraryParams::default();
    let learn_s = stage(&mut || library_params.teach(mu, &mu_demos, &[]).map(drop))?;
    let library = library_params.teach(mu, &mu_demos, &[])?;
    let recognise_s = stage(&mut || library.recognise(&mu_demos[0], &layouts).map(drop))?;
    let compose_s = stage(&mut || library.compose(bu, placement.shifted(1.2), 60).map(drop))?;
    let features = mu_demos
        .iter()
        .map(|d| {
            d.strokes()[0]
                .resample_time(200)
                .and_then(|s| lfd_core::segment::tangent_features(&s))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let hmm_s = stage(&mut || lfd_core::hmm::HmmParams::new(4).fit(&features).map(drop))?;
    let joined: Vec<Stroke> = mu_demos.iter().map(|d| d.concatenated()).collect();
    let segmentation = lfd_core::segment::SpeedSegmentation::default();
    let segment_s = stage(&mut || {
        for recording in &joined {
            lfd_core::segment::by_speed(recording, &segmentation)?;
        }
        Ok(())
    })?;
    // The stable systems and keyframes as the studio fits them: LPV-DS
    // (BIC up to 8) on the resampled demos, SEDS as the DS view runs it
    // (K = 4, velocity MSE, 60 L-BFGS iterations, every 2nd sample), the
    // keyframes of the aligned demos.
    let ds_data = lfd_core::ds::DsData::new(&resampled, 1)?;
    let lpv_s = stage(&mut || lfd_core::ds::LpvDsParams::new(8).fit(&ds_data).map(drop))?;
    // The DS view's picture: 18 × 18 streamlines of up to 600 steps over
    // the demos' box, as the view traces them on every pan or zoom.
    let lpv = lfd_core::ds::LpvDsParams::new(8).fit(&ds_data)?;
    let (lo, hi) = streamline_box(&resampled);
    let streamlines_s = stage(&mut || lfd_core::ds::streamlines(&lpv, lo, hi, 18, 600).map(drop))?;
    let seds_data = lfd_core::ds::DsData::new(&resampled, 2)?;
    let mut seds_params =
        lfd_core::ds::SedsParams::new(4).objective(lfd_core::ds::SedsObjective::Mse);
    seds_params.max_iterations = 60;
    let seds_s = stage(&mut || seds_params.fit(&seds_data).map(drop))?;
    let keyframes_s = stage(&mut || {
        lfd_core::keyframes::KeyframeParams::default()
            .extract(&alignment.aligned)
            .map(drop)
    })?;
    let mut results = vec![
        StageResult {
            stage: "lpv_ds_fit",
            median_s: lpv_s.median,
            least_s: lpv_s.least,
            iters: None,
            work: None,
            peer: None,
        },
        StageResult {
            stage: "ds_streamlines",
            median_s: streamlines_s.median,
            least_s: streamlines_s.least,
            iters: None,
            work: None,
            peer: None,
        },
        StageResult {
            stage: "seds_fit",
            median_s: seds_s.median,
            least_s: seds_s.least,
            iters: None,
            work: None,
            peer: None,
        },
        StageResult {
            stage: "keyframes_fit",
            median_s: keyframes_s.median,
            least_s: keyframes_s.least,
            iters: None,
            work: None,
            peer: None,
        },
        StageResult {
            stage: "segment",
            median_s: segment_s.median,
            least_s: segment_s.least,
            iters: None,
            work: None,
            peer: None,
        },
        StageResult {
            stage: "hmm_fit",
            median_s: hmm_s.median,
            least_s: hmm_s.least,
            iters: None,
            work: None,
            peer: None,
        },
        StageResult {
            stage: "learn_library",
            median_s: learn_s.median,
            least_s: learn_s.least,
            iters: None,
            work: None,
            peer: None,
        },
        StageResult {
            stage: "recognise",
            median_s: recognise_s.median,
            least_s: recognise_s.least,
            iters: None,
            work: None,
            peer: None,
        },
        StageResult {
            stage: "compose",
            median_s: compose_s.median,
            least_s: compose_s.least,
            iters: None,
            work: None,
            peer: None,
        },
        StageResult {
            stage: "arm_ik",
            median_s: ik_s.median,
            least_s: ik_s.least,
            iters: Some(ik_iterations),
            work: None,
            peer: None,
        },
        StageResult {
            stage: "dtw_align",
            median_s: dtw_s.median,
            least_s: dtw_s.least,
            iters: None,
            work: Some(dtw_work),
            peer: None,
        },
        StageResult {
            stage: "gmm_em",
            median_s: gmm_s.median,
            least_s: gmm_s.least,
            iters: Some(fit.iterations),
            work: Some(em_work(fit.iterations)),
            peer: None,
        },
        StageResult {
            stage: "gmm_em_warm",
            median_s: warm_s.median,
            least_s: warm_s.least,
            iters: Some(warm.iterations),
            work: Some(em_work(warm.iterations)),
            peer: None,
        },
        StageResult {
            stage: "gmr",
            median_s: gmr_s.median,
            least_s: gmr_s.least,
            iters: None,
            work: Some(gmr_work),
            peer: None,
        },
        StageResult {
            stage: "total",
            median_s: total_s.median,
            least_s: total_s.least,
            iters: Some(fit.iterations),
            work: Some(total_work),
            peer: None,
        },
        StageResult {
            stage: "refit_live",
            median_s: live_s.median,
            least_s: live_s.least,
            iters: Some(live_iterations),
            work: Some(live_work),
            peer: None,
        },
        StageResult {
            stage: "dmp",
            median_s: dmp_s.median,
            least_s: dmp_s.least,
            iters: None,
            work: Some(dmp_work),
            peer: None,
        },
        StageResult {
            stage: "promp",
            median_s: promp_s.median,
            least_s: promp_s.least,
            iters: None,
            work: None,
            peer: None,
        },
    ];
    for r in &mut results {
        r.peer = peer_timings
            .iter()
            .find(|(name, _, _)| *name == r.stage)
            .map(|(_, timing, reply)| (*timing, reply.clone()));
    }
    Ok(results)
}

fn main() {
    if let Err(e) = run() {
        eprintln!("bench: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let args = parse_args()?;
    let dir = lasa_dir()?;
    if args.init_table {
        return init_table(&dir).map_err(|e| e.to_string());
    }
    let shape = lfd_core::lasa::load_shape(&dir, &args.shape).map_err(|e| e.to_string())?;
    let demos = shape.strokes().map_err(|e| e.to_string())?;
    let peak = measured_peak_flops();
    let floor_line = json!({
        "stage": "floor",
        "measured_gflop_per_s": peak / 1e9,
        "nominal_gflop_per_s": NOMINAL_FLOPS_PER_S / 1e9,
    });
    if args.json {
        println!("{floor_line}");
    } else {
        println!(
            "floors at this core's measured {:.1} GFLOP/s (separate 8-lane f64 multiplies and adds; the nominal {:.0} before)",
            peak / 1e9,
            NOMINAL_FLOPS_PER_S / 1e9
        );
    }
    for &points in &args.points {
        let repeats = args.repeats.unwrap_or(if points <= 300 { 200 } else { 40 });
        // With --peers, the peers' server runs beside us and each paired
        // stage alternates ours and theirs in chunks (see `paired`); per
        // round and stage, the ratio of the medians and of the least
        // repeats (noise only adds time, so the least is each side's
        // undisturbed cost; the same statistic on both sides).
        let mut server = if args.peers {
            Some(PeerServer::start(&demos, points)?)
        } else {
            None
        };
        let mut results = Vec::new();
        let mut peers: Vec<Value> = Vec::new();
        // Per stage: each round's ratio of the medians, of the least
        // repeats, and the two medians (ours, theirs) behind the first.
        type Rounds = (&'static str, Vec<f64>, Vec<f64>, Vec<(f64, f64)>);
        let mut round_ratios: Vec<Rounds> = Vec::new();
        // The core's measured peak before and after each round: the host's
        // spell (a busy neighbour on the core's other thread slows vector
        // code first), beside each round's ratios.
        let mut round_peaks: Vec<(f64, f64)> = Vec::new();
        for _ in 0..if args.peers { args.rounds } else { 1 } {
            let before = measured_peak_flops();
            results = bench_points(&demos, points, repeats, server.as_mut())
                .map_err(|e| e.to_string())?;
            round_peaks.push((before, measured_peak_flops()));
            peers.clear();
            for r in &results {
                let Some((theirs, reply)) = &r.peer else {
                    continue;
                };
                peers.push(json!({
                    "stage": r.stage,
                    "peer": reply["peer"],
                    "iters": reply["iters"],
                    "median_s": theirs.median,
                    "least_s": theirs.least,
                    "threads": server.as_ref().map(|s| s.threads.clone()),
                }));
                let ratio = theirs.median / r.median_s;
                let least = theirs.least / r.least_s;
                let medians = (r.median_s, theirs.median);
                match round_ratios.iter_mut().find(|(s, ..)| *s == r.stage) {
                    Some((_, v, l, m)) => {
                        v.push(ratio);
                        l.push(least);
                        m.push(medians);
                    }
                    None => round_ratios.push((r.stage, vec![ratio], vec![least], vec![medians])),
                }
            }
        }
        drop(server);
        for r in &results {
            let mut line = json!({
                "stage": r.stage,
                "shape": args.shape,
                "points": points,
                "demos": demos.len(),
                "k": 6,
                "median_s": r.median_s,
                "least_s": r.least_s,
                "iters": r.iters,
            });
            if let Some(iters) = r.iters.filter(|_| r.stage.starts_with("gmm")) {
                line["per_iter_s"] = json!(r.median_s / iters.max(1) as f64);
            }
            let peer = peers.iter().find(|p| p["stage"] == r.stage);
            if let Some(p) = peer {
                let peer_s = p["median_s"].as_f64().unwrap_or(f64::NAN);
                line["peer"] = p["peer"].clone();
                line["peer_median_s"] = json!(peer_s);
                line["peer_iters"] = p["iters"].clone();
                line["ratio"] = json!(peer_s / r.median_s);
                if let (Some(iters), Some(peer_iters)) = (r.iters, p["iters"].as_u64()) {
                    if r.stage == "gmm_em" {
                        let ours = r.median_s / iters.max(1) as f64;
                        let theirs = peer_s / peer_iters.max(1) as f64;
                        line["peer_per_iter_s"] = json!(theirs);
                        line["per_iter_ratio"] = json!(theirs / ours);
                    }
                }
            }
            if let Some(work) = r.work {
                line["flops"] = json!(work.flops);
                line["gflop_per_s"] = json!(work.flops / r.median_s / 1e9);
                line["floor_s"] = json!(work.flops / peak);
                if let Some(cells) = work.cells {
                    line["cells"] = json!(cells);
                    line["ns_per_cell"] = json!(r.median_s * 1e9 / cells);
                }
            }
            if args.json {
                println!("{line}");
            } else {
                let ratio = line
                    .get("ratio")
                    .and_then(Value::as_f64)
                    .map(|r| format!("  peer ×{r:.1}"))
                    .unwrap_or_default();
                let iters = r.iters.map(|i| format!("  {i} iters")).unwrap_or_default();
                let floor = r
                    .work
                    .map(|w| {
                        let cells = w
                            .cells
                            .filter(|_| r.stage == "dtw_align")
                            .map(|c| format!(", {:.1} ns/cell", r.median_s * 1e9 / c))
                            .unwrap_or_default();
                        format!(
                            "  [{:.2} MFLOP, {:.2} GFLOP/s, floor {:.3} ms{cells}]",
                            w.flops / 1e6,
                            w.flops / r.median_s / 1e9,
                            w.flops / peak * 1e3
                        )
                    })
                    .unwrap_or_default();
                println!(
                    "P={points:5} {:12} {:10.3} ms{iters}{ratio}{floor}",
                    r.stage,
                    r.median_s * 1e3
                );
            }
        }
        if let Some(threads) = peers.first().and_then(|p| p["threads"].as_str()) {
            let summary = |ratios: &[f64]| {
                let each: Vec<String> = ratios.iter().map(|r| format!("{r:.1}")).collect();
                let least = ratios.iter().copied().fold(f64::INFINITY, f64::min);
                format!("×{least:.1} (rounds: {})", each.join(", "))
            };
            let rounds: Vec<String> = round_ratios
                .iter()
                .map(|(stage, medians, least, times)| {
                    let times: Vec<String> = times
                        .iter()
                        .map(|(ours, theirs)| format!("{:.3}/{:.2}", ours * 1e3, theirs * 1e3))
                        .collect();
                    format!(
                        "{stage:10} medians {}; least repeats {}; ours/theirs ms: {}",
                        summary(medians),
                        summary(least),
                        times.join(", ")
                    )
                })
                .collect();
            let line = json!({
                "stage": "peer_rounds",
                "points": points,
                "peer_threads": threads,
                "ratios": round_ratios.iter().map(|(s, r, ..)| (s.to_string(), r.clone())).collect::<std::collections::BTreeMap<_, _>>(),
                "least_ratios": round_ratios.iter().map(|(s, _, l, _)| (s.to_string(), l.clone())).collect::<std::collections::BTreeMap<_, _>>(),
                "round_peak_flops": round_peaks,
            });
            if args.json {
                println!("{line}");
            } else {
                println!(
                    "P={points:5} peers on threads [{threads}]; the least ratio (peer / ours) of {} rounds:",
                    args.rounds
                );
                for r in rounds {
                    println!("        {r}");
                }
                let peaks: Vec<String> = round_peaks
                    .iter()
                    .map(|(a, b)| format!("{:.0}–{:.0}", a / 1e9, b / 1e9))
                    .collect();
                println!(
                    "        the core's measured peak before–after each round: {} GFLOP/s",
                    peaks.join(", ")
                );
            }
        }
    }
    bench_policies(args.repeats.unwrap_or(5).min(20)).map_err(|e| e.to_string())?;
    Ok(())
}

/// EM's start compared on every LASA shape as the live refit sees it (7
/// demos resampled to 200, DTW-aligned to the first with band 20, K = 6,
/// tolerance 1e-3): the final mean log-likelihood and EM iterations from
/// k-means++ and from K equal time slices. Prints a Markdown table.
fn init_table(dir: &Path) -> Result<(), lfd_core::Error> {
    use lfd_core::gmm::GmmInit;
    let params = PipelineParams::default();
    println!("| shape | ll k-means++ | iters | ll time slices | iters | Δll |");
    println!("|---|---|---|---|---|---|");
    let (mut better, mut fewer, mut total_k, mut total_t) = (0, 0, 0, 0);
    let (mut sum_dll, mut count) = (0.0, 0);
    for name in lfd_core::lasa::SHAPE_NAMES {
        let shape = lfd_core::lasa::load_shape(dir, name)?;
        let demos: Vec<Stroke> = shape
            .strokes()?
            .iter()
            .map(|d| d.resample_time(200))
            .collect::<Result<_, _>>()?;
        let alignment = align(&demos, params.reference, &params.dtw)?;
        let rows = time_position_rows(&alignment.aligned)?;
        let gmm = lfd_core::gmm::GmmParams::new(6);
        let by_kmeans = gmm.clone().init(GmmInit::KMeans).fit(&rows, 3)?;
        let by_time = gmm.init(GmmInit::TimeSlices).fit(&rows, 3)?;
        let dll = by_time.log_likelihood - by_kmeans.log_likelihood;
        better += usize::from(dll >= -1e-9);
        fewer += usize::from(by_time.iterations <= by_kmeans.iterations);
        total_k += by_kmeans.iterations;
        total_t += by_time.iterations;
        sum_dll += dll;
        count += 1;
        println!(
            "| {name} | {:.4} | {} | {:.4} | {} | {:+.4} |",
            by_kmeans.log_likelihood,
            by_kmeans.iterations,
            by_time.log_likelihood,
            by_time.iterations,
            dll
        );
    }
    println!(
        "\ntime slices: log-likelihood ≥ k-means++'s on {better}/{count} shapes (mean Δ {:+.4}), iterations ≤ on {fewer}/{count}; iterations in all {total_t} vs {total_k}",
        sum_dll / count as f64
    );
    Ok(())
}

/// The demos' bounding box grown by a quarter on each side (the DS view's
/// default framing).
fn streamline_box(demos: &[Stroke]) -> ([f64; 2], [f64; 2]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for demo in demos {
        for (i, (min, max)) in demo.bounds().into_iter().take(2).enumerate() {
            lo[i] = lo[i].min(min);
            hi[i] = hi[i].max(max);
        }
    }
    let margin = [(hi[0] - lo[0]) / 4.0, (hi[1] - lo[1]) / 4.0];
    (
        [lo[0] - margin[0], lo[1] - margin[1]],
        [hi[0] + margin[0], hi[1] + margin[1]],
    )
}
