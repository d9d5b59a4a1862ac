//! The device's decisions, driven sample by sample on an injected clock.

use super::*;
use crate::watchdog::{Event, Miss};
use protocol::command_flags;

const MS: u64 = 1_000_000;
/// CLOCK_MONOTONIC of device time 0, so that stamps are never zero.
const WALL0: u64 = 1_000 * MS;

/// A device at 1 kHz with a decision tick every 10 ms, and its clock.
struct Bench {
    core: DeviceCore,
    now_ns: u64,
    events: Vec<Event>,
}

impl Bench {
    /// The watchdog's own decisions: without the slew limit, which the
    /// tests at the end take on.
    fn new() -> Self {
        Self::with(LinkConfig {
            slew_limit_n_per_s: f64::INFINITY,
            ..LinkConfig::default()
        })
    }

    fn with(config: LinkConfig) -> Self {
        Self {
            core: DeviceCore::new(config, 42),
            now_ns: 0,
            events: Vec::new(),
        }
    }

    fn wall(&self) -> u64 {
        WALL0 + self.now_ns
    }

    /// One sample period: end a tick on its successor, publish, return the force.
    fn sample(&mut self) -> (SensorSample, f64) {
        if self.core.next_is_decision_tick() {
            self.core.resolve(self.now_ns, self.wall());
        }
        let force = self.core.force_n(self.now_ns, self.wall());
        let m = Measurement {
            time_s: self.now_ns as f64 / 1e9,
            tendon_force_n: 1500.0,
            applied_actuator_force_n: force,
            ..Measurement::default()
        };
        let s = self.core.stamp(&m, self.wall(), self.wall());
        self.core.sent(&s, true, self.now_ns, false);
        self.now_ns += MS;
        self.collect();
        (s, force)
    }

    /// Runs `n` samples, returning the last force applied.
    fn samples(&mut self, n: usize) -> f64 {
        (0..n).map(|_| self.sample().1).last().unwrap_or(0.0)
    }

    fn command_for(&self, s: &SensorSample, force_n: f64) -> ActuatorCommand {
        ActuatorCommand {
            version: PROTOCOL_VERSION,
            answers_sequence: s.sequence,
            plant_session: s.plant_session,
            tick: s.tick,
            publish_mono_ns: self.wall(),
            actuator_force_n: force_n,
            ..ActuatorCommand::default()
        }
    }

    fn receive(&mut self, cmd: &ActuatorCommand) -> CommandOutcome {
        let out = self.core.on_command(cmd, self.now_ns, self.wall());
        self.collect();
        out
    }

    /// A tick answered 1 ms after its decision sample, then its other 9 samples.
    /// A link whose controller has answered its first decision tick with
    /// `force_n`: active, at the tick's next sample.
    fn answered(force_n: f64) -> Self {
        let mut b = Self::new();
        b.answered_tick(force_n);
        b
    }

    fn answered_tick(&mut self, force_n: f64) -> SensorSample {
        let (s, _) = self.sample();
        let cmd = self.command_for(&s, force_n);
        assert_eq!(
            self.receive(&cmd),
            CommandOutcome::Accepted {
                answered_tick: true
            }
        );
        self.samples(9);
        s
    }

    fn collect(&mut self) {
        while let Some(e) = self.core.next_event() {
            self.events.push(e);
        }
    }
}

#[test]
fn samples_are_stamped_sequenced_and_ticked_by_the_link() {
    let mut b = Bench::new();
    let (first, _) = b.sample();
    assert_eq!(
        (first.sequence, first.tick, first.is_decision_tick),
        (1, 0, 1)
    );
    assert_eq!(first.plant_session, 42);
    assert_eq!(first.version, PROTOCOL_VERSION);
    b.samples(8);
    let (tenth, _) = b.sample();
    assert_eq!(
        (tenth.sequence, tenth.tick, tenth.is_decision_tick),
        (10, 0, 0)
    );
    let (eleventh, _) = b.sample();
    assert_eq!(
        (eleventh.sequence, eleventh.tick, eleventh.is_decision_tick),
        (11, 1, 1)
    );
    assert_eq!(b.core.counters().decision_ticks, 2);
    assert_eq!(b.core.counters().samples_published, 11);
}

