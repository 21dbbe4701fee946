//! Stable dynamical systems: SEDS's stability conditions hold by
//! construction, every start in a grid covering 3× the demos converges, the
//! attractor can be moved, a push mid-rollout is recovered; CLF-DM keeps
//! `V̇ ≤ −γV`; SEDS never ends worse than it starts and, on a linear system
//! with one component, finds the least-squares matrix; bad demos are
//! typed errors naming the problem.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use lfd_core::ds::{
    ClfDmParams, DsData, DynamicalSystem, EndAlignment, FramedField, Rollout, SedsObjective,
    SedsParams,
};
use lfd_core::nalgebra::{DMatrix, Matrix2, Vector2};
use lfd_core::trajectory::Stroke;

/// Three curved demos ending at (2, 1): a spiral-ish approach from three
/// sides (not a linear system).
fn curved_demos() -> Vec<Stroke> {
    let goal = Vector2::new(2.0, 1.0);
    [(0.0, 8.0), (2.2, 7.0), (4.2, 9.0)]
        .iter()
        .map(|&(phase, radius)| {
            let n = 200;
            let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.02).collect();
            let pos = t
                .iter()
                .flat_map(|&ti| {
                    let s = ti / t[n - 1];
                    let r = radius * (1.0 - s).powi(2);
                    let a = phase + 1.5 * s;
                    [goal.x + r * a.cos(), goal.y + r * a.sin()]
                })
                .collect();
            Stroke::new(2, t, pos).unwrap()
        })
        .collect()
}

/// A 20 × 20 grid over 3× the demos' extent around the attractor `a`.
fn grid(a: &[f64], extent: f64) -> Vec<[f64; 2]> {
    (0..20)
        .flat_map(|i| {
            (0..20).map(move |j| {
                [
                    a[0] + 1.5 * extent * (i as f64 / 19.0 * 2.0 - 1.0),
                    a[1] + 1.5 * extent * (j as f64 / 19.0 * 2.0 - 1.0),
                ]
            })
        })
        .collect()
}

fn grid_converges(ds: &dyn DynamicalSystem, extent: f64, what: &str) {
    let a = ds.attractor().to_vec();
    let rollout = Rollout {
        dt: 0.02,
        max_steps: 20_000,
        stop_distance: 1e-3 * extent,
        stop_speed: 0.0,
    };
    for start in grid(&a, extent) {
        let r = rollout.run(ds, &start, |_, _| {}).unwrap();
        let end = r.point(r.len() - 1);
        let miss = (end[0] - a[0]).hypot(end[1] - a[1]);
        assert!(
            miss <= 1e-3 * extent,
            "{what}: from {start:?} ends {miss} away"
        );
    }
}

#[test]
fn seds_is_stable_by_construction_and_converges_from_everywhere() {
    let demos = curved_demos();
    let data = DsData::new(&demos, 2).unwrap();
    for objective in [SedsObjective::Likelihood, SedsObjective::Mse] {
        let fit = SedsParams::new(3).objective(objective).fit(&data).unwrap();
        assert!(
            fit.final_objective <= fit.initial_objective,
            "{objective:?}: {fit:?}"
        );
        for e in fit.model.stability_eigenvalues() {
            assert!(e < 0.0, "{objective:?}: sym(A) eigenvalue {e}");
        }
        grid_converges(&fit.model, data.extent, &format!("SEDS {objective:?}"));
        // The field translates with its attractor.
        let moved = fit.model.moved_to(&[-3.0, 4.0]).unwrap();
        grid_converges(&moved, data.extent, "SEDS moved");
    }
}

