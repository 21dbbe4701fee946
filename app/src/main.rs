//! `lfd-studio`: the native window, the headless renderer, and (on wasm32)
//! the web entry, which wasm-bindgen runs as the binary's `main`.

#[cfg(not(target_arch = "wasm32"))]
mod native {
    use std::path::PathBuf;

    use clap::{Parser, Subcommand};
    use lfd_studio::{Session, StudioApp, View};

    #[derive(Parser)]
    #[command(
        name = "lfd-studio",
        about = "Learning from demonstration: draw, align (DTW), fit (GMM/GMR)."
    )]
    struct Cli {
        #[command(subcommand)]
        command: Option<Command>,
    }

    #[derive(Subcommand)]
    enum Command {
        /// Render a view of a session offscreen (wgpu, no window) to a PNG.
        Render {
            /// Session JSON file (`-` or omitted: the embedded sample).
            session: Option<PathBuf>,
            /// demos | gmm | gmr | dtw | time | model | dmp | compare | arm | joints
            #[arg(long, default_value = "gmr")]
            view: String,
            #[arg(long)]
            out: PathBuf,
            /// Image size in pixels, `WIDTHxHEIGHT`.
            #[arg(long, default_value = "800x600")]
            size: String,
        },
        /// Time full refits of a session (median of RUNS), printed as JSON.
        BenchRefit {
            /// Session JSON file (omitted: the embedded sample).
            session: Option<PathBuf>,
            #[arg(long, default_value_t = 50)]
            runs: usize,
        },
        /// Time the arm on a session's selected model (IK along 1000 points,
        /// a whole arm run with ILC; median of RUNS), printed as JSON.
        BenchArm {
            /// Session JSON file (omitted: the embedded sample).
            session: Option<PathBuf>,
            #[arg(long, default_value_t = 20)]
            runs: usize,
        },
    }

    fn load(session: Option<PathBuf>) -> Result<Session, String> {
        match session.filter(|p| p.as_os_str() != "-") {
            Some(path) => {
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                Session::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))
            }
            None => Ok(Session::sample()),
        }
    }

    fn parse_size(s: &str) -> Result<[u32; 2], String> {
        let (w, h) = s
            .split_once('x')
            .ok_or(format!("--size {s}: expected WIDTHxHEIGHT"))?;
        let parse = |v: &str| -> Result<u32, String> {
            v.parse::<u32>()
                .ok()
                .filter(|n| (16..=8192).contains(n))
                .ok_or(format!("--size {s}: sides must be 16…8192 pixels"))
        };
        Ok([parse(w)?, parse(h)?])
    }

    fn render(
        session: Option<PathBuf>,
        view: &str,
        out: &PathBuf,
        size: &str,
    ) -> Result<(), String> {
        let view = View::from_name(view).ok_or(format!(
            "unknown view `{view}` (demos, gmm, gmr, dtw, time, model, dmp, compare)"
        ))?;
        let size = parse_size(size)?;
        let session = match session.filter(|p| p.as_os_str() != "-") {
            Some(path) => {
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                Session::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))?
            }
            None => Session::sample(),
        };
        let image = lfd_studio::render::render_view(session, view, size)?;
        image
            .save(out)
            .map_err(|e| format!("{}: {e}", out.display()))?;
        println!(
            "wrote {} ({}x{})",
            out.display(),
            image.width(),
            image.height()
        );
        Ok(())
    }

    pub fn main() {
        // wgpu reports every backend it could not start (e.g. EGL without a
        // GPU) as an error even when another one works: keep those quiet.
        env_logger::Builder::from_env(
            env_logger::Env::default()
                .default_filter_or("warn,wgpu_hal=off,wgpu_core=error,egui_wgpu=error"),
        )
        .init();
        let cli = Cli::parse();
        let result = match cli.command {
            Some(Command::Render {
                session,
                view,
                out,
                size,
            }) => render(session, &view, &out, &size),
            Some(Command::BenchRefit { session, runs }) => load(session).map(|s| {
                println!("{}", lfd_studio::fit::benchmark_refit_json(&s, runs));
            }),
            Some(Command::BenchArm { session, runs }) => load(session).map(|s| {
                println!("{}", lfd_studio::arm_view::benchmark_arm_json(&s, runs));
            }),
            None => eframe::run_native(
                "lfd-studio",
                eframe::NativeOptions {
                    viewport: egui::ViewportBuilder::default().with_inner_size([1200.0, 800.0]),
                    ..Default::default()
                },
                Box::new(|cc| Ok(Box::new(StudioApp::new(cc)))),
            )
            .map_err(|e| e.to_string()),
        };
        if let Err(e) = result {
            eprintln!("lfd-studio: {e}");
            std::process::exit(1);
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    native::main();
}

#[cfg(target_arch = "wasm32")]
fn main() {
    wasm_bindgen_futures::spawn_local(lfd_studio::web::start());
}
