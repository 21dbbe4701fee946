//! The road canvas: the road, the vehicle, the laps, the pointer's
//! driving, drawing and labelling.

use egui::{Color32, PointerButton, Pos2, Sense, Stroke, Vec2};
use lfd_core::policy::{PolicyData, Pose, Task};

pub use super::state::PolicyTool;
use crate::platform::Notice;
use crate::state::Studio;

use super::*;

/// The road canvas: road, teacher trails, the learner's trail coloured by
/// confidence, the vehicle; drawing and steering with the pointer.
pub(super) fn road_canvas(
    ui: &mut egui::Ui,
    state: &mut PolicyViewState,
    studio: &mut Studio,
    task: &Task,
    height: f32,
) {
    let size = Vec2::new(ui.available_width(), (height * 0.98).max(100.0));
    let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
    let rect = response.rect;
    painter.rect_filled(rect, 0.0, crate::theme::BACKGROUND);
    // Fit the road's box.
    let points = task.road.points();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let pad = task.road.width * 2.0;
    let span = ((hi[0] - lo[0]) + 2.0 * pad)
        .max((hi[1] - lo[1]) + 2.0 * pad)
        .max(1e-6);
    let scale = (rect.width().min(rect.height()) as f64 / span) as f32;
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    state.frame = Some((rect.center(), centre, scale));
    state.canvas_rect = Some([rect.min.x, rect.min.y, rect.max.x, rect.max.y]);
    let to_screen = |p: [f64; 2]| {
        rect.center()
            + Vec2::new(
                ((p[0] - centre[0]) as f32) * scale,
                -((p[1] - centre[1]) as f32) * scale,
            )
    };
    let to_world = |s: Pos2| {
        [
            centre[0] + f64::from((s.x - rect.center().x) / scale),
            centre[1] - f64::from((s.y - rect.center().y) / scale),
        ]
    };
    pointer(ui, state, studio, task, &response, &to_world);
    // The road: tarmac as a wide line, the centre dashed.
    let mut ring: Vec<Pos2> = points.iter().map(|p| to_screen(*p)).collect();
    if task.road.closed {
        if let Some(first) = ring.first().copied() {
            ring.push(first);
        }
    }
    painter.add(egui::Shape::line(
        ring.clone(),
        Stroke::new(task.road.width as f32 * scale, Color32::from_gray(215)),
    ));
    painter.add(egui::Shape::dashed_line(
        &ring,
        Stroke::new(1.0, Color32::from_gray(150)),
        6.0,
        6.0,
    ));
    let teacher = &studio.doc.content().policies.teacher_poses;
    let trail: Vec<Pos2> = teacher.iter().map(|p| to_screen([p.x, p.y])).collect();
    for chunk in trail.chunks(400) {
        painter.add(egui::Shape::line(
            chunk.to_vec(),
            Stroke::new(1.5, Color32::from_rgb(90, 90, 90)),
        ));
    }
    if let Some((drive, _)) = &state.rollout {
        for (w, c) in drive.poses.windows(2).zip(&drive.confidences) {
            let colour = crate::paint::speed_colour(*c as f32);
            painter.line_segment(
                [to_screen([w[0].x, w[0].y]), to_screen([w[1].x, w[1].y])],
                Stroke::new(2.5, colour),
            );
        }
    }
    // A drive in progress: its trail and the vehicle.
    let drive_in_progress = |poses: &[Pose], pose: Option<Pose>, colour: Color32| {
        let trail: Vec<Pos2> = poses.iter().map(|p| to_screen([p.x, p.y])).collect();
        painter.add(egui::Shape::line(trail, Stroke::new(2.0, colour)));
        if let Some(pose) = pose {
            vehicle(&painter, to_screen([pose.x, pose.y]), pose.heading, colour);
        }
    };
    if let Some(d) = &state.driving {
        drive_in_progress(&d.poses, d.pose, Color32::from_rgb(30, 90, 200));
    }
    if let Some(l) = &state.labelling {
        let i = l.labels.len().min(l.poses.len().saturating_sub(1));
        if let Some(pose) = l.poses.get(i) {
            vehicle(
                &painter,
                to_screen([pose.x, pose.y]),
                pose.heading,
                Color32::from_rgb(200, 120, 0),
            );
        }
        painter.text(
            rect.left_top() + Vec2::new(8.0, 8.0),
            egui::Align2::LEFT_TOP,
            format!(
                "Hold the button and point where it should steer: {}/{} labelled",
                l.labels.len(),
                l.poses.len()
            ),
            egui::FontId::proportional(14.0),
            Color32::BLACK,
        );
    }
    if let Some(c) = &state.cba {
        drive_in_progress(&c.poses, c.pose, Color32::from_rgb(120, 60, 160));
        if c.waiting {
            painter.text(
                rect.left_top() + Vec2::new(8.0, 8.0),
                egui::Align2::LEFT_TOP,
                "The learner is unsure here: hold the button and point where it should go",
                egui::FontId::proportional(14.0),
                Color32::BLACK,
            );
        }
    }
    if !state.drawn_road.is_empty() {
        let line: Vec<Pos2> = state.drawn_road.iter().map(|p| to_screen(*p)).collect();
        painter.add(egui::Shape::line(line, Stroke::new(2.0, Color32::BLACK)));
    }
    if state.driving.is_some() || state.labelling.is_some() || state.cba.is_some() {
        ui.ctx().request_repaint();
    }
}

