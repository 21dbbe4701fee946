//! The spatial scaling (Koutras & Doulgeri 2020) on what is not a tidy
//! stroke: its rotation is a proper one in any dimension (also 7-D joint
//! space), continuous away from the opposite direction; and where a
//! demonstration's start and goal are close for its size, the rollout is
//! bounded by a blend towards Hoffmann's scaling, with a warning.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::character::{
    layouts_from_json, synthetic_demos, HandVariation, LibraryParams, Placement,
};
use lfd_core::dmp::{
    spatial_blend, spatial_scaling, Dmp, DmpConfig, DmpParams, DmpWarning, Scaling,
    SPATIAL_FULL_SHARE,
};
use lfd_core::trajectory::Stroke;
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// `S = scale · R`: `R` orthogonal with determinant +1, and `S from = to`.
fn assert_similarity(from: &[f64], to: &[f64]) {
    let d = from.len();
    let s = spatial_scaling(from, to);
    let scale = norm(to) / norm(from);
    let r = DMatrix::from_row_slice(d, d, &s) / scale;
    let det = r.determinant();
    assert!((det - 1.0).abs() < 1e-10, "det {det} for {from:?} → {to:?}");
    let off = (r.transpose() * &r - DMatrix::identity(d, d)).abs().max();
    assert!(off < 1e-12, "RᵀR − I = {off} for {from:?} → {to:?}");
    let turned = DMatrix::from_row_slice(d, d, &s) * nalgebra::DVector::from_column_slice(from);
    let miss = (0..d)
        .map(|k| (turned[k] - to[k]).abs())
        .fold(0.0, f64::max);
    assert!(
        miss < 1e-12 * (1.0 + norm(to)),
        "S from misses to by {miss}"
    );
}

/// Random pairs in 2, 3 and 7 dimensions, and exactly opposite ones (where
/// the old code returned −I: a reflection in odd dimensions).
#[test]
fn spatial_scaling_is_a_proper_rotation_in_any_dimension() {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(30);
    for d in [2, 3, 7] {
        for _ in 0..50 {
            let from: Vec<f64> = (0..d).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect();
            let to: Vec<f64> = (0..d).map(|_| rng.random::<f64>() * 4.0 - 2.0).collect();
            assert_similarity(&from, &to);
            let opposite: Vec<f64> = from.iter().map(|x| -2.5 * x).collect();
            assert_similarity(&from, &opposite);
            let same: Vec<f64> = from.iter().map(|x| 0.5 * x).collect();
            assert_similarity(&from, &same);
        }
    }
    // The pair: both now half turns in the x–y plane.
    assert_similarity(&[1.0, 0.0, 0.0], &[-1.0, 1e-7, 0.0]);
    assert_similarity(&[1.0, 0.0, 0.0], &[-1.0, 0.0, 0.0]);
    // One dimension has no rotation that turns a vector round: the ratio.
    assert_eq!(spatial_scaling(&[2.0], &[-3.0]), vec![-1.5]);
}

/// Near the opposite direction the matrix changes no faster than the
/// direction does: `[-1, 1e-7, 0]` and `[-1, 1e-3, 0]` (from `[1, 0, 0]`)
/// are turns by π − 1e-7 and π − 1e-3 in the same plane, whose entries
/// differ by at most the angle between them (|d sin|, |d cos| ≤ |dθ|), plus
/// the change of length (5e-7). Before, the first was −I and the second
/// diag(−1, −1, 1).
#[test]
fn spatial_scaling_is_continuous_away_from_the_opposite_direction() {
    let from = [1.0, 0.0, 0.0];
    let a = spatial_scaling(&from, &[-1.0, 1e-7, 0.0]);
    let b = spatial_scaling(&from, &[-1.0, 1e-3, 0.0]);
    let gap = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let angle = (1e-3f64).atan() - (1e-7f64).atan();
    assert!(gap <= angle + 5e-7 + 1e-12, "entries differ by {gap}");
    // Along a path that passes by the opposite direction in every
    // dimension: each step moves the matrix by at most its angle (and the
    // change of length, none here: unit vectors).
    for d in [2, 3, 7] {
        let mut from = vec![0.0; d];
        from[0] = 1.0;
        let steps = 2000;
        let mut previous: Option<Vec<f64>> = None;
        for i in 0..=steps {
            // From +x round to just short of −x, then past it at 1e-6 off.
            let theta = std::f64::consts::PI * (f64::from(i) / f64::from(steps)) * 0.999_999;
            let mut to = vec![0.0; d];
            to[0] = theta.cos();
            to[d - 1] = theta.sin();
            let m = spatial_scaling(&from, &to);
            if let Some(p) = &previous {
                let gap = m
                    .iter()
                    .zip(p)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
                let step = std::f64::consts::PI * 0.999_999 / f64::from(steps);
                assert!(gap <= step * (1.0 + 1e-9) + 1e-12, "d {d}, step {i}: {gap}");
            }
            previous = Some(m);
        }
    }
}

