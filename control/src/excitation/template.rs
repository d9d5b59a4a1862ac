//! Onset-triggered cycle template: each hop is detected by its EMG onset,
//! the cycle's shape is learned over normalised phase between onsets, and
//! the coming excitation is that shape laid from the onset under way and
//! from the next expected onset.

use super::{CycleHistory, Onsets, Policy};

/// Bins of the learned template over one cycle's phase.
pub const BINS: usize = 64;
/// Weight of the newest cycle in the template (an exponential average).
const LEARNING_RATE: f64 = 0.3;

/// The onset-triggered template predictor.
#[derive(Debug, Clone)]
pub struct TemplatePredictor {
    onsets: Onsets,
    history: CycleHistory,
    /// Shape over phase [0, 1) from one onset to the next, peak 1.
    template: [f64; BINS],
    /// Sum and count of the current cycle's samples per bin of elapsed time
    /// (resampled to phase when the cycle's length is known).
    cycle_sum: Vec<f64>,
    cycle_count: Vec<u32>,
    /// Elapsed-time bin width of the current cycle's samples.
    cycle_bin_s: f64,
    policy: Policy,
}

/// Elapsed-time bins of a cycle: enough for the slowest cycle that still counts as one.
const CYCLE_BINS: usize = 512;

impl TemplatePredictor {
    pub fn new(policy: Policy) -> Self {
        Self {
            onsets: Onsets::default(),
            history: CycleHistory::new(policy.prior_amplitude, policy.prior_period_s),
            template: prior_template(),
            cycle_sum: vec![0.0; CYCLE_BINS],
            cycle_count: vec![0; CYCLE_BINS],
            cycle_bin_s: policy.max_period_s / CYCLE_BINS as f64,
            policy,
        }
    }

    pub fn reset(&mut self) {
        self.onsets = Onsets::default();
        self.history = CycleHistory::new(self.policy.prior_amplitude, self.policy.prior_period_s);
        self.template = prior_template();
        self.clear_cycle();
    }

    fn clear_cycle(&mut self) {
        self.cycle_sum.fill(0.0);
        self.cycle_count.fill(0);
    }

    /// One measured sample.
    pub fn observe(&mut self, t_s: f64, measured_excitation: f64) {
        let previous_onset = self.onsets.last_onset_s();
        if let Some(onset_s) = self.onsets.observe(t_s, measured_excitation, &self.policy) {
            if let Some(previous_s) = previous_onset {
                let period_s = onset_s - previous_s;
                if period_s <= self.policy.max_period_s {
                    let peak = self.learn_cycle(period_s);
                    self.history.push(peak, period_s);
                }
            }
            self.clear_cycle();
        }
        if let Some(onset_s) = self.onsets.last_onset_s() {
            let bin = ((t_s - onset_s) / self.cycle_bin_s).floor();
            if bin >= 0.0 && (bin as usize) < CYCLE_BINS {
                self.cycle_sum[bin as usize] += measured_excitation;
                self.cycle_count[bin as usize] += 1;
            }
        }
    }

    /// Folds the finished cycle into the template; returns its peak.
    fn learn_cycle(&mut self, period_s: f64) -> f64 {
        let mut shape = [0.0; BINS];
        let mut filled = [false; BINS];
        let mut counts = [0u32; BINS];
        for (i, (&sum, &count)) in self.cycle_sum.iter().zip(&self.cycle_count).enumerate() {
            let phase = (i as f64 + 0.5) * self.cycle_bin_s / period_s;
            if count == 0 || phase >= 1.0 {
                continue;
            }
            let b = ((phase * BINS as f64) as usize).min(BINS - 1);
            shape[b] += sum;
            counts[b] += count;
        }
        for b in 0..BINS {
            if counts[b] > 0 {
                shape[b] /= counts[b] as f64;
                filled[b] = true;
            }
        }
        let peak = shape.iter().copied().fold(0.0, f64::max);
        if peak > self.policy.onset_threshold {
            for b in 0..BINS {
                if filled[b] {
                    self.template[b] += LEARNING_RATE * (shape[b] / peak - self.template[b]);
                }
            }
            let top = self.template.iter().copied().fold(0.0, f64::max);
            if top > 0.0 {
                self.template.iter_mut().for_each(|v| *v /= top);
            }
        }
        peak
    }

    /// Template value at a phase of a cycle (0 outside [0, 1)).
    fn shape_at(&self, phase: f64) -> f64 {
        if !(0.0..1.0).contains(&phase) {
            return 0.0;
        }
        let x = phase * BINS as f64 - 0.5;
        let i = x.floor();
        let f = x - i;
        let at = |k: f64| {
            if k < 0.0 || k >= BINS as f64 {
                0.0
            } else {
                self.template[k as usize]
            }
        };
        (1.0 - f) * at(i) + f * at(i + 1.0)
    }

    /// The person's typical period so far (the prior before any).
    pub fn period_s(&self) -> f64 {
        self.history.period_s()
    }

    /// û(t0 + i dt) into `out`.
    pub fn predict(&self, t0_s: f64, dt_s: f64, out: &mut [f64]) {
        self.predict_with_late_onset(t0_s, dt_s, out, 0.0);
    }

    /// `predict`, with the next onset `late_s` later than the policy
    /// expects it; whether a next onset falls inside `out`'s span (else
    /// the lateness changes nothing).
    pub fn predict_with_late_onset(
        &self,
        t0_s: f64,
        dt_s: f64,
        out: &mut [f64],
        late_s: f64,
    ) -> bool {
        out.fill(0.0);
        let Some(onset_s) = self.onsets.last_onset_s() else {
            return false;
        };
        let period_s = self.history.period_s();
        let smoothed = self.onsets.smoothed();
        // What the samples show is of the newest one's time, which is t0's
        // unless they are dated back by an EMG delay.
        let seen_s = self.onsets.newest_s().map_or(t0_s, |t| t.min(t0_s));
        let phase_now = (seen_s - onset_s) / period_s;
        // The hop under way: its amplitude as high as its samples so far show.
        let shape_now = self.shape_at(phase_now);
        let seen = if shape_now > 0.5 {
            smoothed / shape_now
        } else {
            0.0
        };
        let current_amplitude = self
            .policy
            .amplitude_with_margin(self.history.amplitude().max(seen));
        let next_amplitude = self.policy.amplitude_with_margin(self.history.amplitude());
        let next = self
            .policy
            .next_onset_s(&self.history, onset_s, seen_s)
            .map(|s| s + late_s);
        let span_end_s = t0_s + out.len() as f64 * dt_s;
        for (i, u) in out.iter_mut().enumerate() {
            let t = t0_s + i as f64 * dt_s;
            let mut value = current_amplitude * self.shape_at((t - onset_s) / period_s);
            if let Some(next_s) = next {
                let cycles = ((t - next_s) / period_s).floor();
                if cycles >= 0.0 {
                    let phase = (t - next_s) / period_s - cycles;
                    value = value.max(next_amplitude * self.shape_at(phase));
                }
            }
            *u = value.min(1.0);
        }
        next.is_some_and(|s| s < span_end_s)
    }
}

/// The half sine of the hopping excitation over one cycle, as the template
/// before any cycle is seen.
fn prior_template() -> [f64; BINS] {
    std::array::from_fn(|b| {
        let phase = (b as f64 + 0.5) / BINS as f64;
        if phase < 0.5 {
            (std::f64::consts::TAU * phase).sin()
        } else {
            0.0
        }
    })
}
