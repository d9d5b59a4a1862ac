//! The shipped deploy/tendond.toml is exactly `tendond --print-default-config`.
//! If this fails after a default changed, regenerate it:
//!     cargo run -p service -- --print-default-config > deploy/tendond.toml

#[test]
fn the_shipped_config_is_the_default() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tendond"))
        .arg("--print-default-config")
        .output()
        .unwrap();
    assert!(out.status.success());
    let printed = String::from_utf8(out.stdout).unwrap();
    let shipped_path = concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/tendond.toml");
    let shipped = std::fs::read_to_string(shipped_path).unwrap();
    assert!(
        printed == shipped,
        "deploy/tendond.toml differs from `tendond --print-default-config`; regenerate it with\n  \
         cargo run -p service -- --print-default-config > deploy/tendond.toml"
    );
}

#[test]
fn the_shipped_config_loads() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/tendond.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tendond"))
        .args([
            "--config",
            path,
            "status",
            "--timeout-s",
            "0",
            "--instance",
            "deploy-check",
        ])
        .args([
            "--iox2-root",
            &format!("/tmp/tendond-deploy-check-{}/", std::process::id()),
        ])
        .args(["--iox2-prefix", &format!("iox2_dc{}_", std::process::id())])
        .output()
        .unwrap();
    // 1 = no daemon answered; 2 would be a configuration error.
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(format!("/tmp/tendond-deploy-check-{}/", std::process::id()));
    let _ = testkit::remove_prefix_leftovers(&format!("iox2_dc{}_", std::process::id()));
}