/// A circle drawn from rest to rest that closes 1 % of its circumference
/// short of its start: start and goal are 2.2 % of its extent apart (2 r
/// sin(0.01 π) over the diagonal 2√2 r of its bounding box). A goal
/// moved by a fifth of the radius magnifies the full similarity by
/// (1.9 + 6) / 1.9 ≈ 4: its rollout reaches 5.4 radii from the centre (the
/// closer a loop closes, the more: 18.9 in the case), with no
/// warning before; the bounded one warns and is Hoffmann's.
#[test]
fn a_closing_loop_is_bounded_and_warned_of() {
    let n = 200;
    let radius = 30.0;
    let times: Vec<f64> = (0..n).map(|i| f64::from(i) / f64::from(n - 1)).collect();
    let pos: Vec<f64> = times
        .iter()
        .flat_map(|t| {
            let s = 0.99
                * std::f64::consts::TAU
                * (10.0 * t.powi(3) - 15.0 * t.powi(4) + 6.0 * t.powi(5));
            [radius * s.sin(), radius * (1.0 - s.cos())]
        })
        .collect();
    let loop_ = Stroke::new(2, times, pos).unwrap();
    let spatial = DmpParams::new(30)
        .scaling(Scaling::Spatial)
        .fit(&loop_)
        .unwrap();
    let warned = spatial
        .warnings
        .iter()
        .find_map(|w| match w {
            DmpWarning::ShortSpatialBase { share, blend } => Some((*share, *blend)),
            _ => None,
        })
        .expect("a warning of the short start→goal base");
    assert!(
        (warned.0 - 2.22).abs() < 0.01 && warned.1 == 0.0,
        "{warned:?}"
    );
    let goal = {
        let g = loop_.point(loop_.len() - 1);
        vec![g[0] + 0.2 * radius, g[1]]
    };
    let centre = [0.0, radius];
    let reach = |s: &Stroke| {
        s.points()
            .map(|p| norm(&[p[0] - centre[0], p[1] - centre[1]]))
            .fold(0.0, f64::max)
            / radius
    };
    let moved = DmpConfig::new().goal(goal.clone());
    let bounded = spatial.rollout(&moved).unwrap();
    let full = spatial.rollout(&moved.clone().spatial_blend(1.0)).unwrap();
    assert!(
        reach(&full) > 4.0,
        "the full similarity reaches {}",
        reach(&full)
    );
    // Blend 0 is Hoffmann's rollout; the Hoffmann model differs from it by
    // its own fit of the `(g − x₀) s` term, within twice the two models'
    // reproduction error at the demonstrated goal.
    let hoffmann = DmpParams::new(30).fit(&loop_).unwrap();
    let repro_error = |m: &Dmp| {
        let r = m.rollout(&DmpConfig::new().horizon(1.0)).unwrap();
        r.points()
            .zip(loop_.points())
            .map(|(p, q)| norm(&[p[0] - q[0], p[1] - q[1]]))
            .fold(0.0, f64::max)
    };
    let tolerance = 2.0 * (repro_error(&spatial) + repro_error(&hoffmann));
    let theirs = hoffmann.rollout(&moved).unwrap();
    let gap = bounded
        .points()
        .zip(theirs.points())
        .map(|(p, q)| norm(&[p[0] - q[0], p[1] - q[1]]))
        .fold(0.0, f64::max);
    assert!(
        gap <= tolerance,
        "{gap} from Hoffmann's (tolerance {tolerance})"
    );
    assert!(
        reach(&bounded) < 1.3,
        "the bounded one reaches {}",
        reach(&bounded)
    );
}

