//! The Baxter arm: forward kinematics against the DH table by hand, the
//! Jacobian against finite differences, FK/IK round trips, unreachable and
//! singular targets, writing a character on the page, PD tracking and ILC,
//! joint CSV.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::arm::{
    benchmark_writing, iterative_learning_control, plan_writing, tip_rmse, Arm, IkOptions,
    IkTarget, JointDynamics, JointTrajectory, Joints, Page, PageMapping, PenMotion, WritingRun,
    WritingRunSettings, JOINT_COUNT,
};
use lfd_core::trajectory::Stroke;
use lfd_core::Error;
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};

fn rng(seed: u64) -> rand_pcg::Pcg64Mcg {
    rand_pcg::Pcg64Mcg::seed_from_u64(seed)
}

/// A random configuration `margin` radians inside the limits.
fn random_joints(arm: &Arm, rng: &mut impl Rng, margin: f64) -> Joints {
    Joints::from_fn(|i, _| {
        let j = &arm.joints[i];
        rng.random_range(j.min + margin..j.max - margin)
    })
}

#[test]
fn forward_kinematics_of_zero_configuration_matches_the_table_by_hand() {
    // Standard DH, A = Rz(θ)Tz(d)Tx(a)Rx(α), all θ = 0 except S1's +π/2 offset.
    // S0 (α = −π/2): origin (a₁, 0, d₁) = (0.069, 0, 0.2703); z₁ = (0, 1, 0).
    // S1 (θ = π/2, α = π/2): x₂ = (0, 0, −1), z₂ = (1, 0, 0): the arm points
    //   forward. E0: origin + d₃ z₂ + a₃ x₂ = (0.4334, 0, 0.2013).
    // E1 turns z back to (1, 0, 0); W0: + d₅ z₄ + a₅ x₅ = (0.8077, 0, 0.1913).
    // W1 keeps z = (1, 0, 0); W2: + d₇ z₆ = (1.0372, 0, 0.1913); the pen adds
    //   0.12 m along z₇ = (1, 0, 0).
    let arm = Arm::baxter_left();
    let frames = arm.frames(&Joints::zeros());
    let close = |a: Vector3<f64>, b: [f64; 3]| (a - Vector3::from(b)).norm() < 1e-12;
    assert!(close(frames[1].origin, [0.069, 0.0, 0.2703]));
    assert!(close(frames[3].origin, [0.4334, 0.0, 0.2013]));
    assert!(close(frames[5].origin, [0.8077, 0.0, 0.1913]));
    assert!(close(frames[7].origin, [1.0372, 0.0, 0.1913]));
    let pen = arm.pen_pose(&Joints::zeros());
    assert!(close(pen.tip, [1.1572, 0.0, 0.1913]), "{:?}", pen.tip);
    assert!(close(pen.axis, [1.0, 0.0, 0.0]));
    // Joint axes by hand: z₀ = up, z₁ = (0, 1, 0), z₂ = forward, z₃ = (0, 1, 0).
    assert!(close(frames[0].z_axis(), [0.0, 0.0, 1.0]));
    assert!(close(frames[1].z_axis(), [0.0, 1.0, 0.0]));
    assert!(close(frames[2].z_axis(), [1.0, 0.0, 0.0]));
    assert!(close(frames[3].z_axis(), [0.0, 1.0, 0.0]));
}

#[test]
fn jacobian_matches_finite_differences() {
    let arm = Arm::baxter_left();
    let mut rng = rng(1);
    let h = 1e-6;
    for _ in 0..50 {
        let q = random_joints(&arm, &mut rng, 0.01);
        let jac = arm.jacobian(&q);
        let frames = arm.frames(&q);
        let rotation = frames[JOINT_COUNT].rotation;
        for i in 0..JOINT_COUNT {
            let (mut plus, mut minus) = (q, q);
            plus[i] += h;
            minus[i] -= h;
            let linear = (arm.pen_pose(&plus).tip - arm.pen_pose(&minus).tip) / (2.0 * h);
            // ω from Ṙ Rᵀ = [ω]×.
            let dr: Matrix3<f64> = (arm.frames(&plus)[JOINT_COUNT].rotation
                - arm.frames(&minus)[JOINT_COUNT].rotation)
                / (2.0 * h);
            let skew = dr * rotation.transpose();
            let angular = Vector3::new(skew[(2, 1)], skew[(0, 2)], skew[(1, 0)]);
            let column = jac.column(i);
            assert!(
                (column.fixed_rows::<3>(0) - linear).norm() < 1e-7,
                "linear column {i}"
            );
            assert!(
                (column.fixed_rows::<3>(3) - angular).norm() < 1e-7,
                "angular column {i}"
            );
        }
    }
}

