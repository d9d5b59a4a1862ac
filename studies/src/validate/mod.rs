//! Model validation on this plant's hopping trajectories (the paper's section
//! III.A): how far the linearised force-velocity model is from nonlinear ones,
//! and why the parallel damping is needed near zero activation.

pub mod figure;
pub mod report;

use model::{ForceVelocity, Model, PlantState};
use plant_sim::simulate::{Condition, ConditionError, Failure, RunSummary, Simulation, Timing};
use serde::Serialize;

/// Agreement of a model's tendon force trace with a reference trace.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Agreement {
    /// RMS difference divided by the reference's range (max − min).
    pub nrmse_of_range: f64,
    /// Squared Pearson correlation between the two traces.
    pub r_squared: f64,
    /// Largest absolute difference.
    pub max_abs_error_n: f64,
}

/// Compares two traces of equal length sample by sample.
pub fn agreement(reference: &[f64], model: &[f64]) -> Agreement {
    let n = reference.len().min(model.len()).max(1) as f64;
    let pairs = || reference.iter().zip(model);
    let mean_r = reference.iter().sum::<f64>() / n;
    let mean_m = model.iter().sum::<f64>() / n;
    let (mut sse, mut srr, mut smm, mut srm, mut max_abs) = (0.0, 0.0, 0.0, 0.0, 0.0f64);
    for (r, m) in pairs() {
        sse += (m - r) * (m - r);
        srr += (r - mean_r) * (r - mean_r);
        smm += (m - mean_m) * (m - mean_m);
        srm += (r - mean_r) * (m - mean_m);
        max_abs = max_abs.max((m - r).abs());
    }
    let (lo, hi) = reference
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &r| (lo.min(r), hi.max(r)));
    Agreement {
        nrmse_of_range: (sse / n).sqrt() / (hi - lo),
        r_squared: srm * srm / (srr * smm),
        max_abs_error_n: max_abs,
    }
}

/// The tendon force at every step of a run, with its summary.
pub fn tendon_force_trace(
    model: &Model,
    condition: Condition,
    timing: Timing,
) -> Result<(Vec<f64>, RunSummary), ConditionError> {
    let sim = Simulation::new(model, condition, timing)?;
    let mut force_n =
        Vec::with_capacity(condition.hops * (condition.period_s / timing.dt_s) as usize);
    let run = sim.run_open_loop(|s| force_n.push(s.outputs.tendon_force_n));
    Ok((force_n, run))
}

/// The linearised model against both nonlinear force-velocity curves on one condition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForceVelocityComparison {
    pub amplitude: f64,
    pub period_s: f64,
    pub hops: usize,
    /// Linearised model vs the CEINMS-points model (the reference).
    pub vs_ceinms: Agreement,
    /// Linearised model vs the De Groote model (the reference).
    pub vs_de_groote: Agreement,
    pub max_peak_linear_n: f64,
    pub max_peak_ceinms_n: f64,
    pub max_peak_de_groote_n: f64,
    /// Tendon force every step, for figures: linear, CEINMS, De Groote.
    #[serde(skip)]
    pub traces_n: [Vec<f64>; 3],
}

/// Runs one condition with the three force-velocity relations.
pub fn compare_force_velocity(
    linear: &Model,
    condition: Condition,
    timing: Timing,
) -> Result<ForceVelocityComparison, ConditionError> {
    let ceinms = linear
        .clone()
        .with_force_velocity(ForceVelocity::CeinmsPoints);
    let de_groote = linear.clone().with_force_velocity(ForceVelocity::DeGroote);
    let (f_lin, r_lin) = tendon_force_trace(linear, condition, timing)?;
    let (f_cei, r_cei) = tendon_force_trace(&ceinms, condition, timing)?;
    let (f_dg, r_dg) = tendon_force_trace(&de_groote, condition, timing)?;
    Ok(ForceVelocityComparison {
        amplitude: condition.amplitude,
        period_s: condition.period_s,
        hops: condition.hops,
        vs_ceinms: agreement(&f_cei, &f_lin),
        vs_de_groote: agreement(&f_dg, &f_lin),
        max_peak_linear_n: r_lin.max_peak_n,
        max_peak_ceinms_n: r_cei.max_peak_n,
        max_peak_de_groote_n: r_dg.max_peak_n,
        traces_n: [f_lin, f_cei, f_dg],
    })
}

