//! Test harness that drives the built FMU library through its raw C API
//! (libloading), as a host simulator does, and captures what it logs.
#![allow(dead_code)] // each test file uses a different part of the harness

#[path = "../../examples/support/fmi_api.rs"]
mod fmi_api;

/// The FMU's functions ([`Api::load`] below) and the callbacks a host passes:
/// fmi-sys's C logger, which formats the variadic message and forwards it to the `log`
/// crate, which the harness captures.
pub use fmi_api::{Api, callbacks};

#[allow(unused_imports)] // only tests/fmu_c_api.rs checks the list
pub use fmi_api::MANDATORY_FUNCTIONS;

use fmi_sys::fmi2::*;
use std::collections::HashMap;
use std::ffi::{CStr, CString};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};
use std::time::Duration;

pub fn guid() -> &'static str {
    qzs_isolator::fmi::model_description::guid()
}
pub const OK: fmi2Status = fmi2Status_fmi2OK;
pub const WARNING: fmi2Status = fmi2Status_fmi2Warning;
pub const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
pub const ERROR: fmi2Status = fmi2Status_fmi2Error;
pub const FATAL: fmi2Status = fmi2Status_fmi2Fatal;

/// Value references (stable, see src/fmi/variables.rs).
pub mod vr {
    pub const M: u32 = 0;
    pub const G: u32 = 1;
    pub const H: u32 = 2;
    pub const K: u32 = 3;
    pub const D: u32 = 4;
    pub const A: u32 = 5;
    pub const X0: u32 = 6;
    pub const L1: u32 = 7;
    pub const L2: u32 = 8;
    pub const C1: u32 = 9;
    pub const C2: u32 = 10;
    pub const ALPHA1: u32 = 11;
    pub const ALPHA2: u32 = 12;
    pub const C_LIN: u32 = 13;
    pub const B0: u32 = 14;
    pub const X_STAR: u32 = 15;
    pub const C_V: u32 = 16;
    pub const X_START: u32 = 17;
    pub const V_START: u32 = 18;
    pub const M_BASE: u32 = 19;
    pub const X_STROKE_MAX: u32 = 20;
    pub const X_STROKE_MIN: u32 = 21;
    pub const K_STOP: u32 = 22;
    pub const C_STOP: u32 = 23;
    pub const SPRING_MODEL: u32 = 100;
    pub const FRICTION_MODEL: u32 = 101;
    pub const START_IN_EQUILIBRIUM: u32 = 102;
    pub const END_STOPS: u32 = 103;
    pub const A_BASE: u32 = 200;
    pub const F_EXT: u32 = 201;
    pub const X: u32 = 300;
    pub const V: u32 = 301;
    pub const A_BODY: u32 = 302;
    pub const F_SPRING: u32 = 303;
    pub const F_FRICTION: u32 = 304;
    pub const F_BASE: u32 = 305;
    pub const E_DISSIPATED: u32 = 306;
    pub const X_MAX: u32 = 307;
    pub const X_MIN: u32 = 308;
    pub const A_BODY_PEAK: u32 = 309;
    pub const STUCK: u32 = 310;
    pub const A_BODY_MAX: u32 = 311;
    pub const A_BODY_MIN: u32 = 312;
    pub const F_BASE_MAX: u32 = 313;
    pub const F_BASE_MIN: u32 = 314;
    pub const SLIDING: u32 = 315;
    pub const X_BASE: u32 = 316;
    pub const V_BASE: u32 = 317;
    pub const STOP_CONTACTS: u32 = 318;
    pub const STROKE_MARGIN: u32 = 319;
    pub const IN_VALID_RANGE: u32 = 320;
    pub const T_LEFT_VALID_RANGE: u32 = 321;
    pub const T_LAST_STICK: u32 = 322;
    pub const RESIDUAL_AMPLITUDE: u32 = 323;
    pub const X_OFFSET: u32 = 324;