#[test]
fn fk_ik_round_trip_over_random_reachable_poses() {
    let arm = Arm::baxter_left();
    let options = IkOptions::default();
    let mut rng = rng(2);
    let mut worst = 0.0_f64;
    for case in 0..300 {
        let q = random_joints(&arm, &mut rng, 0.0);
        let pose = arm.pen_pose(&q);
        let target = IkTarget {
            tip: pose.tip,
            axis: Some(pose.axis),
        };
        // From a different configuration nearby: the target is reachable.
        let seed = arm.clamp(&(q + Joints::from_fn(|_, _| rng.random_range(-0.3..0.3))));
        let solution = arm.solve_ik(&target, &seed, &options);
        assert!(arm.within_limits(&solution.joints, 0.0), "case {case}");
        let reached = arm.pen_pose(&solution.joints);
        let error = (reached.tip - pose.tip).norm();
        worst = worst.max(error);
        assert!(
            error < 1e-6,
            "case {case}: {error} m after {} it",
            solution.iterations
        );
        assert!(
            reached.axis.dot(&pose.axis) > 1.0 - 1e-9,
            "case {case}: axis"
        );
        assert!((solution.position_error - error).abs() < 1e-12);
    }
    assert!(worst < 1e-6);
}

#[test]
fn position_only_targets_from_the_writing_posture() {
    let arm = Arm::baxter_left();
    let mut rng = rng(3);
    for case in 0..100 {
        let q = random_joints(&arm, &mut rng, 0.2);
        let tip = arm.pen_pose(&q).tip;
        let solution = arm.solve_ik(
            &IkTarget { tip, axis: None },
            &Arm::writing_posture(),
            &IkOptions::default(),
        );
        assert!(
            solution.converged,
            "case {case}: {}",
            solution.position_error
        );
        assert!((arm.pen_pose(&solution.joints).tip - tip).norm() < 1e-6);
    }
}

#[test]
fn unreachable_targets_give_the_nearest_pose_and_the_error() {
    let arm = Arm::baxter_left();
    let options = IkOptions::default();
    let far = IkTarget {
        tip: Vector3::new(3.0, 0.5, 0.2),
        axis: Some(Vector3::new(0.0, 0.0, -1.0)),
    };
    let solution = arm.solve_ik(&far, &Arm::writing_posture(), &options);
    // Reported as unreachable: not converged, and the error says how far.
    assert!(!solution.converged);
    assert!(solution.joints.iter().all(|v| v.is_finite()));
    // The arm reaches about 1.27 m from the shoulder: the pen stops short.
    let tip = arm.pen_pose(&solution.joints).tip;
    assert!((solution.position_error - (far.tip - tip).norm()).abs() < 1e-12);
    assert!(solution.position_error > 1.5 && solution.position_error < 2.3);
    // It stretched towards the target: closer than where it started.
    let start = (arm.pen_pose(&Arm::writing_posture()).tip - far.tip).norm();
    assert!(solution.position_error < start - 0.3);

    for bad in [f64::NAN, f64::INFINITY, 1e300] {
        let target = IkTarget {
            tip: Vector3::new(bad, 0.0, 0.0),
            axis: None,
        };
        let solution = arm.solve_ik(&target, &Arm::writing_posture(), &options);
        assert!(solution.joints.iter().all(|v| v.is_finite()));
        assert!(!solution.converged);
    }
    // A zero axis is not a direction.
    let solution = arm.solve_ik(
        &IkTarget {
            tip: Vector3::new(0.6, 0.2, -0.2),
            axis: Some(Vector3::zeros()),
        },
        &Arm::writing_posture(),
        &options,
    );
    assert!(solution.position_error.is_infinite() && !solution.converged);
    // A NaN seed is clamped to the middle of the range, not propagated.
    let seed = Joints::from_element(f64::NAN);
    let solution = arm.solve_ik(
        &IkTarget {
            tip: Vector3::new(0.6, 0.2, -0.2),
            axis: None,
        },
        &seed,
        &options,
    );
    assert!(solution.converged && solution.joints.iter().all(|v| v.is_finite()));
}

