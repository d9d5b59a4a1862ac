//! The data of one recorded NMPC problem instance, written by `tendon-peer
//! export` and read by the CasADi/IPOPT script and by `tendon-peer report`.
//! Plain data: every number the peer needs to build the identical NLP is here,
//! so the script never reads this repository's Rust sources or configuration.

use model::Model;
use serde::{Deserialize, Serialize};

/// Bumped whenever a field changes meaning; the script checks it.
pub const FORMAT_VERSION: u32 = 1;

/// The constants of the force-form model (model/src: curves.rs,
/// musculotendon.rs, force_form.rs), as the Rust code uses them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelConstants {
    pub max_isometric_force_n: f64,
    pub optimal_fiber_length_m: f64,
    pub tendon_slack_length_m: f64,
    /// w = L_opt sin α0.
    pub fiber_width_m: f64,
    /// The pennation limit's fibre length (the fibre velocity is floored at 0 below it).
    pub min_fiber_length_m: f64,
    pub max_velocity_mps: f64,
    pub damping: f64,
    /// k1, k2 of the linear force-velocity relation.
    pub fv_slope: f64,
    pub fv_offset: f64,
    /// kPE / e0 and 1 / (exp(kPE) − 1).
    pub passive_exponent_per_length: f64,
    pub passive_per_scale: f64,
    pub tendon_toe_scale: f64,
    pub tendon_toe_exponent: f64,
    pub tendon_toe_strain: f64,
    pub tendon_toe_force: f64,
    pub tendon_linear_stiffness: f64,
    pub mass_kg: f64,
    pub gravity_mps2: f64,
    pub lever_ratio: f64,
    /// (b1, b2, b3, b4) of the three Gaussians of f_L.
    pub active_force_length_terms: [[f64; 4]; 3],
}

impl ModelConstants {
    /// The constants of `model`; only the paper's linear force-velocity
    /// relation is supported (the NMPC's inner model).
    pub fn of(model: &Model) -> Self {
        let (fv_slope, fv_offset) = match model.force_velocity() {
            model::ForceVelocity::Linear { slope, offset } => (slope, offset),
            other => panic!("the NMPC's inner model uses the linear F-V relation, not {other:?}"),
        };
        Self {
            max_isometric_force_n: model.max_isometric_force_n(),
            optimal_fiber_length_m: model.optimal_fiber_length_m(),
            tendon_slack_length_m: model.tendon_slack_length_m(),
            fiber_width_m: model.fiber_width_m(),
            min_fiber_length_m: model.min_fiber_length_m(),
            max_velocity_mps: model.max_velocity_mps(),
            damping: model.damping(),
            fv_slope,
            fv_offset,
            passive_exponent_per_length: model.passive().exponent_per_length,
            passive_per_scale: model.passive().per_scale,
            tendon_toe_scale: model.tendon().toe_scale,
            tendon_toe_exponent: model.tendon().toe_exponent,
            tendon_toe_strain: model.tendon().toe_strain,
            tendon_toe_force: model.tendon().toe_force,
            tendon_linear_stiffness: model.tendon().linear_stiffness,
            mass_kg: model.mass_kg(),
            gravity_mps2: model.gravity_mps2(),
            lever_ratio: model.lever_ratio(),
            active_force_length_terms: model::curves::ACTIVE_FORCE_LENGTH_TERMS
                .map(|(b1, b2, b3, b4)| [b1, b2, b3, b4]),
        }
    }
}

/// The optimal control problem's settings shared by every instance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OcpSettings {
    pub zoh_s: f64,
    /// M: Hermite–Simpson intervals per ZOH period.
    pub collocation_per_zoh: usize,
    /// h = ZOH / M.
    pub interval_s: f64,
    /// Step of the activation trajectory of every instance.
    pub fine_dt_s: f64,
    pub threshold_n: f64,
    pub actuator_min_n: f64,
    pub actuator_max_n: f64,
    /// w1, w2, w3 of eq. (8); the tracking sum is weighted w3 / M.
    pub w_actuator: f64,
    pub w_actuator_rate: f64,
    pub w_tracking: f64,
    /// Exact penalty per newton of the one slack σ of every tendon-force bound.
    pub slack_penalty_per_n: f64,
}

