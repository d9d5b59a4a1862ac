//! How well the controller's expected excitation matched what the person
//! then did. tendond never knows the true u, so each prediction is scored
//! against the measured excitation (the samples' envelope m) as it arrives,
//! over the whole horizon: the last few predictions are kept, and every
//! sample is compared with each of them that covers its time. The noise and
//! the delay of the EMG are in this error too.
//!
//! A prediction counts once its horizon has passed, if a hop was expected
//! in it or happened in it. Preallocated: nothing allocates per sample.

/// u above this in a prediction counts as "a hop expected".
const HOP_EXPECTED: f64 = 0.01;
/// m above this counts as "a hop happened" (well above the EMG noise floor).
const HOP_MEASURED: f64 = 0.2;

#[derive(Debug, Clone)]
struct Scored {
    t0_s: f64,
    dt_s: f64,
    u: Vec<f64>,
    len: usize,
    sum_sq: f64,
    points: u64,
    hop_seen: bool,
    live: bool,
}

/// The running score; see the module documentation.
#[derive(Debug, Clone)]
pub struct MeasuredPredictionScore {
    slots: Vec<Scored>,
    next: usize,
    sum_sq: f64,
    points: u64,
}

impl MeasuredPredictionScore {
    /// Room for `predictions` overlapping horizons of at most `max_points` each.
    pub fn new(predictions: usize, max_points: usize) -> Self {
        let slot = Scored {
            t0_s: 0.0,
            dt_s: 0.0,
            u: vec![0.0; max_points],
            len: 0,
            sum_sq: 0.0,
            points: 0,
            hop_seen: false,
            live: false,
        };
        Self {
            slots: vec![slot; predictions.max(1)],
            next: 0,
            sum_sq: 0.0,
            points: 0,
        }
    }

    /// A new prediction `(t0, dt, u)`; the oldest one kept is settled.
    pub fn predicted(&mut self, forecast: control::Forecast<'_>) {
        let (t0_s, dt_s, u) = (forecast.t0_s, forecast.dt_s, forecast.excitation);
        self.settle(self.next);
        let s = &mut self.slots[self.next];
        s.len = u.len().min(s.u.len());
        s.u[..s.len].copy_from_slice(&u[..s.len]);
        s.t0_s = t0_s;
        s.dt_s = dt_s;
        s.sum_sq = 0.0;
        s.points = 0;
        s.hop_seen = s.u[..s.len].iter().any(|v| *v > HOP_EXPECTED);
        s.live = s.len > 0 && dt_s > 0.0 && t0_s.is_finite();
        self.next = (self.next + 1) % self.slots.len();
    }

    /// One measured sample m at `t_s`.
    pub fn measured(&mut self, t_s: f64, m: f64) {
        if !(t_s.is_finite() && m.is_finite()) {
            return;
        }
        for s in self.slots.iter_mut().filter(|s| s.live) {
            let i = ((t_s - s.t0_s) / s.dt_s).round();
            if i < 0.0 || i >= s.len as f64 {
                continue;
            }
            s.sum_sq += (s.u[i as usize] - m).powi(2);
            s.points += 1;
            s.hop_seen |= m > HOP_MEASURED;
        }
    }

    fn settle(&mut self, i: usize) {
        let s = &mut self.slots[i];
        if s.live && s.hop_seen {
            self.sum_sq += s.sum_sq;
            self.points += s.points;
        }
        s.live = false;
    }

    /// Forgets the predictions under way (a new plant); the score so far stays.
    pub fn forget_predictions(&mut self) {
        for s in &mut self.slots {
            s.live = false;
        }
    }

    /// RMS error over the settled predictions; NaN before any.
    pub fn rmse(&self) -> f64 {
        if self.points == 0 {
            f64::NAN
        } else {
            (self.sum_sq / self.points as f64).sqrt()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn forecast(t0_s: f64, dt_s: f64, excitation: &[f64]) -> control::Forecast<'_> {
        control::Forecast {
            t0_s,
            dt_s,
            excitation,
        }
    }

    #[test]
    fn a_perfect_prediction_scores_zero_and_a_wrong_one_its_error() {
        let mut score = MeasuredPredictionScore::new(3, 11);
        let u: Vec<f64> = (0..11).map(|i| 0.05 * i as f64).collect();
        score.predicted(forecast(1.0, 0.001, &u));
        for (i, v) in u.iter().enumerate() {
            score.measured(1.0 + i as f64 * 0.001, *v);
        }
        assert!(score.rmse().is_nan(), "not settled yet");
        for _ in 0..3 {
            score.predicted(forecast(2.0, 0.001, &[0.0; 11]));
        }
        assert_eq!(score.rmse(), 0.0);
        // Predicted 0.5 where 0.3 was measured.
        let mut score = MeasuredPredictionScore::new(1, 4);
        score.predicted(forecast(0.0, 0.01, &[0.5; 4]));
        for i in 0..4 {
            score.measured(i as f64 * 0.01, 0.3);
        }
        score.predicted(forecast(1.0, 0.01, &[0.0; 4]));
        assert!((score.rmse() - 0.2).abs() < 1e-12);
    }

    #[test]
    fn standing_still_with_nothing_predicted_does_not_count() {
        let mut score = MeasuredPredictionScore::new(1, 4);
        score.predicted(forecast(0.0, 0.01, &[0.0; 4]));
        for i in 0..4 {
            score.measured(i as f64 * 0.01, 0.03);
        }
        score.predicted(forecast(1.0, 0.01, &[0.0; 4]));
        assert!(score.rmse().is_nan());
    }

    #[test]
    fn every_kept_prediction_that_covers_a_sample_scores_it() {
        let mut score = MeasuredPredictionScore::new(2, 3);
        score.predicted(forecast(0.0, 0.01, &[1.0, 1.0, 1.0]));
        score.predicted(forecast(0.01, 0.01, &[1.0, 1.0, 1.0]));
        score.measured(0.02, 0.0);
        score.predicted(forecast(5.0, 0.01, &[0.0; 3]));
        score.predicted(forecast(5.0, 0.01, &[0.0; 3]));
        assert_eq!(score.points, 2);
        assert_eq!(score.rmse(), 1.0);
    }
}
