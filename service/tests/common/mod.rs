//! The controller the service's tests compare tendond with, built once.

use control::{Controller, ControllerConfig, ControllerKind};
use model::{HalfSine, Params};

/// A controller of `kind` with the default configuration, believing the
/// reference person hopping at A = 1, T = 0.4 s: what the tests' daemons run.
pub fn default_controller(kind: ControllerKind) -> Controller {
    Controller::new(
        kind,
        &ControllerConfig::default(),
        &Params::default(),
        HalfSine::new(1.0, 0.4),
    )
    .expect("the defaults are valid")
}
