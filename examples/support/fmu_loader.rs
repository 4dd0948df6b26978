//! A minimal host of the built FMU binary for the benchmarks and examples: loads
//! `QzsIsolator.so` with libloading and drives its raw FMI 2.0 C API, as a native
//! co-simulation master does. Included with `#[path]` by `benches/fmu_c_api.rs`,
//! `examples/fmu_native_loop.rs` and `examples/sweep.rs` (not an example itself).
#![allow(dead_code)] // each user takes a different part

use fmi_sys::fmi2::*;
use std::ffi::{CStr, CString};
use std::path::PathBuf;

/// Where `./build-fmu` puts the release library of the FMU.
pub const RELEASE_LIBRARY: &str = "target/fmu/QzsIsolator/binaries/linux64/QzsIsolator.so";

/// The library to load: `QZS_FMU_LIB`, else [`RELEASE_LIBRARY`] under the crate root.
pub fn library_path() -> PathBuf {
    std::env::var_os("QZS_FMU_LIB").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(RELEASE_LIBRARY),
        PathBuf::from,
    )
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

/// The functions of the FMU that a simulation loop needs.
pub struct Fmu {
    _lib: libloading::Library,
    instantiate: fmi2InstantiateTYPE,
    free_instance: fmi2FreeInstanceTYPE,
    setup_experiment: fmi2SetupExperimentTYPE,
    enter_initialization_mode: fmi2EnterInitializationModeTYPE,
    exit_initialization_mode: fmi2ExitInitializationModeTYPE,
    terminate: fmi2TerminateTYPE,
    reset: fmi2ResetTYPE,
    get_real: fmi2GetRealTYPE,
    set_real: fmi2SetRealTYPE,
    get_boolean: fmi2GetBooleanTYPE,
    do_step: fmi2DoStepTYPE,
}

macro_rules! symbol {
    ($lib:expr, $name:literal) => {{
        // SAFETY: the FMU exports the symbol with the signature of the FMI 2.0 header.
        let s = unsafe { $lib.get(concat!($name, "\0").as_bytes()) }
            .map_err(|e| format!("{} is not exported: {e}", $name))?;
        *s
    }};
}

impl Fmu {
    /// Loads the library at [`library_path`].
    pub fn load() -> Result<Self, String> {
        let path = library_path();
        // SAFETY: the FMU's library; its initializers are Rust's and have no
        // preconditions.
        let lib = unsafe { libloading::Library::new(&path) }.map_err(|e| {
            format!(
                "cannot load {}: {e} (run ./build-fmu first)",
                path.display()
            )
        })?;
        Ok(Self {
            instantiate: symbol!(lib, "fmi2Instantiate"),
            free_instance: symbol!(lib, "fmi2FreeInstance"),
            setup_experiment: symbol!(lib, "fmi2SetupExperiment"),
            enter_initialization_mode: symbol!(lib, "fmi2EnterInitializationMode"),
            exit_initialization_mode: symbol!(lib, "fmi2ExitInitializationMode"),
            terminate: symbol!(lib, "fmi2Terminate"),
            reset: symbol!(lib, "fmi2Reset"),
            get_real: symbol!(lib, "fmi2GetReal"),
            set_real: symbol!(lib, "fmi2SetReal"),
            get_boolean: symbol!(lib, "fmi2GetBoolean"),
            do_step: symbol!(lib, "fmi2DoStep"),
            _lib: lib,
        })
    }
}

/// The callbacks: fmi-sys's C logger, which formats the message and hands it to the
/// `log` crate (no logger is installed here, so messages are dropped after that).
fn callbacks() -> fmi2CallbackFunctions {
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
    fmu: &'a Fmu,
    c: fmi2Component,
}

// SAFETY: an FMI instance may be used from any one thread at a time.
unsafe impl Send for Instance<'_> {}

impl<'a> Instance<'a> {
    /// `fmi2Instantiate` of a Co-Simulation instance with debug logging off.
    pub fn new(fmu: &'a Fmu, name: &str) -> Self {
        let name = CString::new(name).expect("no NUL in the name");
        let guid = CString::new(qzs_isolator::fmi::model_description::GUID).expect("GUID");
        let callbacks = callbacks();
        let resources: &CStr = c"file:///tmp";
        // SAFETY: valid NUL-terminated strings and callbacks for the duration of the
        // call; the FMU copies what it keeps.
        let c = unsafe {
            (fmu.instantiate.expect("loaded"))(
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
        Self { fmu, c }
    }

    /// `fmi2SetupExperiment(tolerance, start, stop)`, then enter and exit
    /// initialization mode (after [`Instance::set_reals`] of the parameters, if any).
    pub fn setup(&mut self, tolerance: f64, start: f64, stop: Option<f64>) {
        // SAFETY: a live instance.
        let s = unsafe {
            (self.fmu.setup_experiment.expect("loaded"))(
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
                (self.fmu.enter_initialization_mode.expect("loaded"))(self.c),
                OK
            );
            assert_eq!(
                (self.fmu.exit_initialization_mode.expect("loaded"))(self.c),
                OK
            );
        }
    }

    #[inline]
    pub fn do_step(&mut self, t: f64, h: f64) -> fmi2Status {
        // SAFETY: a live instance.
        unsafe { (self.fmu.do_step.expect("loaded"))(self.c, t, h, 1) }
    }

    #[inline]
    pub fn get_reals(&self, vrs: &[u32], values: &mut [f64]) -> fmi2Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: `vrs.len()` value references and room for as many values.
        unsafe {
            (self.fmu.get_real.expect("loaded"))(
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
            (self.fmu.set_real.expect("loaded"))(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr())
        };
        assert_eq!(s, OK, "fmi2SetReal");
    }

    pub fn get_boolean(&self, vr: u32) -> bool {
        let mut value = 0;
        // SAFETY: one value reference, room for one value.
        let s = unsafe { (self.fmu.get_boolean.expect("loaded"))(self.c, &vr, 1, &mut value) };
        assert_eq!(s, OK, "fmi2GetBoolean");
        value != 0
    }

    pub fn terminate(&mut self) {
        // SAFETY: a live instance.
        assert_eq!(unsafe { (self.fmu.terminate.expect("loaded"))(self.c) }, OK);
    }

    /// `fmi2Reset`: back to the instantiated state with the start values.
    pub fn reset(&mut self) {
        // SAFETY: a live instance.
        assert_eq!(unsafe { (self.fmu.reset.expect("loaded"))(self.c) }, OK);
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        // SAFETY: freed once, here.
        unsafe { (self.fmu.free_instance.expect("loaded"))(self.c) };
    }
}
