//! Waiting for a condition with a deadline, instead of sleeping a guessed
//! time: a test ends as soon as what it waits for holds, and fails (rather
//! than hangs) when it never does.

use std::time::{Duration, Instant};

/// Polls `f` every 10 ms until it returns Some, or gives up after `timeout`.
pub fn eventually<T>(timeout: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let give_up = Instant::now() + timeout;
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if Instant::now() >= give_up {
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Whether `condition` holds within `timeout` (polled every 10 ms).
pub fn until(timeout: Duration, mut condition: impl FnMut() -> bool) -> bool {
    eventually(timeout, || condition().then_some(())).is_some()
}
