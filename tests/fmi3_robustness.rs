//! Robustness of the FMI 3.0 interface, driven through the built library's raw C API
//! (fmi-sys's `Fmi3Binding`, loaded as a host does): the calling-sequence table, bad
//! and non-finite input, hostile FMU-state bytes, early return with the intermediate-
//! update callback, threads, and a random call sequence. The FMI 2.0 suite
//! (tests/fmi_robustness.rs, tests/fuzz_fmi.rs) covers the shared instance in depth;
//! this one covers what the FMI 3.0 glue adds, and that it refuses what it must.
//!
//! Each instance's messages go to its own log through `instanceEnvironment`, so a
//! test reads exactly what its instance said. The table below is written from the
//! standard (FMI 3.0.2, sections 3.2 and 4.2), not from src/fmi/fmi3/state_machine.rs.

mod common;

use fmi_sys::fmi3::*;
use qzs_isolator::fmi::fmi3::model_description::instantiation_token;
use qzs_isolator::fmi::fmi3::{FIRST_INDICATOR, TIME_VALUE_REFERENCE};
use qzs_isolator::fmi::variables::{STATES, VARIABLES, Var};
use qzs_isolator::model::indicators::EVENT_INDICATORS;
use std::ffi::{CStr, CString, c_void};
use std::sync::{Mutex, OnceLock};

const OK: fmi3Status = fmi3Status_fmi3OK;
const ERROR: fmi3Status = fmi3Status_fmi3Error;

fn api() -> &'static Fmi3Binding {
    static API: OnceLock<Fmi3Binding> = OnceLock::new();
    API.get_or_init(|| {
        let path = common::library_path();
        // SAFETY: the library is this crate's FMU binary; loading it runs no
        // initializers beyond Rust's own.
        unsafe { Fmi3Binding::new(&path) }
            .unwrap_or_else(|e| panic!("{} lacks an fmi3 function: {e}", path.display()))
    })
}

use qzs_isolator::fmi::variables::value_reference_of as vr;

/// What one instance logged: (status, message).
#[derive(Default)]
struct Log(Mutex<Vec<(fmi3Status, String)>>);

unsafe extern "C" fn log_message(
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    _category: fmi3String,
    message: fmi3String,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: the environment is the `Log` of the instance (see `Fmu::new`), which
    // outlives it; the message is a NUL-terminated string.
    let (log, text) = unsafe { (&*env.cast::<Log>(), CStr::from_ptr(message)) };
    let text = text.to_string_lossy().into_owned();
    log.0.lock().unwrap().push((status, text));
}

/// An instance with its log; freed on drop.
struct Fmu {
    ptr: fmi3Instance,
    log: Box<Log>,
}

impl Fmu {
    fn new(me: bool, event_mode: bool, early_return: bool) -> Self {
        let log = Box::<Log>::default();
        let env = std::ptr::from_ref(&*log).cast_mut().cast::<c_void>();
        let name = c"robust";
        let token = CString::new(instantiation_token()).unwrap();
        // SAFETY: valid strings and callback; `log` outlives the instance.
        let ptr = unsafe {
            if me {
                api().fmi3InstantiateModelExchange(
                    name.as_ptr(),
                    token.as_ptr(),
                    std::ptr::null(),
                    false,
                    false,
                    env,
                    Some(log_message),
                )
            } else {
                api().fmi3InstantiateCoSimulation(
                    name.as_ptr(),
                    token.as_ptr(),
                    std::ptr::null(),
                    false,
                    false,
                    event_mode,
                    early_return,
                    std::ptr::null(),
                    0,
                    env,
                    Some(log_message),
                    None,
                )
            }
        };
        assert!(!ptr.is_null());
        Self { ptr, log }
    }

    fn cs() -> Self {
        Self::new(false, false, false)
    }

    fn me() -> Self {
        Self::new(true, false, false)
    }

    fn messages(&self) -> Vec<String> {
        let log = self.log.0.lock().unwrap();
        log.iter().map(|(_, m)| m.clone()).collect()
    }

    /// Runs `call`, checks its status and that one new message has every word.
    fn expect(&self, status: fmi3Status, words: &[&str], call: impl FnOnce(&Self) -> fmi3Status) {
        let before = self.messages().len();
        assert_eq!(call(self), status, "log: {:?}", self.messages());
        let new = &self.messages()[before..];
        assert!(
            new.iter().any(|m| words.iter().all(|w| m.contains(w))),
            "no message with {words:?} in {new:?}"
        );
    }

    fn init(&self) -> &Self {
        // SAFETY: a live instance (here and in every method below).
        unsafe {
            assert_eq!(
                api().fmi3EnterInitializationMode(self.ptr, false, 0.0, 0.0, false, 0.0),
                OK
            );
            assert_eq!(api().fmi3ExitInitializationMode(self.ptr), OK);
        }
        self
    }

    fn get(&self, vr: u32) -> f64 {
        let mut v = f64::NAN;
        // SAFETY: one value reference, room for one value.
        let s = unsafe { api().fmi3GetFloat64(self.ptr, &vr, 1, &mut v, 1) };
        assert_eq!(s, OK, "{:?}", self.messages());
        v
    }

    fn set(&self, vr: u32, value: f64) -> fmi3Status {
        // SAFETY: one value reference, one value.
        unsafe { api().fmi3SetFloat64(self.ptr, &vr, 1, &value, 1) }
    }

