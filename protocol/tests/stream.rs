//! The telemetry stream keeps every record a slow reader has not yet taken
//! (up to its buffer), and a monitor never creates the service itself.

use protocol::{
    STREAM_BUFFER, SubscribeError, TelemetryRecord, create_node, open_stream_publisher,
    open_stream_subscriber,
};
use testkit::IpcSandbox;

fn record(cycles: u64) -> TelemetryRecord {
    TelemetryRecord {
        version: protocol::PROTOCOL_VERSION,
        cycles,
        ..TelemetryRecord::default()
    }
}

#[test]
fn a_slow_reader_gets_every_record_in_order_then_loses_the_oldest() {
    let sandbox = IpcSandbox::new("stream");
    let node = create_node("stream-test", &sandbox.options()).unwrap();
    let name = "stream-test/tendon/telemetry";
    let missing = open_stream_subscriber::<TelemetryRecord>(&node, name);
    assert!(matches!(missing, Err(SubscribeError::NoPublisher(_))));
    {
        let publisher = open_stream_publisher::<TelemetryRecord>(&node, name).unwrap();
        let subscriber = open_stream_subscriber::<TelemetryRecord>(&node, name).unwrap();
        assert!(subscriber.has_publisher());
        // Half a second of 100 Hz cycles between two reads: nothing lost.
        for c in 1..=50 {
            assert_eq!(publisher.publish(record(c)).unwrap(), 1);
        }
        let mut got = Vec::new();
        assert_eq!(subscriber.drain(|r| got.push(r.cycles)).unwrap(), 50);
        assert_eq!(got, (1..=50).collect::<Vec<_>>());
        // Past the buffer the oldest go; the publisher never blocks.
        let total = STREAM_BUFFER as u64 + 10;
        for c in 1..=total {
            publisher.publish(record(c)).unwrap();
        }
        let mut got = Vec::new();
        subscriber.drain(|r| got.push(r.cycles)).unwrap();
        assert_eq!(got.len(), STREAM_BUFFER);
        assert_eq!(got.first(), Some(&11));
        assert_eq!(got.last(), Some(&total));
        drop(publisher);
        assert!(!subscriber.has_publisher());
    }
    drop(node);
    sandbox.clean();
}
