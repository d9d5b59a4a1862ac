//! Nothing of a run is left in /dev/shm or the iceoryx2 root folder: after a
//! clean stop, and after both processes were killed (the next node, here the
//! cleaner, removes a dead node's leftovers). A kill between creating a
//! segment and sizing it does not stop the next tendond from starting.

use integration_tests::Rig;
use std::time::Duration;

#[test]
fn a_clean_stop_leaves_nothing_but_the_prefix_marker() {
    let rig = Rig::exclusive("clean");
    let mut tendond = rig.tendond_shared(&[]);
    let mut plant = rig.plant("p", &["--pacing", "lockstep", "--duration-s", "1"]);
    rig.expect_success(&mut plant, Duration::from_secs(60));
    rig.stop_ok(&mut tendond);
    // Before any cleaning: the processes removed their own resources; only
    // iceoryx2's one marker file per prefix stays (by design).
    let shm = rig.sandbox.shm_files();
    assert!(
        shm.iter().all(|f| f.ends_with("global_mgmt")) && shm.len() <= 1,
        "left after a clean stop: {shm:?}"
    );
    let nodes = rig.sandbox.root.join("nodes");
    let node_files: Vec<_> = std::fs::read_dir(&nodes)
        .map(|d| d.filter_map(Result::ok).map(|e| e.path()).collect())
        .unwrap_or_default();
    assert!(node_files.is_empty(), "nodes left: {node_files:?}");
    rig.finish();
}

/// tendond and plant-sim, both SIGKILLed once tendond has answered a tick.
fn kill_a_serving_pair(rig: &Rig) {
    let mut tendond = rig.tendond_shared(&[]);
    let mut plant = rig.plant("p", &["--pacing", "realtime", "--duration-s", "30"]);
    rig.assert_served();
    plant.kill();
    tendond.kill();
}

#[test]
fn after_both_are_killed_the_next_node_cleans_up() {
    let rig = Rig::exclusive("killed");
    kill_a_serving_pair(&rig);
    assert!(
        !rig.sandbox.shm_files().is_empty(),
        "killed processes leave their shared memory behind"
    );
    rig.finish(); // asserts that cleaning removed every file
}

/// A process killed between `shm_open` and `ftruncate` leaves a segment of
/// zero bytes; iceoryx2 0.10.0's dead-node cleanup waits on it for ever, so
/// the next tendond would hang in its node creation, deaf to SIGINT. Here
/// one segment of the killed pair is emptied as that kill would leave it.
#[test]
fn a_segment_left_empty_by_a_kill_does_not_hang_the_next_tendond() {
    let rig = Rig::exclusive("emptied");
    kill_a_serving_pair(&rig);
    let mut segments = rig.sandbox.shm_files();
    segments.sort_by_key(|f| !f.ends_with(".connection"));
    let emptied = segments
        .iter()
        .find(|f| !f.ends_with("global_mgmt"))
        .expect("the killed pair left segments");
    std::fs::OpenOptions::new()
        .write(true)
        .open(format!("/dev/shm/{emptied}"))
        .and_then(|f| f.set_len(0))
        .expect("empty a segment");

    let mut next = rig.tendond(
        "next",
        &["--no-realtime", "--cpu", "-1", "--duration-s", "1"],
    );
    rig.expect_success(&mut next, Duration::from_secs(30));
    let log = rig.logs();
    assert!(
        log.contains("left empty") && log.contains(emptied.as_str()),
        "the removal of {emptied} is not reported\n{log}"
    );
    assert!(
        !rig.sandbox.shm_files().contains(emptied),
        "{emptied} is still there"
    );
    rig.finish();
}
