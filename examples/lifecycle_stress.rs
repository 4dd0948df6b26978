//! Drives the FMU binary through its C API, as a host does, for many complete life
//! cycles: instantiate, set parameters, initialize, step with a changing input, read
//! outputs, get / serialize / deserialize / set / free FMU states, the refused calls
//! that allocate error messages, reset, terminate and free. Meant to run under
//! valgrind memcheck (`scripts/valgrind-check`): every cycle must give back all it
//! took, and no call may touch memory it does not own.
//!
//! Usage: `lifecycle_stress [LIBRARY] [CYCLES]`; by default the `libqzs_isolator.so`
//! next to this example's directory and 10 000 cycles.

#[path = "support/fmi_api.rs"]
mod fmi_api;

use fmi_api::Api;
use fmi_sys::fmi2::*;
use std::ffi::CString;
use std::path::PathBuf;

const OK: fmi2Status = fmi2Status_fmi2OK;
const ERROR: fmi2Status = fmi2Status_fmi2Error;
const A_BASE: u32 = 200;
const OUTPUTS: [u32; 10] = [300, 301, 302, 303, 304, 305, 306, 307, 308, 309];
const STUCK: u32 = 310;
const SPRING_MODEL: u32 = 100;
const FRICTION_MODEL: u32 = 101;
const C_V: u32 = 16;
const X_STROKE_MAX: u32 = 20;
const END_STOPS: u32 = 103;

fn check(what: &str, got: fmi2Status, expected: fmi2Status) {
    assert_eq!(got, expected, "{what}: status {got}, expected {expected}");
}

