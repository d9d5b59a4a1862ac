//! The structured solver and Clarabel answer the same QPs alike: QPs recorded
//! from closed-loop runs over several conditions, each solved by both. The
//! loop's own answer, whose last QP started warm from the first's slacks and
//! multipliers, is compared with the cold re-solve of the same QP too.

use super::Nmpc;
use super::qp::QpResult;
use crate::{Controller, ControllerConfig, ControllerKind};
use model::{Actuator, ActuatorParams, HalfSine, Model, Params};

type Answer = Option<(QpResult, Vec<f64>)>;

/// Both backends on the last QP `nmpc` solved: (result, plan in N) of each.
fn solve_last_with_both(nmpc: &mut Nmpc) -> (Answer, Answer) {
    let (x0, desired_n, start, steps) = nmpc.last_problem.take().unwrap();
    let qp_index = steps - nmpc.min_steps;
    let structured = nmpc
        .solve_structured(&x0, &desired_n, start, steps, false)
        .map(|r| (r, nmpc.guess_n[..steps].to_vec()));
    let clarabel = nmpc
        .solve_clarabel(qp_index, &x0, &desired_n, start)
        .ok()
        .map(|r| (r, nmpc.guess_n[..steps].to_vec()));
    (structured, clarabel)
}

struct Differences {
    cost_relative: Vec<f64>,
    first_force_n: Vec<f64>,
    plan_force_n: Vec<f64>,
    /// max_j |ΔF_ac,j| between the loop's warm-started plan and the cold re-solve.
    warm_plan_force_n: Vec<f64>,
    structured_iterations: Vec<u32>,
    clarabel_iterations: Vec<u32>,
    structured_failures: usize,
    clarabel_failures: usize,
}

/// The loop's QPs at one condition, its plant's actuator `actuator`, which
/// the controller knows.
fn record(
    (amplitude, period_s): (f64, f64),
    actuator: &ActuatorParams,
    qp_tolerance: f64,
    d: &mut Differences,
) {
    let params = Params::default();
    let plant = Model::new(&params);
    let excitation = HalfSine::new(amplitude, period_s);
    // The paper's protocol: the recorded problems do not depend on a predictor.
    let mut config = ControllerConfig::default().with_configured_sources();
    config.nmpc.qp_tolerance = qp_tolerance;
    config.actuator = *actuator;
    let limits = &config.limits;
    let mut device = Actuator::new(
        actuator,
        plant.dt_s(),
        limits.actuator_min_n,
        limits.actuator_max_n,
    )
    .unwrap();
    let mut controller =
        Controller::new(ControllerKind::Nmpc, &config, &params, excitation).unwrap();
    let mut state = plant.static_equilibrium();
    let steps_per_zoh = (config.limits.zoh_s / plant.dt_s()).round() as usize;
    let total = (5.0 * period_s / plant.dt_s()).round() as usize;
    let mut force_n = 0.0;
    let mut applied_n = 0.0;
    for k in 0..total {
        let t = k as f64 * plant.dt_s();
        if k % steps_per_zoh == 0 {
            let command = controller.update(&crate::measure_state(
                t,
                &state,
                plant.tendon_force_of(&state),
                excitation.at(t),
                applied_n,
            ));
            force_n = command.actuator_force_n;
            let nmpc = controller.nmpc_mut().unwrap();
            if command.triggered {
                let warm_plan = nmpc.plan_n().to_vec();
                match solve_last_with_both(nmpc) {
                    (Some((s, sp)), Some((c, cp))) => {
                        let warm = warm_plan.iter().zip(&sp).map(|(a, b)| (a - b).abs());
                        d.warm_plan_force_n.push(warm.fold(0.0, f64::max));
                        d.cost_relative
                            .push((s.cost - c.cost).abs() / c.cost.abs().max(1e-3));
                        d.first_force_n.push((sp[0] - cp[0]).abs());
                        let worst = sp.iter().zip(&cp).map(|(a, b)| (a - b).abs());
                        d.plan_force_n.push(worst.fold(0.0, f64::max));
                        d.structured_iterations.push(s.iterations);
                        d.clarabel_iterations.push(c.iterations);
                    }
                    (s, c) => {
                        d.structured_failures += usize::from(s.is_none());
                        d.clarabel_failures += usize::from(c.is_none());
                    }
                }
            }
        }
        applied_n = device.step(force_n);
        state = plant.rk4_step(&state, excitation.at(t), applied_n, plant.dt_s());
    }
}

fn quantiles(name: &str, v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    eprintln!(
        "{name}: median {:.3e}, p90 {:.3e}, p99 {:.3e}, max {:.3e}",
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0)
    );
    (q(0.5), q(1.0))
}