    /// (status, eventHandlingNeeded, earlyReturn, lastSuccessfulTime)
    fn step(&self, t: f64, h: f64) -> (fmi3Status, bool, bool, f64) {
        let (mut event, mut terminate, mut early, mut last) = (false, false, false, f64::NAN);
        // SAFETY: valid output pointers.
        let s = unsafe {
            api().fmi3DoStep(
                self.ptr,
                t,
                h,
                false,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        (s, event, early, last)
    }

    fn update(&self) -> fmi3Status {
        let mut b = [false; 5];
        let mut next = 0.0;
        let [a, b1, c, d, e] = &mut b;
        // SAFETY: valid output pointers.
        unsafe { api().fmi3UpdateDiscreteStates(self.ptr, a, b1, c, d, e, &mut next) }
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: the instance is freed once.
        unsafe { api().fmi3FreeInstance(self.ptr) };
    }
}

/// The states of the table, each reached by the documented FMI 3.0 calls.
const STATES_OF_TABLE: [&str; 9] = [
    "instantiated",
    "initializationMode",
    "stepMode",
    "stepMode (eventModeUsed)",
    "eventMode (CS)",
    "eventMode (ME)",
    "continuousTimeMode",
    "terminated",
    "error",
];

fn in_state(i: usize) -> Fmu {
    // SAFETY: live instances, valid arguments.
    unsafe {
        match i {
            0 => Fmu::cs(),
            1 => {
                let f = Fmu::cs();
                assert_eq!(
                    api().fmi3EnterInitializationMode(f.ptr, false, 0.0, 0.0, false, 0.0),
                    OK
                );
                f
            }
            2 => {
                let f = Fmu::cs();
                f.init();
                f
            }
            3 => {
                let f = Fmu::new(false, true, false);
                f.init();
                assert_eq!(f.update(), OK);
                assert_eq!(api().fmi3EnterStepMode(f.ptr), OK);
                f
            }
            4 => {
                let f = Fmu::new(false, true, false);
                f.init();
                f
            }
            5 => {
                let f = Fmu::me();
                f.init();
                f
            }
            6 => {
                let f = Fmu::me();
                f.init();
                assert_eq!(f.update(), OK);
                assert_eq!(api().fmi3EnterContinuousTimeMode(f.ptr), OK);
                f
            }
            7 => {
                let f = Fmu::cs();
                f.init();
                assert_eq!(api().fmi3Terminate(f.ptr), OK);
                f
            }
            _ => {
                let f = Fmu::cs();
                f.init();
                assert_eq!(f.step(1.0, 1e-3).0, ERROR);
                f
            }
        }
    }
}

type Probe = (&'static str, fn(&Fmu) -> fmi3Status, [u8; 9]);

#[test]
fn calling_sequence_is_the_standards() {
    // SAFETY (each probe): a live instance, valid arguments.
    let table: [Probe; 16] = [
        (
            "fmi3EnterInitializationMode",
            |f| unsafe { api().fmi3EnterInitializationMode(f.ptr, false, 0.0, 0.0, false, 0.0) },
            [1, 0, 0, 0, 0, 0, 0, 0, 0],
        ),
        (
            "fmi3ExitInitializationMode",
            |f| unsafe { api().fmi3ExitInitializationMode(f.ptr) },
            [0, 1, 0, 0, 0, 0, 0, 0, 0],
        ),
        (
            "fmi3EnterEventMode",
            |f| unsafe { api().fmi3EnterEventMode(f.ptr) },
            [0, 0, 0, 1, 0, 0, 1, 0, 0],
        ),
        (
            "fmi3EnterStepMode",
            |f| unsafe { api().fmi3EnterStepMode(f.ptr) },
            [0, 0, 0, 0, 1, 0, 0, 0, 0],
        ),
        (
            "fmi3DoStep",
            |f| f.step(0.0, 1e-3).0,
            [0, 0, 1, 1, 0, 0, 0, 0, 0],
        ),
        (
            "fmi3UpdateDiscreteStates",
            Fmu::update,
            [0, 0, 0, 0, 1, 1, 0, 0, 0],
        ),
        (
            "fmi3EnterContinuousTimeMode",
            |f| unsafe { api().fmi3EnterContinuousTimeMode(f.ptr) },
            [0, 0, 0, 0, 0, 1, 0, 0, 0],
        ),
        (
            "fmi3SetTime",
            |f| unsafe { api().fmi3SetTime(f.ptr, 0.0) },
            [0, 0, 0, 0, 0, 1, 1, 0, 0],
        ),
        (
            "fmi3SetContinuousStates",
            |f| unsafe {
                // The state as it is, so the call is valid wherever it is legal.
                let mut x = vec![0.0; STATES.len()];
                api().fmi3GetContinuousStates(f.ptr, x.as_mut_ptr(), x.len());
                api().fmi3SetContinuousStates(f.ptr, x.as_ptr(), x.len())
            },
            [0, 0, 0, 0, 0, 0, 1, 0, 0],
        ),
        (
            "fmi3GetContinuousStates",
            |f| unsafe {
                let mut x = vec![0.0; STATES.len()];
                api().fmi3GetContinuousStates(f.ptr, x.as_mut_ptr(), x.len())
            },
            [0, 0, 0, 0, 0, 1, 1, 0, 0],
        ),
        (
            "fmi3GetFloat64",
            // FMI 3.0.2 section 2.3.2: in Instantiated fmi3Get{VariableType} "returns
            // the current start values".
            |f| unsafe {
                let (r, mut v) = (vr(Var::X), 0.0);
                api().fmi3GetFloat64(f.ptr, &r, 1, &mut v, 1)
            },
            [1, 1, 1, 1, 1, 1, 1, 1, 1],
        ),
        (
            "fmi3SetFloat64",
            |f| f.set(vr(Var::ABase), 0.0),
            [1, 1, 1, 1, 1, 1, 1, 0, 0],
        ),
        (
            "fmi3SetInt32",
            |f| unsafe {
                let (r, v) = (vr(Var::SpringModel), 1);
                api().fmi3SetInt32(f.ptr, &r, 1, &v, 1)
            },
            [1, 1, 0, 0, 0, 0, 0, 0, 0],
        ),
        (
            "fmi3Terminate",
            |f| unsafe { api().fmi3Terminate(f.ptr) },
            [0, 0, 1, 1, 1, 1, 1, 0, 0],
        ),
        (
            "fmi3Reset",
            |f| unsafe { api().fmi3Reset(f.ptr) },
            [1, 1, 1, 1, 1, 1, 1, 1, 1],
        ),
        (
            "fmi3GetFMUState",
            |f| unsafe {
                let mut s: fmi3FMUState = std::ptr::null_mut();
                let status = api().fmi3GetFMUState(f.ptr, &mut s);
                api().fmi3FreeFMUState(f.ptr, &mut s);
                status
            },
            [1, 1, 1, 1, 1, 1, 1, 1, 1],
        ),
    ];
    let mut wrong = Vec::new();
    for (name, call, allowed) in table {
        for (i, &expected) in allowed.iter().enumerate() {
            let f = in_state(i);
            let before = f.messages().len();
            let status = call(&f);
            let new = f.messages()[before..].join(" | ");
            // Refused by the calling sequence: the state table, or the interface (an
            // ME function on a CS instance and the reverse, event mode not used).
            let refused = status == ERROR
                && [
                    "illegal call",
                    "belongs to",
                    "eventModeUsed = false",
                    "cannot be set after",
                ]
                .iter()
                .any(|w| new.contains(w));
            if refused == (expected == 1) || (status != OK && expected == 1) {
                wrong.push(format!("{name} in {}: {status} {new}", STATES_OF_TABLE[i]));
            }
        }
    }
    assert!(wrong.is_empty(), "{wrong:#?}");
}

#[test]
fn bad_arguments_are_refused_with_a_message_naming_them() {
    let f = Fmu::cs();
    f.init();
    f.expect(ERROR, &["fmi3SetFloat64", "a_base", "finite"], |f| {
        f.set(vr(Var::ABase), f64::NAN)
    });
    let f = Fmu::cs();
    f.init();
    f.expect(
        ERROR,
        &["fmi3GetFloat64", "unknown value reference 999"],
        |f| unsafe {
            let (r, mut v) = (999, 0.0);
            api().fmi3GetFloat64(f.ptr, &r, 1, &mut v, 1)
        },
    );
    let f = Fmu::cs();
    f.init();
    f.expect(ERROR, &["nValues = 2", "nValueReferences"], |f| unsafe {
        let (r, mut v) = (vr(Var::X), [0.0; 2]);
        api().fmi3GetFloat64(f.ptr, &r, 1, v.as_mut_ptr(), 2)
    });
    let f = Fmu::cs();
    f.init();
    f.expect(ERROR, &["values[] is NULL"], |f| unsafe {
        let r = vr(Var::X);
        api().fmi3GetFloat64(f.ptr, &r, 1, std::ptr::null_mut(), 1)
    });
    let f = Fmu::cs();
    f.init();
    f.expect(ERROR, &["time", "independent variable"], |f| {
        f.set(TIME_VALUE_REFERENCE, 1.0)
    });
    let f = Fmu::cs();
    f.expect(ERROR, &["fmi3SetBoolean", "not a Boolean"], |f| unsafe {
        let (r, v) = (vr(Var::StartInEquilibrium), 2u8);
        api().fmi3SetBoolean(f.ptr, &r, 1, std::ptr::from_ref(&v).cast(), 1)
    });
    let f = Fmu::cs();
    f.init();
    f.expect(
        ERROR,
        &["fmi3DoStep", "expected currentCommunicationPoint = 0"],
        |f| f.step(0.5, 1e-3).0,
    );
    let f = Fmu::cs();
    f.init();
    f.expect(ERROR, &["fmi3DoStep", "earlyReturn is NULL"], |f| unsafe {
        let (mut a, mut b, mut t) = (false, false, 0.0);
        api().fmi3DoStep(
            f.ptr,
            0.0,
            1e-3,
            false,
            &mut a,
            &mut b,
            std::ptr::null_mut(),
            &mut t,
        )
    });
    let f = Fmu::cs();
    f.init();
    f.expect(
        ERROR,
        &["fmi3EnterEventMode", "eventModeUsed = false"],
        |f| unsafe { api().fmi3EnterEventMode(f.ptr) },
    );
    let f = Fmu::cs();
    f.init();
    f.expect(
        ERROR,
        &[
            "fmi3GetFloat32",
            "no Float32 variables",
            "x is of type Real",
        ],
        |f| unsafe {
            let (r, mut v) = (vr(Var::X), 0.0f32);
            api().fmi3GetFloat32(f.ptr, &r, 1, &mut v, 1)
        },
    );
    let f = Fmu::me();
    f.init();
    f.expect(
        ERROR,
        &[
            "fmi3DoStep",
            "instantiated for Model Exchange; the function belongs to Co-Simulation",
        ],
        |f| f.step(0.0, 1e-3).0,
    );
    // Instantiation: a wrong token, a NULL name; NULL environment and logger are fine.
    let token = CString::new(instantiation_token()).unwrap();
    // SAFETY: valid or NULL strings; NULL callbacks are allowed.
    unsafe {
        let log = Box::<Log>::default();
        let env = std::ptr::from_ref(&*log).cast_mut().cast::<c_void>();
        let bad = api().fmi3InstantiateModelExchange(
            c"n".as_ptr(),
            c"{x}".as_ptr(),
            std::ptr::null(),
            false,
            false,
            env,
            Some(log_message),
        );
        assert!(bad.is_null());
        let bad = api().fmi3InstantiateModelExchange(
            std::ptr::null(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            false,
            env,
            Some(log_message),
        );
        assert!(bad.is_null());
        let said: Vec<String> = log
            .0
            .lock()
            .unwrap()
            .iter()
            .map(|(_, m)| m.clone())
            .collect();
        assert!(
            said[0].contains("wrong instantiationToken") && said[1].contains("instanceName"),
            "{said:?}"
        );
        let quiet = api().fmi3InstantiateCoSimulation(
            c"n".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            true,
            true,
            true,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
            None,
            None,
        );
        assert!(!quiet.is_null());
        assert_eq!(
            api().fmi3EnterInitializationMode(quiet, false, 0.0, 0.0, false, 0.0),
            OK
        );
        assert_eq!(api().fmi3ExitInitializationMode(quiet), OK);
        api().fmi3FreeInstance(quiet);
    }
}

#[test]
fn hostile_state_bytes_are_refused_and_a_true_state_continues_bit_identically() {
    let f = Fmu::cs();
    f.init();
    for i in 0..300 {
        assert_eq!(f.step(f64::from(i) * 1e-3, 1e-3).0, OK);
    }
    // SAFETY: live instance, valid buffers and slots.
    unsafe {
        let mut s: fmi3FMUState = std::ptr::null_mut();
        assert_eq!(api().fmi3GetFMUState(f.ptr, &mut s), OK);
        let mut n = 0;
        assert_eq!(api().fmi3SerializedFMUStateSize(f.ptr, s, &mut n), OK);
        let mut bytes = vec![0u8; n];
        assert_eq!(
            api().fmi3SerializeFMUState(f.ptr, s, bytes.as_mut_ptr(), n),
            OK
        );
        let g = Fmu::cs();
        g.init();
        for hostile in [bytes[..n / 2].to_vec(), vec![0xAB; n], {
            let mut b = bytes.clone();
            b[n - 3] ^= 0x10;
            b
        }] {
            let mut t: fmi3FMUState = std::ptr::null_mut();
            g.expect(ERROR, &["fmi3DeserializeFMUState"], |g| {
                api().fmi3DeserializeFMUState(g.ptr, hostile.as_ptr(), hostile.len(), &mut t)
            });
            assert!(t.is_null());
        }
        let g = Fmu::cs();
        g.init();
        let mut t: fmi3FMUState = std::ptr::null_mut();
        assert_eq!(
            api().fmi3DeserializeFMUState(g.ptr, bytes.as_ptr(), n, &mut t),
            OK
        );
        assert_eq!(api().fmi3SetFMUState(g.ptr, t), OK);
        for i in 300..600 {
            let t = f64::from(i) * 1e-3;
            assert_eq!(f.step(t, 1e-3).0, OK);
            assert_eq!(g.step(t, 1e-3).0, OK);
        }
        assert_eq!(f.get(vr(Var::X)).to_bits(), g.get(vr(Var::X)).to_bits());
        assert_eq!(api().fmi3FreeFMUState(g.ptr, &mut t), OK);
        // (An error puts the instance in the error state: last.)
        f.expect(
            ERROR,
            &[
                "fmi3SerializeFMUState",
                "too small",
                "fmi3SerializedFMUStateSize",
            ],
            |f| api().fmi3SerializeFMUState(f.ptr, s, bytes.as_mut_ptr(), 16),
        );
        assert_eq!(api().fmi3FreeFMUState(f.ptr, &mut s), OK);
        assert!(s.is_null() && t.is_null());
    }
}

/// What the intermediate-update callback heard: the event times.
#[derive(Default)]
struct Heard(Mutex<Vec<f64>>);

unsafe extern "C" fn intermediate_update(
    env: fmi3InstanceEnvironment,
    time: fmi3Float64,
    _set_requested: fmi3Boolean,
    _get_allowed: fmi3Boolean,
    _finished: fmi3Boolean,
    _can_return_early: fmi3Boolean,
    early_return_requested: *mut fmi3Boolean,
    _early_return_time: *mut fmi3Float64,
) {
    // SAFETY: the environment is a `Heard` (see the test); the pointer is the FMU's.
    unsafe {
        (*env.cast::<Heard>()).0.lock().unwrap().push(time);
        *early_return_requested = true;
    }
}

#[test]
fn early_return_and_the_callback_see_each_event_and_change_nothing() {
    // The reference: plain steps of 10 ms to 2 s.
    let plain = Fmu::cs();
    plain.init();
    for i in 0..200 {
        assert_eq!(plain.step(f64::from(i) * 1e-2, 1e-2).0, OK);
    }
    let token = CString::new(instantiation_token()).unwrap();
    for early_return in [false, true] {
        let heard = Heard::default();
        let env = std::ptr::from_ref(&heard).cast_mut().cast::<c_void>();
        // SAFETY: valid strings and callbacks; `heard` outlives the instance.
        let ptr = unsafe {
            api().fmi3InstantiateCoSimulation(
                c"cb".as_ptr(),
                token.as_ptr(),
                std::ptr::null(),
                false,
                false,
                true,
                early_return,
                std::ptr::null(),
                0,
                env,
                None,
                Some(intermediate_update),
            )
        };
        let f = Fmu {
            ptr,
            log: Box::default(),
        };
        f.init();
        assert_eq!(f.update(), OK);
        // SAFETY: a live instance.
        assert_eq!(unsafe { api().fmi3EnterStepMode(f.ptr) }, OK);
        let (mut t, mut i, mut early_returns) = (0.0, 0, 0);
        while i < 200 {
            let next = f64::from(i + 1) * 1e-2;
            let (s, event, early, last) = f.step(t, next - t);
            assert_eq!(s, OK);
            assert_eq!(early, early_return && last < next);
            // Every event is the FMU's own, handled inside the step: none needs the
            // importer's event mode (FMI 3.0.2 section 4.2.1, eventHandlingNeeded).
            assert!(!event, "eventHandlingNeeded at t = {last}");
            if early {
                early_returns += 1;
                t = last;
            } else {
                t = next;
                i += 1;
            }
            // The importer may still enter event mode of its own accord (to set an
            // input at an event elsewhere): a no-op round trip.
            if early {
                // SAFETY: a live instance.
                unsafe { assert_eq!(api().fmi3EnterEventMode(f.ptr), OK) };
                assert_eq!(f.update(), OK);
                // SAFETY: a live instance.
                unsafe { assert_eq!(api().fmi3EnterStepMode(f.ptr), OK) };
            }
        }
        let times = heard.0.lock().unwrap().clone();
        // Case 2 in 2 s: the kink at x_star down, the stop, the kinks back up, ...
        assert!(times.len() >= 4, "{times:?}");
        assert!(times.windows(2).all(|w| w[0] < w[1]));
        if early_return {
            assert_eq!(early_returns, times.len());
        }
        // The extremes are located on the trajectory, whatever the communication
        // points: the same bits. The state at the end is read off the same dense
        // output at a time that differs by rounding (the master's t + (next - t) after
        // an early return is not the plain run's sum of steps): 1e-12 relative is a
        // thousand times that rounding (a few ULPs of t times |v| / |x|).
        for var in [Var::XMax, Var::XMin] {
            assert_eq!(
                f.get(vr(var)).to_bits(),
                plain.get(vr(var)).to_bits(),
                "{var:?}"
            );
        }
        for var in [Var::X, Var::V, Var::EDissipated] {
            let (a, b) = (f.get(vr(var)), plain.get(vr(var)));
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1e-3),
                "{var:?}: {a} vs {b}"
            );
        }
    }
}

#[test]
fn model_exchange_functions_see_the_same_model() {
    let f = Fmu::me();
    f.init();
    // SAFETY: live instance, arrays of the counts given.
    unsafe {
        let mut n = 0;
        assert_eq!(api().fmi3GetNumberOfContinuousStates(f.ptr, &mut n), OK);
        assert_eq!(n, STATES.len());
        assert_eq!(api().fmi3GetNumberOfEventIndicators(f.ptr, &mut n), OK);
        assert_eq!(n, EVENT_INDICATORS);
        let mut z = vec![0.0; EVENT_INDICATORS];
        assert_eq!(
            api().fmi3GetEventIndicators(f.ptr, z.as_mut_ptr(), z.len()),
            OK
        );
        // The indicators as Float64 variables are the same numbers.
        for (i, &zi) in z.iter().enumerate() {
            assert_eq!(f.get(FIRST_INDICATOR + i as u32), zi);
        }
        let has = format!("has {}", STATES.len());
        f.expect(
            ERROR,
            &["fmi3GetContinuousStateDerivatives", "nx = 2", &has],
            |f| {
                let mut d = [0.0; 2];
                api().fmi3GetContinuousStateDerivatives(f.ptr, d.as_mut_ptr(), 2)
            },
        );
    }
    // The adjoint is the transpose of the directional derivative.
    let f = Fmu::me();
    f.init();
    let unknowns = [vr(Var::DerV), vr(Var::FBase), vr(Var::ABody)];
    let knowns = [vr(Var::X), vr(Var::V), vr(Var::ABase)];
    let mut jacobian = [[0.0; 3]; 3];
    for (j, known) in knowns.iter().enumerate() {
        let mut column = [0.0; 3];
        // SAFETY: arrays of the counts given.
        let s = unsafe {
            api().fmi3GetDirectionalDerivative(
                f.ptr,
                unknowns.as_ptr(),
                3,
                known,
                1,
                &1.0,
                1,
                column.as_mut_ptr(),
                3,
            )
        };
        assert_eq!(s, OK, "{:?}", f.messages());
        for i in 0..3 {
            jacobian[i][j] = column[i];
        }
    }
    let seed = [0.5, -2.0, 3.0];
    let mut adjoint = [0.0; 3];
    // SAFETY: arrays of the counts given.
    let s = unsafe {
        api().fmi3GetAdjointDerivative(
            f.ptr,
            unknowns.as_ptr(),
            3,
            knowns.as_ptr(),
            3,
            seed.as_ptr(),
            3,
            adjoint.as_mut_ptr(),
            3,
        )
    };
    assert_eq!(s, OK, "{:?}", f.messages());
    for j in 0..3 {
        let expected: f64 = (0..3).map(|i| jacobian[i][j] * seed[i]).sum();
        // Same products, summed in the same order: equal to rounding of the sum.
        assert!(
            (adjoint[j] - expected).abs() <= 1e-12 * expected.abs().max(1.0),
            "{j}"
        );
    }
    assert!(jacobian.iter().flatten().any(|&d| d != 0.0));
}

#[test]
fn instances_on_threads_agree() {
    let runs: Vec<u64> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..4)
            .map(|_| {
                scope.spawn(|| {
                    let f = Fmu::new(false, true, true);
                    f.init();
                    assert_eq!(f.update(), OK);
                    // SAFETY: a live instance.
                    assert_eq!(unsafe { api().fmi3EnterStepMode(f.ptr) }, OK);
                    let mut t = 0.0;
                    while t < 0.5 {
                        let (s, event, _, last) = f.step(t, (0.5 - t).min(1e-3));
                        assert_eq!(s, OK);
                        t = last;
                        if event {
                            // SAFETY: a live instance.
                            unsafe { assert_eq!(api().fmi3EnterEventMode(f.ptr), OK) };
                            assert_eq!(f.update(), OK);
                            // SAFETY: a live instance.
                            unsafe { assert_eq!(api().fmi3EnterStepMode(f.ptr), OK) };
                        }
                    }
                    f.get(vr(Var::XMax)).to_bits()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert!(runs.windows(2).all(|w| w[0] == w[1]), "{runs:?}");
}

/// A random sequence of FMI 3.0 calls with random (often invalid) arguments: every
/// call returns a status (never fmi3Fatal, which would mean a caught panic), and an
/// instance that reports an error refuses everything but reading, reset and free.
#[test]
fn random_call_sequences_never_panic() {
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let values = [0.0, 1e-3, -1.0, 0.5, f64::NAN, f64::INFINITY, 1e300, -0.0];
    let refs: Vec<u32> = VARIABLES
        .iter()
        .map(|v| v.value_reference)
        .chain([TIME_VALUE_REFERENCE, FIRST_INDICATOR, 9999])
        .collect();
    // Which interface each operation below belongs to (None: both).
    let owner = |op: u64| match op {
        3 | 4 | 6 | 14 => Some("Co-Simulation"),
        8..=10 | 13 | 15 | 16 => Some("Model Exchange"),
        _ => None,
    };
    let mut refusals_checked = 0;
    for round in 0..40 {
        let me = round % 3 == 0;
        let f = Fmu::new(me, round % 2 == 0, round % 4 < 2);
        for _ in 0..60 {
            let r = refs[(next() % refs.len() as u64) as usize];
            let v = values[(next() % values.len() as u64) as usize];
            let op = next() % 17;
            let before = f.messages().len();
            // SAFETY: live instance, valid pointers for the counts given.
            let status = unsafe {
                match op {
                    0 => api().fmi3EnterInitializationMode(
                        f.ptr,
                        next() % 2 == 0,
                        v,
                        0.0,
                        next() % 2 == 0,
                        v,
                    ),
                    1 => api().fmi3ExitInitializationMode(f.ptr),
                    2 => f.set(r, v),
                    3 => f.step(v, values[(next() % 8) as usize]).0,
                    4 => f.step(0.0, 1e-3).0,
                    5 => api().fmi3EnterEventMode(f.ptr),
                    6 => api().fmi3EnterStepMode(f.ptr),
                    7 => f.update(),
                    8 => api().fmi3EnterContinuousTimeMode(f.ptr),
                    9 => api().fmi3SetTime(f.ptr, v),
                    10 => {
                        let x = [v, v, v];
                        api().fmi3SetContinuousStates(f.ptr, x.as_ptr(), (next() % 4) as usize)
                    }
                    11 => {
                        let mut out = 0.0;
                        api().fmi3GetFloat64(f.ptr, &r, 1, &mut out, 1)
                    }
                    12 => api().fmi3Reset(f.ptr),
                    13 => {
                        let mut z = [0.0; 8];
                        api().fmi3GetEventIndicators(f.ptr, z.as_mut_ptr(), (next() % 8) as usize)
                    }
                    14 => {
                        let (o, mut out) = (1, 0.0);
                        api().fmi3GetOutputDerivatives(f.ptr, &r, 1, &o, &mut out, 1)
                    }
                    15 => {
                        let mut n = 0;
                        api().fmi3GetNumberOfContinuousStates(f.ptr, &mut n)
                    }
                    _ => {
                        let mut dx = [0.0; 8];
                        let n = (next() % 8) as usize;
                        api().fmi3GetContinuousStateDerivatives(f.ptr, dx.as_mut_ptr(), n)
                    }
                }
            };
            assert!(status <= ERROR, "status {status}: {:?}", f.messages());
            // A function of the other interface: refused, naming the interface.
            let other = if me {
                "Co-Simulation"
            } else {
                "Model Exchange"
            };
            if owner(op) == Some(other) {
                refusals_checked += 1;
                let said = f.messages()[before..]
                    .iter()
                    .any(|m| m.contains(&format!("the function belongs to {other}")));
                assert!(
                    status == ERROR && said,
                    "operation {op} on a {} instance: {status} {:?}",
                    if me {
                        "Model Exchange"
                    } else {
                        "Co-Simulation"
                    },
                    &f.messages()[before..]
                );
            }
        }
    }
    assert!(refusals_checked > 100, "{refusals_checked}");
}

#[test]
fn output_derivatives_after_a_step_and_their_refusals() {
    // fmi3GetOutputDerivatives (maxOutputDerivativeOrder 1) shares FMI 2.0's: the exact
    // rates, here d/dt x = v and d/dt x_base = v_base on a 50 kg base mass.
    let f = Fmu::cs();
    assert_eq!(f.set(vr(Var::MBase), 50.0), OK);
    // A base mass needs F_ext before initialization ends.
    assert_eq!(f.set(vr(Var::FExt), -(142.85 + 50.0) * 9.82), OK);
    f.init();
    assert_eq!(f.step(0.0, 0.05).0, OK);
    let get = |vrs: &[u32], orders: &[i32]| {
        let mut out = vec![f64::NAN; vrs.len()];
        // SAFETY: arrays of the lengths passed.
        let s = unsafe {
            api().fmi3GetOutputDerivatives(
                f.ptr,
                vrs.as_ptr(),
                vrs.len(),
                orders.as_ptr(),
                out.as_mut_ptr(),
                out.len(),
            )
        };
        (s, out)
    };
    let (s, d) = get(&[vr(Var::X), vr(Var::XBase)], &[1, 1]);
    assert_eq!(s, OK, "{:?}", f.messages());
    assert_eq!(d, vec![f.get(vr(Var::V)), f.get(vr(Var::VBase))]);
    assert!(d[1] != 0.0, "the base moves");
    f.expect(ERROR, &["fmi3GetOutputDerivatives", "order 2"], |_| {
        get(&[vr(Var::X)], &[2]).0
    });
    let me = Fmu::me();
    me.init();
    me.expect(ERROR, &["fmi3GetOutputDerivatives"], |_| {
        let mut out = 0.0;
        let vrs = vr(Var::X);
        // SAFETY: one value reference, one order, room for one value.
        unsafe { api().fmi3GetOutputDerivatives(me.ptr, &vrs, 1, &1, &mut out, 1) }
    });
}

#[test]
fn the_range_warning_names_the_fmi3_function_once_per_run() {
    // The default impact's rebound passes x = -x0, below which the tanh fit is
    // extrapolated: one warning, formatted on the stack with FMI 3.0's function name.
    let fmu = Fmu::cs();
    fmu.init();
    let h = 1e-3;
    for i in 0..2000 {
        let (s, _, early, _) = fmu.step(f64::from(i) * h, h);
        assert_eq!(s, OK, "{:?}", fmu.messages());
        assert!(!early, "early return was not asked for");
    }
    let warnings: Vec<String> = fmu
        .messages()
        .into_iter()
        .filter(|m| m.contains("restoring-force characteristic"))
        .collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].starts_with("fmi3DoStep: at t = ") && warnings[0].contains("x passed -0.045 m"),
        "{warnings:?}"
    );
}

// ---------------------------------------------------------------------------------
// The interface-aware calling sequence, Co-Simulation event mode in FMU
// states, every variable readable, and the Co-Simulation flags of FMI 3.0.2 section
// 4.2. Each test failed on the main branch before the fix (see the commit message).
// ---------------------------------------------------------------------------------

/// Serializes the instance's current state (get, size, serialize, free).
fn serialized(f: &Fmu) -> Vec<u8> {
    // SAFETY: a live instance; arrays of the sizes given.
    unsafe {
        let mut s: fmi3FMUState = std::ptr::null_mut();
        assert_eq!(
            api().fmi3GetFMUState(f.ptr, &mut s),
            OK,
            "{:?}",
            f.messages()
        );
        let mut n = 0;
        assert_eq!(api().fmi3SerializedFMUStateSize(f.ptr, s, &mut n), OK);
        let mut bytes = vec![0u8; n];
        assert_eq!(
            api().fmi3SerializeFMUState(f.ptr, s, bytes.as_mut_ptr(), n),
            OK
        );
        assert_eq!(api().fmi3FreeFMUState(f.ptr, &mut s), OK);
        bytes
    }
}

/// Deserializes `bytes` on `g` and sets it there; the status of the set.
fn restore(g: &Fmu, bytes: &[u8]) -> fmi3Status {
    // SAFETY: a live instance; `bytes` as serialized by this FMU.
    unsafe {
        let mut t: fmi3FMUState = std::ptr::null_mut();
        let d = api().fmi3DeserializeFMUState(g.ptr, bytes.as_ptr(), bytes.len(), &mut t);
        assert_eq!(d, OK, "{:?}", g.messages());
        let status = api().fmi3SetFMUState(g.ptr, t);
        assert_eq!(api().fmi3FreeFMUState(g.ptr, &mut t), OK);
        status
    }
}

/// Defect 3: a Co-Simulation state saved in event mode (eventModeUsed, right after
/// fmi3ExitInitializationMode) serializes, deserializes, and the restored instance
/// continues bit for bit as the original.
#[test]
fn a_co_simulation_state_saved_in_event_mode_round_trips_and_continues_identically() {
    let f = Fmu::new(false, true, false);
    f.init();
    let bytes = serialized(&f);
    let g = Fmu::new(false, true, false);
    g.init();
    assert_eq!(restore(&g, &bytes), OK, "{:?}", g.messages());
    // Both leave event mode and run 0.5 s of the default experiment (its impact).
    for h in [&f, &g] {
        assert_eq!(h.update(), OK);
        // SAFETY: a live instance.
        assert_eq!(unsafe { api().fmi3EnterStepMode(h.ptr) }, OK);
    }
    for i in 0..500 {
        let t = f64::from(i) * 1e-3;
        assert_eq!(f.step(t, 1e-3).0, OK);
        assert_eq!(g.step(t, 1e-3).0, OK);
    }
    for var in [Var::X, Var::V, Var::XMax, Var::ABodyMax, Var::FBaseMin] {
        assert_eq!(
            f.get(vr(var)).to_bits(),
            g.get(vr(var)).to_bits(),
            "{var:?}"
        );
    }
    // An instance without eventModeUsed can never be in event mode: refused, with a
    // message naming the option.
    let plain = Fmu::cs();
    plain.init();
    plain.expect(
        ERROR,
        &["fmi3SetFMUState", "event mode", "eventModeUsed = false"],
        |p| restore(p, &bytes),
    );
}

/// Reads every Float64 variable of the FMI 3.0 model description (the table's Reals,
/// `time`, the event indicators), as the Reference FMUs' fmusim does after
/// initialization; panics on any status but OK.
fn read_every_float64(f: &Fmu) -> Vec<f64> {
    VARIABLES
        .iter()
        .filter(|v| v.base_type == qzs_isolator::fmi::variables::BaseType::Real)
        .map(|v| v.value_reference)
        .chain([TIME_VALUE_REFERENCE])
        .chain((0..EVENT_INDICATORS as u32).map(|i| FIRST_INDICATOR + i))
        .map(|r| f.get(r))
        .collect()
}

/// Defect 4: the declared locals event_indicator_0..4 are readable on a
/// Co-Simulation instance (FMI 3.0.2 section 4.2.1: in Step Mode fmi3Get{VariableType}
/// returns values for all variables), and reading them leaves the instance running.
/// What they show there: the indicators of the co-simulation's own discrete state,
/// which has handled every switch up to the communication point, so each is the
/// (positive) distance to the next switch of its kind; at the start they are Model
/// Exchange's numbers (the same start state, the same discrete state).
#[test]
fn every_declared_variable_is_readable_on_a_co_simulation_instance() {
    let cs = Fmu::cs();
    cs.init();
    let me = Fmu::me();
    me.init();
    let first = FIRST_INDICATOR;
    for i in 0..EVENT_INDICATORS as u32 {
        assert_eq!(
            cs.get(first + i).to_bits(),
            me.get(first + i).to_bits(),
            "indicator {i} at the start"
        );
    }
    // The default run at 1 ms, every variable read after each step (fmusim's loop).
    for step in 0..2000 {
        let t = f64::from(step) * 1e-3;
        assert_eq!(cs.step(t, 1e-3).0, OK, "{:?}", cs.messages());
        let values = read_every_float64(&cs);
        assert!(values.iter().all(|v| v.is_finite()), "t = {t}: {values:?}");
        let z = &values[values.len() - EVENT_INDICATORS..];
        assert!(z.iter().all(|&z| z > 0.0), "t = {t}: indicators {z:?}");
    }
    // Int32 and Boolean too, once, and the instance still steps.
    for v in VARIABLES {
        // SAFETY: a live instance, one value reference and room for one value.
        let status = unsafe {
            match v.base_type {
                qzs_isolator::fmi::variables::BaseType::Integer => {
                    let mut x = 0i32;
                    api().fmi3GetInt32(cs.ptr, &v.value_reference, 1, &mut x, 1)
                }
                qzs_isolator::fmi::variables::BaseType::Boolean => {
                    let mut x = false;
                    api().fmi3GetBoolean(cs.ptr, &v.value_reference, 1, &mut x, 1)
                }
                qzs_isolator::fmi::variables::BaseType::Real => OK,
            }
        };
        assert_eq!(status, OK, "{}: {:?}", v.name, cs.messages());
    }
    // SAFETY: a live instance.
    assert_eq!(unsafe { api().fmi3Terminate(cs.ptr) }, OK);
    read_every_float64(&cs);
}

/// FMI 3.0.2 section 4.2.1: eventHandlingNeeded is for an event "the importer has to"
/// handle in Event Mode. This FMU locates and handles all its events (stops, sticking,
/// breakaway, kinks, extremes) inside the step, so with eventModeUsed it never asks,
/// over the default run with its stops and kinks (tests above: at least 4 events).
#[test]
fn event_handling_is_never_needed_as_the_fmu_handles_its_events_inside_the_step() {
    for early_return in [false, true] {
        let f = Fmu::new(false, true, early_return);
        f.init();
        assert_eq!(f.update(), OK);
        // SAFETY: a live instance.
        assert_eq!(unsafe { api().fmi3EnterStepMode(f.ptr) }, OK);
        let (mut t, mut early_returns) = (0.0f64, 0);
        while t < 2.0 - 1e-9 {
            // The next point of the 10 ms grid (after an early return, off it).
            let next = ((t / 1e-2 + 1e-6).floor() + 1.0) * 1e-2;
            let (s, event, early, last) = f.step(t, next - t);
            assert_eq!(s, OK);
            assert!(!event, "eventHandlingNeeded at t = {last}");
            early_returns += usize::from(early);
            t = last;
        }
        // With early return the step still returns at the FMU's events (the reason
        // "the FMU's request for a communication point": section 4.2.1, earlyReturn).
        assert_eq!(early_returns > 0, early_return);
    }
}

/// One call of the callback: (time, intermediateVariableSetRequested,
/// intermediateVariableGetAllowed, intermediateStepFinished, the status of an
/// fmi3GetFloat64 made inside).
type Heard3 = (f64, bool, bool, bool, Option<fmi3Status>);

/// What the callback saw, and what a read from inside it returned.
#[derive(Default)]
struct Callback {
    instance: Mutex<Option<usize>>,
    calls: Mutex<Vec<Heard3>>,
    read_inside: bool,
    /// What the FMU logged to this environment: (status, message).
    log: Mutex<Vec<(fmi3Status, String)>>,
}

/// The log callback of an instance whose environment is a `Callback`.
unsafe extern "C" fn log_into_callback(
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    _category: fmi3String,
    message: fmi3String,
) {
    // SAFETY: the environment is a `Callback` (see the test), which outlives the
    // instance; the message is a NUL-terminated string.
    let (cb, text) = unsafe { (&*env.cast::<Callback>(), CStr::from_ptr(message)) };
    let text = text.to_string_lossy().into_owned();
    cb.log.lock().unwrap().push((status, text));
}

unsafe extern "C" fn recording_update(
    env: fmi3InstanceEnvironment,
    time: fmi3Float64,
    set_requested: fmi3Boolean,
    get_allowed: fmi3Boolean,
    finished: fmi3Boolean,
    _can_return_early: fmi3Boolean,
    early_return_requested: *mut fmi3Boolean,
    _early_return_time: *mut fmi3Float64,
) {
    // SAFETY: the environment is a `Callback` (see the tests); the pointer is the FMU's.
    let cb = unsafe { &*env.cast::<Callback>() };
    let mut status = None;
    if cb.read_inside
        && let Some(ptr) = *cb.instance.lock().unwrap()
    {
        let (r, mut v) = (vr(Var::X), 0.0);
        // SAFETY: the live instance that is calling back (FMI allows calls into it
        // from the callback; the calling-sequence table decides which).
        status = Some(unsafe { api().fmi3GetFloat64(ptr as fmi3Instance, &r, 1, &mut v, 1) });
    }
    cb.calls
        .lock()
        .unwrap()
        .push((time, set_requested, get_allowed, finished, status));
    // SAFETY: the FMU's pointer to its local.
    unsafe { *early_return_requested = false };
}

/// A Co-Simulation instance with `cb` as the environment of `recording_update`.
fn with_callback(cb: &Callback) -> Fmu {
    with_callback_requiring(cb, &[]).expect("instantiated")
}

/// [`with_callback`], asking for `required` as intermediate variables and logging into
/// `cb.log`; `None` if instantiation is refused.
fn with_callback_requiring(cb: &Callback, required: &[fmi3ValueReference]) -> Option<Fmu> {
    let token = CString::new(instantiation_token()).unwrap();
    let env = std::ptr::from_ref(cb).cast_mut().cast::<c_void>();
    // SAFETY: valid strings, array and callbacks; `cb` outlives the instance.
    let ptr = unsafe {
        api().fmi3InstantiateCoSimulation(
            c"cb".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            true,
            false,
            false,
            if required.is_empty() {
                std::ptr::null()
            } else {
                required.as_ptr()
            },
            required.len(),
            env,
            Some(log_into_callback),
            Some(recording_update),
        )
    };
    if ptr.is_null() {
        return None;
    }
    *cb.instance.lock().unwrap() = Some(ptr as usize);
    Some(Fmu {
        ptr,
        log: Box::default(),
    })
}

/// FMI 3.0.2 section 4.2.5: the callback follows an accepted step of the FMU's
/// integrator (its point is on the trajectory): intermediateStepFinished = true;
/// no variable is intermediateUpdate="true", so neither get nor set is offered.
#[test]
fn the_intermediate_update_follows_accepted_steps_and_offers_no_variables() {
    let cb = Callback::default();
    let f = with_callback(&cb);
    f.init();
    for i in 0..200 {
        assert_eq!(f.step(f64::from(i) * 1e-2, 1e-2).0, OK);
    }
    let calls = cb.calls.lock().unwrap().clone();
    assert!(calls.len() >= 4, "{calls:?}");
    for &(time, set_requested, get_allowed, finished, _) in &calls {
        assert!(finished, "intermediateStepFinished at t = {time}");
        assert!(!set_requested && !get_allowed, "at t = {time}");
    }
}

/// An importer that asks for intermediate variables (fmusim's
/// --record-intermediate-values passes every output it records) gets an instance, with
/// a warning that none is available inside the callback, instead of a refusal that
/// loses its run; the callback then says so (intermediateVariableGetAllowed = false),
/// and the run gives the results of one without the request.
#[test]
fn required_intermediate_variables_are_accepted_with_a_warning() {
    let plain = Fmu::cs();
    plain.init();
    let cb = Callback::default();
    let required = [vr(Var::X), vr(Var::XMax), vr(Var::ABody)];
    let f = with_callback_requiring(&cb, &required)
        .unwrap_or_else(|| panic!("refused: {:?}", cb.log.lock().unwrap()));
    let warned: Vec<_> = cb.log.lock().unwrap().clone();
    assert!(
        warned
            .iter()
            .any(|(status, m)| *status == fmi3Status_fmi3Warning
                && m.contains("nRequiredIntermediateVariables = 3")
                && m.contains("intermediateVariableGetAllowed = false")),
        "{warned:?}"
    );
    f.init();
    for i in 0..200 {
        let t = f64::from(i) * 1e-2;
        assert_eq!(f.step(t, 1e-2).0, OK);
        assert_eq!(plain.step(t, 1e-2).0, OK);
    }
    let calls = cb.calls.lock().unwrap().clone();
    assert!(!calls.is_empty());
    assert!(
        calls.iter().all(|&(_, set, get, _, _)| !set && !get),
        "{calls:?}"
    );
    // Stepping in rounds that stop at events gives the plain run's results, bit for bit.
    for var in [Var::X, Var::XMax, Var::ABody] {
        assert_eq!(
            f.get(vr(var)).to_bits(),
            plain.get(vr(var)).to_bits(),
            "{var:?}"
        );
    }
}

/// intermediateVariableGetAllowed = false is kept: a read inside the callback is an
/// illegal call (Intermediate Update Mode allows fmi3Get{VariableType} only for
/// intermediate variables, and only if allowed), and the step it interrupted then
/// fails with fmi3Error instead of going on.
#[test]
fn a_variable_read_inside_the_intermediate_update_is_refused() {
    let cb = Callback {
        read_inside: true,
        ..Callback::default()
    };
    let f = with_callback(&cb);
    f.init();
    let mut status = OK;
    for i in 0..200 {
        status = f.step(f64::from(i) * 1e-2, 1e-2).0;
        if status != OK {
            break;
        }
    }
    assert_eq!(status, ERROR);
    let calls = cb.calls.lock().unwrap().clone();
    assert_eq!(calls.len(), 1, "{calls:?}");
    assert_eq!(calls[0].4, Some(ERROR));
    // In error now: only reading, FMU state, reset and free remain.
    assert_eq!(f.step(calls[0].0, 1e-2).0, ERROR);
}

/// Defect 5, FMI 3.0: the functions of one interface are refused on an instance of
/// the other in every state where the table would otherwise look at them, with a
/// message naming the interface; the instance is then in error.
#[test]
fn functions_of_the_other_interface_are_refused_naming_it() {
    type Call = fn(&Fmu) -> fmi3Status;
    // SAFETY (each call): a live instance, valid arguments.
    let co_simulation_only: [(&str, Call); 3] = [
        ("fmi3DoStep", |f| f.step(0.0, 1e-3).0),
        ("fmi3EnterStepMode", |f| unsafe {
            api().fmi3EnterStepMode(f.ptr)
        }),
        ("fmi3GetOutputDerivatives", |f| unsafe {
            let (r, o, mut v) = (vr(Var::X), 1, 0.0);
            api().fmi3GetOutputDerivatives(f.ptr, &r, 1, &o, &mut v, 1)
        }),
    ];
    let model_exchange_only: [(&str, Call); 6] = [
        ("fmi3GetEventIndicators", |f| unsafe {
            let mut z = [0.0; EVENT_INDICATORS];
            api().fmi3GetEventIndicators(f.ptr, z.as_mut_ptr(), z.len())
        }),
        ("fmi3GetContinuousStates", |f| unsafe {
            let mut x = vec![0.0; STATES.len()];
            api().fmi3GetContinuousStates(f.ptr, x.as_mut_ptr(), x.len())
        }),
        ("fmi3GetNumberOfEventIndicators", |f| unsafe {
            let mut n = 0;
            api().fmi3GetNumberOfEventIndicators(f.ptr, &mut n)
        }),
        ("fmi3SetTime", |f| unsafe { api().fmi3SetTime(f.ptr, 0.0) }),
        ("fmi3EnterContinuousTimeMode", |f| unsafe {
            api().fmi3EnterContinuousTimeMode(f.ptr)
        }),
        ("fmi3GetContinuousStateDerivatives", |f| unsafe {
            let mut x = vec![0.0; STATES.len()];
            api().fmi3GetContinuousStateDerivatives(f.ptr, x.as_mut_ptr(), x.len())
        }),
    ];
    let cases = co_simulation_only
        .iter()
        .map(|c| (c, Fmu::me as fn() -> Fmu, "Model Exchange", "Co-Simulation"))
        .chain(
            model_exchange_only
                .iter()
                .map(|c| (c, Fmu::cs as fn() -> Fmu, "Co-Simulation", "Model Exchange")),
        );
    for ((name, call), make, this, other) in cases {
        // Initialization mode and after it (event mode of ME, step mode of CS).
        for initialized in [true, false] {
            let f = make();
            // SAFETY: a live instance.
            unsafe {
                assert_eq!(
                    api().fmi3EnterInitializationMode(f.ptr, false, 0.0, 0.0, false, 0.0),
                    OK
                );
                if initialized {
                    assert_eq!(api().fmi3ExitInitializationMode(f.ptr), OK);
                }
            }
            let message = format!(
                "{name}: this instance was instantiated for {this}; the function belongs to {other}"
            );
            f.expect(ERROR, &[&message], call);
            f.expect(
                ERROR,
                &["fmi3SetFloat64: illegal call in state error"],
                |f| f.set(vr(Var::ABase), 0.0),
            );
        }
    }
}

/// FMI 3.0.2 section 2.3.3 (Initialization Mode, "Allowed Function Calls"):
/// fmi3GetNominalsOfContinuousStates and fmi3GetContinuousStateDerivatives are
/// allowed there; a refusal would move the instance to the error state and lose the
/// importer's run.
#[test]
fn nominals_and_derivatives_are_read_in_initialization_mode() {
    let f = Fmu::me();
    let mut nominals = vec![f64::NAN; STATES.len()];
    let mut dx = vec![f64::NAN; STATES.len()];
    // SAFETY: a live instance and arrays of the lengths passed.
    unsafe {
        assert_eq!(
            api().fmi3EnterInitializationMode(f.ptr, false, 0.0, 0.0, false, 0.0),
            OK
        );
        assert_eq!(
            api().fmi3GetNominalsOfContinuousStates(f.ptr, nominals.as_mut_ptr(), nominals.len()),
            OK
        );
        assert_eq!(
            api().fmi3GetContinuousStateDerivatives(f.ptr, dx.as_mut_ptr(), dx.len()),
            OK
        );
        assert_eq!(api().fmi3ExitInitializationMode(f.ptr), OK);
    }
    // "It is required that nominals[i] > 0.0" (FMI 3.0.2 section 2.3.3).
    assert!(
        nominals.iter().all(|&n| n > 0.0 && n.is_finite()),
        "{nominals:?}"
    );
    assert!(dx.iter().all(|v| v.is_finite()), "{dx:?}");
}

/// The event indicators of a Co-Simulation instance (the Float64 variables
/// `event_indicator_0..4`) show an input set since the last step, as every other
/// output does: `a_base` set in Step Mode at the start gives the indicators of an
/// instance that started with that `a_base`. The two are the same point with the same
/// inputs, computed by the same model, so they agree to the last bits (1e-12
/// relative: the pending input is applied to a copy, the other at construction).
#[test]
fn co_simulation_event_indicators_show_an_input_set_since_the_last_step() {
    let a_base = vr(Var::ABase);
    let read = |f: &Fmu| -> Vec<f64> {
        (0..EVENT_INDICATORS as u32)
            .map(|i| f.get(FIRST_INDICATOR + i))
            .collect()
    };
    // A body held by constant friction (level b0/2 = 50 kN, far above the spring's
    // and gravity's pull), so that the breakaway indicator (the friction level
    // minus the applied force) moves with a_base.
    let held = || {
        let f = Fmu::cs();
        let model = vr(Var::FrictionModel);
        // SAFETY: one value reference, one value.
        let s = unsafe { api().fmi3SetInt32(f.ptr, &model, 1, &1, 1) };
        assert_eq!(s, OK);
        assert_eq!(f.set(vr(Var::B0), 1e5), OK);
        assert_eq!(f.set(vr(Var::VStart), 0.0), OK);
        f
    };
    let before = held();
    before.init();
    let z_held = read(&before);
    assert_eq!(before.set(a_base, 15.0), OK);
    let z_pending = read(&before);
    let started = held();
    assert_eq!(started.set(a_base, 15.0), OK);
    started.init();
    let z_started = read(&started);
    assert_ne!(
        z_held, z_started,
        "a_base must change an indicator for this test"
    );
    for (i, (p, s)) in z_pending.iter().zip(&z_started).enumerate() {
        assert!(
            (p - s).abs() <= 1e-12 * s.abs().max(1.0),
            "indicator {i}: {p} with a_base set since the last step, {s} from the start"
        );
    }
}
