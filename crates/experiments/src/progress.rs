//! Progress reporting from inside a run, without coupling experiments to a terminal.
//!
//! A runner (the `report` command) installs a sink for the current thread with
//! [`with_sink`]; experiment code calls [`report`] with the fraction done. Without a sink,
//! `report` does nothing.

use std::cell::RefCell;

type Sink = Box<dyn Fn(f64)>;

thread_local! {
    static SINK: RefCell<Option<Sink>> = const { RefCell::new(None) };
}

/// Run `f` with `sink` receiving progress fractions (0..=1) reported on this thread.
pub fn with_sink<R>(sink: impl Fn(f64) + 'static, f: impl FnOnce() -> R) -> R {
    SINK.with(|s| *s.borrow_mut() = Some(Box::new(sink)));
    let r = f();
    SINK.with(|s| *s.borrow_mut() = None);
    r
}

/// Report the fraction of the current run that is done.
pub fn report(fraction: f64) {
    SINK.with(|s| {
        if let Some(sink) = s.borrow().as_ref() {
            sink(fraction.clamp(0.0, 1.0));
        }
    });
}
