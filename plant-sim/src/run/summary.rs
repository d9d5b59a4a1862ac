//! What `plant-sim run` reports at exit (`--json`, `--summary FILE`), and the
//! readable version of it. The demo and the integration tests read the JSON
//! back with [`RunSummary`], so every field is plain data.

use super::faults::{Fault, Stall};
use super::pacing::Pacing;
use rt::histograms::Percentiles;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// One loss of the controller and what followed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LostEpisode {
    /// The first tick of the streak of misses that declared the loss.
    pub first_missed_tick: u64,
    /// When that tick was due (CLOCK_MONOTONIC ns; plant clock in lockstep).
    pub first_missed_tick_mono_ns: u64,
    /// When the plant declared the controller lost (CLOCK_MONOTONIC ns).
    pub detected_mono_ns: u64,
    /// Detection after the first missed tick was due, plant time [ms].
    pub detected_after_first_missed_ms: f64,
    /// Force held when the ramp to zero began.
    pub force_at_loss_n: f64,
    /// When the ramp reached zero (CLOCK_MONOTONIC ns).
    pub zero_mono_ns: Option<u64>,
    /// Zero reached after the first missed tick was due, plant time [ms].
    pub zero_after_first_missed_ms: Option<f64>,
    /// When fresh commands came back (CLOCK_MONOTONIC ns).
    pub regained_mono_ns: Option<u64>,
    /// Plant time of the return after the first missed tick [ms].
    pub regained_after_first_missed_ms: Option<f64>,
}

/// One deadline miss and what it is put down to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissRecord {
    pub tick: u64,
    /// Plant time of the tick [s].
    pub t_s: f64,
    /// "service", "host_stall" or "plant".
    pub class: String,
    /// "no-answer", "answered-late" (service); "host-stall"; "fault-injected",
    /// "published-late", "received-late", "injected-stall" (plant).
    pub cause: String,
}

/// What one stall monitor saw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonitorSummary {
    pub cpu: Option<usize>,
    pub active: bool,
    pub stalls: u64,
    pub longest_stall_ms: f64,
    pub stalled_ms: f64,
    pub lateness_us: Percentiles,
}

impl MonitorSummary {
    pub fn of(r: &rt::monitor::MonitorReport) -> Self {
        Self {
            cpu: r.cpu,
            active: r.active,
            stalls: r.stalls,
            longest_stall_ms: r.longest_stall_ns as f64 / 1e6,
            stalled_ms: r.stalled_ns as f64 / 1e6,
            lateness_us: Percentiles::of(&r.lateness),
        }
    }
}

