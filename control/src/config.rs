//! Every number the controller uses, in one serde struct whose defaults are
//! CONTROL.md's choices and the reference parameter set's `[control]` table,
//! and the errors of a configuration the controller cannot run with.

use crate::ControlLimits;
use model::ActuatorParams;
use model::rules::{Broken, Rule, broken, count_within, relation, within};
use serde::{Deserialize, Serialize};

/// A configuration the controller cannot run with.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("invalid model parameters: {0}")]
    Params(#[from] model::ParamError),
    /// `key` as written under `[controller]` (e.g. `limits.actuator_max`).
    #[error("controller setting `{key}` = {value}: {rule}")]
    Invalid {
        key: String,
        value: f64,
        rule: &'static str,
    },
}

impl ConfigError {
    fn broken(b: Broken) -> Self {
        ConfigError::Invalid {
            key: b.key(),
            value: b.rule.value,
            rule: b.rule.rule,
        }
    }
}

/// `value` must be finite and meet `ok`, else the error naming `key`.
pub(crate) fn check(
    key: &'static str,
    value: f64,
    ok: bool,
    rule: &'static str,
) -> Result<(), ConfigError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ConfigError::Invalid {
            key: key.to_owned(),
            value,
            rule,
        })
    }
}

/// How the desired tendon force profile is built from the prediction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DesiredStrategy {
    /// The paper's eq. (10): the prediction scaled so that its peak meets the threshold.
    #[default]
    Scaled,
    /// F_des = min(F_fut, F_th), the paper's first strategy.
    Clipped,
}

/// Where the activation the predictor starts from comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ActivationSource {
    /// The sample's activation (e.g. from EMG through an online model).
    #[default]
    Observed,
    /// The controller's own activation, integrated from the excitation it
    /// expects since its first sample: the paper's sensitivity protocol
    /// (eq. 11), where the controller never sees the true activation.
    Believed,
}

/// Where the excitation the controller expects over its horizon comes from
/// (PERSON.md's table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ExcitationSource {
    /// Predicted from the measured samples alone (a real device).
    #[default]
    Predicted,
    /// The true coming hops, told through `Controller::set_oracle_hops`
    /// (the paper's protocol; an upper bound on what prediction can do).
    Oracle,
    /// The fixed half sine of the configuration, scaled by 1 + excitation_belief.
    Configured,
}

/// Where the body mass of the controller's model comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MassSource {
    /// Estimated from the samples (eq. 6b over each stance), starting from the configured mass.
    #[default]
    Estimated,
    /// The configured mass, never changed.
    Configured,
}

/// How the `predicted` excitation source predicts the coming hops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ExcitationPredictorKind {
    /// Onset-triggered cycle template.
    #[default]
    Template,
    /// Adaptive frequency oscillator with a learned Fourier series (Ronsse et al. 2011).
    Oscillator,
}

macro_rules! named_choices {
    ($ty:ident, $what:literal, $($(#[$meta:meta])* $variant:ident => $name:literal),+) => {
        impl $ty {
            pub const ALL: &'static [$ty] = &[$($(#[$meta])* $ty::$variant),+];

            pub fn as_str(&self) -> &'static str {
                match self {
                    $($(#[$meta])* $ty::$variant => $name),+
                }
            }
        }

        impl std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                $ty::ALL
                    .iter()
                    .copied()
                    .find(|k| k.as_str() == s)
                    .ok_or_else(|| {
                        let names: Vec<&str> = $ty::ALL.iter().map(|k| k.as_str()).collect();
                        format!(concat!("unknown ", $what, " `{}` ({})"), s, names.join(", "))
                    })
            }
        }
    };
}

named_choices!(ExcitationSource, "excitation source", Predicted => "predicted", Oracle => "oracle", Configured => "configured");
named_choices!(MassSource, "mass source", Estimated => "estimated", Configured => "configured");
named_choices!(ExcitationPredictorKind, "excitation predictor", Template => "template", Oscillator => "oscillator");

/// Which solver the NMPC's QPs go to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum QpSolver {
    /// The structure-exploiting interior point (Riccati recursion over the
    /// ZOH stages), with Clarabel as its fallback.
    #[default]
    Riccati,
    /// Clarabel on the whole sparse QP, its KKT systems factored by QDLDL.
    Clarabel,
    /// Clarabel with faer's sparse LDLᵀ for the KKT systems: a benchmark
    /// peer, present only when `control` is built with `faer-sparse`.
    #[cfg(feature = "faer-sparse")]
    ClarabelFaer,
}

