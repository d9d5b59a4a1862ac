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

/// Table I's hardest hop (A = 0.95, T = 0.45 s, hop 4) reached 3001.1 N in
/// the 0.25 ms plant while the 5 ms collocation held the bound at its
/// points: the backed-off bound must hold it at F_th itself, on every hop,
/// without buying it by over-assisting.
#[test]
fn nmpc_holds_3000_n_between_the_collocation_points_on_the_hardest_condition() {
    let config = ControllerConfig::default().with_configured_sources();
    let run = common::closed_loop(ControllerKind::Nmpc, &config, 0.95, 0.45, 6);
    eprintln!("peaks {:.2?}", run.hop_peaks_n);
    for (hop, peak) in run.hop_peaks_n.iter().enumerate() {
        assert!(*peak <= 3000.0, "hop {}: {peak:.2} N", hop + 1);
    }
    for (hop, peak) in run.hop_peaks_n.iter().enumerate().skip(1) {
        assert!(
            *peak >= 2995.0,
            "hop {}: {peak:.2} N over-assisted",
            hop + 1
        );
    }
}
