//! The telemetry stream across the bridge: tendond and plant-sim on root A
//! with the device side, the remote side on root B, and an unchanged
//! `tendond watch --json` on B must see (almost) every cycle. And the
//! remote side, fed hostile payloads straight over Zenoh, counts and drops
//! them and publishes only the valid records.
//!
//! tendond and plant-sim come from $TENDON_BIN_DIR, else target/release,
//! else target/debug (see tests/bridge.rs).

mod common;

use std::fs::File;
use std::process::Command;
use std::time::{Duration, Instant};

use bridge::crossing::{CROSSING, as_bytes};
use bridge::{Endpoints, session};
use common::{Rig, bridge, free_port, summary};
use protocol::{
    PROTOCOL_VERSION, ServiceNames, ServiceStatus, TelemetryRecord, open_latest_subscriber,
    open_stream_subscriber,
};
use testkit::IpcSandbox;
use testkit::json::{counter_span, json_lines, read_json, u64_field};
use testkit::watch::assert_watch_stream;
use zenoh::Wait;

/// Waits until root B has a status of a tendond that has answered cycles.
fn wait_until_served_on(sandbox: &IpcSandbox, service: &str, timeout: Duration) -> bool {
    let node = protocol::create_node("bridge-test-status", &sandbox.options()).expect("node");
    let sub = open_latest_subscriber::<ServiceStatus>(&node, service).expect("subscriber");
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        if let Ok(Some(s)) = sub.wait_newest(Duration::from_millis(500))
            && s.cycles > 50
        {
            return true;
        }
    }
    false
}

#[test]
fn watch_on_another_root_receives_at_least_95_percent_of_the_cycles() {
    let rig = Rig::new("telem");
    let far = IpcSandbox::new("telemb");
    let names = ServiceNames::new(&rig.instance).expect("instance");
    let listen = format!("tcp/127.0.0.1:{}", free_port());
    let inst = rig.instance.as_str();
    let tendond_bin = rig.bins.join("tendond");
    let mut tendond = rig.tendond();
    let mut plant = rig.plant("12", &["--amplitude", "1", "--period", "0.4"]);
    let mut device = bridge(&rig, "device", &rig.sandbox, ["--listen", &listen]);
    let mut remote = bridge(&rig, "remote", &far, ["--connect", &listen]);
    assert!(
        wait_until_served_on(&far, &names.status, Duration::from_secs(30)),
        "no status of a running tendond reached B\n{}",
        rig.logs()
    );

    // `tendond watch --json` on root B, unchanged.
    let out = rig.path("watch.out");
    let err = rig.path("watch.err");
    let mut cmd = Command::new(&tendond_bin);
    cmd.args(["watch", "--json", "--duration-s", "3", "--instance", inst])
        .args(["--iox2-root", &far.root.display().to_string()])
        .args(["--iox2-prefix", &far.prefix])
        .stdout(File::create(&out).expect("stdout file"))
        .stderr(File::create(&err).expect("stderr file"));
    let watch_started_ns = rt::clock::monotonic_ns();
    let mut watch = testkit::Supervised::spawn("watch", &mut cmd).expect("spawn watch");
    let status = watch.wait_timeout(Duration::from_secs(20));
    let stderr = std::fs::read_to_string(&err).unwrap_or_default();
    assert!(
        status.is_some_and(|s| s.success()),
        "watch on B: {status:?}\n{stderr}\n{}",
        rig.logs()
    );
    rig.plant_ends_then_stop(&mut plant, &mut [&mut remote, &mut device, &mut tendond]);

    let lines = json_lines(&std::fs::read_to_string(&out).expect("watch output"));
    let n = lines.len();
    assert!(n > 0, "no lines on B\n{stderr}\n{}", rig.logs());
    let first = &lines[0];
    let (cycles, ticks) = (counter_span(&lines, "cycles"), counter_span(&lines, "tick"));
    let host_stalls = u64_field(
        &read_json(&rig.path("plant.json"), || rig.logs()),
        "host_stalls",
    );
    // The watch's subscription crosses the bridge before its first line: on
    // a loaded host that takes a part of its 3 s.
    let first_after_ms =
        u64_field(first, "tick_mono_ns").saturating_sub(watch_started_ns) as f64 / 1e6;
    eprintln!(
        "bridge telemetry: {n} lines on B over {cycles} cycles and {ticks} ticks, the first {first_after_ms:.0} ms after the watch started; plant host stalls {host_stalls}"
    );
    // The crossing loses nothing of what tendond published (95 % of the
    // cycles and, unless the host stalled, of the ticks: the losses).
    assert_watch_stream(&lines, 3000.0, host_stalls);
    // At least half of the watch's 3 s of 10 ms ticks.
    assert!(
        n >= 150,
        "{n} lines in 3 s, the first {first_after_ms:.0} ms after the watch started"
    );
    for v in &lines {
        assert_eq!(v["plant_state"].as_str(), Some("connected"), "{v}");
    }
    let (dev, rem) = (summary(&rig, "device"), summary(&rig, "remote"));
    let telemetry = |v: &serde_json::Value| v["services"][1].clone();
    assert_eq!(telemetry(&rem)["service"].as_str(), Some(&*names.telemetry));
    assert!(
        u64_field(&telemetry(&rem), "forwarded") >= n as u64,
        "{rem}"
    );
    assert!(
        u64_field(&telemetry(&dev), "forwarded") >= u64_field(&telemetry(&rem), "forwarded"),
        "{dev}\n{rem}"
    );
    for side in [&dev, &rem] {
        for key in ["rejected", "dropped", "errors"] {
            assert_eq!(u64_field(&telemetry(side), key), 0, "{key}: {side}");
        }
    }
    for sandbox in [&far, &rig.sandbox] {
        sandbox.clean();
    }
    let _ = std::fs::remove_dir_all(&rig.dir);
}

