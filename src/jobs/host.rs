//! What a host that runs respmap in-process (the Python module) sees of a running job and
//! how it stops one: a points-done counter the run advances ([`advance`]) and a stop request
//! ([`stop`]) that every point and every optimiser evaluation checks, so that a run stops
//! within one point's time, returns [`crate::error::Error::Interrupted`] and leaves its
//! temporary files removed (they are dropped unrenamed). Process-wide: one host run at a time.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);
static DONE: AtomicU64 = AtomicU64::new(0);

/// Asks the running job to stop.
pub fn stop() {
    STOP.store(true, Ordering::Relaxed);
}

/// Whether a stop was asked.
pub fn stopping() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Clears the stop request and the counter before a new run.
pub fn reset() {
    STOP.store(false, Ordering::Relaxed);
    DONE.store(0, Ordering::Relaxed);
}

/// Sets the points done so far.
pub fn advance(done: u64) {
    DONE.store(done, Ordering::Relaxed);
}

/// The points done so far.
pub fn done() -> u64 {
    DONE.load(Ordering::Relaxed)
}

/// `Err(Interrupted)` once a stop was asked.
pub fn check() -> crate::error::Result<()> {
    if stopping() {
        Err(crate::error::Error::Interrupted)
    } else {
        Ok(())
    }
}
