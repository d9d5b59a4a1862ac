//! Simulations of the force-form model under a ZOH control sequence: the
//! initial guesses handed to the peer, and the evaluator that scores every
//! solver's controls with one and the same cost.

use model::{ForceState, Model};

/// Longest RK4 step of the guesses' rollouts, as the NMPC's own rollout
/// (control/src/nmpc/trajectory.rs) uses.
const GUESS_STEP_S: f64 = 0.00125;

/// The state and activation at every collocation point (K + 1) of a rollout
/// under `controls_n` (M intervals per control), RK4 steps of a whole number
/// of activation samples no longer than 1.25 ms.
pub fn states_at(
    m: &Model,
    x0: &ForceState<f64>,
    activation: &[f64],
    fine_dt_s: f64,
    controls_n: &[f64],
    collocation_per_zoh: usize,
    fine_per_interval: usize,
) -> Vec<(ForceState<f64>, f64)> {
    let step = (1..=fine_per_interval)
        .rev()
        .find(|d| {
            fine_per_interval.is_multiple_of(*d) && *d as f64 * fine_dt_s <= GUESS_STEP_S + 1e-12
        })
        .unwrap_or(1);
    let intervals = controls_n.len() * collocation_per_zoh;
    let mut x = *x0;
    let mut out = Vec::with_capacity(intervals + 1);
    for i in 0..=intervals {
        let fine = i * fine_per_interval;
        out.push((x, activation[fine]));
        if i == intervals {
            break;
        }
        let force = controls_n[i / collocation_per_zoh];
        for k in (fine..fine + fine_per_interval).step_by(step) {
            let (a0, a1) = (activation[k], activation[k + step]);
            x = m.force_rk4_step(
                &x,
                (a0, 0.5 * (a0 + a1), a1),
                force,
                step as f64 * fine_dt_s,
            );
        }
    }
    out
}

/// A fine rollout: RK4 at `fine_dt_s / substeps` with the activation
/// interpolated linearly between its samples. Returns F_T after every step
/// (index 0 = x0), so that index `i · fine_per_interval · substeps` is
/// collocation point i.
pub fn fine_tendon_force(
    m: &Model,
    x0: &ForceState<f64>,
    activation: &[f64],
    fine_dt_s: f64,
    substeps: usize,
    controls_n: &[f64],
    fine_per_zoh: usize,
) -> Vec<f64> {
    let h = fine_dt_s / substeps as f64;
    let mut x = *x0;
    let mut out = vec![x.tendon_force_n];
    for (j, &force) in controls_n.iter().enumerate() {
        for k in j * fine_per_zoh..(j + 1) * fine_per_zoh {
            let (a0, a1) = (activation[k], activation[k + 1]);
            let at = |s: f64| a0 + (a1 - a0) * s / substeps as f64;
            for s in 0..substeps {
                let s = s as f64;
                x = m.force_rk4_step(&x, (at(s), at(s + 0.5), at(s + 1.0)), force, h);
                out.push(x.tendon_force_n);
            }
        }
    }
    out
}