#[test]
fn clf_dm_keeps_its_lyapunov_decrease_and_recovers_from_a_push() {
    let demos = curved_demos();
    let data = DsData::new(&demos, 2).unwrap();
    let model = ClfDmParams::new(4).fit(&data).unwrap();
    for x in grid(&model.frame.attractor, data.extent) {
        // V̇ + γV ≤ 0 (up to rounding of the correction).
        assert!(
            model.decay_margin(&x) <= 1e-9,
            "at {x:?}: {}",
            model.decay_margin(&x)
        );
    }
    grid_converges(&model, data.extent, "CLF-DM");
    grid_converges(
        &model.moved_to(&[10.0, -5.0]).unwrap(),
        data.extent,
        "CLF-DM moved",
    );
    // A push halfway: the rollout still ends at the attractor.
    let rollout = Rollout {
        dt: 0.02,
        max_steps: 20_000,
        stop_distance: 1e-3 * data.extent,
        stop_speed: 0.0,
    };
    let start = demos[0].point(0).to_vec();
    let pushed = rollout
        .run(&model, &start, |step, x| {
            if step == 100 {
                x[0] += 3.0;
                x[1] -= 2.0;
            }
        })
        .unwrap();
    let end = pushed.point(pushed.len() - 1);
    assert!(
        (end[0] - model.frame.attractor[0]).hypot(end[1] - model.frame.attractor[1])
            <= 1e-3 * data.extent
    );
}

/// A linear system `ẋ = A(x − x*)` sampled exactly (`x(t) = x* +
/// e^{At}(x₀ − x*)`): with one component, SEDS's MSE optimum is the
/// least-squares matrix of the same (x, ẋ) pairs (it is stable, so the
/// constraint is inactive).
#[test]
fn one_component_seds_finds_the_least_squares_linear_system() {
    let a_true = Matrix2::new(-1.0, 0.8, -0.6, -1.5);
    let goal = Vector2::new(1.0, -2.0);
    let demos: Vec<Stroke> = [
        Vector2::new(6.0, 3.0),
        Vector2::new(-4.0, 5.0),
        Vector2::new(3.0, -7.0),
    ]
    .iter()
    .map(|&x0| {
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
        let pos = t
            .iter()
            .flat_map(|&ti| {
                let x = goal + (a_true * ti).exp() * (x0 - goal);
                [x.x, x.y]
            })
            .collect();
        Stroke::new(2, t, pos).unwrap()
    })
    .collect();
    let data = DsData::new(&demos, 1).unwrap();
    // The least-squares A of the very pairs SEDS sees.
    let (mut vx, mut xx) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
    for (x, v) in data.positions.iter().zip(&data.velocities) {
        let xt = x - &data.attractor;
        vx += v * xt.transpose();
        xx += &xt * xt.transpose();
    }
    let a_ls = vx * xx.try_inverse().unwrap();
    let fit = SedsParams::new(1)
        .objective(SedsObjective::Mse)
        .fit(&data)
        .unwrap();
    // The model's A in the demos' units: f(x) = A(x − x*).
    let probe = |x: [f64; 2]| fit.model.velocity(&x);
    let a = data.attractor.clone();
    let col = |k: usize| {
        let mut x = [a[0], a[1]];
        x[k] += 1.0;
        probe(x)
    };
    let (c0, c1) = (col(0), col(1));
    let a_fit = DMatrix::from_row_slice(2, 2, &[c0[0], c1[0], c0[1], c1[1]]);
    // L-BFGS with forward differences stops at 1e-7 relative progress: the
    // matrix agrees to ~1e-3 of its size. (The least-squares A itself is
    // off the true one by the one-sided velocity differences at the demos'
    // ends, which is why it, not `a_true`, is the reference.)
    assert!(
        (&a_fit - &a_ls).amax() < 1e-3 * a_ls.amax(),
        "{a_fit} vs {a_ls}"
    );
}