named_choices!(
    QpSolver,
    "QP solver",
    Riccati => "riccati",
    Clarabel => "clarabel",
    #[cfg(feature = "faer-sparse")]
    ClarabelFaer => "clarabel-faer"
);

/// Weights of the NMPC cost, eq. (8), on forces normalised by F0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CostWeights {
    /// w1, on (F_ac / F0)².
    pub actuator: f64,
    /// w2, on (ΔF_ac / F0)².
    pub actuator_rate: f64,
    /// w3, on ((F_T − F_des) / F0)².
    pub tracking: f64,
}

impl Default for CostWeights {
    fn default() -> Self {
        Self {
            actuator: 1e-3,
            actuator_rate: 1e-4,
            tracking: 1.0,
        }
    }
}

/// Transcription and solver settings of the NMPC.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NmpcOptions {
    /// Hermite–Simpson collocation intervals per ZOH period; the tendon-force
    /// bound holds at every collocation point and midpoint.
    pub collocation_per_zoh: usize,
    /// Sequential-QP iterations per update (real-time iteration: 1 or 2).
    /// Default 2: the first linearises at a rollout of the shifted plan, the
    /// second at the first QP's collocation states (no second rollout); one
    /// QP leaves a median cost gap of about 1 % to the NLP's optimum, two
    /// meet 0.1 % (bench/peer/results.md). 1 is the cheaper real-time iteration.
    pub qp_iterations: usize,
    /// Exact-penalty weight on the slack of the tendon-force bound, per newton of violation.
    pub slack_penalty_per_n: f64,
    /// Interior-point iteration cap of one QP solve; hitting it counts as a solver failure.
    pub max_interior_point_iterations: u32,
    /// Interior-point gap and feasibility tolerance of the last QP of an
    /// update (the earlier one stops at 1e-3, or at this if looser: it only
    /// sets the next linearisation point, and the last starts warm from
    /// it). The gap test is absolute for the small costs of states near the
    /// bound (10⁻⁶), so 1e-5 left the bound's slack a few newtons wide
    /// there; 1e-7 closes it.
    pub qp_tolerance: f64,
    /// Largest violation of the bound (N) an answer may predict and still count as "assisting" rather than "degraded".
    pub degraded_violation_n: f64,
    /// The QP backend.
    pub qp_solver: QpSolver,
}

impl Default for NmpcOptions {
    fn default() -> Self {
        Self {
            collocation_per_zoh: 2,
            qp_iterations: 2,
            slack_penalty_per_n: 1.0,
            max_interior_point_iterations: 50,
            qp_tolerance: 1e-7,
            degraded_violation_n: 1.0,
            qp_solver: QpSolver::default(),
        }
    }
}

/// The controller's whole configuration. Its beliefs about the person (mass,
/// muscle) are a `model::Params` given beside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    /// Threshold, ZOH, horizon bounds, actuator limits, PD gains.
    pub limits: ControlLimits,
    pub weights: CostWeights,
    pub nmpc: NmpcOptions,
    pub desired: DesiredStrategy,
    /// Law of the predictive PD baselines (and of the NMPC's PD fallback).
    pub pd_form: crate::pd::PdForm,
    /// d of the paper's eq. (11): the controller expects (1 + d)·u.
    pub excitation_belief: f64,
    pub activation_source: ActivationSource,
    /// Fastest return to zero assistance when not triggered (N/s); 0 = immediate.
    pub release_rate_n_per_s: f64,
    /// RK4 step of the tendon-force predictor (and of the NMPC's rollout);
    /// 0 = the plant's own step. 1.25 ms is stable for the fibre's 1.5 ms
    /// time constant near zero activation, and with the excitation held as
    /// the plant holds it and the peak read between samples its predicted
    /// peak stays within 0.5 N of the plant's 0.25 ms over masses, amplitudes,
    /// periods and excitation beliefs (tests/predictor_step.rs), at a fifth
    /// of the plant step's cost. It must divide the ZOH period into a
    /// multiple of 2·collocation_per_zoh steps.
    pub predictor_dt_s: f64,
    pub excitation_source: ExcitationSource,
    pub mass_source: MassSource,
    /// The method of the `predicted` excitation source.
    pub excitation_predictor: ExcitationPredictorKind,
    /// How late the measured excitation is against the muscle [ms]: a
    /// sample at t reports the excitation of t − emg_delay_ms. The
    /// `predicted` source dates every sample back by it, and runs its
    /// activation forward over it on the excitation it predicts. 0 takes
    /// the envelope for the muscle's own excitation; a device that makes
    /// its envelope with the device library's default chain lags by
    /// [`ENVELOPE_CHAIN_LAG_MS`]. Too long a delay over-assists as surely
    /// as too short a one under-assists (docs/excitation-prediction.md).
    pub emg_delay_ms: f64,
    /// With the `predicted` source, the controller plans for a peak this
    /// far below the threshold [N], and triggers as much earlier: a forecast
    /// made from the measured EMG alone misjudges a hop's peak by some tens
    /// of newtons, most of it in the last tens of milliseconds before the
    /// peak, when no command can take it back (docs/excitation-prediction.md,
    /// "The prediction margin"). The other sources know the hops and plan
    /// for the threshold itself.
    pub prediction_margin_n: f64,
    /// What the NMPC believes of the actuator between its command and the
    /// force the plant feels (DEVICE.md): τ, d and R. The default is the
    /// ideal actuator, which applies every command at once; `calibrate`
    /// identifies a device's from a session.
    pub actuator: ActuatorParams,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            limits: ControlLimits::default(),
            weights: CostWeights::default(),
            nmpc: NmpcOptions::default(),
            desired: DesiredStrategy::default(),
            pd_form: crate::pd::PdForm::default(),
            excitation_belief: 0.0,
            activation_source: ActivationSource::default(),
            release_rate_n_per_s: 0.0,
            predictor_dt_s: 0.00125,
            excitation_source: ExcitationSource::default(),
            mass_source: MassSource::default(),
            excitation_predictor: ExcitationPredictorKind::default(),
            emg_delay_ms: 0.0,
            prediction_margin_n: DEFAULT_PREDICTION_MARGIN_N,
            actuator: ActuatorParams::IDEAL,
        }
    }
}

