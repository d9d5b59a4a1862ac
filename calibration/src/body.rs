//! The body's part of the calibration: the mass and the lever ratio from the
//! paper's eq. (6b), L̈_MT = −(r²/m)(F_T + F_ac) + g r, on the recorded
//! kinematics and forces.
//!
//! An equation-error fit: between two samples the recorded change of MTU
//! velocity must equal the integral of eq. (6b), taken by the trapezoid rule
//! for F_T and as held for F_ac (the actuator's command is held between
//! samples). The residual is linear in θ = (g r, r²/m), an intercept and a
//! slope against the force: r is the intercept over the known g, m is r²
//! over the slope. The two are told apart as long as the force varies over
//! the session (hopping takes it from zero in flight to thousands of
//! newtons), and Gauss–Newton lands on them in a few steps.

use crate::trace::Recording;

pub struct BodyProblem<'a> {
    recording: &'a Recording,
    gravity_mps2: f64,
}

impl<'a> BodyProblem<'a> {
    pub fn new(recording: &'a Recording, gravity_mps2: f64) -> Self {
        Self {
            recording,
            gravity_mps2,
        }
    }

    /// One residual per interval between samples.
    pub fn residual_count(&self) -> usize {
        self.recording.len().saturating_sub(1)
    }

    /// r_k = ΔL̇_MT/Δt recorded − mean L̈_MT of eq. (6b) over the interval
    /// [m/s²], for p = [mass (kg), lever ratio].
    pub fn residuals(&self, p: &[f64], r: &mut [f64]) -> bool {
        let (mass_kg, lever_ratio) = (p[0], p[1]);
        if !(mass_kg.is_finite() && mass_kg > 0.0 && lever_ratio.is_finite() && lever_ratio > 0.0) {
            return false;
        }
        let rec = self.recording;
        let per_force = lever_ratio * lever_ratio / mass_kg;
        let gravity_on_lever = self.gravity_mps2 * lever_ratio;
        for (k, slot) in r.iter_mut().enumerate() {
            let h = rec.t_s[k + 1] - rec.t_s[k];
            let recorded = (rec.mtu_velocity_mps[k + 1] - rec.mtu_velocity_mps[k]) / h;
            let force =
                0.5 * (rec.tendon_force_n[k] + rec.tendon_force_n[k + 1]) + rec.actuator_force_n[k];
            *slot = recorded - (gravity_on_lever - per_force * force);
        }
        true
    }
}
