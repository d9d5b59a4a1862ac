//! The paper's own state form x = [F_T, L_MT, L̇_MT] (its eq. 7), with the
//! activation trajectory given from outside. Same model as `plant` while the
//! tendon is taut; the controller's inner model uses it because the tendon
//! force, which the cost and the bound act on, is then a state.

use crate::expansion::FiberCurves;
use crate::{Dual64, ForceVelocity, Model, PlantState, Scalar};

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
            .tendon()
            .strain(tendon_force_n * (1.0 / self.max_isometric_force_n()));
        let tendon_length = (strain + 1.0) * self.tendon_slack_length_m();
        let projected = mtu_length_m - tendon_length;
        let fiber = (projected * projected + self.fiber_width_m() * self.fiber_width_m()).sqrt();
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
        let f0 = self.max_isometric_force_n();
        let (fiber, cos_pennation) = self.fiber_from_tendon_force(x.tendon_force_n, x.mtu_length_m);
        let fiber_velocity =
            self.fiber_velocity_mps(D::from(activation), fiber, cos_pennation, x.tendon_force_n);
        let strain = self.tendon().strain(x.tendon_force_n * (1.0 / f0));
        let stiffness_n_per_m =
            self.tendon().stiffness(strain) * (f0 / self.tendon_slack_length_m());
        ForceState {
            tendon_force_n: stiffness_n_per_m
                * (x.mtu_velocity_mps - fiber_velocity / cos_pennation),
            mtu_length_m: x.mtu_velocity_mps,
            mtu_velocity_mps: self.mtu_acceleration_mps2(x.tendon_force_n, actuator_force_n),
        }
    }

    /// f(x, a, 0) and the row-major ∂f/∂x of the force form in one pass.
    ///
    /// With the paper's linear force-velocity relation the Jacobian is
    /// derived by hand: the same transcendental calls as one evaluation of f
    /// instead of three dual-number passes. Any other relation takes the dual
    /// passes (its fibre velocity comes from a Newton solve whose sensitivity
    /// the dual numbers do not carry either).
    pub fn force_linearisation(
        &self,
        x: &ForceState<f64>,
        activation: f64,
    ) -> ([f64; 3], [[f64; 3]; 3]) {
        match self.force_velocity() {
            ForceVelocity::Linear { slope, offset } => {
                self.linear_force_linearisation(x, activation, slope, offset)
            }
            _ => self.dual_force_linearisation(x, activation),
        }
    }

    /// The hand-derived pass of `force_linearisation` (f_V = k1 ṽ + k2).
    fn linear_force_linearisation(
        &self,
        x: &ForceState<f64>,
        activation: f64,
        k1: f64,
        k2: f64,
    ) -> ([f64; 3], [[f64; 3]; 3]) {
        let f0 = self.max_isometric_force_n();
        let lts = self.tendon_slack_length_m();
        let (force, velocity) = (x.tendon_force_n, x.mtu_velocity_mps);
        // Geometry: ε(F), projected fibre p = L_MT − L_ts (1 + ε), L_M = sqrt(p² + w²).
        let (strain, dstrain_ds) = self.tendon().strain_and_slope(force * (1.0 / f0));
        let dstrain_df = dstrain_ds * (1.0 / f0);
        let p = x.mtu_length_m - (strain + 1.0) * lts;
        let dp_df = -lts * dstrain_df;
        let fiber = (p * p + self.fiber_width_m() * self.fiber_width_m()).sqrt();
        let cos = p / fiber;
        // Curves at l = L_M / L_opt, with dl/dp = cos α / L_opt.
        let per_lopt = self.per_optimal_fiber_length();
        let l = fiber * per_lopt;
        let dl_dp = cos * per_lopt;
        let (f_l, df_l) = crate::force_length_table::active_force_length_and_slope_tabulated(l);
        let (f_pe, df_pe) = self.passive().force_and_slope(l);
        // eq. (5) times p: v = c (F L_M − p G F0) / (p H).
        let g = f_pe + activation * f_l * k2;
        let dg_dp = (df_pe + activation * k2 * df_l) * dl_dp;
        let hh = activation * f_l * k1 + self.damping();
        let dh_dp = activation * k1 * df_l * dl_dp;
        let numerator = force * fiber - p * g * f0;
        let dnum_dp = force * cos - g * f0 - p * dg_dp * f0;
        let denominator = p * hh;
        let dden_dp = hh + p * dh_dp;
        let c = self.velocity_per_force();
        let per_den = 1.0 / denominator;
        let mut v = numerator * per_den * c;
        let mut dv_df = fiber * per_den * c;
        let mut dv_dp = (dnum_dp - numerator * per_den * dden_dp) * per_den * c;
        if fiber <= self.min_fiber_length_m() && v < 0.0 {
            (v, dv_df, dv_dp) = (0.0, 0.0, 0.0);
        }
        // q = v / cos α, with dcos α/dp = w² / L_M³.
        let per_cos = 1.0 / cos;
        let q = v * per_cos;
        let dcos_dp = self.fiber_width_m() * self.fiber_width_m() / (fiber * fiber * fiber);
        let dq_dp = dv_dp * per_cos - q * per_cos * dcos_dp;
        let dq_df = dv_df * per_cos + dq_dp * dp_df;
        let (stiffness, dstiffness) = self
            .tendon()
            .stiffness_and_slope_at_force(force * (1.0 / f0));
        let k_scale = f0 / lts;
        let k_t = stiffness * k_scale;
        let rate = [
            k_t * (velocity - q),
            velocity,
            self.mtu_acceleration_mps2(force, 0.0),
        ];
        let jacobian = [
            [
                dstiffness * k_scale * dstrain_df * (velocity - q) - k_t * dq_df,
                -k_t * dq_dp,
                k_t,
            ],
            [0.0, 0.0, 1.0],
            [self.acceleration_per_force(), 0.0, 0.0],
        ];
        (rate, jacobian)
    }

    /// `force_linearisation` by one forward-mode dual pass per state component.
    pub fn dual_force_linearisation(
        &self,
        x: &ForceState<f64>,
        activation: f64,
    ) -> ([f64; 3], [[f64; 3]; 3]) {
        let xa = x.to_array();
        let mut rate = [0.0; 3];
        let columns: [[f64; 3]; 3] = std::array::from_fn(|c| {
            let seeded: [Dual64; 3] =
                std::array::from_fn(|k| Dual64::new(xa[k], if k == c { 1.0 } else { 0.0 }));
            let d = self.force_derivative(&ForceState::from_array(seeded), activation, 0.0);
            let d = d.to_array();
            rate = d.map(|out| out.re);
            d.map(|out| out.eps)
        });
        let jacobian = std::array::from_fn(|r| std::array::from_fn(|c| columns[c][r]));
        (rate, jacobian)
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
        // As the plant's step: the fibre curves of stages 2 to 4 come from
        // their expansion at the stage-1 fibre length.
        let (k1, curves) = self.force_stage(x, a0, actuator_force_n, |l| {
            let curves = FiberCurves::at(l, &self.passive());
            (curves.at_origin(), curves)
        });
        let near = |l: f64| (curves.near(l, &self.passive()), ());
        let (k2, _) = self.force_stage(&x.axpy(0.5 * h_s, &k1), a_mid, actuator_force_n, near);
        let (k3, _) = self.force_stage(&x.axpy(0.5 * h_s, &k2), a_mid, actuator_force_n, near);
        let (k4, _) = self.force_stage(&x.axpy(h_s, &k3), a1, actuator_force_n, near);
        x.axpy(h_s / 6.0, &k1)
            .axpy(h_s / 3.0, &k2)
            .axpy(h_s / 3.0, &k3)
            .axpy(h_s / 6.0, &k4)
    }

    /// `force_derivative` in f64 with the fibre curves from `curves` (given
    /// l = L_M / L_opt), which also returns what the caller keeps of them.
    /// The tendon strain is inverted once, and the toe's stiffness needs no
    /// exp: f_T = A (e^{kε} − 1) gives k_T = k (A + f_T).
    #[inline(always)]
    fn force_stage<C>(
        &self,
        x: &ForceState<f64>,
        activation: f64,
        actuator_force_n: f64,
        curves: impl Fn(f64) -> ((f64, f64), C),
    ) -> (ForceState<f64>, C) {
        let f0 = self.max_isometric_force_n();
        let force = x.tendon_force_n * (1.0 / f0);
        let t = self.tendon();
        let strain = t.strain(force);
        let (stiffness, _) = t.stiffness_and_slope_at_force(force);
        let projected = x.mtu_length_m - (strain + 1.0) * self.tendon_slack_length_m();
        let fiber = (projected * projected + self.fiber_width_m() * self.fiber_width_m()).sqrt();
        let ((f_l, f_pe), kept) = curves(fiber * self.per_optimal_fiber_length());
        let v = self.fiber_velocity_from_curves(
            activation,
            fiber,
            projected,
            x.tendon_force_n,
            f_l,
            f_pe,
        );
        let rate = ForceState {
            tendon_force_n: stiffness
                * (f0 / self.tendon_slack_length_m())
                * (x.mtu_velocity_mps - v * fiber / projected),
            mtu_length_m: x.mtu_velocity_mps,
            mtu_velocity_mps: self.mtu_acceleration_mps2(x.tendon_force_n, actuator_force_n),
        };
        (rate, kept)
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
            fiber_length_m: fiber.max(self.min_fiber_length_m()),
            mtu_length_m: x.mtu_length_m,
            mtu_velocity_mps: x.mtu_velocity_mps,
        }
    }
}
