//! The C structs of the device types that cannot be C themselves (an
//! Option, an enum with data, a versioned struct's header), each the mirror
//! of one Rust type field for field in the same order, and their
//! conversions. A device type that is plain data is `#[repr(C)]` and crosses
//! as it is (device::Measurement as `tendon_measurement`, device::Tick as
//! `tendon_tick`; cbindgen.toml renames them): a binding is the Rust
//! implementation seen from C, not a copy of it.
#![allow(non_camel_case_types)]

use device::{
    EnvelopeSettings, Event, LinkConfig, LinkConfigError, LinkCounters, LinkStatus, Tick,
};
use protocol::CommandLimits;

/// `From` between a device type and its C mirror, from one list of fields.
/// Both sides are destructured without `..`, so a field added to either is
/// a compile error here until it is listed. A field of another C type names
/// its conversion to C (and, with `<=>`, back); a `versioned` mirror begins
/// with `struct_size` and `version`, which C alone has.
macro_rules! mirror {
    (@convert $field:ident) => {
        $field
    };
    (@convert $field:ident, $convert:expr) => {
        ($convert)($field)
    };
    (@to_c $rust:ident, $c:ident, [$($head:ident: $head_value:expr),*] {
        $($field:ident $(: $to_c:expr)?),* $(,)?
    }) => {
        impl From<$rust> for $c {
            fn from(r: $rust) -> Self {
                let $rust { $($field),* } = r;
                Self {
                    $($head: $head_value,)*
                    $($field: mirror!(@convert $field $(, $to_c)?)),*
                }
            }
        }
    };
    (@both $rust:ident, $c:ident, [$($head:ident: $head_value:expr),*] {
        $($field:ident $(: $to_c:expr, $to_rust:expr)?),* $(,)?
    }) => {
        mirror!(@to_c $rust, $c, [$($head: $head_value),*] { $($field $(: $to_c)?),* });
        impl From<$c> for $rust {
            fn from(c: $c) -> Self {
                let $c { $($head: _,)* $($field),* } = c;
                Self { $($field: mirror!(@convert $field $(, $to_rust)?)),* }
            }
        }
    };
    ($rust:ident <=> versioned $c:ident { $($fields:tt)* }) => {
        mirror!(@both $rust, $c, [
            struct_size: size_of::<Self>() as u32,
            version: <Self as crate::versioned::Versioned>::VERSION
        ] { $($fields)* });
    };
    ($rust:ident <=> $c:ident { $($fields:tt)* }) => {
        mirror!(@both $rust, $c, [] { $($fields)* });
    };
    ($rust:ident => $c:ident { $($fields:tt)* }) => {
        mirror!(@to_c $rust, $c, [] { $($fields)* });
    };
}

/// Version of `tendon_device_config` this library reads.
/// 2: `slew_limit_n_per_s` added (a caller of version 1 is refused at
/// open, so it never reads the longer tendon_counters either).
pub const TENDON_DEVICE_CONFIG_VERSION: u32 = 2;
/// Version of `tendon_emg_settings` this library reads.
pub const TENDON_EMG_SETTINGS_VERSION: u32 = 1;
/// Entries of `tendon_counters::rejected_by_reason` (see tendon_reject_reason_name).
pub const TENDON_REJECT_REASONS: usize = 8;
/// Entries of `tendon_counters::publishers_refused_by_reason`.
pub const TENDON_PUBLISHER_REFUSAL_REASONS: usize = 4;

const _: () = assert!(TENDON_REJECT_REASONS == device::REJECT_REASONS.len());
const _: () = assert!(TENDON_PUBLISHER_REFUSAL_REASONS == device::PUBLISHER_REFUSAL_REASONS.len());

/// What a command may say (protocol::CommandLimits).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct tendon_command_limits {
    pub actuator_min_n: f64,
    pub actuator_max_n: f64,
    /// Oldest acceptable command on the wall clock [ns] (not judged on the
    /// device's own timeline, see tendon_device_publish_at).
    pub max_age_ns: u64,
    pub max_future_ns: u64,
}

mirror!(CommandLimits <=> tendon_command_limits {
    actuator_min_n,
    actuator_max_n,
    max_age_ns,
    max_future_ns,
});

