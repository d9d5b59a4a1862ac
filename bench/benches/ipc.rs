//! One iceoryx2 publish of a SensorSample on the project's "latest value"
//! service (loan, write, send to one subscriber), and the same followed by
//! the wake-up notification, which is what the plant does every sample.
//!
//! The services live under a root folder and file prefix of their own, so
//! the bench never meets a running tendond or another bench; the node is
//! dropped and its files removed at the end.
//!
//! `cargo bench -p bench --bench ipc`

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use protocol::ipc::open_data_service;
use protocol::{
    PROTOCOL_VERSION, SensorSample, create_node, open_latest_publisher, open_latest_subscriber,
};
use rt::clock::monotonic_ns;
use std::hint::black_box;
use testkit::IpcSandbox;

fn bench_ipc(c: &mut Criterion) {
    let sandbox = IpcSandbox::new("benchipc");
    {
        let node = create_node("bench-ipc", &sandbox.options()).expect("iceoryx2 node");
        let sample = SensorSample {
            version: PROTOCOL_VERSION,
            sequence: 1,
            tendon_force_n: 2870.0,
            mtu_length_m: 0.372,
            ..SensorSample::default()
        };

        // Raw loan / write / send on the protocol's service configuration.
        let service = open_data_service::<SensorSample>(&node, "bench/raw/sensor").unwrap();
        let publisher = service.publisher_builder().create().unwrap();
        let subscriber = service
            .subscriber_builder()
            .buffer_size(1)
            .create()
            .unwrap();
        c.bench_function("ipc_publish_sensor_sample", |b| {
            b.iter(|| {
                let s = publisher.loan_uninit().unwrap();
                let mut value = sample;
                value.publish_mono_ns = monotonic_ns();
                s.write_payload(black_box(value)).send().unwrap()
            })
        });
        drop((subscriber, publisher, service));

        // LatestPublisher::publish: the same plus the event notification.
        let sensor = open_latest_publisher::<SensorSample>(&node, "bench/latest/sensor").unwrap();
        let receiver =
            open_latest_subscriber::<SensorSample>(&node, "bench/latest/sensor").unwrap();
        // The listener is drained before every publish (untimed): with its
        // socket full, a notification would be dropped cheaply and the
        // figure would not be the plant's (the service drains every wake-up).
        c.bench_function("ipc_publish_and_notify_sensor_sample", |b| {
            b.iter_batched(
                || {
                    let _ = receiver.drain_wakeups();
                    let mut value = sample;
                    value.publish_mono_ns = monotonic_ns();
                    value
                },
                |value| sensor.publish(black_box(value)).unwrap(),
                BatchSize::PerIteration,
            )
        });
        let _ = receiver.drain_wakeups();
        drop((receiver, sensor, node));
    }
    sandbox.clean();
}

criterion_group!(benches, bench_ipc);
criterion_main!(benches);
