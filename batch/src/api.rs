//! The FMU's library, opened with libloading, and the FMI 2.0 functions a batch calls.
//!
//! A library stays loaded for the life of the process once a batch has opened it (one
//! `dlopen` per path, shared by every batch and thread), as fmpy keeps the library of
//! a sweep's runner loaded: a batch then costs no load or unload.

use fmi_sys::fmi2::*;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// The FMI 2.0 Co-Simulation functions a batch uses, looked up in the FMU's library,
/// which stays loaded as long as this lives.
pub struct Api {
    _lib: libloading::Library,
    pub instantiate: unsafe extern "C" fn(
        fmi2String,
        fmi2Type,
        fmi2String,
        fmi2String,
        *const fmi2CallbackFunctions,
        fmi2Boolean,
        fmi2Boolean,
    ) -> fmi2Component,
    pub free_instance: unsafe extern "C" fn(fmi2Component),
    pub setup_experiment: unsafe extern "C" fn(
        fmi2Component,
        fmi2Boolean,
        fmi2Real,
        fmi2Real,
        fmi2Boolean,
        fmi2Real,
    ) -> fmi2Status,
    pub enter_initialization_mode: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub exit_initialization_mode: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub reset: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub set_real: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2Real,
    ) -> fmi2Status,
    pub set_integer: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2Integer,
    ) -> fmi2Status,
    pub set_boolean: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2Boolean,
    ) -> fmi2Status,
    pub get_real: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *mut fmi2Real,
    ) -> fmi2Status,
    pub get_integer: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *mut fmi2Integer,
    ) -> fmi2Status,
    pub get_boolean: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *mut fmi2Boolean,
    ) -> fmi2Status,
    pub set_real_input_derivatives: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2Integer,
        *const fmi2Real,
    ) -> fmi2Status,
    pub do_step: unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status,
}

/// Looks up `symbol` (NUL-terminated) as a function of type `T` (fmi-sys's
/// `fmi2...TYPE`, an `Option` of the function pointer).
fn function<T: Copy>(lib: &libloading::Library, symbol: &[u8]) -> Result<T, String> {
    let name = String::from_utf8_lossy(&symbol[..symbol.len() - 1]).into_owned();
    // SAFETY: `T` is fmi-sys's type of the function `symbol` names, generated from the
    // FMI 2.0 header, which is the signature every FMI 2.0 binary exports it with.
    let f = unsafe { lib.get::<T>(symbol) }.map_err(|e| format!("{name} is not exported: {e}"))?;
    Ok(*f)
}

macro_rules! need {
    ($lib:expr, $type:ty, $symbol:literal) => {
        function::<$type>(&$lib, concat!($symbol, "\0").as_bytes())?
            .ok_or_else(|| format!("{} is a null symbol", $symbol))?
    };
}

impl Api {
    /// Loads the library at `path` (an FMU's `binaries/<platform>/<model>.so`) and
    /// looks up the functions.
    pub fn open(path: &Path) -> Result<Self, String> {
        // SAFETY: loading runs the library's initializers; an FMU's binary is a plain
        // shared library whose initializers (if any) have no preconditions. Loading a
        // library that is not an FMU is the caller's choice, as in any importer.
        let lib = unsafe { libloading::Library::new(path) }
            .map_err(|e| format!("cannot load {}: {e}", path.display()))?;
        Ok(Self {
            instantiate: need!(lib, fmi2InstantiateTYPE, "fmi2Instantiate"),
            free_instance: need!(lib, fmi2FreeInstanceTYPE, "fmi2FreeInstance"),
            setup_experiment: need!(lib, fmi2SetupExperimentTYPE, "fmi2SetupExperiment"),
            enter_initialization_mode: need!(
                lib,
                fmi2EnterInitializationModeTYPE,
                "fmi2EnterInitializationMode"
            ),
            exit_initialization_mode: need!(
                lib,
                fmi2ExitInitializationModeTYPE,
                "fmi2ExitInitializationMode"
            ),
            reset: need!(lib, fmi2ResetTYPE, "fmi2Reset"),
            set_real: need!(lib, fmi2SetRealTYPE, "fmi2SetReal"),
            set_integer: need!(lib, fmi2SetIntegerTYPE, "fmi2SetInteger"),
            set_boolean: need!(lib, fmi2SetBooleanTYPE, "fmi2SetBoolean"),
            get_real: need!(lib, fmi2GetRealTYPE, "fmi2GetReal"),
            get_integer: need!(lib, fmi2GetIntegerTYPE, "fmi2GetInteger"),
            get_boolean: need!(lib, fmi2GetBooleanTYPE, "fmi2GetBoolean"),
            set_real_input_derivatives: need!(
                lib,
                fmi2SetRealInputDerivativesTYPE,
                "fmi2SetRealInputDerivatives"
            ),
            do_step: need!(lib, fmi2DoStepTYPE, "fmi2DoStep"),
            _lib: lib,
        })
    }

    /// The library at `path`, opened once per process and shared.
    pub fn shared(path: &Path) -> Result<Arc<Self>, String> {
        static OPEN: Mutex<Vec<(PathBuf, Arc<Api>)>> = Mutex::new(Vec::new());
        let mut open = OPEN.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, api)) = open.iter().find(|(p, _)| p == path) {
            return Ok(Arc::clone(api));
        }
        let api = Arc::new(Self::open(path)?);
        open.push((path.to_path_buf(), Arc::clone(&api)));
        Ok(api)
    }
}