/// f(x, a, F_ac) of the Rust model at one point, for the script to check its
/// symbolic copy against.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCheck {
    pub x: [f64; 3],
    pub activation: f64,
    pub actuator_force_n: f64,
    pub rate: [f64; 3],
}

/// One triggered NMPC problem of a recorded closed loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Instance {
    pub id: usize,
    pub amplitude: f64,
    pub period_s: f64,
    /// Plant time of the observation.
    pub t_s: f64,
    /// N, ZOH steps of the horizon (eq. 9); K = N·M collocation intervals.
    pub steps: usize,
    /// x0 = [F_T, L_MT, L̇_MT], the observed state.
    pub x0: [f64; 3],
    /// Predicted activation every `fine_dt_s` from now (at least K·h/fine_dt + 1 samples).
    pub activation_fine: Vec<f64>,
    /// The activation at the K + 1 collocation points and K midpoints (from `activation_fine`).
    pub activation_nodes: Vec<f64>,
    pub activation_midpoints: Vec<f64>,
    /// F_des at the K + 1 collocation points (index 0 = now, not in the cost).
    pub desired_n: Vec<f64>,
    /// F_ac,−1, the command applied now (in the rate term of j = 0).
    pub applied_force_n: f64,
    /// The RTI's initial guess: the previous plan shifted by one period.
    pub warm_start_n: Vec<f64>,
    /// The model rolled out under the warm start, at the K + 1 points.
    pub warm_start_states: Vec<[f64; 3]>,
    /// The model rolled out with no assistance, at the K + 1 points.
    pub unassisted_states: Vec<[f64; 3]>,
    pub model_check: Vec<ModelCheck>,
}

/// Everything `export` writes for the peer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProblemSet {
    pub format_version: u32,
    pub model: ModelConstants,
    pub ocp: OcpSettings,
    pub instances: Vec<Instance>,
}

/// Our NMPC's answer on one instance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OurSolution {
    pub ok: bool,
    pub controls_n: Vec<f64>,
    /// Interior-point iterations summed over the QPs.
    pub interior_point_iterations: u32,
    /// σ of the last QP (N).
    pub slack_n: f64,
    /// `Nmpc::solve` wall time, median and minimum over the replays (µs).
    pub solve_us_median: f64,
    pub solve_us_min: f64,
    pub replays: usize,
}

/// Our answers on every instance: 1 QP iteration (the default) and 2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OurResults {
    pub qp1: Vec<OurSolution>,
    pub qp2: Vec<OurSolution>,
    /// Loop updates in which the replica's command differed from `Controller::update`'s.
    pub replica_mismatches: usize,
    /// Replays in which a solve's answer differed from the first run's.
    pub nondeterministic_replays: usize,
    pub solver_failures_qp1: usize,
    pub solver_failures_qp2: usize,
    pub load_average: String,
}

/// One IPOPT solve as the script reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeerSolution {
    pub id: usize,
    pub success: bool,
    pub return_status: String,
    pub controls_n: Vec<f64>,
    /// The NLP objective at IPOPT's solution (eq. 8 on the collocation states + slack penalty).
    pub objective: f64,
    pub slack_n: f64,
    pub iterations: u64,
    /// Wall time of the solver call from Python, median over the repetitions (s).
    pub t_call_s: f64,
    /// IPOPT's own totals (CasADi stats `t_wall_total`, `t_proc_total`), median (s).
    pub t_wall_total_s: f64,
    pub t_proc_total_s: f64,
    /// Of `t_wall_total`, the time CasADi spent evaluating the NLP's functions
    /// and derivatives (the rest is IPOPT and MUMPS), median (s).
    pub t_wall_functions_s: f64,
    pub repetitions: usize,
}

/// The script's output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeerResults {
    pub casadi_version: String,
    pub python_version: String,
    pub options: serde_json::Value,
    pub model_check_max_rel_error: f64,
    pub load_average: String,
    /// Keyed by run name: "ipopt" (its own guess), "ipopt_ws" (our warm start).
    pub runs: std::collections::BTreeMap<String, Vec<PeerSolution>>,
}