/// Targets made from configurations with joints exactly at a limit, solved
/// from seeds pushed past that limit: the clamped solver must still meet the
/// target and say so (staying within the limits holds by construction —
/// the solver clamps — so it proves nothing; converging with a joint held at
/// its limit does).
#[test]
fn targets_at_joint_limits_converge_with_the_limit_active() {
    let arm = Arm::baxter_left();
    let options = IkOptions::default();
    let mut rng = rng(11);
    let mut at_limit_in_solution = 0;
    let mut cases = 0;
    // W2 (the last joint) is held by the solver; S0…W1 are tried.
    for joint in 0..JOINT_COUNT - 1 {
        for upper in [false, true] {
            // E1's lower limit (−0.05 rad) is the stretched arm: a singular
            // pose, where no solver meets 1e-8 m in bounded steps (covered
            // by `singular_configurations_stay_finite`).
            if joint == 3 && !upper {
                continue;
            }
            for _ in 0..5 {
                let mut q = random_joints(&arm, &mut rng, 0.2);
                let limits = &arm.joints[joint];
                q[joint] = if upper { limits.max } else { limits.min };
                let pose = arm.pen_pose(&q);
                let target = IkTarget {
                    tip: pose.tip,
                    axis: Some(pose.axis),
                };
                let mut seed = q;
                for k in 0..JOINT_COUNT - 1 {
                    seed[k] += rng.random_range(-0.2..0.2);
                }
                // Push the limited joint past its limit: the clamp must act.
                seed[joint] += if upper { 0.3 } else { -0.3 };
                let solution = arm.solve_ik(&target, &seed, &options);
                cases += 1;
                assert!(
                    solution.converged,
                    "joint {joint} at its {} limit: not converged ({} m, {} rad)",
                    if upper { "upper" } else { "lower" },
                    solution.position_error,
                    solution.axis_error
                );
                let tip = arm.pen_pose(&solution.joints).tip;
                assert!((tip - target.tip).norm() < 1e-6);
                if (solution.joints[joint] - q[joint]).abs() < 1e-6 {
                    at_limit_in_solution += 1;
                }
            }
        }
    }
    println!("{at_limit_in_solution}/{cases} solutions keep the joint at its limit");
    assert!(at_limit_in_solution > 0, "no solution used the limit");
}

#[test]
fn singular_configurations_stay_finite() {
    let arm = Arm::baxter_left();
    let options = IkOptions::default();
    // The stretched zero configuration is singular (all axes in one plane
    // through the tip line); ask for a point just beyond its reach along it.
    let stretched = Joints::zeros();
    let tip = arm.pen_pose(&stretched).tip;
    let beyond = IkTarget {
        tip: tip * 1.05,
        axis: None,
    };
    let solution = arm.solve_ik(&beyond, &stretched, &options);
    assert!(solution.joints.iter().all(|v| v.is_finite()));
    assert!(solution.position_error.is_finite() && !solution.converged);
    assert!(solution.position_error < 0.1);
    // Exactly at the singular pose: converges where it stands.
    let at = arm.solve_ik(&IkTarget { tip, axis: None }, &stretched, &options);
    assert!(at.converged && at.iterations == 0);
    // A target on the first joint's axis (shoulder singularity for S0).
    let on_axis = IkTarget {
        tip: Vector3::new(0.0, 0.0, -0.5),
        axis: None,
    };
    let solution = arm.solve_ik(&on_axis, &stretched, &options);
    assert!(solution.joints.iter().all(|v| v.is_finite()));
    assert!(solution.position_error.is_finite());
}

/// A character with three strokes (a cross and a diagonal), canvas units,
/// y down, drawn at about 100 units per second.
fn character() -> Vec<Stroke> {
    let line = |from: [f64; 2], to: [f64; 2], t0: f64| {
        let n = 60;
        let times: Vec<f64> = (0..n).map(|i| t0 + i as f64 / (n - 1) as f64).collect();
        let positions = (0..n)
            .flat_map(|i| {
                let s = i as f64 / (n - 1) as f64;
                let s = s * s * (3.0 - 2.0 * s);
                [
                    from[0] + (to[0] - from[0]) * s,
                    from[1] + (to[1] - from[1]) * s,
                ]
            })
            .collect();
        Stroke::new(2, times, positions).unwrap()
    };
    vec![
        line([0.0, 50.0], [100.0, 50.0], 0.0),
        line([50.0, 0.0], [50.0, 100.0], 1.5),
        line([50.0, 50.0], [5.0, 95.0], 3.0),
    ]
}

