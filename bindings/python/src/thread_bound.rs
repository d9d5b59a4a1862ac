//! A value that only the thread which made it may touch.
//!
//! iceoryx2's ports cannot move between threads, but a Python object can be
//! used from any thread. PyO3's `unsendable` classes check the thread with a
//! panic, which Python sees as `PanicException` (not an `Exception`); this
//! wrapper checks it with a `Result`, so that the binding raises a plain
//! `RuntimeError`, and leaks the value rather than drop it on a foreign
//! thread.

use std::mem::ManuallyDrop;
use std::thread::{self, ThreadId};

/// Used from a thread other than the one that made the value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WrongThread;

pub struct ThreadBound<T> {
    owner: ThreadId,
    value: ManuallyDrop<T>,
}

// SAFETY: the value is reached only through `get`/`get_mut`, which return it
// on the owner thread alone, and dropped only there (else leaked), so it is
// never used, shared or dropped anywhere else, whatever moves the wrapper.
#[allow(unsafe_code)]
unsafe impl<T> Send for ThreadBound<T> {}
// SAFETY: as above: `&ThreadBound<T>` on another thread yields no `&T`.
#[allow(unsafe_code)]
unsafe impl<T> Sync for ThreadBound<T> {}

impl<T> ThreadBound<T> {
    /// Bound to the calling thread.
    pub fn new(value: T) -> Self {
        Self {
            owner: thread::current().id(),
            value: ManuallyDrop::new(value),
        }
    }

    pub fn is_owner(&self) -> bool {
        thread::current().id() == self.owner
    }

    pub fn get(&self) -> Result<&T, WrongThread> {
        if self.is_owner() {
            Ok(&self.value)
        } else {
            Err(WrongThread)
        }
    }

    pub fn get_mut(&mut self) -> Result<&mut T, WrongThread> {
        if self.is_owner() {
            Ok(&mut self.value)
        } else {
            Err(WrongThread)
        }
    }
}

impl<T> Drop for ThreadBound<T> {
    /// Drops the value on its owner thread; on another one (a Python object
    /// collected elsewhere) it is leaked: its iceoryx2 node is then left to
    /// the next process's dead-node cleanup, which is safe, where a drop on
    /// the wrong thread would not be.
    fn drop(&mut self) {
        if self.is_owner() {
            // SAFETY: dropped once, here; `value` is never touched again.
            #[allow(unsafe_code)]
            unsafe {
                ManuallyDrop::drop(&mut self.value)
            }
        }
    }
}