/// The transformation system is linear in its forcing term, so the rollout
/// of blend λ is λ times the full similarity's plus (1 − λ) times
/// Hoffmann's, sample for sample (to the rounding of the integration).
#[test]
fn the_bounded_rollout_is_the_blend_of_the_two() {
    let n = 150;
    let times: Vec<f64> = (0..n).map(|i| f64::from(i) / f64::from(n - 1)).collect();
    // A hook whose end comes back to a fifth of its extent from its start.
    let pos: Vec<f64> = times
        .iter()
        .flat_map(|t| {
            [
                40.0 * (3.0 * t).sin(),
                60.0 * t * (1.0 - t) * 4.0 - 10.0 * t,
            ]
        })
        .collect();
    let hook = Stroke::new(2, times, pos).unwrap();
    let dmp = DmpParams::new(30)
        .scaling(Scaling::Spatial)
        .fit(&hook)
        .unwrap();
    let extent = dmp.extent.unwrap();
    let base = norm(&[dmp.goal[0] - dmp.start[0], dmp.goal[1] - dmp.start[1]]);
    let blend = spatial_blend(base, Some(extent));
    assert!(blend > 0.0 && blend < 1.0, "blend {blend}");
    let moved = DmpConfig::new().goal(vec![dmp.goal[0] + 15.0, dmp.goal[1] - 10.0]);
    let mixed = dmp.rollout(&moved).unwrap();
    let full = dmp.rollout(&moved.clone().spatial_blend(1.0)).unwrap();
    let hoffmann = dmp.rollout(&moved.clone().spatial_blend(0.0)).unwrap();
    for ((m, f), h) in mixed.points().zip(full.points()).zip(hoffmann.points()) {
        for k in 0..2 {
            let expected = blend * f[k] + (1.0 - blend) * h[k];
            assert!(
                (m[k] - expected).abs() < 1e-9 * extent,
                "{} vs {expected}",
                m[k]
            );
        }
    }
    assert!(dmp.rollout(&moved.spatial_blend(1.5)).is_err());
}

/// The farthest a rollout gets from its start (which a similarity about
/// the start scales by its factor, whatever it turns by).
fn reach(s: &Stroke) -> f64 {
    let start = s.point(0).to_vec();
    s.points()
        .map(|p| norm(&[p[0] - start[0], p[1] - start[1]]))
        .fold(0.0, f64::max)
}

/// Every stroke of every shipped character layout, learned with the
/// character library's DMP (spatial scaling) and rolled out with its goal
/// moved by a fifth of its extent in four directions. Bounds, derived:
/// - the factor the similarity applies, `λ · ‖g′ − x₀‖ / ‖g − x₀‖`, is at
///   most `1 + 0.2 / 0.3` (λ < 1 below a base of 30 % of the extent, and
///   λ = 0 at 10 %);
/// - the rollout is the blend of the full similarity's (the reproduction
///   turned and scaled about the start: its reach from the start times the
///   factor) and Hoffmann's, so its reach is at most the same blend of
///   theirs (the triangle inequality).
#[test]
fn every_shipped_stroke_stays_bounded_under_spatial_scaling() {
    let layouts = layouts_from_json(include_str!("../../../assets/layouts/layouts.json")).unwrap();
    let placement = Placement {
        origin: [-150.0, -150.0],
        scale: 300.0,
    };
    let params = LibraryParams::default().dmp;
    assert_eq!(params.scaling, Scaling::Spatial);
    let (mut strokes, mut blended) = (0, 0);
    for layout in &layouts {
        let demo = &synthetic_demos(layout, 1, 7, placement, &HandVariation::default()).unwrap()[0];
        for stroke in demo.strokes() {
            let stroke = stroke.resample_time(100).unwrap();
            let dmp = params.fit(&stroke).unwrap();
            let extent = dmp.extent.unwrap();
            let from = [dmp.goal[0] - dmp.start[0], dmp.goal[1] - dmp.start[1]];
            let blend = spatial_blend(norm(&from), Some(extent));
            let warned = dmp
                .warnings
                .iter()
                .any(|w| matches!(w, DmpWarning::ShortSpatialBase { .. }));
            assert_eq!(
                warned,
                blend < 1.0,
                "{}: warned {warned}, blend {blend}",
                layout.character
            );
            blended += usize::from(blend < 1.0);
            strokes += 1;
            let reproduction = dmp.rollout(&DmpConfig::new()).unwrap();
            for (dx, dy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
                let goal = vec![
                    dmp.goal[0] + 0.2 * extent * dx,
                    dmp.goal[1] + 0.2 * extent * dy,
                ];
                let to = [goal[0] - dmp.start[0], goal[1] - dmp.start[1]];
                let factor = blend * norm(&to) / norm(&from);
                assert!(
                    factor <= 1.0 + 0.2 / SPATIAL_FULL_SHARE + 1e-12,
                    "{}: factor {factor}",
                    layout.character
                );
                let config = DmpConfig::new().goal(goal);
                let rollout = dmp.rollout(&config).unwrap();
                let hoffmann = dmp.rollout(&config.clone().spatial_blend(0.0)).unwrap();
                let bound = factor * reach(&reproduction) + (1.0 - blend) * reach(&hoffmann);
                let ours = reach(&rollout);
                assert!(
                    ours <= bound * (1.0 + 1e-9),
                    "{}: reach {ours} > bound {bound}",
                    layout.character
                );
            }
        }
    }
    assert!(strokes > 100, "{strokes} strokes");
    eprintln!("{blended} of {strokes} shipped strokes blend towards Hoffmann's scaling");
}
