//! The invariants of the parameter file and of the calibration's trace
//! reader, checked on any text: the bodies of the `model_params` and
//! `calibrate_trace` fuzz targets and of the test that replays their corpora.
//! Each check panics when an invariant breaks.

use control::{Controller, ControllerConfig, ControllerKind, Measurement};
use model::{HalfSine, Model, Params};

use crate::calibrate::{self, CalibrationError, recording::Recording};
use crate::simulate::Timing;

const FILE: &str = "fuzz-params.toml";

/// Longest trace the calibration itself is run on (samples): the fit's cost
/// grows with the trace, and the reader is what is fuzzed.
const MAX_CALIBRATED_SAMPLES: usize = 3000;

/// The loader of `--params` (plant-sim and tendond's `service.model_params`)
/// on `text`, then the promises of an accepted file: it validates again, its
/// serialised form reads back the same, the plant built from it rests in a
/// finite state and stays finite over a hop when its step divides the
/// command period, and a controller that believes it answers every
/// observation with a force inside the reference limits.
pub fn check_params(text: &str) {
    let Ok(params) = Params::from_toml_str(text, FILE) else {
        return;
    };
    assert!(params.validate().is_ok(), "accepted once, refused again");
    let written = params.to_toml_string();
    let reread = Params::from_toml_str(&written, FILE)
        .unwrap_or_else(|e| panic!("its own serialisation is refused: {e}\n{written}"));
    assert_eq!(reread, params, "the serialisation reads back differently");

    let Ok(limits) = control::ControlLimits::from_toml_str(text, FILE, &params) else {
        return;
    };
    let model = Model::new(&params);
    let timing = Timing {
        dt_s: model.dt_s(),
        zoh_s: limits.zoh_s,
    };
    if timing.steps_per_zoh().is_err() {
        return; // refused by the shells with exit code 2
    }
    let hop = hop_observations(&model);
    for o in &hop {
        assert!(
            o.is_finite(),
            "the plant of an accepted file diverged: {o:?}"
        );
    }
    let config = ControllerConfig::default();
    let Ok(mut controller) = Controller::new(
        ControllerKind::Pd,
        &config,
        &params,
        HalfSine::new(1.0, 0.4),
    ) else {
        return;
    };
    let (lo, hi) = (config.limits.actuator_min_n, config.limits.actuator_max_n);
    for o in &hop {
        let f = controller.update(o).actuator_force_n;
        assert!(f.is_finite() && (lo..=hi).contains(&f), "{o:?} -> {f}");
    }
}

/// One reference hop (A = 1, T = 0.4 s) of `model` from rest, unassisted,
/// observed every 10 ms.
fn hop_observations(model: &Model) -> Vec<Measurement> {
    let excitation = HalfSine::new(1.0, 0.4);
    let mut s = model.static_equilibrium();
    let every = (0.01 / model.dt_s()).round().max(1.0) as usize;
    let mut out = Vec::new();
    for k in 0..=(0.4 / model.dt_s()).round() as usize {
        let t_s = k as f64 * model.dt_s();
        if k % every == 0 {
            out.push(Measurement {
                time_s: t_s,
                tendon_force_n: model.tendon_force_of(&s),
                mtu_length_m: s.mtu_length_m,
                mtu_velocity_mps: s.mtu_velocity_mps,
                activation: s.activation,
                excitation: excitation.at(t_s),
                applied_actuator_force_n: 0.0,
            });
        }
        s = model.rk4_step(&s, excitation.at(t_s), 0.0, model.dt_s());
    }
    out
}

/// `plant-sim calibrate`'s reader on `text`, then the promises of an
/// accepted trace: one finite value per column and sample, time strictly
/// increasing, excitation in [0, 1], a finite duration and hop count; and a
/// calibration of it either refuses with a reason or returns valid, finite
/// estimates.
pub fn check_trace(text: &str) {
    let Ok(recording) = Recording::parse(text) else {
        return;
    };
    let n = recording.len();
    for column in [
        &recording.excitation,
        &recording.tendon_force_n,
        &recording.mtu_length_m,
        &recording.mtu_velocity_mps,
        &recording.actuator_force_n,
    ] {
        assert_eq!(column.len(), n);
        assert!(column.iter().all(|v| v.is_finite()));
    }
    assert!(recording.t_s.windows(2).all(|w| w[0] < w[1]));
    assert!(recording.t_s.iter().all(|t| t.is_finite()));
    assert!(recording.excitation.iter().all(|u| (0.0..=1.0).contains(u)));
    let duration_s = recording.duration_s();
    assert!(duration_s.is_finite() && duration_s >= 0.0, "{duration_s}");
    assert!(recording.hops() <= n.div_ceil(2));
    let _ = recording.to_string();

    if n > MAX_CALIBRATED_SAMPLES {
        return;
    }
    match calibrate::calibrate(
        &recording,
        &Params::default(),
        calibrate::DEFAULT_MAX_ITERATIONS,
    ) {
        Ok(c) => {
            assert!(c.params.validate().is_ok(), "{:?}", c.params);
            for v in [
                c.mass_kg.estimate,
                c.max_isometric_force_n.estimate,
                c.tendon_slack_length_m.estimate,
                c.tendon_normalized_stiffness.estimate,
                c.tendon_stiffness_n_per_m,
            ] {
                assert!(v.is_finite(), "{c:?}");
            }
        }
        Err(CalibrationError::Recording(e)) => panic!("read once, refused again: {e}"),
        Err(e) => assert!(!e.to_string().is_empty()),
    }
}