#[test]
fn zero_is_applied_before_any_controller_and_those_ticks_are_not_misses() {
    let mut b = Bench::new();
    assert_eq!(b.samples(50), 0.0);
    assert_eq!(b.core.status(), LinkStatus::WaitingForController);
    let c = b.core.counters();
    assert_eq!((c.misses, c.ticks_before_controller), (0, 4));
}

#[test]
fn a_command_in_time_is_held_over_the_whole_period() {
    let mut b = Bench::answered(300.0);
    let (_, force) = b.sample();
    assert_eq!(force, 300.0);
    assert_eq!(b.core.counters().ticks_on_time, 1);
    assert_eq!(b.core.status(), LinkStatus::Active);
    assert!(matches!(b.events[0], Event::FirstCommand { seq: 1, .. }));
}

#[test]
fn a_late_command_is_held_and_counted_as_a_miss() {
    let mut b = Bench::answered(300.0);
    let (late_tick, _) = b.sample();
    b.samples(9);
    // Tick 1's deadline (20 ms) has come; its answer arrives at 21 ms.
    b.sample();
    let cmd = b.command_for(&late_tick, 450.0);
    assert!(matches!(b.receive(&cmd), CommandOutcome::Accepted { .. }));
    assert_eq!(b.samples(1), 450.0, "the late command is held");
    b.samples(8);
    b.sample(); // tick 3 ends tick 2, which had no answer of its own
    let c = b.core.counters();
    assert_eq!(c.ticks_on_time, 1);
    assert_eq!(c.misses, 2, "tick 1 (answer late) and tick 2 (none)");
    assert_eq!(
        c.late_commands, 0,
        "tick 1 was resolved before its answer came"
    );
    assert_eq!(b.core.status(), LinkStatus::Active);
}

#[test]
fn an_answer_inside_the_period_but_after_the_deadline_is_a_late_command() {
    let mut b = Bench::answered(300.0);
    let (s, _) = b.sample();
    b.samples(9);
    // Answer stamped exactly 1 ns after t_k + ZOH, received before the tick is resolved.
    b.now_ns = s.tick_mono_ns - WALL0 + 10 * MS + 1;
    let cmd = b.command_for(&s, 500.0);
    assert!(matches!(
        b.receive(&cmd),
        CommandOutcome::Accepted {
            answered_tick: true
        }
    ));
    let r = b.core.resolve(b.now_ns, b.wall());
    assert!(matches!(
        r,
        Some(Resolution::Missed(Miss {
            answered_ns: Some(_),
            ..
        }))
    ));
    let c = b.core.counters();
    assert_eq!((c.misses, c.late_commands), (1, 1));
    assert_eq!(b.core.force_n(b.now_ns, b.wall()), 500.0);
}