#[test]
fn bad_demos_are_typed_errors() {
    let mut demos = curved_demos();
    // One demo ending elsewhere: refused with the spread reported when
    // asked to use the demos as drawn.
    let far = Stroke::new(2, vec![0.0, 1.0, 2.0], vec![0.0, 0.0, 1.0, 1.0, 9.0, 9.0]).unwrap();
    demos.push(far);
    let e = DsData::with_ends(&demos, 1, &EndAlignment::Refuse)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("do not end at a common point") && e.contains("% of the demos' extent"),
        "{e}"
    );
    assert!(DsData::with_ends(&demos, 1, &EndAlignment::At(vec![1.0])).is_err());
    assert!(DsData::with_ends(&demos, 1, &EndAlignment::At(vec![f64::NAN, 0.0])).is_err());
    let short = Stroke::new(2, vec![0.0, 1.0], vec![0.0, 0.0, 1.0, 1.0]).unwrap();
    assert!(DsData::new(&[short], 1)
        .unwrap_err()
        .to_string()
        .contains("at least 3"));
    assert!(DsData::new(&[], 1).is_err());
    let data = DsData::new(&curved_demos(), 2).unwrap();
    assert!(SedsParams::new(0).fit(&data).is_err());
    let model = ClfDmParams::new(2).fit(&data).unwrap();
    let rollout = Rollout {
        dt: 0.02,
        max_steps: 10,
        stop_distance: 0.0,
        stop_speed: 0.0,
    };
    assert!(rollout.run(&model, &[f64::NAN, 0.0], |_, _| {}).is_err());
    assert!(rollout.run(&model, &[0.0], |_, _| {}).is_err());
    // A model read from a file checks itself.
    let json = serde_json::to_value(&model).unwrap();
    let back: lfd_core::ds::ClfDm = serde_json::from_value(json.clone()).unwrap();
    assert_eq!(back.velocity(&[3.0, 4.0]), model.velocity(&[3.0, 4.0]));
    let mut bad = json;
    bad["gmr"]["a"][0] = serde_json::json!([[1.0], 1, 1]);
    assert!(serde_json::from_value::<lfd_core::ds::ClfDm>(bad).is_err());
}

/// As a movement model (the studio's interface): reproduced from the demos'
/// mean start it settles on the attractor, and on a moved goal.
#[test]
fn ds_models_reproduce_towards_their_goal() {
    use lfd_core::movement::{Imitate, MovementModel, ReproduceConfig};
    let demos = curved_demos();
    let extent = DsData::new(&demos, 1).unwrap().extent;
    let model = ClfDmParams::new(3).imitate(&demos, 0).unwrap();
    let mut config = ReproduceConfig::new(100);
    config.horizon = 20.0;
    for goal in [None, Some(vec![-4.0, 6.0])] {
        config.goal = goal.clone();
        let r = model.reproduce(&config).unwrap();
        let end = r.trajectory.point(r.trajectory.len() - 1);
        let want = goal.unwrap_or_else(|| model.frame.attractor.clone());
        assert!(
            (end[0] - want[0]).hypot(end[1] - want[1]) < 0.01 * extent,
            "{end:?} vs {want:?}"
        );
        assert_eq!(r.movement_samples, 100);
    }
}

