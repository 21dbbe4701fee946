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

pub const TUBE: Color32 = Color32::from_rgb(60, 100, 220);
pub const START: Color32 = Color32::from_rgb(30, 150, 60);
pub const GOAL: Color32 = Color32::from_rgb(200, 40, 40);
/// Radius of the draggable handles, screen points.
pub const HANDLE_RADIUS: f32 = 7.0;
