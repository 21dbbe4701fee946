//! Seconds from an arbitrary origin: `Instant` natively, `performance.now()`
//! in the browser (where `std::time::Instant` does not exist) — the page's
//! or, in the job worker, the worker's own (there is no window there).

/// The clock, in seconds.
pub fn clock() -> f64 {
    #[cfg(target_arch = "wasm32")]
    {
        use wasm_bindgen::JsCast as _;
        thread_local! {
            static PERFORMANCE: Option<web_sys::Performance> =
                js_sys::Reflect::get(&js_sys::global(), &"performance".into())
                    .ok()
                    .and_then(|p| p.dyn_into::<web_sys::Performance>().ok());
        }
        PERFORMANCE.with(|p| p.as_ref().map_or(0.0, |p| p.now() / 1000.0))
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        use std::sync::OnceLock;
        static START: OnceLock<std::time::Instant> = OnceLock::new();
        START
            .get_or_init(std::time::Instant::now)
            .elapsed()
            .as_secs_f64()
    }
}
