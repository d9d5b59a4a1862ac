mod common;

use control::{ControllerConfig, ControllerKind, Mode};

#[test]
fn nmpc_keeps_the_peak_under_the_threshold_at_a1_t04() {
    let config = ControllerConfig::default().with_configured_sources();
    let run = common::closed_loop(ControllerKind::Nmpc, &config, 1.0, 0.4, 10);
    let modes: Vec<_> = run.commands.iter().map(|c| c.mode).collect();
    let fallbacks = modes
        .iter()
        .filter(|m| !matches!(m, Mode::Idle | Mode::Assisting))
        .count();
    eprintln!(
        "peaks {:?}",
        run.hop_peaks_n
            .iter()
            .map(|p| p.round())
            .collect::<Vec<_>>()
    );
    eprintln!(
        "max F_ac {:.1}, non-nominal modes {fallbacks}",
        run.max_actuator_n
    );
    for (hop, peak) in run.hop_peaks_n.iter().enumerate().skip(1) {
        assert!(*peak <= 3000.0 * 1.002, "hop {}: {peak:.1} N", hop + 1);
    }
    assert!(run.max_actuator_n <= 1500.0 && run.min_actuator_n >= 0.0);
}