pub(super) fn vehicle(painter: &egui::Painter, at: Pos2, heading: f64, colour: Color32) {
    let (c, s) = (heading.cos() as f32, -(heading.sin() as f32));
    let forward = Vec2::new(c, s);
    let side = Vec2::new(-s, c);
    let tip = at + forward * 10.0;
    let left = at - forward * 6.0 + side * 5.0;
    let right = at - forward * 6.0 - side * 5.0;
    painter.add(egui::Shape::convex_polygon(
        vec![tip, left, right],
        colour,
        Stroke::new(1.0, Color32::BLACK),
    ));
}

pub(super) fn pointer(
    ui: &egui::Ui,
    state: &mut PolicyViewState,
    studio: &mut Studio,
    task: &Task,
    response: &egui::Response,
    to_world: &dyn Fn(Pos2) -> [f64; 2],
) {
    let hover = ui.input(|i| i.pointer.hover_pos());
    match state.tool {
        PolicyTool::DrawRoad => {
            if response.drag_started_by(PointerButton::Primary) {
                if let Some(p) = ui.input(|i| i.pointer.press_origin()) {
                    state.drawn_road = vec![to_world(p)];
                }
            }
            if response.dragged_by(PointerButton::Primary) {
                if let Some(p) = response.interact_pointer_pos() {
                    state.drawn_road.push(to_world(p));
                }
            }
            if response.drag_stopped() {
                let drawn = std::mem::take(&mut state.drawn_road);
                let closed = drawn.len() > 2 && {
                    let (a, b) = (drawn[0], drawn[drawn.len() - 1]);
                    (a[0] - b[0]).hypot(a[1] - b[1]) < 2.0 * task.road.width
                };
                match lfd_core::policy::Road::new(&drawn, task.road.width, closed) {
                    Ok(road) => {
                        studio.doc.edit(|c| {
                            c.policies.road = Some(road);
                            // States are relative to the road, but a new road is a new task.
                            c.policies.teacher = PolicyData::default();
                            c.policies.teacher_poses.clear();
                            c.policies.aggregated = PolicyData::default();
                            c.policies.aggregated_poses.clear();
                        });
                        state.rollout = None;
                        state.compared.clear();
                        state.tool = PolicyTool::Steer;
                    }
                    Err(e) => {
                        studio.ui.notice =
                            Some(Notice::error(format!("that road cannot be driven: {e}")));
                    }
                }
            }
        }
        PolicyTool::Steer => {
            let frames_per_step = studio.doc.content().policies.frames_per_step.max(1);
            let lap = task.lap_steps();
            if let Some(d) = state.driving.as_mut() {
                d.frames += 1;
                if d.frames >= frames_per_step {
                    d.frames = 0;
                    if let (Some(pose), Some(target)) = (d.pose, hover.map(to_world)) {
                        let omega = steering(task, pose, target);
                        let x = task.vehicle.observe(&task.road, pose);
                        d.states.push(x.to_vec());
                        d.actions.push(omega);
                        d.poses.push(pose);
                        d.last_turn_rate = omega;
                        d.pose = Some(task.vehicle.step(pose, omega));
                        d.steps += 1;
                    }
                }
                if d.steps >= lap {
                    super::operations::stop_driving(state, studio);
                }
                return;
            }
            let held = ui.input(|i| i.pointer.primary_down()) && response.hovered();
            if state.cba.is_some() {
                let pointer = if held { hover.map(to_world) } else { None };
                cba_frame(state, studio, task, pointer);
                return;
            }
            if let (Some(l), true) = (state.labelling.as_mut(), held) {
                let i = l.labels.len();
                if let (Some(pose), Some(target)) = (l.poses.get(i), hover.map(to_world)) {
                    l.labels.push(steering(task, *pose, target));
                }
                if l.labels.len() >= l.poses.len() {
                    super::operations::finish_labelling(state, studio);
                }
            }
        }
    }
}
