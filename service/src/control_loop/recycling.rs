//! tendond's global allocator: the system allocator, except that the control
//! thread keeps a few small freed blocks and hands them back to the next
//! request of the same layout.
//!
//! iceoryx2 0.10 makes one small reference-counted block for every loaned
//! sample (`ChunkMutSharedState::new` in `Publisher::loan_uninit`) and frees
//! it when the sample is sent; no public API avoids it. With this, the
//! control thread's steady state takes that block from its own stash: no
//! call into malloc, no lock, no page fault, in every cycle.

use std::alloc::{GlobalAlloc, Layout};
use std::cell::Cell;

/// Blocks kept per thread, and the largest size kept.
const SLOTS: usize = 4;
const MAX_SIZE: usize = 256;

#[derive(Clone, Copy)]
struct Slot {
    ptr: *mut u8,
    size: usize,
    align: usize,
}

const EMPTY: Slot = Slot {
    ptr: std::ptr::null_mut(),
    size: 0,
    align: 0,
};

thread_local! {
    static ENABLED: Cell<bool> = const { Cell::new(false) };
    static STASH: [Cell<Slot>; SLOTS] = const { [const { Cell::new(EMPTY) }; SLOTS] };
}

/// Wraps an allocator `A` (the system's in tendond) with the per-thread stash.
pub struct Recycling<A>(pub A);

/// Starts recycling on the calling thread (the control thread).
pub fn enable_on_this_thread() {
    ENABLED.with(|e| e.set(true));
}

/// Pauses recycling on the calling thread, keeping its stash for later.
#[cfg(test)]
pub fn pause_on_this_thread() {
    ENABLED.with(|e| e.set(false));
}

/// Stops recycling on the calling thread and returns its stash to `a`.
pub fn disable_on_this_thread<A: GlobalAlloc>(a: &Recycling<A>) {
    ENABLED.with(|e| e.set(false));
    STASH.with(|stash| {
        for slot in stash {
            let s = slot.replace(EMPTY);
            if !s.ptr.is_null() {
                // SAFETY: the block came from `a.0` with exactly this layout.
                #[allow(unsafe_code)]
                unsafe {
                    a.0.dealloc(s.ptr, Layout::from_size_align_unchecked(s.size, s.align));
                }
            }
        }
    });
}

fn enabled() -> bool {
    ENABLED.try_with(Cell::get).unwrap_or(false)
}

fn take(layout: Layout) -> Option<*mut u8> {
    STASH
        .try_with(|stash| {
            stash.iter().find_map(|slot| {
                let s = slot.get();
                (!s.ptr.is_null() && s.size == layout.size() && s.align == layout.align()).then(
                    || {
                        slot.set(EMPTY);
                        s.ptr
                    },
                )
            })
        })
        .ok()
        .flatten()
}

fn keep(ptr: *mut u8, layout: Layout) -> bool {
    STASH
        .try_with(|stash| {
            stash.iter().any(|slot| {
                let free = slot.get().ptr.is_null();
                if free {
                    slot.set(Slot {
                        ptr,
                        size: layout.size(),
                        align: layout.align(),
                    });
                }
                free
            })
        })
        .unwrap_or(false)
}

// SAFETY: every block handed out comes from `A` with the requested layout
// (a stashed block is reused only for an identical size and alignment), and
// every block is given back to `A` with the layout it was allocated with.
#[allow(unsafe_code)]
unsafe impl<A: GlobalAlloc> GlobalAlloc for Recycling<A> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() <= MAX_SIZE
            && enabled()
            && let Some(ptr) = take(layout)
        {
            return ptr;
        }
        unsafe { self.0.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if layout.size() <= MAX_SIZE && enabled() && keep(ptr, layout) {
            return;
        }
        unsafe { self.0.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        unsafe { self.0.realloc(ptr, layout, new_size) }
    }
}

#[cfg(not(test))]
#[global_allocator]
pub static GLOBAL: Recycling<std::alloc::System> = Recycling(std::alloc::System);
