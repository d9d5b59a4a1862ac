//! The deadline of every decision tick and what the actuator does about a
//! controller that is late or gone.
//!
//! The command answering tick k must reach the plant before t_k + ZOH. A miss
//! holds the last command; `lost_after_misses` consecutive misses declare the
//! controller lost and ramp the actuator to zero (the device's safe state)
//! over `ramp_ns`; a fresh command takes the controller back.
//!
//! Pure bookkeeping on one timeline of device nanoseconds (CLOCK_MONOTONIC on
//! a real device and in realtime pacing, the virtual sample clock in
//! lockstep); wall-clock stamps are only carried into the events. No
//! allocation: events go to a callback.
#![forbid(unsafe_code)]

/// How strict the device is with its controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchConfig {
    /// The hold period, which is also the deadline after each tick.
    pub zoh_ns: u64,
    /// Consecutive misses after which the controller is lost.
    pub lost_after_misses: u32,
    /// Time for the actuator to ramp from the held force to zero.
    pub ramp_ns: u64,
}

/// One decision tick the device published. C's `tendon_tick` is this very
/// struct (the device library's C ABI hands it out as it is).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// k: the tick's number since the start of the run.
    pub index: u64,
    /// Sequence number of the sample that carries the tick.
    pub seq: u64,
    /// t_k on the plant timeline.
    pub intended_ns: u64,
    /// The plant itself published the tick late (its own stall): a miss of
    /// such a tick is not counted towards losing the controller.
    pub plant_late: bool,
}

impl Tick {
    pub fn deadline_ns(&self, zoh_ns: u64) -> u64 {
        self.intended_ns + zoh_ns
    }
}

/// A tick whose command did not arrive in time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Miss {
    pub tick: Tick,
    /// Its command did arrive, after the deadline, at this plant time.
    pub answered_ns: Option<u64>,
}

/// How a tick ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Resolution {
    /// Answered in time, `latency_ns` after t_k.
    OnTime {
        tick: Tick,
        latency_ns: u64,
    },
    Missed(Miss),
    /// No controller has ever answered: nothing to miss yet.
    BeforeController {
        tick: Tick,
    },
}

/// What changed in the plant's view of its controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// The first command of the run arrived.
    FirstCommand { seq: u64, wall_ns: u64 },
    /// Too many consecutive misses: ramping to zero.
    Lost {
        first_missed: Tick,
        force_n: f64,
        plant_ns: u64,
        wall_ns: u64,
    },
    /// The ramp reached zero.
    ReachedZero { plant_ns: u64, wall_ns: u64 },
    /// Fresh commands again after a loss.
    Regained {
        seq: u64,
        plant_ns: u64,
        wall_ns: u64,
    },
    /// The force asked for grows faster than the slew limit: the actuator
    /// is handed less, from now until it catches up (once per episode).
    SlewLimited {
        commanded_n: f64,
        plant_ns: u64,
        wall_ns: u64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    NotYetSeen,
    Active,
    Lost {
        ramp_from_n: f64,
        ramp_start_ns: u64,
        at_zero: bool,
    },
}

/// The device's watch over its controller.
#[derive(Debug, Clone)]
pub struct Watchdog {
    config: WatchConfig,
    state: State,
    outstanding: Option<(Tick, Option<u64>)>,
    streak: u32,
    streak_first: Option<Tick>,
    held_n: f64,
    newest_seq: Option<u64>,
}

impl Watchdog {
    pub fn new(config: WatchConfig) -> Self {
        Self {
            config,
            state: State::NotYetSeen,
            outstanding: None,
            streak: 0,
            streak_first: None,
            held_n: 0.0,
            newest_seq: None,
        }
    }

    pub fn config(&self) -> &WatchConfig {
        &self.config
    }

    /// Whether the controller is currently declared lost.
    pub fn is_lost(&self) -> bool {
        matches!(self.state, State::Lost { .. })
    }

