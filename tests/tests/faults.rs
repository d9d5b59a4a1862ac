//! Faults: a controller killed mid-run, a plant killed mid-run, bad samples.

use integration_tests::{PLANT_RT, Rig, assert_excused_share, describe, eventually, exclusive};
use protocol::{
    ActuatorCommand, PlantLink, SensorSample, ServiceNames, ServiceStatus, create_node,
    open_latest_subscriber,
};
use rt::clock::monotonic_ns;
use std::time::Duration;
use testkit::words;

/// Kills of tendond in one run; host stalls may excuse up to 2 of them.
const KILLS: usize = 3;

/// Runs of the kill test at most: host stalls many times a second can
/// excuse every kill of a run, which then judged nothing and is
/// run again; only the last run's share is final.
const ATTEMPTS: usize = 3;

#[test]
fn a_killed_tendond_is_detected_the_actuator_ramps_to_zero_and_a_new_one_takes_over() {
    let _turn = exclusive();
    for attempt in 1..=ATTEMPTS {
        let excused = kill_and_restart_tendond();
        if excused < KILLS || attempt == ATTEMPTS {
            assert_excused_share(excused, KILLS, 2.0 / 3.0, "killed controller");
            return;
        }
        eprintln!("run {attempt}: every kill was excused by host stalls; running again");
    }
}

/// One plant run with `KILLS` kills and restarts of tendond; asserts every
/// kill that no host stall overlapped and returns how many were excused.
fn kill_and_restart_tendond() -> usize {
    let rig = Rig::new("killc");
    let names = ServiceNames::new(&rig.instance).unwrap();
    let mut tendond = rig.tendond("c0", &["--cpu", "1"]);
    let mut plant = rig.plant("p", &[&PLANT_RT[..], &["--duration-s", "10"]].concat());
    let mut kills_ns = Vec::new();
    for round in 1..=KILLS {
        // Kill tendond while it is assisting.
        let assisting =
            rig.wait_for::<ActuatorCommand>(&names.command, Duration::from_secs(20), |c| {
                c.actuator_force_n > 50.0
            });
        assert!(
            assisting.is_some(),
            "tendond never assisted\n{}",
            rig.logs()
        );
        tendond.signal(libc::SIGKILL).unwrap();
        let kill_ns = monotonic_ns();
        kills_ns.push(kill_ns);
        tendond.kill(); // reap, so that its node is seen as dead
        // The new tendond starts once the plant has brought the actuator to zero.
        let at_zero = rig.wait_for::<SensorSample>(&names.sensor, Duration::from_secs(10), |s| {
            s.publish_mono_ns > kill_ns && s.applied_actuator_force_n == 0.0
        });
        assert!(
            at_zero.is_some(),
            "the actuator never reached zero\n{}",
            rig.logs()
        );
        tendond = rig.tendond(&format!("c{round}"), &["--cpu", "1"]);
    }
    let s = rig.plant_ends_then_stop(&mut plant, &mut tendond);
    eprintln!("killed controller: {}", describe(&s));
    eprintln!("episodes: {:#?}", s.controller_episodes);
    assert!(s.controller_lost_events >= KILLS as u64, "{}", rig.logs());
    let mut excused = 0;
    for kill_ns in kills_ns {
        let e = s
            .controller_episodes
            .iter()
            .find(|e| e.detected_mono_ns > kill_ns)
            .expect("an episode after the kill");
        // Within 3 decision ticks of the first unanswered one, on the plant's
        // clock, unless a stall of the host (or the plant) came in between:
        // ticks the plant itself published late do not count towards a loss.
        let zero_ms = e
            .zero_after_first_missed_ms
            .expect("the actuator reached zero");
        let last_tick = e.first_missed_tick + (zero_ms / 10.0).ceil() as u64;
        let stalled = s
            .misses
            .iter()
            .any(|m| (e.first_missed_tick..=last_tick).contains(&m.tick) && m.class != "service");
        let wall_ms = (e.detected_mono_ns - kill_ns) as f64 / 1e6;
        eprintln!(
            "detected {wall_ms:.1} ms after the kill (wall clock), zero after {zero_ms:.1} ms"
        );
        if stalled {
            excused += 1;
        } else {
            assert!(e.detected_after_first_missed_ms <= 30.0 + 1e-6, "{e:?}");
            assert!(zero_ms <= 100.0, "{e:?}");
            if s.host_stalls == 0 {
                // The first unanswered tick is at most one period after the kill.
                assert!(wall_ms <= 45.0, "{e:?}");
            }
        }
        assert!(
            e.regained_mono_ns.is_some(),
            "the restarted tendond took over: {e:?}"
        );
    }
    let last_cycles = rig.tendond_summary(&format!("c{KILLS}"))["counters"]["cycles"]
        .as_u64()
        .unwrap();
    assert!(last_cycles > 50, "the new tendond answered: {last_cycles}");
    assert_eq!(s.stop_reason, "duration", "the plant ran through");
    rig.finish();
    excused
}

