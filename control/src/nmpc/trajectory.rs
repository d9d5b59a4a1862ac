//! The linearisation point of a QP iteration: the inner model simulated under
//! the current control guess, with f(x̄_i, a_i, 0) and ∂f/∂x at every
//! collocation point.

use model::{Dual64, ForceState, Model};

/// Nominal trajectory and its Jacobians at the collocation points.
#[derive(Debug, Clone)]
pub struct Linearisation {
    pub model: Model,
    /// Collocation interval h.
    pub h_s: f64,
    /// x̄_i, i = 0..=K.
    pub states: Vec<[f64; 3]>,
    /// f(x̄_i, a_i, F_ac = 0).
    pub rates: Vec<[f64; 3]>,
    /// ∂f/∂x at x̄_i, row-major.
    pub jacobians: Vec<[[f64; 3]; 3]>,
}

impl Linearisation {
    pub fn new(model: Model, max_intervals: usize, h_s: f64) -> Self {
        Self {
            model,
            h_s,
            states: vec![[0.0; 3]; max_intervals + 1],
            rates: vec![[0.0; 3]; max_intervals + 1],
            jacobians: vec![[[0.0; 3]; 3]; max_intervals + 1],
        }
    }

    /// Simulates from x0 with the ZOH forces `controls_n` (M intervals each) by
    /// RK4 at the collocation step, and linearises at every point.
    pub fn linearise(
        &mut self,
        x0: &ForceState<f64>,
        activation: &[f64],
        controls_n: &[f64],
        collocation_per_zoh: usize,
    ) {
        let intervals = controls_n.len() * collocation_per_zoh;
        let m = &self.model;
        let h = self.h_s;
        let mut x = *x0;
        for i in 0..=intervals {
            self.states[i] = x.to_array();
            let (rate, jacobian) = rate_and_jacobian(m, &x, activation[i]);
            self.rates[i] = rate;
            self.jacobians[i] = jacobian;
            if i == intervals {
                break;
            }
            let force = controls_n[i / collocation_per_zoh];
            let (a0, a1) = (activation[i], activation[i + 1]);
            let a_mid = 0.5 * (a0 + a1);
            let k1 = m.force_derivative(&x, a0, force);
            let k2 = m.force_derivative(&axpy(&x, 0.5 * h, &k1), a_mid, force);
            let k3 = m.force_derivative(&axpy(&x, 0.5 * h, &k2), a_mid, force);
            let k4 = m.force_derivative(&axpy(&x, h, &k3), a1, force);
            x = ForceState {
                tendon_force_n: x.tendon_force_n
                    + h / 6.0
                        * (k1.tendon_force_n
                            + 2.0 * k2.tendon_force_n
                            + 2.0 * k3.tendon_force_n
                            + k4.tendon_force_n),
                mtu_length_m: x.mtu_length_m
                    + h / 6.0
                        * (k1.mtu_length_m + 2.0 * k2.mtu_length_m + 2.0 * k3.mtu_length_m + k4.mtu_length_m),
                mtu_velocity_mps: x.mtu_velocity_mps
                    + h / 6.0
                        * (k1.mtu_velocity_mps
                            + 2.0 * k2.mtu_velocity_mps
                            + 2.0 * k3.mtu_velocity_mps
                            + k4.mtu_velocity_mps),
            };
        }
    }

    pub fn is_finite(&self, nodes: usize) -> bool {
        self.states[..nodes]
            .iter()
            .chain(&self.rates[..nodes])
            .all(|v| v.iter().all(|x| x.is_finite()))
            && self.jacobians[..nodes]
                .iter()
                .all(|j| j.iter().flatten().all(|x| x.is_finite()))
    }
}

fn axpy(x: &ForceState<f64>, h: f64, d: &ForceState<f64>) -> ForceState<f64> {
    ForceState {
        tendon_force_n: x.tendon_force_n + h * d.tendon_force_n,
        mtu_length_m: x.mtu_length_m + h * d.mtu_length_m,
        mtu_velocity_mps: x.mtu_velocity_mps + h * d.mtu_velocity_mps,
    }
}

/// f(x, a, 0) and ∂f/∂x, one forward-mode dual pass per state component.
fn rate_and_jacobian(m: &Model, x: &ForceState<f64>, activation: f64) -> ([f64; 3], [[f64; 3]; 3]) {
    let xa = x.to_array();
    let mut jacobian = [[0.0; 3]; 3];
    let mut rate = [0.0; 3];
    for c in 0..3 {
        let seeded: [Dual64; 3] =
            std::array::from_fn(|k| Dual64::new(xa[k], if k == c { 1.0 } else { 0.0 }));
        let d = m.force_derivative(&ForceState::from_array(seeded), activation, 0.0);
        let out = d.to_array();
        for r in 0..3 {
            jacobian[r][c] = out[r].eps;
            rate[r] = out[r].re;
        }
    }
    (rate, jacobian)
}
