//! What a command's `status` byte says: the controller's mode for that
//! update. The wire keeps a plain `u8` ([`crate::ActuatorCommand::status`],
//! [`crate::ServiceStatus::last_mode`]); a receiver turns it into
//! [`CommandMode`] with `TryFrom<u8>`, never by reading the enum out of
//! shared memory, where a hostile byte outside the variants would be
//! undefined behaviour.

/// The controller's mode as the wire carries it. tendond maps its
/// controller's outcome onto it in one place (the `wire` crate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[repr(u8)]
pub enum CommandMode {
    /// Prediction below the threshold: no assistance (or releasing it).
    #[default]
    Idle = 0,
    /// Triggered and solved.
    Assisting = 1,
    /// Triggered and solved, but the plan predicts the bound cannot be met.
    Degraded = 2,
    /// The solver failed: the previous plan, shifted by one period.
    FallbackShiftedPlan = 3,
    /// The solver failed with no plan left: the predictive PD.
    FallbackPd = 4,
    /// Nothing usable: zero.
    FallbackZero = 5,
}

/// A status byte that names no [`CommandMode`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("unknown command mode {0}")]
pub struct UnknownMode(pub u8);

impl CommandMode {
    /// Every mode, in wire order.
    pub const ALL: [CommandMode; 6] = [
        CommandMode::Idle,
        CommandMode::Assisting,
        CommandMode::Degraded,
        CommandMode::FallbackShiftedPlan,
        CommandMode::FallbackPd,
        CommandMode::FallbackZero,
    ];

    /// The name status, watch and telemetry print.
    pub fn as_str(self) -> &'static str {
        match self {
            CommandMode::Idle => "idle",
            CommandMode::Assisting => "assisting",
            CommandMode::Degraded => "degraded",
            CommandMode::FallbackShiftedPlan => "fallback-shifted-plan",
            CommandMode::FallbackPd => "fallback-pd",
            CommandMode::FallbackZero => "fallback-zero",
        }
    }

    /// The name of a status byte as read from the wire, `None` if unknown.
    pub fn name_of(status: u8) -> Option<&'static str> {
        CommandMode::try_from(status).ok().map(CommandMode::as_str)
    }
}

impl From<CommandMode> for u8 {
    fn from(mode: CommandMode) -> u8 {
        mode as u8
    }
}

impl TryFrom<u8> for CommandMode {
    type Error = UnknownMode;

    fn try_from(status: u8) -> Result<Self, UnknownMode> {
        CommandMode::ALL
            .get(usize::from(status))
            .copied()
            .ok_or(UnknownMode(status))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_mode_round_trips_through_its_byte_and_nothing_else_is_a_mode() {
        for mode in CommandMode::ALL {
            assert_eq!(CommandMode::try_from(u8::from(mode)), Ok(mode));
        }
        for status in 6..=u8::MAX {
            assert_eq!(CommandMode::try_from(status), Err(UnknownMode(status)));
        }
    }

    #[test]
    fn the_wire_values_are_those_of_the_header() {
        // protocol/include/tendon_protocol.h documents these numbers.
        assert_eq!(u8::from(CommandMode::Idle), 0);
        assert_eq!(u8::from(CommandMode::Assisting), 1);
        assert_eq!(u8::from(CommandMode::Degraded), 2);
        assert_eq!(u8::from(CommandMode::FallbackShiftedPlan), 3);
        assert_eq!(u8::from(CommandMode::FallbackPd), 4);
        assert_eq!(u8::from(CommandMode::FallbackZero), 5);
        assert_eq!(CommandMode::name_of(4), Some("fallback-pd"));
        assert_eq!(CommandMode::name_of(9), None);
    }
}