/// Records and compares the QPs of nine conditions solved to `qp_tolerance`
/// on `actuator`; returns the largest relative cost, first-move and
/// warm-against-cold plan differences.
fn compare(actuator: &ActuatorParams, qp_tolerance: f64) -> (f64, f64, f64) {
    let mut d = Differences {
        cost_relative: Vec::new(),
        first_force_n: Vec::new(),
        plan_force_n: Vec::new(),
        warm_plan_force_n: Vec::new(),
        structured_iterations: Vec::new(),
        clarabel_iterations: Vec::new(),
        structured_failures: 0,
        clarabel_failures: 0,
    };
    for amplitude in [0.7, 1.0, 1.3] {
        for period_s in [0.35, 0.4, 0.5] {
            record((amplitude, period_s), actuator, qp_tolerance, &mut d);
        }
    }
    let n = d.cost_relative.len();
    eprintln!(
        "tolerance {qp_tolerance:e}: {n} QPs; no answer from Riccati {}, from Clarabel {}",
        d.structured_failures, d.clarabel_failures
    );
    assert!(n >= 300, "only {n} QPs recorded");
    assert_eq!(d.structured_failures, 0, "the structured solver failed");
    let (_, cost_max) = quantiles("relative cost difference", &mut d.cost_relative);
    let (_, first_max) = quantiles("|ΔF_ac,0| (N)", &mut d.first_force_n);
    quantiles("max_j |ΔF_ac,j| (N)", &mut d.plan_force_n);
    let (_, warm_max) = quantiles(
        "max_j |ΔF_ac,j| warm loop vs cold Riccati (N)",
        &mut d.warm_plan_force_n,
    );
    let mut its: Vec<f64> = d.structured_iterations.iter().map(|&i| i as f64).collect();
    quantiles("Riccati IP iterations", &mut its);
    let mut its: Vec<f64> = d.clarabel_iterations.iter().map(|&i| i as f64).collect();
    quantiles("Clarabel IP iterations", &mut its);
    (cost_max, first_max, warm_max)
}

/// At the controller's tolerance the cost is flat in F_ac (w1 = 1e-3 on
/// (F_ac/F0)²), so two answers within a 1e-5 gap may differ by tens of
/// newtons; solved tightly, both backends must land on the same minimiser.
#[test]
fn riccati_and_clarabel_agree_on_recorded_closed_loop_qps() {
    let ideal = ActuatorParams::IDEAL;
    let (cost_max, _, _) = compare(&ideal, ControllerConfig::default().nmpc.qp_tolerance);
    assert!(cost_max <= 1e-2, "cost differs by {cost_max:.2e}");
    let (cost_max, first_max, warm_max) = compare(&ideal, 1e-9);
    // Each solver stops with a gap of at most 1e-9 (1 + |J|), so two answers
    // may differ by twice that; relative to the cost floor of 1e-3 that is 2e-6.
    assert!(cost_max <= 2e-6, "cost differs by {cost_max:.2e}");
    assert!(first_max <= 0.5, "F_ac,0 differs by {first_max:.3} N");
    // The whole plan, not only its first move: as flat as the backends'
    // plans are against each other (0.75 N at most at 1e-9).
    assert!(
        warm_max <= 1.0,
        "the warm-started plan differs from the cold one by {warm_max:.3} N"
    );
}

/// The same with the actuator state, its delay and its rate rows: the
/// bowden and slow actuators of DEVICE.md, known to the controller. The lag
/// smooths what a move does to the tendon force, so the cost is flatter in
/// F_ac,0 than with the ideal actuator, and two answers within 1e-9 of it
/// may part by up to 0.6 N. The rate rows' multipliers weigh each
/// backend's feasibility residual (up to 1e-9 of the bounds' scale) into
/// its cost, so two costs part by a few 1e-9 where the ideal actuator's
/// part by at most 2e-9: up to 5e-6 on the cost floor of 1e-3 (3.8e-6 the
/// worst of some 480 QPs of the slow actuator, p99 5e-7).
#[test]
fn riccati_and_clarabel_agree_with_a_lagging_actuator() {
    for preset in [model::ActuatorPreset::Bowden, model::ActuatorPreset::Slow] {
        let (cost_max, first_max, _) = compare(&preset.params(), 1e-9);
        assert!(
            cost_max <= 5e-6,
            "{preset:?}: cost differs by {cost_max:.2e}"
        );
        assert!(
            first_max <= 1.0,
            "{preset:?}: F_ac,0 differs by {first_max:.3} N"
        );
    }
}
