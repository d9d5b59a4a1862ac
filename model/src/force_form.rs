//! The paper's own state form x = [F_T, L_MT, L̇_MT] (its eq. 7), with the
//! activation trajectory given from outside. Same model as `plant` while the
//! tendon is taut; the controller's inner model uses it because the tendon
//! force, which the cost and the bound act on, is then a state.

use crate::{Model, PlantState, Scalar};

/// x = [F_T, L_MT, L̇_MT] of the paper's eq. (7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceState<D> {
    pub tendon_force_n: D,
    pub mtu_length_m: D,
    pub mtu_velocity_mps: D,
}

impl<D: Scalar> ForceState<D> {
    pub fn to_array(&self) -> [D; 3] {
        [
            self.tendon_force_n,
            self.mtu_length_m,
            self.mtu_velocity_mps,
        ]
    }

    pub fn from_array(x: [D; 3]) -> Self {
        Self {
            tendon_force_n: x[0],
            mtu_length_m: x[1],
            mtu_velocity_mps: x[2],
        }
    }
}

impl ForceState<f64> {
    /// self + h·d.
    fn axpy(&self, h: f64, d: &Self) -> Self {
        Self {
            tendon_force_n: self.tendon_force_n + h * d.tendon_force_n,
            mtu_length_m: self.mtu_length_m + h * d.mtu_length_m,
            mtu_velocity_mps: self.mtu_velocity_mps + h * d.mtu_velocity_mps,
        }
    }
}

impl Model {
    /// Fibre length and cos α implied by a tendon force and an MTU length:
    /// L_T = L_ts (1 + f_T⁻¹(F_T/F0)), x = L_MT − L_T, L_M = sqrt(x² + w²).
    #[inline]
    pub fn fiber_from_tendon_force<D: Scalar>(&self, tendon_force_n: D, mtu_length_m: D) -> (D, D) {
        let strain = self
            .tendon
            .strain(tendon_force_n * (1.0 / self.max_isometric_force_n));
        let tendon_length = (strain + 1.0) * self.tendon_slack_length_m;
        let projected = mtu_length_m - tendon_length;
        let fiber = (projected * projected + self.fiber_width_m * self.fiber_width_m).sqrt();
        (fiber, projected / fiber)
    }

    /// ẋ of the force form: Ḟ_T = k_T(ε)(L̇_MT − L̇_M / cos α) (eq. 6a with
    /// constant-width pennation), L̈_MT from eq. (6b).
    #[inline]
    pub fn force_derivative<D: Scalar>(
        &self,
        x: &ForceState<D>,
        activation: f64,
        actuator_force_n: f64,
    ) -> ForceState<D> {
        let f0 = self.max_isometric_force_n;
        let (fiber, cos_pennation) = self.fiber_from_tendon_force(x.tendon_force_n, x.mtu_length_m);
        let fiber_velocity =
            self.fiber_velocity_mps(D::from(activation), fiber, cos_pennation, x.tendon_force_n);
        let strain = self.tendon.strain(x.tendon_force_n * (1.0 / f0));
        let stiffness_n_per_m = self.tendon.stiffness(strain) * (f0 / self.tendon_slack_length_m);
        ForceState {
            tendon_force_n: stiffness_n_per_m
                * (x.mtu_velocity_mps - fiber_velocity / cos_pennation),
            mtu_length_m: x.mtu_velocity_mps,
            mtu_velocity_mps: self.mtu_acceleration_mps2(x.tendon_force_n, actuator_force_n),
        }
    }

    /// One classic RK4 step of the force form over `h_s`, with the activation
    /// a0 at the start, a_mid in the middle and a1 at the end, and the
    /// actuator force held: the controller's rollout and the peer's share it.
    pub fn force_rk4_step(
        &self,
        x: &ForceState<f64>,
        (a0, a_mid, a1): (f64, f64, f64),
        actuator_force_n: f64,
        h_s: f64,
    ) -> ForceState<f64> {
        let k1 = self.force_derivative(x, a0, actuator_force_n);
        let k2 = self.force_derivative(&x.axpy(0.5 * h_s, &k1), a_mid, actuator_force_n);
        let k3 = self.force_derivative(&x.axpy(0.5 * h_s, &k2), a_mid, actuator_force_n);
        let k4 = self.force_derivative(&x.axpy(h_s, &k3), a1, actuator_force_n);
        x.axpy(h_s / 6.0, &k1)
            .axpy(h_s / 3.0, &k2)
            .axpy(h_s / 3.0, &k3)
            .axpy(h_s / 6.0, &k4)
    }

    /// The force-form state of a plant state.
    pub fn force_state_of(&self, s: &PlantState) -> ForceState<f64> {
        ForceState {
            tendon_force_n: self.tendon_force_of(s),
            mtu_length_m: s.mtu_length_m,
            mtu_velocity_mps: s.mtu_velocity_mps,
        }
    }

    /// The plant state of a force-form state and an activation. When the
    /// tendon is slack the force does not fix the fibre; it is then placed
    /// where the tendon is exactly at slack length.
    pub fn plant_state_of(&self, x: &ForceState<f64>, activation: f64) -> PlantState {
        let (fiber, _) = self.fiber_from_tendon_force(x.tendon_force_n.max(0.0), x.mtu_length_m);
        PlantState {
            activation,
            fiber_length_m: fiber.max(self.min_fiber_length_m),
            mtu_length_m: x.mtu_length_m,
            mtu_velocity_mps: x.mtu_velocity_mps,
        }
    }
}
