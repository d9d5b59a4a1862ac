//! The control law of a controller: none, the predictive PD, or the NMPC
//! with the PD as its fallback.

use crate::nmpc::Nmpc;
use crate::{ConfigError, ControllerConfig, ControllerKind, PredictivePd};
use model::Model;

/// The law that turns a triggered prediction into an actuator force.
#[derive(Debug)]
pub(super) enum Law {
    /// F_ac = 0.
    None,
    /// The predictive PD, bounded to the actuator limits or not.
    Pd(PredictivePd),
    /// The NMPC; the PD answers when it fails and no plan is left.
    Nmpc {
        nmpc: Box<Nmpc>,
        fallback: PredictivePd,
    },
}

impl Law {
    /// The law of `kind`, its NMPC over at most `max_steps` ZOH periods.
    pub(super) fn new(
        kind: ControllerKind,
        config: &ControllerConfig,
        model: &Model,
        max_steps: usize,
        predictor_dt_s: f64,
    ) -> Result<Self, ConfigError> {
        let l = &config.limits;
        let bounds = Some((l.actuator_min_n, l.actuator_max_n));
        let pd = PredictivePd::new(
            l.pd_kp,
            l.pd_kd,
            l.zoh_s,
            config.pd_form,
            if kind.is_bounded() { bounds } else { None },
        );
        Ok(match kind {
            ControllerKind::None => Law::None,
            ControllerKind::Pd | ControllerKind::PdUnconstrained => Law::Pd(pd),
            ControllerKind::Nmpc => Law::Nmpc {
                nmpc: Box::new(Nmpc::new(model, config, max_steps, predictor_dt_s)?),
                fallback: pd,
            },
        })
    }

    pub(super) fn kind(&self) -> ControllerKind {
        match self {
            Law::None => ControllerKind::None,
            Law::Pd(pd) if pd.is_bounded() => ControllerKind::Pd,
            Law::Pd(_) => ControllerKind::PdUnconstrained,
            Law::Nmpc { .. } => ControllerKind::Nmpc,
        }
    }

    /// How far below F_th the law triggers: the NMPC's bound is backed off
    /// by [`crate::nmpc::BOUND_BACKOFF_N`], and a hop the prediction puts
    /// between the two is one the plant may carry over F_th by the
    /// predictor's own error unless the NMPC holds it at its bound.
    pub(super) fn trigger_margin_n(&self) -> f64 {
        match self {
            Law::Nmpc { .. } => crate::nmpc::BOUND_BACKOFF_N,
            _ => 0.0,
        }
    }

    /// Whether its output is bounded to the actuator limits.
    pub(super) fn is_bounded(&self) -> bool {
        !matches!(self, Law::Pd(pd) if !pd.is_bounded())
    }

    pub(super) fn nmpc_mut(&mut self) -> Option<&mut Nmpc> {
        match self {
            Law::Nmpc { nmpc, .. } => Some(nmpc),
            _ => None,
        }
    }

    /// The PD, whether it is the law or the NMPC's fallback.
    pub(super) fn pd_mut(&mut self) -> Option<&mut PredictivePd> {
        match self {
            Law::None => None,
            Law::Pd(pd) | Law::Nmpc { fallback: pd, .. } => Some(pd),
        }
    }

    /// Forgets the plans and the PD's error history; the PD continues from
    /// `force_n`, the force applied now.
    pub(super) fn forget_plans(&mut self, force_n: f64) {
        if let Some(pd) = self.pd_mut() {
            pd.reset(force_n);
        }
        if let Some(n) = self.nmpc_mut() {
            n.forget_plan();
        }
    }

    /// The next force of the NMPC's last plan, while one lasts.
    pub(super) fn next_planned_force_n(&mut self) -> Option<f64> {
        self.nmpc_mut().and_then(|n| n.next_planned_force_n())
    }
}
