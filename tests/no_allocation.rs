//! `fmi2DoStep` (and the rest of a co-simulation step: set the input, read the
//! outputs) does not allocate. The FMI functions are called in-process through the
//! rlib (`qzs_isolator::fmi::exports`), with logging off, under a counting global
//! allocator. This file holds only this test: the allocator is process-wide.

#[path = "../examples/support/fmi_api.rs"]
mod fmi_api; // for its callbacks

use fmi_sys::fmi2::*;
use qzs_isolator::fmi::exports::*;
use qzs_isolator::fmi::model_description::guid;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::CString;

/// Counts the allocations made by the thread that switched counting on.
struct Counting;

thread_local! {
    /// Const-initialized and without destructor: reading it never allocates.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    // Per thread too: the tests run in parallel, each counts only its own.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn note_allocation() {
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
    }
}

// SAFETY: every call is forwarded to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: forwarded with the caller's layout.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: forwarded with the caller's layout.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        // SAFETY: forwarded with the caller's pointer and layout.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded with the caller's pointer and layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The allocations `f` makes on this thread.
fn allocations_in(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.get();
    COUNTING.set(true);
    f();
    COUNTING.set(false);
    ALLOCATIONS.get() - before
}

const X: [u32; 10] = [300, 301, 302, 303, 304, 305, 306, 307, 308, 309];
const STUCK: u32 = 310;
const A_BASE: u32 = 200;

#[test]
fn do_step_and_a_whole_co_simulation_step_do_not_allocate() {
    // The counter works.
    assert!(allocations_in(|| drop(std::hint::black_box(vec![1u8; 64]))) >= 1);

    let callbacks = fmi_api::callbacks();
    let guid = CString::new(guid()).unwrap();
    // SAFETY: valid arguments; the instance is freed at the end.
    let c = unsafe {
        fmi2Instantiate(
            c"no_allocation".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            c"file:///tmp".as_ptr(),
            &callbacks,
            0,
            0, // logging off
        )
    };
    assert!(!c.is_null());
    let ok = fmi2Status_fmi2OK;
    // SAFETY (all calls below): a live instance and arrays of the lengths given.
    unsafe {
        assert_eq!(fmi2SetupExperiment(c, 1, 1e-8, 0.0, 0, 0.0), ok);
        assert_eq!(fmi2EnterInitializationMode(c), ok);
        assert_eq!(fmi2ExitInitializationMode(c), ok);
    }
    let h = 1e-3;

    // 1000 steps over the paper's impact: stops, kinks and mode switches included.
    let during_steps = allocations_in(|| {
        for i in 0..1000 {
            // SAFETY: as above.
            let s = unsafe { fmi2DoStep(c, f64::from(i) * h, h, 1) };
            assert_eq!(s, ok);
        }
    });
    assert_eq!(during_steps, 0, "allocations in 1000 fmi2DoStep calls");

    // Co-simulation steps `from..to` with a base excitation, reading every output
    // each step; returns the allocations they made.
    let mut outputs = [0.0; 10];
    let mut stuck = 0;
    let mut co_simulate = |from: u32, to: u32| {
        allocations_in(|| {
            for i in from..to {
                let t = f64::from(i) * h;
                let a_base = 40.0 * (25.0 * t).sin();
                // SAFETY: as above.
                unsafe {
                    assert_eq!(fmi2SetReal(c, &A_BASE, 1, &a_base), ok);
                    assert_eq!(fmi2DoStep(c, t, h, 1), ok);
                    assert_eq!(
                        fmi2GetReal(c, X.as_ptr(), X.len(), outputs.as_mut_ptr()),
                        ok
                    );
                    assert_eq!(fmi2GetBoolean(c, &STUCK, 1, &mut stuck), ok);
                }
            }
        })
    };
    // The rebound passes x = -x0 in the first 1000, below which the tanh fit is
    // extrapolated: the FMU logs that warning once per run, formatted on the stack
    // (the host's logger, fmi-sys's, copies it with C's malloc, which this Rust
    // allocator does not see). Nothing allocates.
    let during_co_simulation = co_simulate(1000, 2000);
    assert_eq!(
        during_co_simulation, 0,
        "allocations in 1000 co-simulation steps, the range warning included"
    );
    // After it, 1000 more co-simulation steps allocate nothing at all.
    let after_the_warning = co_simulate(2000, 3000);
    assert_eq!(
        after_the_warning, 0,
        "allocations in 1000 co-simulation steps"
    );
    assert!(outputs.iter().all(|v| v.is_finite()));

    // SAFETY: freed once.
    unsafe { fmi2FreeInstance(c) };
}

