//! Closed loops with the NMPC that record its triggered problems, and replays
//! of the same loops that time `Nmpc::solve` on each of them.
//!
//! The loop is the plant of MODEL.md (RK4, 0.25 ms) under `Controller::update`
//! every ZOH period. Beside the controller runs a replica of its NMPC path
//! built from the public pieces (predictor, eq. 9, eq. 10, `Nmpc`), so that the
//! inputs of every solve can be written down; the replica's answer is checked
//! against the controller's on every update. A second `Nmpc` with the other
//! iteration count (1 QP at the former default tolerance 1e-5 beside the
//! default 2, else 2) shadows the first on the same states (with its own plan
//! as warm start, as it would have in a loop of its own).

use super::problem::{
    FORMAT_VERSION, Instance, ModelCheck, ModelConstants, OcpSettings, OurResults, OurSolution,
    ProblemSet,
};
use super::rollout::states_at;
use crate::timed::{PosedProblem, load_average};
use control::{
    Controller, ControllerConfig, ControllerKind, ExpectedExcitation, Measurement, Nmpc,
    TendonForcePredictor, choose_horizon, desired_force_profile,
};
use model::{HalfSine, Model, Params};

/// Which closed loops to record.
#[derive(Debug, Clone)]
pub struct CapturePlan {
    pub amplitudes: Vec<f64>,
    pub periods_s: Vec<f64>,
    pub hops: usize,
    /// Timed replays of every loop (the first, recording run is not timed).
    pub replays: usize,
}

/// The problem inputs of one triggered update, before they become an [`Instance`].
struct Triggered {
    t_s: f64,
    posed: PosedProblem,
    warm_start_n: Vec<f64>,
}

/// What the NMPCs answered in one pass over a loop: the default, which drives
/// the loop, and its shadow.
#[derive(Default)]
struct Answers {
    default: Vec<Answer>,
    shadow: Vec<Answer>,
}

/// The replica of the controller's NMPC path, with a shadow NMPC of the other iteration count.
struct Replica {
    predictor: TendonForcePredictor,
    excitation: ExpectedExcitation,
    nmpc1: Nmpc,
    nmpc2: Nmpc,
    config: ControllerConfig,
    steps_per_node: usize,
}

impl Replica {
    fn new(model: &Model, config: &ControllerConfig, excitation: HalfSine) -> Self {
        let limits = &config.limits;
        let dt = config.predictor_dt_s;
        let max_steps = choose_horizon(
            limits.horizon_max_s,
            limits.horizon_min_s,
            limits.horizon_max_s,
            limits.zoh_s,
        );
        let shadow = shadow_config(config);
        let m = config.nmpc.collocation_per_zoh;
        Self {
            predictor: TendonForcePredictor::new(model.clone(), limits.horizon_max_s, dt),
            excitation: ExpectedExcitation {
                profile: excitation,
                excitation_belief_scale: 1.0 + config.excitation_belief,
            },
            nmpc1: Nmpc::new(model, config, max_steps, dt).expect("default NMPC"),
            nmpc2: Nmpc::new(model, &shadow, max_steps, dt).expect("shadow NMPC"),
            config: config.clone(),
            steps_per_node: ((limits.zoh_s / dt).round() as usize) / m,
        }
    }

    /// The inputs of the NMPC for `o`, or None when the predictor does not trigger.
    fn problem(&mut self, o: &Measurement) -> Option<Triggered> {
        let limits = &self.config.limits;
        let p = self.predictor.predict_tendon_force(o, &self.excitation);
        if p.peak_n() <= limits.threshold_n {
            return None;
        }
        let steps = choose_horizon(
            p.peak_after_s(),
            limits.horizon_min_s,
            limits.horizon_max_s,
            limits.zoh_s,
        );
        let nodes = steps * self.config.nmpc.collocation_per_zoh + 1;
        let predicted: Vec<f64> = (0..nodes)
            .map(|j| p.tendon_force_n[j * self.steps_per_node])
            .collect();
        let mut desired_n = vec![0.0; nodes];
        desired_force_profile(
            &predicted,
            limits.threshold_n,
            self.config.desired,
            &mut desired_n,
        );
        // The RTI's warm start, as `Nmpc::solve` builds it: the plan shifted by
        // one period, its last move held; zero without a plan.
        let plan = self.nmpc1.plan_n();
        let warm_start_n = (0..steps)
            .map(|j| {
                if plan.is_empty() {
                    0.0
                } else {
                    plan[(1 + j).min(plan.len() - 1)]
                }
            })
            .collect();
        Some(Triggered {
            t_s: o.time_s,
            posed: PosedProblem {
                steps,
                x0: control::force_state(o),
                activation: p.activation.clone(),
                desired_n,
                applied_force_n: o.applied_actuator_force_n,
            },
            warm_start_n,
        })
    }

