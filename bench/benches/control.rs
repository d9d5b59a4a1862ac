//! One control update on a triggered state: the NMPC at the grid's hardest
//! kind of state and at a typical one, and the predictive PD (predictor and
//! eq. 10 included in both). Targets: NMPC update median ≤ 100 µs, p99 ≤
//! 250 µs, ≥ 3× Clarabel at the median; the QP solve alone median ≤ 30 µs.
//!
//! The two criterion NMPC benches repeat the update on one controller, so
//! from the second iteration on each solve is warm-started from its own
//! previous plan: a re-solve of a settled problem, not the loop's first
//! solve of that state. The printed closed-loop distributions are the
//! figures the targets are stated in, for the Riccati QP solver and for
//! Clarabel in the same run, their rounds interleaved so that both see the
//! same machine load.
//!
//! `cargo bench -p bench --bench control`

use control::{
    Command, Controller, ControllerConfig, ControllerKind, Measurement, QpSolver, UpdatePhase,
};
use criterion::{Criterion, criterion_group, criterion_main};
use model::{HalfSine, Model, Params};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// A closed-loop run's decisions: the observation each update saw, and its answer.
fn recorded_run(
    kind: ControllerKind,
    excitation: HalfSine,
    hops: usize,
) -> Vec<(Measurement, Command)> {
    let params = Params::default();
    let plant = Model::new(&params);
    let mut controller =
        Controller::new(kind, &ControllerConfig::default(), &params, excitation).unwrap();
    let mut s = plant.static_equilibrium();
    let dt = plant.dt_s();
    let per_zoh = 40;
    let mut force_n = 0.0;
    let mut out = Vec::new();
    for k in 0..(hops as f64 * excitation.period_s / dt).round() as usize {
        let t = k as f64 * dt;
        if k % per_zoh == 0 {
            let o =
                control::measure_state(t, &s, plant.tendon_force_of(&s), excitation.at(t), force_n);
            let c = controller.update(&o);
            force_n = c.actuator_force_n;
            out.push((o, c));
        }
        s = plant.rk4_step(&s, excitation.at(t), force_n, dt);
    }
    out
}

