//! One interface for every controller of the comparison, and the fallback
//! chain that makes its answer always usable.

use crate::config::check;
use crate::excitation::ExcitationBelief;
use crate::mass::MassEstimator;
use crate::predictor::TendonForcePredictor;
use crate::{
    Command, ConfigError, ControllerConfig, Counters, MassSource, Measurement, Mode, NmpcProblem,
    UpdatePhase, choose_horizon,
};
use model::person::Hop;
use model::{HalfSine, Model, Params};

mod forecast;
mod handover;
mod law;
mod targets;

pub use forecast::Forecast;
use forecast::ForecastBuffer;
use law::Law;
use targets::Targets;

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

/// A tendon-force controller (the paper's section II.B): `update` once per
/// ZOH period.
#[derive(Debug)]
pub struct Controller {
    /// The settings in force.
    config: ControllerConfig,
    /// The model of the person, run forward unaided.
    predictor: TendonForcePredictor,
    /// What the person's excitation will be.
    belief: ExcitationBelief,
    law: Law,
    /// Horizon and desired force of a triggered update.
    targets: Targets,
    /// The excitation the last update expected.
    forecast: ForecastBuffer,
    mass: MassEstimator,
    /// The force commanded last, which a release ramps down from.
    last_force_n: f64,
    /// The newest sample observed: one seen twice counts once.
    last_observed_t_s: Option<f64>,
    counters: Counters,
}

