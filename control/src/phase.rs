//! The phases of one control update, for a caller that times them. The
//! controller owns no clock: a shell or a benchmark passes a probe that is
//! called as each phase begins and reads its own clock there.

/// A phase of [`crate::Controller::update_probed`], named as it begins.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdatePhase {
    /// The unassisted tendon-force prediction over horizon_max.
    Prediction,
    /// One SQP iteration's rollout under the guess and its linearisation.
    Linearisation,
    /// One SQP iteration's QP solve (either backend).
    QpSolve,
    /// The update has its answer; what follows is bookkeeping.
    Finished,
}

/// A probe that does nothing: `update` without timing.
pub fn no_probe(_: UpdatePhase) {}
