//! The arm: the selected model's motion written on a page by the simulated
//! Baxter arm (IK → PD-controlled joint dynamics → iterative learning
//! control), played back in 3D; the joint-angle plots (Li et al. 2018,
//! Fig. 6) and the ILC panel.

use egui::{Color32, Sense, Vec2};
use egui_plot::{Line, Plot, PlotPoints, Points};
use lfd_core::arm::{
    iterative_learning_control, plan_writing, Arm, IkOptions, IlcTrial, JointDynamics,
    JointTrajectory, Joints, Page, PageMapping, PenMotion, Writing, JOINT_COUNT, JOINT_NAMES,
};
use lfd_core::trajectory::Stroke;
use nalgebra::Vector3;

use crate::fit::{clock, Fitter};
use crate::scene3d::{linear_color, paint_scene, Mesh, OrbitCamera, Scene};
use crate::session::{ArmSettings, Session};

/// The pen leaves ink while its tip is this close to the page (metres).
pub const CONTACT_HEIGHT: f64 = 0.0015;
/// How much of the page the writing fills.
const PAGE_FILL: f64 = 0.75;
/// Damping ratio of the joint PD controllers.
const CONTROLLER_ZETA: f64 = 0.9;

/// What an arm run was computed from.
#[derive(Clone, Debug, PartialEq)]
struct ArmKey {
    movement: Stroke,
    generation: u64,
    trials: usize,
    learning_rate: f64,
    bandwidth: f64,
    slowdown: f64,
}

/// The arm writing the model, and the demos, on the page.
pub struct ArmRun {
    pub arm: Arm,
    pub page: Page,
    pub mapping: PageMapping,
    /// IK of the model's writing plan: the desired joint trajectory.
    pub writing: Writing,
    /// The aligned demos written the same way (for the joint plots).
    pub demo_joints: Vec<JointTrajectory>,
    /// ILC trials on the desired trajectory (trial 1 = plain PD tracking).
    pub trials: Vec<IlcTrial>,
    /// Executed pen tips of each trial.
    pub trial_tips: Vec<Vec<Vector3<f64>>>,
    /// Pen-tip RMSE of each trial against the desired tips (metres).
    pub tip_rmse: Vec<f64>,
    /// Time the whole computation took (seconds).
    pub seconds: f64,
}

/// The cached run and the key it was computed for.
pub struct ArmCache {
    key: ArmKey,
    pub run: Result<ArmRun, String>,
}

/// Playback of the arm view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmPlayback {
    pub playing: bool,
    /// Seconds into the writing; past the end shows the finished page.
    pub time: f64,
}

impl Default for ArmPlayback {
    fn default() -> Self {
        Self {
            playing: false,
            time: f64::INFINITY,
        }
    }
}

impl ArmRun {
    /// Plans, solves, simulates and learns: everything the arm views show.
    pub fn compute(
        movement: &Stroke,
        demos: &[Stroke],
        settings: &ArmSettings,
    ) -> Result<Self, String> {
        let started = clock();
        let text = |e: lfd_core::Error| e.to_string();
        let arm = Arm::baxter_left();
        let page = Page::default();
        let motion = PenMotion {
            time_scale: settings.slowdown,
            ..PenMotion::default()
        };
        let ik = IkOptions::default();
        let mut everything: Vec<Stroke> = demos.to_vec();
        everything.push(movement.clone());
        // Canvas y grows downwards; on the page up is away from the robot.
        let mapping = PageMapping::fit(&everything, &page, PAGE_FILL, true).map_err(text)?;
        let write = |stroke: &Stroke| -> Result<Writing, String> {
            let plan = plan_writing(std::slice::from_ref(stroke), &page, &mapping, &motion)
                .map_err(text)?;
            arm.write(&plan, &Arm::writing_posture(), &ik).map_err(text)
        };
        let writing = write(movement)?;
        let demo_joints = demos
            .iter()
            .map(|d| write(d).map(|w| w.commanded))
            .collect::<Result<Vec<_>, _>>()?;
        let dynamics = JointDynamics::baxter(
            &arm,
            &writing.commanded.joints[0],
            settings.bandwidth,
            CONTROLLER_ZETA,
        )
        .map_err(text)?;
        let trials = iterative_learning_control(
            &dynamics,
            &writing.commanded,
            settings.ilc_trials.max(1),
            settings.learning_rate,
        )
        .map_err(text)?;
        let desired_tips = arm.pen_path(&writing.commanded);
        let trial_tips: Vec<Vec<Vector3<f64>>> =
            trials.iter().map(|t| arm.pen_path(&t.executed)).collect();
        let tip_rmse = trial_tips
            .iter()
            .map(|tips| {
                let sum: f64 = tips
                    .iter()
                    .zip(&desired_tips)
                    .map(|(a, b)| (a - b).norm_squared())
                    .sum();
                (sum / tips.len().max(1) as f64).sqrt()
            })
            .collect();
        Ok(Self {
            arm,
            page,
            mapping,
            writing,
            demo_joints,
            trials,
            trial_tips,
            tip_rmse,
            seconds: clock() - started,
        })
    }

