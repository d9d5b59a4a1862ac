//! Whether a parameter set's explicit RK4 step stays finite over a reference
//! hop. Every value can be inside its own range while the combination is too
//! stiff for the step (a steep tendon toe with fast fibres): the plant then
//! turns to NaN within milliseconds, so a file is refused at load instead.

use crate::{HalfSine, Model};

/// The reference hop the step is tried on: full excitation for 0.4 s, from
/// rest, unassisted (the hop of the tests and the studies).
const PROBE_AMPLITUDE: f64 = 1.0;
const PROBE_PERIOD_S: f64 = 0.4;

impl Model {
    /// The first time (s from rest) at which one reference hop at the
    /// model's step is no longer finite, if it ever is not.
    pub fn diverges_at_s(&self) -> Option<f64> {
        let hop = HalfSine::new(PROBE_AMPLITUDE, PROBE_PERIOD_S);
        let mut s = self.static_equilibrium();
        let steps = (PROBE_PERIOD_S / self.dt_s()).round() as usize;
        for k in 0..=steps {
            let t_s = k as f64 * self.dt_s();
            if !(s.is_finite() && self.tendon_force_of(&s).is_finite()) {
                return Some(t_s);
            }
            s = self.rk4_step(&s, hop.at(t_s), 0.0, self.dt_s());
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use crate::{Model, Params};

    #[test]
    fn the_reference_set_is_stable_and_a_steep_toe_with_fast_fibres_is_not() {
        let mut p = Params::default();
        assert_eq!(Model::new(&p).diverges_at_s(), None);
        p.muscle.tendon.toe_exponent = 929.0;
        p.muscle.max_velocity_lopt_per_s = 95.0;
        assert!(p.validate().is_ok(), "each value is inside its own range");
        let t_s = Model::new(&p).diverges_at_s().expect("diverges");
        assert!(t_s < 0.4, "{t_s}");
    }

    #[test]
    fn a_file_whose_plant_diverges_is_refused_naming_the_step() {
        let text =
            "[muscle]\nmax_velocity_per_lopt = 95.0\n\n[muscle.tendon]\ntoe_exponent = 929.0\n";
        let e = Params::from_toml_str(text, "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(
                "parameter file p.toml: `integration.dt` = 0.00025: the plant's RK4 step"
            ),
            "{e}"
        );
        let stiff_but_stable = "[muscle.tendon]\ntoe_exponent = 929.0\n";
        assert!(Params::from_toml_str(stiff_but_stable, "p.toml").is_ok());
    }
}