/// LPV-DS (Figueroa & Billard 2018, P-QLF): every `AₖᵀP + PAₖ ≺ 0` after
/// fitting, `V̇ < 0` on a grid over 3× the extent, every start of the grid
/// converges (also with the attractor moved), a push is recovered, and the
/// fit never ends worse than its stable start.
#[test]
fn lpv_ds_keeps_its_lyapunov_condition_and_converges_from_everywhere() {
    use lfd_core::ds::LpvDsParams;
    let demos = curved_demos();
    let data = DsData::new(&demos, 2).unwrap();
    let model = LpvDsParams::new(6).fit(&data).unwrap();
    assert!(model.stability_eigenvalues().iter().all(|l| *l < 0.0));
    assert!(model.objective <= model.initial_objective);
    for x in grid(&model.frame.attractor, data.extent) {
        assert!(model.lyapunov_rate(&x) < 0.0, "at {x:?}");
        assert!(model.lyapunov(&x) > 0.0);
    }
    grid_converges(&model, data.extent, "LPV-DS");
    grid_converges(
        &model.moved_to(&[10.0, -5.0]).unwrap(),
        data.extent,
        "LPV-DS moved",
    );
    let rollout = Rollout {
        dt: 0.02,
        max_steps: 20_000,
        stop_distance: 1e-3 * data.extent,
        stop_speed: 0.0,
    };
    let pushed = rollout
        .run(&model, demos[1].point(0), |step, x| {
            if step == 80 {
                x[0] -= 4.0;
                x[1] += 3.0;
            }
        })
        .unwrap();
    let end = pushed.point(pushed.len() - 1);
    assert!(
        (end[0] - model.frame.attractor[0]).hypot(end[1] - model.frame.attractor[1])
            <= 1e-3 * data.extent
    );
    // Close to the demos: the field follows them (velocity error below
    // 10 % of their mean speed on these smooth spirals).
    let m = lfd_core::metrics::evaluate_ds(&model, &demos).unwrap();
    let mean_speed: f64 =
        data.velocities.iter().map(|v| v.norm()).sum::<f64>() / data.velocities.len() as f64;
    assert!(
        m.velocity_rmse < 0.1 * mean_speed,
        "{} vs {mean_speed}",
        m.velocity_rmse
    );
}

/// On an exactly sampled stable linear system with one component, LPV-DS's
/// constrained least squares is the plain least-squares matrix whenever
/// that matrix meets the learned P's condition (the constraint inactive) —
/// the closed form.
#[test]
fn one_component_lpv_ds_finds_the_least_squares_linear_system() {
    use lfd_core::ds::LpvDsParams;
    // Symmetric negative definite: stable for P = I and any P close to it.
    let a_true = Matrix2::new(-1.2, 0.3, 0.3, -0.9);
    let goal = Vector2::new(1.0, -2.0);
    let demos: Vec<Stroke> = [
        Vector2::new(6.0, 3.0),
        Vector2::new(-4.0, 5.0),
        Vector2::new(3.0, -7.0),
    ]
    .iter()
    .map(|&x0| {
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
        let pos = t
            .iter()
            .flat_map(|&ti| {
                let x = goal + (a_true * ti).exp() * (x0 - goal);
                [x.x, x.y]
            })
            .collect();
        Stroke::new(2, t, pos).unwrap()
    })
    .collect();
    let data = DsData::new(&demos, 1).unwrap();
    let (mut vx, mut xx) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
    for (x, v) in data.positions.iter().zip(&data.velocities) {
        let xt = x - &data.attractor;
        vx += v * xt.transpose();
        xx += &xt * xt.transpose();
    }
    let a_ls = vx * xx.try_inverse().unwrap();
    let mut params = LpvDsParams::new(1);
    params.direction_weight = 0.0;
    params.iterations = 20_000;
    let model = params.fit(&data).unwrap();
    // The least-squares A meets the condition for the learned P…
    let p = &model.p;
    let m = p * &a_ls;
    assert!((&m + m.transpose()).symmetric_eigen().eigenvalues.max() < 0.0);
    // …so the fit is it: probe f(x) = A(x − x*) column by column.
    let a = data.attractor.clone();
    let col = |k: usize| {
        let mut x = [a[0], a[1]];
        x[k] += 1.0;
        model.velocity(&x)
    };
    let (c0, c1) = (col(0), col(1));
    let a_fit = DMatrix::from_row_slice(2, 2, &[c0[0], c1[0], c0[1], c1[1]]);
    // Accelerated projected gradient on a convex quadratic: converged to
    // well under 1e-6 of the matrix's size in 20 000 steps.
    assert!(
        (&a_fit - &a_ls).amax() < 1e-6 * a_ls.amax(),
        "{a_fit} vs {a_ls}"
    );
}