/// A controller brought to the update before `index` of the run.
fn primed(
    kind: ControllerKind,
    config: &ControllerConfig,
    excitation: HalfSine,
    run: &[(Measurement, Command)],
    index: usize,
) -> Controller {
    let mut c = Controller::new(kind, config, &Params::default(), excitation).unwrap();
    for (o, _) in &run[..index] {
        c.update(o);
    }
    c
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn bench_control(c: &mut Criterion) {
    // A = 1, T = 0.75 s: the grid's highest unassisted peaks and largest assistance.
    let excitation = HalfSine::new(1.0, 0.75);
    let run = recorded_run(ControllerKind::Nmpc, excitation, 4);
    let mut triggered: Vec<usize> = (0..run.len()).filter(|&i| run[i].1.triggered).collect();
    // Hardest: the most interior-point iterations; typical: the median of them.
    triggered.sort_by_key(|&i| run[i].1.interior_point_iterations);
    let worst = *triggered.last().unwrap();
    let typical = triggered[triggered.len() / 2];

    let with = |solver| {
        let mut config = ControllerConfig::default();
        config.nmpc.qp_solver = solver;
        config
    };
    let solvers = [
        ("riccati", with(QpSolver::Riccati)),
        ("clarabel", with(QpSolver::Clarabel)),
    ];
    for (solver, config) in &solvers {
        for (name, index) in [
            ("nmpc_update_worst", worst),
            ("nmpc_update_typical", typical),
        ] {
            let mut controller = primed(ControllerKind::Nmpc, config, excitation, &run, index);
            let observation = run[index].0;
            c.bench_function(&format!("{name}_{solver}"), |b| {
                b.iter(|| controller.update(black_box(&observation)))
            });
        }
    }
    let default = ControllerConfig::default();
    let mut pd = primed(ControllerKind::Pd, &default, excitation, &run, typical);
    let observation = run[typical].0;
    c.bench_function("pd_update", |b| {
        b.iter(|| pd.update(black_box(&observation)))
    });

    // The distribution over every triggered update of a whole closed loop, the
    // figure the targets are stated in.
    let params = Params::default();
    let mut controllers: Vec<Controller> = solvers
        .iter()
        .map(|(_, config)| {
            Controller::new(ControllerKind::Nmpc, config, &params, excitation).unwrap()
        })
        .collect();
    let mut back_to_back = [PhaseTimes::default(), PhaseTimes::default()];
    let mut paced = [PhaseTimes::default(), PhaseTimes::default()];
    for round in 0..5 {
        for (k, controller) in controllers.iter_mut().enumerate() {
            let times = closed_loop_times_us(controller, &run, Duration::ZERO);
            if round > 0 {
                back_to_back[k].extend(times);
            }
        }
    }
    // tendond's core idles for the rest of each 10 ms period, and the next
    // update starts with whatever the idle left of the caches.
    for round in 0..3 {
        for (k, controller) in controllers.iter_mut().enumerate() {
            let times = closed_loop_times_us(controller, &run, Duration::from_micros(9_500));
            if round > 0 {
                paced[k].extend(times);
            }
        }
    }
    for (k, (solver, _)) in solvers.iter().enumerate() {
        back_to_back[k].print(solver, "back to back");
        paced[k].print(solver, "one per 10 ms period, as in tendond");
    }
    let median = |v: &[f64]| percentile(v, 0.5);
    println!(
        "Clarabel / Riccati at the median: {:.2} back to back, {:.2} paced",
        median(&back_to_back[1].update_us) / median(&back_to_back[0].update_us),
        median(&paced[1].update_us) / median(&paced[0].update_us)
    );
}

/// Triggered update times over one replay of the run, with `idle` slept
/// before each update: the whole update, and inside the same updates the
/// prediction, the linearisations and the QP solves (the controller's phase
/// probe reads the clock as each phase begins).
fn closed_loop_times_us(
    controller: &mut Controller,
    run: &[(Measurement, Command)],
    idle: Duration,
) -> PhaseTimes {
    let mut times = PhaseTimes::default();
    controller.reset();
    for (o, _) in run {
        if !idle.is_zero() {
            std::thread::sleep(idle);
        }
        let mut phase_us = [0.0; 3];
        let mut current: Option<(UpdatePhase, Instant)> = None;
        let started = Instant::now();
        let command = controller.update_probed(black_box(o), &mut |phase| {
            let now = Instant::now();
            if let Some((previous, since)) = current {
                let slot = match previous {
                    UpdatePhase::Prediction => Some(0),
                    UpdatePhase::Linearisation => Some(1),
                    UpdatePhase::QpSolve => Some(2),
                    UpdatePhase::Finished => None,
                };
                if let Some(slot) = slot {
                    phase_us[slot] += (now - since).as_secs_f64() * 1e6;
                }
            }
            current = Some((phase, now));
        });
        let us = started.elapsed().as_secs_f64() * 1e6;
        if command.triggered {
            times.update_us.push(us);
            times.prediction_us.push(phase_us[0]);
            times.linearisation_us.push(phase_us[1]);
            times.qp_us.push(phase_us[2]);
        }
    }
    times
}

/// Per triggered update: the whole update and three of its phases (µs).
#[derive(Default)]
struct PhaseTimes {
    update_us: Vec<f64>,
    prediction_us: Vec<f64>,
    linearisation_us: Vec<f64>,
    qp_us: Vec<f64>,
}

impl PhaseTimes {
    fn extend(&mut self, other: PhaseTimes) {
        self.update_us.extend(other.update_us);
        self.prediction_us.extend(other.prediction_us);
        self.linearisation_us.extend(other.linearisation_us);
        self.qp_us.extend(other.qp_us);
    }

    fn print(&mut self, solver: &str, how: &str) {
        print_distribution(solver, "NMPC update", how, &mut self.update_us);
        print_distribution(solver, "  prediction", how, &mut self.prediction_us);
        print_distribution(
            solver,
            "  rollout + linearisation",
            how,
            &mut self.linearisation_us,
        );
        print_distribution(solver, "  QP solve", how, &mut self.qp_us);
    }
}

fn print_distribution(solver: &str, what: &str, how: &str, times_us: &mut [f64]) {
    times_us.sort_by(f64::total_cmp);
    println!(
        "{what} ({solver}) over {} triggered updates of a closed loop (A = 1, T = 0.75 s), {how}: p50 {:.0} us, p90 {:.0} us, p99 {:.0} us, max {:.0} us",
        times_us.len(),
        percentile(times_us, 0.5),
        percentile(times_us, 0.9),
        percentile(times_us, 0.99),
        times_us[times_us.len() - 1]
    );
}

criterion_group!(benches, bench_control);
criterion_main!(benches);
