//! The plant as the control thread sees it: whether its samples come, which
//! session they belong to, and which samples were accepted and answered. A
//! small state machine with one transition per thing that happens (a
//! sample, a silence past the sensor deadline, an answer); the loop acts on
//! what each transition says (forget the plant, count a session, report a
//! loss). No clock of its own: every time is handed in.

use protocol::{
    PlantLink, SampleError, SampleLimits, SensorSample, SequenceEvent, SequenceTracker,
    validate_sample,
};

/// A deadline wake-up this late means the whole host was paused, this
/// thread with the plant: the plant has not had its chance to publish yet.
const OWN_STALL_NS: u64 = 10_000_000;

/// What a sample's arrival means for the plant link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Arrival {
    /// Samples are back (or first) from another plant: forget the old one.
    pub forget: bool,
}

/// What an accepted sample means for the sessions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Accepted {
    /// A new plant session started with this sample: reset the controller.
    pub new_session: bool,
    /// A session not seen before (new, or the first of another plant).
    pub counts_as_session: bool,
}

/// What the sensor deadline's expiry means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Silence {
    /// No plant was there to lose.
    NoPlant,
    /// This thread woke far too late (a host stall): one more deadline first.
    Grace,
    /// Still no plant after a loss.
    StillLost,
    /// The plant is lost now; `forget` unless a lockstep device may still
    /// continue where it stopped.
    Lost { forget: bool },
}

#[derive(Debug, Clone, Default)]
pub(super) struct PlantWatch {
    state: PlantLink,
    tracker: SequenceTracker,
    last_accepted: Option<SensorSample>,
    last_answered: Option<SensorSample>,
    last_sample_ns: u64,
    /// The current silence has had its one grace period for a late wake-up.
    grace_used: bool,
}

impl PlantWatch {
    pub fn state(&self) -> PlantLink {
        self.state
    }

    /// A sample arrived at `received_ns`.
    pub fn arrive(&mut self, sample: &SensorSample, received_ns: u64) -> Arrival {
        self.last_sample_ns = received_ns;
        self.grace_used = false;
        if self.state == PlantLink::Connected {
            return Arrival { forget: false };
        }
        self.state = PlantLink::Connected;
        // Whatever came before is another plant, unless a lockstep device
        // simply continues after its own pause.
        let forget = !self.resumes_device_timeline(sample);
        if forget {
            self.tracker.reset();
        }
        Arrival { forget }
    }

    /// Whether `sample` continues, sample for sample, the device-timeline
    /// session that fell silent: a lockstep device that paused (a host
    /// stall, a slow driver) is the same device, its controller state intact.
    fn resumes_device_timeline(&self, sample: &SensorSample) -> bool {
        sample.on_device_timeline()
            && self.last_accepted.is_some_and(|l| {
                l.on_device_timeline()
                    && l.plant_session == sample.plant_session
                    && sample.sequence == l.sequence + 1
            })
    }

    /// Validates `sample` (its age as of `judged_at_ns`) and, if it is
    /// good, takes it as the newest of its session.
    pub fn accept(
        &mut self,
        sample: &SensorSample,
        limits: &SampleLimits,
        judged_at_ns: u64,
    ) -> Result<Accepted, SampleError> {
        let event = validate_sample(sample, limits, &mut self.tracker, judged_at_ns)?;
        let previous_session = self.last_accepted.map(|s| s.plant_session);
        self.last_accepted = Some(*sample);
        let new_session = event == SequenceEvent::NewSession;
        Ok(Accepted {
            new_session,
            // A plant that was only silent (a host stall) keeps its session.
            counts_as_session: new_session || previous_session != Some(sample.plant_session),
        })
    }

    /// Whether the accepted `sample`, not a decision sample, must answer
    /// its tick: the queue overflowed (a host stall longer than the queue)
    /// and lost the tick's decision sample, so the newest sample of the
    /// tick answers it rather than leave it unanswered.
    pub fn catches_up(&self, sample: &SensorSample) -> bool {
        !sample.is_decision_tick()
            && self
                .last_answered
                .is_some_and(|l| l.plant_session == sample.plant_session && sample.tick > l.tick)
    }

    /// `sample` was answered.
    pub fn answered(&mut self, sample: &SensorSample) {
        self.last_answered = Some(*sample);
    }

    /// The sensor deadline passed without a sample; `woke_ns` is when this
    /// thread noticed, `deadline_ns` how long a plant may be silent.
    pub fn silence(&mut self, woke_ns: u64, deadline_ns: u64) -> Silence {
        match self.state {
            PlantLink::Waiting => Silence::NoPlant,
            PlantLink::Lost => Silence::StillLost,
            PlantLink::Connected => {
                let due = self.last_sample_ns + deadline_ns;
                if !self.grace_used && woke_ns.saturating_sub(due) > OWN_STALL_NS {
                    self.grace_used = true;
                    return Silence::Grace;
                }
                self.state = PlantLink::Lost;
                // A lockstep device is forgotten only if it does not continue
                // when it returns (`arrive`): its silence is its own pause.
                let forget = !self.last_accepted.is_some_and(|l| l.on_device_timeline());
                if forget {
                    self.tracker.reset();
                }
                Silence::Lost { forget }
            }
        }
    }