impl ControllerConfig {
    /// The defaults with the limits of a parameter file's `[control]` table.
    pub fn with_limits(limits: ControlLimits) -> Self {
        Self {
            limits,
            ..Self::default()
        }
    }

    /// The paper's protocol: the excitation of the configuration (or of the
    /// shell's profile) and the configured mass, nothing estimated.
    pub fn with_configured_sources(mut self) -> Self {
        self.excitation_source = ExcitationSource::Configured;
        self.mass_source = MassSource::Configured;
        self
    }
}

/// Most ZOH periods in a horizon: the NMPC builds one QP per horizon length.
/// 48 leaves room for three times the reference horizon (45 periods of 10 ms).
pub const MAX_HORIZON_STEPS: f64 = 48.0;
/// The lag of DEVICE.md's default envelope chain [ms]: the group delay at
/// low frequency of its order-2 Butterworth low-pass at 6 Hz,
/// √2 / (2π · 6 Hz) = 37.5 ms (the 20 Hz high-pass before the rectifier
/// does not delay the envelope). A hop's excitation lives below 5 Hz, where
/// the low-pass delays it by 38–44 ms.
pub const ENVELOPE_CHAIN_LAG_MS: f64 = 37.5;
/// The default `prediction_margin_n` [N]: on a varying person with raw EMG
/// (A 0.7–1.0, T 0.35–0.8 s, three seeds) it is the smallest of 0, 10 and
/// 20 N that keeps every hop from the third below 3000 N with the ideal
/// actuator, for about 2 % more mean assistance (docs/excitation-prediction.md).
pub const DEFAULT_PREDICTION_MARGIN_N: f64 = 20.0;
/// The largest `prediction_margin_n` accepted [N].
pub const MAX_PREDICTION_MARGIN_N: f64 = 500.0;
/// The longest EMG delay the controller compensates: longer than any
/// envelope chain a lab uses, and longer than the shortest horizon.
pub const MAX_EMG_DELAY_MS: f64 = 200.0;
/// Most predictor steps over the longest horizon, which one update integrates.
pub const MAX_PREDICTION_STEPS: f64 = 10_000.0;

impl ControllerConfig {
    /// The peak the controller plans for and triggers on: the threshold,
    /// less `prediction_margin_n` with the `predicted` source.
    pub fn planning_threshold_n(&self) -> f64 {
        match self.excitation_source {
            ExcitationSource::Predicted => self.limits.threshold_n - self.prediction_margin_n,
            _ => self.limits.threshold_n,
        }
    }

    /// The same settings with the threshold the controller plans for (what
    /// the laws see; the configured threshold stays the one reported).
    pub(crate) fn for_planning(&self) -> Self {
        let mut planning = self.clone();
        planning.limits.threshold_n = self.planning_threshold_n();
        planning
    }

