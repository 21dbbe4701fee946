//! Every number that enters the studio from outside — a session file, a CSV,
//! the UI — has its range here, once. The sliders use these ranges (or a
//! part of them), a loaded session is held to them before it replaces
//! anything, and so every loop whose length comes from user data is bounded.
//! Out of range → an error naming the field path and the range.

use std::ops::RangeInclusive;

use crate::error::AppError;

/// GMM components (the slider: 1…15).
pub const K: RangeInclusive<usize> = 1..=50;
/// Sakoe–Chiba band radius (the slider: 0…100).
pub const BAND: RangeInclusive<usize> = 0..=10_000;
/// Samples per demo after resampling (the slider: 10…400). The DTW heatmap
/// is one texel per sample pair: 2000 stays under GPUs' 8192 limit.
pub const RESAMPLE: RangeInclusive<usize> = 2..=2000;
/// Covariance regularisation (the slider: 1e-6…100).
pub const REGULARIZATION: RangeInclusive<f64> = 0.0..=1e6;
/// Movement duration relative to the demos (the slider: 0.25…4).
pub const DURATION_SCALE: RangeInclusive<f64> = 0.05..=20.0;
/// DMP and ProMP basis functions (the sliders: 5…80, 5…60).
pub const BASIS: RangeInclusive<usize> = 2..=200;
/// ProMP samples drawn (the slider: 0…20) and via-points.
pub const PROMP_SAMPLES: RangeInclusive<usize> = 0..=100;
pub const VIA_POINTS: usize = 100;
/// Via-point σ relative to the demos' extent (the slider: 1e-3…0.5).
pub const VIA_SPREAD: RangeInclusive<f64> = 1e-6..=1.0;
/// ILC trials (the slider: 1…30); learning rate; PD bandwidth (rad/s);
/// writing slowdown.
pub const ILC_TRIALS: RangeInclusive<usize> = 1..=30;
pub const LEARNING_RATE: RangeInclusive<f64> = 1e-3..=2.0;
pub const BANDWIDTH: RangeInclusive<f64> = 0.5..=200.0;
pub const SLOWDOWN: RangeInclusive<f64> = 0.1..=20.0;
/// Arm playback speed; orbit camera distance (metres).
pub const ARM_SPEED: RangeInclusive<f64> = 0.01..=100.0;
pub const ARM_DISTANCE: RangeInclusive<f64> = 0.05..=100.0;
/// Character mode: strokes named, characters written at once, writing
/// speed and size.
pub const CHARACTER_STROKES: usize = 50;
pub const WRITTEN: usize = 20;
pub const CHARACTER_SPEED: RangeInclusive<f64> = 0.1..=10.0;
pub const CHARACTER_SIZE: RangeInclusive<f64> = 0.2..=5.0;
/// Canvas zoom (screen points per world unit) a session may hold; what
/// the UI sets is within [`UI_ZOOM`], inside it even after rounding to f32.
pub const ZOOM: RangeInclusive<f64> = 1e-6..=1e6;
pub const UI_ZOOM: RangeInclusive<f64> = 1e-4..=1e4;

/// A zoom the UI computed, as the camera stores it: within [`UI_ZOOM`]
/// (1 when not a number).
pub fn clamp_zoom(zoom: f64) -> f32 {
    if zoom.is_finite() {
        zoom.clamp(*UI_ZOOM.start(), *UI_ZOOM.end()) as f32
    } else {
        1.0
    }
}

/// A camera centre the UI computed: within ±[`COORDINATE`] (0 when not a
/// number).
pub fn clamp_coordinate(v: f32) -> f32 {
    if v.is_finite() {
        let far = COORDINATE as f32;
        v.clamp(-far, far)
    } else {
        0.0
    }
}

/// Policies: the road (core's bounds: at most 1 000 m long, 100 m wide,
/// 10 000 drawn points) makes a lap at most 4 000 steps, so a drive, a
/// roll-out, a DAgger iteration and a CBA lap are; the pairs (the
/// teacher's and the labelled together) are at most 10 000 — 15 laps of
/// the sample track — because every step of a lap asks the learner, and
/// LWR weighs every pair (4 000 steps × 10 000 pairs ≈ 0.3 s natively,
/// measured by `lfd-studio bench-policy`); one fit is bounded by core's
/// work estimate (`lfd_core::policy::learn::MAX_FIT_WORK`, ~0.5 s).
pub const ROAD_LENGTH: f64 = lfd_core::policy::road::MAX_ROAD_LENGTH;
pub const POLICY_PAIRS: usize = 10_000;
/// The most bytes a session from a shared link may inflate to.
pub const SESSION_BYTES: usize = 64 * 1024 * 1024;
/// The largest coordinate magnitude (world units, camera centres, handles):
/// far inside f64's range, so squares and sums in the models stay finite.
pub const COORDINATE: f64 = 1e9;
/// Demonstrations in a session, samples in all of them, a demo's duration
/// (seconds: the arm writes it up to 20× slower at 100 Hz).
pub const DEMOS: usize = 10_000;
pub const SAMPLES: usize = 2_000_000;
pub const DEMO_SECONDS: f64 = 600.0;
/// Rows the GMM is fitted on (demos × resample): 1 000 demos at the
/// slider's 400 samples; beyond it one EM iteration takes longer than a
/// frame.
pub const FIT_ROWS: usize = 400_000;
/// EM work of one fit: rows × components (BIC: rows × Σ K). 10⁶ is ~0.2 s
/// natively (measured: 400 000 rows × K = 15 took 1.34 s); beyond it the
/// fit refuses and says what to lower.
pub const FIT_WORK: usize = 1_000_000;

fn out_of<T: std::fmt::Display>(path: &str, value: T, range: &str) -> AppError {
    AppError::Session(format!("{path} is {value}, outside {range}"))
}

/// A number as a person reads it: 1e150, not 150 digits.
fn readable(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// `value` within `range` (else an error naming `path`).
pub fn check_usize(
    path: &str,
    value: usize,
    range: &RangeInclusive<usize>,
) -> Result<(), AppError> {
    if range.contains(&value) {
        Ok(())
    } else {
        Err(out_of(
            path,
            value,
            &format!("{}…{}", range.start(), range.end()),
        ))
    }
}

/// `value` finite and within `range`.
pub fn check_f64(path: &str, value: f64, range: &RangeInclusive<f64>) -> Result<(), AppError> {
    if value.is_finite() && range.contains(&value) {
        Ok(())
    } else {
        Err(out_of(
            path,
            readable(value),
            &format!("{}…{}", readable(*range.start()), readable(*range.end())),
        ))
    }
}

/// Every coordinate finite and within ±[`COORDINATE`].
pub fn check_point(path: &str, point: &[f64]) -> Result<(), AppError> {
    check_point_at(|| path.to_owned(), point)
}

/// [`check_point`] with the path made only when the point is out of range
/// (a session's million samples would otherwise format a million paths).
pub fn check_point_at(path: impl FnOnce() -> String, point: &[f64]) -> Result<(), AppError> {
    match point
        .iter()
        .position(|v| !(v.is_finite() && v.abs() <= COORDINATE))
    {
        None => Ok(()),
        Some(k) => Err(out_of(
            &format!("{}[{k}]", path()),
            readable(point[k]),
            &format!("±{COORDINATE:e}"),
        )),
    }
}
