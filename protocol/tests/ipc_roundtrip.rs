//! Both ends opened with the shared functions meet, with "latest value"
//! semantics, and a second publisher on a service is refused.

use std::time::Duration;

use protocol::{
    IpcOptions, PROTOCOL_VERSION, SensorSample, ServiceNames, create_node, open_latest_publisher,
    open_latest_subscriber,
};
use rt::clock::monotonic_ns;

fn options(tag: &str) -> IpcOptions {
    let pid = std::process::id();
    IpcOptions {
        root_path: Some(format!("/tmp/tendon-protocol-test-{tag}-{pid}/")),
        prefix: Some(format!("iox2_pt{tag}{pid}_")),
        ..IpcOptions::default()
    }
}

fn sample(sequence: u64) -> SensorSample {
    SensorSample {
        version: PROTOCOL_VERSION,
        sequence,
        publish_mono_ns: monotonic_ns(),
        ..SensorSample::default()
    }
}

#[test]
fn latest_value_round_trip() {
    let opts = options("rt");
    {
        let names = ServiceNames::new("roundtrip").unwrap();
        let plant = create_node("plant", &opts).unwrap();
        let ctrl = create_node("ctrl", &opts).unwrap();
        let publisher = open_latest_publisher::<SensorSample>(&plant, &names.sensor).unwrap();
        let subscriber = open_latest_subscriber::<SensorSample>(&ctrl, &names.sensor).unwrap();

        assert_eq!(subscriber.take_newest().unwrap(), None);
        for seq in 1..=5 {
            assert_eq!(publisher.publish(sample(seq)).unwrap(), 1);
        }
        // Buffer 1 with safe overflow: only the newest is left.
        assert_eq!(
            subscriber.take_newest().unwrap().map(|s| s.sequence),
            Some(5)
        );
        assert_eq!(subscriber.take_newest().unwrap(), None);
        assert!(subscriber.drain_wakeups().unwrap() >= 1);
        assert_eq!(subscriber.drain_wakeups().unwrap(), 0);

        publisher.publish(sample(6)).unwrap();
        let got = subscriber.wait_newest(Duration::from_secs(1)).unwrap();
        assert_eq!(got.map(|s| s.sequence), Some(6));
        assert_eq!(
            subscriber.wait_newest(Duration::from_millis(20)).unwrap(),
            None
        );

        // One publisher per service.
        let other = create_node("plant2", &opts).unwrap();
        assert!(open_latest_publisher::<SensorSample>(&other, &names.sensor).is_err());
    }
    cleanup(&opts);
}

fn cleanup(opts: &IpcOptions) {
    let _ = std::fs::remove_dir_all(opts.root_path.as_ref().unwrap());
    let _ = testkit::remove_prefix_leftovers(opts.prefix.as_ref().unwrap());
}

#[test]
fn different_prefixes_never_meet() {
    let a = options("pa");
    let b = options("pb");
    {
        let names = ServiceNames::new("isolated").unwrap();
        let na = create_node("a", &a).unwrap();
        let nb = create_node("b", &b).unwrap();
        let publisher = open_latest_publisher::<SensorSample>(&na, &names.sensor).unwrap();
        let subscriber = open_latest_subscriber::<SensorSample>(&nb, &names.sensor).unwrap();
        assert_eq!(publisher.publish(sample(1)).unwrap(), 0);
        assert_eq!(subscriber.take_newest().unwrap(), None);
    }
    cleanup(&a);
    cleanup(&b);
}
