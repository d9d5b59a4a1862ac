//! The link takes commands only from an admitted publisher, judged once per
//! publisher: two nodes of this process over real iceoryx2 services.

use device::{DeviceLink, LinkConfig, Measurement, Refusal};
use protocol::{
    ActuatorCommand, PROTOCOL_VERSION, PolicyViolation, PublisherPolicy, SensorSample,
    ServiceNames, create_node, open_latest_publisher, open_latest_subscriber,
};
use rt::clock::monotonic_ns;
use std::time::{Duration, Instant};
use testkit::IpcSandbox;

/// Publishes one sample, answers it from node `name`, and returns whether
/// the link took the answer (after waiting up to 1 s for it to arrive).
fn answer_from(link: &mut DeviceLink, sandbox: &IpcSandbox, instance: &str, name: &str) -> bool {
    let names = ServiceNames::new(instance).unwrap();
    let node = create_node(name, &sandbox.options()).unwrap();
    let sensor = open_latest_subscriber::<SensorSample>(&node, &names.sensor).unwrap();
    let command = open_latest_publisher::<ActuatorCommand>(&node, &names.command).unwrap();
    let s = link.publish(&Measurement::default()).unwrap();
    let seen = sensor.wait_newest(Duration::from_secs(1)).unwrap().unwrap();
    assert_eq!(seen.sequence, s.sequence);
    let now = monotonic_ns();
    let cmd = ActuatorCommand {
        version: PROTOCOL_VERSION,
        status: 1,
        answers_sequence: s.sequence,
        plant_session: s.plant_session,
        tick: s.tick,
        publish_mono_ns: now,
        received_mono_ns: now,
        actuator_force_n: 10.0,
        ..Default::default()
    };
    command.publish(cmd).unwrap();
    let before = link.counters().commands_unauthorized;
    let give_up = Instant::now() + Duration::from_secs(1);
    while Instant::now() < give_up {
        if link.take_commands(monotonic_ns()).is_some() {
            return true;
        }
        if link.counters().commands_unauthorized > before {
            return false;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("the command of `{name}` never arrived");
}

/// A device link of the plant on an instance and sandbox of its own.
fn open_link(tag: &str) -> (IpcSandbox, String, DeviceLink) {
    let sandbox = IpcSandbox::new(tag);
    let instance = format!("{tag}-{}", std::process::id());
    let config = LinkConfig::default();
    let link = DeviceLink::open("gate-plant", &instance, &sandbox.options(), config).unwrap();
    (sandbox, instance, link)
}

fn policy(node_name: &str) -> PublisherPolicy {
    PublisherPolicy {
        uids: vec![protocol::peer::own_uid().unwrap()],
        node_name: node_name.to_owned(),
        executable: None,
    }
}

#[test]
fn only_the_admitted_publisher_is_heard_and_each_is_judged_once() {
    let (sandbox, instance, mut link) = open_link("gate");
    link.set_command_policy(Some(policy("tendond")));
    assert!(!answer_from(&mut link, &sandbox, &instance, "stranger"));
    match link.last_refusal() {
        Some(Refusal::Policy {
            peer,
            violation: PolicyViolation::NodeName { found, .. },
        }) => {
            assert_eq!(found, "stranger");
            assert_eq!(peer.pid, std::process::id() as i32);
        }
        other => panic!("refused for the wrong reason: {other:?}"),
    }
    assert!(answer_from(&mut link, &sandbox, &instance, "tendond"));
    let c = link.counters();
    assert_eq!((c.publishers_refused, c.commands_unauthorized), (1, 1));
    assert_eq!(c.publishers_refused_by_reason[3], 1);
}

#[test]
fn the_default_policy_wants_the_tendond_executable() {
    let (sandbox, instance, mut link) = open_link("gatedef");
    // Node name `tendond`, but this test binary is not tendond.
    assert!(!answer_from(&mut link, &sandbox, &instance, "tendond"));
    assert!(matches!(
        link.last_refusal(),
        Some(Refusal::Policy {
            violation: PolicyViolation::Executable { .. },
            ..
        })
    ));
    // Without a policy every publisher is heard, as before.
    link.set_command_policy(None);
    assert!(answer_from(&mut link, &sandbox, &instance, "anyone"));
}

/// What identifying one publisher costs (it runs once per new publisher on
/// the device's loop): printed for docs/reliability.md.
#[test]
fn identifying_a_publisher_once_is_cheap_enough_for_the_loop() {
    use device::PublisherGate;
    use protocol::ipc::open_data_service;
    let sandbox = IpcSandbox::new("gatecost");
    let names = ServiceNames::new(&format!("gatecost-{}", std::process::id())).unwrap();
    let plant = create_node("gate-plant", &sandbox.options()).unwrap();
    let service = open_data_service::<ActuatorCommand>(&plant, &names.command).unwrap();
    let ctrl = create_node("tendond", &sandbox.options()).unwrap();
    let command = open_latest_publisher::<ActuatorCommand>(&ctrl, &names.command).unwrap();
    let sub = open_latest_subscriber::<ActuatorCommand>(&plant, &names.command).unwrap();
    command.publish(ActuatorCommand::default()).unwrap();
    let (_, origin) = sub.take_newest_with_origin().unwrap().unwrap();
    let mut us: Vec<f64> = (0..50)
        .map(|_| {
            let mut gate = PublisherGate::new(Some(policy("tendond")));
            let start = Instant::now();
            let verdict = gate.admit(origin, &service, plant.config());
            let spent = start.elapsed().as_secs_f64() * 1e6;
            assert!(verdict.admitted(), "{verdict:?}");
            spent
        })
        .collect();
    us.sort_by(f64::total_cmp);
    let mut gate = PublisherGate::new(Some(policy("tendond")));
    gate.admit(origin, &service, plant.config());
    let start = Instant::now();
    for _ in 0..1000 {
        assert!(gate.admit(origin, &service, plant.config()).admitted());
    }
    let known_ns = start.elapsed().as_secs_f64() * 1e9 / 1000.0;
    eprintln!(
        "identify a publisher: median {:.0} us, max {:.0} us (50 runs); known publisher {known_ns:.0} ns",
        us[us.len() / 2],
        us[us.len() - 1]
    );
    assert!(
        us[us.len() / 2] < 100_000.0,
        "identification takes {us:?} us"
    );
}