#[test]
fn three_misses_ramp_to_zero_over_the_configured_time() {
    let mut b = Bench::answered(400.0);
    b.samples(20); // ticks 1 and 2: no answer, two misses, still held
    assert_eq!(b.core.status(), LinkStatus::Active);
    let (_, held) = b.sample(); // t = 30 ms: tick 2 resolved... third miss comes at 40 ms
    assert_eq!(held, 400.0);
    b.samples(9);
    // The sample at 40 ms resolves tick 3: the third consecutive miss.
    let (_, at_loss) = b.sample();
    assert!(matches!(
        b.core.status(),
        LinkStatus::Lost { at_zero: false }
    ));
    assert_eq!(at_loss, 400.0, "the ramp starts from the held force");
    let lost = b.events.iter().find_map(|e| match e {
        Event::Lost {
            first_missed,
            force_n,
            plant_ns,
            ..
        } => Some((first_missed.index, *force_n, *plant_ns)),
        _ => None,
    });
    assert_eq!(lost, Some((1, 400.0, 40 * MS)));
    // Half of the 50 ms ramp later: half the force.
    b.samples(24);
    let (_, mid) = b.sample();
    assert!((mid - 200.0).abs() < 1e-6, "{mid}");
    b.samples(24);
    let (_, end) = b.sample();
    assert_eq!(end, 0.0);
    assert_eq!(b.core.status(), LinkStatus::Lost { at_zero: true });
    assert!(
        b.events
            .iter()
            .any(|e| matches!(e, Event::ReachedZero { plant_ns, .. } if *plant_ns == 90 * MS))
    );
    assert_eq!(b.core.counters().controller_lost_events, 1);
    assert_eq!(b.samples(100), 0.0, "zero stays zero");
}

#[test]
fn a_controller_that_comes_back_resumes() {
    let mut b = Bench::answered(400.0);
    b.samples(100);
    assert!(matches!(b.core.status(), LinkStatus::Lost { .. }));
    b.answered_tick(250.0);
    assert_eq!(b.core.status(), LinkStatus::Active);
    assert_eq!(b.sample().1, 250.0);
    assert!(b.events.iter().any(|e| matches!(e, Event::Regained { .. })));
    assert_eq!(b.core.counters().controller_resumed_events, 1);
    // Resumed means the miss streak starts again: two misses do not lose it.
    b.samples(19);
    b.sample();
    assert_eq!(b.core.status(), LinkStatus::Active);
}

#[test]
fn a_command_for_a_wrong_tick_or_session_is_ignored() {
    let mut b = Bench::answered(300.0);
    let (s, _) = b.sample();
    let wrong_tick = ActuatorCommand {
        tick: s.tick + 1,
        ..b.command_for(&s, 900.0)
    };
    assert_eq!(
        b.receive(&wrong_tick),
        CommandOutcome::Ignored(Ignored::WrongTick {
            tick: 2,
            expected: 1
        })
    );
    let other_session = ActuatorCommand {
        plant_session: 7,
        ..b.command_for(&s, 900.0)
    };
    assert!(matches!(
        b.receive(&other_session),
        CommandOutcome::Rejected(CommandError::OtherSession { .. })
    ));
    let unsent = ActuatorCommand {
        answers_sequence: s.sequence + 5,
        tick: s.tick,
        ..b.command_for(&s, 900.0)
    };
    assert!(matches!(
        b.receive(&unsent),
        CommandOutcome::Rejected(CommandError::AnswersUnsentSample { .. })
    ));
    assert_eq!(b.samples(9), 300.0, "the previous command is still held");
    b.sample();
    let c = b.core.counters();
    assert_eq!(
        (c.misses, c.commands_wrong_tick, c.commands_rejected),
        (1, 1, 2)
    );
    assert_eq!(c.commands_refused, 0);
}

#[test]
fn an_old_command_is_ignored() {
    let mut b = Bench::new();
    let first = b.answered_tick(300.0);
    b.answered_tick(320.0);
    let replay = b.command_for(&first, 999.0);
    assert_eq!(
        b.receive(&replay),
        CommandOutcome::Ignored(Ignored::OutOfOrder)
    );
    assert_eq!(b.sample().1, 320.0);
}

