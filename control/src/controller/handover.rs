//! A controller built with new settings takes over from the one in force
//! without forgetting the person: what it has learnt from the samples (the
//! excitation belief's state where both keep the same kind, the mass
//! estimate) and where the assistance stands move over.
//! Only fields are exchanged, so a hand-over allocates nothing and can run
//! between two updates of a real-time loop.

use super::Controller;

impl Controller {
    /// Takes over the person's state from `old`, the controller in force
    /// until now (left with this one's fresh state, to be dropped elsewhere).
    /// `keep_mass`: carry the mass estimate over; false when the new
    /// settings change the body mass believed, which it then starts from.
    /// The plans (the NMPC's and the PD's error history) start afresh, as
    /// they do at every hop; the PD continues from the force applied now.
    pub fn take_over_from(&mut self, old: &mut Controller, keep_mass: bool) {
        let same_predictor = self.config.excitation_predictor == old.config.excitation_predictor;
        self.belief.take_over_from(&mut old.belief, same_predictor);
        self.last_observed_t_s = old.last_observed_t_s;
        self.last_force_n = old.last_force_n;
        if let Some(pd) = self.law.pd_mut() {
            pd.reset(old.last_force_n);
        }
        self.counters = old.counters;
        if keep_mass {
            // The estimate keeps running whatever the source; the model
            // takes it only when the mass is estimated (else it was built
            // with the configured mass).
            std::mem::swap(&mut self.mass, &mut old.mass);
            if self.config.mass_source == crate::MassSource::Estimated {
                self.apply_mass(self.mass.estimate_kg());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::{Controller, ControllerConfig, ControllerKind};
    use model::{HalfSine, Model, Params};

    /// Runs `c` in closed loop on the plant for `seconds` of hopping, from `t0_s`.
    fn hop(c: &mut Controller, plant: &Model, s: &mut model::PlantState, t0_s: f64, seconds: f64) {
        let u = HalfSine::new(1.0, 0.4);
        let mut force_n = 0.0;
        for k in 0..(seconds / plant.dt_s()) as usize {
            let t = t0_s + k as f64 * plant.dt_s();
            let o = crate::measure_state(t, s, plant.tendon_force_of(s), u.at(t), force_n);
            if k % 40 == 0 {
                force_n = c.update(&o).actuator_force_n;
            } else {
                c.observe(&o);
            }
            *s = plant.rk4_step(s, u.at(t), force_n, plant.dt_s());
        }
    }

    fn build(threshold_n: f64, kind: ControllerKind) -> Controller {
        let mut config = ControllerConfig::default();
        config.limits.threshold_n = threshold_n;
        Controller::new(kind, &config, &Params::default(), HalfSine::new(1.0, 0.4)).unwrap()
    }

    #[test]
    fn a_new_controller_keeps_what_the_old_one_learnt() {
        let plant = Model::new(&Params::default());
        let start = plant.static_equilibrium();
        // Two identical runs: one goes on, the other hands over.
        let (mut s_on, mut s_old) = (start, start);
        let mut on = build(3000.0, ControllerKind::Nmpc);
        let mut old = build(3000.0, ControllerKind::Nmpc);
        hop(&mut on, &plant, &mut s_on, 0.0, 2.0);
        hop(&mut old, &plant, &mut s_old, 0.0, 2.0);
        let (updates, mass_kg) = (old.counters().updates, old.mass_estimate_kg());
        let mut new = build(2800.0, ControllerKind::Pd);
        new.take_over_from(&mut old, true);
        assert_eq!(new.counters().updates, updates);
        // The old model follows its estimate to within the mass resolution.
        assert!(
            (new.mass_estimate_kg() - mass_kg).abs() <= 0.011,
            "{mass_kg}"
        );
        assert_eq!(new.config().limits.threshold_n, 2800.0);
        // The excitation predictor saw only the measured excitation, the
        // same in every run: the new controller expects what the one that
        // went on expects, and one that starts afresh does not.
        let mut fresh = build(2800.0, ControllerKind::Pd);
        let (mut s_new, mut s_fresh) = (s_old, s_old);
        hop(&mut on, &plant, &mut s_on, 2.0, 0.05);
        hop(&mut new, &plant, &mut s_new, 2.0, 0.05);
        hop(&mut fresh, &plant, &mut s_fresh, 2.0, 0.05);
        let expected = |c: &Controller| c.excitation_prediction().excitation.to_vec();
        assert_eq!(expected(&new), expected(&on));
        assert_ne!(expected(&fresh), expected(&on));
    }

    #[test]
    fn a_new_mass_belief_starts_its_own_estimate() {
        let plant = Model::new(&Params::default());
        let mut s = plant.static_equilibrium();
        let mut old = build(3000.0, ControllerKind::Nmpc);
        hop(&mut old, &plant, &mut s, 0.0, 1.0);
        let mut params = Params::default();
        params.body.mass_kg = 50.0;
        let config = ControllerConfig::default();
        let mut new = Controller::new(
            ControllerKind::Nmpc,
            &config,
            &params,
            HalfSine::new(1.0, 0.4),
        )
        .unwrap();
        new.take_over_from(&mut old, false);
        assert_eq!(new.mass_estimate_kg(), 50.0);
    }
}
