//! The covariance tube drawn through the half-resolution layer
//! (`tube_layer`) against the same fills drawn by egui at full resolution,
//! on the sample's GMR view (headless wgpu).
#![allow(clippy::unwrap_used)]

use lfd_studio::paint::{BACKGROUND, TUBE};
use lfd_studio::render::{headless_studio, view_harness};
use lfd_studio::tube_layer::EllipseFill;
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
fn the_layer_covers_the_polygon_fills_and_their_rims() {
    // At a pixel per texel both sample at pixel centres: the layer's exact
    // ellipses against egui's inscribed polygons (the fallback).
    let bare = render(Tube::None);
    let layer = render(Tube::Layer(1.0));
    let mesh = render(Tube::Mesh);
    let footprint: Vec<bool> = ink(&mesh, &bare).iter().map(|d| *d > 0.0).collect();
    assert!(
        footprint.iter().filter(|f| **f).count() > 10_000,
        "the sample's tube covers a good part of the canvas"
    );
    // An inscribed polygon lies inside its ellipse, so every pixel egui
    // fills the layer fills too; the rims are within a quarter pixel of
    // the ellipse, so the layer's other pixels are within one of egui's.
    let changed: Vec<bool> = ink(&layer, &bare).iter().map(|d| *d > 0.0).collect();
    let missed = footprint
        .iter()
        .zip(&changed)
        .filter(|(f, c)| **f && !**c)
        .count();
    assert_eq!(missed, 0, "pixels egui's fills cover and the layer's miss");
    changes_near(&layer, &bare, &footprint, 1);
    // The ink: egui rounds each faint fill's premultiplied colour to a byte
    // (a fill of opacity 7/255 adds ~1.6–5.5 levels per channel, rounded;
    // measured 1.7 % before the layer drew exact ellipses), the layer keeps
    // the exact `C (1 − T)`: ±5 %. An inscribed polygon has at least 8
    // sides, so its ellipse is at most π / (2√2) = 1.111 times its area.
    // Getting the composition wrong (T for 1 − T, a colour not
    // premultiplied by the coverage) would change it by more than half.
    let ratio = centroid(&ink(&layer, &bare)).1 / centroid(&ink(&mesh, &bare)).1;
    println!("the layer's ink / egui's: {ratio:.4}");
    assert!(
        (0.95..1.111 * 1.05).contains(&ratio),
        "the layer's ink is {ratio} of egui's"
    );
}

/// The layer drawing `fills` alone over `BACKGROUND`, a texel per pixel.
fn render_fills(fills: Vec<EllipseFill>, color: egui::Color32) -> image::RgbaImage {
    let render_state = egui_kittest::wgpu::create_render_state(
        egui_kittest::wgpu::default_wgpu_setup(),
        eframe::egui_wgpu::RendererOptions::PREDICTABLE,
    );
    assert!(lfd_studio::tube_layer::install(&render_state));
    let mut harness = egui_kittest::Harness::builder()
        .with_size(egui::Vec2::new(SIZE[0] as f32, SIZE[1] as f32))
        .renderer(egui_kittest::wgpu::WgpuTestRenderer::from_render_state(
            render_state,
        ))
        .build_ui(move |ui| {
            let ctx = ui.ctx().clone();
            let ctx = &ctx;
            lfd_studio::tube_layer::set_available(ctx, true);
            lfd_studio::tube_layer::set_downsample(ctx, 1.0);
            let painter = ctx.layer_painter(egui::LayerId::background());
            painter.rect_filled(ctx.content_rect(), 0.0, BACKGROUND);
            assert!(lfd_studio::tube_layer::paint(&painter, &fills, color));
        });
    harness.run_steps(2);
    harness.render().unwrap()
}

/// A pseudo-random number in [0, 1) (a fixed LCG: the same fills each run).
fn uniform(state: &mut u64) -> f32 {
    *state = state
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    (*state >> 40) as f32 / (1u64 << 24) as f32
}

