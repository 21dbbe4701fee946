//! The canvas's wgpu layers against egui's shapes, and against the
//! compositions they stand for, on headless wgpu: the covariance tube
//! through the half-resolution layer (`tube_layer`) on the sample's GMR
//! view, the GMM's outlined ellipses a quad each (`ellipse_layer`) on its
//! GMM view.
#![allow(clippy::unwrap_used)]

use lfd_studio::ellipse_layer::{Ellipse, OutlinedEllipse};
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

/// What `draw` paints over `BACKGROUND` alone, with the wgpu layers the
/// canvas uses installed (headless wgpu).
fn render_alone(mut draw: impl FnMut(&egui::Painter) + 'static) -> image::RgbaImage {
    let render_state = egui_kittest::wgpu::create_render_state(
        egui_kittest::wgpu::default_wgpu_setup(),
        eframe::egui_wgpu::RendererOptions::PREDICTABLE,
    );
    assert!(lfd_studio::tube_layer::install(&render_state));
    assert!(lfd_studio::ellipse_layer::install(&render_state));
    let mut harness = egui_kittest::Harness::builder()
        .with_size(egui::Vec2::new(SIZE[0] as f32, SIZE[1] as f32))
        .renderer(egui_kittest::wgpu::WgpuTestRenderer::from_render_state(
            render_state,
        ))
        .build_ui(move |ui| {
            let painter = ui.ctx().layer_painter(egui::LayerId::background());
            painter.rect_filled(ui.ctx().content_rect(), 0.0, BACKGROUND);
            draw(&painter);
        });
    harness.run_steps(2);
    harness.render().unwrap()
}