    /// The Real parameters, 0..=23.
    pub const REAL_PARAMETERS: [u32; 24] = [
        M,
        G,
        H,
        K,
        D,
        A,
        X0,
        L1,
        L2,
        C1,
        C2,
        ALPHA1,
        ALPHA2,
        C_LIN,
        B0,
        X_STAR,
        C_V,
        X_START,
        V_START,
        M_BASE,
        X_STROKE_MAX,
        X_STROKE_MIN,
        K_STOP,
        C_STOP,
    ];
    /// The Real outputs.
    pub const REAL_OUTPUTS: [u32; 17] = [
        X,
        V,
        A_BODY,
        F_SPRING,
        F_FRICTION,
        F_BASE,
        E_DISSIPATED,
        X_MAX,
        X_MIN,
        A_BODY_PEAK,
        X_BASE,
        V_BASE,
        STROKE_MARGIN,
        T_LEFT_VALID_RANGE,
        T_LAST_STICK,
        RESIDUAL_AMPLITUDE,
        X_OFFSET,
    ];
}

/// One captured log message.
#[derive(Debug, Clone)]
pub struct LogLine {
    pub instance: String,
    pub level: log::Level,
    pub message: String,
}

/// The captured messages, by instance name.
struct Capture(Mutex<HashMap<String, Vec<LogLine>>>);

impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, record: &log::Record) {
        let line = LogLine {
            instance: record.target().to_owned(),
            level: record.level(),
            message: record.args().to_string(),
        };
        let mut map = self.0.lock().unwrap_or_else(|e| e.into_inner());
        map.entry(line.instance.clone()).or_default().push(line);
    }
    fn flush(&self) {}
}

fn capture() -> &'static Capture {
    static CAPTURE: OnceLock<&'static Capture> = OnceLock::new();
    CAPTURE.get_or_init(|| {
        let c: &'static Capture = Box::leak(Box::new(Capture(Mutex::new(HashMap::new()))));
        let _ = log::set_logger(c);
        log::set_max_level(log::LevelFilter::Trace);
        c
    })
}

fn with_log<T>(f: impl FnOnce(&mut HashMap<String, Vec<LogLine>>) -> T) -> T {
    f(&mut capture().0.lock().unwrap_or_else(|e| e.into_inner()))
}

/// Every message logged so far by instances named `instance`.
pub fn messages_of(instance: &str) -> Vec<LogLine> {
    with_log(|m| m.get(instance).cloned().unwrap_or_default())
}

/// How many messages instances named `instance` have logged so far.
pub fn message_count(instance: &str) -> usize {
    with_log(|m| m.get(instance).map_or(0, Vec::len))
}

/// Forgets the messages of `instance` (long-running tests keep the log small).
pub fn forget_messages(instance: &str) {
    with_log(|m| m.remove(instance));
}

/// Path of the FMU binary under test: `QZS_FMU_LIB`, or the cdylib cargo built next
/// to this test executable.
pub fn library_path() -> PathBuf {
    fmi_api::library_from_env()
        .or_else(fmi_api::cargo_library)
        .unwrap_or_else(|| {
            let exe = std::env::current_exe().unwrap();
            panic!("libqzs_isolator.so not found next to {}", exe.display())
        })
}

impl Api {
    /// The FMU's functions from [`library_path`], loaded once per test process (after
    /// installing the log capture).
    pub fn load() -> &'static Api {
        static API: OnceLock<Api> = OnceLock::new();
        API.get_or_init(|| {
            capture();
            Api::open(&library_path()).unwrap_or_else(|e| panic!("load FMU: {e}"))
        })
    }
}

/// Arguments of one raw `fmi2Instantiate` call; `None` passes NULL.
pub struct InstantiateArgs<'a> {
    pub name: Option<&'a CStr>,
    pub fmu_type: fmi2Type,
    pub guid: Option<&'a CStr>,
    pub resource_location: Option<&'a CStr>,
    pub callbacks: Option<&'a fmi2CallbackFunctions>,
    pub logging_on: bool,
}

impl<'a> InstantiateArgs<'a> {
    /// Valid arguments: a Co-Simulation instance of this FMU named `name`, logging on.
    pub fn valid(name: &'a CStr, callbacks: &'a fmi2CallbackFunctions, guid: &'a CStr) -> Self {
        Self {
            name: Some(name),
            fmu_type: fmi2Type_fmi2CoSimulation,
            guid: Some(guid),
            resource_location: Some(c"file:///tmp"),
            callbacks: Some(callbacks),
            logging_on: true,
        }
    }

