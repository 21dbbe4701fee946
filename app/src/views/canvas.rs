//! The drawing plane (views Demos, GMM, GMR and Model): drawing strokes with
//! the pen, panning and zooming, the live preview fit, and in the Model view
//! the selected model's handles — dragged, clicked and removed through its
//! panel in the model registry.

use egui::{Color32, Event, PointerButton, Sense, Vec2};
use lfd_core::trajectory::Stroke;

use super::{EmptyState, View, ViewPanel};
use crate::derived::{ModelNeed, Needs};
use crate::fit::FitKind;
use crate::models::HandleId;
use crate::paint::{camera_to_fit, paint_canvas, Canvas, Transform, HANDLE_RADIUS};
use crate::platform::clock;
use crate::state::Studio;

/// Minimum time between preview refits while the pen moves.
const PREVIEW_INTERVAL_S: f64 = 0.05;

/// One of the views drawn on the drawing plane.
pub struct CanvasView(pub View);

impl ViewPanel for CanvasView {
    fn view(&self) -> View {
        self.0
    }

    fn label(&self) -> &'static str {
        match self.0 {
            View::Demos => "Demos",
            View::Gmm => "GMM",
            View::Model => "Model",
            View::Keyframes => "Keyframes",
            _ => "GMR",
        }
    }

    fn key(&self) -> Option<egui::Key> {
        (self.0 == View::Keyframes).then_some(egui::Key::K)
    }

    fn empty_state(&self, studio: &Studio) -> Option<EmptyState> {
        super::no_demos(studio).then_some(EmptyState::over(
            "Draw a stroke on the canvas, then the same motion a few more times: each stroke \
             is a demonstration.",
        ))
    }

    fn needs(&self) -> Needs {
        match self.0 {
            View::Model => Needs {
                models: ModelNeed::Selected,
                arm: false,
                characters: false,
            },
            View::Keyframes => Needs {
                models: ModelNeed::One(crate::models::ModelId::Keyframes),
                arm: false,
                characters: false,
            },
            _ => Needs::FIT,
        }
    }

    fn show(&mut self, ui: &mut egui::Ui, studio: &mut Studio) {
        if let Some(stroke) = canvas(ui, studio, self.0, self.needs(), None) {
            studio.add_stroke(stroke);
        }
    }
}

/// A mode's own layer over the drawing plane (the characters' layouts and
/// written characters): what the camera frames beside the demos, and its
/// painting over them.
pub struct Overlay<'a> {
    pub framed: &'a dyn Fn(&Studio) -> Vec<lfd_core::trajectory::Demonstration>,
    pub paint: &'a dyn Fn(&egui::Ui, &egui::Painter, &Transform, &Studio),
}

/// The drawing plane of `view`: pan, zoom, handles, the pen with its
/// preview refits (of what `needs` asks for), the painting, `overlay`
/// over it. Returns the stroke finished on this frame: the view decides
/// what it is (a demo, or the characters mode's query).
pub fn canvas(
    ui: &mut egui::Ui,
    studio: &mut Studio,
    view: View,
    needs: crate::derived::Needs,
    overlay: Option<&Overlay<'_>>,
) -> Option<Stroke> {
    let size = ui.available_size().max(Vec2::splat(50.0));
    let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
    let rect = response.rect;
    // The session's demos are the characters mode's only while a character
    // is taught (they are its demonstrations); otherwise they are the
    // trajectories mode's and stay out of its picture.
    let own_demos = view != View::Characters || studio.doc.content().characters.taught.is_some();
    if !studio.ui.camera_fitted {
        // The session's demos by reference: a copy of a 1 000 × 1 000
        // session was 12 ms of the frame that opened it (profiled).
        let framed = overlay.map(|o| (o.framed)(studio)).unwrap_or_default();
        let own = studio
            .doc
            .content()
            .demos
            .iter()
            .filter(|_| own_demos)
            .map(|d| &**d);
        let mut shown = own.chain(framed.iter()).peekable();
        if shown.peek().is_some() {
            studio.ui.view.camera = camera_to_fit(shown, rect.size());
        }
        studio.ui.camera_fitted = true;
    }
    let before = Transform {
        rect,
        camera: studio.ui.view.camera,
    };
    let finished = handle_pointer(ui, studio, &response, &before, view, needs);
    let transform = Transform {
        rect,
        camera: studio.ui.view.camera,
    };
    studio.ui.last_transform = Some(transform);
    let shown_model = studio
        .derived
        .teach()
        .and_then(|t| t.fit.snapshots.get(t.shown));
    let without_demos;
    let content = if own_demos {
        studio.doc.content()
    } else {
        without_demos = crate::session::Content {
            demos: crate::session::shared_demos(Vec::new()),
            ..studio.doc.content().clone()
        };
        &without_demos
    };
    paint_canvas(
        &painter,
        &transform,
        &Canvas {
            content,
            view_state: &studio.ui.view,
            derived: &studio.derived,
            // The character mode draws the raw demos; its own layer follows.
            view: if view == View::Characters {
                View::Demos
            } else {
                view
            },
            live: studio.ui.live.as_ref(),
            gmm_override: shown_model,
        },
    );
    if let Some(o) = overlay {
        (o.paint)(ui, &painter, &transform, studio);
    }
    if studio.ui.show_hud {
        hud(&painter, rect, studio);
    }
    finished
}

