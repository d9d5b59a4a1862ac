//! `plant-sim run` options and their checks, turned into a [`LoopPlan`].

use super::deadline::WatchConfig;
use super::faults::{self, Fault, FaultKind, Stall};
use super::pacing::{self, Pacing};
use super::plant_loop::LoopPlan;
use crate::cli::person::PersonArgs;
use crate::cli::plant::{ActuatorReport, PlantArgs, PlantError};
use crate::emg::EmgReport;
use crate::simulate::{Condition, ConditionError};
use clap::Args;
use model::{Model, Params};
use protocol::{CommandLimits, IpcOptions, validate_instance};
use rt::monitor::MonitorConfig;
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// realtime: one sample per period of CLOCK_MONOTONIC (absolute deadlines); lockstep: every decision tick waits for its command, as fast as the CPU allows (the offline closed loop through shared memory).
    #[arg(long, value_enum, default_value_t = Pacing::Realtime)]
    pub pacing: Pacing,
    /// Excitation amplitude A in [0, 1]: u(t) = A·max(0, sin(2πt/T)).
    #[arg(
        long,
        value_name = "A",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub amplitude: f64,
    /// Hop period T [s].
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.4,
        allow_negative_numbers = true
    )]
    pub period: f64,
    /// Plant time to simulate [s] (rounded up to whole decision ticks); per-hop peaks are kept for the first 10000 hops.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 10.0,
        allow_negative_numbers = true
    )]
    pub duration_s: f64,
    /// Instance prefix of the service names (`{instance}/tendon/...`); tendond must use the same.
    #[arg(long, value_name = "NAME", default_value = protocol::DEFAULT_INSTANCE)]
    pub instance: String,
    /// Pin the plant thread to this CPU.
    #[arg(long, value_name = "N")]
    pub cpu: Option<usize>,
    /// CPUs that get a stall monitor, e.g. 0,1 (default: every CPU this process may use, so the controller's core is watched too).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub monitor_cpus: Vec<usize>,
    /// SCHED_FIFO priority of the stall monitors; it must be above the controller's so that its computing never looks like a stall. 0: one monitor, on the plant's CPU, without FIFO.
    #[arg(long, value_name = "0-99", default_value_t = 99)]
    pub monitor_priority: i32,
    /// Samples published per second; every ZOH period (10 ms) one of them is a decision tick.
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 1000.0,
        allow_negative_numbers = true
    )]
    pub sample_hz: f64,
    /// SCHED_FIFO priority of the plant thread (realtime pacing only). Off by default.
    #[arg(long, value_name = "1-98")]
    pub rt_priority: Option<i32>,
    /// A wake-up of the monitor (or a sample of the plant) this late is a stall [µs].
    #[arg(long, value_name = "US", default_value_t = 1000)]
    pub stall_threshold_us: u64,
    /// Consecutive deadline misses after which the controller is lost.
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub lost_after_misses: u32,
    /// Time for the actuator to ramp to zero once the controller is lost [ms].
    #[arg(long, value_name = "MS", default_value_t = 50)]
    pub ramp_ms: u64,
    /// How long to wait at start for a controller on the instance [s]; lockstep fails without one, realtime runs unassisted.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 5.0,
        allow_negative_numbers = true
    )]
    pub wait_controller_s: f64,
    /// Lockstep: give up waiting for a tick's command after this long (a miss) [ms].
    #[arg(long, value_name = "MS", default_value_t = 1000)]
    pub lockstep_timeout_ms: u64,
    /// Publish a NaN tendon force in the sample with this sequence number (repeatable).
    #[arg(long, value_name = "SEQ")]
    pub inject_nan_at: Vec<u64>,
    /// Publish an infinite tendon force in this sample (repeatable).
    #[arg(long, value_name = "SEQ")]
    pub inject_inf_at: Vec<u64>,
    /// Publish a physically impossible tendon force (1 MN) in this sample (repeatable).
    #[arg(long, value_name = "SEQ")]
    pub inject_out_of_range_at: Vec<u64>,
    /// Publish this sample with a sequence number 100 lower (repeatable).
    #[arg(long, value_name = "SEQ")]
    pub inject_sequence_jump_at: Vec<u64>,
    /// Publish this sample with a publish stamp 50 ms old (repeatable).
    #[arg(long, value_name = "SEQ")]
    pub inject_stale_at: Vec<u64>,
    /// Faults as a list: KIND@SEQ[,KIND@SEQ...], KIND one of nan, inf, out-of-range, sequence-jump, stale.
    #[arg(long, value_name = "LIST")]
    pub inject: Vec<String>,
    /// Freeze the plant thread at this plant time [s] (with --stall-ms).
    #[arg(
        long,
        value_name = "S",
        requires = "stall_ms",
        allow_negative_numbers = true
    )]
    pub stall_at_s: Option<f64>,
    /// How long the plant freezes [ms] (with --stall-at-s).
    #[arg(long, value_name = "MS", requires = "stall_at_s")]
    pub stall_ms: Option<u64>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON summary to this file.
    #[arg(long, value_name = "FILE")]
    pub summary: Option<PathBuf>,
    /// Write the trajectory as CSV (the columns of `plant-sim simulate --trace`).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
    /// Write every K-th integration step to the trace.
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub trace_every: usize,
    /// Write one .hgrm percentile file per latency stage into this folder.
    #[arg(long, value_name = "DIR")]
    pub hgrm_dir: Option<PathBuf>,
    #[command(flatten)]
    pub plant: PlantArgs,
    #[command(flatten)]
    pub person: PersonArgs,
    /// The controller's excitation source; only `oracle` makes the plant publish the person's true coming hops (tendon/profile), which a device cannot.
    #[arg(long, value_name = "SOURCE", default_value = "predicted")]
    pub excitation_source: control::ExcitationSource,
}