    pub fn duration(&self) -> f64 {
        self.writing.commanded.duration()
    }

    /// The 0-based trial the arm plays.
    pub fn shown_trial(&self, settings: &ArmSettings) -> usize {
        let last = self.trials.len().saturating_sub(1);
        match settings.shown_trial {
            0 => last,
            k => (k - 1).min(last),
        }
    }

    /// The executed joint angles of `trial` at time `t`.
    pub fn joints_at(&self, trial: usize, t: f64) -> Joints {
        self.trials
            .get(trial)
            .and_then(|tr| tr.executed.at(t))
            .unwrap_or_else(Arm::writing_posture)
    }

    /// The ink `trial` has left by time `t`: runs of pen tips touching the
    /// page, projected onto it.
    pub fn ink(&self, trial: usize, t: f64) -> Vec<Vec<Vector3<f64>>> {
        let Some(tips) = self.trial_tips.get(trial) else {
            return Vec::new();
        };
        let dt = self.writing.commanded.dt;
        let upto = if t.is_finite() {
            ((t / dt).floor().max(0.0) as usize + 1).min(tips.len())
        } else {
            tips.len()
        };
        let normal = self.page.normal();
        let mut runs: Vec<Vec<Vector3<f64>>> = Vec::new();
        let mut touching = false;
        for tip in &tips[..upto] {
            let height = self.page.coordinates(tip)[2];
            if height <= CONTACT_HEIGHT {
                if !touching {
                    runs.push(Vec::new());
                }
                touching = true;
                if let Some(run) = runs.last_mut() {
                    run.push(tip - normal * height);
                }
            } else {
                touching = false;
            }
        }
        runs
    }
}

/// Brings the cached arm run up to date with the selected model.
pub fn ensure_arm(
    cache: &mut Option<ArmCache>,
    session: &Session,
    fitter: &Fitter,
    generation: u64,
) {
    let Some(models) = fitter.models.as_ref() else {
        *cache = None;
        return;
    };
    let Some(movement) = models.movement(session) else {
        *cache = None;
        return;
    };
    let key = ArmKey {
        movement,
        generation,
        trials: session.arm.ilc_trials,
        learning_rate: session.arm.learning_rate,
        bandwidth: session.arm.bandwidth,
        slowdown: session.arm.slowdown,
    };
    if cache.as_ref().is_some_and(|c| c.key == key) {
        return;
    }
    let demos = fitter
        .output
        .as_ref()
        .map(|o| o.alignment.aligned.clone())
        .unwrap_or_default();
    let run = ArmRun::compute(&key.movement, &demos, &session.arm);
    *cache = Some(ArmCache { key, run });
}

// ------------------------------------------------------------------ 3D scene

/// Ink on the page: runs of touching pen tips, and their colour.
pub type Ink = (Vec<Vec<Vector3<f64>>>, [f32; 4]);

