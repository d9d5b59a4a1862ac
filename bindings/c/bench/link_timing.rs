//! The Rust calls that the C ABI wraps, timed call by call on
//! CLOCK_MONOTONIC as abi_timing.c times them: DeviceLink::publish,
//! DeviceLink::force_now (a link open on a private instance, no tendond) and
//! Envelope::push. Prints one line per call: name, calls, median and p99
//! [ns]. bindings/c/bench/run.sh alternates it with abi_timing.
//!
//! `cargo run --example link_timing -p tendon-device-c -- INSTANCE [CALLS]`

use device::emg::{Envelope, EnvelopeSettings};
use device::{DeviceLink, LinkConfig, Measurement};
use protocol::IpcOptions;
use rt::clock::monotonic_ns;
use std::hint::black_box;

fn report(name: &str, ns: &mut [u64]) {
    ns.sort_unstable();
    let n = ns.len();
    println!(
        "{name} {n} {} {}",
        ns[n / 2],
        ns[(n as f64 * 0.99) as usize]
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let instance = args.next().ok_or("usage: link_timing INSTANCE [CALLS]")?;
    let calls: usize = args.next().map_or(Ok(100_000), |c| c.parse())?;
    let mut link = DeviceLink::open(
        "link-timing",
        &instance,
        &IpcOptions::from_env(),
        LinkConfig::default(),
    )?;
    let mut envelope = Envelope::new(2000.0, EnvelopeSettings::default())?;
    let mut ns = vec![0u64; calls];
    let mut m = Measurement {
        time_s: 0.0,
        tendon_force_n: 1200.0,
        mtu_length_m: 0.37,
        mtu_velocity_mps: -0.05,
        activation: 0.4,
        excitation: 0.5,
        applied_actuator_force_n: 0.0,
    };
    for (i, slot) in ns.iter_mut().enumerate() {
        m.time_s = i as f64 * 0.001;
        let t0 = monotonic_ns();
        let r = link.publish(black_box(&m));
        *slot = monotonic_ns() - t0;
        r?;
    }
    report("publish", &mut ns);
    let mut sink = 0.0;
    for slot in ns.iter_mut() {
        let t0 = monotonic_ns();
        sink += link.force_now();
        *slot = monotonic_ns() - t0;
    }
    report("force_now", &mut ns);
    for (i, slot) in ns.iter_mut().enumerate() {
        let raw = (i as f64 * 0.37).sin();
        let t0 = monotonic_ns();
        sink += envelope.push(black_box(raw));
        *slot = monotonic_ns() - t0;
    }
    report("envelope_push", &mut ns);
    for slot in ns.iter_mut() {
        let t0 = monotonic_ns();
        *slot = monotonic_ns() - t0;
    }
    report("clock_pair", &mut ns);
    black_box(sink);
    Ok(())
}
