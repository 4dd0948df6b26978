//! QzsIsolator: an impact and vibration isolator with quasi-zero stiffness and
//! displacement-dependent Coulomb friction, packaged as an FMI 2.0 Co-Simulation FMU.
//!
//! Three layers, each usable on its own:
//! - [`model`]: forces, friction law, friction modes and event functions (pure physics);
//! - [`solver`]: adaptive Dormand-Prince integration (DOPRI5, DOP853), dense output, root finding;
//! - [`simulation`]: the two joined into a running simulation with located events;
//!
//! and the FMI 2.0 C API on top (module `fmi`), which holds no physics.

pub mod fmi;
pub mod model;
pub mod persist;
pub mod scenarios;
pub mod simulation;
pub mod solver;
pub mod text;

pub use model::Parameters;
pub use simulation::{Outputs, Simulation, SimulationError};
