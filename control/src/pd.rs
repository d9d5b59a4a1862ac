//! The predictive PD baseline (the paper's Fig. 2f): a PD on the next-step
//! error e = F_pred,next − F_des,next. The paper does not say which form; two
//! are kept:
//!
//! - incremental (velocity) form, the default of CONTROL.md:
//!   F_ac,k = F_ac,k−1 + Kp e_k + Kd (e_k − e_k−1) / ZOH;
//! - positional form: F_ac,k = Kp e_k + Kd (e_k − e_k−1) / ZOH.
//!
//! The constrained variant clips the output to the actuator limits; in the
//! incremental form the state is the clipped output, so it cannot wind up.

use serde::{Deserialize, Serialize};

/// Which PD law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PdForm {
    #[default]
    Incremental,
    Positional,
}

/// Incremental PD on the predicted next-step tendon-force error.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictivePd {
    kp: f64,
    kd: f64,
    zoh_s: f64,
    form: PdForm,
    /// `None` for the unconstrained baseline.
    limits_n: Option<(f64, f64)>,
    previous_error_n: Option<f64>,
    output_n: f64,
}

impl PredictivePd {
    pub fn new(kp: f64, kd: f64, zoh_s: f64, form: PdForm, limits_n: Option<(f64, f64)>) -> Self {
        Self {
            kp,
            kd,
            zoh_s,
            form,
            limits_n,
            previous_error_n: None,
            output_n: 0.0,
        }
    }

    /// Whether the output is clipped to the actuator limits.
    pub fn is_bounded(&self) -> bool {
        self.limits_n.is_some()
    }

    /// One PD step on the error e_k (N); returns F_ac,k.
    pub fn step(&mut self, error_n: f64) -> f64 {
        // The first step after a trigger has no previous error: no derivative kick.
        let derivative = self
            .previous_error_n
            .map_or(0.0, |e| (error_n - e) / self.zoh_s);
        let base = match self.form {
            PdForm::Incremental => self.output_n,
            PdForm::Positional => 0.0,
        };
        let mut output = base + self.kp * error_n + self.kd * derivative;
        if let Some((lo, hi)) = self.limits_n {
            output = crate::bounded(output, lo, hi);
        }
        self.previous_error_n = Some(error_n);
        self.output_n = output;
        output
    }

    /// Forgets the error history and continues from `output_n` (the force now applied).
    pub fn reset(&mut self, output_n: f64) {
        self.previous_error_n = None;
        self.output_n = output_n;
    }
}