/// The same for the FMI 3.0 functions, with event mode and early return on: a master
/// that returns early at each event, passes through event mode there (of its own
/// accord: the FMU, which handles its events inside the step, never asks) and goes
/// on. Apart from the one range warning (formatted with the FMI 3.0 function's name,
/// once per run), nothing allocates.
#[test]
fn fmi3_steps_with_event_mode_and_early_return_do_not_allocate() {
    use fmi_sys::fmi3::fmi3Status_fmi3OK as OK3;
    use qzs_isolator::fmi::fmi3::exports::*;
    use qzs_isolator::fmi::fmi3::model_description::instantiation_token;
    let token = CString::new(instantiation_token()).unwrap();
    // SAFETY: valid strings; a NULL environment and logger and no callback are allowed.
    let c = unsafe {
        fmi3InstantiateCoSimulation(
            c"no_allocation3".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            false,
            true,
            true,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
            None,
            None,
        )
    };
    assert!(!c.is_null());
    let mut flags = [false; 5];
    let mut next_time = 0.0;
    let mut update = || {
        let [a, b, d, e, f] = &mut flags;
        // SAFETY: a live instance and valid output pointers.
        unsafe { fmi3UpdateDiscreteStates(c, a, b, d, e, f, &mut next_time) }
    };
    // SAFETY: a live instance.
    unsafe {
        assert_eq!(
            fmi3EnterInitializationMode(c, true, 1e-8, 0.0, false, 0.0),
            OK3
        );
        assert_eq!(fmi3ExitInitializationMode(c), OK3);
        assert_eq!(update(), OK3);
        assert_eq!(fmi3EnterStepMode(c), OK3);
    }
    let h = 1e-3;
    let (mut t, mut i, mut events) = (0.0f64, 0u32, 0);
    let mut outputs = [0.0; 10];
    let mut stuck = false;
    let mut co_simulate = |to: u32| {
        allocations_in(|| {
            while i < to {
                let next = f64::from(i + 1) * h;
                let a_base = 40.0 * (25.0 * t).sin();
                let (mut handle, mut terminate, mut early, mut last) = (false, false, false, 0.0);
                // SAFETY: a live instance, arrays and outputs of the sizes given.
                unsafe {
                    assert_eq!(fmi3SetFloat64(c, &A_BASE, 1, &a_base, 1), OK3);
                    let s = fmi3DoStep(
                        c,
                        t,
                        next - t,
                        true,
                        &mut handle,
                        &mut terminate,
                        &mut early,
                        &mut last,
                    );
                    assert_eq!(s, OK3);
                    assert_eq!(
                        fmi3GetFloat64(c, X.as_ptr(), X.len(), outputs.as_mut_ptr(), 10),
                        OK3
                    );
                    assert_eq!(fmi3GetBoolean(c, &STUCK, 1, &mut stuck, 1), OK3);
                    assert!(!handle, "eventHandlingNeeded at t = {last}");
                    if early {
                        events += 1;
                        assert_eq!(fmi3EnterEventMode(c), OK3);
                        assert_eq!(update(), OK3);
                        assert_eq!(fmi3EnterStepMode(c), OK3);
                    }
                }
                if early {
                    t = last;
                } else {
                    t = next;
                    i += 1;
                }
            }
        })
    };
    // The first 1000 steps include the range warning, formatted with the FMI 3.0
    // function's name on the stack: no allocation either.
    let first = co_simulate(1000);
    assert_eq!(
        first, 0,
        "allocations in the first 1000 steps, the range warning included"
    );
    let rest = co_simulate(3000);
    assert_eq!(rest, 0, "allocations in 2000 steps after the warning");
    assert!(
        events > 0,
        "the base excitation makes the body slide and stop (early returns there)"
    );
    assert!(outputs.iter().all(|v| v.is_finite()));
    // SAFETY: freed once.
    unsafe { fmi3FreeInstance(c) };
}
