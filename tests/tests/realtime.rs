//! Realtime pacing: tendond answers every decision tick within its deadline
//! (misses are only ever the host's), and a controller that stops answering
//! shows up as the service's misses.
//!
//! Host stalls are reported and may excuse some cases of a test,
//! never most of them; no test asserts a tail latency.

use integration_tests::{Rig, assert_excused_share, describe, hops_over};
use rt::clock::monotonic_ns;
use std::time::Duration;

#[test]
fn realtime_run_has_no_service_misses_and_keeps_the_bound() {
    let rig = Rig::exclusive("rt");
    let (mut tendond, mut plant) = rig.start_realtime("--duration-s 4 --amplitude 1 --period 0.4");
    let s = rig.plant_ends_then_stop(&mut plant, &mut tendond);
    eprintln!("realtime: {}", describe(&s));
    eprint!("{}", plant_sim::run::summary::latency_table(&s.latency_us));

    assert_eq!(s.decision_ticks, 400);
    assert!(s.controller_seen, "{}", rig.logs());
    assert_eq!(
        s.deadline_misses_service, 0,
        "misses the host does not explain"
    );
    // A command that a host stall held back arrives stale and is refused;
    // its tick is then a host-stall miss. Nothing else may be refused.
    assert!(
        s.commands_rejected_by_reason.keys().all(|k| k == "stale"),
        "{:?}",
        s.commands_rejected_by_reason
    );
    if s.host_stalls == 0 {
        assert_eq!(
            s.commands_rejected, 0,
            "stale commands without a host stall"
        );
    }
    let over = hops_over(&s, 3005.0);
    assert!(
        over.is_empty(),
        "hops above 3005 N without a host stall: {over:?}"
    );
    // Hops after the first (from rest); at most half may be excused.
    let judged_hops = s.hop_peaks_n.len().saturating_sub(1);
    let excused = s
        .hops_with_host_stall_misses
        .iter()
        .filter(|&&h| h >= 1 && h < s.hop_peaks_n.len())
        .count();
    eprintln!("hops excused: {:?}", s.hops_with_host_stall_misses);
    assert_excused_share(excused, judged_hops, 0.5, "hops under the bound");
    rig.finish();
}

/// Freezes of tendond in one run; host stalls may excuse up to 3 of them.
const FREEZES: usize = 5;

#[test]
fn a_stopped_controller_shows_up_as_service_misses_and_is_taken_back() {
    let rig = Rig::exclusive("slow");
    let (mut tendond, mut plant) = rig.serving_realtime("--duration-s 4.5");
    // Freeze tendond for 80 ms (8 decision ticks) five times, 0.5 s apart:
    // the stall monitor in the plant sees nothing of it.
    let mut freezes = Vec::new();
    for _ in 0..FREEZES {
        std::thread::sleep(Duration::from_millis(500));
        let frozen_ns = monotonic_ns();
        tendond.signal(libc::SIGSTOP).unwrap();
        std::thread::sleep(Duration::from_millis(80));
        tendond.signal(libc::SIGCONT).unwrap();
        freezes.push((frozen_ns, monotonic_ns()));
    }
    let s = rig.plant_ends_then_stop(&mut plant, &mut tendond);
    eprintln!("stopped controller: {}", describe(&s));
    eprintln!("episodes: {:#?}", s.controller_episodes);

    let mut excused = 0;
    for (frozen_ns, thawed_ns) in freezes {
        // The loss the freeze caused: its first unanswered tick was due at
        // most one period before the freeze and before the thaw.
        let episode = s.controller_episodes.iter().find(|e| {
            (frozen_ns.saturating_sub(10_000_000)..=thawed_ns)
                .contains(&e.first_missed_tick_mono_ns)
        });
        let Some(episode) = episode else {
            // A host stall can swallow the freeze: the plant had
            // no tick to miss while both were stopped.
            assert!(
                s.deadline_misses_host_stall > 0,
                "a frozen controller was never declared lost: {:?}",
                s.misses
            );
            excused += 1;
            continue;
        };
        assert!(
            episode.regained_mono_ns.is_some(),
            "taken back: {episode:?}"
        );
        // The freeze spans 8 decision ticks; each of them is the service's
        // miss unless a host stall fell on it too.
        let frozen_ticks = episode.first_missed_tick..episode.first_missed_tick + 8;
        let in_freeze: Vec<_> = s
            .misses
            .iter()
            .filter(|m| frozen_ticks.contains(&m.tick))
            .collect();
        if in_freeze.iter().any(|m| m.class != "service") {
            excused += 1;
        } else {
            assert!(
                in_freeze.len() >= 3,
                "a frozen controller must be the service's misses: {in_freeze:?}"
            );
        }
    }
    assert_excused_share(excused, FREEZES, 0.6, "frozen controller");
    rig.finish();
}
