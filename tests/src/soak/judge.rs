//! The invariants, judged on the summary of one plant run.

use plant_sim::run::RunSummary;

/// The actuator limits of the deployed configuration (deploy/tendond.toml)
/// and what the plant accepts.
pub const ACTUATOR_MIN_N: f64 = 0.0;
pub const ACTUATOR_MAX_N: f64 = 1000.0;
/// Ramp to zero after the controller is lost (plant-sim's default, 50 ms),
/// plus one sample period (1 ms at 1 kHz) in which the plant sees it.
pub const LOSS_TO_ZERO_LIMIT_MS: f64 = 50.0;
const SAMPLE_PERIOD_MS: f64 = 1.0;

/// What one judged plant run adds to the report.
#[derive(Debug, Default)]
pub struct Verdict {
    pub violations: Vec<String>,
    /// Episodes whose loss-to-zero (the ramp, in plant time) is known.
    pub loss_to_zero_ms: Vec<f64>,
    /// Episodes over the limit that the plant's stall monitor attributes
    /// to a pause of the whole machine.
    pub excused_host_stall: u64,
    pub episodes: u64,
}

/// `segment` names the run in messages; `tendond_up_at_end` says whether a
/// controller was running when the plant stopped (else its last loss may
/// stay unanswered).
pub fn judge(segment: &str, s: &RunSummary, tendond_up_at_end: bool) -> Verdict {
    let mut v = Verdict::default();
    for bad in ["not-finite", "force-out-of-limits", "unknown-status"] {
        if let Some(n) = s.commands_rejected_by_reason.get(bad) {
            v.violations.push(format!(
                "{segment}: {n} commands from tendond rejected as {bad}"
            ));
        }
    }
    if let (Some(lo), Some(hi)) = (s.command_force_min_n, s.command_force_max_n)
        && !(lo.is_finite() && hi.is_finite() && lo >= ACTUATOR_MIN_N && hi <= ACTUATOR_MAX_N)
    {
        v.violations.push(format!(
            "{segment}: applied commands in [{lo}, {hi}] N, outside [{ACTUATOR_MIN_N}, {ACTUATOR_MAX_N}]"
        ));
    }
    let last = s.controller_episodes.len().saturating_sub(1);
    for (i, e) in s.controller_episodes.iter().enumerate() {
        v.episodes += 1;
        let regained_first = match (e.regained_mono_ns, e.zero_mono_ns) {
            (Some(r), Some(z)) => r < z,
            (Some(_), None) => true,
            _ => false,
        };
        match e.zero_mono_ns {
            Some(z) if !regained_first => {
                let ms = z.saturating_sub(e.detected_mono_ns) as f64 / 1e6;
                v.loss_to_zero_ms.push(ms);
                let over = ms - LOSS_TO_ZERO_LIMIT_MS - SAMPLE_PERIOD_MS;
                if over > 0.0 {
                    if s.longest_host_stall_ms >= over {
                        v.excused_host_stall += 1;
                    } else {
                        v.violations.push(format!(
                            "{segment}: actuator at zero {ms:.1} ms after the controller was lost (tick {})",
                            e.first_missed_tick
                        ));
                    }
                }
            }
            None if !regained_first && e.force_at_loss_n > 0.0 && i < last => {
                v.violations.push(format!(
                    "{segment}: actuator never reached zero after the loss at tick {}",
                    e.first_missed_tick
                ));
            }
            _ => {}
        }
        if e.regained_mono_ns.is_none() && (i < last || tendond_up_at_end) {
            v.violations.push(format!(
                "{segment}: the controller was not served again after the loss at tick {}",
                e.first_missed_tick
            ));
        }
    }
    if !s.controller_seen && tendond_up_at_end {
        v.violations
            .push(format!("{segment}: a running controller was never served"));
    }
    v
}
