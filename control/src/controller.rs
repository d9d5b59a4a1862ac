//! One interface for every controller of the comparison, and the fallback
//! chain that makes its answer always usable.

use crate::excitation::{ExcitationPredictor, MeasuredActivation};
use crate::mass::MassEstimator;
use crate::nmpc::Nmpc;
use crate::predictor::{ExpectedExcitation, TendonForcePredictor};
use crate::{
    ActivationSource, Command, ControllerConfig, Counters, ExcitationSource, MassSource,
    Measurement, Mode, NmpcProblem, PredictivePd, UpdatePhase, choose_horizon,
    desired_force_profile,
};
use model::person::{Hop, MAX_COMING_HOPS};
use model::{HalfSine, Model, Params};

mod handover;

/// The controllers of the paper's comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// No assistance: F_ac = 0.
    None,
    /// The predictive NMPC.
    Nmpc,
    /// Predictive PD clipped to the actuator limits.
    Pd,
    /// Predictive PD without actuator limits (offline baseline only).
    PdUnconstrained,
}

impl ControllerKind {
    pub const ALL: [ControllerKind; 4] = [
        ControllerKind::None,
        ControllerKind::Nmpc,
        ControllerKind::Pd,
        ControllerKind::PdUnconstrained,
    ];

    pub fn as_str(&self) -> &'static str {
        match self {
            ControllerKind::None => "none",
            ControllerKind::Nmpc => "nmpc",
            ControllerKind::Pd => "pd",
            ControllerKind::PdUnconstrained => "pd-unconstrained",
        }
    }

    /// Whether the controller's output is bounded to the actuator limits.
    pub fn is_bounded(&self) -> bool {
        !matches!(self, ControllerKind::PdUnconstrained)
    }
}

impl std::str::FromStr for ControllerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ControllerKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| format!("unknown controller `{s}` (none, nmpc, pd, pd-unconstrained)"))
    }
}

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
    pub(crate) fn broken(b: model::rules::Broken) -> Self {
        ConfigError::Invalid {
            key: b.key(),
            value: b.rule.value,
            rule: b.rule.rule,
        }
    }
}

/// A tendon-force controller: `update` once per ZOH period.
#[derive(Debug)]
pub struct Controller {
    kind: ControllerKind,
    config: ControllerConfig,
    excitation: ExpectedExcitation,
    predictor: TendonForcePredictor,
    /// Predictor steps per collocation interval.
    steps_per_node: usize,
    pd: PredictivePd,
    nmpc: Option<Box<Nmpc>>,
    desired_n: Vec<f64>,
    predicted_at_nodes_n: Vec<f64>,
    last_force_n: f64,
    /// (time, activation) of the controller's own activation, when it keeps one.
    believed_activation: Option<(f64, f64)>,
    /// The `predicted` source: the excitation predictor and the activation
    /// integrated from the measured excitation.
    excitation_predictor: ExcitationPredictor,
    measured_activation: MeasuredActivation,
    /// The `oracle` source: the hops the shell told.
    oracle_hops: [Hop; MAX_COMING_HOPS],
    oracle_count: usize,
    /// The excitation expected at every predictor step of the last update.
    expected_u: Vec<f64>,
    expected_t0_s: f64,
    mass: MassEstimator,
    last_observed_t_s: Option<f64>,
    counters: Counters,
}