/// The arm at `q` with the page, the table and the ink, as a mesh.
pub fn arm_mesh(arm: &Arm, q: &Joints, page: &Page, inks: &[Ink]) -> Mesh {
    let mut mesh = Mesh::default();
    let normal = page.normal();
    let (right, up) = (page.right(), page.up());
    // Table under the page, then the page and the ink just above it.
    let table_centre = Vector3::from(page.centre) - normal * 0.011;
    mesh.cuboid(
        &table_centre,
        &(right * 0.3),
        &(up * 0.24),
        &(normal * 0.01),
        linear_color(196, 170, 132),
    );
    let corners = page.corners().map(|c| (c - normal * 0.0005).cast::<f32>());
    mesh.quad(corners, linear_color(252, 252, 248));
    for (runs, color) in inks {
        for run in runs {
            mesh.ribbon(run, &normal, 0.005, *color);
        }
    }
    // Torso beside the left shoulder (Baxter's body), and the shoulder mount.
    let dark = linear_color(60, 60, 66);
    let red = linear_color(178, 34, 34);
    mesh.cuboid(
        &Vector3::new(-0.1, -0.32, -0.15),
        &Vector3::new(0.1, 0.0, 0.0),
        &Vector3::new(0.0, 0.15, 0.0),
        &Vector3::new(0.0, 0.0, 0.35),
        linear_color(90, 90, 96),
    );
    mesh.cylinder(
        &Vector3::new(0.0, 0.0, -0.05),
        &Vector3::new(0.0, 0.0, 0.12),
        0.07,
        dark,
    );
    let frames = arm.frames(q);
    for i in 0..JOINT_COUNT {
        let frame = &frames[i];
        let joint = &arm.joints[i];
        let taper = 1.0 - 0.07 * i as f64;
        // The joint: a drum along its axis.
        let axis = frame.z_axis();
        let half = 0.065 * taper;
        let centre = if i == 0 {
            frame.origin + axis * 0.2
        } else {
            frame.origin
        };
        mesh.cylinder(
            &(centre - axis * half),
            &(centre + axis * half),
            0.06 * taper,
            dark,
        );
        // The link: d along the joint axis, then a along the next x axis.
        let elbow = frame.origin + axis * joint.d;
        let next = frames[i + 1].origin;
        mesh.cylinder(&frame.origin, &elbow, 0.045 * taper, red);
        mesh.cylinder(&elbow, &next, 0.045 * taper, red);
    }
    // Flange and pen.
    let last = &frames[JOINT_COUNT];
    let pen_axis = last.z_axis();
    let flange = last.origin;
    mesh.cylinder(&flange, &(flange + pen_axis * 0.03), 0.04, dark);
    let tip = flange + pen_axis * arm.pen_length;
    mesh.cylinder(
        &(flange + pen_axis * 0.03),
        &(tip - pen_axis * 0.015),
        0.009,
        linear_color(230, 200, 40),
    );
    mesh.cylinder(
        &(tip - pen_axis * 0.015),
        &tip,
        0.004,
        linear_color(20, 20, 30),
    );
    mesh
}

const INK: Color32 = Color32::from_rgb(20, 40, 140);
const FIRST_INK: Color32 = Color32::from_rgb(230, 110, 20);

fn linear(c: Color32) -> [f32; 4] {
    linear_color(c.r(), c.g(), c.b())
}

/// The 3D arm view with its playback bar. Returns whether the settings
/// changed (camera, speed).
pub fn arm_view(
    ui: &mut egui::Ui,
    run: &ArmRun,
    settings: &mut ArmSettings,
    playback: &mut ArmPlayback,
    gpu: bool,
) -> bool {
    let mut changed = false;
    let duration = run.duration();
    if !(settings.speed.is_finite() && settings.speed > 0.0) {
        settings.speed = 1.0; // a hand-edited session may carry anything
    }
    if playback.playing {
        let dt = f64::from(ui.input(|i| i.stable_dt)).min(0.1);
        playback.time = playback.time.min(duration) + dt * settings.speed;
        if playback.time >= duration {
            playback.time = duration;
            playback.playing = false;
        }
        ui.ctx().request_repaint();
    }
    let shown = run.shown_trial(settings);
    ui.horizontal_wrapped(|ui| {
        let label = if playback.playing { "Pause" } else { "Play" };
        if ui.button(label).clicked() {
            toggle_play(playback, duration);
        }
        if ui.button("Restart").clicked() {
            playback.time = 0.0;
            playback.playing = true;
        }
        let shown_time = playback.time.min(duration);
        let mut t = shown_time;
        let scrub = ui.add(egui::Slider::new(&mut t, 0.0..=duration).text("s"));
        // Only the user moving the scrubber seeks: the slider also reports a
        // change when it rounds the playing time to its display precision.
        let by_user = scrub.is_pointer_button_down_on() || scrub.has_focus();
        if scrub.changed() && by_user && (t - shown_time).abs() > 1e-9 {
            playback.time = t;
            playback.playing = false;
        }
        changed |= ui
            .add(
                egui::Slider::new(&mut settings.speed, 0.1..=4.0)
                    .logarithmic(true)
                    .text("speed"),
            )
            .changed();
        ui.label(format!(
            "trial {}/{} · tip RMSE {:.2} mm",
            shown + 1,
            run.trials.len(),
            run.tip_rmse.get(shown).copied().unwrap_or(f64::NAN) * 1e3
        ));
    });
    let size = ui.available_size().max(Vec2::splat(50.0));
    let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
    let rect = response.rect;
    if response.dragged() {
        settings.camera.orbit(response.drag_delta());
        changed = true;
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            settings.camera.zoom((-scroll * 0.002).exp());
            changed = true;
        }
    }
    if response.double_clicked() {
        settings.camera = OrbitCamera::default();
        changed = true;
    }
    if !gpu {
        painter.text(
            rect.center(),
            egui::Align2::CENTER_CENTER,
            "The 3D arm view needs the wgpu renderer",
            egui::FontId::proportional(16.0),
            Color32::GRAY,
        );
        return changed;
    }
    let t = playback.time;
    let mut inks = Vec::new();
    if settings.first_ink && shown != 0 {
        inks.push((run.ink(0, t), linear(FIRST_INK)));
    }
    inks.push((run.ink(shown, t), linear(INK)));
    let q = run.joints_at(shown, t.min(duration));
    let mesh = arm_mesh(&run.arm, &q, &run.page, &inks);
    let bg = ui.visuals().extreme_bg_color;
    paint_scene(
        &painter,
        rect,
        Scene {
            mesh,
            camera: settings.camera,
            background: [
                f64::from(bg.r()) / 255.0,
                f64::from(bg.g()) / 255.0,
                f64::from(bg.b()) / 255.0,
                1.0,
            ],
        },
    );
    changed
}

