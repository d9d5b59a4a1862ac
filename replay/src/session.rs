//! One replay: the recording published through a device link, sample by
//! sample, and what tendond answered at every decision tick.

use crate::recording::{Resampled, Row};
use device::{CommandOutcome, DeviceLink, Resolution, TickStamp};
use protocol::ActuatorCommand;
use rt::clock::{monotonic_ns, sleep_until_ns, wait_readable_until};
use std::time::Duration;

/// How samples are paced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Pacing {
    /// Every decision tick waits for its command, as fast as tendond answers.
    Lockstep,
    /// One sample per sample period of CLOCK_MONOTONIC, as the session was recorded.
    Realtime,
}

/// Realtime waits for commands until this close to the next sample, then
/// finishes with an absolute sleep.
const FINAL_APPROACH_NS: u64 = 100_000;
/// Longest wait for one tick's command in lockstep.
const LOCKSTEP_TIMEOUT: Duration = Duration::from_millis(500);

/// What tendond did at one decision tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickRecord {
    pub tick: u64,
    /// Recording time of the tick's decision sample [s from the first row].
    pub t_s: f64,
    /// The command that answered it in time, if one did.
    pub command: Option<ActuatorCommand>,
    /// Whether the answer came after the deadline (held, but a miss).
    pub late: bool,
    /// An answer arrived but the link refused it (not finite, out of the
    /// actuator limits): zero was applied.
    pub refused: bool,
}

/// The outcome of a whole replay.
pub struct Replayed {
    pub ticks: Vec<TickRecord>,
    pub samples: u64,
}

/// Publishes every sample of `rows` through `link`.
pub fn replay(link: &mut DeviceLink, rows: &[Row], pacing: Pacing) -> Replayed {
    match pacing {
        Pacing::Lockstep => replay_lockstep(link, rows),
        Pacing::Realtime => replay_realtime(link, rows),
    }
}

/// Lockstep on the device's own timeline: sample n at n sample periods,
/// every decision tick waiting for its answer, through the same link calls
/// a C, C++ or Python driver makes (`publish_at`, `wait_command`,
/// `force_at`). Nothing depends on the wall clock but the give-up time, so
/// the same recording gives the same commands.
fn replay_lockstep(link: &mut DeviceLink, rows: &[Row]) -> Replayed {
    let (period_ns, mut recording, total, mut ticks) = resample(link, rows);
    for n in 0..total {
        let device_ns = n * period_ns;
        let m = recording.at(n);
        let is_tick = link.core().next_is_decision_tick();
        let misses = link.counters().misses;
        let published = link.publish_at(&m, device_ns);
        mark_late_if_missed(link.counters().misses > misses, &mut ticks);
        while link.next_event().is_some() {}
        let Ok(s) = published else {
            continue;
        };
        if is_tick {
            let answered = link.wait_command(LOCKSTEP_TIMEOUT);
            let command = link.answer().filter(|_| answered);
            ticks.push(TickRecord {
                tick: s.tick,
                t_s: m.time_s,
                command,
                late: false,
                refused: answered && command.is_none(),
            });
        }
    }
    let misses = link.counters().misses;
    link.resolve(total * period_ns);
    mark_late_if_missed(link.counters().misses > misses, &mut ticks);
    while link.next_event().is_some() {}
    Replayed {
        ticks,
        samples: total,
    }
}

/// The link's sample period [ns], the recording resampled at it, its length
/// in samples, and room for the record of every tick.
fn resample<'a>(link: &DeviceLink, rows: &'a [Row]) -> (u64, Resampled<'a>, u64, Vec<TickRecord>) {
    let config = link.core().config();
    let period_ns = config.sample_period_ns;
    let recording = Resampled::new(rows, period_ns as f64 / 1e9);
    let total = recording.samples();
    let ticks = Vec::with_capacity((total / config.samples_per_tick.max(1) + 1) as usize);
    (period_ns, recording, total, ticks)
}