fn status(
    rig: &Rig,
    timeout: Duration,
    pred: impl Fn(&ServiceStatus) -> bool,
) -> Option<ServiceStatus> {
    let names = ServiceNames::new(&rig.instance).unwrap();
    let node = create_node("test-status", &rig.sandbox.options()).unwrap();
    let sub = open_latest_subscriber::<ServiceStatus>(&node, &names.status).unwrap();
    eventually(timeout, || {
        sub.take_newest().ok().flatten().filter(|s| pred(s))
    })
}

#[test]
fn a_killed_plant_is_reported_lost_and_tendond_resumes_on_a_new_one() {
    let rig = Rig::exclusive("killp");
    let mut tendond = rig.tendond("c", &["--cpu", "1"]);
    let rt = ["--pacing", "realtime", "--cpu", "0", "--rt-priority", "70"];
    let mut args = rt.to_vec();
    args.extend(["--duration-s", "20"]);
    let mut plant1 = rig.plant("p1", &args);
    let connected = status(&rig, Duration::from_secs(20), |s| {
        s.plant_state == PlantLink::Connected as u8 && s.cycles > 50
    });
    assert!(
        connected.is_some(),
        "tendond never served plant 1\n{}",
        rig.logs()
    );
    plant1.kill(); // SIGKILL and reap

    let lost = status(&rig, Duration::from_secs(5), |s| {
        s.plant_state == PlantLink::Lost as u8 && s.plant_lost_events >= 1
    });
    assert!(
        lost.is_some(),
        "tendond did not report the plant lost\n{}",
        rig.logs()
    );
    assert!(tendond.try_status().is_none(), "tendond must stay up");

    let mut args = rt.to_vec();
    args.extend(["--duration-s", "2"]);
    let mut plant2 = rig.plant("p2", &args);
    rig.expect_success(&mut plant2, Duration::from_secs(60));
    let back = status(&rig, Duration::from_secs(3), |s| s.plant_sessions >= 2);
    assert!(
        back.is_some(),
        "tendond never saw the second plant\n{}",
        rig.logs()
    );
    rig.stop_ok(&mut tendond);

    let s = rig.plant_summary("p2");
    eprintln!("second plant: {}", describe(&s));
    assert!(s.controller_seen);
    assert!(
        s.deadline_misses_service <= 2,
        "tendond answered the new plant: {:?}",
        s.misses
    );
    let t = rig.tendond_summary("c");
    eprintln!("tendond: {}", t["counters"]);
    assert!(t["counters"]["plant_lost_events"].as_u64().unwrap() >= 1);
    assert!(t["counters"]["plant_sessions"].as_u64().unwrap() >= 2);
    rig.finish();
}

