//! The browser: [`WebPlatform`] (the page's file picker, downloads, the JS
//! status hook) and the entry that starts the eframe web runner on the
//! page's canvas, shows a panic in the page instead of a silently blank
//! canvas, and exposes a small JS interface (status, files, benchmarks).

use std::cell::RefCell;

use wasm_bindgen::prelude::*;

use crate::error::AppError;
use crate::platform::{FileRequest, Notice, Platform, PlatformEvent};

thread_local! {
    /// The running app's context, to wake it when the page hands over a file.
    static CONTEXT: RefCell<Option<egui::Context>> = const { RefCell::new(None) };
    static STATUS: RefCell<String> = const { RefCell::new(String::new()) };
    /// What the page handed over (files picked) and messages, for the app.
    static OPENED: RefCell<Vec<PlatformEvent>> = const { RefCell::new(Vec::new()) };
    /// Each frame's CPU time (ms) since the page last read them.
    static FRAME_CPU_MS: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// The studio's status as JSON (demos, fit, timings, notice): the test hook.
#[wasm_bindgen]
pub fn lfd_status() -> String {
    STATUS.with(|s| s.borrow().clone())
}

/// Called by the page when the user picked a file in `#lfd-open`.
#[wasm_bindgen]
pub fn lfd_open_file(name: String, text: String) {
    // egui paints only on input; a file from the page is input too.
    push_event(PlatformEvent::Opened {
        name,
        bytes: text.into_bytes(),
    });
}

/// [`lfd_open_file`] with the file's bytes (`file.arrayBuffer()`): copied
/// into the module as they are, where a string would be re-encoded on the
/// page's thread (200 ms for a 1 000 × 1 000 session).
#[wasm_bindgen]
pub fn lfd_open_file_bytes(name: String, bytes: Vec<u8>) {
    push_event(PlatformEvent::Opened { name, bytes });
}

/// A large file arriving in parts.
struct Incoming {
    /// The number of the file begun last.
    number: u32,
    /// Its name and bytes so far, until it ends.
    file: Option<(String, Vec<u8>)>,
}

thread_local! {
    static INCOMING: RefCell<Incoming> = const { RefCell::new(Incoming { number: 0, file: None }) };
}

/// A large file's bytes in parts (the page passes 1 MiB a task, so frames
/// run between them): one copy of 19 MB into the module's memory, whose
/// fresh pages fault in as they are written, held the page's thread for
/// 55 ms (profiled). Returns the file's number for its parts; a file
/// begun since drops this one's parts.
#[wasm_bindgen]
pub fn lfd_open_file_begin(name: String, len: usize) -> u32 {
    INCOMING.with(|i| {
        let mut incoming = i.borrow_mut();
        incoming.number = incoming.number.wrapping_add(1);
        // Reserved if it can be (a length the memory cannot hold grows
        // as the parts come, as one copy would have).
        let mut bytes = Vec::new();
        let _ = bytes.try_reserve_exact(len);
        incoming.file = Some((name, bytes));
        incoming.number
    })
}

/// The next part of file `number`.
#[wasm_bindgen]
pub fn lfd_open_file_part(number: u32, part: &[u8]) {
    INCOMING.with(|i| {
        let mut incoming = i.borrow_mut();
        if incoming.number == number {
            if let Some((_, bytes)) = &mut incoming.file {
                bytes.extend_from_slice(part);
            }
        }
    });
}

/// File `number` is whole: opened as [`lfd_open_file_bytes`] would.
#[wasm_bindgen]
pub fn lfd_open_file_end(number: u32) {
    let whole = INCOMING.with(|i| {
        let mut incoming = i.borrow_mut();
        (incoming.number == number)
            .then(|| incoming.file.take())
            .flatten()
    });
    if let Some((name, bytes)) = whole {
        push_event(PlatformEvent::Opened { name, bytes });
    }
}

/// A command for the studio, as if typed in its command bar: what the
/// page's speech recogniser heard (`window.lfdStartSpeech` in index.html,
/// the Web Speech API), or a test's.
#[wasm_bindgen]
pub fn lfd_command(text: String) {
    push_event(PlatformEvent::Command(text));
}

/// A Policies-mode action from the page, as its buttons do (for browser
/// tests and page scripts): see `modes::policies::action`.
#[wasm_bindgen]
pub fn lfd_policy(action: String) {
    push_event(PlatformEvent::Policy(action));
}

/// An arm-view action (`teach`, `keep`, `discard`), as its buttons.
#[wasm_bindgen]
pub fn lfd_arm(action: String) {
    push_event(PlatformEvent::Arm(action));
}

/// A probe job for the browser test of the job worker: it finishes (or,
/// with `panic`, panics inside the worker); the outcome is the notice.
#[wasm_bindgen]
pub fn lfd_test_job(panic: bool) {
    push_event(PlatformEvent::ProbeJob { panic });
}

/// The Policies mode's learners (labels, in `Learner::all()` order).
#[wasm_bindgen]
pub fn lfd_learners() -> String {
    let labels: Vec<&str> = lfd_core::policy::Learner::all()
        .iter()
        .map(lfd_core::policy::Learner::label)
        .collect();
    serde_json::to_string(&labels).unwrap_or_default()
}

/// Chooses the Policies mode's learner `index` of [`lfd_learners`] (the
/// measurement scripts), as the side panel's selector does.
#[wasm_bindgen]
pub fn lfd_set_learner(index: usize) {
    push_event(PlatformEvent::SetLearner(index));
}

/// Shows SEDS (`true`) or LPV-DS in the DS view (the measurement scripts).
#[wasm_bindgen]
pub fn lfd_ds_method(seds: bool) {
    push_event(PlatformEvent::DsMethod { seds });
}

/// Hands `event` to the app and wakes it (egui paints only on input).
fn push_event(event: PlatformEvent) {
    OPENED.with(|o| o.borrow_mut().push(event));
    CONTEXT.with(|c| {
        if let Some(ctx) = c.borrow().as_ref() {
            ctx.request_repaint();
        }
    });
}

/// A message from the page (e.g. the speech recogniser's error).
#[wasm_bindgen]
pub fn lfd_notice(text: String, is_error: bool) {
    let notice = if is_error {
        Notice::error(text)
    } else {
        Notice::info(text)
    };
    push_event(PlatformEvent::Notice(notice));
}

/// Median time of `runs` full refits of the embedded sample session, as
/// JSON: compared with `lfd-studio bench-refit` natively.
#[wasm_bindgen]
pub fn lfd_bench_refit(runs: usize) -> String {
    crate::bench::refit_json(&crate::Session::sample(), runs)
}

/// Median times of the arm on the sample (IK along 1000 points, a whole arm
/// run), as JSON: compared with `lfd-studio bench-arm` natively.
#[wasm_bindgen]
pub fn lfd_bench_arm(runs: usize) -> String {
    crate::bench::arm_json(&crate::Session::sample(), runs)
}

/// The Policies mode's fits and a DAgger iteration on 5 000 pairs, as
/// JSON: compared with `lfd-studio bench-policy` natively.
#[wasm_bindgen]
pub fn lfd_bench_policy(runs: usize) -> String {
    crate::bench::policy_json(runs)
}

/// The CPU time of each frame since the last call, in milliseconds (the
/// app's update and tessellation; the GPU's part is not in it).
#[wasm_bindgen]
pub fn lfd_frame_cpu_ms() -> Vec<f32> {
    FRAME_CPU_MS.with(|f| std::mem::take(&mut *f.borrow_mut()))
}

/// Panics on purpose: the browser test checks that a panic is shown in the
/// page rather than leaving a blank canvas.
#[wasm_bindgen]
pub fn lfd_test_panic() {
    panic!("test panic requested from the page");
}

/// Runs one job (JSON in, JSON out): what `worker.js`, the page's job
/// worker, calls in its own instance of this module.
#[wasm_bindgen]
pub fn lfd_run_job(job: &[u8], on_progress: js_sys::Function) -> Vec<u8> {
    crate::jobs::run_bytes(job, move |fraction| {
        let _ = on_progress.call1(&JsValue::NULL, &fraction.into());
    })
}

/// What the worker sent back: the answer's bytes, or why there are none
/// (the worker could not load, or the job trapped).
enum WorkerAnswer {
    Bytes(Vec<u8>),
    Failed(String),
}

/// Jobs in a Web Worker running a second instance of the page's wasm
/// (`worker.js`; no shared memory, so no nightly `build-std`). One job at
/// a time; cancelling the running one terminates the worker (a fresh one
/// starts for the next job), so a cancelled fit really stops.
pub struct WorkerBackend {
    worker: Option<web_sys::Worker>,
    /// What to send next (the studio's jobs, then a fresh worker's warm-up).
    runner: crate::jobs::RunnerQueue,
    /// What the worker answered: the job, its JSON result, whether the
    /// worker died doing it.
    inbox: std::rc::Rc<RefCell<Vec<(crate::jobs::JobId, WorkerAnswer, bool)>>>,
    /// The progress the worker reported.
    progress: std::rc::Rc<RefCell<Vec<(crate::jobs::JobId, f64)>>>,
    on_message: Option<Closure<dyn FnMut(web_sys::MessageEvent)>>,
    ctx: egui::Context,
}

impl WorkerBackend {
    pub fn new(ctx: egui::Context) -> Self {
        Self {
            worker: None,
            runner: crate::jobs::RunnerQueue::default(),
            inbox: std::rc::Rc::default(),
            progress: std::rc::Rc::default(),
            on_message: None,
            ctx,
        }
    }

    /// The worker, started if there is none (it loads the page's own
    /// build: `window.lfdModule`, set by index.html).
    fn worker(&mut self) -> Result<&web_sys::Worker, String> {
        if self.worker.is_none() {
            let module = js_sys::Reflect::get(&js_sys::global(), &"lfdModule".into())
                .ok()
                .and_then(|m| m.as_string())
                .unwrap_or_else(|| "./lfd-studio.js".to_owned());
            let options = web_sys::WorkerOptions::new();
            options.set_type(web_sys::WorkerType::Module);
            let url = format!(
                "./worker.js?module={}",
                js_sys::encode_uri_component(&module)
            );
            let worker = web_sys::Worker::new_with_options(&url, &options)
                .map_err(|e| format!("the page cannot start its job worker: {e:?}"))?;
            // The page's compiled module (`window.lfdWasmModule`, set by
            // index.html), so the worker instantiates it without compiling
            // 13 MB of wasm again — on two cores that compile ran beside
            // the page's frames after every cancelled job's fresh worker.
            // A worker that gets none fetches and compiles as before.
            if let Ok(wasm) = js_sys::Reflect::get(&js_sys::global(), &"lfdWasmModule".into()) {
                if wasm.is_object() {
                    let init = js_sys::Object::new();
                    let _ = js_sys::Reflect::set(&init, &"wasm".into(), &wasm);
                    let _ = worker.post_message(&init);
                }
            }
            let inbox = self.inbox.clone();
            let progress = self.progress.clone();
            let ctx = self.ctx.clone();
            let on_message = Closure::<dyn FnMut(web_sys::MessageEvent)>::new(
                move |event: web_sys::MessageEvent| {
                    let data = event.data();
                    let field = |name: &str| js_sys::Reflect::get(&data, &name.into()).ok();
                    let id = field("id").and_then(|v| v.as_f64()).unwrap_or(0.0) as u64;
                    if let Some(fraction) = field("progress").and_then(|v| v.as_f64()) {
                        progress.borrow_mut().push((id, fraction));
                        ctx.request_repaint();
                        return;
                    }
                    let out = match field("error").and_then(|v| v.as_string()) {
                        Some(e) => WorkerAnswer::Failed(e),
                        None => WorkerAnswer::Bytes(
                            field("out")
                                .map(|v| js_sys::Uint8Array::new(&v).to_vec())
                                .unwrap_or_default(),
                        ),
                    };
                    let dead = field("dead").and_then(|v| v.as_bool()).unwrap_or(false);
                    inbox.borrow_mut().push((id, out, dead));
                    ctx.request_repaint();
                },
            );
            worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
            self.on_message = Some(on_message);
            self.worker = Some(worker);
        }
        self.worker.as_ref().ok_or_else(|| "no worker".to_owned())
    }

    fn drop_worker(&mut self) {
        if let Some(w) = self.worker.take() {
            w.terminate();
        }
        self.on_message = None;
        self.runner.runner_dropped();
    }

    /// [`Self::pump`], a job that could not be sent answering as failed on
    /// the next poll.
    fn pump_to_inbox(&mut self) {
        let mut failed = Vec::new();
        self.pump(&mut failed);
        self.inbox
            .borrow_mut()
            .extend(failed.into_iter().filter_map(|e| match e {
                crate::jobs::JobEvent::Done { id, result } => Some((
                    id,
                    WorkerAnswer::Failed(result.err().unwrap_or_default()),
                    false,
                )),
                crate::jobs::JobEvent::Progress { .. } => None,
            }));
    }

    /// Sends the next job when the worker is free ([`RunnerQueue::next_to_send`]:
    /// after a cancel the next worker is warm before it is needed).
    ///
    /// [`RunnerQueue::next_to_send`]: crate::jobs::RunnerQueue::next_to_send
    fn pump(&mut self, failed: &mut Vec<crate::jobs::JobEvent>) {
        let Some((id, job)) = self.runner.next_to_send() else {
            return;
        };
        let message = js_sys::Object::new();
        let bytes = match crate::jobs::encode(&job) {
            Ok(bytes) => bytes,
            Err(e) => {
                self.runner.not_sent();
                failed.push(crate::jobs::JobEvent::Done { id, result: Err(e) });
                return;
            }
        };
        let sent = self.worker().and_then(|w| {
            let array = js_sys::Uint8Array::from(bytes.as_slice());
            let _ = js_sys::Reflect::set(&message, &"id".into(), &(id as f64).into());
            let _ = js_sys::Reflect::set(&message, &"job".into(), &array);
            // Transferred, not copied again by the structured clone.
            w.post_message_with_transfer(&message, &js_sys::Array::of1(&array.buffer()))
                .map_err(|e| format!("the job worker refused the job: {e:?}"))
        });
        if let Err(e) = sent {
            self.runner.not_sent();
            failed.push(crate::jobs::JobEvent::Done { id, result: Err(e) });
        }
    }
}

impl crate::jobs::JobBackend for WorkerBackend {
    fn start(&mut self, id: crate::jobs::JobId, job: crate::jobs::Job) {
        self.runner.push(id, job);
        self.pump_to_inbox();
    }

    fn cancel(&mut self, id: crate::jobs::JobId) {
        if self.runner.cancel(id) {
            self.drop_worker();
        }
    }

    fn poll(&mut self) -> Vec<crate::jobs::JobEvent> {
        let answers = std::mem::take(&mut *self.inbox.borrow_mut());
        let mut events: Vec<crate::jobs::JobEvent> =
            std::mem::take(&mut *self.progress.borrow_mut())
                .into_iter()
                .map(|(id, fraction)| crate::jobs::JobEvent::Progress { id, fraction })
                .collect();
        // A warm-up job's progress is nobody's.
        events.retain(|e| {
            !matches!(e, crate::jobs::JobEvent::Progress { id, .. } if *id == crate::jobs::WARM_UP_ID)
        });
        for (id, out, dead) in answers {
            let studios = self.runner.answered(id, dead);
            if dead {
                self.drop_worker();
            }
            let result = match out {
                WorkerAnswer::Bytes(bytes) => {
                    crate::jobs::decode::<Result<crate::jobs::JobOutput, String>>(&bytes)
                        .unwrap_or_else(Err)
                }
                WorkerAnswer::Failed(e) => Err(e),
            };
            // A warm-up's answer is decoded all the same (the page's side
            // of an answer warms up too), then dropped.
            if studios {
                events.push(crate::jobs::JobEvent::Done { id, result });
            }
        }
        self.pump(&mut events);
        events
    }

    fn is_background(&self) -> bool {
        true
    }

    fn warm_up(&mut self, jobs: Vec<crate::jobs::Job>) {
        self.runner.set_warm_up(jobs);
        self.pump_to_inbox();
    }

    fn warm_up_progress(&self) -> (usize, usize) {
        self.runner.warm_up_progress()
    }
}

/// The page as the app's platform.
pub struct WebPlatform;

impl Platform for WebPlatform {
    fn warms_up_compiler(&self) -> bool {
        true
    }

    fn job_backend(&self, ctx: &egui::Context) -> Option<Box<dyn crate::jobs::JobBackend>> {
        Some(Box::new(WorkerBackend::new(ctx.clone())))
    }

    fn pick_file(&mut self, request: FileRequest) {
        pick_file(match request {
            FileRequest::ImportCsv => ".csv,text/csv",
            _ => ".json,application/json",
        });
    }

    fn offer_file(&mut self, request: FileRequest, name: &str, bytes: Vec<u8>) {
        let notice = match download(name, request.mime(), &bytes) {
            Ok(()) => Notice::info(format!("downloaded {name}")),
            Err(e) => Notice::error(AppError::io("cannot download", name, e).to_string()),
        };
        OPENED.with(|o| o.borrow_mut().push(PlatformEvent::Notice(notice)));
    }

    fn take_events(&mut self) -> Vec<PlatformEvent> {
        OPENED.with(|o| std::mem::take(&mut *o.borrow_mut()))
    }

    fn publish_status(&mut self, status_json: String) {
        STATUS.with(|s| *s.borrow_mut() = status_json);
    }

    fn record_frame_cpu(&mut self, seconds: f32) {
        FRAME_CPU_MS.with(|f| {
            let mut frames = f.borrow_mut();
            // Bounded when nobody reads them.
            if frames.len() >= 100_000 {
                frames.clear();
            }
            frames.push(seconds * 1e3);
        });
    }

    /// Straight into `localStorage`, whose `setItem` reports a full or
    /// disabled storage (eframe's storage would drop the error); the last
    /// good autosave is kept as `<key>.previous` first.
    fn autosave(&mut self, key: &str, text: &str) -> Option<Result<(), AppError>> {
        let failed = AppError::Storage;
        let storage = match web_sys::window().map(|w| w.local_storage()) {
            Some(Ok(Some(storage))) => storage,
            _ => return Some(Err(failed("no local storage".into()))),
        };
        if let Ok(Some(previous)) = storage.get_item(key) {
            let _ = storage.set_item(&format!("{key}.previous"), &previous);
        }
        Some(storage.set_item(key, text).map_err(|e| {
            // The exception's name (`QuotaExceededError`, `SecurityError`),
            // not its stack.
            let name = js_sys::Reflect::get(&e, &JsValue::from_str("name"))
                .ok()
                .and_then(|n| n.as_string());
            failed(name.unwrap_or_else(|| "storage error".into()))
        }))
    }

    fn location_fragment(&self) -> Option<String> {
        web_sys::window()
            .and_then(|w| w.location().hash().ok())
            .filter(|h| !h.is_empty())
    }

    fn page_url(&self) -> Option<String> {
        let location = web_sys::window()?.location();
        Some(format!(
            "{}{}{}",
            location.origin().ok()?,
            location.pathname().ok()?,
            location.search().ok().unwrap_or_default()
        ))
    }

    fn clear_fragment(&mut self) {
        if let Some(w) = web_sys::window() {
            let _ = w.location().set_hash("");
        }
    }

    /// The page's `window.lfdStartSpeech()` starts the browser's speech
    /// recogniser (the result comes back through [`lfd_command`]); it
    /// returns false where the browser has no Web Speech API.
    fn start_speech(&mut self) -> Result<(), AppError> {
        let window = web_sys::window().ok_or(AppError::Unavailable("no window"))?;
        let start = js_sys::Reflect::get(&window, &JsValue::from_str("lfdStartSpeech"))
            .ok()
            .and_then(|f| f.dyn_into::<js_sys::Function>().ok())
            .ok_or(AppError::Unavailable("the page has no speech hook"))?;
        match start.call0(&window) {
            Ok(v) if v.as_bool() == Some(true) => Ok(()),
            _ => Err(AppError::Unavailable(
                "this browser has no speech recognition (Web Speech API): type the command instead",
            )),
        }
    }

    /// Nothing over the app: the page has its own file picker (dropped
    /// files are read asynchronously in a browser; the picker covers it).
    fn ui(&mut self, _ctx: &egui::Context) {}
}

fn document() -> Option<web_sys::Document> {
    web_sys::window()?.document()
}

/// Opens the page's file picker (`<input id="lfd-open" type="file">`).
fn pick_file(accept: &str) {
    let input = document()
        .and_then(|d| d.get_element_by_id("lfd-open"))
        .and_then(|e| e.dyn_into::<web_sys::HtmlInputElement>().ok());
    if let Some(input) = input {
        input.set_accept(accept);
        input.set_value("");
        input.click();
    }
}

/// Offers `bytes` as a download named `name`.
fn download(name: &str, mime: &str, bytes: &[u8]) -> Result<(), AppError> {
    let err = |e: JsValue| AppError::Browser(format!("{e:?}"));
    let array = js_sys::Uint8Array::from(bytes);
    let parts = js_sys::Array::of1(&array);
    let options = web_sys::BlobPropertyBag::new();
    options.set_type(mime);
    let blob =
        web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options).map_err(err)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(err)?;
    let document = document().ok_or(AppError::Unavailable("no document"))?;
    let anchor: web_sys::HtmlAnchorElement = document
        .create_element("a")
        .map_err(err)?
        .dyn_into()
        .map_err(|_| AppError::Unavailable("not an anchor"))?;
    anchor.set_href(&url);
    anchor.set_download(name);
    anchor.click();
    web_sys::Url::revoke_object_url(&url).map_err(err)
}

