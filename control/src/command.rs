//! What goes into one control update and what comes out.

use model::PlantState;

/// The newest plant state as the controller sees it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Observation {
    /// Plant time of the sample; the expected excitation is evaluated from it.
    pub t_s: f64,
    pub tendon_force_n: f64,
    pub mtu_length_m: f64,
    pub mtu_velocity_mps: f64,
    /// The true activation; read only by the `oracle` and `configured`
    /// sources with `activation_source = observed` (no device measures it).
    pub activation: f64,
    /// m(t): the sample's excitation field, the measured EMG envelope.
    pub measured_excitation: f64,
    /// F_ac,−1: the command applied now.
    pub applied_actuator_force_n: f64,
}

impl Observation {
    /// A rejected sample's stand-in: non-finite, so `Controller::update`
    /// answers with its fallback and never runs a solver on it.
    pub const REJECTED: Observation = Observation {
        t_s: f64::NAN,
        tendon_force_n: f64::NAN,
        mtu_length_m: f64::NAN,
        mtu_velocity_mps: f64::NAN,
        activation: f64::NAN,
        measured_excitation: f64::NAN,
        applied_actuator_force_n: f64::NAN,
    };

    /// A plant state at `t_s` as the sensors report it: F_T (from the
    /// model's outputs), the musculotendon length and velocity, the true
    /// activation, m(t) and the force applied now.
    #[inline]
    pub fn of_state(
        t_s: f64,
        state: &PlantState,
        tendon_force_n: f64,
        measured_excitation: f64,
        applied_actuator_force_n: f64,
    ) -> Self {
        Self {
            t_s,
            tendon_force_n,
            mtu_length_m: state.mtu_length_m,
            mtu_velocity_mps: state.mtu_velocity_mps,
            activation: state.activation,
            measured_excitation,
            applied_actuator_force_n,
        }
    }

    /// The force-form state (F_T, l_MTU, v_MTU) the NMPC and the predictor
    /// start from: what the sensors measure, without the unmeasured fibre.
    #[inline]
    pub fn force_state(&self) -> model::ForceState<f64> {
        model::ForceState {
            tendon_force_n: self.tendon_force_n,
            mtu_length_m: self.mtu_length_m,
            mtu_velocity_mps: self.mtu_velocity_mps,
        }
    }

    /// Whether every field is finite; a non-finite observation never reaches a solver.
    pub fn is_finite(&self) -> bool {
        [
            self.t_s,
            self.tendon_force_n,
            self.mtu_length_m,
            self.mtu_velocity_mps,
            self.activation,
            self.measured_excitation,
            self.applied_actuator_force_n,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// What happened in an update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum Mode {
    /// Prediction below the threshold: no assistance (or releasing it).
    #[default]
    Idle = 0,
    /// Triggered and solved.
    Assisting = 1,
    /// Triggered and solved, but the plan predicts the bound cannot be met (slack active).
    Degraded = 2,
    /// The solver failed: the previous plan, shifted by one period.
    FallbackShiftedPlan = 3,
    /// The solver failed with no plan left: the predictive PD.
    FallbackPd = 4,
    /// Nothing usable (e.g. a non-finite observation and no plan): zero.
    FallbackZero = 5,
}

impl Mode {
    pub fn as_str(&self) -> &'static str {
        match self {
            Mode::Idle => "idle",
            Mode::Assisting => "assisting",
            Mode::Degraded => "degraded",
            Mode::FallbackShiftedPlan => "fallback-shifted-plan",
            Mode::FallbackPd => "fallback-pd",
            Mode::FallbackZero => "fallback-zero",
        }
    }

    pub fn from_u8(v: u8) -> Option<Mode> {
        Some(match v {
            0 => Mode::Idle,
            1 => Mode::Assisting,
            2 => Mode::Degraded,
            3 => Mode::FallbackShiftedPlan,
            4 => Mode::FallbackPd,
            5 => Mode::FallbackZero,
            _ => return None,
        })
    }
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
