//! The link takes commands only from an admitted publisher, judged once per
//! publisher: two nodes of this process over real iceoryx2 services.

use device::{DeviceLink, LinkConfig, Measurement, Refusal};
use protocol::{
    ActuatorCommand, IpcSandbox, PROTOCOL_VERSION, PolicyViolation, PublisherPolicy,
    SensorSample, ServiceNames, create_node, monotonic_ns, open_latest_publisher,
    open_latest_subscriber,
};
use std::time::{Duration, Instant};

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

fn policy(node_name: &str) -> PublisherPolicy {
    PublisherPolicy {
        uids: vec![protocol::peer::own_uid().unwrap()],
        node_name: node_name.to_owned(),
        executable: None,
    }
}

#[test]
fn only_the_admitted_publisher_is_heard_and_each_is_judged_once() {
    let sandbox = IpcSandbox::new("gate");
    let instance = format!("gate-{}", std::process::id());
    let mut link =
        DeviceLink::open("gate-plant", &instance, &sandbox.options(), LinkConfig::default())
            .unwrap();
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
    let sandbox = IpcSandbox::new("gatedef");
    let instance = format!("gatedef-{}", std::process::id());
    let mut link =
        DeviceLink::open("gate-plant", &instance, &sandbox.options(), LinkConfig::default())
            .unwrap();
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
