//! What goes into one control update and what comes out.

use model::PlantState;

/// The newest measurement as the controller sees it: the one measurement
/// type of the workspace, on the expected excitation's timeline.
pub use measurement::Measurement;

/// A plant state at `time_s` as the sensors report it: F_T (from the
/// model's outputs), the musculotendon length and velocity, the true
/// activation, m(t) and the force applied now.
#[inline]
pub fn measure_state(
    time_s: f64,
    state: &PlantState,
    tendon_force_n: f64,
    excitation: f64,
    applied_actuator_force_n: f64,
) -> Measurement {
    Measurement {
        time_s,
        tendon_force_n,
        mtu_length_m: state.mtu_length_m,
        mtu_velocity_mps: state.mtu_velocity_mps,
        activation: state.activation,
        excitation,
        applied_actuator_force_n,
    }
}

/// The force-form state (F_T, l_MTU, v_MTU) the NMPC and the predictor
/// start from: what the sensors measure, without the unmeasured fibre.
#[inline]
pub fn force_state(m: &Measurement) -> model::ForceState<f64> {
    model::ForceState {
        tendon_force_n: m.tendon_force_n,
        mtu_length_m: m.mtu_length_m,
        mtu_velocity_mps: m.mtu_velocity_mps,
    }
}

/// What happened in an update. Its byte on the wire is `protocol::CommandMode`,
/// mapped in one place (the `wire` crate), so control knows nothing of
/// the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Prediction below the threshold: no assistance (or releasing it).
    #[default]
    Idle,
    /// Triggered and solved.
    Assisting,
    /// Triggered and solved, but the plan predicts the bound cannot be met (slack active).
    Degraded,
    /// The solver failed: the previous plan, shifted by one period.
    FallbackShiftedPlan,
    /// The solver failed with no plan left: the predictive PD.
    FallbackPd,
    /// Nothing usable (e.g. a non-finite observation and no plan): zero.
    FallbackZero,
}

/// The result of one update. Solve time is not here: it is measured by the
/// caller's clock, since `control` has none.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// F_ac to hold over the next ZOH period; always finite and, for the
    /// bounded controllers, inside the actuator limits.
    pub actuator_force_n: f64,
    pub mode: Mode,
    /// The predictor saw the threshold crossed this update.
    pub triggered: bool,
    /// N of eq. (9); 0 when idle.
    pub horizon_steps: u32,
    /// Peak of the unassisted prediction over horizon_max.
    pub predicted_peak_n: f64,
    /// Time of that peak after the observation.
    pub predicted_peak_after_s: f64,
    /// Sequential-QP iterations run (NMPC only).
    pub qp_iterations: u32,
    /// Interior-point iterations summed over those QPs.
    pub interior_point_iterations: u32,
}

/// Counts of what the controller did since it was built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    pub updates: u64,
    pub triggered: u64,
    pub degraded: u64,
    pub solver_failures: u64,
    /// QP solves the structured solver failed and Clarabel answered.
    pub qp_fallbacks: u64,
    pub fallback_shifted_plan: u64,
    pub fallback_pd: u64,
    pub fallback_zero: u64,
    pub rejected_observations: u64,
}
