//! `lfd-studio lasa`: the LASA benchmark as a product command. Every model
//! ([`lfd_core::benchmark`]) on the chosen shapes, shapes in parallel
//! (rayon) with a progress bar (indicatif); writes `results.csv`,
//! `results.json`, `results.md` (mean ± sd per model and metric beside
//! ds-opt's published SEDS, then per shape) and two figures rendered
//! headless: `shapes.png` (demos and every model's reproductions) and
//! `streamlines.png` (each shape's LPV-DS field, or the first DS run).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use lfd_core::benchmark::{
    mean_sd, run_shape, single_pattern, BenchModel, Scored, Set, ShapeRun, Split,
    PUBLISHED_SEDS_TEST, PUBLISHED_SEDS_TRAIN,
};
use rayon::prelude::*;

use crate::error::AppError;

pub struct LasaOptions {
    pub models: Vec<BenchModel>,
    /// Shape names (empty: all 30).
    pub shapes: Vec<String>,
    pub split: Split,
    pub out: PathBuf,
    pub data_dir: PathBuf,
    /// Draw the figures (off: tables only).
    pub figures: bool,
    pub progress: bool,
}

/// What a run produced (also written to `results.json`).
#[derive(Debug, serde::Serialize)]
pub struct LasaReport {
    pub split: Split,
    pub models: Vec<BenchModel>,
    pub shapes: Vec<String>,
    pub seconds: f64,
    pub results: Vec<Scored>,
    pub summary: Vec<Summary>,
    pub published_seds: Published,
    pub protocol: &'static str,
    /// Shapes that failed, with the reason.
    pub failures: Vec<(String, String)>,
}

#[derive(Debug, serde::Serialize)]
pub struct Published {
    pub source: &'static str,
    pub train: [f64; 3],
    pub test: [f64; 3],
}

/// Mean ± sd of one model's metric over the single-pattern shapes.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Summary {
    pub model: BenchModel,
    pub set: Set,
    pub shapes: usize,
    pub velocity_rmse: Option<(f64, f64)>,
    pub cosine_dissimilarity: Option<(f64, f64)>,
    pub dtwd: (f64, f64),
    pub sea: (f64, f64),
    pub final_distance: (f64, f64),
    pub position_rmse: Option<(f64, f64)>,
}

pub const PROTOCOL: &str = "ds-opt's (Figueroa & Billard 2018): demos thinned to every 2nd sample (500), \
DS fitted on every 4th; velocity error ‖f(x)−ẋ‖/√2 averaged over the samples; |1−cos|; \
DTWD = unconstrained DTW (sum of Euclidean costs) between each demo and the rollout from its 20th \
sample (step 0.01 s until the speed is below 0.1 mm/s, at most 3000 steps), mean over the demos; \
means over the 26 single-pattern shapes. Differences: we integrate by RK4 where ds-opt uses Euler \
at the same step, and we run each model once (ds-opt averages 10 repetitions of its random GMM starts).";