#[test]
fn the_layer_is_the_exact_composition_of_its_ellipses() {
    // Overlapping ellipses of every orientation, conjugate (non-orthogonal)
    // axes, one degenerate; opacities strong enough that a fill missed or
    // counted twice moves a pixel by ≥ 30 levels.
    let mut state = 7;
    let mut fills: Vec<EllipseFill> = (0..60)
        .map(|_| {
            let center = egui::pos2(
                60.0 + 520.0 * uniform(&mut state),
                60.0 + 360.0 * uniform(&mut state),
            );
            let angle = std::f32::consts::TAU * uniform(&mut state);
            let a = 2.0 + 60.0 * uniform(&mut state);
            let b = a * (0.05 + 0.95 * uniform(&mut state));
            let shear = 0.6 * (uniform(&mut state) - 0.5);
            let along = egui::vec2(angle.cos(), angle.sin());
            let across = egui::vec2(-along.y, along.x);
            EllipseFill {
                center,
                axes: [a * along, b * (across + shear * along)],
                alpha: 40 + (110.0 * uniform(&mut state)) as u8,
            }
        })
        .collect();
    fills.push(EllipseFill {
        center: egui::pos2(320.0, 240.0),
        axes: [egui::vec2(50.0, 20.0), egui::Vec2::ZERO],
        alpha: 200,
    });
    let color = TUBE;
    let image = render_fills(fills.clone(), color);
    let background = [BACKGROUND.r(), BACKGROUND.g(), BACKGROUND.b()];
    let ink = [color.r(), color.g(), color.b()];
    let (mut covered, mut worst) = (0, 0.0_f64);
    for (i, pixel) in image.pixels().enumerate() {
        // The pixel's centre in each fill's coordinates: inside at |uv| ≤ 1.
        let p = egui::pos2(
            (i % SIZE[0] as usize) as f32 + 0.5,
            (i / SIZE[0] as usize) as f32 + 0.5,
        );
        let (mut transmittance, mut depth, mut on_a_rim) = (1.0_f64, 0, false);
        for fill in &fills {
            let [a, b] = fill.axes;
            let det = f64::from(a.x) * f64::from(b.y) - f64::from(a.y) * f64::from(b.x);
            if det == 0.0 {
                continue;
            }
            let d = p - fill.center;
            let u = (f64::from(d.x) * f64::from(b.y) - f64::from(d.y) * f64::from(b.x)) / det;
            let v = (f64::from(a.x) * f64::from(d.y) - f64::from(a.y) * f64::from(d.x)) / det;
            let r2 = u * u + v * v;
            // f32 interpolation decides centres this close either way.
            on_a_rim |= (r2 - 1.0).abs() < 1e-4;
            if r2 <= 1.0 {
                transmittance *= 1.0 - f64::from(fill.alpha) / 255.0;
                depth += 1;
            }
        }
        if on_a_rim {
            continue;
        }
        if depth == 0 {
            assert_eq!(
                [pixel[0], pixel[1], pixel[2]],
                background,
                "({p:?}) is outside every fill"
            );
            continue;
        }
        covered += 1;
        for c in 0..3 {
            let expected = f64::from(ink[c]) * (1.0 - transmittance)
                + f64::from(background[c]) * transmittance;
            // Each blend into the byte texture rounds T (≤ one level of
            // 255, so ≤ depth levels of T), which scales by |C − B| in the
            // colour; the canvas's byte rounds once more.
            let bound =
                1.0 + depth as f64 * (f64::from(ink[c]) - f64::from(background[c])).abs() / 255.0;
            let error = (f64::from(pixel[c]) - expected).abs();
            worst = worst.max(error / bound);
            assert!(
                error <= bound,
                "({p:?}), {depth} fills deep, channel {c}: {} against {expected:.2} (bound {bound:.2})",
                pixel[c]
            );
        }
    }
    println!("{covered} covered pixels; worst error {worst:.3} of its bound");
    assert!(covered > 50_000, "the fills cover much of the image");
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
