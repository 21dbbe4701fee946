//! Segmentation finds the strokes of a character on every kind of input:
//! pen-lifted strokes joined into one continuous recording (by speed and
//! curvature, and by Viterbi over the strokes' HMMs), and the arm's
//! executed pen-tip trajectory of a written character (by pen contact).
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use std::ops::Range;

use lfd_core::arm::{WritingRun, WritingRunSettings, CONTACT_HEIGHT};
use lfd_core::character::{
    layouts_from_json, synthetic_demos, HandVariation, LibraryParams, Placement,
};
use lfd_core::segment::{by_contact, by_hmm, by_speed, SpeedSegmentation};
use lfd_core::trajectory::{Demonstration, Stroke};

const BOX: Placement = Placement {
    origin: [-150.0, -150.0],
    scale: 300.0,
};

fn mu_demos(count: usize, seed: u64) -> Vec<Demonstration> {
    let layouts = layouts_from_json(include_str!("../../../assets/layouts/layouts.json")).unwrap();
    let mu = layouts.iter().find(|l| l.character == "木").unwrap();
    synthetic_demos(mu, count, seed, BOX, &HandVariation::default()).unwrap()
}

/// The strokes as one recording: the pen travels from each stroke's end to
/// the next one's start in 0.25 s (minimum jerk, at the demos' 60 Hz), as a
/// continuous kinesthetic recording would; with each stroke's sample range.
fn joined(demo: &Demonstration) -> (Stroke, Vec<Range<usize>>) {
    let mut times = Vec::new();
    let mut positions = Vec::new();
    let mut ranges = Vec::new();
    let mut t = 0.0;
    let dt = 1.0 / 60.0;
    let strokes = demo.strokes();
    for (k, s) in strokes.iter().enumerate() {
        let start = times.len();
        let t0 = s.start_time();
        for (i, p) in s.points().enumerate() {
            times.push(t + s.times()[i] - t0);
            positions.extend_from_slice(p);
        }
        ranges.push(start..times.len());
        t = times[times.len() - 1] + dt;
        if let Some(next) = strokes.get(k + 1) {
            let (a, b) = (s.point(s.len() - 1), next.point(0));
            let n = 15;
            for i in 1..n {
                let u = i as f64 / n as f64;
                let m = 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
                times.push(t);
                positions.extend_from_slice(&[a[0] + m * (b[0] - a[0]), a[1] + m * (b[1] - a[1])]);
                t += dt;
            }
        }
    }
    (Stroke::new(2, times, positions).unwrap(), ranges)
}

/// Boundaries within 4 samples: a stroke meets its travel at a speed
/// minimum, which the smoothing (9 samples) or the tangent (7 samples) can
/// move by half a window.
const SLACK: usize = 4;

fn assert_ranges_close(found: &[Range<usize>], truth: &[Range<usize>], what: &str) {
    assert_eq!(found.len(), truth.len(), "{what}: {found:?} vs {truth:?}");
    for (f, t) in found.iter().zip(truth) {
        assert!(
            f.start.abs_diff(t.start) <= SLACK && f.end.abs_diff(t.end) <= SLACK,
            "{what}: {found:?} vs {truth:?}"
        );
    }
}

#[test]
fn speed_and_curvature_find_the_strokes_of_a_continuous_recording() {
    for (i, demo) in mu_demos(5, 31).iter().enumerate() {
        let (recording, truth) = joined(demo);
        let segments = by_speed(&recording, &SpeedSegmentation::default()).unwrap();
        // Strokes and the travels between them alternate.
        assert_eq!(
            segments.len(),
            2 * truth.len() - 1,
            "demo {i}: {segments:?}"
        );
        let strokes: Vec<Range<usize>> = segments.iter().step_by(2).cloned().collect();
        assert_ranges_close(&strokes, &truth, &format!("speed, demo {i}"));
    }
}

#[test]
fn the_strokes_hmms_find_the_strokes_of_a_continuous_recording() {
    let layouts = layouts_from_json(include_str!("../../../assets/layouts/layouts.json")).unwrap();
    let mu = layouts.iter().find(|l| l.character == "木").unwrap();
    let library = LibraryParams::default()
        .teach(mu, &mu_demos(5, 2018), &[])
        .unwrap();
    let hmms: Vec<_> = library.primitives.iter().map(|p| &p.hmm).collect();
    // Recordings nobody taught on.
    for (i, demo) in mu_demos(5, 31).iter().enumerate() {
        let (recording, truth) = joined(demo);
        let found = by_hmm(&recording, &hmms).unwrap();
        assert_ranges_close(&found, &truth, &format!("HMM, demo {i}"));
    }
}

#[test]
fn pen_contact_finds_the_strokes_the_arm_wrote() {
    let demos = mu_demos(2, 31);
    let strokes = demos[0].strokes();
    let settings = WritingRunSettings {
        ilc_trials: 3,
        ..WritingRunSettings::default()
    };
    let run = WritingRun::compute_strokes(strokes, &demos[1].strokes()[..1], &settings).unwrap();
    let tips = &run.trial_tips[run.trial_tips.len() - 1];
    let heights: Vec<f64> = tips
        .iter()
        .flat_map(|p| [run.page.coordinates(p)[2]])
        .collect();
    let recording = Stroke::uniform(1, run.writing.commanded.dt, heights).unwrap();
    let found = by_contact(&recording, |h| h[0] <= CONTACT_HEIGHT, 3);
    // The plan's own pen-down runs are the truth.
    let planned = by_contact(
        &Stroke::uniform(
            1,
            run.writing.plan.dt,
            run.writing
                .plan
                .pen_down
                .iter()
                .map(|&d| f64::from(u8::from(d)))
                .collect(),
        )
        .unwrap(),
        |d| d[0] > 0.5,
        1,
    );
    assert_eq!(planned.len(), 4);
    assert_eq!(found.len(), 4, "{found:?} vs {planned:?}");
    for (f, p) in found.iter().zip(&planned) {
        // The executed pen lags its command (PD + ILC): it touches down and
        // lifts a little late, but covers most of each planned stroke.
        let overlap = f.end.min(p.end).saturating_sub(f.start.max(p.start));
        assert!(overlap as f64 >= 0.9 * p.len() as f64, "{f:?} vs {p:?}");
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let one = Stroke::new(2, vec![0.0, 1.0], vec![0.0, 0.0, 1.0, 1.0]).unwrap();
    assert!(by_speed(&one, &SpeedSegmentation::default()).is_err());
    let bad = SpeedSegmentation {
        stop_fraction: f64::NAN,
        ..SpeedSegmentation::default()
    };
    let (recording, _) = joined(&mu_demos(1, 3)[0]);
    assert!(by_speed(&recording, &bad).is_err());
    assert!(by_hmm(&recording, &[]).is_err());
    // A recording that never moves has no movement segments.
    let still = Stroke::uniform(2, 0.01, vec![1.0; 40]).unwrap();
    assert!(by_speed(&still, &SpeedSegmentation::default())
        .unwrap()
        .is_empty());
    assert!(by_contact(&still, |_| false, 1).is_empty());
}
