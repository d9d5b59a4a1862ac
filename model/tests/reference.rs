//! MODEL.md's reference values and the reference trace, to 0.1 %.

use model::{HalfSine, HopPeaks, Model, Params};

/// Runs `hops` hops open loop from the static equilibrium and returns the per-hop peaks.
fn hop_peaks(model: &Model, amplitude: f64, period_s: f64, hops: usize) -> Vec<f64> {
    let excitation = HalfSine::new(amplitude, period_s);
    let mut state = model.static_equilibrium();
    let mut peaks = HopPeaks::new(hops);
    let steps = (hops as f64 * period_s / model.dt_s()).round() as usize;
    for k in 0..steps {
        let t = k as f64 * model.dt_s();
        peaks.record(excitation.hop_index(t), model.tendon_force_of(&state));
        state = model.rk4_step(&state, excitation.at(t), 0.0, model.dt_s());
    }
    peaks.peaks_n().to_vec()
}

fn close(actual: f64, expected: f64, rel: f64) -> bool {
    (actual - expected).abs() <= rel * expected.abs()
}

#[test]
fn static_equilibrium_matches_model_md() {
    let model = Model::new(&Params::default());
    let s = model.static_equilibrium();
    assert!(close(s.fiber_length_m, 0.0713210, 1e-5), "{s:?}");
    assert!(close(s.mtu_length_m, 0.366187, 1e-5), "{s:?}");
    let f = model.tendon_force_of(&s);
    assert!(close(f, 1030.05, 1e-6), "F_T0 = {f}");
    let cos = model.outputs(&s).cos_pennation;
    assert!((cos.acos().to_degrees() - 15.80).abs() < 0.01);
}

#[test]
fn hop_peaks_match_model_md_at_a1_t04() {
    let model = Model::new(&Params::default());
    let expected = [
        1902.7, 3094.2, 3356.5, 3395.5, 3394.9, 3391.4, 3389.8, 3389.3, 3389.2, 3389.2,
    ];
    let peaks = hop_peaks(&model, 1.0, 0.4, 10);
    for (k, (p, e)) in peaks.iter().zip(expected).enumerate() {
        assert!(
            close(*p, e, 1e-3),
            "hop {}: {p:.1} N, MODEL.md {e} N",
            k + 1
        );
    }
}

#[test]
fn max_peak_matches_model_md_at_a005_t025() {
    let model = Model::new(&Params::default());
    let peaks = hop_peaks(&model, 0.05, 0.25, 10);
    let max = peaks.iter().copied().fold(0.0, f64::max);
    assert!(
        close(max, 1136.0, 1e-3),
        "max {max:.1} N, MODEL.md 1136.0 N"
    );
}
