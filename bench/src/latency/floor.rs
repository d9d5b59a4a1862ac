//! The bare transport floor: an iceoryx2 event-woken ping-pong between two
//! pinned threads, with no work, on the same services, payloads and wake-up
//! mechanisms as the plant and the service.
//!
//! The "plant" thread sleeps to absolute 1 kHz deadlines, publishes a
//! SensorSample (every tenth a decision tick) and, for decision ticks, waits
//! for the reply by polling the command listener's descriptor, as `plant-sim
//! run` does. The "service" thread waits on a WaitSet for the sample, as
//! `tendond` does, and answers every decision tick at once with an
//! ActuatorCommand. Both one-way latencies are recorded from the publish
//! stamps: sample publish → awake, and command publish → the plant has it.

use super::histogram;
use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use protocol::{
    ActuatorCommand, IpcOptions, PROTOCOL_VERSION, SensorSample, ServiceNames, create_node,
    open_latest_publisher, open_latest_subscriber,
};
use rt::clock::{self, Readiness, now_ns};
use rt::os;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Where and how the two threads run.
#[derive(Debug, Clone)]
pub struct FloorConfig {
    pub ipc: IpcOptions,
    pub instance: String,
    pub plant_cpu: usize,
    pub service_cpu: usize,
    /// SCHED_FIFO priorities (None = the default scheduler), as the two processes get.
    pub plant_priority: Option<i32>,
    pub service_priority: Option<i32>,
    pub duration: Duration,
    pub sample_period_ns: u64,
    pub samples_per_tick: u64,
}

/// The two one-way latencies (ns) and what could not be set up.
#[derive(Debug)]
pub struct FloorResult {
    /// Sample publish → the service thread is awake with it (every sample).
    pub sensor_to_wake: Histogram<u64>,
    /// Command publish → the plant thread has it (decision ticks).
    pub command_to_plant: Histogram<u64>,
    /// Intended tick time → the plant has the reply (decision ticks).
    pub tick_to_reply: Histogram<u64>,
    pub unanswered_ticks: u64,
    pub warnings: Vec<String>,
}

fn realtime(cpu: usize, priority: Option<i32>, who: &str, warnings: &mut Vec<String>) {
    if let Err(e) = os::pin_to_cpu(cpu) {
        warnings.push(format!("{who}: not pinned to cpu {cpu}: {e}"));
    }
    let _ = os::set_timer_slack_ns(1);
    if let Some(p) = priority
        && let Err(e) = os::set_fifo(p)
    {
        warnings.push(format!("{who}: SCHED_FIFO {p} refused: {e}"));
    }
}

/// This thread placed as [`realtime`] says, and its node on the instance.
fn open_side(
    config: &FloorConfig,
    (cpu, priority): (usize, Option<i32>),
    who: &str,
    warnings: &mut Vec<String>,
) -> Result<(ServiceNames, Node<ipc::Service>), String> {
    realtime(cpu, priority, who, warnings);
    let names = ServiceNames::new(&config.instance).map_err(|e| e.to_string())?;
    let node = create_node(&who.replace(' ', "-"), &config.ipc).map_err(|e| e.to_string())?;
    Ok((names, node))
}

type ThreadResult = Result<(Histogram<u64>, Vec<String>), String>;

/// The plant thread's command receipt and tick-to-reply histograms, unanswered ticks, warnings.
type PlantSide = (Histogram<u64>, Histogram<u64>, u64, Vec<String>);

/// The service side: WaitSet on the sample listener, answer decision ticks at once.
fn service_thread(
    config: FloorConfig,
    stop: Arc<AtomicBool>,
    ready: std::sync::mpsc::Sender<()>,
) -> ThreadResult {
    let mut warnings = Vec::new();
    let placement = (config.service_cpu, config.service_priority);
    let (names, node) = open_side(&config, placement, "floor service", &mut warnings)?;
    let sensor =
        open_latest_subscriber::<SensorSample>(&node, &names.sensor).map_err(|e| e.to_string())?;
    let command = open_latest_publisher::<ActuatorCommand>(&node, &names.command)
        .map_err(|e| e.to_string())?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| format!("{e:?}"))?;
    let guard = waitset
        .attach_notification(sensor.listener())
        .map_err(|e| format!("{e:?}"))?;
    let mut wake = histogram();
    let _ = ready.send(());
    while !stop.load(Ordering::Relaxed) {
        let mut event = false;
        let result = waitset.wait_and_process_once_with_timeout(
            |id| {
                event |= id.has_event_from(&guard);
                CallbackProgression::Continue
            },
            Duration::from_millis(50),
        );
        let woke = now_ns();
        if result.is_err() || !event {
            continue;
        }
        let _ = sensor.drain_wakeups();
        if let Ok(Some(s)) = sensor.take_newest() {
            wake.saturating_record(woke.saturating_sub(s.publish_mono_ns).max(1));
            if s.is_decision_tick == 1 {
                let reply = ActuatorCommand {
                    version: PROTOCOL_VERSION,
                    answers_sequence: s.sequence,
                    plant_session: s.plant_session,
                    tick: s.tick,
                    sample_publish_mono_ns: s.publish_mono_ns,
                    received_mono_ns: woke,
                    publish_mono_ns: now_ns(),
                    ..ActuatorCommand::default()
                };
                let _ = command.publish(reply);
            }
        }
    }
    // Ports, the WaitSet and the node drop here, guard first.
    drop(guard);
    Ok((wake, warnings))
}

