//! The FMU's FMI 2.0 C API as a host loads it, the one loader of the tests
//! (`tests/common`, `tests/no_allocation.rs`), the examples (`fmu_native_loop`,
//! `sweep`, `lifecycle_stress`) and `benches/fmu_c_api.rs`, each of which includes
//! it with `#[path]` (it is not an example itself):
//!
//! - where the library is: [`release_library`] (`./build-fmu`'s, or `QZS_FMU_LIB`)
//!   and [`cargo_library`] (the cdylib cargo built next to the running executable);
//! - [`Api`]: the library opened with libloading and its 34 mandatory functions;
//! - [`callbacks`], the callbacks a host passes to `fmi2Instantiate`;
//! - [`Instance`], a small safe wrapper of one Co-Simulation instance for the
//!   simulation loops of the examples and benches.
#![allow(dead_code)] // each user takes a different part

use fmi_sys::fmi2::*;
use std::ffi::{CStr, CString};
use std::path::{Path, PathBuf};

/// The environment variable naming the library to load instead of the default one.
pub const LIBRARY_VAR: &str = "QZS_FMU_LIB";

/// Where `./build-fmu` puts the release library of the FMU.
pub const RELEASE_LIBRARY: &str = "target/fmu/QzsIsolator/binaries/linux64/QzsIsolator.so";

/// The cdylib cargo builds into `target/<profile>/`.
pub const CARGO_LIBRARY: &str = "libqzs_isolator.so";

/// The library named by `QZS_FMU_LIB`, if it is set.
pub fn library_from_env() -> Option<PathBuf> {
    std::env::var_os(LIBRARY_VAR).map(PathBuf::from)
}

/// The library of the examples and benches: `QZS_FMU_LIB`, else [`RELEASE_LIBRARY`]
/// under the crate root.
pub fn release_library() -> PathBuf {
    library_from_env()
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(RELEASE_LIBRARY))
}

/// The cdylib cargo built for the running test or example: [`CARGO_LIBRARY`] in the
/// executable's directory or in the one above it (`target/<profile>/`, seen from
/// `deps/` or `examples/`), the first that exists.
pub fn cargo_library() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let dir = exe.parent()?;
    [Some(dir), dir.parent()]
        .into_iter()
        .flatten()
        .map(|d| d.join(CARGO_LIBRARY))
        .find(|p| p.exists())
}

/// Value reference of the variable called `name` (from the compiled variable table,
/// the one source of modelDescription.xml).
pub fn vr(name: &str) -> u32 {
    qzs_isolator::fmi::variables::VARIABLES
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .value_reference
}

pub const OK: fmi2Status = fmi2Status_fmi2OK;