    fn forget(&mut self) {
        self.nmpc1.forget_plan();
        self.nmpc2.forget_plan();
    }
}

/// The shadow of the default NMPC: 2 QPs beside a 1-QP default, else 1 QP at
/// the tolerance that was the default with 1 QP.
fn shadow_config(config: &ControllerConfig) -> ControllerConfig {
    let mut shadow = config.clone();
    if config.nmpc.qp_iterations == 1 {
        shadow.nmpc.qp_iterations = 2;
    } else {
        shadow.nmpc.qp_iterations = 1;
        shadow.nmpc.qp_tolerance = ONE_QP_TOLERANCE;
    }
    shadow
}

/// `qp_tolerance` of the 1-QP default before 2 QPs became the default.
const ONE_QP_TOLERANCE: f64 = 1e-5;

/// One NMPC's answer: solved, its plan, interior-point iterations, slack (N), solve time (µs).
type Answer = (bool, Vec<f64>, u32, f64, f64);

/// Solves with one of the NMPCs and times it; on failure the plan is shifted
/// as the controller's fallback does, and the shifted move is the answer's plan.
fn timed_solve(nmpc: &mut Nmpc, t: &Triggered) -> Answer {
    let (result, us) = t.posed.solve_timed(nmpc);
    match result {
        Ok(s) => (
            true,
            nmpc.plan_n().to_vec(),
            s.interior_point_iterations,
            s.max_violation_n,
            us,
        ),
        Err(_) => {
            let fallback = nmpc.next_planned_force_n();
            (false, fallback.into_iter().collect(), 0, 0.0, us)
        }
    }
}

/// One closed loop: the plant's parameters, the controller's configuration, the hopping condition.
struct LoopSpec<'a> {
    params: &'a Params,
    config: &'a ControllerConfig,
    excitation: HalfSine,
    hops: usize,
}