/// Play/pause; playing from the end starts over.
pub fn toggle_play(playback: &mut ArmPlayback, duration: f64) {
    if playback.playing {
        playback.playing = false;
    } else {
        if playback.time >= duration - 1e-9 {
            playback.time = 0.0;
        }
        playback.playing = true;
    }
}

// ---------------------------------------------------------------- panels

fn joint_line(trajectory: &JointTrajectory, joint: usize) -> PlotPoints<'static> {
    trajectory
        .joints
        .iter()
        .enumerate()
        .map(|(i, q)| [i as f64 * trajectory.dt, q[joint]])
        .collect()
}

/// The seven joint angles over time: demos (grey), the model's desired
/// trajectory (blue) and the shown trial's execution (orange).
pub fn joint_plots(ui: &mut egui::Ui, run: &ArmRun, settings: &ArmSettings) {
    let shown = run.shown_trial(settings);
    let height = (ui.available_height() / 4.0 - 6.0).max(60.0);
    ui.columns(2, |columns| {
        for j in 0..JOINT_COUNT {
            let ui = &mut columns[j / 4];
            let mut plot = Plot::new(("joint_plot", j))
                .height(height)
                .allow_scroll(false)
                .allow_drag(false)
                .x_axis_label("t (s)")
                .y_axis_label(format!("{} (rad)", JOINT_NAMES[j]));
            if j == 0 {
                plot =
                    plot.legend(egui_plot::Legend::default().position(egui_plot::Corner::LeftTop));
            }
            plot.show(ui, |plot| {
                for (d, demo) in run.demo_joints.iter().enumerate() {
                    let name = if d == 0 { "demos" } else { "" };
                    plot.line(
                        Line::new(name, joint_line(demo, j))
                            .color(Color32::from_gray(160))
                            .width(1.0),
                    );
                }
                plot.line(
                    Line::new("model (IK)", joint_line(&run.writing.commanded, j))
                        .color(INK)
                        .width(2.0),
                );
                if let Some(trial) = run.trials.get(shown) {
                    plot.line(
                        Line::new("executed", joint_line(&trial.executed, j))
                            .color(FIRST_INK)
                            .width(1.5),
                    );
                }
            });
        }
        // The eighth cell: what the plots show.
        columns[1].label(
            "Joint angles of the Baxter arm writing each aligned demo (grey) and the \
             selected model (blue, from IK), and the shown ILC trial as executed (orange).",
        );
    });
}

