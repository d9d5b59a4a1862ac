//! The muscle's part of the calibration: F0, tendon slack length and tendon
//! stiffness from the tendon force that the recorded excitation and MTU
//! kinematics imply.
//!
//! The musculotendon unit is simulated on its own, driven by the recorded
//! excitation (through the activation dynamics) and by the recorded MTU
//! length (the body's motion is taken as measured, not simulated), and its
//! tendon force is compared with the recorded one. This subsystem is
//! strongly damped (the fibre's time constant is a few milliseconds), so an
//! error in the parameters never grows along the trajectory: one shooting
//! interval over the whole session is as well conditioned as many.

use crate::trace::Recording;
use model::{Model, Params};

/// The muscle parameters of the fit, in its order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MuscleParameters {
    /// F0.
    pub max_isometric_force_n: f64,
    /// L_ts.
    pub tendon_slack_length_m: f64,
    /// k_lin, the slope of the tendon's linear region in F0 per unit strain.
    pub tendon_normalized_stiffness: f64,
}

impl MuscleParameters {
    pub fn of(params: &Params) -> Self {
        let m = &params.muscle;
        let tendon = model::TendonCurve::new(
            m.tendon.toe_scale,
            m.tendon.toe_exponent,
            m.tendon.toe_strain,
        );
        Self {
            max_isometric_force_n: m.max_isometric_force_n,
            tendon_slack_length_m: m.tendon_slack_length_m,
            tendon_normalized_stiffness: tendon.linear_stiffness,
        }
    }

    pub fn to_vec(self) -> Vec<f64> {
        vec![
            self.max_isometric_force_n,
            self.tendon_slack_length_m,
            self.tendon_normalized_stiffness,
        ]
    }

    pub fn from_slice(p: &[f64]) -> Self {
        Self {
            max_isometric_force_n: p[0],
            tendon_slack_length_m: p[1],
            tendon_normalized_stiffness: p[2],
        }
    }

    /// `params` with these values. The stiffness scales the tendon curve's
    /// strain axis (k_T·s, ε_toe/s): the toe keeps its shape and force, and
    /// k_lin = A_T k_T exp(k_T ε_toe) becomes s·k_lin.
    pub fn applied_to(self, params: &Params) -> Params {
        let mut out = params.clone();
        let scale = self.tendon_normalized_stiffness / Self::of(params).tendon_normalized_stiffness;
        let m = &mut out.muscle;
        m.max_isometric_force_n = self.max_isometric_force_n;
        m.tendon_slack_length_m = self.tendon_slack_length_m;
        m.tendon.toe_exponent *= scale;
        m.tendon.toe_strain /= scale;
        out
    }
}

/// The recorded tendon force from `first` on, and the simulation to compare with it.
pub struct MuscleProblem<'a> {
    recording: &'a Recording,
    /// The first sample with a taut tendon: where the fibre length follows
    /// from the parameters and the recorded force.
    first: usize,
    base: Params,
}

impl<'a> MuscleProblem<'a> {
    /// None when the tendon is never taut (no force above 1 N).
    pub fn new(recording: &'a Recording, base: &Params) -> Option<Self> {
        let first = recording.tendon_force_n.iter().position(|&f| f > 1.0)?;
        Some(Self {
            recording,
            first,
            base: base.clone(),
        })
    }

    /// Number of residuals: one per sample after the first.
    pub fn residual_count(&self) -> usize {
        self.recording.len() - self.first - 1
    }

    /// The recorded force the residuals are compared against.
    pub fn measured_n(&self) -> &[f64] {
        &self.recording.tendon_force_n[self.first + 1..]
    }

    /// r_k = F_T simulated − F_T recorded [N]; false if the simulation left
    /// the model's domain (parameters far from any subject).
    pub fn residuals(&self, p: &[f64], r: &mut [f64]) -> bool {
        let parameters = MuscleParameters::from_slice(p);
        if p.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return false;
        }
        let params = parameters.applied_to(&self.base);
        if params.validate().is_err() {
            return false;
        }
        simulate_tendon_force(&Model::new(&params), self.recording, self.first, r)
    }
}

/// The recorded MTU length between samples k and k + 1: the cubic Hermite
/// of the recorded lengths and velocities at both ends.
#[derive(Debug, Clone, Copy)]
struct MtuPath {
    h: f64,
    l0: f64,
    l1: f64,
    v0: f64,
    v1: f64,
}

impl MtuPath {
    fn between(rec: &Recording, k: usize) -> Self {
        Self {
            h: rec.t_s[k + 1] - rec.t_s[k],
            l0: rec.mtu_length_m[k],
            l1: rec.mtu_length_m[k + 1],
            v0: rec.mtu_velocity_mps[k],
            v1: rec.mtu_velocity_mps[k + 1],
        }
    }

