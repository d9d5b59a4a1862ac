//! Static equilibrium at zero activation: the passive fibre carries the whole
//! load m g / r, the body is at rest.

use crate::{Model, PlantState};

impl Model {
    /// The rest state of MODEL.md: a = 0, L̇_MT = 0, F0 f_PE(l) cos α = m g / r.
    pub fn static_equilibrium(&self) -> PlantState {
        let load = self.body_weight_on_tendon_n();
        let f0 = self.max_isometric_force_n();
        let l_opt = self.optimal_fiber_length_m();
        // Passive force times cos α grows monotonically with l above 1: bisect.
        let holding = |l: f64| {
            let fiber = l * l_opt;
            let cos = self.projected_fiber_length(fiber) / fiber;
            f0 * self.passive().force(l) * cos - load
        };
        let (mut lo, mut hi) = (1.0, 1.0);
        while holding(hi) < 0.0 && hi < 10.0 {
            hi += 0.25;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if holding(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let fiber = 0.5 * (lo + hi) * l_opt;
        let strain = self.tendon().strain(load / f0);
        PlantState {
            activation: 0.0,
            fiber_length_m: fiber,
            mtu_length_m: self.projected_fiber_length(fiber)
                + self.tendon_slack_length_m() * (1.0 + strain),
            mtu_velocity_mps: 0.0,
        }
    }
}
