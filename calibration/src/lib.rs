//! Subject calibration, lab work: the body mass, lever ratio, F0, tendon slack length
//! and tendon stiffness of one person, fitted to a recorded session (the trace format)
//! by Levenberg–Marquardt over faer's dense least squares.
//!
//! The model splits into two problems that share no parameter once the
//! signals a device records are taken as measured: the body's equation of
//! motion (the mass and the lever ratio, from the MTU acceleration and the
//! forces) and the
//! musculotendon unit driven by the excitation and the MTU length (F0, L_ts,
//! tendon stiffness, from the tendon force). Each is fitted on its own, so
//! each gets its own residual scale and confidence intervals.

//!
//! The command (`tendon-study calibrate`, and `plant-sim calibrate` for
//! those who know it by that name) is [`command`]; the recording is read
//! through the project's one reader (the `recording` crate), as
//! `tendon-replay` reads it.

#![forbid(unsafe_code)]

pub mod actuator;
mod body;
pub mod command;
#[doc(hidden)]
pub mod fuzzing;
pub mod levenberg;
mod muscle;
pub mod trace;

pub use command::{CalibrateArgs, CommandError, EXIT_NOT_CONVERGED};
pub use levenberg::{Convergence, DEFAULT_MAX_ITERATIONS};
pub use muscle::MuscleParameters;
pub use trace::{Recording, TraceError};

use levenberg::{Settings, Solution};
use model::Params;
use serde::Serialize;

/// Two-sided 95 % quantile of the normal distribution.
pub(crate) const Z_95: f64 = 1.959963984540054;

/// Fewest hops a fit accepts: the first starts from rest, so one hop alone
/// shows no steady hopping cycle.
pub const MIN_HOPS: usize = 2;

/// One fitted parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Where it goes in a parameter file.
    pub key: &'static str,
    pub start: f64,
    pub estimate: f64,
    /// √ of the covariance's diagonal: residual variance × (JᵀJ)⁻¹.
    pub std_error: f64,
    pub ci95_low: f64,
    pub ci95_high: f64,
}

/// How one of the two fits went.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitSummary {
    pub residuals: usize,
    /// In the residual's unit: m/s² for the body, N for the muscle.
    pub residual_rms: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub convergence: Convergence,
    pub converged: bool,
}

/// Everything a calibration found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    pub samples: usize,
    pub hops: usize,
    pub duration_s: f64,
    pub mass_kg: Estimate,
    /// r = l_in/l_out of the foot lever.
    pub lever_ratio: Estimate,
    /// Correlation of the mass and lever-ratio estimates: ±1 would mean the
    /// trace cannot tell them apart.
    pub mass_lever_correlation: f64,
    pub max_isometric_force_n: Estimate,
    pub tendon_slack_length_m: Estimate,
    /// k_lin, F0 per unit strain in the tendon's linear region.
    pub tendon_normalized_stiffness: Estimate,
    /// F0 k_lin / L_ts at the estimate, the same stiffness in N/m.
    pub tendon_stiffness_n_per_m: f64,
    pub body_fit: FitSummary,
    pub muscle_fit: FitSummary,
    /// Both fits converged; a report with false is not to be deployed.
    pub converged: bool,
    /// The device's actuator (τ, d, R), where the trace records the
    /// commanded force beside the applied one and the command moved.
    pub actuator: Option<actuator::ActuatorCalibration>,
    /// The start parameters with the estimates in place.
    #[serde(skip)]
    pub params: Params,
}

/// Why a session cannot be calibrated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    #[error(transparent)]
    Recording(#[from] TraceError),
    #[error(
        "the trace holds {hops} hop(s) (excitation bursts); a calibration needs at least {MIN_HOPS}"
    )]
    TooFewHops { hops: usize },
    #[error("the tendon force never exceeds 1 N: the muscle parameters are not excited")]
    NoTendonForce,
    #[error("the {fit} fit failed: its residuals could not be evaluated from the start parameters")]
    Diverged { fit: &'static str },
    #[error("`{key}` is not excited by this trace: the tendon force does not depend on it")]
    NotExcited { key: &'static str },
    #[error(
        "{keys} cannot be told apart in this trace (scaled Jacobian singular-value ratio {ratio:.1e})"
    )]
    NotSeparable { keys: String, ratio: f64 },
    #[error("the calibrated parameters are not valid: {0}")]
    Invalid(String),
    #[error(
        "the trace has no `commanded_actuator_force_n` column (or under 100 samples): the actuator cannot be identified"
    )]
    NoCommandedForce,
    #[error("the commanded force never changes: the actuator is not excited")]
    ActuatorNotExcited,
    #[error(
        "the trace's mean sample period {dt_s} s is outside [0.05, 10] ms: the actuator cannot be stepped at it"
    )]
    ActuatorSamplePeriod { dt_s: f64 },
}