/// How the device samples and how strict it is with its controller
/// (device::LinkConfig). Fill it with tendon_device_config_default, then
/// change fields: `struct_size` and `version` say which layout the caller
/// was compiled against.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct tendon_device_config {
    /// sizeof(tendon_device_config) of the caller.
    pub struct_size: u32,
    /// TENDON_DEVICE_CONFIG_VERSION of the caller.
    pub version: u32,
    /// Time between two samples [ns] (1 000 000 at the protocol's 1 kHz).
    pub sample_period_ns: u64,
    /// Samples per hold period; the first of each is the decision tick (10).
    pub samples_per_tick: u64,
    /// Consecutive misses after which the controller is lost (3).
    pub lost_after_misses: u32,
    /// Time for the actuator to ramp from the held force to zero once lost [ns].
    pub ramp_ns: u64,
    pub command_limits: tendon_command_limits,
    /// How fast the force handed to the actuator may grow away from zero
    /// [N/s] (50000; a fall is never limited); INFINITY turns it off.
    pub slew_limit_n_per_s: f64,
}

mirror!(LinkConfig <=> versioned tendon_device_config {
    sample_period_ns,
    samples_per_tick,
    lost_after_misses,
    ramp_ns,
    command_limits: tendon_command_limits::from, CommandLimits::from,
    slew_limit_n_per_s,
});

impl tendon_device_config {
    /// The Rust config, or the first field that cannot be one and why
    /// (device::LinkConfig::check, the rule every binding applies).
    pub fn to_link_config(&self) -> Result<LinkConfig, LinkConfigError> {
        let config = LinkConfig::from(*self);
        config.check()?;
        Ok(config)
    }
}

/// What the link counted since it opened (device::LinkCounters).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct tendon_counters {
    pub samples_published: u64,
    pub publish_failures: u64,
    pub decision_ticks: u64,
    pub ticks_on_time: u64,
    pub ticks_before_controller: u64,
    pub misses: u64,
    /// Misses whose command did arrive, after the deadline (and was held).
    pub late_commands: u64,
    pub commands_received: u64,
    /// Commands rejected or refused, by tendon_reject_reason_name(i).
    pub commands_rejected: u64,
    pub rejected_by_reason: [u64; TENDON_REJECT_REASONS],
    pub commands_refused: u64,
    pub commands_out_of_order: u64,
    pub commands_wrong_tick: u64,
    pub receive_errors: u64,
    /// Commands dropped unread because their publisher was refused.
    pub commands_unauthorized: u64,
    /// Command publishers refused, by tendon_publisher_refusal_reason_name(i).
    pub publishers_refused: u64,
    pub publishers_refused_by_reason: [u64; TENDON_PUBLISHER_REFUSAL_REASONS],
    /// Smallest commanded force so far [N]; NaN before the first command.
    pub command_force_min_n: f64,
    /// Largest commanded force so far [N]; NaN before the first command.
    pub command_force_max_n: f64,
    pub controller_lost_events: u64,
    pub controller_resumed_events: u64,
    /// Events the caller did not collect before the queue filled.
    pub events_dropped: u64,
    /// Samples whose force the slew limit held below the one asked for.
    pub slew_limited_samples: u64,
    /// Episodes of the slew limit (each began with TENDON_EVENT_SLEW_LIMITED).
    pub slew_limit_events: u64,
}

/// C has no Option: NaN stands for "none yet".
fn nan_if_none(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

mirror!(LinkCounters => tendon_counters {
    samples_published,
    publish_failures,
    decision_ticks,
    ticks_on_time,
    ticks_before_controller,
    misses,
    late_commands,
    commands_received,
    commands_rejected,
    rejected_by_reason,
    commands_refused,
    commands_out_of_order,
    commands_wrong_tick,
    receive_errors,
    commands_unauthorized,
    publishers_refused,
    publishers_refused_by_reason,
    command_force_min_n: nan_if_none,
    command_force_max_n: nan_if_none,
    controller_lost_events,
    controller_resumed_events,
    events_dropped,
    slew_limited_samples,
    slew_limit_events,
});

/// Which of device::LinkStatus's variants.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum tendon_link_state {
    /// No controller has answered yet: zero is applied.
    TENDON_LINK_WAITING_FOR_CONTROLLER = 0,
    /// Commands arrive; the newest is held.
    TENDON_LINK_ACTIVE = 1,
    /// Too many misses: the actuator ramps to zero (`at_zero` once there).
    TENDON_LINK_LOST = 2,
}

