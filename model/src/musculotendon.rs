//! The musculotendon unit: geometry, fibre velocity (the paper's eq. 5) and
//! activation dynamics, from parameters turned once into the constants the
//! equations use.

use crate::Scalar;
use crate::curves::{ForceVelocity, PassiveCurve, TendonCurve, active_force_length};
use crate::params::Params;
use crate::stage_near::{ToeNear, ToeSeries};

/// Fibres never shorten past the length at which their pennation would reach
/// this angle: the constant-width geometry has no solution beyond 90°, and a
/// slack tendon with an active muscle (the body lifted by the actuator) would
/// otherwise drive the fibre there in finite time.
pub const MAX_PENNATION_DEG: f64 = 84.0;

/// Constants of the hopping plant, derived once from `Params`.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// F0.
    max_isometric_force_n: f64,
    /// L_opt.
    optimal_fiber_length_m: f64,
    /// L_ts.
    tendon_slack_length_m: f64,
    /// w = L_opt sin α0, the constant height of the pennation triangle.
    fiber_width_m: f64,
    /// Shortest admissible fibre, w / sin(MAX_PENNATION_DEG).
    min_fiber_length_m: f64,
    /// V_max.
    max_velocity_mps: f64,
    damping: f64,
    force_velocity: ForceVelocity,
    passive: PassiveCurve,
    tendon: TendonCurve,
    tau_activation_s: f64,
    tau_deactivation_s: f64,
    mass_kg: f64,
    gravity_mps2: f64,
    /// r = l_in / l_out.
    lever_ratio: f64,
    /// RK4 step of the plant.
    dt_s: f64,
    /// Constants the equations use at every evaluation; kept in step with the
    /// fields above by `new` and the `with_*` builders, the only writers of
    /// the fields (they are private, so that a stale cache cannot compile).
    derived: Derived,
}

/// Reciprocals and products of parameters, computed once. A division costs
/// about ten multiplications, and divisions of constants would queue on the
/// same divider as the step's own divisions, which lie on its critical path.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Derived {
    /// 1 / L_opt.
    per_optimal_fiber_length: f64,
    /// 1 / L_ts.
    per_tendon_slack_length: f64,
    /// V_max / F0.
    velocity_per_force: f64,
    /// −r² / m.
    acceleration_per_force: f64,
    /// g r.
    gravity_on_lever: f64,
    /// 1 / τ_deact.
    per_tau_deactivation: f64,
    /// The tendon curve in lengths (see `tendon_force_near`).
    tendon: TendonInLengths,
}

/// f_T written in the tendon's length L_T = L_MT − x rather than its strain:
/// in the linear region F_T = (L_MT S + B) − x S, in the toe
/// F_T = A F0 (exp(L_MT K − k_T − x K) − 1), with the part in L_MT ready
/// before x. From the square root that gives x to F_T that is a
/// multiplication and a subtraction, where the strain's form chains six
/// operations: the plant's RK4 stage runs along that path.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct TendonInLengths {
    /// L_ts (1 + ε_toe): linear from it on.
    toe_end_length_m: f64,
    /// S = F0 k_lin / L_ts.
    linear_force_per_length: f64,
    /// B = F0 (f_toe − k_lin (1 + ε_toe)).
    linear_force_offset_n: f64,
    /// K = k_T / L_ts.
    toe_exponent_per_length: f64,
    /// A_T F0.
    toe_force_scale_n: f64,
    /// e^{K ΔL_T}'s series for a step's later stages.
    toe_series: ToeSeries,
}

impl Derived {
    fn of(m: &Model) -> Self {
        Self {
            per_optimal_fiber_length: 1.0 / m.optimal_fiber_length_m,
            per_tendon_slack_length: 1.0 / m.tendon_slack_length_m,
            velocity_per_force: m.max_velocity_mps / m.max_isometric_force_n,
            acceleration_per_force: -m.lever_ratio * m.lever_ratio / m.mass_kg,
            gravity_on_lever: m.gravity_mps2 * m.lever_ratio,
            per_tau_deactivation: 1.0 / m.tau_deactivation_s,
            tendon: TendonInLengths::of(m),
        }
    }
}

/// F_T V_max / F0 = value · factor + offset, for eq. (5): in the toe value
/// is the exponential, so that the scaling waits for nothing after it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ScaledTendonForce<D> {
    pub(crate) value: D,
    pub(crate) factor: f64,
    pub(crate) offset: f64,
}

