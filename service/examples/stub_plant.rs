//! A minimal plant for trying tendond by hand (the real one is `plant-sim run`):
//! the reference model at 1 kHz, realtime pacing, a decision tick every 10 ms,
//! the newest command applied, and the loop latencies it sees.
//!
//!     cargo run --release -p service --example stub_plant -- [seconds] [instance]

use std::time::Duration;

use hdrhistogram::Histogram;
use model::{HalfSine, Model, Params};
use protocol::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let seconds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let names = ServiceNames::new(args.get(2).map_or("default", |s| s.as_str()))?;
    let _ = core_affinity::set_for_current(core_affinity::CoreId { id: 0 });

    let node = create_node("stub-plant", &IpcOptions::from_env())?;
    let sensor = open_latest_publisher::<SensorSample>(&node, &names.sensor)?;
    let profile = open_latest_publisher::<ExcitationProfile>(&node, &names.profile)?;
    let command = open_latest_subscriber::<ActuatorCommand>(&node, &names.command)?;

    let model = Model::new(&Params::default());
    let u = HalfSine::new(1.0, 0.4);
    let mut state = model.static_equilibrium();
    let (mut force_n, mut peak_n) = (0.0, 0.0f64);
    let hist = || Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).unwrap();
    let (mut to_cmd, mut cmd_hop, mut misses) = (hist(), hist(), 0u64);
    let session = monotonic_ns();
    let t0 = monotonic_ns() + 100_000_000;
    let ticks_ms = seconds * 1000;
    for k in 0..ticks_ms {
        let due = t0 + k * 1_000_000;
        while monotonic_ns() < due {
            std::thread::sleep(Duration::from_nanos(
                due.saturating_sub(monotonic_ns()).min(1_000_000),
            ));
        }
        if k % 1000 == 0 {
            let p = ExcitationProfile {
                version: PROTOCOL_VERSION,
                generation: 1,
                amplitude: 1.0,
                period_s: 0.4,
                belief_scale: 0.0,
                publish_mono_ns: monotonic_ns(),
                ..Default::default()
            };
            profile.publish(p)?;
        }
        let t_s = k as f64 * 1e-3;
        for _ in 0..4 {
            state = model.rk4_step(&state, u.at(t_s), force_n, 0.25e-3);
        }
        let out = model.outputs(&state);
        peak_n = peak_n.max(out.tendon_force_n);
        let decision = k % 10 == 0;
        let s = SensorSample {
            version: PROTOCOL_VERSION,
            is_decision_tick: decision as u8,
            sequence: k + 1,
            plant_session: session,
            tick: k / 10,
            tick_mono_ns: due,
            publish_mono_ns: monotonic_ns(),
            plant_time_s: t_s + 1e-3,
            tendon_force_n: out.tendon_force_n,
            mtu_length_m: state.mtu_length_m,
            mtu_velocity_mps: state.mtu_velocity_mps,
            activation: state.activation,
            excitation: u.at(t_s),
            applied_actuator_force_n: force_n,
            ..Default::default()
        };
        sensor.publish(s)?;
        if !decision {
            continue;
        }
        // Wait for this tick's answer until 9 ms after the tick.
        let mut got = None;
        while got.is_none() && monotonic_ns() < due + 9_000_000 {
            let left = (due + 9_000_000).saturating_sub(monotonic_ns());
            let _ = command
                .listener()
                .timed_wait(|_| {}, Duration::from_nanos(left));
            got = command
                .take_newest()?
                .filter(|c| c.answers_sequence == s.sequence);
        }
        let now = monotonic_ns();
        match got {
            Some(c) => {
                force_n = c.actuator_force_n;
                to_cmd.saturating_record(now - s.publish_mono_ns);
                cmd_hop.saturating_record(now.saturating_sub(c.publish_mono_ns));
            }
            None => misses += 1,
        }
    }
    let p = |h: &Histogram<u64>, q| h.value_at_quantile(q) as f64 / 1e3;
    for (name, h) in [
        ("sample publish -> plant has command", &to_cmd),
        ("command publish -> plant receipt", &cmd_hop),
    ] {
        println!(
            "{name:36} n={:6} p50={:8.1} p99={:8.1} p99.9={:8.1} max={:8.1} us",
            h.len(),
            p(h, 0.5),
            p(h, 0.99),
            p(h, 0.999),
            h.max() as f64 / 1e3
        );
    }
    println!("ticks without an answer: {misses}; tendon force peak {peak_n:.0} N");
    Ok(())
}
