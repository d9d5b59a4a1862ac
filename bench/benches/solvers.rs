//! The NMPC's QP backends side by side on the same closed-loop problems: the
//! structured Riccati interior point, Clarabel with QDLDL, and Clarabel with
//! faer's sparse LDLᵀ (with `--features faer-sparse`), at the reference
//! horizon (100–150 ms, N = 10–15 ZOH periods) and at three times it
//! (300–450 ms, N = 30–45).
//!
//! Each horizon's loop (A = 1, T = 0.75 s, the paper's protocol: configured
//! excitation and mass) is run once under the Riccati controller; its
//! triggered problems (x0, predicted activation, eq. 10's desired force) are
//! then solved by every backend in turn, each warm-started from its own plan
//! as in a loop of its own, the backends' rounds interleaved so that they see
//! the same machine load. The time is `Nmpc::solve`: the rollout and the
//! dual-number linearisation (the same work for every backend) and the QP.
//!
//! `cargo bench -p bench --bench solvers --features faer-sparse`

use bench::timed::{PosedProblem, load_average};
use control::{
    Controller, ControllerConfig, ControllerKind, ExpectedExcitation, Nmpc, QpSolver,
    TendonForcePredictor, choose_horizon, desired_force_profile,
};
use model::{HalfSine, Model, Params};

/// Timed passes over each loop per backend; the first is a warm-up.
const ROUNDS: usize = 6;

fn config_of(horizon_min_s: f64, horizon_max_s: f64, solver: QpSolver) -> ControllerConfig {
    let mut c = ControllerConfig::default().with_configured_sources();
    c.limits.horizon_min_s = horizon_min_s;
    c.limits.horizon_max_s = horizon_max_s;
    c.nmpc.qp_solver = solver;
    c
}

/// Every ZOH update of a closed loop under the Riccati controller: its
/// problem when the predictor triggers, else None.
fn recorded_problems(config: &ControllerConfig, excitation: HalfSine) -> Vec<Option<PosedProblem>> {
    let params = Params::default();
    let plant = Model::new(&params);
    let mut controller = Controller::new(ControllerKind::Nmpc, config, &params, excitation)
        .expect("the bench's configuration is valid");
    let limits = &config.limits;
    let dt = config.predictor_dt_s;
    let m = config.nmpc.collocation_per_zoh;
    let steps_per_node = ((limits.zoh_s / dt).round() as usize) / m;
    let mut predictor = TendonForcePredictor::new(plant.clone(), limits.horizon_max_s, dt);
    let expected = ExpectedExcitation {
        profile: excitation,
        excitation_belief_scale: 1.0 + config.excitation_belief,
    };
    let per_zoh = (limits.zoh_s / plant.dt_s()).round() as usize;
    let mut s = plant.static_equilibrium();
    let mut force_n = 0.0;
    let mut out = Vec::new();
    for k in 0..(4.0 * excitation.period_s / plant.dt_s()).round() as usize {
        let t = k as f64 * plant.dt_s();
        if k % per_zoh == 0 {
            let o =
                control::measure_state(t, &s, plant.tendon_force_of(&s), excitation.at(t), force_n);
            let p = predictor.predict_tendon_force(&o, &expected);
            out.push((p.peak_n() > limits.threshold_n).then(|| {
                let steps = choose_horizon(
                    p.peak_after_s(),
                    limits.horizon_min_s,
                    limits.horizon_max_s,
                    limits.zoh_s,
                );
                let predicted: Vec<f64> = (0..=steps * m)
                    .map(|j| p.tendon_force_n[j * steps_per_node])
                    .collect();
                let mut desired_n = vec![0.0; predicted.len()];
                desired_force_profile(
                    &predicted,
                    limits.threshold_n,
                    config.desired,
                    &mut desired_n,
                );
                PosedProblem {
                    steps,
                    x0: control::force_state(&o),
                    activation: p.activation.clone(),
                    desired_n,
                    applied_force_n: force_n,
                }
            }));
            force_n = controller.update(&o).actuator_force_n;
        }
        s = plant.rk4_step(&s, excitation.at(t), force_n, plant.dt_s());
    }
    out
}

/// One backend's figures over its timed rounds.
#[derive(Default)]
struct Figures {
    solve_us: Vec<f64>,
    interior_point_iterations: Vec<f64>,
    failures: usize,
    fallbacks: u32,
    /// First moves of the last round, for the agreement with Riccati.
    first_moves_n: Vec<f64>,
}

