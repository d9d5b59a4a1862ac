//! The plant's state form s = [a, L_M, L_MT, L̇_MT] and its RK4 integrator.
//!
//! Integrating the fibre length rather than the tendon force keeps the model
//! defined when the tendon goes slack (F_T = 0, where a force state would stick).

use crate::Model;
use crate::curves::{ForceVelocity, active_force_length};
use crate::expansion::FiberCurves;
use crate::force_length_table::R_PER_LENGTH;
use crate::stage_near::{ProjectionNear, ToeNear};

/// State of the hopping plant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantState {
    /// a, muscle activation in [0, 1].
    pub activation: f64,
    /// L_M.
    pub fiber_length_m: f64,
    /// L_MT.
    pub mtu_length_m: f64,
    /// L̇_MT, lengthening positive.
    pub mtu_velocity_mps: f64,
}

impl PlantState {
    #[inline]
    fn axpy(&self, h: f64, d: &PlantState) -> PlantState {
        PlantState {
            activation: self.activation + h * d.activation,
            fiber_length_m: self.fiber_length_m + h * d.fiber_length_m,
            mtu_length_m: self.mtu_length_m + h * d.mtu_length_m,
            mtu_velocity_mps: self.mtu_velocity_mps + h * d.mtu_velocity_mps,
        }
    }

    /// Whether every component is a finite number.
    pub fn is_finite(&self) -> bool {
        self.activation.is_finite()
            && self.fiber_length_m.is_finite()
            && self.mtu_length_m.is_finite()
            && self.mtu_velocity_mps.is_finite()
    }
}

/// What the plant reports of a state besides the state itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantOutputs {
    pub tendon_force_n: f64,
    pub tendon_strain: f64,
    pub cos_pennation: f64,
}

/// A later stage's offset from its step's start per unit of velocity: in
/// metres, in normalised fibre length (f_PE's expansion) and in f_L's
/// interval coordinate r, each one multiplication from the velocity.
#[derive(Debug, Clone, Copy)]
struct StageOffset {
    /// c h, the stage's offset in metres per m/s of L̇_M or L̇_MT (x's cubic
    /// and ΔL_T, see `stage_near`).
    step_s: f64,
    length: f64,
    interval: f64,
}

impl StageOffset {
    #[inline(always)]
    fn of(step_s: f64, per_optimal_fiber_length: f64) -> Self {
        let length_per_velocity = step_s * per_optimal_fiber_length;
        Self {
            step_s,
            length: length_per_velocity,
            interval: length_per_velocity * R_PER_LENGTH,
        }
    }

    /// The stage's displacement for the previous stage's L̇_M and L̇_MT.
    #[inline(always)]
    fn displacement(&self, fiber_velocity_mps: f64, mtu_velocity_mps: f64) -> Displacement {
        Displacement {
            fiber_m: fiber_velocity_mps * self.step_s,
            length: fiber_velocity_mps * self.length,
            interval: fiber_velocity_mps * self.interval,
            mtu_m: mtu_velocity_mps * self.step_s,
        }
    }
}

/// How far a state is from the one its step's expansions are at: ΔL_M in
/// metres, in normalised fibre length and in f_L's interval coordinate,
/// and ΔL_MT.
#[derive(Debug, Clone, Copy)]
struct Displacement {
    fiber_m: f64,
    length: f64,
    interval: f64,
    mtu_m: f64,
}

/// A step's expansions at its start state, which its later stages read.
#[derive(Debug, Clone, Copy)]
struct StepOrigin {
    curves: FiberCurves,
    projection: ProjectionNear,
    toe: ToeNear,
}

impl Model {
    /// F_T and the geometry of a plant state.
    #[inline]
    pub fn outputs(&self, s: &PlantState) -> PlantOutputs {
        let x = self.projected_fiber_length(s.fiber_length_m);
        let strain = self.tendon_strain(s.mtu_length_m, x);
        PlantOutputs {
            tendon_force_n: self.tendon_force_n(strain),
            tendon_strain: strain,
            cos_pennation: x / s.fiber_length_m,
        }
    }