/// Fibre speeds above this many V_max are taken as a blow-up: no muscle
/// shortens or lengthens ten times faster than its maximum shortening speed.
pub const BLOW_UP_VMAX: f64 = 10.0;

/// A run near zero activation, damped or not.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StabilityRun {
    pub damping: f64,
    pub condition: Condition,
    /// Time of the first state that was not a number.
    pub failure: Option<Failure>,
    /// BLOW_UP_VMAX · V_max of this model.
    pub blow_up_speed_mps: f64,
    /// First time |L̇_M| exceeded `blow_up_speed_mps`.
    pub blow_up_s: Option<f64>,
    /// Activation at that time.
    pub blow_up_activation: Option<f64>,
    pub max_abs_fiber_velocity_mps: f64,
    /// Largest finite tendon force seen.
    pub max_tendon_force_n: f64,
    /// Activation when the run ended or failed.
    pub last_activation: f64,
    /// Simulated time before the run ended or failed.
    pub simulated_s: f64,
    /// (t, F_T) every step, for figures.
    #[serde(skip)]
    pub tendon_force_n: Vec<(f64, f64)>,
    /// (t, L̇_M) every step (from successive fibre lengths), for figures.
    #[serde(skip)]
    pub fiber_velocity_mps: Vec<(f64, f64)>,
}

/// The open-loop state of a condition at the step nearest `t_s`.
pub fn state_at(
    model: &Model,
    condition: Condition,
    timing: Timing,
    t_s: f64,
) -> Result<PlantState, ConditionError> {
    let mut found = None;
    Simulation::new(model, condition, timing)?.run_open_loop(|s| {
        if found.is_none() && s.t_s >= t_s - 0.5 * timing.dt_s {
            found = Some(s.state);
        }
    });
    Ok(found.unwrap_or_else(|| model.static_equilibrium()))
}

/// Runs a condition with a given parallel damping and watches the fibre;
/// `start` = (t, state) begins there instead of at rest at t = 0.
pub fn stability_run(
    model: &Model,
    damping: f64,
    condition: Condition,
    timing: Timing,
    start: Option<(f64, PlantState)>,
) -> Result<StabilityRun, ConditionError> {
    let model = model.clone().with_damping(damping);
    let mut sim = Simulation::new(&model, condition, timing)?;
    if let Some((t_s, state)) = start {
        sim = sim.starting_at(t_s, state);
    }
    let mut previous: Option<(f64, f64)> = None;
    let mut out = StabilityRun {
        damping,
        condition,
        failure: None,
        blow_up_speed_mps: BLOW_UP_VMAX * model.max_velocity_mps(),
        blow_up_s: None,
        blow_up_activation: None,
        max_abs_fiber_velocity_mps: 0.0,
        max_tendon_force_n: 0.0,
        last_activation: 0.0,
        simulated_s: 0.0,
        tendon_force_n: Vec::new(),
        fiber_velocity_mps: Vec::new(),
    };
    let run = sim.run_open_loop(|s| {
        if let Some((t0, l0)) = previous {
            let v = (s.state.fiber_length_m - l0) / (s.t_s - t0);
            out.fiber_velocity_mps.push((t0, v));
            out.max_abs_fiber_velocity_mps = out.max_abs_fiber_velocity_mps.max(v.abs());
            if v.abs() > out.blow_up_speed_mps && out.blow_up_s.is_none() {
                out.blow_up_s = Some(t0);
                out.blow_up_activation = Some(s.state.activation);
            }
        }
        previous = Some((s.t_s, s.state.fiber_length_m));
        out.tendon_force_n.push((s.t_s, s.outputs.tendon_force_n));
        out.max_tendon_force_n = out.max_tendon_force_n.max(s.outputs.tendon_force_n);
        out.last_activation = s.state.activation;
        out.simulated_s = s.t_s;
    });
    out.failure = run.failure;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::Params;

    fn timing() -> Timing {
        Timing {
            dt_s: 0.00025,
            zoh_s: 0.01,
        }
    }

    #[test]
    fn agreement_of_a_trace_with_itself_is_perfect() {
        let r = [1.0, 3.0, 2.0, 5.0];
        let a = agreement(&r, &r);
        assert_eq!(a.nrmse_of_range, 0.0);
        assert!((a.r_squared - 1.0).abs() < 1e-15);
        let shifted: Vec<f64> = r.iter().map(|x| x + 0.4).collect();
        let a = agreement(&r, &shifted);
        assert!((a.nrmse_of_range - 0.1).abs() < 1e-12);
        assert!((a.r_squared - 1.0).abs() < 1e-12);
        assert!((a.max_abs_error_n - 0.4).abs() < 1e-12);
    }

    #[test]
    fn the_linearised_model_is_close_to_the_nonlinear_ones_on_a_hop() {
        let model = Model::new(&Params::default());
        let c = compare_force_velocity(&model, Condition::new(1.0, 0.4, 3), timing()).unwrap();
        // Measured: 9.8 % / 0.91 (CEINMS) and 11.6 % / 0.88 (De Groote) on
        // three hops: a guard against a broken comparison, not a claim.
        for a in [c.vs_ceinms, c.vs_de_groote] {
            assert!(a.nrmse_of_range < 0.15 && a.r_squared > 0.8, "{a:?}");
        }
    }

    #[test]
    fn without_damping_the_model_fails_at_zero_activation_and_with_damping_it_rests() {
        let model = Model::new(&Params::default());
        let rest = Condition::new(0.0, 0.4, 2);
        let damped = stability_run(&model, 0.1, rest, timing(), None).unwrap();
        assert!(damped.failure.is_none() && damped.blow_up_s.is_none());
        assert!(damped.max_abs_fiber_velocity_mps < 1e-9);
        let undamped = stability_run(&model, 0.0, rest, timing(), None).unwrap();
        assert!(
            undamped.failure.is_some() || undamped.blow_up_s.is_some(),
            "{undamped:?}"
        );
    }
}

