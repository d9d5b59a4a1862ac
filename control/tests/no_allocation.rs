//! An update allocates nothing once the controller is built: the real-time
//! loop of tendond calls it between a wake-up and a publish.
//!
//! With the Riccati QP solver (the default) that holds for the NMPC too. One
//! exception we cannot remove sits in the Clarabel backend: Clarabel 0.11
//! keeps its internal timers in hash maps that it clears and refills on every
//! solve (`timeit!` is not optional), which costs one or two small
//! allocations per QP solve; `qp_solver = "clarabel"` is allowed exactly that.

mod common;

use control::{Controller, ControllerConfig, ControllerKind, QpSolver};
use model::{HalfSine, Model, Params};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn updates_allocate_nothing_but_clarabels_timers() {
    let params = Params::default();
    let plant = Model::new(&params);
    let excitation = HalfSine::new(1.0, 0.75);
    let mut clarabel = ControllerConfig::default();
    clarabel.nmpc.qp_solver = QpSolver::Clarabel;
    for (kind, config) in [
        (ControllerKind::Nmpc, ControllerConfig::default()),
        (ControllerKind::Nmpc, clarabel),
        (ControllerKind::Pd, ControllerConfig::default()),
        (ControllerKind::None, ControllerConfig::default()),
    ] {
        let solver = config.nmpc.qp_solver;
        let mut controller = Controller::new(kind, &config, &params, excitation).unwrap();
        let mut triggered = 0;
        let mut allocating_updates = 0;
        let mut most_per_update = 0;
        let steps = (3.0 / plant.dt_s()) as usize;
        let decide = |o: &control::Measurement| {
            ALLOCATIONS.store(0, Ordering::Relaxed);
            COUNTING.store(true, Ordering::Relaxed);
            let c = controller.update(o);
            COUNTING.store(false, Ordering::Relaxed);
            let n = ALLOCATIONS.load(Ordering::Relaxed);
            if n > 0 {
                allocating_updates += 1;
                most_per_update = most_per_update.max(n);
            }
            triggered += usize::from(c.triggered);
            c.actuator_force_n
        };
        common::lockstep(&plant, &excitation, steps, decide, |_| {});
        assert!(
            kind == ControllerKind::None || triggered > 10,
            "{kind:?} must be exercised"
        );
        eprintln!(
            "{kind:?} ({solver:?}): {allocating_updates} updates allocated, at most {most_per_update} times"
        );
        assert_eq!(
            controller.counters().qp_fallbacks,
            0,
            "Clarabel had to answer"
        );
        if kind == ControllerKind::Nmpc && solver == QpSolver::Clarabel {
            let qp_solves = ControllerConfig::default().nmpc.qp_iterations;
            assert!(
                most_per_update <= 2 * qp_solves,
                "{kind:?}: {most_per_update} allocations in one update"
            );
        } else {
            assert_eq!(allocating_updates, 0, "{kind:?}: updates that allocated");
        }
    }
}