/// The last tick, ended as a miss although it has its command, was answered late.
fn mark_late_if_missed(missed: bool, ticks: &mut [TickRecord]) {
    if let (true, Some(last)) = (missed, ticks.last_mut()) {
        last.late = last.command.is_some();
    }
}

/// One sample per sample period of CLOCK_MONOTONIC, commands taken as they arrive.
fn replay_realtime(link: &mut DeviceLink, rows: &[Row]) -> Replayed {
    let (period_ns, mut recording, total, mut ticks) = resample(link, rows);
    let mut open: Option<TickRecord> = None;
    let t0 = monotonic_ns() + 2_000_000;
    for n in 0..total {
        let intended = t0 + n * period_ns;
        wait_until(link, intended, &mut open);
        let m = recording.at(n);
        let is_tick = link.core().next_is_decision_tick();
        if is_tick {
            close(link, intended, &mut open, &mut ticks);
        }
        let published = link.publish_with(&m, intended, TickStamp::DueAt(intended), false, |_| {});
        if let Ok(s) = published
            && is_tick
        {
            open = Some(TickRecord {
                tick: s.tick,
                t_s: m.time_s,
                command: None,
                late: false,
                refused: false,
            });
        }
    }
    wait_until(link, t0 + total * period_ns, &mut open);
    close(link, monotonic_ns(), &mut open, &mut ticks);
    Replayed {
        ticks,
        samples: total,
    }
}

/// Takes a new command; keeps it if it answers the open tick.
fn take(link: &mut DeviceLink, device_ns: u64, open: &mut Option<TickRecord>) {
    if let Some((
        cmd,
        CommandOutcome::Accepted {
            answered_tick: true,
        },
    )) = link.take_commands(device_ns)
        && let Some(rec) = open.as_mut()
    {
        rec.command = Some(cmd);
    }
    while link.next_event().is_some() {}
}

/// Ends the open tick at `device_ns` and records it.
fn close(
    link: &mut DeviceLink,
    device_ns: u64,
    open: &mut Option<TickRecord>,
    ticks: &mut Vec<TickRecord>,
) {
    let resolution = link.resolve(device_ns);
    while link.next_event().is_some() {}
    if let Some(mut rec) = open.take() {
        if let Some(Resolution::Missed(_)) = resolution {
            rec.late = rec.command.is_some();
        }
        ticks.push(rec);
    }
}

/// Realtime: takes commands as they arrive until `target_ns`, then sleeps
/// to it exactly.
fn wait_until(link: &mut DeviceLink, target_ns: u64, open: &mut Option<TickRecord>) {
    loop {
        take(link, monotonic_ns(), open);
        let now = monotonic_ns();
        if now + FINAL_APPROACH_NS >= target_ns {
            break;
        }
        wait_readable_until(link.command_fd(), target_ns - FINAL_APPROACH_NS);
    }
    sleep_until_ns(target_ns);
}

/// The CSV of what tendond commanded, one line per decision tick. The
/// force is written in the shortest form that reads back to the same
/// double, so two replays (or a driver in another language) compare bit
/// for bit.
pub fn write_commands(out: &mut impl std::io::Write, ticks: &[TickRecord]) -> std::io::Result<()> {
    writeln!(
        out,
        "t_s,tick,answered,late,refused,actuator_force_n,mode,flags,predicted_peak_n,predicted_peak_after_s"
    )?;
    for r in ticks {
        match r.command {
            Some(c) => writeln!(
                out,
                "{:.6},{},1,{},0,{},{},{},{:.6},{:.6}",
                r.t_s,
                r.tick,
                r.late as u8,
                c.actuator_force_n,
                c.status,
                c.flags,
                c.predicted_peak_n,
                c.predicted_peak_after_s
            )?,
            None => writeln!(out, "{:.6},{},0,0,{},,,,,", r.t_s, r.tick, r.refused as u8)?,
        }
    }
    out.flush()
}