fn writing_of(strokes: &[Stroke]) -> (Arm, lfd_core::arm::Writing, Page) {
    let arm = Arm::baxter_left();
    let page = Page::default();
    let mapping = PageMapping::fit(strokes, &page, 0.7, true).unwrap();
    let plan = plan_writing(strokes, &page, &mapping, &PenMotion::default()).unwrap();
    let writing = arm
        .write(&plan, &Arm::writing_posture(), &IkOptions::default())
        .unwrap();
    (arm, writing, page)
}

#[test]
fn writing_a_character_stays_within_limits_and_on_the_page() {
    let strokes = character();
    let (arm, writing, page) = writing_of(&strokes);
    let plan = &writing.plan;
    assert!(
        writing.max_tip_error() < 1e-3,
        "{}",
        writing.max_tip_error()
    );
    assert!(writing.axis_errors.iter().all(|&a| a < 1e-3));
    for q in &writing.commanded.joints {
        assert!(arm.within_limits(q, 0.0));
    }
    // Pen down on the page inside its borders, pen up at the lift height.
    let lift = PenMotion::default().lift_height;
    for (tip, &down) in plan.tips.iter().zip(&plan.pen_down) {
        let [u, v, h] = page.coordinates(tip);
        if down {
            assert!(h.abs() < 1e-12);
            assert!(u.abs() <= page.width / 2.0 && v.abs() <= page.height / 2.0);
        } else {
            assert!(h > -1e-12 && h <= lift + 1e-12);
        }
    }
    // Three strokes: three pen-down runs, and travel reaches the lift height.
    let runs = plan.pen_down.windows(2).filter(|w| !w[0] && w[1]).count();
    assert_eq!(runs, 3);
    let highest = plan
        .tips
        .iter()
        .map(|t| page.coordinates(t)[2])
        .fold(0.0, f64::max);
    assert!((highest - lift).abs() < 1e-9);
    // The canvas is y-down: the first stroke's start (x = 0) is the page's
    // left, the vertical stroke goes from the top of the page to the bottom.
    let first_down = plan.pen_down.iter().position(|&d| d).unwrap();
    assert!(page.coordinates(&plan.tips[first_down])[0] < 0.0);
    // W2 turns the pen about its own axis, which the task leaves free: it is
    // held where the posture has it, not jittered by the redundancy.
    let w2 = Arm::writing_posture()[JOINT_COUNT - 1];
    assert!(writing
        .commanded
        .joints
        .iter()
        .all(|q| q[JOINT_COUNT - 1] == w2));
    assert_joints_are_smooth(&writing.commanded);
}

/// Every joint's step stays within what Baxter can move in one sample (its
/// joint speed limits are 2.0 rad/s for S0…E1 and 4.0 rad/s for W0…W2), and
/// the motion has no sample-rate jitter: for a smooth motion of frequency ω
/// sampled every dt, the third difference is ~(ω dt)² of the first
/// (writing at ≤ 2 Hz, 10 ms: ~0.02), while jitter at the sample rate makes
/// it ≥ 1. The bound 0.1 separates the two.
fn assert_joints_are_smooth(trajectory: &JointTrajectory) {
    let dt = trajectory.dt;
    let speed_limit = [2.0, 2.0, 2.0, 2.0, 4.0, 4.0, 4.0];
    let q = &trajectory.joints;
    for k in 0..JOINT_COUNT {
        let first: Vec<f64> = q.windows(2).map(|w| w[1][k] - w[0][k]).collect();
        let third: Vec<f64> = q
            .windows(4)
            .map(|w| w[3][k] - 3.0 * w[2][k] + 3.0 * w[1][k] - w[0][k])
            .collect();
        let largest = first.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            largest <= speed_limit[k] * dt,
            "joint {k}: step {largest} rad in {dt} s"
        );
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        let (r1, r3) = (rms(&first), rms(&third));
        assert!(
            r3 <= 0.1 * r1 + 1e-12,
            "joint {k} jitters: third-difference RMS {r3} vs step RMS {r1}"
        );
    }
}