    /// Whether the ramp after a loss has reached zero.
    pub fn at_zero(&self) -> bool {
        matches!(self.state, State::Lost { at_zero: true, .. })
    }

    /// Whether a controller has answered at least once.
    pub fn controller_seen(&self) -> bool {
        self.state != State::NotYetSeen
    }

    /// The tick waiting for its command, if any.
    pub fn outstanding(&self) -> Option<Tick> {
        self.outstanding.map(|(t, _)| t)
    }

    /// Whether the outstanding tick has its command.
    pub fn outstanding_answered(&self) -> bool {
        matches!(self.outstanding, Some((_, Some(_))))
    }

    /// A validated command answering the sample `seq` arrived at `plant_ns`.
    /// Returns false for a command older than one already taken (ignored).
    /// `catch_up_tick` is the tick of a command that answers a later sample
    /// of that tick because the controller woke after its decision sample
    /// had been overwritten: it answers the tick all the same.
    pub fn on_command(
        &mut self,
        seq: u64,
        catch_up_tick: Option<u64>,
        force_n: f64,
        plant_ns: u64,
        wall_ns: u64,
        events: &mut dyn FnMut(Event),
    ) -> bool {
        if self.newest_seq.is_some_and(|newest| seq <= newest) {
            return false;
        }
        self.newest_seq = Some(seq);
        self.held_n = force_n;
        if let Some((tick, answered @ None)) = self.outstanding.as_mut()
            && (tick.seq == seq || catch_up_tick == Some(tick.index))
        {
            *answered = Some(plant_ns);
        }
        match self.state {
            State::NotYetSeen => {
                self.state = State::Active;
                events(Event::FirstCommand { seq, wall_ns });
            }
            State::Lost { .. } => {
                self.state = State::Active;
                self.streak = 0;
                self.streak_first = None;
                events(Event::Regained {
                    seq,
                    plant_ns,
                    wall_ns,
                });
            }
            State::Active => {}
        }
        true
    }

    /// A command was refused (not finite, outside the actuator limits, of an
    /// unknown version or status): nothing it says can be held, so the
    /// actuator goes to zero at once, also in the middle of a ramp.
    pub fn refuse(&mut self) {
        self.held_n = 0.0;
        if let State::Lost { ramp_from_n, .. } = &mut self.state {
            *ramp_from_n = 0.0;
        }
    }

    /// Opens the deadline of a new tick; the previous one must be resolved.
    pub fn open_tick(&mut self, tick: Tick) {
        debug_assert!(
            self.outstanding.is_none(),
            "resolve the previous tick first"
        );
        self.outstanding = Some((tick, None));
    }

    /// Ends the outstanding tick (its deadline has come, or lockstep gave up
    /// waiting).
    pub fn resolve(
        &mut self,
        plant_ns: u64,
        wall_ns: u64,
        events: &mut dyn FnMut(Event),
    ) -> Option<Resolution> {
        let (tick, answered) = self.outstanding.take()?;
        let deadline = tick.deadline_ns(self.config.zoh_ns);
        if let Some(at) = answered
            && at <= deadline
        {
            self.streak = 0;
            self.streak_first = None;
            return Some(Resolution::OnTime {
                tick,
                latency_ns: at.saturating_sub(tick.intended_ns),
            });
        }
        if self.state == State::NotYetSeen {
            return Some(Resolution::BeforeController { tick });
        }
        if !tick.plant_late {
            self.streak += 1;
            self.streak_first.get_or_insert(tick);
        }
        if self.state == State::Active && self.streak >= self.config.lost_after_misses {
            let first_missed = self.streak_first.unwrap_or(tick);
            self.state = State::Lost {
                ramp_from_n: self.held_n,
                ramp_start_ns: plant_ns,
                at_zero: false,
            };
            events(Event::Lost {
                first_missed,
                force_n: self.held_n,
                plant_ns,
                wall_ns,
            });
        }
        Some(Resolution::Missed(Miss {
            tick,
            answered_ns: answered,
        }))
    }