/// Fits the subject's parameters to `recording`, starting from `start`;
/// every other parameter of `start` is held. Each fit stops after
/// `max_iterations` Levenberg–Marquardt iterations, converged or not.
pub fn calibrate(
    recording: &Recording,
    start: &Params,
    max_iterations: usize,
) -> Result<Calibration, CalibrationError> {
    let hops = recording.hops();
    if hops < MIN_HOPS {
        return Err(CalibrationError::TooFewHops { hops });
    }
    let settings = Settings {
        max_iterations,
        ..Settings::default()
    };
    // A tendon never taut is refused first: without force the body fit has
    // nothing to tell the mass from the lever ratio by either.
    let problem =
        muscle::MuscleProblem::new(recording, start).ok_or(CalibrationError::NoTendonForce)?;
    let body = body::BodyProblem::new(recording, start.body.gravity_mps2);
    let body_start = [start.body.mass_kg, start.body.lever_ratio];
    let body_solution =
        levenberg::minimise(&body_start, body.residual_count(), &settings, |p, r| {
            body.residuals(p, r)
        })
        .ok_or(CalibrationError::Diverged { fit: "body" })?;
    separable(&body_solution, "body.mass, body.lever_ratio")?;

    let muscle_start = MuscleParameters::of(start).to_vec();
    let muscle_solution = levenberg::minimise(
        &muscle_start,
        problem.residual_count(),
        &settings,
        |p, r| problem.residuals(p, r),
    )
    .ok_or(CalibrationError::Diverged { fit: "muscle" })?;
    check_identifiable(&muscle_solution, problem.measured_n())?;

    let [mass_kg, lever_ratio] = estimates(
        &body_solution,
        &body_start,
        ["body.mass", "body.lever_ratio"],
    )?;
    let [
        max_isometric_force_n,
        tendon_slack_length_m,
        tendon_normalized_stiffness,
    ] = estimates(
        &muscle_solution,
        &muscle_start,
        [
            "muscle.max_isometric_force",
            "muscle.tendon_slack_length",
            "muscle.tendon.toe_exponent, muscle.tendon.toe_strain",
        ],
    )?;
    let fitted = MuscleParameters::from_slice(&muscle_solution.parameters);
    let mut params = fitted.applied_to(start);
    params.body.mass_kg = mass_kg.estimate;
    params.body.lever_ratio = lever_ratio.estimate;
    params
        .validate()
        .map_err(|e| CalibrationError::Invalid(e.to_string()))?;
    Ok(Calibration {
        samples: recording.len(),
        hops,
        duration_s: recording.duration_s(),
        mass_kg,
        lever_ratio,
        mass_lever_correlation: correlation(&body_solution),
        max_isometric_force_n,
        tendon_slack_length_m,
        tendon_normalized_stiffness,
        tendon_stiffness_n_per_m: fitted.max_isometric_force_n * fitted.tendon_normalized_stiffness
            / fitted.tendon_slack_length_m,
        converged: body_solution.convergence.converged() && muscle_solution.convergence.converged(),
        body_fit: summary(&body_solution),
        muscle_fit: summary(&muscle_solution),
        actuator: actuator::identify(recording).ok(),
        params,
    })
}

/// Refuses a fit whose Jacobian says the data do not determine it: a column
/// that is nothing beside the recorded force, or columns that are (nearly)
/// parallel.
fn check_identifiable(solution: &Solution, measured_n: &[f64]) -> Result<(), CalibrationError> {
    const NAMES: [&str; 3] = [
        "max_isometric_force_n",
        "tendon_slack_length_m",
        "tendon_normalized_stiffness",
    ];
    let j = &solution.jacobian;
    // A 1 % change of the parameter, against the recorded force.
    let signal = levenberg::rms(measured_n) * (measured_n.len() as f64).sqrt();
    for (c, key) in NAMES.iter().enumerate() {
        let effect = 0.01 * solution.parameters[c].abs() * j.col(c).norm_l2();
        if effect < 1e-6 * signal {
            return Err(CalibrationError::NotExcited { key });
        }
    }
    separable(solution, &NAMES.join(", "))
}

/// Refuses a fit whose column-normalised Jacobian is (nearly) rank deficient.
fn separable(solution: &Solution, keys: &str) -> Result<(), CalibrationError> {
    let singular = solution.scaled_singular_values();
    let ratio = singular.last().copied().unwrap_or(0.0) / singular.first().copied().unwrap_or(1.0);
    if ratio.is_nan() || ratio <= 1e-6 || solution.covariance().is_none() {
        return Err(CalibrationError::NotSeparable {
            keys: keys.to_owned(),
            ratio,
        });
    }
    Ok(())
}

/// The correlation of the first two estimates of a fit.
fn correlation(solution: &Solution) -> f64 {
    solution
        .covariance()
        .map_or(f64::NAN, |c| c[(0, 1)] / (c[(0, 0)] * c[(1, 1)]).sqrt())
}

fn estimates<const M: usize>(
    solution: &Solution,
    start: &[f64],
    keys: [&'static str; M],
) -> Result<[Estimate; M], CalibrationError> {
    let covariance = solution
        .covariance()
        .ok_or_else(|| CalibrationError::NotSeparable {
            keys: keys.join(", "),
            ratio: 0.0,
        })?;
    Ok(std::array::from_fn(|i| {
        let estimate = solution.parameters[i];
        let std_error = covariance[(i, i)].max(0.0).sqrt();
        Estimate {
            key: keys[i],
            start: start[i],
            estimate,
            std_error,
            ci95_low: estimate - Z_95 * std_error,
            ci95_high: estimate + Z_95 * std_error,
        }
    }))
}

fn summary(solution: &Solution) -> FitSummary {
    FitSummary {
        residuals: solution.residuals.len(),
        residual_rms: solution.residual_rms(),
        iterations: solution.iterations,
        evaluations: solution.evaluations,
        convergence: solution.convergence,
        converged: solution.convergence.converged(),
    }
}
