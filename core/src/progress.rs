//! Progress and cancel for the long fits, without a parameter threaded
//! through every signature: whoever runs a fit (the app's job thread, its
//! Web Worker) installs an [`Observer`] for the current thread with
//! [`observe`], and the long loops (EM's iterations, SEDS's, a learner's
//! epochs, a lap's steps) call [`report`] with how far they are. `report`
//! answers [`Error::Cancelled`] once the observer says the work is not
//! wanted, and the loop returns it: a cancelled fit stops within one
//! iteration instead of running to its end unheard.
//!
//! A fit made of stages reports each in its share of the whole with
//! [`stage`] (a refit: alignment, then EM, then GMR). Without an observer
//! `report` is one thread-local read and never fails.

use std::cell::RefCell;
use std::rc::Rc;

use crate::error::{Error, Result};

/// What watches a fit: told how far it is, asked whether to go on.
pub trait Observer {
    /// `fraction` of the whole work is done (0…1, never going back).
    fn progress(&self, fraction: f64);
    /// Whether the work should stop now.
    fn cancelled(&self) -> bool;
}

struct Watch {
    observer: Rc<dyn Observer>,
    /// The part of the whole the current stage maps 0…1 onto.
    lo: f64,
    hi: f64,
    /// The most reported so far (progress never goes back).
    reached: f64,
}

thread_local! {
    static WATCH: RefCell<Option<Watch>> = const { RefCell::new(None) };
}

/// Runs `work` with `observer` watching it on this thread (the one before,
/// if any, is restored afterwards).
pub fn observe<R>(observer: Rc<dyn Observer>, work: impl FnOnce() -> R) -> R {
    let before = WATCH.with(|w| {
        w.borrow_mut().replace(Watch {
            observer,
            lo: 0.0,
            hi: 1.0,
            reached: 0.0,
        })
    });
    let result = work();
    WATCH.with(|w| *w.borrow_mut() = before);
    result
}

/// The current stage is `fraction` done (clamped to 0…1): tells the
/// observer, and answers [`Error::Cancelled`] when it wants the work to stop.
pub fn report(fraction: f64) -> Result<()> {
    let watched = WATCH.with(|w| {
        let mut w = w.borrow_mut();
        let watch = w.as_mut()?;
        let f = if fraction.is_finite() {
            fraction.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let whole = watch.lo + (watch.hi - watch.lo) * f;
        watch.reached = watch.reached.max(whole);
        Some((watch.observer.clone(), watch.reached))
    });
    let Some((observer, reached)) = watched else {
        return Ok(());
    };
    observer.progress(reached);
    if observer.cancelled() {
        Err(Error::Cancelled)
    } else {
        Ok(())
    }
}

/// Runs `work` as the part `lo…hi` (fractions of the current stage) of the
/// work: its reports of 0…1 are mapped onto that part.
pub fn stage<R>(lo: f64, hi: f64, work: impl FnOnce() -> R) -> R {
    let outer = WATCH.with(|w| {
        let mut w = w.borrow_mut();
        let watch = w.as_mut()?;
        let outer = (watch.lo, watch.hi);
        let span = outer.1 - outer.0;
        watch.lo = outer.0 + span * lo.clamp(0.0, 1.0);
        watch.hi = outer.0 + span * hi.clamp(lo.clamp(0.0, 1.0), 1.0);
        Some(outer)
    });
    let result = work();
    if let Some((lo, hi)) = outer {
        WATCH.with(|w| {
            if let Some(watch) = w.borrow_mut().as_mut() {
                watch.lo = lo;
                watch.hi = hi;
            }
        });
    }
    result
}

/// [`Error::Cancelled`] when the observer wants the work to stop (for a
/// loop that cannot return an error: it stops, and its caller checks).
pub fn check() -> Result<()> {
    let observer = WATCH.with(|w| w.borrow().as_ref().map(|w| w.observer.clone()));
    match observer {
        Some(o) if o.cancelled() => Err(Error::Cancelled),
        _ => Ok(()),
    }
}

/// Whether an observer is watching this thread (a loop can skip computing
/// its fraction otherwise).
pub fn watched() -> bool {
    WATCH.with(|w| w.borrow().is_some())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    #[derive(Default)]
    struct Recorder {
        seen: RefCell<Vec<f64>>,
        stop_after: Cell<Option<usize>>,
    }

    impl Observer for Recorder {
        fn progress(&self, fraction: f64) {
            self.seen.borrow_mut().push(fraction);
        }
        fn cancelled(&self) -> bool {
            self.stop_after
                .get()
                .is_some_and(|n| self.seen.borrow().len() >= n)
        }
    }

    #[test]
    fn unwatched_reports_are_free_and_never_fail() {
        assert!(!watched());
        assert_eq!(report(0.5), Ok(()));
    }

    #[test]
    fn stages_map_onto_their_share_and_progress_never_goes_back() {
        let recorder = Rc::new(Recorder::default());
        observe(recorder.clone(), || {
            stage(0.0, 0.25, || {
                report(0.0).ok();
                report(1.0).ok();
            });
            stage(0.25, 1.0, || {
                report(0.5).ok();
                // A nested stage inside the second: its half is 0.25…0.625.
                stage(0.0, 0.5, || report(0.5).ok());
                report(1.0).ok();
            });
        });
        let seen = recorder.seen.borrow().clone();
        // 0.25 + 0.75 × 0.5 = 0.625; the nested half-way point 0.25 +
        // 0.375 × 0.5 = 0.4375 is behind it, so 0.625 is repeated.
        assert_eq!(seen, vec![0.0, 0.25, 0.625, 0.625, 1.0]);
        assert!(!watched(), "the observer is removed afterwards");
    }

    #[test]
    fn a_cancelled_observer_stops_the_loop() {
        let recorder = Rc::new(Recorder::default());
        recorder.stop_after.set(Some(3));
        let mut iterations = 0;
        let result = observe(recorder.clone(), || -> Result<()> {
            for i in 0..100 {
                iterations += 1;
                report(f64::from(i) / 100.0)?;
            }
            Ok(())
        });
        assert_eq!(result, Err(Error::Cancelled));
        assert_eq!(iterations, 3);
    }
}