fn check(key: &'static str, value: f64, ok: bool, rule: &'static str) -> Result<(), ConfigError> {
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

impl Controller {
    /// A controller that believes the person is `params` and expects `excitation`.
    pub fn new(
        kind: ControllerKind,
        config: &ControllerConfig,
        params: &Params,
        excitation: HalfSine,
    ) -> Result<Self, ConfigError> {
        params.validate()?;
        config.validate()?;
        let limits = &config.limits;
        let model = Model::new(params);
        let predictor_dt_s = if config.predictor_dt_s > 0.0 {
            config.predictor_dt_s
        } else {
            model.dt_s()
        };
        check(
            "predictor_dt_s",
            config.predictor_dt_s,
            config.predictor_dt_s >= 0.0 && predictor_dt_s <= 0.002,
            "must be 0 (the plant's step) or in (0, 0.002] s",
        )?;
        let steps_per_zoh = (limits.zoh_s / predictor_dt_s).round() as usize;
        check(
            "limits.zoh",
            limits.zoh_s,
            steps_per_zoh >= 1
                && (steps_per_zoh as f64 * predictor_dt_s - limits.zoh_s).abs() < 1e-9,
            "must be a whole number of predictor steps",
        )?;
        let m = config.nmpc.collocation_per_zoh;
        check(
            "nmpc.collocation_per_zoh",
            m as f64,
            m >= 1 && steps_per_zoh.is_multiple_of(2 * m),
            "must divide the predictor steps of one ZOH period into an even number per interval",
        )?;
        let bounds = Some((limits.actuator_min_n, limits.actuator_max_n));
        let pd = PredictivePd::new(
            limits.pd_kp,
            limits.pd_kd,
            limits.zoh_s,
            config.pd_form,
            if kind.is_bounded() { bounds } else { None },
        );
        let max_steps = choose_horizon(
            limits.horizon_max_s,
            limits.horizon_min_s,
            limits.horizon_max_s,
            limits.zoh_s,
        );
        let max_nodes = max_steps * m + 1;
        let nmpc = match kind {
            ControllerKind::Nmpc => Some(Box::new(Nmpc::new(
                &model,
                config,
                max_steps,
                predictor_dt_s,
            )?)),
            _ => None,
        };
        let predictor = TendonForcePredictor::new(model, limits.horizon_max_s, predictor_dt_s);
        let steps = predictor.steps();
        Ok(Self {
            kind,
            config: config.clone(),
            excitation: ExpectedExcitation {
                profile: excitation,
                excitation_belief_scale: 1.0 + config.excitation_belief,
            },
            mass: MassEstimator::new(predictor.model()),
            predictor,
            steps_per_node: steps_per_zoh / m,
            pd,
            nmpc,
            desired_n: vec![0.0; max_nodes],
            predicted_at_nodes_n: vec![0.0; max_nodes],
            last_force_n: 0.0,
            believed_activation: None,
            excitation_predictor: ExcitationPredictor::new(config.excitation_predictor, excitation),
            measured_activation: MeasuredActivation::default(),
            oracle_hops: [Hop::default(); MAX_COMING_HOPS],
            oracle_count: 0,
            expected_u: vec![0.0; steps + 1],
            expected_t0_s: 0.0,
            last_observed_t_s: None,
            counters: Counters::default(),
        })
    }

    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// The settings in force.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    #[cfg(test)]
    pub(crate) fn nmpc_mut(&mut self) -> Option<&mut Nmpc> {
        self.nmpc.as_deref_mut()
    }

    /// What the controller has done since it was built.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The controller's model of the person.
    pub fn model(&self) -> &Model {
        self.predictor.model()
    }

    /// The half sine the controller expects (configured, or the newest
    /// profile it was told).
    pub fn expected_excitation(&self) -> HalfSine {
        self.excitation.profile
    }

    /// The excitation the controller is told to expect from now on.
    pub fn set_expected_excitation(&mut self, profile: HalfSine) {
        self.excitation.profile = profile;
    }

    /// The coming hops, for the `oracle` source: the hop under way and the
    /// next ones (at most MAX_COMING_HOPS are kept). Call before `update`.
    pub fn set_oracle_hops(&mut self, hops: &[Hop]) {
        self.oracle_count = hops.len().min(MAX_COMING_HOPS);
        self.oracle_hops[..self.oracle_count].copy_from_slice(&hops[..self.oracle_count]);
    }

    /// The body mass the controller's model uses now (kg): the running
    /// estimate with `mass_source = estimated`, else the configured mass.
    pub fn mass_estimate_kg(&self) -> f64 {
        self.predictor.model().mass_kg()
    }

    /// The excitation the last update expected: (t0, dt, u at t0 + i dt)
    /// over horizon_max at the predictor's step.
    pub fn excitation_prediction(&self) -> (f64, f64, &[f64]) {
        (
            self.expected_t0_s,
            self.predictor.prediction().dt_s,
            &self.expected_u,
        )
    }

    /// Forgets plans, error histories, the person's pace and the mass
    /// estimate (a new plant, a restart).
    pub fn reset(&mut self) {
        self.pd.reset(0.0);
        if let Some(n) = self.nmpc.as_mut() {
            n.forget_plan();
        }
        self.last_force_n = 0.0;
        self.believed_activation = None;
        self.excitation_predictor.reset();
        self.measured_activation.reset();
        self.mass.reset();
        self.apply_mass(self.mass.estimate_kg());
        self.last_observed_t_s = None;
    }

    /// One sample of the 1 kHz stream, between updates: feeds the excitation
    /// predictor, the measured activation and the mass estimate. Cheap and
    /// allocation-free; `update` calls it for its own sample, and a sample
    /// seen twice counts once. Shells that can should call it for every
    /// sample (see the `excitation` module for why).
    pub fn observe(&mut self, observation: &Measurement) {
        if !plausible(observation)
            || self
                .last_observed_t_s
                .is_some_and(|t| observation.time_s <= t + 1e-9)
        {
            return;
        }
        self.last_observed_t_s = Some(observation.time_s);
        let o = observation;
        self.excitation_predictor.observe(o.time_s, o.excitation);
        self.measured_activation
            .observe(self.predictor.model(), o.time_s, o.excitation);
        self.mass.observe(
            o.time_s,
            o.mtu_velocity_mps,
            o.tendon_force_n,
            o.applied_actuator_force_n,
        );
    }

    /// Sets the mass of the predictor's and the NMPC's models.
    fn apply_mass(&mut self, mass_kg: f64) {
        self.predictor.set_mass_kg(mass_kg);
        if let Some(n) = self.nmpc.as_mut() {
            n.set_mass_kg(mass_kg);
        }
    }

    /// u the `oracle` or `configured` source expects at `t_s`.
    fn expected_at(&self, t_s: f64) -> f64 {
        match self.config.excitation_source {
            ExcitationSource::Oracle => {
                self.excitation.excitation_belief_scale
                    * self.oracle_hops[..self.oracle_count]
                        .iter()
                        .map(|h| h.excitation_at(t_s))
                        .sum::<f64>()
            }
            _ => self.excitation.at(t_s),
        }
    }

    /// Fills the expected excitation over the horizon and returns the activation to start from.
    fn expect_excitation(&mut self, observation: &Measurement) -> f64 {
        let dt = self.predictor.prediction().dt_s;
        let t0 = observation.time_s;
        self.expected_t0_s = t0;
        if self.config.excitation_source == ExcitationSource::Predicted {
            self.excitation_predictor
                .predict(t0, dt, &mut self.expected_u);
            let scale = self.excitation.excitation_belief_scale;
            self.expected_u.iter_mut().for_each(|u| *u *= scale);
            return self.measured_activation.at(self.predictor.model(), t0);
        }
        for i in 0..self.expected_u.len() {
            self.expected_u[i] = self.expected_at(t0 + i as f64 * dt);
        }
        match self.config.activation_source {
            ActivationSource::Observed => observation.activation,
            ActivationSource::Believed => self.believed_activation_at(observation),
        }
    }

    /// Advances the controller's own activation to the observation's time with
    /// the excitation it expects (RK4 at the predictor's step, as the plant does).
    fn believed_activation_at(&mut self, observation: &Measurement) -> f64 {
        let dt = self.predictor.prediction().dt_s;
        let (t_last, mut a) = match self.believed_activation {
            // A time going back or a gap of over a second is a new run: start from the sample.
            Some((t, a)) if observation.time_s >= t - 1e-9 && observation.time_s - t <= 1.0 => {
                (t, a)
            }
            _ => (observation.time_s, observation.activation.clamp(0.0, 1.0)),
        };
        let steps = ((observation.time_s - t_last) / dt).round() as usize;
        let model = self.predictor.model();
        for k in 0..steps {
            let u = self.expected_at(t_last + k as f64 * dt);
            let k1 = model.activation_rate(u, a);
            let k2 = model.activation_rate(u, a + 0.5 * dt * k1);
            let k3 = model.activation_rate(u, a + 0.5 * dt * k2);
            let k4 = model.activation_rate(u, a + dt * k3);
            a = a + dt / 6.0 * k1 + dt / 3.0 * k2 + dt / 3.0 * k3 + dt / 6.0 * k4;
        }
        self.believed_activation = Some((t_last + steps as f64 * dt, a));
        a
    }

    fn limit(&self, force_n: f64) -> f64 {
        let l = &self.config.limits;
        if !force_n.is_finite() {
            return l.actuator_min_n.max(0.0);
        }
        if self.kind.is_bounded() {
            crate::bounded(force_n, l.actuator_min_n, l.actuator_max_n)
        } else {
            force_n
        }
    }

    fn finish(&mut self, mut command: Command) -> Command {
        command.actuator_force_n = self.limit(command.actuator_force_n);
        match command.mode {
            Mode::Degraded => self.counters.degraded += 1,
            Mode::FallbackShiftedPlan => self.counters.fallback_shifted_plan += 1,
            Mode::FallbackPd => self.counters.fallback_pd += 1,
            Mode::FallbackZero => self.counters.fallback_zero += 1,
            Mode::Idle | Mode::Assisting => {}
        }
        if command.triggered {
            self.counters.triggered += 1;
        }
        self.last_force_n = command.actuator_force_n;
        command
    }

    /// A rejected or unusable observation: the shifted plan while one lasts, else zero.
    fn fallback_without_state(&mut self) -> Command {
        let planned = self.nmpc.as_mut().and_then(|n| n.next_planned_force_n());
        let command = match planned {
            Some(force_n) => Command {
                actuator_force_n: force_n,
                mode: Mode::FallbackShiftedPlan,
                ..Command::default()
            },
            None => Command {
                actuator_force_n: 0.0,
                mode: Mode::FallbackZero,
                ..Command::default()
            },
        };
        self.finish(command)
    }

    /// One control update: the command to hold over the next ZOH period.
    pub fn update(&mut self, observation: &Measurement) -> Command {
        self.update_probed(observation, &mut crate::phase::no_probe)
    }

    /// `update`, calling `probe` as each of its phases begins (a caller's
    /// clock times them; the controller reads none).
    pub fn update_probed(
        &mut self,
        observation: &Measurement,
        probe: &mut dyn FnMut(UpdatePhase),
    ) -> Command {
        self.counters.updates += 1;
        if self.kind == ControllerKind::None {
            return self.finish(Command::default());
        }
        if !plausible(observation) {
            self.counters.rejected_observations += 1;
            return self.fallback_without_state();
        }
        self.observe(observation);
        self.follow_mass_estimate();
        probe(UpdatePhase::Prediction);
        let observation = self.starting_observation(observation);
        let prediction = self
            .predictor
            .predict_tendon_force_from(&observation, &self.expected_u);
        if !prediction.is_finite() {
            return self.fallback_without_state();
        }
        let (peak_n, peak_after_s) = (prediction.peak_n(), prediction.peak_after_s());
        if peak_n <= self.config.limits.threshold_n {
            return self.idle(peak_n, peak_after_s);
        }
        let (base, next_error_n) = self.plan_targets(peak_n, peak_after_s);
        if matches!(
            self.kind,
            ControllerKind::Pd | ControllerKind::PdUnconstrained
        ) {
            let force_n = self.pd.step(next_error_n);
            return self.finish(Command {
                actuator_force_n: force_n,
                mode: Mode::Assisting,
                ..base
            });
        }
        self.assist_by_nmpc(&observation, base, next_error_n, probe)
    }

    /// With `mass_source = estimated`, moves the models to the running estimate.
    fn follow_mass_estimate(&mut self) {
        if self.config.mass_source == MassSource::Estimated {
            let mass_kg = self.mass.estimate_kg();
            if (mass_kg - self.mass_estimate_kg()).abs() > MASS_RESOLUTION_KG {
                self.apply_mass(mass_kg);
            }
        }
    }

    /// The observation the prediction starts from: a slack tendon's sensor
    /// noise below zero is a slack tendon, and the activation is the
    /// configured source's.
    fn starting_observation(&mut self, observation: &Measurement) -> Measurement {
        let slack = Measurement {
            tendon_force_n: observation.tendon_force_n.max(0.0),
            ..*observation
        };
        Measurement {
            activation: self.expect_excitation(&slack),
            ..slack
        }
    }

    /// No trigger: forget the plans and release the assistance.
    fn idle(&mut self, peak_n: f64, peak_after_s: f64) -> Command {
        self.pd.reset(0.0);
        if let Some(n) = self.nmpc.as_mut() {
            n.forget_plan();
        }
        let released = if self.config.release_rate_n_per_s > 0.0 {
            (self.last_force_n - self.config.release_rate_n_per_s * self.config.limits.zoh_s)
                .max(0.0)
        } else {
            0.0
        };
        self.finish(Command {
            actuator_force_n: released,
            mode: Mode::Idle,
            predicted_peak_n: peak_n,
            predicted_peak_after_s: peak_after_s,
            ..Command::default()
        })
    }

    /// Horizon (eq. 9) and desired profile at the collocation points
    /// (eq. 10) of a triggered update; the command's common part and the
    /// PD's error one ZOH period ahead.
    fn plan_targets(&mut self, peak_n: f64, peak_after_s: f64) -> (Command, f64) {
        let limits = &self.config.limits;
        let horizon_steps = choose_horizon(
            peak_after_s,
            limits.horizon_min_s,
            limits.horizon_max_s,
            limits.zoh_s,
        );
        let m = self.config.nmpc.collocation_per_zoh;
        let nodes = horizon_steps * m + 1;
        let predicted = &self.predictor.prediction().tendon_force_n;
        for j in 0..nodes {
            self.predicted_at_nodes_n[j] = predicted[j * self.steps_per_node];
        }
        desired_force_profile(
            &self.predicted_at_nodes_n[..nodes],
            limits.threshold_n,
            self.config.desired,
            &mut self.desired_n[..nodes],
        );
        let base = Command {
            triggered: true,
            horizon_steps: horizon_steps as u32,
            predicted_peak_n: peak_n,
            predicted_peak_after_s: peak_after_s,
            ..Command::default()
        };
        (base, self.predicted_at_nodes_n[m] - self.desired_n[m])
    }

    /// The NMPC's answer, or the fallback chain when it has none.
    fn assist_by_nmpc(
        &mut self,
        observation: &Measurement,
        base: Command,
        next_error_n: f64,
        probe: &mut dyn FnMut(UpdatePhase),
    ) -> Command {
        let steps = base.horizon_steps as usize;
        let nodes = steps * self.config.nmpc.collocation_per_zoh + 1;
        let Some(nmpc) = self.nmpc.as_mut() else {
            return self.finish(Command {
                mode: Mode::FallbackZero,
                ..base
            });
        };
        let x0 = crate::force_state(observation);
        let problem = NmpcProblem {
            x0: &x0,
            activation: &self.predictor.prediction().activation,
            desired_n: &self.desired_n[..nodes],
            applied_force_n: observation.applied_actuator_force_n,
            steps,
        };
        let solution = nmpc.solve_probed(&problem, probe);
        match solution {
            Ok(solution) => {
                self.counters.qp_fallbacks += u64::from(solution.qp_fallbacks);
                let mode = if solution.max_violation_n > self.config.nmpc.degraded_violation_n {
                    Mode::Degraded
                } else {
                    Mode::Assisting
                };
                self.pd.reset(solution.actuator_force_n);
                self.finish(Command {
                    actuator_force_n: solution.actuator_force_n,
                    mode,
                    qp_iterations: solution.qp_iterations,
                    interior_point_iterations: solution.interior_point_iterations,
                    ..base
                })
            }
            Err(_) => self.nmpc_failed(base, next_error_n),
        }
    }

    /// A failed NMPC solve: the shifted plan while it lasts, else the PD, else zero.
    fn nmpc_failed(&mut self, base: Command, next_error_n: f64) -> Command {
        self.counters.solver_failures += 1;
        let planned = self.nmpc.as_mut().and_then(|n| n.next_planned_force_n());
        if let Some(force_n) = planned {
            return self.finish(Command {
                actuator_force_n: force_n,
                mode: Mode::FallbackShiftedPlan,
                ..base
            });
        }
        let force_n = self.pd.step(next_error_n);
        let mode = if force_n.is_finite() {
            Mode::FallbackPd
        } else {
            Mode::FallbackZero
        };
        self.finish(Command {
            actuator_force_n: if force_n.is_finite() { force_n } else { 0.0 },
            mode,
            ..base
        })
    }
}

/// Changes of the mass estimate smaller than this leave the models as they are.
const MASS_RESOLUTION_KG: f64 = 0.01;

/// Finite, and inside what a person's triceps surae and the device can
/// physically be: the ranges the protocol checks samples against.
fn plausible(o: &Measurement) -> bool {
    let r = &measurement::PHYSICAL_RANGES;
    let (lo, hi) = r.applied_actuator_force_n;
    o.is_finite()
        && r.contains_state(
            o.tendon_force_n,
            o.mtu_length_m,
            o.mtu_velocity_mps,
            o.activation,
        )
        && r.contains_excitation(o.excitation)
        && (lo..=hi).contains(&o.applied_actuator_force_n)
}
