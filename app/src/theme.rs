//! The studio's colours and sizes, shared by the painting, the models and
//! the views.

use egui::Color32;

/// Distinct colours for demonstrations.
pub const PALETTE: [Color32; 8] = [
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(214, 39, 40),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(148, 103, 189),
    Color32::from_rgb(255, 127, 14),
    Color32::from_rgb(140, 86, 75),
    Color32::from_rgb(227, 119, 194),
    Color32::from_rgb(23, 190, 207),
];
pub const ELLIPSE: Color32 = Color32::from_rgb(230, 120, 20);
pub const MEAN: Color32 = Color32::from_rgb(20, 20, 120);
pub const BACKGROUND: Color32 = Color32::from_rgb(252, 251, 247);

/// The colour of demo `i`.
pub fn demo_color(i: usize) -> Color32 {
    PALETTE[i % PALETTE.len()]
}

/// Hints and first-start lines: readable, quieter than the content.
pub const MUTED_TEXT: Color32 = Color32::from_rgb(70, 80, 95);
pub const TUBE: Color32 = Color32::from_rgb(60, 100, 220);
pub const START: Color32 = Color32::from_rgb(30, 150, 60);
pub const GOAL: Color32 = Color32::from_rgb(200, 40, 40);
/// Radius of the draggable handles, screen points.
pub const HANDLE_RADIUS: f32 = 7.0;

/// egui's light visuals with square widgets. A rounded corner of radius r
/// is drawn with 3 (r ≤ 2), 5 (r ≤ 5) or 9 (r < 18) points, a square one
/// with one, and every point of a widget's frame is three to six triangles
/// (fill, stroke, feathering): at egui's radius 6 the toolbar and side
/// panel were 4,900 triangles a frame, square 1,400, and a software GPU
/// (`SwiftShader`: WebGL without a GPU) pays about a microsecond for each
/// (`web/frame-cost.mjs`: 3.5–4.3 ms less of its time per frame).
pub fn visuals() -> egui::Visuals {
    let mut visuals = egui::Visuals::light();
    let widgets = &mut visuals.widgets;
    for style in [
        &mut widgets.noninteractive,
        &mut widgets.inactive,
        &mut widgets.hovered,
        &mut widgets.active,
        &mut widgets.open,
    ] {
        style.corner_radius = egui::CornerRadius::ZERO;
    }
    visuals
}