pub fn run(options: &LasaOptions) -> Result<LasaReport, AppError> {
    let started = Instant::now();
    let names: Vec<String> = if options.shapes.is_empty() {
        lfd_core::lasa::SHAPE_NAMES
            .iter()
            .map(|s| (*s).to_owned())
            .collect()
    } else {
        options.shapes.clone()
    };
    let bar = if options.progress {
        indicatif::ProgressBar::new(names.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} shapes {elapsed} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let outcomes: Vec<(String, Result<ShapeRun, String>)> = names
        .par_iter()
        .map(|name| {
            let outcome = lfd_core::lasa::load_shape(&options.data_dir, name)
                .and_then(|shape| run_shape(&shape, &options.models, options.split))
                .map_err(|e| e.to_string());
            bar.set_message(name.clone());
            bar.inc(1);
            (name.clone(), outcome)
        })
        .collect();
    bar.finish_and_clear();
    let mut runs = Vec::new();
    let mut failures = Vec::new();
    for (name, outcome) in outcomes {
        match outcome {
            Ok(run) => runs.push(run),
            Err(e) => failures.push((name, e)),
        }
    }
    let mut results: Vec<Scored> = runs.iter().flat_map(|r| r.scored.clone()).collect();
    results.sort_by(|a, b| {
        (a.shape.as_str(), a.model, a.set).cmp(&(b.shape.as_str(), b.model, b.set))
    });
    let summary = summarise(&results, &options.models);
    let report = LasaReport {
        split: options.split,
        models: options.models.clone(),
        shapes: names,
        seconds: 0.0,
        results,
        summary,
        published_seds: Published {
            source: "Figueroa & Billard 2018 (CoRL), ds-opt evaluation, SEDS: [velocity RMSE, \
                     cosine dissimilarity, DTWD]",
            train: PUBLISHED_SEDS_TRAIN,
            test: PUBLISHED_SEDS_TEST,
        },
        protocol: PROTOCOL,
        failures,
    };
    std::fs::create_dir_all(&options.out)
        .map_err(|e| AppError::io("cannot create", &options.out.display().to_string(), e))?;
    write(
        &options.out.join("results.csv"),
        csv(&report.results).as_bytes(),
    )?;
    write(
        &options.out.join("results.md"),
        markdown(&report).as_bytes(),
    )?;
    if options.figures {
        runs.sort_by(|a, b| a.shape.cmp(&b.shape));
        figures::shapes(&runs, &options.models)?
            .save(options.out.join("shapes.png"))
            .map_err(|e| AppError::io("cannot write", "shapes.png", e))?;
        if let Some(image) = figures::streamlines(&runs)? {
            image
                .save(options.out.join("streamlines.png"))
                .map_err(|e| AppError::io("cannot write", "streamlines.png", e))?;
        }
    }
    let report = LasaReport {
        seconds: started.elapsed().as_secs_f64(),
        ..report
    };
    let json = serde_json::to_string_pretty(&report)
        .map_err(|e| AppError::io("cannot encode", "results.json", e))?;
    write(&options.out.join("results.json"), json.as_bytes())?;
    Ok(report)
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), AppError> {
    std::fs::write(path, bytes)
        .map_err(|e| AppError::io("cannot write", &path.display().to_string(), e))
}

fn summarise(results: &[Scored], models: &[BenchModel]) -> Vec<Summary> {
    let mut out = Vec::new();
    for &model in models {
        for set in [Set::Train, Set::Test] {
            let rows: Vec<&Scored> = results
                .iter()
                .filter(|r| r.model == model && r.set == set && single_pattern(&r.shape))
                .collect();
            if rows.is_empty() {
                continue;
            }
            let of = |f: &dyn Fn(&Scored) -> f64| {
                mean_sd(&rows.iter().map(|r| f(r)).collect::<Vec<_>>())
            };
            let of_optional = |f: &dyn Fn(&Scored) -> Option<f64>| {
                let v: Vec<f64> = rows.iter().filter_map(|r| f(r)).collect();
                (!v.is_empty()).then(|| mean_sd(&v))
            };
            out.push(Summary {
                model,
                set,
                shapes: rows.len(),
                velocity_rmse: of_optional(&|r| r.metrics.velocity_rmse),
                cosine_dissimilarity: of_optional(&|r| r.metrics.cosine_dissimilarity),
                dtwd: of(&|r| r.metrics.dtwd),
                sea: of(&|r| r.metrics.sea),
                final_distance: of(&|r| r.metrics.final_distance),
                position_rmse: of_optional(&|r| r.metrics.position_rmse),
            });
        }
    }
    out
}

fn optional(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| format!("{x}"))
}

pub fn csv(results: &[Scored]) -> String {
    let mut out = String::from(
        "shape,model,set,velocity_rmse,cosine_dissimilarity,dtwd,sea,final_distance,position_rmse,fit_seconds\n",
    );
    for r in results {
        let m = &r.metrics;
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{}",
            r.shape,
            r.model.id(),
            r.set.id(),
            optional(m.velocity_rmse),
            optional(m.cosine_dissimilarity),
            m.dtwd,
            m.sea,
            m.final_distance,
            optional(m.position_rmse),
            r.fit_seconds
        );
    }
    out
}

fn pm(v: (f64, f64), decimals: usize) -> String {
    format!("{:.*} ± {:.*}", decimals, v.0, decimals, v.1)
}

fn pm_optional(v: Option<(f64, f64)>, decimals: usize) -> String {
    v.map_or_else(|| "—".to_owned(), |v| pm(v, decimals))
}

