//! Samples that do not arrive with their own wake-up, over real iceoryx2
//! ports with the plant's side played by the test:
//!
//! - a sample whose notification never comes is read by the recheck after
//!   [`SENSOR_RECHECK`] of silence, and counted in `unnotified_samples`;
//! - a sample published after the wake-up that reads it (the thread was
//!   preempted between the two) is received when it is read, not rejected as
//!   from the future;
//! - samples whose wake-ups keep failing restart the sensor deadline as
//!   their notifications would have: the plant is not lost.

use std::time::{Duration, Instant};

use control::ControllerKind;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::{SignalHandlingMode, ipc};
use protocol::{
    ActuatorCommand, IpcOptions, LatestSubscriber, SensorSample, ServiceNames, create_node,
    open_latest_subscriber,
};
use testkit::IpcSandbox;

use super::no_allocation::{Plant, settings};
use super::*;

/// The loop's ports and state, and the plant's end: a bare publisher, which
/// sends without notifying.
struct Rig {
    cycle: Cycle<'static>,
    waiter: Waiter,
    ports: Ports,
    channel: HistogramChannel,
    silent: Publisher<ipc::Service, SensorSample, ()>,
    commands: LatestSubscriber<ActuatorCommand>,
    sensor_deadline: Duration,
    sandbox: IpcSandbox,
    /// The plant's node, its service and the histogram channel's other
    /// ends: dropped last, after the ports that use them.
    _rest: Box<dyn std::any::Any>,
}

impl Rig {
    fn new(tag: &str) -> Self {
        let sandbox = IpcSandbox::new(tag);
        let ipc = IpcOptions {
            signal_handling: SignalHandlingMode::Disabled,
            ..sandbox.options()
        };
        let names = ServiceNames::new(tag).unwrap();
        let plant_node = create_node("plant", &ipc).unwrap();
        let data =
            protocol::ipc::open_data_service::<SensorSample>(&plant_node, &names.sensor).unwrap();
        let silent = data.publisher_builder().create().unwrap();
        let commands =
            open_latest_subscriber::<ActuatorCommand>(&plant_node, &names.command).unwrap();
        let ports = open_ports(&names, &ipc).unwrap();
        let (s, controller) = settings(ControllerKind::Pd, &names, &ipc);
        let sensor_deadline = s.sensor_deadline;
        // The hand-off interval is an hour away: its channel is never used.
        let waiter = Waiter::new(
            ports.sensor.listener(),
            ports.profile.listener(),
            s.sensor_deadline,
            Duration::from_secs(3600),
            SENSOR_RECHECK,
        );
        let (full, full_rx) = std::sync::mpsc::sync_channel(1);
        let (empty_tx, empty) = std::sync::mpsc::sync_channel(1);
        // The loop borrows its counters for its whole life; a test's few
        // bytes may outlive it.
        let counters: &'static SharedCounters = Box::leak(Box::default());
        let hist = Box::new(StageHistograms::new(1_000_000_000).unwrap());
        Rig {
            cycle: Cycle::new(s, controller, counters, hist),
            waiter,
            ports,
            channel: HistogramChannel { full, empty },
            silent,
            commands,
            sensor_deadline,
            sandbox,
            _rest: Box::new((full_rx, empty_tx, data, plant_node)),
        }
    }

    fn send_without_wakeup(&self, sample: SensorSample) {
        let loan = self.silent.loan_uninit().unwrap();
        loan.write_payload(sample).send().unwrap();
    }

    fn counters(&self) -> crate::status::CounterSnapshot {
        self.cycle.counters.snapshot()
    }

    /// Closes every port, then removes the sandbox's files.
    fn clean(self) {
        let Rig {
            cycle,
            waiter,
            ports,
            channel,
            silent,
            commands,
            sandbox,
            _rest,
            ..
        } = self;
        drop((cycle, waiter, ports, channel, silent, commands, _rest));
        sandbox.clean();
    }
}

#[test]
fn a_sample_without_its_wake_up_is_answered_by_the_recheck() {
    let mut rig = Rig::new("lostwk");
    let sample = Plant::at_rest().sample(0);
    let sent = Instant::now();
    rig.send_without_wakeup(sample);
    while rig.counters().commands_published == 0 {
        rig.cycle.turn(&rig.ports, &mut rig.waiter, &rig.channel);
        assert!(
            sent.elapsed() < rig.sensor_deadline,
            "not answered within the sensor deadline: {:?}",
            rig.counters()
        );
    }
    let waited = sent.elapsed();
    let c = rig.counters();
    eprintln!("answered {waited:?} after a sample without wake-up");
    assert_eq!(c.unnotified_samples, 1);
    assert_eq!(c.sensor_timeouts, 0);
    assert_eq!(c.samples_received, 1);
    let command = rig.commands.take_newest().unwrap().expect("the command");
    assert_eq!(command.answers_sequence, sample.sequence);
    rig.clean();
}

#[test]
fn a_sample_published_after_its_reading_wake_up_is_not_from_the_future() {
    let mut rig = Rig::new("late");
    // Woken 3 ms before the sample was published: three times the 1 ms a
    // sample may lie ahead of the receiver's clock.
    let woke_ns = monotonic_ns();
    std::thread::sleep(Duration::from_millis(3));
    let sample = Plant::at_rest().sample(0);
    assert!(sample.publish_mono_ns > woke_ns + 2_000_000);
    rig.send_without_wakeup(sample);
    assert!(
        rig.cycle.on_sensor(&rig.ports, woke_ns),
        "the sample was taken"
    );
    let c = rig.counters();
    assert_eq!(c.rejected_samples, 0, "rejected as {:?}", c.last_reject);
    let command = rig.commands.take_newest().unwrap().expect("the command");
    assert_eq!(command.answers_sequence, sample.sequence);
    assert_eq!(command.flags & protocol::command_flags::SAMPLE_REJECTED, 0);
    assert!(command.received_mono_ns >= sample.publish_mono_ns);
    rig.clean();
}

#[test]
fn samples_whose_wake_ups_keep_failing_keep_the_plant() {
    let mut rig = Rig::new("keepwk");
    let mut plant = Plant::at_rest();
    // A sample every 5/8 of the sensor deadline: each is read by a recheck,
    // and between two of them the deadline would fall where none is waiting.
    let period = rig.sensor_deadline * 5 / 8;
    let start = Instant::now();
    let mut sent = 0;
    while sent < 8 {
        rig.send_without_wakeup(plant.sample(sent));
        sent += 1;
        let next = start + period * sent as u32;
        while Instant::now() < next {
            rig.cycle.turn(&rig.ports, &mut rig.waiter, &rig.channel);
        }
    }
    let c = rig.counters();
    eprintln!(
        "{sent} samples without wake-up, one per {period:?}: {} read by rechecks",
        c.unnotified_samples
    );
    assert_eq!(c.sensor_timeouts, 0, "{c:?}");
    assert_eq!(c.plant_lost_events, 0, "{c:?}");
    assert_eq!(c.unnotified_samples, sent, "{c:?}");
    assert_eq!(c.commands_published, sent, "{c:?}");
    rig.clean();
}
