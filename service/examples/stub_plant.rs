//! A minimal plant for trying tendond by hand (the real one is `plant-sim run`):
//! the reference model at 1 kHz behind a device link, which stamps the
//! samples, holds each command over its 10 ms, checks every deadline and
//! ramps the actuator to zero if tendond goes away.
//!
//!     cargo run --release -p service --example stub_plant -- [seconds] [instance]

use device::{DeviceLink, LinkConfig, Measurement};
use model::{HalfSine, Model, Params};
use protocol::{
    ExcitationProfile, IpcOptions, PROTOCOL_VERSION, ServiceNames, open_latest_publisher,
};
use rt::clock::monotonic_ns;
use std::time::{Duration, Instant};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let seconds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let instance = args.get(2).map_or("default", String::as_str);
    let _ = core_affinity::set_for_current(core_affinity::CoreId { id: 0 });
    let limits = control::ControlLimits::default();
    let config = LinkConfig {
        command_limits: protocol::CommandLimits {
            actuator_min_n: limits.actuator_min_n,
            actuator_max_n: limits.actuator_max_n,
            ..Default::default()
        },
        ..LinkConfig::default()
    };
    let mut link = DeviceLink::open("stub-plant", instance, &IpcOptions::from_env(), config)?;
    // The paper's oracle excitation; a real device has no such message.
    let names = ServiceNames::new(instance)?;
    let profile = open_latest_publisher::<ExcitationProfile>(link.node(), &names.profile)?;

    let model = Model::new(&Params::default());
    let u = HalfSine::new(1.0, 0.4);
    let mut state = model.static_equilibrium();
    let (mut force_n, mut peak_n) = (0.0, 0.0f64);
    let start = Instant::now() + Duration::from_millis(100);
    for k in 0..seconds * 1000 {
        let due = start + Duration::from_millis(k);
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
        if k % 1000 == 0 {
            profile.publish(ExcitationProfile {
                version: PROTOCOL_VERSION,
                generation: link.core().session(),
                amplitude: 1.0,
                period_s: 0.4,
                publish_mono_ns: monotonic_ns(),
                ..Default::default()
            })?;
        }
        let t_s = k as f64 * 1e-3;
        let out = model.outputs(&state);
        peak_n = peak_n.max(out.tendon_force_n);
        link.publish(&Measurement {
            time_s: t_s,
            tendon_force_n: out.tendon_force_n,
            mtu_length_m: state.mtu_length_m,
            mtu_velocity_mps: state.mtu_velocity_mps,
            activation: state.activation,
            excitation: u.at(t_s),
            applied_actuator_force_n: force_n,
        })?;
        force_n = link.force_now();
        for _ in 0..4 {
            state = model.rk4_step(&state, u.at(t_s), force_n, 0.25e-3);
        }
        while let Some(event) = link.next_event() {
            println!("{event:?}");
        }
    }
    let c = link.counters();
    println!(
        "{} ticks: {} on time, {} misses ({} answered late), {} refused; tendon force peak {peak_n:.0} N",
        c.decision_ticks, c.ticks_on_time, c.misses, c.late_commands, c.commands_refused
    );
    Ok(())
}