/// One pass over the loop's problems; the plan is forgotten when the
/// predictor does not trigger, as the controller does.
fn one_pass(nmpc: &mut Nmpc, problems: &[Option<PosedProblem>], timed: bool, f: &mut Figures) {
    nmpc.forget_plan();
    f.first_moves_n.clear();
    for problem in problems {
        let Some(p) = problem else {
            nmpc.forget_plan();
            continue;
        };
        let (result, us) = p.solve_timed(nmpc);
        let first = match result {
            Ok(s) => {
                if timed {
                    f.interior_point_iterations
                        .push(s.interior_point_iterations as f64);
                    f.fallbacks += s.qp_fallbacks;
                }
                s.actuator_force_n
            }
            Err(_) => {
                f.failures += usize::from(timed);
                f64::NAN
            }
        };
        f.first_moves_n.push(first);
        if timed {
            f.solve_us.push(us);
        }
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn solvers() -> Vec<(&'static str, QpSolver)> {
    let both = [
        ("Riccati interior point", QpSolver::Riccati),
        ("Clarabel + QDLDL", QpSolver::Clarabel),
    ];
    #[cfg(feature = "faer-sparse")]
    let faer = [("Clarabel + faer-sparse", QpSolver::ClarabelFaer)];
    #[cfg(not(feature = "faer-sparse"))]
    let faer: [(&'static str, QpSolver); 0] = [];
    both.into_iter().chain(faer).collect()
}

fn bench_horizon(label: &str, horizon_min_s: f64, horizon_max_s: f64) {
    let excitation = HalfSine::new(1.0, 0.75);
    let reference = config_of(horizon_min_s, horizon_max_s, QpSolver::Riccati);
    let problems = recorded_problems(&reference, excitation);
    let count = problems.iter().flatten().count();
    let steps: Vec<usize> = problems.iter().flatten().map(|p| p.steps).collect();
    let (lo, hi) = (steps.iter().min(), steps.iter().max());
    let m = reference.nmpc.collocation_per_zoh;
    println!(
        "\n{label}: {count} triggered problems of the A = 1, T = 0.75 s loop (4 hops), N = {}..{} ZOH periods, QP of {}..{} variables",
        lo.unwrap_or(&0),
        hi.unwrap_or(&0),
        lo.map_or(0, |n| 3 * n * m + n + 1),
        hi.map_or(0, |n| 3 * n * m + n + 1),
    );
    let max_steps = choose_horizon(
        horizon_max_s,
        horizon_min_s,
        horizon_max_s,
        reference.limits.zoh_s,
    );
    let model = Model::new(&Params::default());
    let solvers = solvers();
    let mut nmpcs: Vec<Nmpc> = solvers
        .iter()
        .map(|&(_, solver)| {
            let config = config_of(horizon_min_s, horizon_max_s, solver);
            Nmpc::new(&model, &config, max_steps, config.predictor_dt_s).expect("valid NMPC")
        })
        .collect();
    let mut figures: Vec<Figures> = solvers.iter().map(|_| Figures::default()).collect();
    for round in 0..ROUNDS {
        for (nmpc, f) in nmpcs.iter_mut().zip(figures.iter_mut()) {
            one_pass(nmpc, &problems, round > 0, f);
        }
    }
    print_figures(&solvers, &mut figures);
}

fn print_figures(solvers: &[(&str, QpSolver)], figures: &mut [Figures]) {
    let reference_median = {
        let f = &mut figures[0];
        f.solve_us.sort_by(f64::total_cmp);
        percentile(&f.solve_us, 0.5)
    };
    let reference_moves = figures[0].first_moves_n.clone();
    for ((name, _), f) in solvers.iter().zip(figures.iter_mut()) {
        f.solve_us.sort_by(f64::total_cmp);
        f.interior_point_iterations.sort_by(f64::total_cmp);
        let t = &f.solve_us;
        let largest_move_gap_n = f
            .first_moves_n
            .iter()
            .zip(&reference_moves)
            .map(|(a, b)| (a - b).abs())
            .filter(|d| d.is_finite())
            .fold(0.0, f64::max);
        println!(
            "  Nmpc::solve with {name:<24} over {} solves: p50 {:.0} us, p90 {:.0} us, p99 {:.0} us, max {:.0} us; {:.2}x Riccati's p50; interior-point iterations p50 {:.0}; failures {}, Clarabel fallbacks {}; largest first-move difference from Riccati {:.2} N",
            t.len(),
            percentile(t, 0.5),
            percentile(t, 0.9),
            percentile(t, 0.99),
            t.last().copied().unwrap_or(f64::NAN),
            percentile(t, 0.5) / reference_median,
            percentile(&f.interior_point_iterations, 0.5),
            f.failures,
            f.fallbacks,
            largest_move_gap_n,
        );
    }
}

fn main() {
    if !cfg!(feature = "faer-sparse") {
        println!(
            "Clarabel + faer-sparse: not built (run with `--features faer-sparse` to include it)"
        );
    }
    println!("load average: {}", load_average());
    bench_horizon("Reference horizon (100–150 ms)", 0.10, 0.15);
    bench_horizon("Three times the horizon (300–450 ms)", 0.30, 0.45);
    println!("\nload average: {}", load_average());
}