fn record(cycles: u64) -> TelemetryRecord {
    TelemetryRecord {
        version: PROTOCOL_VERSION,
        plant_state: 1,
        cycles,
        ..TelemetryRecord::default()
    }
}

/// Puts `payload` until the records of `wanted` cycles are read on the
/// stream, or `timeout` passes; returns the cycles read.
fn put_until_read(
    publisher: &zenoh::pubsub::Publisher<'_>,
    stream: &protocol::StreamSubscriber<TelemetryRecord>,
    payload: &[u8],
    wanted: u64,
    timeout: Duration,
) -> Vec<u64> {
    let end = Instant::now() + timeout;
    let mut read = Vec::new();
    while Instant::now() < end && !read.contains(&wanted) {
        publisher.put(payload).wait().expect("put");
        std::thread::sleep(Duration::from_millis(100));
        stream
            .drain(|r| read.push(r.cycles))
            .expect("read the stream");
    }
    read
}

#[test]
fn hostile_payloads_are_counted_and_dropped_by_the_remote_side() {
    let rig = Rig::new("hostile");
    let port = free_port();
    let listen = format!("tcp/127.0.0.1:{port}");
    let mut remote = bridge(&rig, "remote", &rig.sandbox, ["--listen", &listen]);
    let zenoh = session::open(&Endpoints {
        listen: Vec::new(),
        connect: vec![listen],
        multicast_scouting: false,
    })
    .expect("zenoh session");
    let telemetry = CROSSING.iter().find(|c| c.suffix == "telemetry").unwrap();
    // Block: the test's own puts must all go out, large ones too.
    let publisher = zenoh
        .declare_publisher(telemetry.key(&rig.instance))
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .expect("publisher");
    let names = ServiceNames::new(&rig.instance).expect("instance");
    let node = protocol::create_node("bridge-test-stream", &rig.sandbox.options()).expect("node");
    let deadline = Instant::now() + Duration::from_secs(20);
    let stream = loop {
        match open_stream_subscriber::<TelemetryRecord>(&node, &names.telemetry) {
            Ok(s) => break s,
            Err(e) if Instant::now() > deadline => panic!("{e}\n{}", rig.logs()),
            Err(_) => std::thread::sleep(Duration::from_millis(100)),
        }
    };
    // Until the link is up, puts are lost: probe with a valid record.
    let first = put_until_read(
        &publisher,
        &stream,
        as_bytes(&record(1)),
        1,
        Duration::from_secs(20),
    );
    assert!(first.contains(&1), "nothing crossed\n{}", rig.logs());

    let good = as_bytes(&record(2)).to_vec();
    let mut wrong_version = record(3);
    wrong_version.version = PROTOCOL_VERSION + 7;
    let mut wrong_state = record(4);
    wrong_state.plant_state = 200;
    let hostile: Vec<Vec<u8>> = vec![
        Vec::new(),
        good[..463].to_vec(),
        [good.clone(), vec![0xff]].concat(),
        vec![0; 464],
        as_bytes(&wrong_version).to_vec(),
        as_bytes(&wrong_state).to_vec(),
        [good.clone(), as_bytes(&wrong_version).to_vec()].concat(),
        good.repeat(telemetry.max_batch + 1),
        vec![0xa5; 1 << 20],
    ];
    for payload in &hostile {
        publisher.put(payload.as_slice()).wait().expect("put");
    }
    // Then a valid batch of two: only it may come out, in order.
    let batch = [as_bytes(&record(5)).to_vec(), as_bytes(&record(6)).to_vec()].concat();
    let after = put_until_read(&publisher, &stream, &batch, 6, Duration::from_secs(10));
    assert!(after.starts_with(&[5, 6]), "{after:?}\n{}", rig.logs());
    assert!(
        after.iter().all(|c| *c == 5 || *c == 6),
        "{after:?}: a hostile record was published"
    );
    drop(publisher);
    let _ = zenoh.close().wait();
    rig.stop_ok(&mut remote);
    let rem = summary(&rig, "remote");
    let counts = &rem["services"][1];
    assert_eq!(
        u64_field(counts, "rejected"),
        hostile.len() as u64,
        "{rem}\n{}",
        rig.logs()
    );
    assert_eq!(u64_field(counts, "errors"), 0, "{rem}");
    assert_eq!(
        u64_field(counts, "forwarded") as usize,
        first.len() + after.len(),
        "{rem}"
    );
    rig.sandbox.clean();
    let _ = std::fs::remove_dir_all(&rig.dir);
}
