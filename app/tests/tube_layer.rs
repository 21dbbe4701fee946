//! The covariance tube drawn through the half-resolution layer
//! (`tube_layer`) against the same fills drawn by egui at full resolution,
//! on the sample's GMR view (headless wgpu).
#![allow(clippy::unwrap_used)]

use lfd_studio::render::{headless_studio, view_harness};
use lfd_studio::{Session, View};

const SIZE: [u32; 2] = [640, 480];

/// How the GMR view's tube is drawn.
#[derive(Clone, Copy)]
enum Tube {
    /// As an egui mesh at full resolution.
    Mesh,
    /// Through the layer at this many pixels per texel.
    Layer(f32),
    /// Not at all (the regression layer off).
    None,
}

/// The GMR view of the sample with its tube drawn as `tube` says.
fn render(tube: Tube) -> image::RgbaImage {
    let mut session = Session::sample();
    session.view.layers.regression = !matches!(tube, Tube::None);
    let mut harness = view_harness(
        headless_studio(session),
        View::Gmr,
        [SIZE[0] as f32, SIZE[1] as f32],
    );
    assert!(harness.state().ui.tube_layer, "lavapipe has the layer");
    harness.state_mut().ui.tube_layer = !matches!(tube, Tube::Mesh);
    if let Tube::Layer(pixels_per_texel) = tube {
        lfd_studio::tube_layer::set_downsample(&harness.ctx, pixels_per_texel);
    }
    harness.run_steps(4);
    harness.render().unwrap()
}

/// How far each pixel is from `other`'s: the sum of the RGB differences.
fn ink(image: &image::RgbaImage, other: &image::RgbaImage) -> Vec<f64> {
    image
        .pixels()
        .zip(other.pixels())
        .map(|(a, b)| (0..3).map(|c| f64::from(a[c].abs_diff(b[c]))).sum())
        .collect()
}

/// The ink-weighted mean pixel position and the total ink.
fn centroid(ink: &[f64]) -> ([f64; 2], f64) {
    let total: f64 = ink.iter().sum();
    let mut sum = [0.0; 2];
    for (i, w) in ink.iter().enumerate() {
        sum[0] += w * (i % SIZE[0] as usize) as f64;
        sum[1] += w * (i / SIZE[0] as usize) as f64;
    }
    ([sum[0] / total, sum[1] / total], total)
}

/// Every pixel where `changed` differs from `reference` lies within
/// `reach` pixels of one where `footprint` holds.
fn changes_near(
    changed: &image::RgbaImage,
    reference: &image::RgbaImage,
    footprint: &[bool],
    reach: i64,
) {
    let (w, h) = (SIZE[0] as i64, SIZE[1] as i64);
    let near = |x: i64, y: i64| {
        (-reach..=reach).any(|dy| {
            (-reach..=reach).any(|dx| {
                let (u, v) = (x + dx, y + dy);
                (0..w).contains(&u) && (0..h).contains(&v) && footprint[(v * w + u) as usize]
            })
        })
    };
    for (i, (a, b)) in changed.pixels().zip(reference.pixels()).enumerate() {
        let (x, y) = (i as i64 % w, i as i64 / w);
        assert!(
            a == b || near(x, y),
            "pixel ({x}, {y}) changed away from the tube: {a:?} against {b:?}"
        );
    }
}

#[test]
fn the_layer_composes_the_fills_as_egui_does() {
    // At a pixel per texel the layer samples the fills where egui does, so
    // this compares only the composition.
    let bare = render(Tube::None);
    let layer = render(Tube::Layer(1.0));
    let mesh = render(Tube::Mesh);
    let footprint: Vec<bool> = ink(&mesh, &bare).iter().map(|d| *d > 0.0).collect();
    assert!(
        footprint.iter().filter(|f| **f).count() > 10_000,
        "the sample's tube covers a good part of the canvas"
    );
    // The same pixels change: the layer rasterises at egui's sample points.
    let changed: Vec<bool> = ink(&layer, &bare).iter().map(|d| *d > 0.0).collect();
    assert!(
        changed == footprint,
        "the layer covers other pixels than egui's fills"
    );
    // egui rounds each faint fill's premultiplied colour to a byte (a fill
    // of opacity 7/255 adds ~1.6–5.5 levels per channel, rounded), the
    // layer keeps the exact `C (1 − T)`: measured 1.7 % more ink here (and
    // its centroid 1.3 px away: the rounding depends on the opacity, which
    // varies along the tube).
    // Getting the composition wrong (T for 1 − T, a colour not
    // premultiplied by the coverage) would change it by more than half.
    let ratio = centroid(&ink(&layer, &bare)).1 / centroid(&ink(&mesh, &bare)).1;
    assert!(
        (0.95..1.05).contains(&ratio),
        "the layer's ink is {ratio} of egui's"
    );
}

#[test]
fn half_resolution_keeps_the_tube_in_place() {
    let bare = render(Tube::None);
    let full = render(Tube::Layer(1.0));
    let half = render(Tube::Layer(2.0));
    let footprint: Vec<bool> = ink(&full, &bare).iter().map(|d| *d > 0.0).collect();
    // A texel covers 2 × 2 pixels and the bilinear filter reaches one texel
    // further: a pixel changes at most 3 pixels from a fill.
    changes_near(&half, &full, &footprint, 3);
    // Bilinear reconstruction of texel-centre samples is unbiased, so the
    // tube's ink stays centred; a texel-centre slip (half a texel = a pixel)
    // would move it by about a pixel (measured: 0.03 px).
    let (at_half, ink_half) = centroid(&ink(&half, &bare));
    let (at_full, ink_full) = centroid(&ink(&full, &bare));
    for axis in 0..2 {
        assert!(
            (at_half[axis] - at_full[axis]).abs() < 0.25,
            "the tube moved: {at_half:?} against {at_full:?}"
        );
    }
    // A quarter of the samples estimate the same fills' areas (measured
    // 0.998).
    let ratio = ink_half / ink_full;
    assert!(
        (0.98..1.02).contains(&ratio),
        "half resolution has {ratio} of the ink"
    );
}
