//! The closed-form musculoskeletal model of the hopping plant.
//!
//! A lumped triceps-surae musculotendon unit (a pennated Hill-type muscle with
//! parallel damping, in series with an elastic tendon) holds up half the body
//! through the foot lever, with an exoskeleton actuator in parallel. The fibre
//! velocity is explicit thanks to the paper's linearised force-velocity
//! relation (its eq. 5), so the whole model is an ODE cheap enough to predict
//! the tendon force 150 ms ahead inside a 10 ms control period.
//!
//! Pure: no I/O (a parameter file is read by the programs and parsed here), no clocks, no allocation per step.
#![forbid(unsafe_code)]

pub mod actuator;
pub mod curves;
pub mod equilibrium;
pub mod excitation;
mod expansion;
pub mod force_form;
mod force_length_table;
pub mod hop_record;
pub mod musculotendon;
pub mod params;
pub mod person;
pub mod plant;
pub mod raw_emg;
pub mod rules;
mod stability;
mod stage_near;
pub mod stepper;

pub use actuator::{Actuator, ActuatorError, ActuatorParams, ActuatorPreset};
pub use curves::{ForceVelocity, PassiveCurve, TendonCurve};
pub use excitation::{HalfSine, HopPeaks};
pub use force_form::ForceState;
pub use musculotendon::Model;
pub use num_dual::{Dual64, DualNum};
pub use params::{ParamError, Params};
pub use person::{Hop, Person, PersonConfig, PersonError, Variation};
pub use plant::{PlantOutputs, PlantState};
pub use raw_emg::{RawEmg, RawEmgConfig, RawEmgError};
pub use stepper::HoppingPlant;

/// The scalar the model's equations are written in: f64 for simulation, a dual
/// number for exact Jacobians.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}
