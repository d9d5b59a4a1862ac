use protocol::PROTOCOL_VERSION;

use super::*;

fn record(cycles: u64) -> TelemetryRecord {
    TelemetryRecord {
        version: PROTOCOL_VERSION,
        plant_state: 1,
        cycles,
        excitation_prediction_rmse: f64::NAN,
        ..TelemetryRecord::default()
    }
}

#[test]
fn a_status_round_trips_bit_exactly() {
    let status = ServiceStatus {
        version: PROTOCOL_VERSION,
        cycles: 12_345,
        mass_estimate_kg: 71.25,
        excitation_prediction_rmse: f64::NAN,
        pid: 42,
        ..ServiceStatus::default()
    };
    let bytes = as_bytes(&status).to_vec();
    assert_eq!(bytes.len(), 152);
    let back = from_bytes::<ServiceStatus>(&bytes).unwrap();
    assert_eq!(as_bytes(&back), &bytes[..]);
    assert_eq!(back.cycles, 12_345);
    assert!(from_bytes::<ServiceStatus>(&bytes[..151]).is_none());
}

#[test]
fn a_batch_of_records_decodes_in_order_bit_exactly() {
    let mut payload = Vec::new();
    for cycles in 1..=STREAM_BATCH as u64 {
        payload.extend_from_slice(as_bytes(&record(cycles)));
    }
    assert_eq!(payload.len(), 464 * STREAM_BATCH);
    let back = decode::<TelemetryRecord>(&payload, STREAM_BATCH).unwrap();
    let cycles: Vec<u64> = back.iter().map(|r| r.cycles).collect();
    assert_eq!(cycles, (1..=STREAM_BATCH as u64).collect::<Vec<_>>());
    assert_eq!(as_bytes(&back[3]), &payload[3 * 464..4 * 464]);
}

#[test]
fn hostile_payloads_are_refused_whole() {
    let one = as_bytes(&record(1)).to_vec();
    let wrong_size = |p: &[u8], max| {
        matches!(
            decode::<TelemetryRecord>(p, max),
            Err(RejectOrFail::WrongSize { .. })
        )
    };
    assert!(wrong_size(&[], STREAM_BATCH));
    assert!(wrong_size(&one[..463], STREAM_BATCH));
    assert!(wrong_size(&[one.clone(), vec![0]].concat(), STREAM_BATCH));
    assert!(wrong_size(&one.repeat(3), 2));
    let mut bad = record(2);
    bad.version = PROTOCOL_VERSION + 1;
    let mixed = [one.clone(), as_bytes(&bad).to_vec()].concat();
    let e = decode::<TelemetryRecord>(&mixed, STREAM_BATCH).unwrap_err();
    assert!(
        matches!(e, RejectOrFail::Invalid(_)) && e.is_rejection(),
        "{e}"
    );
    bad = record(2);
    bad.plant_state = 9;
    assert!(decode::<TelemetryRecord>(as_bytes(&bad), 1).is_err());
    // Zeros are not a status: version 0.
    assert!(decode::<ServiceStatus>(&[0; 152], 1).is_err());
    // Any bytes at all: refused or decoded, never a panic.
    let mut noise = 0x9e37_79b9_u32;
    for len in 0..2000 {
        let bytes: Vec<u8> = (0..len)
            .map(|_| {
                noise ^= noise << 13;
                noise ^= noise >> 17;
                noise ^= noise << 5;
                noise as u8
            })
            .collect();
        let _ = decode::<TelemetryRecord>(&bytes, STREAM_BATCH);
        let _ = decode::<ServiceStatus>(&bytes, 1);
    }
}

#[test]
fn keys_carry_instance_service_and_type_version() {
    let key = |suffix| {
        CROSSING
            .iter()
            .find(|c| c.suffix == suffix)
            .unwrap()
            .key("lab-3")
    };
    assert_eq!(key("status"), "tendon/lab-3/status/tendon.ServiceStatus.v2");
    assert_eq!(
        key("telemetry"),
        "tendon/lab-3/telemetry/tendon.TelemetryRecord.v2"
    );
    assert_eq!(CROSSING[0].service_name("lab-3"), "lab-3/tendon/status");
}

#[test]
fn commands_and_samples_never_cross() {
    for c in CROSSING {
        assert!(
            !matches!(c.suffix, "sensor" | "command" | "profile"),
            "{}",
            c.suffix
        );
    }
}
