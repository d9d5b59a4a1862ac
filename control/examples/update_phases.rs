//! Times the phases of every triggered NMPC update of a closed loop (A = 1,
//! T = 0.75 s, 4 hops, 3 timed replays after one untimed) with both QP
//! backends, through the controller's phase probe; prints p50/p90/p99 of the
//! prediction, the rollout and linearisation, the QP solves and the whole
//! update, and the loop's largest tendon force.
//!
//! `cargo run -p control --example update_phases [PREDICTOR_DT_S [QP_ITERATIONS [QP_TOLERANCE]]] [--riccati-only]`
//!
//! Also prints the interior-point iterations of each triggered update,
//! summed over its QPs.

// The closed loop the allocation test runs, so that the phases timed here
// are those of the updates it checks.
#[path = "../tests/common.rs"]
mod common;

use control::{Controller, ControllerConfig, ControllerKind, QpSolver, UpdatePhase};
use model::{HalfSine, Model, Params};
use std::time::Instant;

const PHASES: [&str; 4] = ["prediction", "linearisation", "qp", "update"];

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let defaults = ControllerConfig::default();
    let predictor_dt_s = args.first().copied().unwrap_or(defaults.predictor_dt_s);
    let qp_iterations = args
        .get(1)
        .map_or(defaults.nmpc.qp_iterations, |n| *n as usize);
    let qp_tolerance = args.get(2).copied().unwrap_or(defaults.nmpc.qp_tolerance);
    let solvers: &[QpSolver] = if std::env::args().any(|a| a == "--riccati-only") {
        &[QpSolver::Riccati]
    } else {
        &[QpSolver::Riccati, QpSolver::Clarabel]
    };
    for &qp_solver in solvers {
        let mut config = ControllerConfig {
            predictor_dt_s,
            ..ControllerConfig::default()
        };
        config.nmpc.qp_iterations = qp_iterations;
        config.nmpc.qp_tolerance = qp_tolerance;
        config.nmpc.qp_solver = qp_solver;
        let (mut times, mut iterations, peak_n) = closed_loop(&config);
        iterations.sort_unstable();
        let q = |p: f64| iterations[((iterations.len() - 1) as f64 * p).round() as usize];
        println!(
            "{qp_solver:?} interior-point iterations per update: p50 {}, p90 {}, max {}",
            q(0.5),
            q(0.9),
            q(1.0)
        );
        for (name, v) in PHASES.iter().zip(times.iter_mut()) {
            v.sort_by(f64::total_cmp);
            let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
            println!(
                "{qp_solver:?} {name}: n {} p50 {:.1} us, p90 {:.1} us, p99 {:.1} us",
                v.len(),
                q(0.5),
                q(0.9),
                q(0.99)
            );
        }
        println!("{qp_solver:?} largest tendon force {peak_n:.2} N");
    }
}

/// Phase times of the triggered updates (µs), their interior-point
/// iterations and the largest tendon force.
fn closed_loop(config: &ControllerConfig) -> ([Vec<f64>; 4], Vec<u32>, f64) {
    let params = Params::default();
    let plant = Model::new(&params);
    let excitation = HalfSine::new(1.0, 0.75);
    let mut controller =
        Controller::new(ControllerKind::Nmpc, config, &params, excitation).expect("valid");
    let mut times: [Vec<f64>; 4] = Default::default();
    let mut iterations = Vec::new();
    let mut peak_n = 0.0f64;
    for round in 0..4 {
        controller.reset();
        let steps = (4.0 * excitation.period_s / plant.dt_s()) as usize;
        let decide = |o: &control::Measurement| {
            let mut phase_us = [0.0; 4];
            let mut current: Option<(usize, Instant)> = None;
            let started = Instant::now();
            let command = controller.update_probed(o, &mut |phase| {
                let now = Instant::now();
                if let Some((slot, since)) = current {
                    phase_us[slot] += (now - since).as_secs_f64() * 1e6;
                }
                current = match phase {
                    UpdatePhase::Prediction => Some((0, now)),
                    UpdatePhase::Linearisation => Some((1, now)),
                    UpdatePhase::QpSolve => Some((2, now)),
                    UpdatePhase::Finished => None,
                };
            });
            phase_us[3] = started.elapsed().as_secs_f64() * 1e6;
            if command.triggered && round > 0 {
                for (v, us) in times.iter_mut().zip(phase_us) {
                    v.push(us);
                }
                iterations.push(command.interior_point_iterations);
            }
            command.actuator_force_n
        };
        let stepped = |s: &model::PlantState| peak_n = peak_n.max(plant.tendon_force_of(s));
        common::lockstep(&plant, &excitation, steps, decide, stepped);
    }
    (times, iterations, peak_n)
}