/// The whole run the studio shows (plan → IK of movement and demos → ILC →
/// executed tips → ink), in the core: the tips' RMSE falls to a tenth, the
/// ink lies on the page and grows with time.
#[test]
fn a_writing_run_learns_and_leaves_ink_on_the_page() {
    let strokes = character();
    // The three strokes as one movement (how the studio writes a model).
    let joined = lfd_core::trajectory::Demonstration::new(strokes.clone())
        .unwrap()
        .concatenated();
    let settings = WritingRunSettings::default();
    let run = WritingRun::compute(&joined, &strokes, &settings).unwrap();
    assert_eq!(run.trials.len(), settings.ilc_trials);
    assert_eq!(run.demo_joints.len(), 3);
    assert!(run.writing.max_tip_error() < 1e-3);
    let first = run.tip_rmse[0];
    let last = *run.tip_rmse.last().unwrap();
    assert!(
        first > 1e-4 && last <= 0.1 * first,
        "tip RMSE {first} → {last}"
    );
    // The RMSE helper against its definition on a shifted path.
    let tips = &run.trial_tips[0];
    let shifted: Vec<_> = tips
        .iter()
        .map(|t| t + Vector3::new(0.003, 0.004, 0.0))
        .collect();
    assert!((tip_rmse(tips, &shifted).unwrap() - 0.005).abs() < 1e-12);
    assert!(tip_rmse(tips, &shifted[1..]).is_err());
    // Ink: on the page plane, inside it, more of it as time goes on.
    let shown = run.trial_index(0);
    assert_eq!(shown, settings.ilc_trials - 1);
    let ink_at = |t: f64| run.ink(shown, t).iter().map(Vec::len).sum::<usize>();
    assert_eq!(ink_at(0.0), 0);
    assert!(ink_at(run.duration() / 2.0) > 0);
    assert!(ink_at(run.duration() / 2.0) < ink_at(f64::INFINITY));
    let all = run.ink(shown, f64::INFINITY);
    // The joined movement travels between strokes on the page (one stroke).
    assert!(!all.is_empty());
    for p in all.iter().flatten() {
        let [u, v, h] = run.page.coordinates(p);
        assert!(
            h.abs() < 1e-12 && u.abs() <= run.page.width / 2.0 && v.abs() <= run.page.height / 2.0
        );
    }
    // Bad settings are typed errors.
    let bad = WritingRunSettings {
        ilc_trials: 0,
        ..settings.clone()
    };
    assert!(WritingRun::compute(&joined, &strokes, &bad).is_err());
    let clock = || 0.0;
    let bench = benchmark_writing(&joined, &strokes, &settings, 1, &clock).unwrap();
    assert_eq!(bench.ik_points, 1000);
    assert!(bench.ik_max_error_mm < 1.0);
}

#[test]
fn pd_tracking_lags_and_ilc_cuts_the_error_to_a_tenth() {
    let strokes = character();
    let (arm, writing, _) = writing_of(&strokes);
    let dynamics = JointDynamics::baxter(&arm, &Arm::writing_posture(), 12.0, 0.9).unwrap();
    let trials = iterative_learning_control(&dynamics, &writing.commanded, 10, 1.0).unwrap();
    assert_eq!(trials.len(), 10);
    let first = trials[0].rmse;
    let last = trials[9].rmse;
    // The untrained arm lags visibly; learning removes 90% of it.
    assert!(first > 1e-3, "first trial RMSE {first}");
    assert!(last <= 0.1 * first, "RMSE {first} → {last}");
    for w in trials.windows(2) {
        assert!(w[1].rmse < w[0].rmse, "ILC RMSE must fall every trial");
    }
    // In pen-tip terms too.
    let want = arm.pen_path(&writing.commanded);
    let tips = |executed: &JointTrajectory| tip_rmse(&want, &arm.pen_path(executed)).unwrap();
    assert!(tips(&trials[9].executed) <= 0.1 * tips(&trials[0].executed));
    // Trial 1 commands the desired trajectory itself.
    assert_eq!(trials[0].commanded, writing.commanded);
}