/// Per-stage timings of the last refit over the canvas.
fn hud(painter: &egui::Painter, rect: egui::Rect, studio: &Studio) {
    let fitter = &studio.derived.fitter;
    let Some(t) = fitter.timings() else {
        return;
    };
    let out = fitter.output.as_ref();
    let text = format!(
        "DTW {:.2} · EM {:.2} ({} it, K={}) · GMR {:.2} · total {:.2} ms{}",
        t.dtw_align * 1e3,
        t.gmm_em * 1e3,
        out.map_or(0, |o| o.gmm.iterations),
        out.map_or(0, |o| o.gmm.model.k()),
        t.gmr * 1e3,
        t.total() * 1e3,
        if fitter.kind == Some(FitKind::Preview) {
            " (live)"
        } else {
            ""
        },
    );
    let pos = rect.right_top() + Vec2::new(-8.0, 8.0);
    let galley =
        painter.layout_no_wrap(text, egui::FontId::monospace(11.0), Color32::from_gray(60));
    let bg =
        egui::Rect::from_min_size(pos - Vec2::new(galley.size().x, 0.0), galley.size()).expand(3.0);
    painter.rect_filled(bg, 3.0, Color32::from_rgba_unmultiplied(255, 255, 255, 200));
    painter.galley(bg.min + Vec2::splat(3.0), galley, Color32::from_gray(60));
}

/// The handle under `pos` of the model the view edits, if any.
fn handle_at(
    studio: &Studio,
    transform: &Transform,
    pos: egui::Pos2,
    view: View,
) -> Option<HandleId> {
    let content = studio.doc.content();
    let panel = crate::paint::canvas_model(content, view)?;
    let model = studio.derived.model(panel.id())?.model.as_ref().ok()?;
    let near = |p: [f64; 2]| transform.to_screen(p).distance(pos) <= HANDLE_RADIUS + 4.0;
    // The goal is drawn last (on top): it wins when handles overlap.
    panel
        .handles(&content.models, model.as_ref())
        .into_iter()
        .rev()
        .find(|h| near(h.position))
        .map(|h| h.id)
}

/// Dragging, clicking and right-clicking the handles of the model the view
/// edits (the selected one; the keyframes in the Keyframes view).
/// Returns true when the pointer was used here (so it does not draw).
fn model_handles(
    ui: &egui::Ui,
    studio: &mut Studio,
    response: &egui::Response,
    transform: &Transform,
    view: View,
) -> bool {
    let Some(panel) = crate::paint::canvas_model(studio.doc.content(), view) else {
        return false;
    };
    let press = ui.input(|i| i.pointer.press_origin());
    if response.drag_started_by(PointerButton::Primary) {
        studio.ui.dragging = press.and_then(|p| handle_at(studio, transform, p, view));
    }
    if let Some(handle) = studio.ui.dragging {
        if let Some(p) = response.interact_pointer_pos() {
            let to = transform.to_world(p);
            // The whole drag is one undo step.
            studio.doc.edit_gesture("drag handle", |c| {
                panel.move_handle(&mut c.models, handle, to);
            });
        }
        if response.drag_stopped() {
            studio.ui.dragging = None;
            studio.doc.end_gesture();
        }
        return true;
    }
    let pointer = response.interact_pointer_pos();
    if response.secondary_clicked() {
        if let Some(handle) = pointer.and_then(|p| handle_at(studio, transform, p, view)) {
            studio
                .doc
                .edit(|c| _ = panel.remove_handle(&mut c.models, handle));
            return true;
        }
    }
    if response.clicked() {
        if let Some(p) = pointer {
            return studio.click_model_in(panel, transform.to_world(p));
        }
    }
    false
}