    /// L_MT at fraction s ∈ [0, 1] of the interval.
    fn at(&self, s: f64) -> f64 {
        let (s2, s3) = (s * s, s * s * s);
        (2.0 * s3 - 3.0 * s2 + 1.0) * self.l0
            + (s3 - 2.0 * s2 + s) * self.h * self.v0
            + (3.0 * s2 - 2.0 * s3) * self.l1
            + (s3 - s2) * self.h * self.v1
    }
}

/// Fills `out[k]` with the tendon force at sample `first + 1 + k`. Between
/// samples, RK4 steps no longer than the plant's own step follow the
/// recorded MTU length (`MtuPath`) with the excitation held over each step,
/// as the plant holds it; when samples are further apart than one step, the
/// excitation of the steps between them is interpolated linearly.
fn simulate_tendon_force(model: &Model, rec: &Recording, first: usize, out: &mut [f64]) -> bool {
    let Some(mut fiber_m) =
        fiber_length_from_force(model, rec.tendon_force_n[first], rec.mtu_length_m[first])
    else {
        return false;
    };
    // The activation cannot be measured; at the first taut sample it is
    // taken in equilibrium with the excitation.
    let mut activation = rec.excitation[first];
    let derivative = |a: f64, l_m: f64, l_mt: f64, u: f64| {
        let x = model.projected_fiber_length(l_m);
        let force = model.tendon_force_n(model.tendon_strain(l_mt, x));
        (
            model.activation_rate(u, a),
            model.fiber_velocity_mps(a, l_m, x / l_m, force),
        )
    };
    for (k, slot) in (first..rec.len() - 1).zip(out.iter_mut()) {
        let path = MtuPath::between(rec, k);
        // A hair of tolerance so that a trace at the plant's step takes one step.
        let steps = ((path.h / model.dt_s()) * (1.0 - 1e-9)).ceil().max(1.0) as usize;
        let step_s = path.h / steps as f64;
        let (u0, u1) = (rec.excitation[k], rec.excitation[k + 1]);
        for j in 0..steps {
            let (s0, s1) = (j as f64 / steps as f64, (j + 1) as f64 / steps as f64);
            let u = u0 + (u1 - u0) * s0;
            let (l_start, l_mid, l_end) = (path.at(s0), path.at(0.5 * (s0 + s1)), path.at(s1));
            let half = 0.5 * step_s;
            let k1 = derivative(activation, fiber_m, l_start, u);
            let k2 = derivative(activation + half * k1.0, fiber_m + half * k1.1, l_mid, u);
            let k3 = derivative(activation + half * k2.0, fiber_m + half * k2.1, l_mid, u);
            let k4 = derivative(
                activation + step_s * k3.0,
                fiber_m + step_s * k3.1,
                l_end,
                u,
            );
            activation += step_s / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            fiber_m += step_s / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            fiber_m = fiber_m.max(model.min_fiber_length_m());
        }
        let x = model.projected_fiber_length(fiber_m);
        *slot = model.tendon_force_n(model.tendon_strain(path.l1, x)) - rec.tendon_force_n[k + 1];
        if !slot.is_finite() {
            return false;
        }
    }
    true
}

/// L_M with F_T = F0 f_T(ε): ε = f_T⁻¹(F_T/F0), x = L_MT − L_ts(1 + ε), L_M = √(x² + w²).
fn fiber_length_from_force(model: &Model, tendon_force_n: f64, mtu_length_m: f64) -> Option<f64> {
    let strain = model
        .tendon()
        .strain(tendon_force_n / model.max_isometric_force_n());
    let projected = mtu_length_m - model.tendon_slack_length_m() * (1.0 + strain);
    let fiber = projected.hypot(model.fiber_width_m());
    (projected > 0.0 && fiber.is_finite()).then_some(fiber.max(model.min_fiber_length_m()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stiffness_scales_the_strain_axis_and_keeps_the_toe() {
        let base = Params::default();
        let start = MuscleParameters::of(&base);
        assert!((start.tendon_normalized_stiffness - 36.7014).abs() < 1e-3);
        let stiffer = MuscleParameters {
            tendon_normalized_stiffness: 1.1 * start.tendon_normalized_stiffness,
            ..start
        };
        let params = stiffer.applied_to(&base);
        let back = MuscleParameters::of(&params);
        assert!(
            (back.tendon_normalized_stiffness / start.tendon_normalized_stiffness - 1.1).abs()
                < 1e-12
        );
        let t = &params.muscle.tendon;
        let toe = t.toe_scale * (t.toe_exponent * t.toe_strain).exp_m1();
        assert!((toe - 0.226297).abs() < 1e-5, "{toe}");
    }

    #[test]
    fn the_fibre_length_of_the_static_equilibrium_comes_back_from_its_force() {
        let model = Model::new(&Params::default());
        let rest = model.static_equilibrium();
        let force = model.tendon_force_of(&rest);
        let fiber = fiber_length_from_force(&model, force, rest.mtu_length_m).unwrap();
        assert!(
            (fiber - rest.fiber_length_m).abs() < 1e-9,
            "{fiber} vs {}",
            rest.fiber_length_m
        );
    }
}