#[test]
fn lpv_ds_files_that_break_the_guarantee_are_refused() {
    use lfd_core::ds::{LpvDs, LpvDsParams};
    let data = DsData::new(&curved_demos(), 2).unwrap();
    assert!(LpvDsParams::new(0).fit(&data).is_err());
    let mut bad_margin = LpvDsParams::new(3);
    bad_margin.margin = f64::NAN;
    assert!(bad_margin.fit(&data).is_err());
    let model = LpvDsParams::new(3).fit(&data).unwrap();
    let json = serde_json::to_value(&model).unwrap();
    let back: LpvDs = serde_json::from_value(json.clone()).unwrap();
    assert_eq!(back, model);
    // The frame is written flat, as before it was a type of its own.
    for key in [
        "dim",
        "attractor",
        "start",
        "duration",
        "position_scale",
        "velocity_scale",
    ] {
        assert!(json.get(key).is_some(), "{key} missing in {json}");
    }
    assert!(json.get("frame").is_none());
    // An unstable Aₖ (positive diagonal) in the file: refused, with why.
    let mut unstable = json.clone();
    unstable["mixture"]["a"][0] = serde_json::json!([[5.0, 0.0, 0.0, 5.0], 2, 2]);
    let e = serde_json::from_value::<LpvDs>(unstable)
        .unwrap_err()
        .to_string();
    assert!(e.contains("AᵀP + PA"), "{e}");
    let mut indefinite = json;
    indefinite["p"] = serde_json::json!([[1.0, 0.0, 0.0, -1.0], 2, 2]);
    assert!(serde_json::from_value::<LpvDs>(indefinite).is_err());
}

/// A pure rotation `ẋ = ω J (x − a)`: the distance to the attractor never
/// shrinks, so a rollout runs all its steps.
struct Spin {
    omega: f64,
}

impl DynamicalSystem for Spin {
    fn dim(&self) -> usize {
        2
    }
    fn attractor(&self) -> &[f64] {
        &[0.0, 0.0]
    }
    fn velocity(&self, x: &[f64]) -> Vec<f64> {
        vec![-self.omega * x[1], self.omega * x[0]]
    }
}

/// A field stiff everywhere (ω·dt = 1000: RK4 needs thousands of sub-steps
/// each step) is an error after `RK4_PER_STEP × max_steps` evaluations,
/// not a rollout of 1 000 × 4 096 × 3 of them; a gentle one (ω·dt = 0.01)
/// stays within the budget and keeps its radius to RK4's accuracy.
#[test]
fn a_stiff_field_is_an_error_within_the_rollouts_budget() {
    let rollout = Rollout {
        dt: 0.01,
        max_steps: 1000,
        stop_distance: 1e-3,
        stop_speed: 0.0,
    };
    let e = rollout
        .run(&Spin { omega: 1e5 }, &[1.0, 0.0], |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("too stiff"), "{e}");
    let path = rollout
        .run(&Spin { omega: 1.0 }, &[1.0, 0.0], |_, _| {})
        .unwrap();
    assert_eq!(path.len(), 1001);
    let end = path.point(1000);
    // The adaptive steps hold each step's error to 1e-6 of the radius.
    assert!((end[0].hypot(end[1]) - 1.0).abs() < 1e-3, "{end:?}");
}

/// The level sets of `V = (x − a)ᵀM(x − a)` lie on `V = cᵢ`, `cᵢ = top ·
/// (i/5)²` with `top` the largest `V` on the reach points (to rounding).
#[test]
fn quadratic_level_sets_lie_on_their_levels() {
    let m = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
    let a = [3.0, -1.0];
    let reach = [[5.0, 0.0], [0.0, 2.0], [3.0, -1.0]];
    let v = |p: &[f64; 2]| {
        let d = [p[0] - a[0], p[1] - a[1]];
        d[0] * (m[(0, 0)] * d[0] + m[(0, 1)] * d[1]) + d[1] * (m[(1, 0)] * d[0] + m[(1, 1)] * d[1])
    };
    let top = reach.iter().map(v).fold(0.0, f64::max);
    let sets = lfd_core::ds::quadratic_level_sets(&m, a, &reach, 5, 64);
    assert_eq!(sets.len(), 5);
    for (i, set) in sets.iter().enumerate() {
        assert_eq!(set.len(), 65);
        let c = top * ((i + 1) as f64 / 5.0).powi(2);
        for p in set {
            assert!((v(p) - c).abs() <= 1e-9 * c, "level {i}: {} vs {c}", v(p));
        }
    }
    // Nothing to draw when every reach point is the attractor.
    assert!(lfd_core::ds::quadratic_level_sets(&m, a, &[a], 5, 64).is_empty());
}