    /// F_ac to apply from `plant_ns` on: the held command, or the ramp to
    /// zero while the controller is lost, or zero before any controller.
    pub fn applied_force_n(
        &mut self,
        plant_ns: u64,
        wall_ns: u64,
        events: &mut dyn FnMut(Event),
    ) -> f64 {
        match &mut self.state {
            State::NotYetSeen => 0.0,
            State::Active => self.held_n,
            State::Lost {
                ramp_from_n,
                ramp_start_ns,
                at_zero,
            } => {
                let elapsed = plant_ns.saturating_sub(*ramp_start_ns) as f64;
                let ramp = self.config.ramp_ns.max(1) as f64;
                let force = (*ramp_from_n * (1.0 - elapsed / ramp)).max(0.0);
                if force <= 0.0 && !*at_zero {
                    *at_zero = true;
                    events(Event::ReachedZero { plant_ns, wall_ns });
                }
                force
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn watchdog() -> Watchdog {
        Watchdog::new(WatchConfig {
            zoh_ns: 10 * MS,
            lost_after_misses: 3,
            ramp_ns: 50 * MS,
        })
    }

    fn tick(k: u64) -> Tick {
        Tick {
            index: k,
            seq: 10 * k,
            intended_ns: 10 * MS * k,
            plant_late: false,
        }
    }

    #[derive(Default)]
    struct Events(Vec<Event>);
    impl Events {
        fn sink(&mut self) -> impl FnMut(Event) + '_ {
            |e| self.0.push(e)
        }
    }

    /// Publishes ticks 0..n, answering those in `answered` 1 ms after t_k.
    fn run(
        w: &mut Watchdog,
        n: u64,
        answered: impl Fn(u64) -> bool,
        ev: &mut Events,
    ) -> Vec<Resolution> {
        let mut out = Vec::new();
        for k in 0..n {
            if let Some(r) = w.resolve(10 * MS * k, 10 * MS * k, &mut ev.sink()) {
                out.push(r);
            }
            w.open_tick(tick(k));
            if answered(k) {
                w.on_command(
                    10 * k,
                    None,
                    100.0 + k as f64,
                    10 * MS * k + MS,
                    0,
                    &mut ev.sink(),
                );
            }
        }
        out
    }

    #[test]
    fn a_command_in_time_is_on_time_and_held() {
        let mut w = watchdog();
        let mut ev = Events::default();
        let r = run(&mut w, 3, |_| true, &mut ev);
        assert!(matches!(r[0], Resolution::OnTime { latency_ns, .. } if latency_ns == MS));
        assert_eq!(w.applied_force_n(25 * MS, 0, &mut ev.sink()), 102.0);
        assert!(matches!(ev.0[0], Event::FirstCommand { seq: 0, .. }));
    }

    #[test]
    fn a_command_after_the_deadline_is_a_miss_but_still_applied() {
        let mut w = watchdog();
        let mut ev = Events::default();
        run(&mut w, 1, |_| true, &mut ev);
        w.resolve(10 * MS, 10 * MS, &mut ev.sink());
        w.open_tick(tick(1));
        w.on_command(10, None, 500.0, 10 * MS + 10 * MS + 1, 0, &mut ev.sink());
        let r = w.resolve(21 * MS, 21 * MS, &mut ev.sink()).unwrap();
        assert!(matches!(
            r,
            Resolution::Missed(Miss {
                answered_ns: Some(_),
                ..
            })
        ));
        assert_eq!(w.applied_force_n(21 * MS, 0, &mut ev.sink()), 500.0);
    }

    #[test]
    fn three_misses_lose_the_controller_and_ramp_to_zero_in_50_ms() {
        let mut w = watchdog();
        let mut ev = Events::default();
        // Ticks 0..=4 answered, 5.. not.
        let r = run(&mut w, 9, |k| k <= 4, &mut ev);
        let misses = r
            .iter()
            .filter(|r| matches!(r, Resolution::Missed(_)))
            .count();
        assert_eq!(misses, 3, "{r:?}");
        // The third miss is resolved at t = 80 ms (tick 7's deadline).
        let lost = ev.0.iter().find_map(|e| match e {
            Event::Lost {
                first_missed,
                force_n,
                plant_ns,
                ..
            } => Some((*first_missed, *force_n, *plant_ns)),
            _ => None,
        });
        let (first, force, at) = lost.expect("lost");
        assert_eq!(first.index, 5);
        assert_eq!(force, 104.0);
        assert_eq!(at, 80 * MS);
        assert!(w.is_lost());
        let f_mid = w.applied_force_n(105 * MS, 0, &mut ev.sink());
        assert!((f_mid - 52.0).abs() < 1e-9, "{f_mid}");
        assert_eq!(w.applied_force_n(130 * MS, 0, &mut ev.sink()), 0.0);
        assert!(
            ev.0.iter()
                .any(|e| matches!(e, Event::ReachedZero { plant_ns, .. } if *plant_ns == 130 * MS))
        );
    }

    #[test]
    fn a_fresh_command_takes_the_controller_back() {
        let mut w = watchdog();
        let mut ev = Events::default();
        run(&mut w, 10, |k| k <= 2, &mut ev);
        assert!(w.is_lost());
        w.resolve(100 * MS, 0, &mut ev.sink());
        w.open_tick(tick(10));
        assert!(w.on_command(100, None, 700.0, 101 * MS, 0, &mut ev.sink()));
        assert!(!w.is_lost());
        assert_eq!(w.applied_force_n(102 * MS, 0, &mut ev.sink()), 700.0);
        assert!(matches!(
            w.resolve(110 * MS, 0, &mut ev.sink()),
            Some(Resolution::OnTime { .. })
        ));
        assert!(
            ev.0.iter()
                .any(|e| matches!(e, Event::Regained { seq: 100, .. }))
        );
    }

    #[test]
    fn old_or_repeated_commands_are_ignored() {
        let mut w = watchdog();
        let mut ev = Events::default();
        run(&mut w, 2, |_| true, &mut ev);
        assert!(!w.on_command(10, None, 9999.0, 0, 0, &mut ev.sink()));
        assert!(!w.on_command(0, None, 9999.0, 0, 0, &mut ev.sink()));
        assert_eq!(w.applied_force_n(15 * MS, 0, &mut ev.sink()), 101.0);
    }

    #[test]
    fn ticks_before_any_controller_are_not_misses() {
        let mut w = watchdog();
        let mut ev = Events::default();
        let r = run(&mut w, 5, |_| false, &mut ev);
        assert!(
            r.iter()
                .all(|r| matches!(r, Resolution::BeforeController { .. }))
        );
        assert!(!w.is_lost());
        assert_eq!(w.applied_force_n(0, 0, &mut ev.sink()), 0.0);
    }

    #[test]
    fn ticks_the_plant_published_late_do_not_count_towards_a_loss() {
        let mut w = watchdog();
        let mut ev = Events::default();
        run(&mut w, 1, |_| true, &mut ev);
        for k in 1..10 {
            w.resolve(10 * MS * k, 0, &mut ev.sink());
            w.open_tick(Tick {
                plant_late: true,
                ..tick(k)
            });
        }
        assert!(!w.is_lost());
    }

    #[test]
    fn a_catch_up_answer_of_the_same_tick_answers_it() {
        let mut w = watchdog();
        let mut ev = Events::default();
        w.open_tick(tick(7));
        // The decision sample 70 was overwritten unseen; the controller
        // answered sample 73 of the same tick, flagged catch-up.
        assert!(w.on_command(73, Some(7), 100.0, 72 * MS, 0, &mut ev.sink()));
        assert!(w.outstanding_answered());
        // Without the flag a later sample's answer does not answer the tick.
        let mut w = watchdog();
        w.open_tick(tick(7));
        assert!(w.on_command(73, None, 100.0, 72 * MS, 0, &mut ev.sink()));
        assert!(!w.outstanding_answered());
    }
}