    /// Calls fmi2Instantiate; the caller owns the result (NULL or an instance).
    pub fn call(&self) -> fmi2Component {
        let ptr = |s: Option<&CStr>| s.map_or(std::ptr::null(), CStr::as_ptr);
        let api = Api::load();
        // SAFETY: every pointer is NULL or valid for the duration of the call (the FMU
        // copies the callbacks struct and the strings it keeps).
        unsafe {
            (api.instantiate.unwrap())(
                ptr(self.name),
                self.fmu_type,
                ptr(self.guid),
                ptr(self.resource_location),
                self.callbacks.map_or(std::ptr::null(), std::ptr::from_ref),
                0,
                i32::from(self.logging_on),
            )
        }
    }
}

/// An instance of the FMU driven through the raw API; freed on drop.
pub struct Instance {
    pub api: &'static Api,
    pub c: fmi2Component,
    pub name: String,
}

// SAFETY: an FMI instance may be used from any one thread at a time.
unsafe impl Send for Instance {}

impl Instance {
    /// Instantiates a Co-Simulation instance named `name` (make it unique per test,
    /// it keys the captured log).
    pub fn new(name: &str) -> Self {
        Self::try_new(name, true).expect("fmi2Instantiate returned NULL")
    }

    /// As [`Instance::new`], with debug logging off (errors are still logged).
    pub fn quiet(name: &str) -> Self {
        Self::try_new(name, false).expect("fmi2Instantiate returned NULL")
    }

    pub fn try_new(name: &str, logging_on: bool) -> Option<Self> {
        let callbacks = callbacks();
        let cname = CString::new(name).unwrap();
        let guid = CString::new(guid()).unwrap();
        let c = InstantiateArgs {
            logging_on,
            ..InstantiateArgs::valid(&cname, &callbacks, &guid)
        }
        .call();
        // SAFETY: NULL or an instance just made, owned by nobody else.
        unsafe { Self::adopt(c, name) }
    }

    /// A Model Exchange instance (debug logging as `logging_on`).
    pub fn model_exchange(name: &str, logging_on: bool) -> Option<Self> {
        let callbacks = callbacks();
        let cname = CString::new(name).unwrap();
        let guid = CString::new(guid()).unwrap();
        let c = InstantiateArgs {
            logging_on,
            fmu_type: fmi2Type_fmi2ModelExchange,
            ..InstantiateArgs::valid(&cname, &callbacks, &guid)
        }
        .call();
        // SAFETY: NULL or an instance just made, owned by nobody else.
        unsafe { Self::adopt(c, name) }
    }

    /// fmi2NewDiscreteStates, with every field of the event info preset to a value
    /// the FMU must overwrite.
    pub fn new_discrete_states(&self) -> (fmi2Status, fmi2EventInfo) {
        let mut info = fmi2EventInfo {
            newDiscreteStatesNeeded: 9,
            terminateSimulation: 9,
            nominalsOfContinuousStatesChanged: 9,
            valuesOfContinuousStatesChanged: 9,
            nextEventTimeDefined: 9,
            nextEventTime: -1.0,
        };
        // SAFETY: a live instance and a writable fmi2EventInfo.
        let s = unsafe { (self.api.new_discrete_states.unwrap())(self.c, &mut info) };
        (s, info)
    }

    /// Takes ownership of an instance made by a raw fmi2Instantiate call.
    ///
    /// # Safety
    /// `c` must be NULL or a live instance that nothing else frees.
    pub unsafe fn adopt(c: fmi2Component, name: &str) -> Option<Self> {
        (!c.is_null()).then(|| Self {
            api: Api::load(),
            c,
            name: name.to_owned(),
        })
    }

    pub fn messages(&self) -> Vec<String> {
        messages_of(&self.name)
            .into_iter()
            .map(|l| l.message)
            .collect()
    }

    /// Whether some logged message contains every one of `words`.
    pub fn logged(&self, words: &[&str]) -> bool {
        self.messages()
            .iter()
            .any(|m| words.iter().all(|w| m.contains(w)))
    }

    /// A mark in the log: [`Instance::messages_since`] returns what comes after it.
    pub fn mark(&self) -> usize {
        message_count(&self.name)
    }