/// The tube layer drawing `fills` alone, a texel per pixel.
fn render_fills(fills: Vec<EllipseFill>, color: egui::Color32) -> image::RgbaImage {
    render_alone(move |painter| {
        lfd_studio::tube_layer::set_available(painter.ctx(), true);
        lfd_studio::tube_layer::set_downsample(painter.ctx(), 1.0);
        assert!(lfd_studio::tube_layer::paint(painter, &fills, color));
    })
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
                ellipse: Ellipse {
                    center,
                    axes: [a * along, b * (across + shear * along)],
                },
                alpha: 40 + (110.0 * uniform(&mut state)) as u8,
            }
        })
        .collect();
    fills.push(EllipseFill {
        ellipse: Ellipse {
            center: egui::pos2(320.0, 240.0),
            axes: [egui::vec2(50.0, 20.0), egui::Vec2::ZERO],
        },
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
            let [a, b] = fill.ellipse.axes;
            let det = f64::from(a.x) * f64::from(b.y) - f64::from(a.y) * f64::from(b.x);
            if det == 0.0 {
                continue;
            }
            let d = p - fill.ellipse.center;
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

/// The sample's GMM view with its ellipses through the layer or as egui's
/// shapes; or without them.
fn render_gmm(layer: Option<bool>) -> image::RgbaImage {
    let mut session = Session::sample();
    session.view.layers.ellipses = layer.is_some();
    session.view.layers.raw = false;
    let mut harness = view_harness(
        headless_studio(session),
        View::Gmm,
        [SIZE[0] as f32, SIZE[1] as f32],
    );
    assert!(harness.state().ui.ellipse_layer, "lavapipe has the layer");
    harness.state_mut().ui.ellipse_layer = layer.unwrap_or(false);
    harness.run_steps(4);
    harness.render().unwrap()
}

#[test]
fn the_ellipse_layer_draws_egui_s_ellipses() {
    let bare = render_gmm(None);
    let shapes = render_gmm(Some(false));
    let layer = render_gmm(Some(true));
    let footprint = |image| -> Vec<bool> { ink(image, &bare).iter().map(|d| *d > 0.0).collect() };
    let (egui_pixels, layer_pixels) = (footprint(&shapes), footprint(&layer));
    assert!(
        egui_pixels.iter().filter(|p| **p).count() > 10_000,
        "the sample's ellipses cover a good part of the canvas"
    );
    // egui's polygons are within a quarter pixel inside the ellipses, and
    // both anti-alias across about a pixel: the same pixels within one.
    changes_near(&layer, &bare, &egui_pixels, 1);
    changes_near(&shapes, &bare, &layer_pixels, 1);
    // Both draw the same premultiplied colour bytes over the same areas, and
    // outlines of the same width across (a pixel-wide filter of a 1-pt
    // line); they differ by where the rim falls (≤ ¼ px) and its profile.
    // Measured: 0.4 % more ink, centroids 0.14 px apart. A fill opacity
    // not premultiplied (×10 at 25/255) or a missing outline moves the ink
    // by a third or more; a quad half a pixel off moves the centroid 0.5 px.
    let (at_layer, ink_layer) = centroid(&ink(&layer, &bare));
    let (at_egui, ink_egui) = centroid(&ink(&shapes, &bare));
    let ratio = ink_layer / ink_egui;
    println!("ink layer / egui {ratio:.4}, centroid {at_layer:?} against {at_egui:?}");
    assert!(
        (0.98..1.02).contains(&ratio),
        "the layer has {ratio} of egui's ink"
    );
    let shift = (at_layer[0] - at_egui[0]).hypot(at_layer[1] - at_egui[1]);
    assert!(shift < 0.25, "the ellipses moved {shift} px");
}

/// `ellipses` drawn alone through the ellipse layer.
fn render_ellipses(ellipses: Vec<OutlinedEllipse>) -> image::RgbaImage {
    render_alone(move |painter| {
        lfd_studio::ellipse_layer::set_available(painter.ctx(), true);
        assert!(lfd_studio::ellipse_layer::paint(painter, &ellipses));
    })
}

#[test]
fn the_ellipse_layer_fills_inside_outlines_the_rim_and_leaves_the_rest() {
    // Separate ellipses, one over another where they overlap, at every
    // orientation; minor semi-axes ≥ 8 px, so a pixel 1.5 px from the rim
    // is clear of the outline's pixel-wide filter however the rim's
    // distance is estimated to first order.
    let mut state = 11;
    let ellipses: Vec<OutlinedEllipse> = (0..24)
        .map(|_| {
            let center = egui::pos2(
                80.0 + 480.0 * uniform(&mut state),
                80.0 + 320.0 * uniform(&mut state),
            );
            let angle = std::f32::consts::TAU * uniform(&mut state);
            let a = 8.0 + 60.0 * uniform(&mut state);
            let b = 8.0 + (a - 8.0) * uniform(&mut state);
            let along = egui::vec2(angle.cos(), angle.sin());
            OutlinedEllipse {
                ellipse: Ellipse {
                    center,
                    axes: [a * along, b * egui::vec2(-along.y, along.x)],
                },
                fill: egui::Color32::from_rgba_unmultiplied(
                    230,
                    120,
                    20,
                    20 + (100.0 * uniform(&mut state)) as u8,
                ),
                outline: egui::Stroke::new(1.0, egui::Color32::from_rgb(230, 120, 20)),
            }
        })
        .collect();
    let image = render_ellipses(ellipses.clone());
    let (mut inside, mut outside) = (0, 0);
    for (i, pixel) in image.pixels().enumerate() {
        let p = egui::pos2(
            (i % SIZE[0] as usize) as f32 + 0.5,
            (i / SIZE[0] as usize) as f32 + 0.5,
        );
        // Composed in order over the background, or skipped near a rim.
        let mut expected = [BACKGROUND.r(), BACKGROUND.g(), BACKGROUND.b()].map(f64::from);
        let mut near_a_rim = false;
        let mut depth = 0;
        for e in &ellipses {
            let [a, b] = e.ellipse.axes;
            let d = p - e.ellipse.center;
            let (u, v) = (d.dot(a) / a.length_sq(), d.dot(b) / b.length_sq());
            let r = u.hypot(v);
            // The distance to the rim to first order, in pixels.
            let gradient = (u / a.length()).hypot(v / b.length()) / r.max(1e-9);
            let dist = (r - 1.0) / gradient;
            if dist.abs() < 1.5 {
                near_a_rim = true;
            } else if dist < 0.0 {
                depth += 1;
                let fill = e.fill.to_array().map(f64::from);
                for c in 0..3 {
                    expected[c] = fill[c] + expected[c] * (1.0 - fill[3] / 255.0);
                }
            }
        }
        if near_a_rim {
            continue;
        }
        if depth > 0 {
            inside += 1;
        } else {
            outside += 1;
        }
        for c in 0..3 {
            // Each fill composed rounds the canvas to a byte, as the colour
            // bytes were: half a level each.
            assert!(
                (f64::from(pixel[c]) - expected[c]).abs() <= 0.5 * (depth + 1) as f64,
                "({p:?}) channel {c}: {} against {:.2}",
                pixel[c],
                expected[c]
            );
        }
    }
    println!("{inside} pixels inside, {outside} outside");
    assert!(inside > 20_000 && outside > 100_000, "both are tested");
}

#[test]
fn the_ellipse_layer_s_outline_is_as_wide_as_its_stroke() {
    // Outlines alone, apart from each other: the ink across a rim of a
    // box-filtered line is its width, so an ellipse's outline holds its
    // perimeter × the width in pixels of ink.
    let color = egui::Color32::from_rgb(230, 120, 20);
    let shapes: Vec<(f32, f32, f32, f32)> = vec![
        // Semi-axes, the angle of the first, the width.
        (10.0, 10.0, 0.0, 1.0),
        (40.0, 40.0, 0.0, 1.0),
        (50.0, 12.0, 0.4, 1.0),
        (30.0, 15.0, 2.0, 2.0),
        (45.0, 25.0, -0.9, 1.5),
        (20.0, 8.0, 1.2, 1.0),
    ];
    let ellipses: Vec<OutlinedEllipse> = shapes
        .iter()
        .enumerate()
        .map(|(k, &(a, b, angle, width))| {
            let along = egui::vec2(angle.cos(), angle.sin());
            OutlinedEllipse {
                ellipse: Ellipse {
                    center: egui::pos2(
                        110.0 + 210.0 * (k % 3) as f32,
                        120.0 + 240.0 * (k / 3) as f32,
                    ),
                    axes: [a * along, b * egui::vec2(-along.y, along.x)],
                },
                fill: egui::Color32::TRANSPARENT,
                outline: egui::Stroke::new(width, color),
            }
        })
        .collect();
    let image = render_ellipses(ellipses.clone());
    for (e, &(a, b, _, width)) in ellipses.iter().zip(&shapes) {
        // The blue channel moves most (247 → 20): coverage from it.
        let area = e.ellipse.bounds().expand(4.0);
        let mut ink = 0.0;
        for y in area.min.y as u32..area.max.y as u32 {
            for x in area.min.x as u32..area.max.x as u32 {
                let blue = f64::from(image.get_pixel(x, y)[2]);
                ink += (f64::from(BACKGROUND.b()) - blue) / f64::from(BACKGROUND.b() - color.b());
            }
        }
        // Ramanujan's perimeter (relative error ~1e-5 at these shapes).
        let (a, b) = (f64::from(a), f64::from(b));
        let h = ((a - b) / (a + b)).powi(2);
        let perimeter =
            std::f64::consts::PI * (a + b) * (1.0 + 3.0 * h / (10.0 + (4.0 - 3.0 * h).sqrt()));
        let ratio = ink / (perimeter * f64::from(width));
        println!("{a}×{b} width {width}: ink / (perimeter × width) = {ratio:.4}");
        // The first-order distance errs more as the rim curves tighter:
        // measured ±1.1 % at most here (20 × 8: curvature radius 3.2 px).
        // A wrong width fails by far: fwidth's |∂x| + |∂y| for the gradient
        // thins lines by up to 29 %, a tent filter of the wrong height by
        // half.
        assert!(
            (0.97..1.03).contains(&ratio),
            "a {a} × {b} outline {width} px wide has {ratio} of its ink"
        );
    }
}