impl<D> ScaledTendonForce<D> {
    /// The scaled force itself.
    #[inline(always)]
    pub(crate) fn of(value: D) -> Self {
        Self {
            value,
            factor: 1.0,
            offset: 0.0,
        }
    }
}

impl TendonInLengths {
    fn of(m: &Model) -> Self {
        let (t, f0, slack) = (m.tendon, m.max_isometric_force_n, m.tendon_slack_length_m);
        Self {
            toe_end_length_m: slack * (1.0 + t.toe_strain),
            linear_force_per_length: f0 * t.linear_stiffness / slack,
            linear_force_offset_n: f0 * (t.toe_force - t.linear_stiffness * (1.0 + t.toe_strain)),
            toe_exponent_per_length: t.toe_exponent / slack,
            toe_force_scale_n: f0 * t.toe_scale,
            toe_series: ToeSeries::new(t.toe_exponent / slack),
        }
    }
}

impl Model {
    /// The model of a parameter set, with the paper's linearised force-velocity relation.
    pub fn new(params: &Params) -> Self {
        crate::force_length_table::prepare();
        let m = &params.muscle;
        let alpha0 = m.pennation_at_optimal_deg.to_radians();
        let width = m.optimal_fiber_length_m * alpha0.sin();
        let (tau_activation_s, tau_deactivation_s) = if params.activation.swap_time_constants {
            (
                params.activation.tau_deactivation_s,
                params.activation.tau_activation_s,
            )
        } else {
            (
                params.activation.tau_activation_s,
                params.activation.tau_deactivation_s,
            )
        };
        let model = Self {
            max_isometric_force_n: m.max_isometric_force_n,
            optimal_fiber_length_m: m.optimal_fiber_length_m,
            tendon_slack_length_m: m.tendon_slack_length_m,
            fiber_width_m: width,
            min_fiber_length_m: width / MAX_PENNATION_DEG.to_radians().sin(),
            max_velocity_mps: m.max_velocity_lopt_per_s * m.optimal_fiber_length_m,
            damping: m.damping,
            force_velocity: ForceVelocity::Linear {
                slope: m.fv_slope,
                offset: m.fv_offset,
            },
            passive: PassiveCurve::new(m.passive.k_pe, m.passive.e0),
            tendon: TendonCurve::new(
                m.tendon.toe_scale,
                m.tendon.toe_exponent,
                m.tendon.toe_strain,
            ),
            tau_activation_s,
            tau_deactivation_s,
            mass_kg: params.body.mass_kg,
            gravity_mps2: params.body.gravity_mps2,
            lever_ratio: params.body.lever_ratio,
            dt_s: params.integration.dt_s,
            derived: Derived::default(),
        };
        model.refreshed()
    }

    // Read-only parameters: the fields change only through the builders.

    /// F0, the maximal isometric force (N).
    #[inline]
    pub fn max_isometric_force_n(&self) -> f64 {
        self.max_isometric_force_n
    }

    /// L_opt, the optimal fibre length.
    #[inline]
    pub fn optimal_fiber_length_m(&self) -> f64 {
        self.optimal_fiber_length_m
    }

    /// L_ts, the tendon slack length.
    #[inline]
    pub fn tendon_slack_length_m(&self) -> f64 {
        self.tendon_slack_length_m
    }

    /// w = L_opt sin α0, the constant height of the pennation triangle.
    #[inline]
    pub fn fiber_width_m(&self) -> f64 {
        self.fiber_width_m
    }

    /// Shortest admissible fibre, w / sin(MAX_PENNATION_DEG).
    #[inline]
    pub fn min_fiber_length_m(&self) -> f64 {
        self.min_fiber_length_m
    }

    /// V_max, the maximal shortening velocity.
    #[inline]
    pub fn max_velocity_mps(&self) -> f64 {
        self.max_velocity_mps
    }

    /// b, the normalised parallel damping of the fibre.
    #[inline]
    pub fn damping(&self) -> f64 {
        self.damping
    }

    /// f_V, the force-velocity relation.
    #[inline]
    pub fn force_velocity(&self) -> ForceVelocity {
        self.force_velocity
    }

    /// f_PE, the passive force-length curve.
    #[inline]
    pub fn passive(&self) -> PassiveCurve {
        self.passive
    }

    /// f_T, the tendon force-strain curve.
    #[inline]
    pub fn tendon(&self) -> TendonCurve {
        self.tendon
    }

    /// τ_act of the activation dynamics (after any swap of the parameters).
    #[inline]
    pub fn tau_activation_s(&self) -> f64 {
        self.tau_activation_s
    }