/// The representations table's measures on the curved demos: LPV-DS is a
/// field (restarted mid-way it finishes in the rest's time, every pushed
/// start reaches the goal, no variance); a DMP runs on its clock (a restart
/// takes its whole duration again) and has no variance either.
#[test]
fn representation_measures_tell_a_field_from_a_clock() {
    use lfd_core::dmp::DmpParams;
    use lfd_core::ds::LpvDsParams;
    use lfd_core::movement::Imitate;
    use lfd_core::representation::measure;
    let demos = curved_demos();
    let extent = 10.0;
    let lpv = LpvDsParams::default().imitate(&demos, 0).unwrap();
    let field = measure(&lpv, extent).unwrap();
    assert!(
        !field.time_dependent && field.stable && !field.stochastic,
        "{field:?}"
    );
    assert_eq!((field.attracted, field.pushed_starts), (8, 8));
    let dmp = DmpParams::new(30).imitate(&demos, 0).unwrap();
    let clock = measure(&dmp, extent).unwrap();
    assert!(clock.time_dependent && !clock.stochastic, "{clock:?}");
    assert!(clock.restart_time_ratio.unwrap() > 1.5, "{clock:?}");
}

/// A stable spiral `ẋ = A(x − a)` (eigenvalues −0.5 ± 2i).
struct Spiral {
    attractor: [f64; 2],
}

impl DynamicalSystem for Spiral {
    fn dim(&self) -> usize {
        2
    }
    fn attractor(&self) -> &[f64] {
        &self.attractor
    }
    fn velocity(&self, x: &[f64]) -> Vec<f64> {
        let d = [x[0] - self.attractor[0], x[1] - self.attractor[1]];
        vec![-0.5 * d[0] - 2.0 * d[1], 2.0 * d[0] - 0.5 * d[1]]
    }
}

/// The evenly spaced streamlines (Jobard & Lefer): every seed of the
/// 18 × 18 lattice lies within the separation (half the seed spacing) of
/// a traced line, and no line comes within the separation of a line traced
/// before it but at its last point, where it joins it.
#[test]
fn streamlines_cover_every_seed_and_keep_apart() {
    let field = Spiral {
        attractor: [1.0, -2.0],
    };
    let (lo, hi) = ([-4.0, -6.0], [5.0, 3.0]);
    let grid = 18;
    let lines = lfd_core::ds::streamlines(&field, lo, hi, grid, 600).unwrap();
    let separation = 0.5 * 9.0 / grid as f64;
    let distance = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
    for i in 0..grid {
        for j in 0..grid {
            let seed = [
                lo[0] + 9.0 * (i as f64 + 0.5) / grid as f64,
                lo[1] + 9.0 * (j as f64 + 0.5) / grid as f64,
            ];
            let nearest = lines
                .iter()
                .flat_map(|l| l.points.iter())
                .map(|p| distance(*p, seed))
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < separation,
                "seed {seed:?}: nearest line {nearest}"
            );
        }
    }
    for (m, line) in lines.iter().enumerate() {
        let own = &line.points[..line.points.len() - 1];
        for earlier in &lines[..m] {
            for p in own {
                for q in &earlier.points {
                    assert!(
                        distance(*p, *q) >= separation,
                        "line {m} at {p:?} meets {q:?}"
                    );
                }
            }
        }
    }
    // Fewer lines than seeds: the spiral's lines meet their neighbours'.
    assert!(lines.len() < grid * grid, "{}", lines.len());
}