/// The plant side: absolute 1 kHz deadlines, publish, wait for the tick's reply.
fn plant_thread(config: &FloorConfig, stop: &AtomicBool) -> Result<PlantSide, String> {
    let mut warnings = Vec::new();
    let placement = (config.plant_cpu, config.plant_priority);
    let (names, node) = open_side(config, placement, "floor plant", &mut warnings)?;
    let sensor =
        open_latest_publisher::<SensorSample>(&node, &names.sensor).map_err(|e| e.to_string())?;
    let command = open_latest_subscriber::<ActuatorCommand>(&node, &names.command)
        .map_err(|e| e.to_string())?;
    // SAFETY: the descriptor stays owned by the listener, which outlives every
    // use in this function; it is only polled, never closed.
    let fd = unsafe { command.listener().file_descriptor().native_handle() };
    let (mut receipt, mut tick_to_reply) = (histogram(), histogram());
    let mut unanswered = 0;
    let period = config.sample_period_ns;
    let total = config.duration.as_nanos() as u64 / period;
    let session = now_ns();
    let t0 = now_ns() + 10 * period;
    for n in 0..total {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let intended = t0 + n * period;
        clock::sleep_until_ns(intended);
        let is_tick = n % config.samples_per_tick == 0;
        let sample = SensorSample {
            version: PROTOCOL_VERSION,
            is_decision_tick: u8::from(is_tick),
            sequence: n + 1,
            plant_session: session,
            tick: n / config.samples_per_tick,
            tick_mono_ns: intended,
            publish_mono_ns: now_ns(),
            ..SensorSample::default()
        };
        if sensor.publish(sample).is_err() || !is_tick {
            continue;
        }
        // The reply must come before the next sample is due.
        let give_up = intended + period - period / 10;
        let mut answered = false;
        while !answered && clock::wait_readable_until(fd, give_up) == Readiness::Readable {
            let now = now_ns();
            let _ = command.drain_wakeups();
            while let Ok(Some(c)) = command.take_newest() {
                if c.answers_sequence == sample.sequence {
                    receipt.saturating_record(now.saturating_sub(c.publish_mono_ns).max(1));
                    tick_to_reply.saturating_record(now.saturating_sub(intended).max(1));
                    answered = true;
                }
            }
        }
        unanswered += u64::from(!answered);
    }
    drop((command, sensor, node));
    Ok((receipt, tick_to_reply, unanswered, warnings))
}

/// Runs the ping-pong for `config.duration`.
pub fn measure(config: &FloorConfig) -> Result<FloorResult, String> {
    let stop = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let service = {
        let (config, stop) = (config.clone(), stop.clone());
        std::thread::Builder::new()
            .name("floor-service".into())
            .spawn(move || service_thread(config, stop, ready_tx))
            .map_err(|e| e.to_string())?
    };
    if ready_rx.recv_timeout(Duration::from_secs(5)).is_err() {
        stop.store(true, Ordering::Relaxed);
        return Err(match service.join() {
            Ok(Err(e)) => format!("floor service thread: {e}"),
            _ => "floor service thread did not start".into(),
        });
    }
    // The plant side gets a thread of its own too: pinning or raising the
    // caller's thread would be inherited by the processes it starts later.
    let plant = {
        let (config, stop) = (config.clone(), stop.clone());
        std::thread::Builder::new()
            .name("floor-plant".into())
            .spawn(move || plant_thread(&config, &stop))
            .map_err(|e| e.to_string())?
            .join()
            .map_err(|_| "floor plant thread panicked".to_string())?
    };
    stop.store(true, Ordering::Relaxed);
    let service = service
        .join()
        .map_err(|_| "floor service thread panicked".to_string())?;
    let (sensor_to_wake, mut warnings) = service?;
    let (command_to_plant, tick_to_reply, unanswered_ticks, plant_warnings) = plant?;
    warnings.extend(plant_warnings);
    Ok(FloorResult {
        sensor_to_wake,
        command_to_plant,
        tick_to_reply,
        unanswered_ticks,
        warnings,
    })
}