pub fn markdown(report: &LasaReport) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# LASA benchmark ({} split)\n\nMean ± sd over the single-pattern shapes run. Protocol: {}\n",
        report.split.id(),
        report.protocol
    );
    for set in [Set::Train, Set::Test] {
        let rows: Vec<&Summary> = report.summary.iter().filter(|s| s.set == set).collect();
        if rows.is_empty() {
            continue;
        }
        let _ = writeln!(
            out,
            "## {} demos\n\n| model | shapes | velocity RMSE | cosine dissimilarity | DTWD | SEA | final distance | position RMSE |\n|---|---|---|---|---|---|---|---|",
            if set == Set::Train { "Fitted" } else { "Held-out" }
        );
        for s in rows {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                s.model.label(),
                s.shapes,
                pm_optional(s.velocity_rmse, 2),
                pm_optional(s.cosine_dissimilarity, 3),
                pm(s.dtwd, 0),
                pm(s.sea, 0),
                pm(s.final_distance, 3),
                pm_optional(s.position_rmse, 2),
            );
        }
        let published = if set == Set::Train {
            report.published_seds.train
        } else {
            report.published_seds.test
        };
        if report.split == Split::DsOpt {
            let _ = writeln!(
                out,
                "| SEDS, published (ds-opt) | 26 | {:.2} | {:.3} | {:.0} | — | — | — |",
                published[0], published[1], published[2]
            );
        }
        out.push('\n');
    }
    if report.split != Split::DsOpt {
        let _ = writeln!(
            out,
            "The published SEDS numbers (ds-opt: fitted demos 1–4 {:?}, held-out 5–7 {:?}) are on the `ds-opt` split; run `--split ds-opt` to compare.\n",
            report.published_seds.train, report.published_seds.test
        );
    }
    let _ = writeln!(
        out,
        "## Per shape\n\n| shape | model | set | velocity RMSE | cosine | DTWD | SEA | final | position RMSE | fit s |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let cell = |v: Option<f64>, d: usize| v.map_or_else(|| "—".to_owned(), |x| format!("{x:.d$}"));
    for r in &report.results {
        let m = &r.metrics;
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {:.0} | {:.0} | {:.3} | {} | {:.2} |",
            r.shape,
            r.model.label(),
            r.set.id(),
            cell(m.velocity_rmse, 2),
            cell(m.cosine_dissimilarity, 3),
            m.dtwd,
            m.sea,
            m.final_distance,
            cell(m.position_rmse, 2),
            r.fit_seconds
        );
    }
    for (shape, why) in &report.failures {
        let _ = writeln!(out, "\n**{shape} failed:** {why}");
    }
    out
}

/// The figures, painted with egui and rendered offscreen by the same wgpu
/// path as the studio's snapshots.
mod figures {
    use egui::{Color32, Pos2, Rect, Stroke, Vec2};
    use lfd_core::benchmark::{BenchModel, ShapeRun};
    use lfd_core::ds::DynamicalSystem;

    use crate::error::AppError;

    const CELL: f32 = 220.0;
    const COLUMNS: usize = 6;

    pub fn model_colour(model: BenchModel) -> Color32 {
        match model {
            BenchModel::Gmr => Color32::from_rgb(31, 119, 180),
            BenchModel::Dmp => Color32::from_rgb(255, 127, 14),
            BenchModel::DmpGmr => Color32::from_rgb(140, 86, 75),
            BenchModel::ProMp => Color32::from_rgb(148, 103, 189),
            BenchModel::Keyframes => Color32::from_rgb(188, 189, 34),
            BenchModel::Seds => Color32::from_rgb(44, 160, 44),
            BenchModel::SedsLikelihood => Color32::from_rgb(23, 190, 207),
            BenchModel::ClfDm => Color32::from_rgb(227, 119, 194),
            BenchModel::LpvDs => Color32::from_rgb(214, 39, 40),
        }
    }

    /// Maps data coordinates into a cell (equal scales, y up).
    struct Frame {
        lo: [f64; 2],
        scale: f64,
        origin: Pos2,
        height: f32,
    }

    impl Frame {
        fn new(lo: [f64; 2], hi: [f64; 2], cell: Rect) -> Self {
            let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
            let inner = cell.shrink(18.0);
            let scale = f64::from(inner.width().min(inner.height())) / span;
            let used = Vec2::new(
                ((hi[0] - lo[0]) * scale) as f32,
                ((hi[1] - lo[1]) * scale) as f32,
            );
            let origin = inner.center() - used / 2.0;
            Self {
                lo,
                scale,
                origin,
                height: used.y,
            }
        }

        fn at(&self, p: &[f64]) -> Pos2 {
            Pos2::new(
                self.origin.x + ((p[0] - self.lo[0]) * self.scale) as f32,
                self.origin.y + self.height - ((p[1] - self.lo[1]) * self.scale) as f32,
            )
        }
    }

