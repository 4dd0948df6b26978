//! Solver layer: adaptive explicit Runge-Kutta integration with dense output, and
//! event location on the dense output. It knows nothing about the isolator: the
//! caller supplies the right-hand side and the event functions.

pub mod dopri5;
pub mod roots;

pub use dopri5::{Dopri5, SolverStats, StepError};