/// Everything a run measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub pacing: Pacing,
    pub instance: String,
    pub plant_session: u64,
    pub amplitude: f64,
    pub period_s: f64,
    pub duration_s: f64,
    pub sample_hz: f64,
    /// Plant time actually simulated.
    pub plant_time_s: f64,
    /// "duration", "SIGINT", "SIGTERM", "plant-not-finite".
    pub stop_reason: String,
    pub samples_published: u64,
    pub publish_failures: u64,
    pub decision_ticks: u64,
    pub ticks_on_time: u64,
    /// Ticks before any controller had ever answered (not misses).
    pub ticks_before_controller: u64,
    /// Ticks still open when a signal stopped the run.
    pub ticks_unresolved: u64,
    pub deadline_misses: u64,
    /// Misses with no stall of the host or of the plant to explain them.
    pub deadline_misses_service: u64,
    /// Misses whose window overlaps a stall the monitor saw.
    pub deadline_misses_host_stall: u64,
    /// Misses caused by the plant itself (an injected stall, a late own
    /// wake-up or receipt) with no host stall seen.
    pub deadline_misses_plant: u64,
    /// Missed ticks whose command arrived after the deadline.
    pub late_commands: u64,
    pub commands_received: u64,
    /// Commands refused by validation (and not applied), by reason.
    pub commands_rejected: u64,
    pub commands_rejected_by_reason: BTreeMap<String, u64>,
    /// Commands dropped unread: their publisher is not the controller
    /// (device `PublisherPolicy::controller`).
    #[serde(default)]
    pub commands_unauthorized: u64,
    /// Command publishers refused, by reason (`uid`, `executable`,
    /// `node-name`, `unidentified`).
    #[serde(default)]
    pub command_publishers_refused_by_reason: BTreeMap<String, u64>,
    /// Who the last refused command publisher was, and why.
    #[serde(default)]
    pub command_publisher_refused: Option<String>,
    /// Valid commands older than one already applied.
    pub commands_out_of_order: u64,
    /// Smallest and largest accepted command force.
    pub command_force_min_n: Option<f64>,
    pub command_force_max_n: Option<f64>,
    pub controller_seen: bool,
    pub controller_lost_events: u64,
    pub controller_episodes: Vec<LostEpisode>,
    /// The first 64 misses one by one, then up to 64 more that are not host stalls.
    pub misses: Vec<MissRecord>,
    /// Stalls seen, counted once for all monitors (the one that saw most).
    pub host_stalls: u64,
    pub longest_host_stall_ms: f64,
    pub host_stalled_ms: f64,
    /// Every monitor (one per watched CPU).
    pub monitors: Vec<MonitorSummary>,
    /// One peak per hop: the largest tendon force over [t_k, t_{k+1}).
    pub hop_peaks_n: Vec<f64>,
    /// t_k of every hop.
    #[serde(default)]
    pub hop_start_s: Vec<f64>,
    /// Mean actuator force while the person stood before `--start-s`.
    #[serde(default)]
    pub mean_actuator_force_before_start_n: Option<f64>,
    /// `--excitation-source`: whether the plant published the true hops.
    #[serde(default)]
    pub excitation_source: String,
    pub max_peak_n: f64,
    pub max_peak_after_first_hop_n: f64,
    /// Hops (0-based) with a deadline miss that a host stall explains: their
    /// peaks are not the controller's to answer for.
    pub hops_with_host_stall_misses: Vec<usize>,
    pub max_actuator_force_n: f64,
    pub mean_actuator_force_n: f64,
    /// The device's actuator (DEVICE.md); absent from older summaries.
    #[serde(default)]
    pub actuator: Option<crate::cli::plant::ActuatorReport>,
    /// The device's EMG channel (DEVICE.md); absent from older summaries.
    #[serde(default)]
    pub emg: Option<crate::emg::EmgReport>,
    /// Per stage, µs; plus "monitor_lateness" (the monitor's wake-up lateness).
    pub latency_us: BTreeMap<String, Percentiles>,
    pub faults: Vec<Fault>,
    pub faults_injected: u64,
    pub stall: Option<Stall>,
    pub trace: Option<String>,
    pub hgrm_dir: Option<String>,
    pub warnings: Vec<String>,
}

impl RunSummary {
    /// The summary as a short readable report.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "plant-sim run ({:?}, instance {}): A = {}, T = {} s, {:.2} s of plant time, stopped by {}",
            self.pacing,
            self.instance,
            self.amplitude,
            self.period_s,
            self.plant_time_s,
            self.stop_reason
        );
        let peaks: Vec<String> = self.hop_peaks_n.iter().map(|p| format!("{p:.0}")).collect();
        let _ = writeln!(s, "per-hop peak tendon force [N]: {}", peaks.join(" "));
        let _ = writeln!(
            s,
            "max peak {:.1} N (after the first hop {:.1} N); actuator max {:.1} N, mean {:.1} N",
            self.max_peak_n,
            self.max_peak_after_first_hop_n,
            self.max_actuator_force_n,
            self.mean_actuator_force_n
        );
        let _ = writeln!(
            s,
            "decision ticks {}: on time {}, deadline misses {} (service {}, host stall {}, plant {}), before a controller {}",
            self.decision_ticks,
            self.ticks_on_time,
            self.deadline_misses,
            self.deadline_misses_service,
            self.deadline_misses_host_stall,
            self.deadline_misses_plant,
            self.ticks_before_controller
        );
        let _ = writeln!(
            s,
            "host stalls seen by the monitor: {} (longest {:.1} ms); controller lost {} time(s); commands {} received, {} rejected",
            self.host_stalls,
            self.longest_host_stall_ms,
            self.controller_lost_events,
            self.commands_received,
            self.commands_rejected
        );
        s.push_str(&latency_table(&self.latency_us));
        for w in &self.warnings {
            let _ = writeln!(s, "warning: {w}");
        }
        s
    }
}

/// The latency table, one stage a row, in µs.
pub fn latency_table(latency_us: &BTreeMap<String, Percentiles>) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<22} {:>7} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "latency [µs]", "count", "p50", "p90", "p99", "p99.9", "p99.99", "max"
    );
    let order = super::latency::Stage::ALL
        .iter()
        .map(|s| s.key())
        .chain(["monitor_lateness"]);
    for key in order {
        if let Some(p) = latency_us.get(key) {
            let _ = writeln!(
                s,
                "{:<22} {:>7} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1}",
                key, p.count, p.p50, p.p90, p.p99, p.p999, p.p9999, p.max
            );
        }
    }
    s
}
