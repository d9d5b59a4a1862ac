//! A test that hangs fails within its rig's deadline, says so with its
//! children's logs, and leaves no child running; it does not hold the CI.

use integration_tests::{Rig, Supervised, eventually};
use std::process::Command;
use std::time::{Duration, Instant};

/// The hanging test, run only by the test below (in a process of its own,
/// since the watchdog ends the test binary).
#[test]
#[ignore = "hangs on purpose; run by a_hung_test_is_ended_at_its_deadline_with_its_logs"]
fn hangs_with_a_child() {
    let rig = Rig::new("hang");
    let child = rig.tendond("h", &["--no-realtime", "--cpu", "-1"]);
    let pid = child.pid().expect("a running tendond");
    let pid_file = std::env::var_os("TENDON_IT_HANG_PID_FILE").expect("run by the test below");
    std::fs::write(pid_file, pid.to_string()).expect("pid file");
    loop {
        std::thread::sleep(Duration::from_secs(1));
    }
}

#[test]
fn a_hung_test_is_ended_at_its_deadline_with_its_logs() {
    let exe = std::env::current_exe().expect("own test binary");
    let err_path = std::env::temp_dir().join(format!("tendon-it-hang-{}.err", std::process::id()));
    let pid_path = std::env::temp_dir().join(format!("tendon-it-hang-{}.pid", std::process::id()));
    let _ = std::fs::remove_file(&pid_path);
    let err = std::fs::File::create(&err_path).expect("stderr file");
    let started = Instant::now();
    let mut run = Supervised::spawn(
        "hanging test",
        Command::new(exe)
            // Captured, as in `cargo test`: the harness holds back what a
            // test's threads print with `eprintln!` until the test ends,
            // which a hung test never does; the report must not depend on it.
            .args(["--ignored", "--exact", "hangs_with_a_child"])
            .env("TENDON_IT_DEADLINE_S", "3")
            .env("TENDON_IT_HANG_PID_FILE", &pid_path)
            .stdout(err.try_clone().expect("stderr file"))
            .stderr(err),
    )
    .expect("spawn the hanging test");
    let status = run.wait_timeout(Duration::from_secs(120));
    let stderr = std::fs::read_to_string(&err_path).unwrap_or_default();
    let _ = std::fs::remove_file(&err_path);
    let Some(status) = status else {
        // The watchdog failed: its tendond would outlive the killed test.
        run.kill();
        if let Some(pid) = read_pid(&pid_path) {
            // SAFETY: the pid the hanging test wrote of its own tendond.
            unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
        }
        panic!("the hanging test was not ended\n{stderr}");
    };
    assert_eq!(status.code(), Some(101), "{stderr}");
    assert!(
        started.elapsed() >= Duration::from_secs(3),
        "ended before its deadline\n{stderr}"
    );
    assert!(stderr.contains("it hangs"), "{stderr}");
    assert!(
        stderr.contains("tendond-h-0.log"),
        "no child's log:\n{stderr}"
    );
    let child = read_pid(&pid_path)
        .unwrap_or_else(|| panic!("no pid of the hanging test's child\n{stderr}"));
    let _ = std::fs::remove_file(&pid_path);
    // The killed child was the hanging process's; once that process exited
    // it was reaped by init. SAFETY: signal 0 only checks for existence.
    let gone = eventually(Duration::from_secs(10), || {
        (unsafe { libc::kill(child as libc::pid_t, 0) } != 0).then_some(())
    });
    assert!(gone.is_some(), "tendond {child} still runs\n{stderr}");
}

fn read_pid(path: &std::path::Path) -> Option<u32> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}
