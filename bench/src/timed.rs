//! What every timing of this crate shares: one NMPC problem as a closed loop
//! poses it and its timed solve (the peer's capture and the solver bench
//! time the NMPC the same way), and the machine's load beside each figure.

use std::hint::black_box;
use std::time::Instant;

use control::{Nmpc, NmpcError, NmpcSolution};
use model::ForceState;

/// The arguments of one `Nmpc::solve` of a recorded closed loop.
#[derive(Debug, Clone, PartialEq)]
pub struct PosedProblem {
    /// N, ZOH steps of the horizon.
    pub steps: usize,
    /// x0 = [F_T, L_MT, L̇_MT], the observed state.
    pub x0: ForceState<f64>,
    /// The predicted activation at the predictor's step.
    pub activation: Vec<f64>,
    /// F_des at the collocation points.
    pub desired_n: Vec<f64>,
    /// F_ac,−1, the command applied now.
    pub applied_force_n: f64,
}

impl PosedProblem {
    /// `Nmpc::solve` on this problem, and its wall time in µs.
    pub fn solve_timed(&self, nmpc: &mut Nmpc) -> (Result<NmpcSolution, NmpcError>, f64) {
        let started = Instant::now();
        let result = nmpc.solve(
            black_box(&self.x0),
            &self.activation,
            &self.desired_n,
            self.applied_force_n,
            self.steps,
        );
        (result, started.elapsed().as_secs_f64() * 1e6)
    }
}

/// Reads /proc/loadavg (the machine is shared: the figure belongs beside every timing).
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.trim().to_owned())
        .unwrap_or_default()
}