    pub fn messages_since(&self, mark: usize) -> Vec<String> {
        self.messages()
            .split_off(mark.min(message_count(&self.name)))
    }

    /// Whether a message logged after `mark` contains every one of `words`.
    pub fn logged_since(&self, mark: usize, words: &[&str]) -> bool {
        self.messages_since(mark)
            .iter()
            .any(|m| words.iter().all(|w| m.contains(w)))
    }

    /// Runs `call` and checks that it returns `status` and logs a message holding
    /// every one of `words`; panics with the log otherwise.
    pub fn expect(
        &self,
        status: fmi2Status,
        words: &[&str],
        call: impl FnOnce(&Self) -> fmi2Status,
    ) {
        let mark = self.mark();
        let got = call(self);
        let log = self.messages_since(mark);
        assert_eq!(
            got, status,
            "status {got} instead of {status}; log: {log:?}"
        );
        assert!(
            log.iter().any(|m| words.iter().all(|w| m.contains(w))),
            "no message with {words:?}; log: {log:?}"
        );
    }

    pub fn setup(&self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> fmi2Status {
        // SAFETY: live instance.
        unsafe {
            (self.api.setup_experiment.unwrap())(
                self.c,
                i32::from(tolerance.is_some()),
                tolerance.unwrap_or(0.0),
                start,
                i32::from(stop.is_some()),
                stop.unwrap_or(0.0),
            )
        }
    }

    pub fn enter_init(&self) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { (self.api.enter_initialization_mode.unwrap())(self.c) }
    }