    /// τ_deact of the activation dynamics.
    #[inline]
    pub fn tau_deactivation_s(&self) -> f64 {
        self.tau_deactivation_s
    }

    /// m, the body mass the model carries.
    #[inline]
    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    /// g.
    #[inline]
    pub fn gravity_mps2(&self) -> f64 {
        self.gravity_mps2
    }

    /// r = l_in / l_out of the foot lever.
    #[inline]
    pub fn lever_ratio(&self) -> f64 {
        self.lever_ratio
    }

    /// The RK4 step of the plant.
    #[inline]
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// 1 / L_opt, cached.
    #[inline(always)]
    pub(crate) fn per_optimal_fiber_length(&self) -> f64 {
        self.derived.per_optimal_fiber_length
    }

    /// V_max / F0, cached.
    #[inline(always)]
    pub(crate) fn velocity_per_force(&self) -> f64 {
        self.derived.velocity_per_force
    }

    /// ∂L̈_MT/∂F_T = −r² / m, cached.
    #[inline(always)]
    pub(crate) fn acceleration_per_force(&self) -> f64 {
        self.derived.acceleration_per_force
    }

    /// The model with its derived constants recomputed from the fields.
    fn refreshed(mut self) -> Self {
        self.derived = Derived::of(&self);
        self
    }

    /// The same model with another body mass (the plant of a weight-belief run).
    pub fn with_mass(mut self, mass_kg: f64) -> Self {
        self.mass_kg = mass_kg;
        self.refreshed()
    }

    /// Changes the body mass in place (a controller's running estimate); allocates nothing.
    pub fn set_mass_kg(&mut self, mass_kg: f64) {
        self.mass_kg = mass_kg;
        self.derived = Derived::of(self);
    }

    /// The same model with another force-velocity relation (model validation).
    pub fn with_force_velocity(mut self, force_velocity: ForceVelocity) -> Self {
        self.force_velocity = force_velocity;
        self.refreshed()
    }

    /// The same model with another parallel damping (b = 0: the undamped variant).
    pub fn with_damping(mut self, damping: f64) -> Self {
        self.damping = damping;
        self.refreshed()
    }

    /// m g / r, the tendon force that holds the body still without the actuator.
    pub fn body_weight_on_tendon_n(&self) -> f64 {
        self.mass_kg * self.gravity_mps2 / self.lever_ratio
    }

    /// w², the square of the fibres' width (their height above the tendon line).
    #[inline(always)]
    pub(crate) fn fiber_width_squared(&self) -> f64 {
        self.fiber_width_m * self.fiber_width_m
    }

    /// x = sqrt(L_M² − w²): fibre length projected on the tendon line.
    #[inline]
    pub fn projected_fiber_length<D: Scalar>(&self, fiber_length_m: D) -> D {
        (fiber_length_m * fiber_length_m - self.fiber_width_m * self.fiber_width_m).sqrt()
    }

    /// Tendon strain ε = L_T / L_ts − 1 with L_T = L_MT − x.
    #[inline]
    pub fn tendon_strain<D: Scalar>(&self, mtu_length_m: D, projected_fiber_m: D) -> D {
        (mtu_length_m - projected_fiber_m) * self.derived.per_tendon_slack_length - 1.0
    }

    /// F_T = F0 f_T(ε).
    #[inline]
    pub fn tendon_force_n<D: Scalar>(&self, strain: D) -> D {
        self.tendon.force(strain) * self.max_isometric_force_n
    }

    /// L̇_M from the force balance F_T / cos α = F0 (a f_L f_V(ṽ) + f_PE + b ṽ).
    ///
    /// With the linear f_V this is the paper's eq. (5) in closed form; with a
    /// nonlinear f_V it is solved by a safeguarded Newton iteration (f64 only).
    #[inline]
    pub fn fiber_velocity_mps<D: Scalar>(
        &self,
        activation: D,
        fiber_length_m: D,
        cos_pennation: D,
        tendon_force_n: D,
    ) -> D {
        self.fiber_velocity_of_geometry(
            activation,
            fiber_length_m,
            cos_pennation * fiber_length_m,
            tendon_force_n,
        )
    }