    /// F_T of a plant state.
    #[inline]
    pub fn tendon_force_of(&self, s: &PlantState) -> f64 {
        self.outputs(s).tendon_force_n
    }

    /// ṡ for excitation u and actuator force F_ac.
    #[inline]
    pub fn plant_derivative(
        &self,
        s: &PlantState,
        excitation: f64,
        actuator_force_n: f64,
    ) -> PlantState {
        let l = s.fiber_length_m * self.per_optimal_fiber_length();
        let curves = (active_force_length(l), self.passive().force(l));
        let x = self.projected_fiber_length(s.fiber_length_m);
        let toe = (&ToeNear::NONE, f64::NAN);
        self.derivative_with_curves(s, excitation, actuator_force_n, curves, (x, toe))
            .0
    }

    /// ṡ with f_L, f_PE and x at the state's fibre length given, F_T of the
    /// state, which it computes on the way, and the toe's expansion there.
    // Always inlined: RK4 chains four of these, and a call returns the
    // derivative through memory, which adds to every stage's latency.
    #[inline(always)]
    fn derivative_with_curves(
        &self,
        s: &PlantState,
        excitation: f64,
        actuator_force_n: f64,
        (f_l, f_pe): (f64, f64),
        (x, toe): (f64, (&ToeNear, f64)),
    ) -> (PlantState, f64, ToeNear) {
        // `outputs` without cos α: the fibre velocity uses x directly, and
        // F_T comes from the tendon's length, not its strain.
        let ((tendon_force_n, scaled_tendon_force), toe_here) =
            self.tendon_force_near(s.mtu_length_m, x, toe);
        let fiber_velocity = match self.force_velocity() {
            ForceVelocity::Linear { slope, offset } => self.linear_fiber_velocity(
                (slope, offset),
                s.activation,
                s.fiber_length_m,
                x,
                scaled_tendon_force,
                f_l,
                f_pe,
            ),
            _ => self.fiber_velocity_from_curves(
                s.activation,
                s.fiber_length_m,
                x,
                tendon_force_n,
                f_l,
                f_pe,
            ),
        };
        let derivative = PlantState {
            activation: self.activation_rate(excitation, s.activation),
            fiber_length_m: fiber_velocity,
            mtu_length_m: s.mtu_velocity_mps,
            mtu_velocity_mps: self.mtu_acceleration_mps2(tendon_force_n, actuator_force_n),
        };
        (derivative, tendon_force_n, toe_here)
    }

    /// ṡ at a later stage of a step, `displacement` from the step's start.
    // A method rather than a closure: a closure here was not inlined, and
    // each stage became a call.
    #[inline(always)]
    fn later_stage(
        &self,
        (origin, excitation, actuator_force_n): (&StepOrigin, f64, f64),
        s: &PlantState,
        displacement: Displacement,
    ) -> PlantState {
        let l = s.fiber_length_m * self.per_optimal_fiber_length();
        let offsets = (displacement.length, displacement.interval);
        let at_fiber = origin.curves.near_offset(offsets, l, &self.passive());
        let x0 = origin.projection.origin_m();
        let (x, projection_offset_m) = match origin.projection.offset_at(displacement.fiber_m) {
            Some(dx) => (x0 + dx, dx),
            None => {
                let x = self.projected_fiber_length(s.fiber_length_m);
                (x, x - x0)
            }
        };
        let tendon_offset_m = displacement.mtu_m - projection_offset_m;
        self.derivative_with_curves(
            s,
            excitation,
            actuator_force_n,
            at_fiber,
            (x, (&origin.toe, tendon_offset_m)),
        )
        .0
    }

