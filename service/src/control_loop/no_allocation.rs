//! Whole cycles of the control loop (wait, read, validate, update, write,
//! record, hand-off, sensor deadline) allocate nothing after warm-up, over
//! real iceoryx2 ports with a plant on the other end.
//!
//! The one exception is Clarabel 0.11's timers (hash maps cleared and
//! refilled on every solve), and only while the NMPC runs on Clarabel. Those
//! are counted separately by replaying the recorded cycles through an
//! identical controller: the deterministic core makes the same solves, so the
//! loop may allocate exactly what that replay allocates and nothing more.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::mpsc::sync_channel;
use std::time::{Duration, Instant};

use control::{Controller, ControllerConfig, ControllerKind};
use iceoryx2::prelude::SignalHandlingMode;
use model::{HalfSine, Model, Params};
use protocol::{
    ActuatorCommand, IpcOptions, PROTOCOL_VERSION, SampleLimits, SensorSample, ServiceNames,
    command_flags, create_node, open_latest_publisher, open_latest_subscriber,
};
use rt::clock::monotonic_ns;

use super::recycling::{self, Recycling};
use super::*;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static REQUESTS: Cell<u64> = const { Cell::new(0) };
    static SYSTEM: Cell<u64> = const { Cell::new(0) };
}

fn note(counter: &'static std::thread::LocalKey<Cell<u64>>) {
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        let _ = counter.try_with(|a| a.set(a.get() + 1));
    }
}

/// The system allocator, counting the requests that reach it.
struct CountingSystem;

// SAFETY: forwards to the system allocator; the bookkeeping touches only
// const-initialised thread-locals without destructors.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for CountingSystem {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(&SYSTEM);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(&SYSTEM);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// tendond's allocator over the counting system allocator, counting every
/// request too. Only the thread that asked for counting is counted, so tests
/// running in parallel do not disturb each other.
struct Counting(Recycling<CountingSystem>);

