//! Nothing of a run is left in /dev/shm or the iceoryx2 root folder: after a
//! clean stop, and after both processes were killed (the next node, here the
//! cleaner, removes a dead node's leftovers).

use integration_tests::{Rig, exclusive};
use std::time::Duration;

#[test]
fn a_clean_stop_leaves_nothing_but_the_prefix_marker() {
    let _turn = exclusive();
    let rig = Rig::new("clean");
    let mut tendond = rig.tendond("c", &["--no-realtime", "--cpu", "-1"]);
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

#[test]
fn after_both_are_killed_the_next_node_cleans_up() {
    let _turn = exclusive();
    let rig = Rig::new("killed");
    let mut tendond = rig.tendond("c", &["--no-realtime", "--cpu", "-1"]);
    let mut plant = rig.plant("p", &["--pacing", "realtime", "--duration-s", "30"]);
    assert!(
        rig.wait_until_served(Duration::from_secs(30)),
        "tendond never answered\n{}",
        rig.logs()
    );
    plant.kill();
    tendond.kill();
    assert!(
        !rig.sandbox.shm_files().is_empty(),
        "killed processes leave their shared memory behind"
    );
    rig.finish(); // asserts that cleaning removed every file
}