/// ILC settings, the RMSE per trial and the trial shown. Returns whether the
/// settings changed.
pub fn ilc_panel(ui: &mut egui::Ui, run: Option<&ArmRun>, settings: &mut ArmSettings) -> bool {
    let before = settings.clone();
    ui.heading("Arm & ILC");
    ui.add(egui::Slider::new(&mut settings.ilc_trials, 1..=30).text("ILC trials"));
    ui.add(egui::Slider::new(&mut settings.learning_rate, 0.1..=1.5).text("learning rate α"));
    ui.add(egui::Slider::new(&mut settings.slowdown, 1.0..=6.0).text("writing slowdown ×"));
    ui.add(
        egui::Slider::new(&mut settings.bandwidth, 3.0..=40.0)
            .logarithmic(true)
            .text("PD bandwidth (rad/s)"),
    );
    if let Some(run) = run {
        let n = run.trials.len();
        let mut shown = run.shown_trial(settings) + 1;
        if ui
            .add(egui::Slider::new(&mut shown, 1..=n.max(1)).text("trial shown"))
            .changed()
        {
            settings.shown_trial = if shown == n { 0 } else { shown };
        }
        ui.checkbox(&mut settings.first_ink, "also show trial 1's ink");
        let first = run.trials.first().map_or(f64::NAN, |t| t.rmse);
        let last = run.trials.last().map_or(f64::NAN, |t| t.rmse);
        ui.label(format!(
            "joint RMSE {:.2} to {:.3} mrad ({:.1}%)",
            first * 1e3,
            last * 1e3,
            100.0 * last / first
        ));
        ui.label(format!(
            "pen tip RMSE {:.2} to {:.3} mm · IK max error {:.4} mm",
            run.tip_rmse.first().copied().unwrap_or(f64::NAN) * 1e3,
            run.tip_rmse.last().copied().unwrap_or(f64::NAN) * 1e3,
            run.writing.max_tip_error() * 1e3
        ));
        let points: Vec<[f64; 2]> = run
            .trials
            .iter()
            .enumerate()
            .map(|(i, t)| [i as f64 + 1.0, t.rmse * 1e3])
            .collect();
        Plot::new("ilc_rmse")
            .height(130.0)
            .allow_scroll(false)
            .allow_drag(false)
            .x_axis_label("trial")
            .y_axis_label("RMSE (mrad)")
            .include_y(0.0)
            .show(ui, |plot| {
                plot.line(Line::new("RMSE", points.clone()).color(INK));
                plot.points(Points::new("", points).radius(3.0).color(INK));
            });
    }
    *settings != before
}

/// Median times (milliseconds, JSON) of the arm on `session`'s selected
/// model, over `runs`: IK along its movement resampled to 1000 points
/// (pen tip and axis, warm-started), and a whole arm run (plans, IK of the
/// model and the demos, ILC). The same measurement natively
/// (`lfd-studio bench-arm`) and in the browser (`lfdBenchArm`).
pub fn benchmark_arm_json(session: &Session, runs: usize) -> String {
    let mut fitter = Fitter::default();
    fitter.refit(session, None, crate::fit::FitKind::Full);
    fitter.ensure_models(session, crate::session::View::Arm);
    let movement = fitter.models.as_ref().and_then(|m| m.movement(session));
    let demos = fitter
        .output
        .as_ref()
        .map(|o| o.alignment.aligned.clone())
        .unwrap_or_default();
    let Some(movement) = movement else {
        return serde_json::json!({ "error": "the session has no fitted model" }).to_string();
    };
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let arm = Arm::baxter_left();
    let page = Page::default();
    let points = 1000;
    let targets = movement.resample_time(points).and_then(|m| {
        let mapping = PageMapping::fit(std::slice::from_ref(&m), &page, PAGE_FILL, true)?;
        Ok(page.pen_targets(&m, &mapping))
    });
    let Ok(targets) = targets else {
        return serde_json::json!({ "error": "the model cannot be resampled" }).to_string();
    };
    let options = IkOptions::default();
    let seed = arm
        .solve_ik(&targets[0], &Arm::writing_posture(), &options)
        .joints;
    let mut worst_error = 0.0_f64;
    let ik: Vec<f64> = (0..runs.max(1))
        .map(|_| {
            let t0 = clock();
            let solutions = arm.follow(&targets, &seed, &options);
            let seconds = clock() - t0;
            for s in &solutions {
                worst_error = worst_error.max(s.position_error);
            }
            seconds
        })
        .collect();
    let whole: Vec<f64> = (0..runs.max(1))
        .map(|_| {
            let t0 = clock();
            let _ = ArmRun::compute(&movement, &demos, &session.arm);
            clock() - t0
        })
        .collect();
    serde_json::json!({
        "runs": runs.max(1),
        "ik_points": points,
        "ik_ms": median(ik) * 1e3,
        "ik_max_error_mm": worst_error * 1e3,
        "arm_run_ms": median(whole) * 1e3,
    })
    .to_string()
}
