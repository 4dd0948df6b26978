//! Model layer: the isolator's physics as pure functions of state and parameters.
//! Nothing here knows about integration or FMI.

pub mod coupling;
pub mod dynamics;
pub mod end_stops;
pub mod friction;
pub mod indicators;
pub mod parameters;
pub mod spring;

pub use dynamics::{Event, Mode, State};
pub use friction::{FrictionPiece, KinkSite, friction_level, friction_piece};
pub use parameters::{FrictionModel, ParameterError, Parameters, SpringModel, StopLaw};
pub use spring::{restoring_force, restoring_stiffness, spring_potential};