/// Shows `message` in the page's `#lfd-message` box.
fn show_message(message: &str, is_error: bool) {
    if let Some(el) = document().and_then(|d| d.get_element_by_id("lfd-message")) {
        el.set_text_content(Some(message));
        let _ = el.set_attribute("class", if is_error { "error" } else { "" });
        let _ = el.set_attribute(
            "style",
            if message.is_empty() {
                "display:none"
            } else {
                ""
            },
        );
    }
}

/// Starts the studio on `<canvas id="lfd-canvas">`.
pub async fn start() {
    // Our hook runs inside eframe's (which chains to the previous hook): the
    // panic goes to the console and into the page.
    std::panic::set_hook(Box::new(|info| {
        console_error_panic_hook::hook(info);
        show_message(
            &format!("lfd-studio crashed: {info}. Reload the page; your last session is kept in this browser's storage."),
            true,
        );
    }));
    let _ = eframe::WebLogger::init(log::LevelFilter::Warn);
    let Some(canvas) = document()
        .and_then(|d| d.get_element_by_id("lfd-canvas"))
        .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
    else {
        show_message(
            "lfd-studio: no <canvas id=\"lfd-canvas\"> in the page",
            true,
        );
        return;
    };
    // `?blank`: a first start (nothing autosaved) opens an empty session
    // instead of the sample.
    let blank = web_sys::window()
        .and_then(|w| w.location().search().ok())
        .is_some_and(|q| q.contains("blank"));
    let runner = eframe::WebRunner::new();
    let started = runner
        .start(
            canvas,
            // No dithering, as in the headless renderer: the studio's flat
            // colours do not band, and on a software GPU the noise is a
            // per-pixel cost (it is a shader constant, vendor/egui-wgpu).
            eframe::WebOptions {
                dithering: false,
                ..Default::default()
            },
            Box::new(move |cc| {
                CONTEXT.with(|c| *c.borrow_mut() = Some(cc.egui_ctx.clone()));
                Ok(Box::new(crate::app::StudioApp::new(
                    cc,
                    Box::new(WebPlatform),
                    blank,
                )))
            }),
        )
        .await;
    match started {
        Ok(()) => show_message("", false),
        Err(e) => show_message(&format!("lfd-studio could not start: {e:?}"), true),
    }
}