#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(&REQUESTS);
        unsafe { self.0.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { self.0.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(&REQUESTS);
        unsafe { self.0.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting(Recycling(CountingSystem));

/// Allocations requested while `f` ran on this thread, and those of them
/// that reached the system allocator.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Allocations {
    requested: u64,
    system: u64,
}

impl std::ops::AddAssign for Allocations {
    fn add_assign(&mut self, o: Self) {
        self.requested += o.requested;
        self.system += o.system;
    }
}

/// Allocations requested while `f` ran on this thread (for other modules' tests).
pub fn counted_allocations<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let (r, n) = counted(f);
    (r, n.requested)
}

fn counted<R>(f: impl FnOnce() -> R) -> (R, Allocations) {
    REQUESTS.with(|a| a.set(0));
    SYSTEM.with(|a| a.set(0));
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    let n = Allocations {
        requested: REQUESTS.with(Cell::get),
        system: SYSTEM.with(Cell::get),
    };
    (r, n)
}

const TICKS: u64 = 220;
const WARM_UP_TICKS: u64 = 40;
/// The plant goes silent here for longer than the sensor deadline.
const SILENT_FROM_TICK: u64 = 120;
const REJECTED_EVERY: u64 = 37;
const SENSOR_DEADLINE: Duration = Duration::from_millis(40);
const ZOH: Duration = Duration::from_millis(10);

/// The controller of the test loop, and of its replay: actuator limits
/// below the default, so the loop's clamp is seen to be the controller's.
fn controller_of(kind: ControllerKind) -> Controller {
    let mut config = ControllerConfig::default();
    config.limits.actuator_max_n = 1000.0;
    config.limits.zoh_s = ZOH.as_secs_f64();
    Controller::new(kind, &config, &Params::default(), HalfSine::new(1.0, 0.4)).unwrap()
}

pub(super) fn settings(
    kind: ControllerKind,
    names: &ServiceNames,
    ipc: &IpcOptions,
) -> (LoopSettings, Controller) {
    let controller = controller_of(kind);
    let settings = LoopSettings {
        names: names.clone(),
        ipc: ipc.clone(),
        thread: rt::ThreadSetup {
            cpu: None,
            fifo_priority: 0,
            timer_slack_ns: 0,
            prefault_stack_bytes: 0,
        },
        sensor_deadline: SENSOR_DEADLINE,
        handoff_period: Duration::from_millis(25),
        sample_limits: SampleLimits {
            max_age_ns: 50_000_000,
            ..SampleLimits::default()
        },
        record_capacity: Some(TICKS as usize + 16),
        run_for_ns: None,
        // A small ring whose reader is gone: the tap fills it, then counts
        // drops, and neither may allocate.
        telemetry: Some(crate::telemetry::telemetry_ring(64).0),
        live: None,
    };
    (settings, controller)
}

/// The recorded cycles from `from` on, replayed through a fresh controller
/// of `kind`: how often its updates allocated (Clarabel's timers).
fn replayed_update_allocations(
    kind: ControllerKind,
    recorder: &Recorder,
    from: usize,
) -> Allocations {
    let mut twin = controller_of(kind);
    let mut excused = Allocations::default();
    for (i, r) in recorder.iter().enumerate() {
        if r.reset_before {
            twin.reset();
        }
        let o = if r.rejected == 0 {
            observation_of(&r.sample)
        } else {
            REJECTED
        };
        let (c, n) = counted(|| twin.update(&o));
        assert_eq!(
            c.actuator_force_n.to_bits(),
            r.controller_force_n.to_bits(),
            "replay of cycle {i} differs"
        );
        if i >= from {
            excused += n;
        }
    }
    excused
}

pub(super) struct Plant {
    model: Model,
    state: model::PlantState,
    excitation: HalfSine,
    force_n: f64,
    sequence: u64,
    t_s: f64,
}

impl Plant {
    /// Standing at rest, before hops of amplitude 1 and period 0.4 s.
    pub(super) fn at_rest() -> Self {
        let model = Model::new(&Params::default());
        Plant {
            state: model.static_equilibrium(),
            model,
            excitation: HalfSine::new(1.0, 0.4),
            force_n: 0.0,
            sequence: 0,
            t_s: 0.0,
        }
    }

    pub(super) fn sample(&mut self, tick: u64) -> SensorSample {
        self.sequence += 1;
        let now = monotonic_ns();
        SensorSample {
            version: PROTOCOL_VERSION,
            is_decision_tick: 1,
            sequence: self.sequence,
            plant_session: 7,
            tick,
            tick_mono_ns: now,
            publish_mono_ns: now,
            plant_time_s: self.t_s,
            tendon_force_n: self.model.outputs(&self.state).tendon_force_n,
            mtu_length_m: self.state.mtu_length_m,
            mtu_velocity_mps: self.state.mtu_velocity_mps,
            activation: self.state.activation,
            excitation: self.excitation.at(self.t_s),
            applied_actuator_force_n: self.force_n,
            ..SensorSample::default()
        }
    }

    fn advance(&mut self, period: Duration) {
        let steps = (period.as_secs_f64() / self.model.dt_s()).round() as usize;
        for _ in 0..steps {
            let u = self.excitation.at(self.t_s);
            self.state = self
                .model
                .rk4_step(&self.state, u, self.force_n, self.model.dt_s());
            self.t_s += self.model.dt_s();
        }
    }
}

/// What one run of the loop against a plant allocated after warm-up.
struct Run {
    loop_allocations: Allocations,
    /// What the controller's updates alone allocate (a replay).
    updates: Allocations,
    commands_published: u64,
    triggered: u32,
}

/// Runs the loop on this thread, as its control thread, against a plant
/// for [`TICKS`].
fn run_cycles(kind: ControllerKind, tag: &str) -> Run {
    let pid = std::process::id();
    let root = std::env::temp_dir().join(format!("tendond-noalloc-{pid}-{tag}"));
    let prefix = format!("iox2_na{pid}{tag}_");
    let ipc = IpcOptions {
        root_path: Some(root.to_string_lossy().into_owned()),
        prefix: Some(prefix.clone()),
        signal_handling: SignalHandlingMode::Disabled,
    };
    let names = ServiceNames::new(&format!("noalloc{tag}")).unwrap();
    let plant_node = create_node("plant", &ipc).unwrap();
    let sensor = open_latest_publisher::<SensorSample>(&plant_node, &names.sensor).unwrap();
    let commands = open_latest_subscriber::<ActuatorCommand>(&plant_node, &names.command).unwrap();

    let counters = SharedCounters::default();
    let new_set = || Box::new(StageHistograms::new(1_000_000_000).unwrap());
    let (full_tx, full_rx) = sync_channel(2);
    let (empty_tx, empty_rx) = sync_channel(2);
    for _ in 0..2 {
        empty_tx.send(new_set()).unwrap();
    }
    let channel = HistogramChannel {
        full: full_tx,
        empty: empty_rx,
    };
    let ports = open_ports(&names, &ipc).unwrap();
    let (s, controller) = settings(kind, &names, &ipc);
    let mut waiter = Waiter::new(
        ports.sensor.listener(),
        ports.profile.listener(),
        s.sensor_deadline,
        s.handoff_period,
        SENSOR_RECHECK,
    );
    let mut cycle = Cycle::new(s, controller, &counters, new_set());
    let mut plant = Plant::at_rest();

    let mut after_warm_up = Allocations::default();
    let (mut records_at_warm_up, mut commands_at_warm_up, mut triggered) = (0, 0, 0);
    let start = Instant::now();
    for tick in 0..TICKS {
        if tick == WARM_UP_TICKS {
            records_at_warm_up = cycle.recorder.as_ref().unwrap().len();
            commands_at_warm_up = counters.snapshot().commands_published;
        }
        let warm = tick >= WARM_UP_TICKS;
        if tick == SILENT_FROM_TICK {
            // Silence: turns until the sensor deadline reports the plant lost.
            let lost_before = counters.snapshot().plant_lost_events;
            while counters.snapshot().plant_lost_events == lost_before {
                recycling::enable_on_this_thread();
                let (_, n) = counted(|| cycle.turn(&ports, &mut waiter, &channel));
                recycling::pause_on_this_thread();
                after_warm_up += n;
            }
        }
        let mut sample = plant.sample(tick);
        if tick % REJECTED_EVERY == 0 {
            sample.tendon_force_n = f64::NAN;
        }
        sensor.publish(sample).unwrap();
        // Recycling as on tendond's control thread, which does nothing else.
        recycling::enable_on_this_thread();
        let (turn, n) = counted(|| cycle.turn(&ports, &mut waiter, &channel));
        recycling::pause_on_this_thread();
        assert!(turn.worked, "tick {tick}: the sample was not taken");
        if warm {
            after_warm_up += n;
        }
        let c = commands
            .wait_newest(Duration::from_secs(1))
            .unwrap()
            .expect("a command for every decision tick");
        assert_eq!(c.answers_sequence, sample.sequence);
        assert!(c.actuator_force_n.is_finite() && (0.0..=1000.0).contains(&c.actuator_force_n));
        triggered += u32::from(c.flags & command_flags::TRIGGERED != 0);
        plant.force_n = c.actuator_force_n;
        // The histogram reader's side: empty sets go back.
        while let Ok(mut set) = full_rx.try_recv() {
            set.reset();
            empty_tx.send(set).unwrap();
        }
        plant.advance(ZOH);
        let due = start + ZOH * (tick as u32 + 1);
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
    }
    let snapshot = counters.snapshot();
    assert!(snapshot.rejected_samples >= TICKS / REJECTED_EVERY);
    assert!(snapshot.plant_lost_events >= 1);
    let updates =
        replayed_update_allocations(kind, cycle.recorder.as_ref().unwrap(), records_at_warm_up);
    drop((cycle, waiter, ports, sensor, commands, plant_node));
    recycling::disable_on_this_thread(&GLOBAL.0);
    let _ = std::fs::remove_dir_all(&root);
    let _ = testkit::remove_prefix_leftovers(&prefix);
    Run {
        loop_allocations: after_warm_up,
        updates,
        commands_published: snapshot.commands_published - commands_at_warm_up,
        triggered,
    }
}

#[test]
fn whole_cycles_allocate_nothing_but_clarabels_timers() {
    for (kind, tag) in [
        (ControllerKind::Pd, "pd"),
        (ControllerKind::None, "none"),
        (ControllerKind::Nmpc, "nmpc"),
    ] {
        let r = run_cycles(kind, tag);
        let a = r.loop_allocations;
        eprintln!(
            "{kind:?}: {} cycles after warm-up: {} allocations requested ({} commands published, \
             {} in the controller's updates), {} reached the system allocator",
            TICKS - WARM_UP_TICKS,
            a.requested,
            r.commands_published,
            r.updates.requested,
            a.system
        );
        assert!(
            kind == ControllerKind::None || r.triggered > 5,
            "{kind:?} must be exercised ({} triggered commands)",
            r.triggered
        );
        // iceoryx2's one block per loaned sample, and (NMPC on Clarabel only)
        // exactly what the controller's updates allocate: nothing else.
        assert_eq!(
            a.requested,
            r.commands_published + r.updates.requested,
            "{kind:?}: requests beyond iceoryx2's loan and the updates"
        );
        if kind == ControllerKind::Nmpc {
            assert!(
                a.system <= r.updates.system,
                "{kind:?}: {} system allocations, Clarabel's timers make {}",
                a.system,
                r.updates.system
            );
        } else {
            assert_eq!(r.updates.requested, 0, "{kind:?}: the update allocated");
            assert_eq!(
                a.system, 0,
                "{kind:?}: the cycle reached the system allocator"
            );
        }
    }
}