#[test]
fn bad_dynamics_and_ilc_input_are_errors() {
    let arm = Arm::baxter_left();
    let posture = Arm::writing_posture();
    assert!(JointDynamics::baxter(&arm, &posture, 0.0, 1.0).is_err());
    assert!(JointDynamics::baxter(&arm, &posture, f64::NAN, 1.0).is_err());
    let dynamics = JointDynamics::baxter(&arm, &posture, 12.0, 0.9).unwrap();
    let short = JointTrajectory {
        dt: 0.01,
        joints: vec![posture],
    };
    assert!(matches!(
        dynamics.simulate(&short),
        Err(Error::TooFewSamples { .. })
    ));
    let two = JointTrajectory {
        dt: 0.01,
        joints: vec![posture, posture],
    };
    assert!(iterative_learning_control(&dynamics, &two, 0, 1.0).is_err());
    assert!(iterative_learning_control(&dynamics, &two, 3, f64::NAN).is_err());
    let mut broken = dynamics.clone();
    broken.inertia[2] = 0.0;
    assert!(broken.simulate(&two).is_err());
}

#[test]
fn bad_writing_input_is_an_error() {
    let page = Page::default();
    let mapping = PageMapping::fit(&character(), &page, 0.8, true).unwrap();
    let motion = PenMotion::default();
    assert!(matches!(
        plan_writing(&[], &page, &mapping, &motion),
        Err(Error::NoDemonstrations)
    ));
    let three_d = Stroke::new(3, vec![0.0, 1.0], vec![0.0; 6]).unwrap();
    assert!(plan_writing(std::slice::from_ref(&three_d), &page, &mapping, &motion).is_err());
    assert!(PageMapping::fit(&[three_d], &page, 0.8, true).is_err());
    assert!(PageMapping::fit(&[], &page, 0.8, true).is_err());
    let bent = Page {
        up: [0.5, 0.5, 0.0],
        ..Page::default()
    };
    assert!(plan_writing(&character(), &bent, &mapping, &motion).is_err());
    for stopped in [
        PenMotion {
            dt: 0.0,
            ..PenMotion::default()
        },
        PenMotion {
            time_scale: -1.0,
            ..PenMotion::default()
        },
        PenMotion {
            lift_height: f64::NAN,
            ..PenMotion::default()
        },
    ] {
        assert!(plan_writing(&character(), &page, &mapping, &stopped).is_err());
    }
    // Writing three times slower: the pen-down part takes three times as many samples.
    let slow = PenMotion {
        time_scale: 3.0,
        ..PenMotion::default()
    };
    let down = |m: &PenMotion| {
        plan_writing(&character(), &page, &mapping, m)
            .unwrap()
            .pen_down
            .iter()
            .filter(|&&d| d)
            .count()
    };
    assert_eq!(down(&slow), 3 * (down(&motion) - 3) + 3);
    // A one-point stroke is a dot: the pen lowers, touches, lifts.
    let dot = Stroke::new(2, vec![0.0], vec![3.0, 4.0]).unwrap();
    let dot_mapping = PageMapping::fit(std::slice::from_ref(&dot), &page, 0.8, true).unwrap();
    let plan = plan_writing(&[dot], &page, &dot_mapping, &motion).unwrap();
    assert_eq!(plan.pen_down.iter().filter(|&&d| d).count(), 1);
    // Huge coordinates scale down onto the page.
    let huge = Stroke::new(2, vec![0.0, 1.0], vec![0.0, 0.0, 1e12, 1e12]).unwrap();
    let huge_mapping = PageMapping::fit(std::slice::from_ref(&huge), &page, 0.8, true).unwrap();
    let plan = plan_writing(&[huge], &page, &huge_mapping, &motion).unwrap();
    assert!(plan
        .tips
        .iter()
        .all(|t| page.coordinates(t)[0].abs() <= page.width / 2.0));
}

#[test]
fn joint_csv_round_trips_and_rejects_bad_files() {
    let strokes = character();
    let (_, writing, _) = writing_of(&strokes);
    let csv = writing.commanded.to_csv();
    // The SDK joint recorder's header, which its playback script reads.
    assert!(csv.starts_with("time,left_s0,left_s1,left_e0,left_e1,left_w0,left_w1,left_w2\n"));
    let back = JointTrajectory::from_csv(&csv).unwrap();
    // Files exported before, with `t`, still read.
    let old = JointTrajectory::from_csv(&csv.replacen("time,", "t,", 1)).unwrap();
    assert_eq!(old, back);
    assert_eq!(back.len(), writing.commanded.len());
    assert!((back.dt - writing.commanded.dt).abs() < 1e-12);
    assert!(back.rmse(&writing.commanded).unwrap() < 1e-15);
    for bad in [
        "",
        "t,a,b\n0,1,2\n",
        "t,left_s0,left_s1,left_e0,left_e1,left_w0,left_w1,left_w2\n0,0,0,0,0,0,0,0\n",
        "t,left_s0,left_s1,left_e0,left_e1,left_w0,left_w1,left_w2\n0,0,0,0,0,0,0,0\n0.1,0,0,x,0,0,0,0\n",
        "t,left_s0,left_s1,left_e0,left_e1,left_w0,left_w1,left_w2\n0,0,0,0,0,0,0,0\n0.1,0,0,NaN,0,0,0,0\n",
        "t,left_s0,left_s1,left_e0,left_e1,left_w0,left_w1,left_w2\n0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,0\n0.5,0,0,0,0,0,0,0\n",
    ] {
        assert!(JointTrajectory::from_csv(bad).is_err(), "{bad:?}");
    }
}