    /// The sample the final zero command answers: the newest accepted one
    /// when it is newer than the last answered (the device holds only
    /// commands newer than the last it took), else the last answered.
    pub fn final_answer(&self) -> SensorSample {
        match (self.last_accepted, self.last_answered) {
            (Some(a), Some(b)) if a.plant_session == b.plant_session && a.sequence > b.sequence => {
                a
            }
            (_, Some(b)) => b,
            (a, None) => a.unwrap_or_default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn sample(session: u64, sequence: u64, device_timeline: bool) -> SensorSample {
        SensorSample {
            version: protocol::PROTOCOL_VERSION,
            is_decision_tick: u8::from((sequence - 1).is_multiple_of(10)),
            timeline: if device_timeline {
                protocol::timeline::DEVICE
            } else {
                protocol::timeline::MONOTONIC
            },
            sequence,
            plant_session: session,
            tick: (sequence - 1) / 10,
            publish_mono_ns: sequence * MS,
            mtu_length_m: 0.36,
            ..SensorSample::default()
        }
    }

    fn take(w: &mut PlantWatch, s: &SensorSample) -> (Arrival, Accepted) {
        let at = s.publish_mono_ns;
        let arrival = w.arrive(s, at);
        (arrival, w.accept(s, &SampleLimits::default(), at).unwrap())
    }

    #[test]
    fn a_first_plant_is_connected_and_counted_and_its_next_samples_are_not() {
        let mut w = PlantWatch::default();
        assert_eq!(w.state(), PlantLink::Waiting);
        let (arrival, accepted) = take(&mut w, &sample(7, 1, false));
        assert!(arrival.forget);
        assert!(accepted.counts_as_session && !accepted.new_session);
        assert_eq!(w.state(), PlantLink::Connected);
        let (arrival, accepted) = take(&mut w, &sample(7, 2, false));
        assert!(!arrival.forget && !accepted.counts_as_session);
        let (_, accepted) = take(&mut w, &sample(8, 1, false));
        assert!(accepted.new_session && accepted.counts_as_session);
    }

    #[test]
    fn a_silent_plant_is_lost_after_one_grace_for_a_host_stall_of_this_thread() {
        let mut w = PlantWatch::default();
        assert_eq!(w.silence(500 * MS, 100 * MS), Silence::NoPlant);
        take(&mut w, &sample(7, 1, false));
        // Woken 300 ms after a 100 ms deadline: the thread itself was stalled.
        assert_eq!(w.silence(401 * MS, 100 * MS), Silence::Grace);
        assert_eq!(
            w.silence(402 * MS, 100 * MS),
            Silence::Lost { forget: true }
        );
        assert_eq!(w.state(), PlantLink::Lost);
        assert_eq!(w.silence(600 * MS, 100 * MS), Silence::StillLost);
        // Back: another plant for all we know.
        let (arrival, _) = take(&mut w, &sample(7, 300, false));
        assert!(arrival.forget);
    }

    #[test]
    fn a_lockstep_device_that_pauses_and_continues_is_not_forgotten() {
        let mut w = PlantWatch::default();
        take(&mut w, &sample(7, 1, true));
        take(&mut w, &sample(7, 2, true));
        // Silent just past the 100 ms deadline after sample 2 (at 2 ms).
        assert_eq!(
            w.silence(105 * MS, 100 * MS),
            Silence::Lost { forget: false }
        );
        let (arrival, accepted) = take(&mut w, &sample(7, 3, true));
        assert!(!arrival.forget && !accepted.counts_as_session);
        // A gap, or another session, is another device after all.
        assert_eq!(
            w.silence(106 * MS, 100 * MS),
            Silence::Lost { forget: false }
        );
        let (arrival, _) = take(&mut w, &sample(7, 9, true));
        assert!(arrival.forget);
    }

    #[test]
    fn a_tick_whose_decision_sample_was_lost_is_caught_up_once() {
        let mut w = PlantWatch::default();
        let first = sample(7, 1, false);
        take(&mut w, &first);
        w.answered(&first);
        // Sample 13 of tick 1 (decision sample 11 overwritten unseen).
        let later = sample(7, 13, false);
        take(&mut w, &later);
        assert!(w.catches_up(&later));
        w.answered(&later);
        assert!(!w.catches_up(&sample(7, 14, false)));
        assert_eq!(w.final_answer().sequence, 13);
        take(&mut w, &sample(7, 15, false));
        assert_eq!(w.final_answer().sequence, 15);
    }
}