/// The device's view of its controller (device::LinkStatus).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct tendon_link_status {
    pub state: tendon_link_state,
    /// TENDON_LINK_LOST only: the ramp has reached zero.
    pub at_zero: bool,
}

impl From<LinkStatus> for tendon_link_status {
    fn from(s: LinkStatus) -> Self {
        use tendon_link_state::*;
        let (state, at_zero) = match s {
            LinkStatus::WaitingForController => (TENDON_LINK_WAITING_FOR_CONTROLLER, false),
            LinkStatus::Active => (TENDON_LINK_ACTIVE, false),
            LinkStatus::Lost { at_zero } => (TENDON_LINK_LOST, at_zero),
        };
        Self { state, at_zero }
    }
}

/// Which of device::Event's variants.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum tendon_event_kind {
    /// The first command of the session arrived (`seq`, `wall_ns`).
    TENDON_EVENT_FIRST_COMMAND = 0,
    /// Too many consecutive misses: ramping to zero (`first_missed`,
    /// `force_n` the force ramped from, `plant_ns`, `wall_ns`).
    TENDON_EVENT_LOST = 1,
    /// The ramp reached zero (`plant_ns`, `wall_ns`).
    TENDON_EVENT_REACHED_ZERO = 2,
    /// Fresh commands again after a loss (`seq`, `plant_ns`, `wall_ns`).
    TENDON_EVENT_REGAINED = 3,
    /// The force asked for grows faster than the slew limit: less is
    /// handed until it catches up (`force_n` the force asked for,
    /// `plant_ns`, `wall_ns`).
    TENDON_EVENT_SLEW_LIMITED = 4,
}

/// What changed in the device's view of its controller (device::Event).
/// The fields a kind does not carry are zero.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct tendon_event {
    pub kind: tendon_event_kind,
    pub seq: u64,
    pub first_missed: Tick,
    pub force_n: f64,
    /// On the device timeline [ns].
    pub plant_ns: u64,
    /// On CLOCK_MONOTONIC [ns].
    pub wall_ns: u64,
}

impl From<Event> for tendon_event {
    fn from(e: Event) -> Self {
        use tendon_event_kind::*;
        let none = Self {
            kind: TENDON_EVENT_FIRST_COMMAND,
            seq: 0,
            first_missed: Tick {
                index: 0,
                seq: 0,
                intended_ns: 0,
                plant_late: false,
            },
            force_n: 0.0,
            plant_ns: 0,
            wall_ns: 0,
        };
        match e {
            Event::FirstCommand { seq, wall_ns } => Self {
                kind: TENDON_EVENT_FIRST_COMMAND,
                seq,
                wall_ns,
                ..none
            },
            Event::Lost {
                first_missed,
                force_n,
                plant_ns,
                wall_ns,
            } => Self {
                kind: TENDON_EVENT_LOST,
                first_missed,
                force_n,
                plant_ns,
                wall_ns,
                ..none
            },
            Event::ReachedZero { plant_ns, wall_ns } => Self {
                kind: TENDON_EVENT_REACHED_ZERO,
                plant_ns,
                wall_ns,
                ..none
            },
            Event::Regained {
                seq,
                plant_ns,
                wall_ns,
            } => Self {
                kind: TENDON_EVENT_REGAINED,
                seq,
                plant_ns,
                wall_ns,
                ..none
            },
            Event::SlewLimited {
                commanded_n,
                plant_ns,
                wall_ns,
            } => Self {
                kind: TENDON_EVENT_SLEW_LIMITED,
                force_n: commanded_n,
                plant_ns,
                wall_ns,
                ..none
            },
        }
    }
}

/// The EMG envelope's settings (device::emg::EnvelopeSettings). Fill it
/// with tendon_emg_settings_default, then change fields.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct tendon_emg_settings {
    /// sizeof(tendon_emg_settings) of the caller.
    pub struct_size: u32,
    /// TENDON_EMG_SETTINGS_VERSION of the caller.
    pub version: u32,
    /// Cut-off of the order-4 Butterworth high-pass [Hz] (20).
    pub high_pass_hz: f64,
    /// Cut-off of the order-2 Butterworth low-pass of the rectified signal [Hz] (6).
    pub low_pass_hz: f64,
    /// Envelope of a maximal voluntary contraction [mV] (0.798).
    pub mvc_mv: f64,
}

mirror!(EnvelopeSettings <=> versioned tendon_emg_settings {
    high_pass_hz,
    low_pass_hz,
    mvc_mv,
});
