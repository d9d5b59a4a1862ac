//! The device's EMG envelope (spec DEVICE.md): one raw sample through the
//! order-4 high-pass, the rectifier, the order-2 low-pass and the
//! normalisation, as a driver runs it at its amplifier's rate.
//!
//! `cargo bench -p bench --bench emg`

use criterion::{Criterion, criterion_group, criterion_main};
use device::emg::{Envelope, EnvelopeSettings};
use std::hint::black_box;

fn bench_envelope(c: &mut Criterion) {
    let mut envelope = Envelope::new(2000.0, EnvelopeSettings::default()).expect("default chain");
    // A noise-like raw signal of about a millivolt, cycled so that no
    // generator is timed with the filter.
    let raw_mv: Vec<f64> = (0..1024u32)
        .map(|j| ((j.wrapping_mul(2_654_435_761) >> 8) as f64 / (1u64 << 24) as f64 - 0.5) * 2.0)
        .collect();
    let mut j = 0usize;
    c.bench_function("emg_envelope_push", |b| {
        b.iter(|| {
            j = (j + 1) & 1023;
            black_box(envelope.push(black_box(raw_mv[j])))
        })
    });
}

criterion_group!(benches, bench_envelope);
criterion_main!(benches);