#[test]
fn bad_samples_are_rejected_and_counted_and_every_command_stays_safe() {
    // Lockstep is CPU-bound: keep it off the cores of a timing test.
    let rig = Rig::exclusive("bad");
    let record = rig.path("cycles.csv");
    let mut tendond = rig.tendond_shared(&["--record", record.to_str().unwrap()]);
    // All at decision ticks (sequence 10k + 1), which tendond always sees in lockstep.
    let mut plant = rig.plant(
        "p",
        &words(
            "--pacing lockstep --duration-s 2 --lockstep-timeout-ms 300 --inject-nan-at 101 \
             --inject-inf-at 201 --inject out-of-range@301,stale@401,sequence-jump@501",
        ),
    );
    let s = rig.plant_ends_then_stop(&mut plant, &mut tendond);
    eprintln!("bad samples: {}", describe(&s));
    assert_eq!(s.faults_injected, 5);
    // What the plant refused of the commands: nothing but (after a host
    // stall) a stale one.
    assert!(
        s.commands_rejected_by_reason.keys().all(|k| k == "stale"),
        "{:?}",
        s.commands_rejected_by_reason
    );
    let (lo, hi) = (
        s.command_force_min_n.unwrap(),
        s.command_force_max_n.unwrap(),
    );
    assert!(lo >= 0.0 && hi <= 1500.0, "{lo} {hi}");
    assert_eq!(s.deadline_misses_service, 0, "{:?}", s.misses);

    // tendond's own record of every cycle: which samples it refused, and why.
    let text = std::fs::read_to_string(&record).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (tick, rejected, force) = (col("tick"), col("rejected"), col("actuator_force_n"));
    let expected = [
        (10, "not-finite"),
        (20, "not-finite"),
        (30, "out-of-range"),
        (40, "stale"),
        (50, "sequence-went-back"),
    ];
    let mut seen = Vec::new();
    for line in lines {
        let v: Vec<&str> = line.split(',').collect();
        let f: f64 = v[force].parse().unwrap();
        assert!(f.is_finite() && (0.0..=1500.0).contains(&f), "{line}");
        let t: u64 = v[tick].parse().unwrap();
        match expected.iter().find(|(k, _)| *k == t) {
            Some((_, why)) => {
                assert_eq!(v[rejected], *why, "tick {t}: {line}");
                seen.push(t);
            }
            // Elsewhere only a host stall can make a sample too old.
            None => assert!(v[rejected].is_empty() || v[rejected] == "stale", "{line}"),
        }
    }
    seen.dedup();
    assert_eq!(seen, [10, 20, 30, 40, 50], "every faulty tick was answered");
    let t = rig.tendond_summary("c");
    eprintln!("tendond: {}", t["counters"]);
    assert!(t["counters"]["rejected_samples"].as_u64().unwrap() >= 5);
    rig.finish();
}

#[test]
fn a_frozen_plant_is_lost_to_tendond_and_its_misses_are_the_plants() {
    let rig = Rig::exclusive("stall");
    let (mut tendond, mut plant) =
        rig.start_realtime("--duration-s 3 --stall-at-s 1.5 --stall-ms 300");
    let s = rig.plant_ends_then_stop(&mut plant, &mut tendond);
    eprintln!("frozen plant: {}", describe(&s));
    // The freeze and tendond's return after it are the plant's: no miss of
    // the service from the freeze to 200 ms after it. Elsewhere tendond's
    // timeliness is realtime.rs's to judge; here a shared host that starves
    // tendond for a moment (unseen by the plant's monitors) may cost a few.
    let freeze_s = 1.5..=(1.5 + 0.3 + 0.2);
    let in_freeze: Vec<_> = s
        .misses
        .iter()
        .filter(|m| m.class == "service" && freeze_s.contains(&m.t_s))
        .collect();
    assert!(
        in_freeze.is_empty(),
        "the freeze blamed on tendond: {in_freeze:?}"
    );
    assert!(
        s.deadline_misses_service * 20 <= s.decision_ticks,
        "more than 5 % of the ticks unanswered: {:?}",
        s.misses
    );
    assert!(s.deadline_misses_plant + s.deadline_misses_host_stall >= 1);
    assert!(
        s.misses.iter().any(|m| m.cause == "injected-stall"
            || m.cause == "published-late"
            || m.cause == "host-stall"),
        "{:?}",
        s.misses
    );
    let t = rig.tendond_summary("c");
    eprintln!("tendond: {}", t["counters"]);
    assert!(
        t["counters"]["plant_lost_events"].as_u64().unwrap() >= 1,
        "sensor deadline 100 ms < 300 ms"
    );
    // tendond served the plant again after the freeze.
    assert!(
        s.ticks_on_time + s.deadline_misses_host_stall >= 240,
        "{}",
        describe(&s)
    );
    rig.finish();
}
