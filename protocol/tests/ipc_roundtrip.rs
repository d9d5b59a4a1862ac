//! Both ends opened with the shared functions meet, with "latest value"
//! semantics, and a second publisher on a service is refused.

use std::time::Duration;

use iceoryx2::prelude::{Node, ipc};
use protocol::{
    LatestPublisher, LatestSubscriber, PROTOCOL_VERSION, SensorSample, ServiceNames, create_node,
    open_latest_publisher, open_latest_subscriber,
};
use rt::clock::monotonic_ns;
use testkit::IpcSandbox;

/// The sensor service of instance `instance` from a node in `from` to a
/// node in `to` (the nodes live as long as the ends).
struct Ends {
    publisher: LatestPublisher<SensorSample>,
    subscriber: LatestSubscriber<SensorSample>,
    _nodes: [Node<ipc::Service>; 2],
}

impl Ends {
    fn open(instance: &str, from: &IpcSandbox, to: &IpcSandbox) -> Self {
        let names = ServiceNames::new(instance).unwrap();
        let plant = create_node("plant", &from.options()).unwrap();
        let ctrl = create_node("ctrl", &to.options()).unwrap();
        Self {
            publisher: open_latest_publisher(&plant, &names.sensor).unwrap(),
            subscriber: open_latest_subscriber(&ctrl, &names.sensor).unwrap(),
            _nodes: [plant, ctrl],
        }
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
    let sandbox = IpcSandbox::new("ptrt");
    {
        let names = ServiceNames::new("roundtrip").unwrap();
        let ends = Ends::open("roundtrip", &sandbox, &sandbox);
        let (publisher, subscriber) = (&ends.publisher, &ends.subscriber);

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
        let other = create_node("plant2", &sandbox.options()).unwrap();
        assert!(open_latest_publisher::<SensorSample>(&other, &names.sensor).is_err());
    }
}

#[test]
fn different_prefixes_never_meet() {
    let (a, b) = (IpcSandbox::new("ptpa"), IpcSandbox::new("ptpb"));
    let ends = Ends::open("isolated", &a, &b);
    assert_eq!(ends.publisher.publish(sample(1)).unwrap(), 0);
    assert_eq!(ends.subscriber.take_newest().unwrap(), None);
}
