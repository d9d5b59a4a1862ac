//! A driver on the device crate, against a fake bus: what a lab writes for
//! its EtherCAT, CAN or vendor SDK, with the bus replaced by a function.
//!
//!     cargo run -p device --example fake_bus -- [seconds] [instance]
//!
//! Start `tendond --instance NAME` first (or after: the link applies zero
//! until a controller answers, and ramps to zero if it goes away).

use device::{DeviceLink, Event, LinkConfig, Measurement};
use protocol::IpcOptions;
use std::time::{Duration, Instant};

/// The hardware: a load cell on the tendon, an encoder and an EMG amplifier
/// (here a hopping person's numbers), and the actuator's force set-point.
struct FakeBus {
    start: Instant,
    set_point_n: f64,
}

impl FakeBus {
    fn read(&self) -> Measurement {
        let t_s = self.start.elapsed().as_secs_f64();
        let phase = (2.0 * std::f64::consts::PI * t_s / 0.4).sin().max(0.0);
        Measurement {
            time_s: t_s,
            tendon_force_n: 1030.0 + 2300.0 * phase,
            mtu_length_m: 0.366 - 0.01 * phase,
            mtu_velocity_mps: 0.0,
            activation: phase,
            excitation: phase,
            applied_actuator_force_n: self.set_point_n,
        }
    }

    fn write_force(&mut self, force_n: f64) {
        self.set_point_n = force_n;
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let seconds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let instance = args.get(2).map_or("default", String::as_str);
    // The actuator's own limits belong in `command_limits`; the default is
    // the reference set's, which a default tendond commands within.
    let config = LinkConfig::default();
    let mut link = DeviceLink::open("fake-bus", instance, &IpcOptions::from_env(), config)?;
    let mut bus = FakeBus {
        start: Instant::now(),
        set_point_n: 0.0,
    };
    let period = Duration::from_nanos(config.sample_period_ns);
    let mut due = Instant::now();
    while bus.start.elapsed() < Duration::from_secs(seconds) {
        link.publish(&bus.read())?; // stamps, sequence, decision tick: the link's
        bus.write_force(link.force_now()); // held command, ramp to zero, or zero
        while let Some(event) = link.next_event() {
            match event {
                Event::Lost { force_n, .. } => {
                    eprintln!("controller lost: ramping {force_n:.0} N to zero")
                }
                Event::Regained { .. } => eprintln!("controller resumed"),
                other => eprintln!("{other:?}"),
            }
        }
        due += period;
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
    }
    let c = link.counters();
    println!(
        "{} samples, {} ticks, {} on time, {} misses, {} refused, status {:?}",
        c.samples_published,
        c.decision_ticks,
        c.ticks_on_time,
        c.misses,
        c.commands_refused,
        link.status()
    );
    Ok(())
}
