//! The invariants of tendond's configuration, checked on any text: the body
//! of the `tendond_config` fuzz target and of the test that replays its
//! corpus. Each check panics when an invariant breaks.

use control::{Controller, Measurement};
use model::{HalfSine, Model, Params};

use crate::config::TendondConfig;

const FILE: &str = "fuzz.toml";

/// `tendond --check-config` on `text`, then the promises of an accepted file:
/// checking it again accepts it, its serialised form reads back the same, and
/// the controller it builds answers every observation, plausible or not, with
/// a finite force inside `[controller.limits]`. `service.model_params` names
/// a file the fuzzer cannot provide: the reference parameters stand in.
pub fn check_config(text: &str) {
    let Ok(cfg) = TendondConfig::from_toml_str(text, FILE) else {
        return;
    };
    assert!(
        cfg.check(text, FILE).is_ok(),
        "accepted once, refused again"
    );
    assert!(cfg.service.controller.is_bounded(), "{cfg:?}");
    let written = toml::to_string(&cfg).expect("an accepted configuration serialises");
    let reread = TendondConfig::from_toml_str(&written, FILE)
        .unwrap_or_else(|e| panic!("its own serialisation is refused: {e}\n{written}"));
    assert_eq!(reread, cfg, "the serialisation reads back differently");

    let params = Params::default();
    let e = &cfg.expected_excitation;
    let expected = HalfSine::new(e.amplitude, e.period_s);
    let mut controller =
        match Controller::new(cfg.service.controller, &cfg.controller, &params, expected) {
            Ok(c) => c,
            Err(err) => {
                // Refused at construction: the message must name a file.
                let shown = TendondConfig::controller_error(text, FILE, &err).to_string();
                assert!(shown.contains(FILE), "{shown}");
                return;
            }
        };
    let (lo, hi) = (
        cfg.controller.limits.actuator_min_n,
        cfg.controller.limits.actuator_max_n,
    );
    for o in observations(&params) {
        let command = controller.update(&o);
        let f = command.actuator_force_n;
        assert!(
            f.is_finite() && (lo..=hi).contains(&f),
            "{o:?} -> {command:?} outside [{lo}, {hi}] with {cfg:?}"
        );
    }
}

/// States of the reference person near the peak of a hop (so that the
/// predictors trigger), then the edges of what a sample can carry.
pub fn observations(params: &Params) -> Vec<Measurement> {
    let plant = Model::new(params);
    let excitation = HalfSine::new(1.0, 0.4);
    let steps_per_zoh = (0.01 / plant.dt_s()).round().max(1.0) as usize;
    let mut s = plant.static_equilibrium();
    let mut out = Vec::new();
    for k in 0..(0.8 / plant.dt_s()) as usize {
        let t_s = k as f64 * plant.dt_s();
        if k % (3 * steps_per_zoh) == 0 && t_s > 0.5 {
            out.push(Measurement {
                time_s: t_s,
                tendon_force_n: plant.tendon_force_of(&s),
                mtu_length_m: s.mtu_length_m,
                mtu_velocity_mps: s.mtu_velocity_mps,
                activation: s.activation,
                excitation: excitation.at(t_s),
                applied_actuator_force_n: 0.0,
            });
        }
        s = plant.rk4_step(&s, excitation.at(t_s), 0.0, plant.dt_s());
    }
    let last = out.last().copied().unwrap_or_default();
    for (force_n, excitation) in [(f64::NAN, 0.5), (50_000.0, 2.0), (-1.0, -0.01)] {
        out.push(Measurement {
            tendon_force_n: force_n,
            excitation,
            applied_actuator_force_n: 20_000.0,
            ..last
        });
    }
    out
}