    /// The same, from the projected fibre length x = L_M cos α: F_T / cos α =
    /// F_T L_M / x, so that eq. (5) costs one division on the step's critical
    /// path instead of three.
    #[inline]
    pub(crate) fn fiber_velocity_of_geometry<D: Scalar>(
        &self,
        activation: D,
        fiber_length_m: D,
        projected_fiber_m: D,
        tendon_force_n: D,
    ) -> D {
        let l = fiber_length_m * self.derived.per_optimal_fiber_length;
        self.fiber_velocity_from_curves(
            activation,
            fiber_length_m,
            projected_fiber_m,
            tendon_force_n,
            active_force_length(l),
            self.passive.force(l),
        )
    }

    /// The same, with f_L and f_PE at the fibre length already known.
    #[inline(always)]
    pub(crate) fn fiber_velocity_from_curves<D: Scalar>(
        &self,
        activation: D,
        fiber_length_m: D,
        projected_fiber_m: D,
        tendon_force_n: D,
        f_l: D,
        f_pe: D,
    ) -> D {
        let f0 = self.max_isometric_force_n;
        match self.force_velocity {
            ForceVelocity::Linear { slope, offset } => self.linear_fiber_velocity(
                (slope, offset),
                activation,
                fiber_length_m,
                projected_fiber_m,
                ScaledTendonForce::of(tendon_force_n * self.derived.velocity_per_force),
                f_l,
                f_pe,
            ),
            nonlinear => {
                let target = (tendon_force_n * fiber_length_m / projected_fiber_m).re() / f0;
                let active = activation.re() * f_l.re();
                let v = solve_force_balance(nonlinear, active, f_pe.re(), self.damping, target);
                self.above_pennation_limit(fiber_length_m, D::from(v * self.max_velocity_mps))
            }
        }
    }

    /// The paper's eq. (5), numerator and denominator both multiplied by x,
    /// with F_T given already scaled by V_max / F0 (`ScaledTendonForce`):
    /// the scaling then waits for neither F_T nor the reciprocal.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // eq. (5)'s own operands, each on its path
    pub(crate) fn linear_fiber_velocity<D: Scalar>(
        &self,
        (slope, offset): (f64, f64),
        activation: D,
        fiber_length_m: D,
        projected_fiber_m: D,
        tendon: ScaledTendonForce<D>,
        f_l: D,
        f_pe: D,
    ) -> D {
        // f_L arrives last (the fibre length's curve), so a slope and offset
        // wait for it already multiplied by the activation; F_T's own last
        // value meets L_M already multiplied by its factor.
        let numerator = tendon.value * (fiber_length_m * tendon.factor)
            + (fiber_length_m * tendon.offset
                - projected_fiber_m * (f_pe + f_l * (activation * offset)) * self.max_velocity_mps);
        let denominator = projected_fiber_m * (f_l * (activation * slope) + self.damping);
        self.above_pennation_limit(fiber_length_m, numerator * denominator.recip())
    }

    /// The fibre cannot shorten past its pennation limit.
    #[inline(always)]
    fn above_pennation_limit<D: Scalar>(&self, fiber_length_m: D, velocity: D) -> D {
        if fiber_length_m.re() <= self.min_fiber_length_m && velocity.re() < 0.0 {
            D::from(0.0)
        } else {
            velocity
        }
    }

    /// F_T, and F_T V_max / F0 for eq. (5), from L_MT and x: the strain's
    /// `tendon_force_n` to rounding (see `TendonInLengths`). In the toe the
    /// exponential comes from `toe`'s series where it serves, given ΔL_T
    /// from the state `toe` expands at (NaN and NONE for none: the exp);
    /// the toe's expansion at this state (NONE outside the toe) is returned
    /// for a step's later stages.
    #[inline(always)]
    pub(crate) fn tendon_force_near(
        &self,
        mtu_length_m: f64,
        projected_fiber_m: f64,
        (toe, tendon_offset_m): (&ToeNear, f64),
    ) -> ((f64, ScaledTendonForce<f64>), ToeNear) {
        let t = &self.derived.tendon;
        let per_force = self.derived.velocity_per_force;
        // Only the branch reads L_T; the forces take x last.
        let tendon_length_m = mtu_length_m - projected_fiber_m;
        if tendon_length_m <= self.tendon_slack_length_m {
            ((0.0, ScaledTendonForce::of(0.0)), ToeNear::NONE)
        } else if tendon_length_m < t.toe_end_length_m {
            let at_mtu = mtu_length_m * t.toe_exponent_per_length - self.tendon.toe_exponent;
            let y = at_mtu - projected_fiber_m * t.toe_exponent_per_length;
            let e = toe.exp(y, tendon_offset_m);
            // A_T F0 (e − 1) V_max / F0 with the − 1 left to eq. (5), where
            // it joins the terms that are ready before e: F_T's absolute
            // error stays at 1e-16 F0 where exp_m1 would keep it relative.
            let scale = t.toe_force_scale_n * per_force;
            (
                (
                    (e - 1.0) * t.toe_force_scale_n,
                    ScaledTendonForce {
                        value: e,
                        factor: scale,
                        offset: -scale,
                    },
                ),
                ToeNear::at(e, &t.toe_series),
            )
        } else {
            let s = t.linear_force_per_length;
            let at_mtu = mtu_length_m * s + t.linear_force_offset_n;
            (
                (
                    at_mtu - projected_fiber_m * s,
                    ScaledTendonForce::of(at_mtu * per_force - projected_fiber_m * (s * per_force)),
                ),
                ToeNear::NONE,
            )
        }
    }