/// Defines [`Api`] with one field per function, [`MANDATORY_FUNCTIONS`] and
/// [`Api::open`], which looks every one of them up.
macro_rules! fmi2_api {
    ($($field:ident: $type:ident = $symbol:literal,)*) => {
        /// The FMU's functions, looked up in its library, which stays loaded as long as
        /// this lives.
        pub struct Api {
            _lib: libloading::Library,
            $(#[doc = concat!("`", $symbol, "`")] pub $field: $type,)*
        }

        /// The FMI 2.0 functions of Co-Simulation and Model Exchange (44).
        pub const MANDATORY_FUNCTIONS: [&str; 44] = [$($symbol),*];

        impl Api {
            /// Loads the library at `path` and looks up every mandatory function.
            pub fn open(path: &Path) -> Result<Self, String> {
                // SAFETY: the FMU's library; its initializers are Rust's and have no
                // preconditions.
                let lib = unsafe { libloading::Library::new(path) }
                    .map_err(|e| format!("cannot load {}: {e}", path.display()))?;
                Ok(Self {
                    $($field: {
                        // SAFETY: the FMU exports the symbol with the signature of the
                        // FMI 2.0 header, fmi-sys's type of the field (the library checks
                        // its exports against those types at compile time).
                        let s = unsafe { lib.get::<$type>(concat!($symbol, "\0").as_bytes()) }
                            .map_err(|e| format!("{} is not exported: {e}", $symbol))?;
                        *s
                    },)*
                    _lib: lib,
                })
            }
        }
    };
}

fmi2_api! {
    get_types_platform: fmi2GetTypesPlatformTYPE = "fmi2GetTypesPlatform",
    get_version: fmi2GetVersionTYPE = "fmi2GetVersion",
    set_debug_logging: fmi2SetDebugLoggingTYPE = "fmi2SetDebugLogging",
    instantiate: fmi2InstantiateTYPE = "fmi2Instantiate",
    free_instance: fmi2FreeInstanceTYPE = "fmi2FreeInstance",
    setup_experiment: fmi2SetupExperimentTYPE = "fmi2SetupExperiment",
    enter_initialization_mode: fmi2EnterInitializationModeTYPE = "fmi2EnterInitializationMode",
    exit_initialization_mode: fmi2ExitInitializationModeTYPE = "fmi2ExitInitializationMode",
    terminate: fmi2TerminateTYPE = "fmi2Terminate",
    reset: fmi2ResetTYPE = "fmi2Reset",
    get_real: fmi2GetRealTYPE = "fmi2GetReal",
    get_integer: fmi2GetIntegerTYPE = "fmi2GetInteger",
    get_boolean: fmi2GetBooleanTYPE = "fmi2GetBoolean",
    get_string: fmi2GetStringTYPE = "fmi2GetString",
    set_real: fmi2SetRealTYPE = "fmi2SetReal",
    set_integer: fmi2SetIntegerTYPE = "fmi2SetInteger",
    set_boolean: fmi2SetBooleanTYPE = "fmi2SetBoolean",
    set_string: fmi2SetStringTYPE = "fmi2SetString",
    get_fmu_state: fmi2GetFMUstateTYPE = "fmi2GetFMUstate",
    set_fmu_state: fmi2SetFMUstateTYPE = "fmi2SetFMUstate",
    free_fmu_state: fmi2FreeFMUstateTYPE = "fmi2FreeFMUstate",
    serialized_fmu_state_size: fmi2SerializedFMUstateSizeTYPE = "fmi2SerializedFMUstateSize",
    serialize_fmu_state: fmi2SerializeFMUstateTYPE = "fmi2SerializeFMUstate",
    de_serialize_fmu_state: fmi2DeSerializeFMUstateTYPE = "fmi2DeSerializeFMUstate",
    get_directional_derivative: fmi2GetDirectionalDerivativeTYPE = "fmi2GetDirectionalDerivative",
    set_real_input_derivatives: fmi2SetRealInputDerivativesTYPE = "fmi2SetRealInputDerivatives",
    get_real_output_derivatives: fmi2GetRealOutputDerivativesTYPE = "fmi2GetRealOutputDerivatives",
    do_step: fmi2DoStepTYPE = "fmi2DoStep",
    cancel_step: fmi2CancelStepTYPE = "fmi2CancelStep",
    get_status: fmi2GetStatusTYPE = "fmi2GetStatus",
    get_real_status: fmi2GetRealStatusTYPE = "fmi2GetRealStatus",
    get_integer_status: fmi2GetIntegerStatusTYPE = "fmi2GetIntegerStatus",
    get_boolean_status: fmi2GetBooleanStatusTYPE = "fmi2GetBooleanStatus",
    get_string_status: fmi2GetStringStatusTYPE = "fmi2GetStringStatus",
    enter_event_mode: fmi2EnterEventModeTYPE = "fmi2EnterEventMode",
    new_discrete_states: fmi2NewDiscreteStatesTYPE = "fmi2NewDiscreteStates",
    enter_continuous_time_mode: fmi2EnterContinuousTimeModeTYPE = "fmi2EnterContinuousTimeMode",
    completed_integrator_step: fmi2CompletedIntegratorStepTYPE = "fmi2CompletedIntegratorStep",
    set_time: fmi2SetTimeTYPE = "fmi2SetTime",
    set_continuous_states: fmi2SetContinuousStatesTYPE = "fmi2SetContinuousStates",
    get_derivatives: fmi2GetDerivativesTYPE = "fmi2GetDerivatives",
    get_event_indicators: fmi2GetEventIndicatorsTYPE = "fmi2GetEventIndicators",
    get_continuous_states: fmi2GetContinuousStatesTYPE = "fmi2GetContinuousStates",
    get_nominals_of_continuous_states: fmi2GetNominalsOfContinuousStatesTYPE = "fmi2GetNominalsOfContinuousStates",
}

impl Api {
    /// The library of the examples and benches, [`release_library`].
    pub fn open_release() -> Result<Self, String> {
        Self::open(&release_library()).map_err(|e| format!("{e} (run ./build-fmu first)"))
    }
}

/// The callbacks a host passes to `fmi2Instantiate`: fmi-sys's C logger, which
/// formats the variadic message and hands it to the `log` crate (the test harness
/// captures it; where no logger is installed, messages are made and dropped, as in a
/// quiet host). No memory callbacks, no step-finished callback.
pub fn callbacks() -> fmi2CallbackFunctions {
    fmi2CallbackFunctions {
        logger: Some(fmi_sys::fmi2::logger::callback_logger_handler),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    }
}

/// A Co-Simulation instance, freed on drop. One thread at a time (FMI rule); it may
/// move between threads.
pub struct Instance<'a> {
    api: &'a Api,
    c: fmi2Component,
}