#[test]
fn trajectory_interpolation_is_clamped_and_linear() {
    let a = Joints::zeros();
    let b = Joints::from_element(1.0);
    let trajectory = JointTrajectory {
        dt: 0.5,
        joints: vec![a, b],
    };
    assert_eq!(trajectory.at(-1.0).unwrap(), a);
    assert_eq!(trajectory.at(9.0).unwrap(), b);
    assert!((trajectory.at(0.25).unwrap() - Joints::from_element(0.5)).amax() < 1e-15);
    assert_eq!(trajectory.at(f64::NAN).unwrap(), a);
    let empty = JointTrajectory {
        dt: 0.5,
        joints: vec![],
    };
    assert!(empty.at(0.0).is_none());
}

/// The run in steps is the same work as the separate pieces in one go: IK of
/// the movement's and each demo's plan (`Arm::write`, warm-started along the
/// path) and ILC on the movement — equal to the last bit; progress rises by
/// at most one step's work and ends at its total.
#[test]
fn a_writing_run_in_steps_equals_the_pieces_in_one_go() {
    use lfd_core::arm::{WritingRunJob, IK_SAMPLES_PER_STEP};
    let strokes = character();
    let joined = lfd_core::trajectory::Demonstration::new(strokes.clone())
        .unwrap()
        .concatenated();
    let settings = WritingRunSettings {
        ilc_trials: 4,
        ..WritingRunSettings::default()
    };
    let mut job = WritingRunJob::new(&joined, &strokes, &settings).unwrap();
    let total = job.progress().total;
    let mut steps = 0;
    let mut last_done = 0;
    let run = loop {
        steps += 1;
        let outcome = job.step().unwrap();
        let progress = job.progress();
        assert!(progress.done > last_done && progress.done <= total);
        last_done = progress.done;
        if let Some(run) = outcome {
            break run;
        }
    };
    assert_eq!(last_done, total);

    let page = Page::default();
    let motion = PenMotion {
        time_scale: settings.slowdown,
        ..PenMotion::default()
    };
    let mut everything = strokes.clone();
    everything.push(joined.clone());
    let mapping = PageMapping::fit(&everything, &page, settings.page_fill, true).unwrap();
    let arm = Arm::baxter_left();
    let write = |s: &Stroke| {
        let plan = plan_writing(std::slice::from_ref(s), &page, &mapping, &motion).unwrap();
        arm.write(&plan, &Arm::writing_posture(), &IkOptions::default())
            .unwrap()
    };
    let writing = write(&joined);
    assert_eq!(run.writing, writing);
    for (demo, joints) in strokes.iter().zip(&run.demo_joints) {
        assert_eq!(joints, &write(demo).commanded);
    }
    let dynamics = JointDynamics::baxter(
        &arm,
        &writing.commanded.joints[0],
        settings.bandwidth,
        settings.zeta,
    )
    .unwrap();
    let trials =
        iterative_learning_control(&dynamics, &writing.commanded, 4, settings.learning_rate)
            .unwrap();
    assert_eq!(run.trials, trials);
    // Every path in chunks of IK_SAMPLES_PER_STEP, then one step per trial.
    let chunks: usize = std::iter::once(&joined)
        .chain(&strokes)
        .map(|s| {
            let plan = plan_writing(std::slice::from_ref(s), &page, &mapping, &motion).unwrap();
            plan.tips.len().div_ceil(IK_SAMPLES_PER_STEP)
        })
        .sum();
    assert_eq!(steps, chunks + 4);
}