#[test]
fn a_non_finite_or_out_of_range_command_is_refused_and_zero_applied() {
    let bad = [f64::NAN, f64::INFINITY, -1.0, 1.0e6];
    for force in bad {
        let mut b = Bench::answered(300.0);
        let (s, _) = b.sample();
        let cmd = b.command_for(&s, force);
        assert!(
            matches!(b.receive(&cmd), CommandOutcome::Refused(_)),
            "{force}"
        );
        assert_eq!(b.sample().1, 0.0, "{force}");
        assert_eq!(b.core.counters().commands_refused, 1);
        // Refusing is not an answer: the tick is missed.
        b.samples(9);
        assert_eq!(b.core.counters().misses, 1);
    }
    let mut b = Bench::answered(300.0);
    let (s, _) = b.sample();
    let peak_nan = ActuatorCommand {
        predicted_peak_n: f64::NAN,
        ..b.command_for(&s, 100.0)
    };
    assert!(matches!(
        b.receive(&peak_nan),
        CommandOutcome::Refused(CommandError::NotFinite { .. })
    ));
    let unknown = ActuatorCommand {
        status: 200,
        flags: command_flags::TRIGGERED,
        ..b.command_for(&s, 100.0)
    };
    assert!(matches!(
        b.receive(&unknown),
        CommandOutcome::Refused(CommandError::UnknownStatus(200))
    ));
    assert_eq!(b.sample().1, 0.0);
}

#[test]
fn a_refused_command_during_the_ramp_ends_the_ramp_at_once() {
    let mut b = Bench::new();
    let s = b.answered_tick(400.0);
    b.samples(32);
    assert!(matches!(
        b.core.status(),
        LinkStatus::Lost { at_zero: false }
    ));
    let cmd = ActuatorCommand {
        answers_sequence: s.sequence + 40,
        tick: s.tick + 4,
        ..b.command_for(&s, f64::NAN)
    };
    assert!(matches!(b.receive(&cmd), CommandOutcome::Refused(_)));
    assert_eq!(b.sample().1, 0.0);
}

#[test]
fn the_catch_up_answer_of_a_later_sample_of_the_tick_answers_it() {
    let mut b = Bench::answered(300.0);
    b.sample();
    let (third, _) = {
        b.sample();
        b.sample()
    };
    let cmd = ActuatorCommand {
        flags: command_flags::CATCH_UP,
        ..b.command_for(&third, 310.0)
    };
    assert_eq!(
        b.receive(&cmd),
        CommandOutcome::Accepted {
            answered_tick: true
        }
    );
}

#[test]
fn a_step_from_0_to_1500_n_reaches_the_actuator_at_the_slew_limit() {
    let mut b = Bench::with(LinkConfig::default());
    let rate = LinkConfig::default().slew_limit_n_per_s;
    let s = b.sample().0;
    let cmd = b.command_for(&s, 1500.0);
    assert!(matches!(b.receive(&cmd), CommandOutcome::Accepted { .. }));
    let mut handed = Vec::new();
    for _ in 0..9 {
        handed.push(b.sample().1);
    }
    // Each sample at most rate × 1 ms more than the one before.
    let step_n = rate * 1e-3;
    let mut before = 0.0;
    for f in &handed {
        assert!(f - before <= step_n + 1e-9, "{handed:?}");
        before = *f;
    }
    assert!(handed[8] < 1500.0 && handed[8] > 0.0, "{handed:?}");
    assert_eq!(b.core.counters().slew_limit_events, 1);
    assert!(b.core.counters().slew_limited_samples >= 9);
    assert!(
        b.events
            .iter()
            .any(|e| matches!(e, Event::SlewLimited { commanded_n, .. } if *commanded_n == 1500.0))
    );
}

#[test]
fn under_the_slew_limit_zero_still_comes_at_once() {
    let mut b = Bench::with(LinkConfig::default());
    for _ in 0..2 {
        b.answered_tick(1500.0);
    }
    let grown = b.samples(0).max(b.core.force_n(b.now_ns, b.wall()));
    assert!(grown > 500.0 && grown < 1500.0, "{grown}");
    // A refused command: zero at once, the slew limit notwithstanding.
    let (s, _) = b.sample();
    let cmd = b.command_for(&s, f64::NAN);
    assert!(matches!(b.receive(&cmd), CommandOutcome::Refused(_)));
    assert_eq!(b.sample().1, 0.0);
}