/// A `plant-sim run` option that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ArgError {
    #[error("--{option} = {value}: {rule}")]
    Invalid {
        option: &'static str,
        value: String,
        rule: &'static str,
    },
    #[error("--instance: {0}")]
    Instance(#[from] protocol::InstanceNameError),
    #[error("--inject: {0}")]
    Fault(#[from] faults::FaultParseError),
    #[error(transparent)]
    Plant(#[from] PlantError),
    #[error(transparent)]
    Condition(#[from] ConditionError),
    #[error(transparent)]
    Ipc(#[from] protocol::IpcConfigError),
}

/// Longest run whose trace is preallocated (4 steps per ms: about 1 GB/h).
const MAX_TRACE_S: f64 = 3600.0;

fn invalid(option: &'static str, value: impl ToString, rule: &'static str) -> ArgError {
    ArgError::Invalid {
        option,
        value: value.to_string(),
        rule,
    }
}

/// The checked options: the loop's plan and the parameters of the plant.
#[derive(Debug, Clone)]
pub struct Checked {
    pub plan: LoopPlan,
    pub model: Model,
    pub params: Params,
    /// One entry per stall monitor.
    pub monitors: Vec<MonitorConfig>,
    /// The device's actuator and EMG channel as the summary names them.
    pub actuator: ActuatorReport,
    pub emg: EmgReport,
}

/// The sample clock of a run: how the sample period divides the RK4 step
/// and the ZOH period, and how many samples the duration takes.
struct SampleClock {
    sample_period_s: f64,
    steps_per_sample: u64,
    samples_per_tick: u64,
    total_samples: u64,
}

impl RunArgs {
    /// Checks every option against the others; nothing is started yet.
    pub fn check(&self) -> Result<Checked, ArgError> {
        validate_instance(&self.instance)?;
        let plant = self.plant.load()?;
        let (actuator, emg) = (plant.actuator_report(), plant.emg.report());
        let model = plant.model;
        let zoh_s = plant.limits.zoh_s;
        let clock = self.sample_clock(model.dt_s(), zoh_s)?;
        let plant_time_s = clock.total_samples as f64 * clock.sample_period_s;
        let variation = self.person.variation();
        // Room for every hop that can begin (the shortest is half the nominal period).
        let hopping_s = (plant_time_s - variation.start_s).max(0.0);
        let shortest_s = variation.shortest_period_s(self.period).max(1e-3);
        let hops = ((hopping_s / shortest_s - 1e-9).ceil().max(1.0)) as usize;
        let condition =
            Condition::new(self.amplitude, self.period, hops.min(10_000)).with_variation(variation);
        condition.validate()?;
        self.check_loop_options()?;
        let stall = self.stall()?;
        let faults = self.faults()?;
        let ipc = IpcOptions::from_env();
        protocol::iceoryx2_config(&ipc)?;
        let realtime = self.pacing == Pacing::Realtime;
        let plan = LoopPlan {
            pacing: self.pacing,
            instance: self.instance.clone(),
            ipc,
            condition,
            sample_period_ns: (clock.sample_period_s * 1e9).round() as u64,
            samples_per_tick: clock.samples_per_tick,
            steps_per_sample: clock.steps_per_sample,
            total_samples: clock.total_samples,
            watch: WatchConfig {
                zoh_ns: (zoh_s * 1e9).round() as u64,
                lost_after_misses: self.lost_after_misses,
                ramp_ns: self.ramp_ms * 1_000_000,
            },
            late_threshold_ns: self.stall_threshold_us * 1_000,
            monitor_period_ns: 1_000_000,
            lockstep_timeout_ns: self.lockstep_timeout_ms * 1_000_000,
            wait_controller_ns: (self.wait_controller_s * 1e9) as u64,
            oracle_profile: self.excitation_source == control::ExcitationSource::Oracle,
            profile_every_ticks: 10,
            stall,
            faults,
            command_limits: self.command_limits(&plant.limits),
            actuator: plant.actuator,
            emg: plant.emg,
            slew_limit_n_per_s: plant.slew_limit_n_per_s,
            cpu: self.cpu,
            fifo_priority: if realtime { self.rt_priority } else { None },
            record_trace: self.trace.is_some(),
        };
        if !(0..=99).contains(&self.monitor_priority) {
            return Err(invalid(
                "monitor-priority",
                self.monitor_priority,
                "must be in 0..=99",
            ));
        }
        let monitors = self.monitors(&plan);
        Ok(Checked {
            plan,
            model,
            actuator,
            emg,
            params: plant.params,
            monitors,
        })
    }

    /// The sample period against the RK4 step and the ZOH period, and the duration.
    fn sample_clock(&self, dt_s: f64, zoh_s: f64) -> Result<SampleClock, ArgError> {
        if !(self.sample_hz.is_finite() && self.sample_hz > 0.0) {
            return Err(invalid("sample-hz", self.sample_hz, "must be a number > 0"));
        }
        let sample_period_s = 1.0 / self.sample_hz;
        let whole = |ratio: f64| {
            let r = ratio.round();
            (r >= 1.0 && (ratio - r).abs() < 1e-6 * ratio).then_some(r as u64)
        };
        let steps_per_sample = whole(sample_period_s / dt_s).ok_or_else(|| {
            invalid(
                "sample-hz",
                self.sample_hz,
                "the sample period must be a whole number of RK4 steps",
            )
        })?;
        let samples_per_tick = whole(zoh_s / sample_period_s).ok_or_else(|| {
            invalid(
                "sample-hz",
                self.sample_hz,
                "the ZOH period must be a whole number of sample periods",
            )
        })?;
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 1.0e9) {
            return Err(invalid(
                "duration-s",
                self.duration_s,
                "must be in (0, 1e9] s",
            ));
        }
        if self.trace.is_some() && self.duration_s > MAX_TRACE_S {
            return Err(invalid(
                "duration-s",
                self.duration_s,
                "a --trace is kept in memory: at most 3600 s with --trace",
            ));
        }
        let ticks = (self.duration_s / zoh_s - 1e-9).ceil().max(1.0) as u64;
        Ok(SampleClock {
            sample_period_s,
            steps_per_sample,
            samples_per_tick,
            total_samples: ticks * samples_per_tick,
        })
    }

    /// The loop's waits, counts and priority.
    fn check_loop_options(&self) -> Result<(), ArgError> {
        if !(self.wait_controller_s.is_finite() && (0.0..=600.0).contains(&self.wait_controller_s))
        {
            return Err(invalid(
                "wait-controller-s",
                self.wait_controller_s,
                "must be in [0, 600] s",
            ));
        }
        if self.lost_after_misses == 0 {
            return Err(invalid("lost-after-misses", 0, "must be >= 1"));
        }
        if self.lockstep_timeout_ms == 0 {
            return Err(invalid("lockstep-timeout-ms", 0, "must be >= 1"));
        }
        if self.trace_every == 0 {
            return Err(invalid("trace-every", 0, "must be >= 1"));
        }
        if let Some(p) = self.rt_priority
            && !(1..=98).contains(&p)
        {
            return Err(invalid("rt-priority", p, "must be in 1..=98"));
        }
        Ok(())
    }

    /// The plant stall to inject, if both its time and length are given.
    fn stall(&self) -> Result<Option<Stall>, ArgError> {
        let (Some(at_s), Some(duration_ms)) = (self.stall_at_s, self.stall_ms) else {
            return Ok(None);
        };
        if !(at_s.is_finite() && at_s >= 0.0) {
            return Err(invalid("stall-at-s", at_s, "must be a time >= 0"));
        }
        if duration_ms > 60_000 {
            return Err(invalid("stall-ms", duration_ms, "must be at most 60000"));
        }
        Ok(Some(Stall { at_s, duration_ms }))
    }

    /// The corrupted samples to publish, from the per-kind options and `--inject`.
    fn faults(&self) -> Result<Vec<Fault>, ArgError> {
        let mut fault_list = Vec::new();
        for (kind, seqs) in [
            (FaultKind::Nan, &self.inject_nan_at),
            (FaultKind::Inf, &self.inject_inf_at),
            (FaultKind::OutOfRange, &self.inject_out_of_range_at),
            (FaultKind::SequenceJump, &self.inject_sequence_jump_at),
            (FaultKind::Stale, &self.inject_stale_at),
        ] {
            for &sequence in seqs {
                if sequence == 0 {
                    return Err(invalid("inject-...-at", 0, "sequence numbers start at 1"));
                }
                fault_list.push(Fault { kind, sequence });
            }
        }
        for list in &self.inject {
            fault_list.extend(faults::parse_list(list)?);
        }
        Ok(fault_list)
    }

    /// What the plant accepts from the controller: the actuator's range and a
    /// command's age.
    fn command_limits(&self, limits: &control::ControlLimits) -> CommandLimits {
        let default = CommandLimits::default();
        CommandLimits {
            actuator_min_n: limits.actuator_min_n,
            actuator_max_n: limits.actuator_max_n,
            // Lockstep waits for its command; a host stall while it
            // waits does not make the answer stale.
            max_age_ns: if self.pacing == Pacing::Realtime {
                default.max_age_ns
            } else {
                default.max_age_ns.max(self.lockstep_timeout_ms * 1_000_000)
            },
            ..default
        }
    }

    /// One stall monitor per watched core (or one beside the plant).
    fn monitors(&self, plan: &LoopPlan) -> Vec<MonitorConfig> {
        let monitor = |cpu: Option<usize>, fifo_priority: Option<i32>| MonitorConfig {
            period_ns: plan.monitor_period_ns,
            stall_threshold_ns: plan.late_threshold_ns,
            cpu,
            fifo_priority,
            // The plant's own core can do without FIFO (only the plant runs there).
            fifo_required: fifo_priority.is_some() && (self.cpu.is_none() || cpu != self.cpu),
        };
        if self.monitor_priority == 0 {
            return vec![monitor(self.cpu, None)];
        }
        let mut cpus = if self.monitor_cpus.is_empty() {
            pacing::allowed_cpus()
        } else {
            self.monitor_cpus.clone()
        };
        cpus.extend(self.cpu);
        cpus.sort_unstable();
        cpus.dedup();
        if cpus.is_empty() {
            vec![monitor(None, Some(self.monitor_priority))]
        } else {
            cpus.into_iter()
                .map(|c| monitor(Some(c), Some(self.monitor_priority)))
                .collect()
        }
    }
}