// SAFETY: an FMI instance may be used from any one thread at a time.
unsafe impl Send for Instance<'_> {}

impl<'a> Instance<'a> {
    /// `fmi2Instantiate` of a Co-Simulation instance with debug logging off.
    pub fn new(api: &'a Api, name: &str) -> Self {
        let name = CString::new(name).expect("no NUL in the name");
        let guid = CString::new(qzs_isolator::fmi::model_description::guid()).expect("GUID");
        let callbacks = callbacks();
        let resources: &CStr = c"file:///tmp";
        // SAFETY: valid NUL-terminated strings and callbacks for the duration of the
        // call; the FMU copies what it keeps.
        let c = unsafe {
            (api.instantiate.expect("loaded"))(
                name.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                resources.as_ptr(),
                &callbacks,
                0,
                0,
            )
        };
        assert!(!c.is_null(), "fmi2Instantiate returned NULL");
        Self { api, c }
    }

    /// `fmi2SetupExperiment(tolerance, start, stop)`, then enter and exit
    /// initialization mode (after [`Instance::set_reals`] of the parameters, if any).
    pub fn setup(&mut self, tolerance: f64, start: f64, stop: Option<f64>) {
        // SAFETY: a live instance.
        let s = unsafe {
            (self.api.setup_experiment.expect("loaded"))(
                self.c,
                1,
                tolerance,
                start,
                i32::from(stop.is_some()),
                stop.unwrap_or(0.0),
            )
        };
        assert_eq!(s, OK, "fmi2SetupExperiment");
    }

    pub fn initialize(&mut self) {
        // SAFETY: a live instance.
        unsafe {
            assert_eq!(
                (self.api.enter_initialization_mode.expect("loaded"))(self.c),
                OK
            );
            assert_eq!(
                (self.api.exit_initialization_mode.expect("loaded"))(self.c),
                OK
            );
        }
    }

    #[inline]
    pub fn do_step(&mut self, t: f64, h: f64) -> fmi2Status {
        // SAFETY: a live instance.
        unsafe { (self.api.do_step.expect("loaded"))(self.c, t, h, 1) }
    }

    #[inline]
    pub fn get_reals(&self, vrs: &[u32], values: &mut [f64]) -> fmi2Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: `vrs.len()` value references and room for as many values.
        unsafe {
            (self.api.get_real.expect("loaded"))(
                self.c,
                vrs.as_ptr(),
                vrs.len(),
                values.as_mut_ptr(),
            )
        }
    }

    pub fn set_reals(&mut self, vrs: &[u32], values: &[f64]) {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: `vrs.len()` value references and as many values.
        let s = unsafe {
            (self.api.set_real.expect("loaded"))(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        assert_eq!(s, OK, "fmi2SetReal");
    }

    pub fn get_boolean(&self, vr: u32) -> bool {
        let mut value = 0;
        // SAFETY: one value reference, room for one value.
        let s = unsafe { (self.api.get_boolean.expect("loaded"))(self.c, &vr, 1, &mut value) };
        assert_eq!(s, OK, "fmi2GetBoolean");
        value != 0
    }

    pub fn terminate(&mut self) {
        // SAFETY: a live instance.
        assert_eq!(unsafe { (self.api.terminate.expect("loaded"))(self.c) }, OK);
    }

    /// `fmi2Reset`: back to the instantiated state with the start values.
    pub fn reset(&mut self) {
        // SAFETY: a live instance.
        assert_eq!(unsafe { (self.api.reset.expect("loaded"))(self.c) }, OK);
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        // SAFETY: freed once, here.
        unsafe { (self.api.free_instance.expect("loaded"))(self.c) };
    }
}