/// The predictor's step and the predictor steps of one ZOH period, or the
/// setting that does not fit.
fn predictor_steps(config: &ControllerConfig, model: &Model) -> Result<(f64, usize), ConfigError> {
    let limits = &config.limits;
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
        steps_per_zoh >= 1 && (steps_per_zoh as f64 * predictor_dt_s - limits.zoh_s).abs() < 1e-9,
        "must be a whole number of predictor steps",
    )?;
    let m = config.nmpc.collocation_per_zoh;
    check(
        "nmpc.collocation_per_zoh",
        m as f64,
        m >= 1 && steps_per_zoh.is_multiple_of(2 * m),
        "must divide the predictor steps of one ZOH period into an even number per interval",
    )?;
    Ok((predictor_dt_s, steps_per_zoh))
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
        let (predictor_dt_s, steps_per_zoh) = predictor_steps(config, &model)?;
        let m = config.nmpc.collocation_per_zoh;
        let max_steps = choose_horizon(
            limits.horizon_max_s,
            limits.horizon_min_s,
            limits.horizon_max_s,
            limits.zoh_s,
        );
        let law = Law::new(
            kind,
            &config.for_planning(),
            &model,
            max_steps,
            predictor_dt_s,
        )?;
        let predictor = TendonForcePredictor::new(model, limits.horizon_max_s, predictor_dt_s);
        Ok(Self {
            config: config.clone(),
            belief: ExcitationBelief::new(config, excitation),
            mass: MassEstimator::new(predictor.model()),
            forecast: ForecastBuffer::new(predictor.steps()),
            predictor,
            law,
            targets: Targets::new(steps_per_zoh / m, max_steps * m + 1),
            last_force_n: 0.0,
            last_observed_t_s: None,
            counters: Counters::default(),
        })
    }

    pub fn kind(&self) -> ControllerKind {
        self.law.kind()
    }

    /// The settings in force.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    #[cfg(test)]
    pub(crate) fn nmpc_mut(&mut self) -> Option<&mut crate::Nmpc> {
        self.law.nmpc_mut()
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
        self.belief.profile()
    }

    /// The excitation the controller is told to expect from now on.
    pub fn set_expected_excitation(&mut self, profile: HalfSine) {
        self.belief.set_profile(profile);
    }

    /// The coming hops, for the `oracle` source: the hop under way and the
    /// next ones (at most MAX_COMING_HOPS are kept). Call before `update`,
    /// whenever the shell learns new ones.
    pub fn set_oracle_hops(&mut self, hops: &[Hop]) {
        self.belief.set_oracle_hops(hops);
    }

    /// The body mass the controller's model uses now (kg): the running
    /// estimate with `mass_source = estimated`, else the configured mass.
    pub fn mass_estimate_kg(&self) -> f64 {
        self.predictor.model().mass_kg()
    }

    /// The excitation the last update expected, over horizon_max at the
    /// predictor's step.
    pub fn excitation_prediction(&self) -> Forecast<'_> {
        self.forecast.view(self.predictor.prediction().dt_s)
    }

    /// Forgets plans, error histories, the person's pace and the mass
    /// estimate (a new plant, a restart).
    pub fn reset(&mut self) {
        self.law.forget_plans(0.0);
        self.last_force_n = 0.0;
        self.belief.reset();
        self.mass.reset();
        self.apply_mass(self.mass.estimate_kg());
        self.last_observed_t_s = None;
    }

    /// One sample of the 1 kHz stream, between updates: feeds the excitation
    /// belief and the mass estimate. Cheap and allocation-free; `update`
    /// calls it for its own sample, and a sample seen twice counts once.
    /// Shells that can should call it for every sample (see the
    /// `excitation` module for why).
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
        self.belief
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
        if let Some(n) = self.law.nmpc_mut() {
            n.set_mass_kg(mass_kg);
        }
    }

    fn limit(&self, force_n: f64) -> f64 {
        let l = &self.config.limits;
        if !force_n.is_finite() {
            return l.actuator_min_n.max(0.0);
        }
        if self.law.is_bounded() {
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
        let command = match self.law.next_planned_force_n() {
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
        if matches!(self.law, Law::None) {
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
            .predict_tendon_force_from(&observation, &self.forecast.excitation);
        if !prediction.is_finite() {
            return self.fallback_without_state();
        }
        self.expect_the_worst_onset(&observation);
        let prediction = self.predictor.prediction();
        let (peak_n, peak_after_s) = (prediction.peak_n(), prediction.peak_after_s());
        if peak_n <= self.config.planning_threshold_n() - self.law.trigger_margin_n() {
            return self.idle(peak_n, peak_after_s);
        }
        let (base, next_error_n) = self.targets.plan(
            &self.config,
            self.predictor.prediction(),
            peak_n,
            peak_after_s,
        );
        if let Law::Pd(pd) = &mut self.law {
            let force_n = pd.step(next_error_n);
            return self.finish(Command {
                actuator_force_n: force_n,
                mode: Mode::Assisting,
                ..base
            });
        }
        self.assist_by_nmpc(&observation, base, next_error_n, probe)
    }

    /// The next hop's onset is the least certain part of a predicted
    /// excitation, and the peak predicted moves with it both ways: an
    /// onset expected too early can hide a peak that a later one brings
    /// (docs/excitation-prediction.md). So the forecast becomes the one of
    /// the expected onset and [`LATE_ONSET_FRACTIONS`] of a period later
    /// that predicts the highest unassisted peak, and the predictor's last
    /// prediction is that forecast's.
    fn expect_the_worst_onset(&mut self, observation: &Measurement) {
        let dt_s = self.predictor.prediction().dt_s;
        let mut worst_n = self.predictor.prediction().peak_n();
        for late_fraction in LATE_ONSET_FRACTIONS {
            if !self.belief.expected_late_onset(
                observation.time_s,
                dt_s,
                late_fraction,
                &mut self.forecast.alternative,
            ) {
                break;
            }
            let p = self
                .predictor
                .predict_alternative_from(observation, &self.forecast.alternative);
            let peak_n = p.peak_n();
            if p.is_finite() && peak_n > worst_n {
                worst_n = peak_n;
                self.predictor.keep_alternative();
                std::mem::swap(
                    &mut self.forecast.excitation,
                    &mut self.forecast.alternative,
                );
            }
        }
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
    /// configured source's. Fills the forecast on the way.
    fn starting_observation(&mut self, observation: &Measurement) -> Measurement {
        let slack = Measurement {
            tendon_force_n: observation.tendon_force_n.max(0.0),
            ..*observation
        };
        self.forecast.t0_s = slack.time_s;
        let activation = self.belief.expected(
            self.predictor.model(),
            &slack,
            self.config.activation_source,
            self.predictor.prediction().dt_s,
            &mut self.forecast.excitation,
        );
        Measurement {
            activation,
            ..slack
        }
    }

    /// No trigger: forget the plans and release the assistance.
    fn idle(&mut self, peak_n: f64, peak_after_s: f64) -> Command {
        self.law.forget_plans(0.0);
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
        let Law::Nmpc { nmpc, fallback } = &mut self.law else {
            return self.finish(Command {
                mode: Mode::FallbackZero,
                ..base
            });
        };
        let x0 = crate::force_state(observation);
        let problem = NmpcProblem {
            x0: &x0,
            activation: &self.predictor.prediction().activation,
            desired_n: self.targets.desired_n(nodes),
            applied_force_n: observation.applied_actuator_force_n,
            last_command_n: self.last_force_n,
            steps,
        };
        match nmpc.solve_probed(&problem, probe) {
            Ok(solution) => {
                self.counters.qp_fallbacks += u64::from(solution.qp_fallbacks);
                let mode = if solution.max_violation_n > self.config.nmpc.degraded_violation_n {
                    Mode::Degraded
                } else {
                    Mode::Assisting
                };
                fallback.reset(solution.actuator_force_n);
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
        if let Some(force_n) = self.law.next_planned_force_n() {
            return self.finish(Command {
                actuator_force_n: force_n,
                mode: Mode::FallbackShiftedPlan,
                ..base
            });
        }
        let force_n = self
            .law
            .pd_mut()
            .map_or(f64::NAN, |pd| pd.step(next_error_n));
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

/// How much later than expected, in periods of the person's pace, the
/// next onset may come in the forecasts the trigger weighs (the expected
/// onset is the first). A period_cv of 0.05 puts one onset in six more
/// than 0.05 periods late and one in some 700 more than 0.15 late. Once
/// the expected onset has passed unseen the hypotheses slide with the
/// newest sample, and on a lagging actuator the plan needs the late one
/// early: 0.15 instead of 0.1 brings the worst hop of the raw-EMG grid
/// from 3054 to 3022 N on `slow` and from 3018 to 3004 N on `bowden`, at
/// the same mean force, and more hypotheses (0.1, 0.2, 0.25, 0.3) lower
/// no hop further (docs/excitation-prediction.md). Each costs one more
/// unassisted prediction, only while a next onset falls in the horizon.
const LATE_ONSET_FRACTIONS: [f64; 2] = [0.05, 0.15];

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
