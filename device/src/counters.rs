//! What the link counted since it opened, and the plain counts by name for
//! a binding that shows them as a table (Python's dict), so that a counter
//! added here reaches every binding from one list.
#![forbid(unsafe_code)]

use protocol::CommandError;

/// Labels of [`CommandError`] variants, in the order of
/// [`LinkCounters::rejected_by_reason`].
pub const REJECT_REASONS: [&str; 8] = [
    "wrong-version",
    "not-finite",
    "force-out-of-limits",
    "unknown-status",
    "other-session",
    "answers-unsent-sample",
    "stale",
    "from-the-future",
];

pub(crate) fn reject_index(e: &CommandError) -> usize {
    match e {
        CommandError::WrongVersion { .. } => 0,
        CommandError::NotFinite { .. } => 1,
        CommandError::ForceOutOfLimits { .. } => 2,
        CommandError::UnknownStatus(_) => 3,
        CommandError::OtherSession { .. } => 4,
        CommandError::AnswersUnsentSample { .. } => 5,
        CommandError::Stale { .. } => 6,
        CommandError::FromTheFuture { .. } => 7,
    }
}

/// What the link counted since it opened.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkCounters {
    /// Samples handed to tendond.
    pub samples_published: u64,
    /// Samples the transport could not send.
    pub publish_failures: u64,
    /// Samples that opened a decision tick (a command is awaited).
    pub decision_ticks: u64,
    /// Decision ticks answered before their deadline.
    pub ticks_on_time: u64,
    /// Decision ticks before any controller had answered.
    pub ticks_before_controller: u64,
    /// Decision ticks whose deadline passed without their command.
    pub misses: u64,
    /// Misses whose command did arrive, after the deadline (and was held).
    pub late_commands: u64,
    /// Commands read from the transport, valid or not.
    pub commands_received: u64,
    /// Commands rejected or refused, by [`REJECT_REASONS`].
    pub commands_rejected: u64,
    /// [`Self::commands_rejected`] by the index of [`REJECT_REASONS`].
    pub rejected_by_reason: [u64; REJECT_REASONS.len()],
    /// Commands whose contents cannot be applied (zero applied instead).
    pub commands_refused: u64,
    /// Commands no newer than the one held (ignored).
    pub commands_out_of_order: u64,
    /// Commands whose tick is not that of the sample they answer (ignored).
    pub commands_wrong_tick: u64,
    /// Reads of the command subscriber that failed.
    pub receive_errors: u64,
    /// Commands dropped unread because their publisher was refused.
    pub commands_unauthorized: u64,
    /// Command publishers refused, by [`crate::gate::PUBLISHER_REFUSAL_REASONS`].
    pub publishers_refused: u64,
    /// [`Self::publishers_refused`] by the index of its reason.
    pub publishers_refused_by_reason: [u64; crate::gate::PUBLISHER_REFUSAL_REASONS.len()],
    /// Smallest commanded force so far [N]; `None` before the first command.
    pub command_force_min_n: Option<f64>,
    /// Largest commanded force so far [N]; `None` before the first command.
    pub command_force_max_n: Option<f64>,
    /// Times the controller was declared lost.
    pub controller_lost_events: u64,
    /// Times a lost controller answered again.
    pub controller_resumed_events: u64,
    /// Events the caller did not collect before the queue filled.
    pub events_dropped: u64,
    /// Samples whose force the slew limit held below the one asked for.
    pub slew_limited_samples: u64,
    /// Episodes of the slew limit (each began with an `Event::SlewLimited`).
    pub slew_limit_events: u64,
}

/// How many plain counts [`LinkCounters::counts`] names: every field but the
/// by-reason arrays and the force extremes.
pub const PLAIN_COUNTS: usize = 20;

impl LinkCounters {
    /// Each plain count by its field name, in declaration order. The
    /// destructuring makes a field added to `LinkCounters` a compile error
    /// here until it is listed (or left out on purpose, as the arrays and
    /// the force extremes are: they are not counts).
    pub fn counts(&self) -> [(&'static str, u64); PLAIN_COUNTS] {
        let Self {
            samples_published,
            publish_failures,
            decision_ticks,
            ticks_on_time,
            ticks_before_controller,
            misses,
            late_commands,
            commands_received,
            commands_rejected,
            rejected_by_reason: _,
            commands_refused,
            commands_out_of_order,
            commands_wrong_tick,
            receive_errors,
            commands_unauthorized,
            publishers_refused,
            publishers_refused_by_reason: _,
            command_force_min_n: _,
            command_force_max_n: _,
            controller_lost_events,
            controller_resumed_events,
            events_dropped,
            slew_limited_samples,
            slew_limit_events,
        } = *self;
        [
            ("samples_published", samples_published),
            ("publish_failures", publish_failures),
            ("decision_ticks", decision_ticks),
            ("ticks_on_time", ticks_on_time),
            ("ticks_before_controller", ticks_before_controller),
            ("misses", misses),
            ("late_commands", late_commands),
            ("commands_received", commands_received),
            ("commands_rejected", commands_rejected),
            ("commands_refused", commands_refused),
            ("commands_out_of_order", commands_out_of_order),
            ("commands_wrong_tick", commands_wrong_tick),
            ("receive_errors", receive_errors),
            ("commands_unauthorized", commands_unauthorized),
            ("publishers_refused", publishers_refused),
            ("controller_lost_events", controller_lost_events),
            ("controller_resumed_events", controller_resumed_events),
            ("events_dropped", events_dropped),
            ("slew_limited_samples", slew_limited_samples),
            ("slew_limit_events", slew_limit_events),
        ]
    }
}