/// One life cycle of an instance; returns the final displacement.
///
/// # Safety
/// `api` holds the FMU's functions.
unsafe fn cycle(api: &Api, i: u32, callbacks: &fmi2CallbackFunctions, guid: &CString) -> f64 {
    let name = CString::new(format!("stress_{i}")).unwrap();
    let logging = i32::from(i.is_multiple_of(5));
    // SAFETY (all calls below): valid pointers, arrays of the lengths passed, and `c`
    // live until fmi2FreeInstance at the end.
    unsafe {
        // A refused instantiation now and then: its message is allocated and freed.
        if i.is_multiple_of(10) {
            let wrong = (api.instantiate.unwrap())(
                name.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                c"{not-this-fmu}".as_ptr(),
                std::ptr::null(),
                callbacks,
                0,
                logging,
            );
            assert!(wrong.is_null());
        }
        let c = (api.instantiate.unwrap())(
            name.as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            c"file:///tmp/qzs%20isolator/resources".as_ptr(),
            callbacks,
            0,
            logging,
        );
        assert!(!c.is_null(), "fmi2Instantiate failed in cycle {i}");
        if i.is_multiple_of(7) {
            let categories = [c"logEvents".as_ptr(), c"logNoSuchCategory".as_ptr()];
            (api.set_debug_logging.unwrap())(c, 1, 2, categories.as_ptr());
        }
        check(
            "fmi2SetInteger",
            (api.set_integer.unwrap())(c, &SPRING_MODEL, 1, &(1 + (i % 3) as i32)),
            OK,
        );
        check(
            "fmi2SetInteger",
            (api.set_integer.unwrap())(c, &FRICTION_MODEL, 1, &((i % 3) as i32)),
            OK,
        );
        check(
            "fmi2SetReal",
            (api.set_real.unwrap())(c, &C_V, 1, &50.0),
            OK,
        );
        if i % 2 == 1 {
            // End stops close enough to be hit within the 20 ms: the contact's code runs.
            check(
                "fmi2SetBoolean",
                (api.set_boolean.unwrap())(c, &END_STOPS, 1, &1),
                OK,
            );
            check(
                "fmi2SetReal",
                (api.set_real.unwrap())(c, &X_STROKE_MAX, 1, &0.03),
                OK,
            );
        }
        check(
            "fmi2SetupExperiment",
            (api.setup_experiment.unwrap())(c, 1, 1e-8, 0.0, 1, 10.0),
            OK,
        );
        check("fmi2Enter", (api.enter_initialization_mode.unwrap())(c), OK);
        check("fmi2Exit", (api.exit_initialization_mode.unwrap())(c), OK);

        let h = 1e-3;
        let mut outputs = [0.0; 10];
        let mut stuck = 0;
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        for k in 0..20 {
            let t = f64::from(k) * h;
            let a = 30.0 * (40.0 * t + f64::from(i)).sin();
            check(
                "fmi2SetReal",
                (api.set_real.unwrap())(c, &A_BASE, 1, &a),
                OK,
            );
            check("fmi2DoStep", (api.do_step.unwrap())(c, t, h, 1), OK);
            check(
                "fmi2GetReal",
                (api.get_real.unwrap())(c, OUTPUTS.as_ptr(), OUTPUTS.len(), outputs.as_mut_ptr()),
                OK,
            );
            check(
                "fmi2GetBoolean",
                (api.get_boolean.unwrap())(c, &STUCK, 1, &mut stuck),
                OK,
            );
            if k == 10 {
                // A new state, then the same slot overwritten.
                check(
                    "fmi2GetFMUstate",
                    (api.get_fmu_state.unwrap())(c, &mut state),
                    OK,
                );
                check(
                    "fmi2GetFMUstate",
                    (api.get_fmu_state.unwrap())(c, &mut state),
                    OK,
                );
            }
        }

        // Serialize the state, read it back, continue from it, free both.
        let mut size = 0;
        check(
            "fmi2SerializedFMUstateSize",
            (api.serialized_fmu_state_size.unwrap())(c, state, &mut size),
            OK,
        );
        let mut bytes = vec![0 as fmi2Byte; size];
        check(
            "fmi2SerializeFMUstate",
            (api.serialize_fmu_state.unwrap())(c, state, bytes.as_mut_ptr(), size),
            OK,
        );
        let mut copy: fmi2FMUstate = std::ptr::null_mut();
        check(
            "fmi2DeSerializeFMUstate",
            (api.de_serialize_fmu_state.unwrap())(c, bytes.as_ptr(), size, &mut copy),
            OK,
        );
        check("fmi2SetFMUstate", (api.set_fmu_state.unwrap())(c, copy), OK);
        check("fmi2DoStep", (api.do_step.unwrap())(c, 11.0 * h, h, 1), OK);
        check(
            "fmi2FreeFMUstate",
            (api.free_fmu_state.unwrap())(c, &mut copy),
            OK,
        );
        check(
            "fmi2FreeFMUstate",
            (api.free_fmu_state.unwrap())(c, &mut state),
            OK,
        );
        let mut t = 0.0;
        check(
            "fmi2GetRealStatus",
            (api.get_real_status.unwrap())(c, fmi2StatusKind_fmi2LastSuccessfulTime, &mut t),
            OK,
        );

        // Refused calls (each allocates its message), then recovery by reset.
        if i.is_multiple_of(3) {
            let garbage = [0x5a as fmi2Byte; 40];
            let mut none: fmi2FMUstate = std::ptr::null_mut();
            check(
                "fmi2DeSerializeFMUstate",
                (api.de_serialize_fmu_state.unwrap())(
                    c,
                    garbage.as_ptr(),
                    garbage.len(),
                    &mut none,
                ),
                ERROR,
            );
            check(
                "fmi2SetReal",
                (api.set_real.unwrap())(c, &A_BASE, 1, &f64::NAN),
                ERROR,
            );
            check("fmi2DoStep", (api.do_step.unwrap())(c, t, h, 1), ERROR);
            check("fmi2Reset", (api.reset.unwrap())(c), OK);
        } else {
            check("fmi2Terminate", (api.terminate.unwrap())(c), OK);
        }
        (api.free_instance.unwrap())(c);
        outputs[0]
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    // By default target/<profile>/libqzs_isolator.so, seen from
    // target/<profile>/examples/lifecycle_stress.
    let library = args.next().map_or_else(
        || fmi_api::cargo_library().expect("libqzs_isolator.so not found (cargo build first)"),
        PathBuf::from,
    );
    let cycles: u32 = args
        .next()
        .map_or(10_000, |n| n.parse().expect("CYCLES must be a number"));
    let api = Api::open(&library).unwrap_or_else(|e| panic!("{e}"));
    // fmi-sys's C logger formats each message and hands it to the `log` crate, which
    // has no logger installed here: messages are made and dropped, as in a quiet host.
    let callbacks = fmi_api::callbacks();
    let guid = CString::new(qzs_isolator::fmi::model_description::guid()).unwrap();
    let mut last = 0.0;
    for i in 0..cycles {
        // SAFETY: `api` holds the library's functions and keeps it loaded.
        last = unsafe { cycle(&api, i, &callbacks, &guid) };
        assert!(last.is_finite());
    }
    drop(api);
    println!(
        "{cycles} life cycles of {} done (last x = {last} m)",
        library.display()
    );
}