/// Demos that end apart (here 8 % of their extent: each ends at the goal
/// plus its own offset) are translated, each by its own offset, to end at
/// their mean end — SEDS's preprocessing — or at a chosen point: the
/// shapes are kept sample for sample, the shifts are reported, the mean
/// start stays where it was, and a stable DS fits them with its attractor
/// there.
#[test]
fn demos_whose_ends_differ_are_translated_to_one_attractor() {
    let offsets = [[0.6, -0.3], [-0.5, 0.4], [0.0, 0.5]];
    let demos: Vec<Stroke> = curved_demos()
        .iter()
        .zip(offsets)
        .map(|(d, o)| {
            let positions: Vec<f64> = d
                .positions()
                .chunks_exact(2)
                .flat_map(|p| [p[0] + o[0], p[1] + o[1]])
                .collect();
            Stroke::new(2, d.times().to_vec(), positions).unwrap()
        })
        .collect();
    assert!(DsData::with_ends(&demos, 1, &EndAlignment::Refuse).is_err());
    let data = DsData::new(&demos, 1).unwrap();
    assert!(data.end_spread > 0.05 * data.extent, "{}", data.end_spread);
    let mean_end = [
        demos.iter().map(|d| d.point(d.len() - 1)[0]).sum::<f64>() / 3.0,
        demos.iter().map(|d| d.point(d.len() - 1)[1]).sum::<f64>() / 3.0,
    ];
    for ((fitted, drawn), shift) in data.demos.iter().zip(&demos).zip(&data.end_shifts) {
        let end = fitted.point(fitted.len() - 1);
        assert!((end[0] - mean_end[0]).abs() < 1e-12 && (end[1] - mean_end[1]).abs() < 1e-12);
        // The same shape: every sample moved by the same vector.
        let moved = [
            end[0] - drawn.point(drawn.len() - 1)[0],
            end[1] - drawn.point(drawn.len() - 1)[1],
        ];
        assert!((moved[0].hypot(moved[1]) - shift).abs() < 1e-12);
        for (p, q) in fitted.points().zip(drawn.points()) {
            assert!(
                (p[0] - q[0] - moved[0]).abs() < 1e-12 && (p[1] - q[1] - moved[1]).abs() < 1e-12
            );
        }
    }
    let drawn_start: f64 = demos.iter().map(|d| d.point(0)[0]).sum::<f64>() / 3.0;
    assert!((data.start[0] - drawn_start).abs() < 1e-12);
    assert!((data.attractor[0] - mean_end[0]).abs() < 1e-12);
    // A stable DS from these: every translated demo's start runs to the
    // attractor.
    let model = SedsParams::new(3)
        .fit(&DsData::new(&demos, 2).unwrap())
        .unwrap()
        .model;
    let rollout = Rollout {
        dt: 0.02,
        max_steps: 4000,
        stop_distance: 1e-3 * data.extent,
        stop_speed: 0.0,
    };
    for d in &data.demos {
        let path = rollout.run(&model, d.point(0), |_, _| {}).unwrap();
        let last = path.point(path.len() - 1);
        let miss = (last[0] - mean_end[0]).hypot(last[1] - mean_end[1]);
        assert!(miss <= 1e-3 * data.extent, "ends {miss} from the attractor");
    }
    // At a chosen point instead.
    let at = DsData::with_ends(&demos, 1, &EndAlignment::At(vec![5.0, -1.0])).unwrap();
    for d in &at.demos {
        assert_eq!(d.point(d.len() - 1), &[5.0, -1.0]);
    }
    assert_eq!(at.attractor.as_slice(), &[5.0, -1.0]);
}