    /// Every rule of the controller's settings, keys as written under
    /// `[controller]`; a new key is one line of this table.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.broken_rules()
            .first()
            .map_or(Ok(()), |&b| Err(ConfigError::broken(b)))
    }

    /// Every rule that does not hold, keys as written under `[controller]`.
    pub fn broken_rules(&self) -> Vec<Broken> {
        broken(&[
            ("limits.", &self.limits.rules()),
            ("", &self.solver_rules()),
            ("", &self.belief_rules()),
            ("actuator.", &self.actuator_rules()),
        ])
    }

    /// The rules of the actuator the NMPC believes in. Its stage holds the
    /// commands of two periods, so the delay must be shorter than one.
    fn actuator_rules(&self) -> [Rule; 3] {
        let a = &self.actuator;
        let zoh_ms = self.limits.zoh_s * 1e3;
        [
            within(
                "tau_ms",
                a.tau_ms,
                0.0,
                model::actuator::MAX_TAU_MS,
                "must be in [0, 1000] ms",
            ),
            relation(
                "delay_ms",
                a.delay_ms,
                a.delay_ms >= 0.0 && a.delay_ms < zoh_ms,
                "must be in [0, limits.zoh) ms: the NMPC holds two periods' commands per stage",
            ),
            relation(
                "rate_n_per_s",
                a.rate_n_per_s.unwrap_or(1.0),
                a.rate_n_per_s.is_none_or(|r| r > 0.0),
                "must be > 0 N/s (leave it out for no limit)",
            ),
        ]
    }

    /// The rules of the NMPC's horizon, cost and solver.
    fn solver_rules(&self) -> [Rule; 10] {
        let (l, w, n) = (&self.limits, &self.weights, &self.nmpc);
        [
            relation(
                "limits.horizon_max",
                l.horizon_max_s,
                l.horizon_max_s / l.zoh_s <= MAX_HORIZON_STEPS,
                "must be at most 48 zoh periods",
            ),
            within(
                "weights.actuator",
                w.actuator,
                0.0,
                1e6,
                "must be in [0, 1e6]",
            ),
            within(
                "weights.actuator_rate",
                w.actuator_rate,
                0.0,
                1e6,
                "must be in [0, 1e6]",
            ),
            relation(
                "weights.tracking",
                w.tracking,
                w.tracking > 0.0 && w.tracking <= 1e6,
                "must be in (0, 1e6]",
            ),
            count_within(
                "nmpc.collocation_per_zoh",
                n.collocation_per_zoh as u64,
                1,
                4,
                "must be in 1..=4",
            ),
            count_within(
                "nmpc.qp_iterations",
                n.qp_iterations as u64,
                1,
                2,
                "must be 1 or 2 (a real-time iteration)",
            ),
            relation(
                "nmpc.slack_penalty_per_n",
                n.slack_penalty_per_n,
                n.slack_penalty_per_n > 0.0 && n.slack_penalty_per_n <= 1e6,
                "must be in (0, 1e6] per N",
            ),
            count_within(
                "nmpc.max_interior_point_iterations",
                n.max_interior_point_iterations.into(),
                1,
                1000,
                "must be in 1..=1000",
            ),
            relation(
                "nmpc.qp_tolerance",
                n.qp_tolerance,
                n.qp_tolerance > 0.0 && n.qp_tolerance <= 1e-2,
                "must be in (0, 0.01]",
            ),
            within(
                "nmpc.degraded_violation_n",
                n.degraded_violation_n,
                0.0,
                50_000.0,
                "must be in [0, 50000] N",
            ),
        ]
    }

    /// The rules of the belief, the release and the predictor's step.
    fn belief_rules(&self) -> [Rule; 6] {
        let (l, dt) = (&self.limits, self.predictor_dt_s);
        [
            relation(
                "excitation_belief",
                self.excitation_belief,
                self.excitation_belief > -1.0 && self.excitation_belief < 1.0,
                "must be in (-1, 1)",
            ),
            within(
                "release_rate_n_per_s",
                self.release_rate_n_per_s,
                0.0,
                1e7,
                "must be in [0, 1e7] N/s",
            ),
            relation(
                "predictor_dt_s",
                dt,
                dt == 0.0 || (1e-5..=0.002).contains(&dt),
                "must be 0 (the plant's step) or in [1e-5, 0.002] s",
            ),
            relation(
                "predictor_dt_s",
                dt,
                dt == 0.0 || l.horizon_max_s / dt <= MAX_PREDICTION_STEPS,
                "must leave at most 10000 steps over limits.horizon_max",
            ),
            within(
                "emg_delay_ms",
                self.emg_delay_ms,
                0.0,
                MAX_EMG_DELAY_MS,
                "must be in [0, 200] ms",
            ),
            within(
                "prediction_margin_n",
                self.prediction_margin_n,
                0.0,
                MAX_PREDICTION_MARGIN_N,
                "must be in [0, 500] N",
            ),
        ]
    }
}
