//! Predictive control of the Achilles tendon force (the paper's section II.B).
//!
//! Every ZOH period: predict the tendon force 150 ms ahead unaided
//! ([`TendonForcePredictor`]); if it would exceed the threshold, choose the
//! horizon (eq. 9, [`choose_horizon`]), build the desired force profile
//! (eq. 10, [`desired_force_profile`]) and find the actuator force by NMPC
//! ([`Nmpc`]) or by the predictive PD baselines ([`PredictivePd`]). All of it
//! behind [`Controller::update`], which always answers with a finite force
//! inside the actuator limits.
//!
//! Pure and deterministic: no clocks, no I/O, no allocation in an update
//! after construction.
#![forbid(unsafe_code)]

pub mod command;
pub mod config;
pub mod controller;
pub mod desired;
pub mod excitation;
pub mod horizon;
pub mod limits;
pub mod mass;
pub mod nmpc;
pub mod pd;
pub mod phase;
pub mod predictor;

pub use command::{Command, Counters, Measurement, Mode, force_state, measure_state};
pub use config::{
    ActivationSource, ConfigError, ControllerConfig, CostWeights, DesiredStrategy,
    ENVELOPE_CHAIN_LAG_MS, ExcitationPredictorKind, ExcitationSource, MassSource, NmpcOptions,
    QpSolver,
};
pub use controller::{Controller, ControllerKind, Forecast};
pub use desired::desired_force_profile;
pub use excitation::{ExcitationBelief, ExcitationPredictor};
pub use horizon::choose_horizon;
pub use limits::ControlLimits;
pub use mass::MassEstimator;
pub use nmpc::{Nmpc, NmpcError, NmpcProblem, NmpcSolution};
pub use pd::{PdForm, PredictivePd};
pub use phase::UpdatePhase;
pub use predictor::{ExpectedExcitation, Prediction, TendonForcePredictor};

/// `value` limited to [lo, hi]. Unlike `f64::clamp` it cannot panic (lo > hi
/// or a NaN bound), so no configuration can stop the control thread here;
/// a NaN value gives lo.
pub fn bounded(value: f64, lo: f64, hi: f64) -> f64 {
    let v = if value.is_nan() { lo } else { value };
    v.max(lo).min(hi)
}
