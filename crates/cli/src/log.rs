//! `--quiet` / `--verbose`: how much the commands say on stderr. Errors are always printed;
//! `info` lines (progress, files written, timings) unless `--quiet`; `debug` lines only with
//! `--verbose`. Results go to stdout and are never suppressed.

use std::sync::atomic::{AtomicU8, Ordering};

static LEVEL: AtomicU8 = AtomicU8::new(1);

/// Set the level: 0 quiet, 1 normal, 2 verbose.
pub fn set_level(level: u8) {
    LEVEL.store(level, Ordering::Relaxed);
}

/// Whether `info` lines are shown.
pub fn info_enabled() -> bool {
    LEVEL.load(Ordering::Relaxed) >= 1
}

/// Whether `debug` lines are shown.
pub fn debug_enabled() -> bool {
    LEVEL.load(Ordering::Relaxed) >= 2
}

/// Print an informational line on stderr unless `--quiet`.
macro_rules! info {
    ($($t:tt)*) => {
        if $crate::log::info_enabled() {
            eprintln!($($t)*);
        }
    };
}

/// Print a detail line on stderr with `--verbose`.
macro_rules! debug {
    ($($t:tt)*) => {
        if $crate::log::debug_enabled() {
            eprintln!($($t)*);
        }
    };
}