/// The hopping conditions of the force-velocity comparison: the paper's grid
/// corners and middle, where fibre speeds differ most.
pub const COMPARISON_CONDITIONS: [(f64, f64); 6] = [
    (1.0, 0.4),
    (1.0, 0.25),
    (0.5, 0.4),
    (0.25, 0.6),
    (0.75, 1.0),
    (0.05, 0.25),
];

/// A near-zero-activation scenario run with and without damping.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StabilityCase {
    pub name: &'static str,
    pub description: &'static str,
    pub damped: StabilityRun,
    pub undamped: StabilityRun,
}

/// Everything `validate-model` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Study {
    pub timing: Timing,
    pub comparisons: Vec<ForceVelocityComparison>,
    pub stability: Vec<StabilityCase>,
}

/// Runs the comparison on `COMPARISON_CONDITIONS` (`hops` each) and the
/// near-zero-activation scenarios, on all cores.
pub fn run_study(model: &Model, timing: Timing, hops: usize) -> Result<Study, ConditionError> {
    use rayon::prelude::*;
    let comparisons = COMPARISON_CONDITIONS
        .par_iter()
        .map(|&(a, t)| compare_force_velocity(model, Condition::new(a, t, hops), timing))
        .collect::<Result<Vec<_>, _>>()?;
    // The undamped model cannot even start at a = 0 (its fibre velocity is
    // 0/0 there), so the active scenarios hand both models the same state of
    // the damped model in mid-hop.
    let hopping = Condition::new(1.0, 0.4, 5);
    let rising = state_at(model, hopping, timing, 0.05)?;
    let at_peak_activation = state_at(model, hopping, timing, 0.2)?;
    type Scenario = (
        &'static str,
        &'static str,
        Condition,
        Option<(f64, PlantState)>,
    );
    let scenarios: [Scenario; 3] = [
        (
            "rest",
            "no excitation (A = 0) for 2 s, from the static equilibrium at a = 0",
            Condition::new(0.0, 0.4, 5),
            None,
        ),
        (
            "hopping",
            "A = 1, T = 0.4 s, 5 hops, from the damped model's state at t = 0.05 s (a > 0)",
            hopping,
            Some((0.05, rising)),
        ),
        (
            "release",
            "excitation off for 2 s from the damped model's state at the end of an A = 1, T = 0.4 s push-off (t = 0.2 s)",
            Condition {
                active_hops: Some(0),
                ..hopping
            },
            Some((0.0, at_peak_activation)),
        ),
    ];
    let damping = model.damping();
    let stability = scenarios
        .par_iter()
        .map(|&(name, description, condition, start)| {
            Ok(StabilityCase {
                name,
                description,
                damped: stability_run(model, damping, condition, timing, start)?,
                undamped: stability_run(model, 0.0, condition, timing, start)?,
            })
        })
        .collect::<Result<Vec<_>, ConditionError>>()?;
    Ok(Study {
        timing,
        comparisons,
        stability,
    })
}