    pub fn exit_init(&self) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { (self.api.exit_initialization_mode.unwrap())(self.c) }
    }

    /// setup (tolerance 1e-8, t = 0, no stop time), enter and exit initialization.
    pub fn initialize(&self) {
        assert_eq!(self.setup(Some(1e-8), 0.0, None), OK);
        assert_eq!(self.enter_init(), OK);
        assert_eq!(self.exit_init(), OK, "{:?}", self.messages());
    }

    pub fn do_step(&self, t: f64, h: f64) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { (self.api.do_step.unwrap())(self.c, t, h, 0) }
    }

    /// `n` steps of `h` from `t0`, at times `t0 + i*h` (not accumulated); stops at
    /// the first status other than OK and returns it with the steps done.
    pub fn run(&self, t0: f64, h: f64, n: usize) -> (fmi2Status, usize) {
        for i in 0..n {
            let s = self.do_step(t0 + i as f64 * h, h);
            if s != OK {
                return (s, i);
            }
        }
        (OK, n)
    }

    pub fn set_real(&self, vr: u32, value: f64) -> fmi2Status {
        // SAFETY: one value reference and one value.
        unsafe { (self.api.set_real.unwrap())(self.c, &vr, 1, &value) }
    }

    pub fn set_reals(&self, vrs: &[u32], values: &[f64]) -> fmi2Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: vrs.len() value references and as many values.
        unsafe { (self.api.set_real.unwrap())(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    pub fn set_integer(&self, vr: u32, value: i32) -> fmi2Status {
        // SAFETY: one value reference and one value.
        unsafe { (self.api.set_integer.unwrap())(self.c, &vr, 1, &value) }
    }

    pub fn set_boolean(&self, vr: u32, value: bool) -> fmi2Status {
        let value = i32::from(value);
        // SAFETY: one value reference and one value.
        unsafe { (self.api.set_boolean.unwrap())(self.c, &vr, 1, &value) }
    }

    pub fn get_real(&self, vr: u32) -> (fmi2Status, f64) {
        let mut value = f64::NAN;
        // SAFETY: one value reference and room for one value.
        let s = unsafe { (self.api.get_real.unwrap())(self.c, &vr, 1, &mut value) };
        (s, value)
    }

    pub fn get_reals(&self, vrs: &[u32]) -> (fmi2Status, Vec<f64>) {
        let mut values = vec![f64::NAN; vrs.len()];
        // SAFETY: vrs.len() value references and room for as many values.
        let s = unsafe {
            (self.api.get_real.unwrap())(self.c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
        };
        (s, values)
    }

    /// A Real that must be readable.
    pub fn real(&self, vr: u32) -> f64 {
        let (s, v) = self.get_real(vr);
        assert_eq!(s, OK, "fmi2GetReal({vr}): {:?}", self.messages());
        v
    }

    /// Every Real output, in the order of [`vr::REAL_OUTPUTS`]; must be readable.
    pub fn outputs(&self) -> Vec<f64> {
        let (s, v) = self.get_reals(&vr::REAL_OUTPUTS);
        assert_eq!(s, OK, "fmi2GetReal(outputs): {:?}", self.messages());
        v
    }

    pub fn get_integer(&self, vr: u32) -> (fmi2Status, i32) {
        let mut value = i32::MIN;
        // SAFETY: one value reference and room for one value.
        let s = unsafe { (self.api.get_integer.unwrap())(self.c, &vr, 1, &mut value) };
        (s, value)
    }

    pub fn get_boolean(&self, vr: u32) -> (fmi2Status, bool) {
        let mut value = 0;
        // SAFETY: one value reference and room for one value.
        let s = unsafe { (self.api.get_boolean.unwrap())(self.c, &vr, 1, &mut value) };
        (s, value != 0)
    }

    pub fn terminate(&self) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { (self.api.terminate.unwrap())(self.c) }
    }

    pub fn reset(&self) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { (self.api.reset.unwrap())(self.c) }
    }

    pub fn last_successful_time(&self) -> (fmi2Status, f64) {
        let mut t = f64::NAN;
        // SAFETY: live instance, room for one value.
        let s = unsafe {
            (self.api.get_real_status.unwrap())(
                self.c,
                fmi2StatusKind_fmi2LastSuccessfulTime,
                &mut t,
            )
        };
        (s, t)
    }

    /// fmi2GetStatus(kind): the call's status and the value it wrote.
    pub fn status(&self, kind: fmi2StatusKind) -> (fmi2Status, fmi2Status) {
        let mut value = fmi2Status::MAX;
        // SAFETY: live instance, room for one value.
        let s = unsafe { (self.api.get_status.unwrap())(self.c, kind, &mut value) };
        (s, value)
    }

    /// fmi2GetBooleanStatus(kind): the call's status and the value it wrote.
    pub fn boolean_status(&self, kind: fmi2StatusKind) -> (fmi2Status, Option<bool>) {
        let mut value = -1;
        // SAFETY: live instance, room for one value.
        let s = unsafe { (self.api.get_boolean_status.unwrap())(self.c, kind, &mut value) };
        (s, (value != -1).then_some(value != 0))
    }

    pub fn cancel_step(&self) -> fmi2Status {
        // SAFETY: live instance.
        unsafe { (self.api.cancel_step.unwrap())(self.c) }
    }

    /// fmi2GetFMUstate into a new state (NULL slot).
    pub fn get_state(&self) -> (fmi2Status, FmuState) {
        let mut state = FmuState(std::ptr::null_mut());
        let s = self.get_state_into(&mut state);
        (s, state)
    }

    /// fmi2GetFMUstate into an existing slot (the FMU overwrites the state there).
    pub fn get_state_into(&self, state: &mut FmuState) -> fmi2Status {
        // SAFETY: live instance; the slot is NULL or a state of this FMU.
        unsafe { (self.api.get_fmu_state.unwrap())(self.c, &mut state.0) }
    }

    pub fn set_state(&self, state: &FmuState) -> fmi2Status {
        // SAFETY: live instance; the state is NULL or one of this FMU's.
        unsafe { (self.api.set_fmu_state.unwrap())(self.c, state.0) }
    }

    pub fn free_state(&self, state: &mut FmuState) -> fmi2Status {
        // SAFETY: live instance; the slot is NULL or a state of this FMU.
        unsafe { (self.api.free_fmu_state.unwrap())(self.c, &mut state.0) }
    }

    /// fmi2SerializedFMUstateSize and fmi2SerializeFMUstate.
    pub fn serialize(&self, state: &FmuState) -> (fmi2Status, Vec<u8>) {
        let mut size = 0;
        // SAFETY: live instance, a state of this FMU, room for the size.
        let s =
            unsafe { (self.api.serialized_fmu_state_size.unwrap())(self.c, state.0, &mut size) };
        if s != OK {
            return (s, Vec::new());
        }
        let mut bytes = vec![0u8; size];
        // SAFETY: a buffer of `size` bytes.
        let s = unsafe {
            (self.api.serialize_fmu_state.unwrap())(
                self.c,
                state.0,
                bytes.as_mut_ptr().cast(),
                size,
            )
        };
        (s, bytes)
    }

    /// fmi2DeSerializeFMUstate into a new state.
    pub fn deserialize(&self, bytes: &[u8]) -> (fmi2Status, FmuState) {
        let mut state = FmuState(std::ptr::null_mut());
        // SAFETY: `bytes.len()` readable bytes, a NULL slot for the new state.
        let s = unsafe {
            (self.api.de_serialize_fmu_state.unwrap())(
                self.c,
                bytes.as_ptr().cast(),
                bytes.len(),
                &mut state.0,
            )
        };
        (s, state)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: the instance is freed once, here.
        unsafe { (self.api.free_instance.unwrap())(self.c) };
    }
}

