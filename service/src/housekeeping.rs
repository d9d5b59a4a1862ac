//! The non-real-time side of the daemon while the loop runs: the status
//! message once a period, logs of what changed, the histogram hand-offs,
//! export on SIGUSR1, and systemd's readiness and watchdog notifications.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::{Duration, Instant};

use control::ControllerKind;
use iceoryx2::prelude::{Node, ipc};
use protocol::{IpcOptions, LatestPublisher, PlantLink, ServiceNames, ServiceStatus};
use tracing::{info, warn};

use crate::control_loop::LoopOutcome;
use crate::histograms::{Stage, StageHistograms, export_hgrm_files, summary_table};
use crate::live_params;
use crate::record;
use crate::status::{self, SharedCounters, StatusLatencies, status_message};
use rt::signals;

pub mod sd_notify;

/// The status publisher and the node that owns it.
pub type StatusPort = (LatestPublisher<ServiceStatus>, Node<ipc::Service>);

pub fn latencies(h: &StageHistograms) -> StatusLatencies {
    let u = h.get(Stage::Update);
    let w = h.get(Stage::Wakeup);
    let q = |h: &hdrhistogram::Histogram<u64>, q| {
        if h.is_empty() {
            0
        } else {
            h.value_at_quantile(q)
        }
    };
    StatusLatencies {
        p99_update_ns: q(u, 0.99),
        max_update_ns: if u.is_empty() { 0 } else { u.max() },
        p99_wakeup_ns: q(w, 0.99),
    }
}

/// The non-real-time side while the loop runs: status at 1 Hz, logs of what
/// changed, histogram hand-offs, export on SIGUSR1.
pub struct Housekeeper<'a> {
    pub names: &'a ServiceNames,
    pub ipc: &'a IpcOptions,
    pub status_period: Duration,
    pub hgrm_dir: Option<PathBuf>,
    pub started_mono: u64,
    pub counters: &'a SharedCounters,
    pub full: Receiver<Box<StageHistograms>>,
    pub empty: SyncSender<Box<StageHistograms>>,
}

