//! FMI layer: the FMI 2.0 and 3.0 C APIs (Co-Simulation and Model Exchange) on top
//! of [`crate::simulation`].
//! It holds no physics: value references, the calling-sequence state machine,
//! argument checks, logging and FMU state live here, the equations elsewhere.
//!
//! - `variables`: the variable table (names, value references, units) and accessors;
//! - `model_description`: `modelDescription.xml`, generated from that table;
//! - `state_machine`: which function may be called in which state, per interface, for
//!   both FMI versions (one table);
//! - `glue`: the one gate every call of both C glues goes through (NULL check, table,
//!   logging with the caller's function name, error and fatal states, panics), the
//!   host-array helpers, instantiation, the vector getters and the log switch;
//! - `host_array`: the rule for a host's (pointer, length) pair, shared with the batch
//!   runner's C ABI;
//! - `logging`: log categories and the host's logger;
//! - `instance`: what each function does, in safe Rust;
//! - `fmu_state`: FMU state copies and their checked serialization;
//! - `state`: the bodies of both versions' FMU-state functions (one handle type);
//! - `exports`: the FMI 2.0 `extern "C"` functions themselves (their signatures only);
//! - `status`: the status of a call, mapped to `fmi2Status` and `fmi3Status`;
//! - `fmi3`: the FMI 3.0 C API over the same instance (its glue and XML).

pub mod exports;
pub mod fmi3;
pub mod fmu_state;
pub mod glue;
pub mod host_array;
pub mod instance;
pub mod logging;
pub mod model_description;
mod state;
pub mod state_machine;
pub mod status;
pub mod variables;