/// One closed loop of `spec`. With `commands` given, the plant is driven by
/// them (a replay); else by `Controller::update`, whose commands are returned
/// with the count of replica mismatches.
fn run_loop(
    spec: &LoopSpec,
    commands: Option<&[f64]>,
    swap_order: bool,
    mut on_problem: impl FnMut(&Triggered),
    answers: &mut Answers,
) -> (Vec<f64>, usize) {
    let LoopSpec {
        params,
        config,
        excitation,
        hops,
    } = *spec;
    let plant = Model::new(params);
    let mut controller = match commands {
        None => Some(Controller::new(ControllerKind::Nmpc, config, params, excitation).unwrap()),
        Some(_) => None,
    };
    let mut replica = Replica::new(&plant, config, excitation);
    let dt = plant.dt_s();
    let per_zoh = (config.limits.zoh_s / dt).round() as usize;
    let total = (hops as f64 * excitation.period_s / dt).round() as usize;
    let mut s = plant.static_equilibrium();
    let mut force_n = 0.0;
    let mut applied = Vec::new();
    let mut mismatches = 0;
    for k in 0..total {
        let t = k as f64 * dt;
        if k % per_zoh == 0 {
            let o =
                control::measure_state(t, &s, plant.tendon_force_of(&s), excitation.at(t), force_n);
            let replica_force = match replica.problem(&o) {
                None => {
                    replica.forget();
                    Some(0.0)
                }
                Some(problem) => {
                    on_problem(&problem);
                    let (a1, a2) = if swap_order {
                        let a2 = timed_solve(&mut replica.nmpc2, &problem);
                        (timed_solve(&mut replica.nmpc1, &problem), a2)
                    } else {
                        let a1 = timed_solve(&mut replica.nmpc1, &problem);
                        (a1, timed_solve(&mut replica.nmpc2, &problem))
                    };
                    // On a failure the controller takes the shifted plan
                    // while one lasts, else its PD (not replicated here).
                    let force = a1.1.first().copied();
                    answers.default.push(a1);
                    answers.shadow.push(a2);
                    force
                }
            };
            force_n = match (&mut controller, commands) {
                (Some(c), _) => {
                    let command = c.update(&o).actuator_force_n;
                    if replica_force.is_some_and(|f| f != command) {
                        mismatches += 1;
                    }
                    command
                }
                (None, Some(recorded)) => recorded[applied.len()],
                (None, None) => unreachable!(),
            };
            applied.push(force_n);
        }
        s = plant.rk4_step(&s, excitation.at(t), force_n, dt);
    }
    (applied, mismatches)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// The collocation grid of the NLP: M intervals of h per ZOH period, and
/// the fine activation samples per interval at the predictor's step.
#[derive(Debug, Clone, Copy)]
struct Grid {
    m: usize,
    h_s: f64,
    fine_dt_s: f64,
    fine_per_interval: usize,
}

impl Grid {
    fn of(config: &ControllerConfig) -> Self {
        let m = config.nmpc.collocation_per_zoh;
        let h_s = config.limits.zoh_s / m as f64;
        let fine_dt_s = config.predictor_dt_s;
        Self {
            m,
            h_s,
            fine_dt_s,
            fine_per_interval: (h_s / fine_dt_s).round() as usize,
        }
    }
}

/// Records the problems of every loop of `plan`, then times both NMPCs on
/// each of them over `plan.replays` replays.
pub fn capture(plan: &CapturePlan) -> (ProblemSet, OurResults) {
    let params = Params::default();
    let config = ControllerConfig::default().with_configured_sources();
    let model = Model::new(&params);
    let grid = Grid::of(&config);
    let mut instances = Vec::new();
    let mut our = OurResults {
        qp1: Vec::new(),
        qp2: Vec::new(),
        replica_mismatches: 0,
        nondeterministic_replays: 0,
        solver_failures_qp1: 0,
        solver_failures_qp2: 0,
        load_average: load_average(),
    };
    for &amplitude in &plan.amplitudes {
        for &period_s in &plan.periods_s {
            let spec = LoopSpec {
                params: &params,
                config: &config,
                excitation: HalfSine::new(amplitude, period_s),
                hops: plan.hops,
            };
            let mut recorded = Vec::new();
            let mut first = Answers::default();
            let (commands, mismatches) = run_loop(
                &spec,
                None,
                false,
                |p| recorded.push(instance_of(&model, grid, (amplitude, period_s), p)),
                &mut first,
            );
            our.replica_mismatches += mismatches;
            let (times1, times2) = time_replays(&spec, plan.replays, &commands, &first, &mut our);
            keep_answered(
                recorded,
                &first,
                (&times1, &times2),
                &mut our,
                &mut instances,
            );
        }
    }
    let set = ProblemSet {
        format_version: FORMAT_VERSION,
        model: ModelConstants::of(&model),
        ocp: ocp_settings(&config, grid),
        instances,
    };
    (set, our)
}

/// One triggered problem as the peer reads it, at (A, T).
fn instance_of(
    model: &Model,
    grid: Grid,
    (amplitude, period_s): (f64, f64),
    p: &Triggered,
) -> Instance {
    let Grid {
        m,
        fine_dt_s,
        fine_per_interval,
        ..
    } = grid;
    // The states at the collocation points, as arrays.
    let rollout = |controls_n: &[f64]| -> Vec<[f64; 3]> {
        states_at(
            model,
            &p.posed.x0,
            &p.posed.activation,
            fine_dt_s,
            controls_n,
            m,
            fine_per_interval,
        )
        .into_iter()
        .map(|(x, _)| x.to_array())
        .collect()
    };
    Instance {
        id: 0,
        amplitude,
        period_s,
        t_s: p.t_s,
        steps: p.posed.steps,
        x0: p.posed.x0.to_array(),
        activation_fine: p.posed.activation.clone(),
        activation_nodes: (0..=p.posed.steps * m)
            .map(|i| p.posed.activation[i * fine_per_interval])
            .collect(),
        activation_midpoints: (0..p.posed.steps * m)
            .map(|i| p.posed.activation[i * fine_per_interval + fine_per_interval / 2])
            .collect(),
        desired_n: p.posed.desired_n.clone(),
        applied_force_n: p.posed.applied_force_n,
        warm_start_n: p.warm_start_n.clone(),
        warm_start_states: rollout(&p.warm_start_n),
        unassisted_states: rollout(&vec![0.0; p.posed.steps]),
        model_check: model_checks(model, p, m, fine_per_interval, fine_dt_s),
    }
}

/// Solve times of every problem of `first` over `replays` replays of the
/// recorded commands; a replay whose answers differ from `first` is counted
/// and left out.
fn time_replays(
    spec: &LoopSpec,
    replays: usize,
    commands: &[f64],
    first: &Answers,
    our: &mut OurResults,
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut times1 = vec![Vec::new(); first.default.len()];
    let mut times2 = vec![Vec::new(); first.shadow.len()];
    for replay in 0..replays {
        let mut again = Answers::default();
        run_loop(spec, Some(commands), replay % 2 == 1, |_| {}, &mut again);
        let same = again.default.len() == first.default.len()
            && again
                .default
                .iter()
                .zip(&first.default)
                .chain(again.shadow.iter().zip(&first.shadow))
                .all(|(a, b)| a.1 == b.1);
        if !same {
            our.nondeterministic_replays += 1;
            continue;
        }
        for (i, (a, b)) in again.default.iter().zip(&again.shadow).enumerate() {
            times1[i].push(a.4);
            times2[i].push(b.4);
        }
    }
    (times1, times2)
}

/// Adds the problems our default NMPC answered (only those are compared)
/// with both NMPCs' answers, filed as 1 QP and 2 QPs; counts the failures.
fn keep_answered(
    recorded: Vec<Instance>,
    first: &Answers,
    (times_default, times_shadow): (&[Vec<f64>], &[Vec<f64>]),
    our: &mut OurResults,
    instances: &mut Vec<Instance>,
) {
    let default_is_one_qp = ControllerConfig::default().nmpc.qp_iterations == 1;
    let solution = |a: &Answer, times: &Vec<f64>| OurSolution {
        ok: a.0,
        controls_n: a.1.clone(),
        interior_point_iterations: a.2,
        slack_n: a.3,
        solve_us_median: median(times.clone()),
        solve_us_min: times.iter().copied().fold(f64::INFINITY, f64::min),
        replays: times.len(),
    };
    for (i, instance) in recorded.into_iter().enumerate() {
        let (default, shadow) = (&first.default[i], &first.shadow[i]);
        let answered = default.0;
        let (a1, t1, a2, t2) = if default_is_one_qp {
            (default, &times_default[i], shadow, &times_shadow[i])
        } else {
            (shadow, &times_shadow[i], default, &times_default[i])
        };
        our.solver_failures_qp1 += usize::from(!a1.0);
        our.solver_failures_qp2 += usize::from(!a2.0);
        if !answered {
            continue;
        }
        our.qp1.push(solution(a1, t1));
        our.qp2.push(solution(a2, t2));
        instances.push(Instance {
            id: instances.len(),
            ..instance
        });
    }
}

fn ocp_settings(config: &ControllerConfig, grid: Grid) -> OcpSettings {
    let limits = &config.limits;
    OcpSettings {
        zoh_s: limits.zoh_s,
        collocation_per_zoh: grid.m,
        interval_s: grid.h_s,
        fine_dt_s: grid.fine_dt_s,
        threshold_n: limits.threshold_n,
        actuator_min_n: limits.actuator_min_n,
        actuator_max_n: limits.actuator_max_n,
        w_actuator: config.weights.actuator,
        w_actuator_rate: config.weights.actuator_rate,
        w_tracking: config.weights.tracking,
        slack_penalty_per_n: config.nmpc.slack_penalty_per_n,
    }
}

/// f of the Rust model at x0 and along the warm start's rollout, with and
/// without actuator force, for the script's check of its symbolic model.
fn model_checks(
    model: &Model,
    p: &Triggered,
    m: usize,
    fine_per_interval: usize,
    fine_dt: f64,
) -> Vec<ModelCheck> {
    let states = states_at(
        model,
        &p.posed.x0,
        &p.posed.activation,
        fine_dt,
        &p.warm_start_n,
        m,
        fine_per_interval,
    );
    states
        .iter()
        .step_by(5)
        .enumerate()
        .flat_map(|(n, (x, a))| {
            [0.0, 300.0 + 100.0 * n as f64].map(|force| ModelCheck {
                x: x.to_array(),
                activation: *a,
                actuator_force_n: force,
                rate: model.force_derivative(x, *a, force).to_array(),
            })
        })
        .collect()
}