fn handle_pointer(
    ui: &egui::Ui,
    studio: &mut Studio,
    response: &egui::Response,
    transform: &Transform,
    view: View,
    needs: crate::derived::Needs,
) -> Option<Stroke> {
    // Zoom about the pointer.
    if response.hovered() {
        let (scroll, zoom_delta, hover) = ui.input(|i| {
            (
                i.smooth_scroll_delta.y,
                i.zoom_delta(),
                i.pointer.hover_pos(),
            )
        });
        let factor = zoom_delta * (scroll / 400.0).exp();
        if (factor - 1.0).abs() > 1e-4 {
            if let Some(p) = hover {
                let anchor = transform.to_world(p);
                let cam = &mut studio.ui.view.camera;
                cam.zoom = crate::limits::clamp_zoom(f64::from(cam.zoom * factor));
                // Keep the world point under the pointer in place.
                let c = transform.rect.center();
                cam.center[0] =
                    crate::limits::clamp_coordinate(anchor[0] as f32 - (p.x - c.x) / cam.zoom);
                cam.center[1] =
                    crate::limits::clamp_coordinate(anchor[1] as f32 - (p.y - c.y) / cam.zoom);
            }
        }
    }
    // Pan with the secondary or middle button.
    if response.dragged_by(PointerButton::Secondary) || response.dragged_by(PointerButton::Middle) {
        let d = response.drag_delta();
        let cam = &mut studio.ui.view.camera;
        cam.center[0] = crate::limits::clamp_coordinate(cam.center[0] - d.x / cam.zoom);
        cam.center[1] = crate::limits::clamp_coordinate(cam.center[1] - d.y / cam.zoom);
    }
    if matches!(view, View::Model | View::Keyframes)
        && model_handles(ui, studio, response, transform, view)
    {
        return None;
    }
    draw(ui, studio, response, transform, needs)
}

/// Drawing with the primary button (mouse, pen or touch), with a preview
/// refit every [`PREVIEW_INTERVAL_S`] while the pen moves.
fn draw(
    ui: &egui::Ui,
    studio: &mut Studio,
    response: &egui::Response,
    transform: &Transform,
    needs: crate::derived::Needs,
) -> Option<Stroke> {
    let now = ui.input(|i| i.time);
    if response.drag_started_by(PointerButton::Primary) {
        let origin = ui
            .input(|i| i.pointer.press_origin())
            .or(response.interact_pointer_pos());
        if let Some(p) = origin {
            let w = transform.to_world(p);
            // Pen pressure when the device reports it (touch/pen force).
            let force = ui.input(|i| {
                i.events.iter().find_map(|e| match e {
                    Event::Touch { force, .. } => *force,
                    _ => None,
                })
            });
            studio.ui.live =
                Stroke::new(2, vec![now], vec![w[0], w[1]])
                    .ok()
                    .map(|s| match force {
                        Some(f) => s.clone().with_pressure(vec![f64::from(f)]).unwrap_or(s),
                        None => s,
                    });
        }
    }
    if let Some(live) = &mut studio.ui.live {
        let (moves, force) = ui.input(|i| {
            let moves: Vec<egui::Pos2> = i
                .events
                .iter()
                .filter_map(|e| match e {
                    Event::PointerMoved(p) => Some(*p),
                    _ => None,
                })
                .collect();
            let force = i.events.iter().rev().find_map(|e| match e {
                Event::Touch { force, .. } => *force,
                _ => None,
            });
            (moves, force)
        });
        // Several moves in one frame share its time stamp: spread them
        // between the last sample and now so time keeps increasing.
        let last_t = live.end_time();
        let count = moves.len();
        for (k, p) in moves.into_iter().enumerate() {
            let t = last_t + (now - last_t).max(0.0) * (k + 1) as f64 / count as f64;
            let w = transform.to_world(p);
            // A refused sample (NaN from a broken device) is dropped, the
            // stroke kept.
            let _ = live.push(t, &w, force.map(f64::from));
        }
        if clock() - studio.ui.last_preview >= PREVIEW_INTERVAL_S && live.len() >= 2 {
            studio.ui.last_preview = clock();
            let live = live.clone();
            studio.preview(&live, needs);
        }
        ui.ctx().request_repaint();
    }
    if response.drag_stopped_by(PointerButton::Primary) {
        return studio.ui.live.take();
    }
    None
}