/// An `fmi2FMUstate` as the host holds it. Free it with [`Instance::free_state`]
/// (states are not tied to an instance; any instance of the FMU can free them).
#[derive(Debug)]
pub struct FmuState(pub fmi2FMUstate);

// SAFETY: a state is plain data owned by the host until it frees it.
unsafe impl Send for FmuState {}

/// The version string the library reports.
pub fn version(api: &Api) -> String {
    // SAFETY: returns a static NUL-terminated string.
    unsafe { CStr::from_ptr((api.get_version.unwrap())()) }
        .to_string_lossy()
        .into_owned()
}

/// Runs `f` and fails the test if it needs more than `limit` of this thread's CPU
/// time: a bound on the work one call may do, not a benchmark. CPU time, not wall
/// time: on a loaded 2-core machine a call may wait for a core far longer than it
/// computes (a 5 s wall-clock limit once took 14 s there), and waiting is no hang.
/// A call that never returns cannot be unwound, so a watchdog thread ends the whole
/// test process when a guarded call is still running after twenty times its limit in
/// wall time, naming the call.
pub fn within<T>(limit: Duration, what: &str, f: impl FnOnce() -> T) -> T {
    let id = watchdog::arm(limit * 20, what);
    let start = thread_cpu_time();
    let out = f();
    let took = thread_cpu_time().saturating_sub(start);
    watchdog::disarm(id);
    assert!(
        took <= limit,
        "{what} used {took:?} of CPU time, more than {limit:?}"
    );
    out
}

/// CPU time this thread has used so far, from Linux's `/proc/thread-self/schedstat`
/// (its first field: nanoseconds on the CPU).
pub fn thread_cpu_time() -> Duration {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat")
        .expect("/proc/thread-self/schedstat (Linux) is readable");
    let nanos: u64 = text
        .split_whitespace()
        .next()
        .and_then(|field| field.parse().ok())
        .expect("schedstat starts with the CPU time in ns");
    Duration::from_nanos(nanos)
}

mod watchdog {
    use std::collections::HashMap;
    use std::sync::atomic::{AtomicU64, Ordering};
    use std::sync::{Mutex, OnceLock};
    use std::time::{Duration, Instant};

    type Armed = Mutex<HashMap<u64, (Instant, String)>>;

    fn armed() -> &'static Armed {
        static ARMED: OnceLock<Armed> = OnceLock::new();
        ARMED.get_or_init(|| {
            std::thread::spawn(|| {
                loop {
                    std::thread::sleep(Duration::from_millis(50));
                    let map = armed().lock().unwrap_or_else(|e| e.into_inner());
                    let now = Instant::now();
                    if let Some((_, what)) = map.values().find(|(deadline, _)| *deadline < now) {
                        eprintln!("HANG: {what} did not return; ending the test process");
                        std::process::exit(101);
                    }
                }
            });
            Mutex::new(HashMap::new())
        })
    }

    pub fn arm(limit: Duration, what: &str) -> u64 {
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let id = NEXT.fetch_add(1, Ordering::Relaxed);
        let deadline = Instant::now() + limit;
        armed()
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(id, (deadline, what.to_owned()));
        id
    }

    pub fn disarm(id: u64) {
        armed()
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(&id);
    }
}
