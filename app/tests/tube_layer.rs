//! The covariance tube drawn through the half-resolution layer
//! (`tube_layer`) against the same fills drawn by egui at full resolution,
//! on the sample's GMR view (headless wgpu).
#![allow(clippy::unwrap_used)]

use lfd_studio::render::{headless_studio, view_harness};
use lfd_studio::{Session, View};

const SIZE: [u32; 2] = [640, 480];

/// The GMR view of the sample: the tube through the layer or as a mesh, or
/// without the regression layer at all.
fn render(through_layer: bool, with_tube: bool) -> image::RgbaImage {
    let mut session = Session::sample();
    session.view.layers.regression = with_tube;
    let mut harness = view_harness(
        headless_studio(session),
        View::Gmr,
        [SIZE[0] as f32, SIZE[1] as f32],
    );
    // Without the layer the studio draws the tube as an egui mesh.
    assert!(harness.state().ui.tube_layer, "lavapipe blends half floats");
    harness.state_mut().ui.tube_layer = through_layer;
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

#[test]
fn the_layer_draws_the_tube_where_the_mesh_does() {
    let layer = render(true, true);
    let mesh = render(false, true);
    let bare = render(true, false);
    assert_eq!(
        bare,
        render(false, false),
        "without a tube the layer changes nothing"
    );
    let (w, h) = (SIZE[0] as i64, SIZE[1] as i64);
    // The tube's footprint: where the full-resolution fills change the picture.
    let footprint: Vec<bool> = ink(&mesh, &bare).iter().map(|d| *d > 0.0).collect();
    assert!(
        footprint.iter().filter(|f| **f).count() > 10_000,
        "the sample's tube covers a good part of the canvas"
    );
    // A texel covers 2 × 2 pixels and the bilinear filter reaches one texel
    // further: the layer can change a pixel at most 3 pixels from a fill.
    let near_footprint = |x: i64, y: i64| {
        (-3..=3).any(|dy| {
            (-3..=3).any(|dx| {
                let (u, v) = (x + dx, y + dy);
                (0..w).contains(&u) && (0..h).contains(&v) && footprint[(v * w + u) as usize]
            })
        })
    };
    for (i, (a, b)) in layer.pixels().zip(mesh.pixels()).enumerate() {
        let (x, y) = (i as i64 % w, i as i64 / w);
        assert!(
            a == b || near_footprint(x, y),
            "pixel ({x}, {y}) changed away from the tube: {a:?} against {b:?}"
        );
    }
    // Where it is drawn: bilinear reconstruction of texel-centre samples is
    // unbiased, so the tube's ink stays centred; a texel-centre slip (half a
    // texel = a pixel) would move it by about a pixel, accumulating the
    // fills in 8 bits by 0.4 px (measured: 0.37 and 0.27).
    let (at_layer, ink_layer) = centroid(&ink(&layer, &bare));
    let (at_mesh, ink_mesh) = centroid(&ink(&mesh, &bare));
    for axis in 0..2 {
        assert!(
            (at_layer[axis] - at_mesh[axis]).abs() < 0.25,
            "the tube moved: {at_layer:?} against {at_mesh:?}"
        );
    }
    // How much is drawn: a quarter of the samples estimate the same fills'
    // area; blending them twice or unpremultiplied would scale the ink by
    // a fill's opacity (≤ 0.2) or its inverse.
    let ratio = ink_layer / ink_mesh;
    assert!(
        (0.95..1.05).contains(&ratio),
        "the layer's ink is {ratio} of the mesh's"
    );
}