    /// ȧ = (u − a)/τ with τ = τ_act (0.5 + 1.5a) rising, τ_deact / (0.5 + 1.5a) falling (Thelen 2003).
    #[inline]
    pub fn activation_rate(&self, excitation: f64, activation: f64) -> f64 {
        let difference = excitation - activation;
        // Deactivating needs no division that depends on the state.
        if excitation > activation {
            difference / (self.tau_activation_s * (0.5 + 1.5 * activation))
        } else {
            difference * (0.5 + 1.5 * activation) * self.derived.per_tau_deactivation
        }
    }

    /// L̈_MT = −(r²/m)(F_T + F_ac) + g r, the paper's eq. (6b) with W = m g.
    #[inline]
    pub fn mtu_acceleration_mps2<D: Scalar>(&self, tendon_force_n: D, actuator_force_n: f64) -> D {
        (tendon_force_n + actuator_force_n) * self.derived.acceleration_per_force
            + self.derived.gravity_on_lever
    }
}

/// Finds ṽ with a f_L f_V(ṽ) + f_PE + b ṽ = target. The left side is strictly
/// increasing in ṽ when b > 0, so a bracket and Newton steps that stay inside
/// it always converge; with b = 0 and no activation there may be no root, and
/// the bracket's end is returned (the undamped model's divergence).
fn solve_force_balance(
    force_velocity: ForceVelocity,
    active: f64,
    passive: f64,
    damping: f64,
    target: f64,
) -> f64 {
    let residual = |v: f64| {
        let (fv, dfv) = force_velocity.value_and_slope(v);
        (
            active * fv + passive + damping * v - target,
            active * dfv + damping,
        )
    };
    // Wide enough for any physical state: 50 V_max either way.
    let (mut lo, mut hi) = (-50.0, 50.0);
    let mut v = 0.0;
    for _ in 0..60 {
        let (r, dr) = residual(v);
        if r.abs() < 1e-12 {
            return v;
        }
        if r > 0.0 {
            hi = v;
        } else {
            lo = v;
        }
        let newton = if dr > 0.0 { v - r / dr } else { f64::NAN };
        v = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if hi - lo < 1e-13 {
            break;
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tendon_in_lengths_is_the_strain_form_to_rounding() {
        let m = Model::new(&Params::default());
        let x = 0.045;
        let toe_end = m.tendon_slack_length_m * (1.0 + m.tendon.toe_strain);
        // Slack, toe, across its end and deep into the linear region.
        for i in 0..=6000 {
            let tendon_length_m = m.tendon_slack_length_m * (0.99 + i as f64 * 1e-5);
            let mtu_length_m = tendon_length_m + x;
            let strain_form = m.tendon_force_n(m.tendon_strain(mtu_length_m, x));
            let ((force_n, scaled), _) =
                m.tendon_force_near(mtu_length_m, x, (&ToeNear::NONE, f64::NAN));
            let tolerance_n = 1e-9 * m.max_isometric_force_n;
            assert!(
                (force_n - strain_form).abs() < tolerance_n,
                "L_T / L_ts = {}: {force_n} N against {strain_form} N",
                tendon_length_m / m.tendon_slack_length_m,
            );
            let scaled = scaled.value * scaled.factor + scaled.offset;
            let expected = force_n * m.derived.velocity_per_force;
            assert!((scaled - expected).abs() <= 1e-12 * m.max_velocity_mps);
            if tendon_length_m <= m.tendon_slack_length_m {
                assert_eq!(force_n, 0.0);
            }
            if tendon_length_m > toe_end {
                assert!(force_n > m.max_isometric_force_n * m.tendon.toe_force);
            }
        }
    }
}