    /// A step's first stage from the exact curves at s: k1, the step's
    /// expansions at s and F_T of s.
    #[inline(always)]
    fn first_stage(
        &self,
        s: &PlantState,
        (excitation, actuator_force_n): (f64, f64),
    ) -> (PlantState, StepOrigin, f64) {
        let curves = FiberCurves::at(
            s.fiber_length_m * self.per_optimal_fiber_length(),
            &self.passive(),
        );
        let x0 = self.projected_fiber_length(s.fiber_length_m);
        let (k1, tendon_force_n, toe) = self.derivative_with_curves(
            s,
            excitation,
            actuator_force_n,
            curves.at_origin(),
            (x0, (&ToeNear::NONE, f64::NAN)),
        );
        let origin = StepOrigin {
            curves,
            projection: ProjectionNear::at(s.fiber_length_m, x0, self.fiber_width_squared()),
            toe,
        };
        (k1, origin, tendon_force_n)
    }

    /// Stages 2 to 4 of a step from s and its k1, and the step's sum.
    #[inline(always)]
    fn later_stages(
        &self,
        (s, k1): (&PlantState, &PlantState),
        origin: &StepOrigin,
        (excitation, actuator_force_n): (f64, f64),
        h: f64,
    ) -> PlantState {
        // Each later stage's offset from the start, from the previous
        // stage's velocities.
        let per_l_opt = self.per_optimal_fiber_length();
        let (half, whole) = (
            StageOffset::of(0.5 * h, per_l_opt),
            StageOffset::of(h, per_l_opt),
        );
        let stage = (origin, excitation, actuator_force_n);
        let s2 = s.axpy(0.5 * h, k1);
        let k2 = self.later_stage(
            stage,
            &s2,
            half.displacement(k1.fiber_length_m, k1.mtu_length_m),
        );
        let s3 = s.axpy(0.5 * h, &k2);
        let k3 = self.later_stage(
            stage,
            &s3,
            half.displacement(k2.fiber_length_m, k2.mtu_length_m),
        );
        let s4 = s.axpy(h, &k3);
        let k4 = self.later_stage(
            stage,
            &s4,
            whole.displacement(k3.fiber_length_m, k3.mtu_length_m),
        );
        let mut next = s.axpy(h / 6.0, k1);
        next = next.axpy(h / 3.0, &k2);
        next = next.axpy(h / 3.0, &k3);
        next = next.axpy(h / 6.0, &k4);
        // The floor of fibre_velocity_mps acts on derivatives; a step can still
        // land a hair below it.
        next.fiber_length_m = next.fiber_length_m.max(self.min_fiber_length_m());
        next
    }

    /// One classic RK4 step of length h with u and F_ac held over the step.
    #[inline]
    pub fn rk4_step(
        &self,
        s: &PlantState,
        excitation: f64,
        actuator_force_n: f64,
        h: f64,
    ) -> PlantState {
        self.rk4_step_and_tendon_force(s, excitation, actuator_force_n, h)
            .0
    }

    /// `rk4_step`, and F_T of the step's start state, which its first stage
    /// computes anyway: a predictor that records F_T at every state takes it
    /// from the next step instead of evaluating the state's outputs again.
    #[inline]
    pub fn rk4_step_and_tendon_force(
        &self,
        s: &PlantState,
        excitation: f64,
        actuator_force_n: f64,
        h: f64,
    ) -> (PlantState, f64) {
        // f_L comes from its table: a lookup at the step's start, the same
        // interval's polynomial at stages 2 to 4; f_PE of stages 2 to 4 from
        // its expansion at the start (see `expansion`). The same values to
        // 2e-13 (f_L) and 5e-10 (f_PE), at a fraction of the cost. x and the
        // toe's exponential of stages 2 to 4 come from the first stage's
        // (`stage_near`), to 1e-12.
        let inputs = (excitation, actuator_force_n);
        let (k1, origin, tendon_force_n) = self.first_stage(s, inputs);
        let next = self.later_stages((s, &k1), &origin, inputs, h);
        (next, tendon_force_n)
    }
}
