//! The one place where the controller's mode becomes the wire's: control
//! stays free of the protocol, protocol free of the controller, and a new
//! mode on either side fails to compile here until both agree.

use control::Mode;
use protocol::CommandMode;

/// The [`CommandMode`] that tendond publishes for an update that ended in `mode`.
pub fn command_mode(mode: Mode) -> CommandMode {
    match mode {
        Mode::Idle => CommandMode::Idle,
        Mode::Assisting => CommandMode::Assisting,
        Mode::Degraded => CommandMode::Degraded,
        Mode::FallbackShiftedPlan => CommandMode::FallbackShiftedPlan,
        Mode::FallbackPd => CommandMode::FallbackPd,
        Mode::FallbackZero => CommandMode::FallbackZero,
    }
}

/// The status byte of that [`CommandMode`].
pub fn status_byte(mode: Mode) -> u8 {
    u8::from(command_mode(mode))
}