    fn bounds(run: &ShapeRun, margin: f64) -> ([f64; 2], [f64; 2]) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for d in &run.demos {
            for p in d.points() {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        let pad = (hi[0] - lo[0]).max(hi[1] - lo[1]) * margin;
        ([lo[0] - pad, lo[1] - pad], [hi[0] + pad, hi[1] + pad])
    }

    fn polyline(
        painter: &egui::Painter,
        frame: &Frame,
        s: &lfd_core::trajectory::Stroke,
        stroke: Stroke,
    ) {
        let points: Vec<Pos2> = s.points().map(|p| frame.at(p)).collect();
        painter.add(egui::Shape::line(points, stroke));
    }

    fn columns(n: usize) -> usize {
        n.clamp(1, COLUMNS)
    }

    fn grid_size(n: usize) -> [u32; 2] {
        let rows = n.div_ceil(columns(n)).max(1);
        // Wide enough for the legend when few shapes run.
        let width = (columns(n) as f32 * CELL).max(900.0);
        [width as u32, (rows as f32 * CELL + 40.0) as u32]
    }

    /// A grid figure: the legend band, then each row of cells rendered on
    /// its own and stitched (a whole 30-shape figure at once would hold
    /// every row's mesh in memory together).
    fn grid(
        n: usize,
        legend: impl Fn(&egui::Painter) + 'static,
        cell: impl Fn(&egui::Painter, usize, Rect) + Clone + 'static,
    ) -> Result<image::RgbaImage, AppError> {
        let [width, height] = grid_size(n);
        let mut out =
            image::RgbaImage::from_pixel(width, height, image::Rgba([255, 255, 255, 255]));
        let band = render([width, 40], legend)?;
        image::imageops::overlay(&mut out, &band, 0, 0);
        let per_row = columns(n);
        for row in 0..n.div_ceil(per_row) {
            let cell = cell.clone();
            let image = render([width, CELL as u32], move |painter| {
                for column in 0..per_row {
                    let i = row * per_row + column;
                    if i < n {
                        let rect = Rect::from_min_size(
                            Pos2::new(column as f32 * CELL, 0.0),
                            Vec2::splat(CELL),
                        );
                        cell(painter, i, rect);
                    }
                }
            })?;
            image::imageops::overlay(
                &mut out,
                &image,
                0,
                40 + i64::from(row as u32) * CELL as i64,
            );
        }
        Ok(out)
    }

    fn render(
        size: [u32; 2],
        paint: impl FnMut(&egui::Painter) + 'static,
    ) -> Result<image::RgbaImage, AppError> {
        let mut paint = paint;
        let render_state = egui_kittest::wgpu::create_render_state(
            egui_kittest::wgpu::default_wgpu_setup(),
            eframe::egui_wgpu::RendererOptions::PREDICTABLE,
        );
        let mut harness = egui_kittest::Harness::builder()
            .with_size(Vec2::new(size[0] as f32, size[1] as f32))
            .renderer(egui_kittest::wgpu::WgpuTestRenderer::from_render_state(
                render_state,
            ))
            .build_ui(move |ui| {
                let painter = ui.painter().clone();
                painter.rect_filled(ui.max_rect().expand(8.0), 0.0, Color32::WHITE);
                paint(&painter);
            });
        harness.run_steps(2);
        harness
            .render()
            .map_err(|e| AppError::io("cannot render", "LASA figure", e))
    }

    fn legend(painter: &egui::Painter, models: &[BenchModel], title: &str) {
        let font = egui::FontId::proportional(14.0);
        painter.text(
            Pos2::new(8.0, 12.0),
            egui::Align2::LEFT_CENTER,
            title,
            font.clone(),
            Color32::BLACK,
        );
        let mut x = 8.0;
        painter.line_segment(
            [Pos2::new(x, 30.0), Pos2::new(x + 18.0, 30.0)],
            Stroke::new(3.0, Color32::from_gray(170)),
        );
        x += 22.0;
        let r = painter.text(
            Pos2::new(x, 30.0),
            egui::Align2::LEFT_CENTER,
            "demos",
            font.clone(),
            Color32::BLACK,
        );
        x = r.max.x + 14.0;
        for &m in models {
            painter.line_segment(
                [Pos2::new(x, 30.0), Pos2::new(x + 18.0, 30.0)],
                Stroke::new(2.0, model_colour(m)),
            );
            x += 22.0;
            let r = painter.text(
                Pos2::new(x, 30.0),
                egui::Align2::LEFT_CENTER,
                m.label(),
                font.clone(),
                Color32::BLACK,
            );
            x = r.max.x + 14.0;
        }
    }

    /// Every shape's fitted demos (grey) and each model's reproductions.
    pub fn shapes(runs: &[ShapeRun], models: &[BenchModel]) -> Result<image::RgbaImage, AppError> {
        let runs = std::sync::Arc::new(runs.to_vec());
        let models = models.to_vec();
        let n = runs.len();
        grid(
            n,
            move |painter| {
                legend(
                    painter,
                    &models,
                    "LASA: demos and every model's reproductions (from each demo's start)",
                );
            },
            move |painter, i, cell| {
                let run = &runs[i];
                let (lo, hi) = bounds(run, 0.05);
                let frame = Frame::new(lo, hi, cell);
                painter.with_clip_rect(cell).text(
                    cell.left_top() + Vec2::new(6.0, 8.0),
                    egui::Align2::LEFT_CENTER,
                    &run.shape,
                    egui::FontId::proportional(12.0),
                    Color32::BLACK,
                );
                let clipped = painter.with_clip_rect(cell.shrink(2.0));
                for d in &run.demos {
                    polyline(
                        &clipped,
                        &frame,
                        d,
                        Stroke::new(3.0, Color32::from_gray(190)),
                    );
                }
                for (model, reproductions) in &run.reproductions {
                    for r in reproductions {
                        polyline(&clipped, &frame, r, Stroke::new(1.0, model_colour(*model)));
                    }
                }
            },
        )
    }

    /// Each shape's field as streamlines coloured by speed (blue slow → red
    /// fast), the demos and the attractor; `None` when no DS ran.
    pub fn streamlines(runs: &[ShapeRun]) -> Result<Option<image::RgbaImage>, AppError> {
        let pick = |run: &ShapeRun| {
            run.fields
                .iter()
                .find(|(m, _)| *m == BenchModel::LpvDs)
                .or_else(|| run.fields.first())
                .cloned()
        };
        let Some((model, _)) = runs.iter().find_map(pick) else {
            return Ok(None);
        };
        let mut lines = Vec::new();
        for run in runs {
            let (lo, hi) = bounds(run, 0.15);
            let field = pick(run);
            let traced = match &field {
                Some((_, ds)) => lfd_core::ds::streamlines(ds, lo, hi, 14, 600)?,
                None => Vec::new(),
            };
            let attractor = field.map(|(_, ds)| ds.attractor().to_vec());
            lines.push((lo, hi, traced, attractor));
        }
        let shared = std::sync::Arc::new((runs.to_vec(), lines));
        let n = runs.len();
        let image = grid(
            n,
            move |painter| {
                legend(
                    painter,
                    &[model],
                    "LASA: the learned field's streamlines (colour: speed, blue slow, red fast)",
                );
            },
            move |painter, i, cell| {
                let (runs, lines) = &*shared;
                let run = &runs[i];
                let (lo, hi, traced, attractor) = &lines[i];
                let frame = Frame::new(*lo, *hi, cell);
                painter.text(
                    cell.left_top() + Vec2::new(6.0, 8.0),
                    egui::Align2::LEFT_CENTER,
                    &run.shape,
                    egui::FontId::proportional(12.0),
                    Color32::BLACK,
                );
                let clipped = painter.with_clip_rect(cell.shrink(2.0));
                let top = traced
                    .iter()
                    .flat_map(|l| l.speeds.iter().copied())
                    .fold(0.0_f64, f64::max)
                    .max(1e-12);
                // Pieces of 8 segments share a colour (an eighth of the
                // shapes to tessellate).
                for line in traced {
                    let n = line.points.len();
                    let mut from = 0;
                    while from + 1 < n {
                        let to = (from + 8).min(n - 1);
                        let speed =
                            line.speeds[from..=to].iter().sum::<f64>() / (to - from + 1) as f64;
                        clipped.add(egui::Shape::line(
                            line.points[from..=to].iter().map(|p| frame.at(p)).collect(),
                            Stroke::new(1.0, crate::paint::speed_colour((speed / top) as f32)),
                        ));
                        from = to;
                    }
                }
                for d in &run.demos {
                    polyline(
                        &clipped,
                        &frame,
                        d,
                        Stroke::new(2.0, Color32::from_black_alpha(110)),
                    );
                }
                if let Some(a) = attractor {
                    clipped.circle_filled(frame.at(a), 4.0, Color32::BLACK);
                }
            },
        )?;
        Ok(Some(image))
    }
}