impl Housekeeper<'_> {
    pub fn run(
        &self,
        cumulative: &mut StageHistograms,
        duration_s: Option<f64>,
        handle: &std::thread::JoinHandle<LoopOutcome>,
        live: live_params::ServerSetup,
    ) -> (Option<StatusPort>, ControllerKind) {
        let mut live = live_params::Server::start(live, &self.names.instance, self.ipc);
        let publisher = self.open_status();
        let start = Instant::now();
        let mut next_status = start;
        let mut last = self.counters.snapshot();
        let loop_turns = || self.counters.loop_turns.load(Ordering::Relaxed);
        let systemd = sd_notify::Notifier::from_env();
        let mut watchdog = notify_ready(systemd.as_ref(), loop_turns());
        while !handle.is_finished() {
            if let (Some(n), Some(w)) = (&systemd, watchdog.as_mut())
                && w.due(Instant::now(), loop_turns())
            {
                let _ = n.notify("WATCHDOG=1");
            }
            live.poll();
            self.collect_hand_offs(cumulative);
            if signals::take_export_request() {
                self.export(cumulative);
            }
            if let Some(d) = duration_s
                && start.elapsed().as_secs_f64() >= d + 1.0
            {
                // The loop stops itself at d; this is the backstop.
                signals::request_stop();
            }
            if Instant::now() >= next_status {
                next_status += self.status_period;
                let now = self.counters.snapshot();
                log_changes(&last, &now);
                last = now;
                if let Some((p, _)) = &publisher {
                    let status =
                        status_message(&now, live.kind(), self.started_mono, latencies(cumulative));
                    let _ = p.publish(status);
                }
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        if let Some(n) = &systemd {
            let _ = n.notify("STOPPING=1");
        }
        // Hand-offs sent just before the thread ended.
        while let Ok(set) = self.full.try_recv() {
            cumulative.add(&set);
        }
        if signals::stop_requested()
            && let Some(sig) = signals::stop_signal()
        {
            info!("signal {sig}: stopped after the current cycle, zero assistance published");
        }
        (publisher, live.kind())
    }

    /// The status publisher; without it (logged) the daemon runs on unwatched.
    fn open_status(&self) -> Option<StatusPort> {
        protocol::create_node("tendond-status", self.ipc)
            .and_then(|node| {
                let p =
                    protocol::open_latest_publisher::<ServiceStatus>(&node, &self.names.status)?;
                Ok((p, node))
            })
            .inspect_err(|e| warn!("no status service: {e}"))
            .ok()
    }

    /// Adds the control thread's filled histogram sets and hands them back empty.
    fn collect_hand_offs(&self, cumulative: &mut StageHistograms) {
        while let Ok(mut set) = self.full.try_recv() {
            cumulative.add(&set);
            set.reset();
            let _ = self.empty.send(set);
        }
    }

    fn export(&self, h: &StageHistograms) {
        info!("latency so far:\n{}", summary_table(h));
        if let Some(dir) = &self.hgrm_dir {
            match export_hgrm_files(h, dir, "tendond-") {
                Ok(paths) => info!("wrote {} .hgrm files to {}", paths.len(), dir.display()),
                Err(e) => warn!("cannot write .hgrm files to {}: {e}", dir.display()),
            }
        }
    }
}

/// Tells systemd the daemon is ready (the control thread has its ports and
/// runs, as systemd means it), and returns its watchdog if it asked for one.
fn notify_ready(
    systemd: Option<&sd_notify::Notifier>,
    loop_turns: u64,
) -> Option<sd_notify::Watchdog> {
    let n = systemd?;
    if let Err(e) = n.notify("READY=1\nSTATUS=controlling") {
        warn!("cannot notify systemd: {e}");
    }
    sd_notify::watchdog_period().map(|p| sd_notify::Watchdog::new(p, loop_turns))
}

/// Warns, with the growth as the field `$field`, when a counter grew
/// between two snapshots.
macro_rules! warn_grown {
    ($a:ident, $b:ident, $counter:ident as $field:ident, $message:literal) => {{
        let grown = $b.$counter.saturating_sub($a.$counter);
        if grown > 0 {
            warn!($field = grown, $message);
        }
    }};
}

/// Logs what changed since the last status period (never from the control thread).
fn log_changes(a: &status::CounterSnapshot, b: &status::CounterSnapshot) {
    let lost = b.plant_lost_events.saturating_sub(a.plant_lost_events);
    if lost > 0 {
        warn!(
            times = lost,
            "plant lost: no sample within the sensor deadline; published nothing until samples returned"
        );
    }
    if (a.plant_state != b.plant_state || lost > 0)
        && PlantLink::from_u8(b.plant_state) == Some(PlantLink::Connected)
    {
        info!("plant connected");
    }
    if b.plant_sessions > a.plant_sessions {
        info!(sessions = b.plant_sessions, "new plant session");
    }
    let d = |x: u64, y: u64| y.saturating_sub(x);
    if d(a.rejected_samples, b.rejected_samples) > 0 {
        warn!(
            rejected = d(a.rejected_samples, b.rejected_samples),
            last_reason = record::reject_name(b.last_reject),
            "samples rejected (never fed to the solver)"
        );
    }
    warn_grown!(
        a,
        b,
        deadline_misses as misses,
        "commands later than one ZOH period after their tick (host stalls included; plant-sim attributes them)"
    );
    warn_grown!(
        a,
        b,
        solver_failures as failures,
        "solver failures (fallback used)"
    );
    warn_grown!(a, b, publish_errors as errors, "command publish errors");
    if d(a.profiles_applied, b.profiles_applied) > 0 {
        info!("new excitation profile applied");
    }
    if d(a.profiles_rejected, b.profiles_rejected) > 0 {
        warn!("excitation profile rejected");
    }
    warn_grown!(
        a,
        b,
        unnotified_samples as samples,
        "samples found without their wake-up (read by the recheck instead)"
    );
    warn_grown!(
        a,
        b,
        receive_errors as errors,
        "the sensor subscriber could not be read"
    );
    if d(a.anti_spin_sleeps, b.anti_spin_sleeps) > 0 || d(a.wait_errors, b.wait_errors) > 0 {
        warn!(
            brakes = d(a.anti_spin_sleeps, b.anti_spin_sleeps),
            wait_errors = d(a.wait_errors, b.wait_errors),
            "the WaitSet woke with nothing to do"
        );
    }
}
