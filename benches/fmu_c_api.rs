//! Benchmarks of the built FMU binary through its FMI 2.0 C API, as a native
//! co-simulation master calls it (the release library of `./build-fmu`, loaded with
//! libloading; `QZS_FMU_LIB` overrides the path):
//!
//! - the default experiment: instantiate, setup (tolerance 1e-8, 0..2 s), initialize,
//!   2000 `fmi2DoStep` of 1 ms with `fmi2GetReal` of four outputs after each, terminate,
//!   free: time per run; and the same through the FMI 3.0 functions;
//! - one `fmi2DoStep` at 10 us communication steps, debug logging off: the mean over
//!   the whole 2 s impact (200 000 calls, events included), with and without reading
//!   four outputs after each step.
//!
//! Before the benchmarks, the same 200 000 `fmi2DoStep` calls are made in-process
//! (this crate's `fmi::exports`, the code the library is built from) under a counting
//! global allocator; the count is printed and written to
//! `target/report/bench/fmu_c_api_alloc.json`.
//!
//! Run: `./build-fmu && cargo bench --bench fmu_c_api`. 20 samples, ~2 s each.

#[path = "../examples/support/fmi_api.rs"]
mod fmi_api;

use std::alloc::{GlobalAlloc, Layout, System};
use std::hint::black_box;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use fmi_api::{Api, Instance, OK, vr};
use qzs_isolator::fmi::fmi3::model_description::instantiation_token;
use std::ffi::{CStr, CString};

/// Counts allocations (and reallocations) made by this process's Rust code.
struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract is passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract is passed on.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract is passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const TOLERANCE: f64 = 1e-8;
const STOP: f64 = 2.0;
/// Communication steps of the default experiment and of the small-step benchmark.
const DEFAULT_STEP: f64 = 1e-3;
const SMALL_STEP: f64 = 1e-5;
const SMALL_STEPS_PER_RUN: u32 = 200_000;

fn outputs() -> [u32; 4] {
    [vr("x"), vr("v"), vr("F_base"), vr("a_body")]
}

/// The default experiment, life cycle included; returns the last outputs.
fn default_run(fmu: &Api, vrs: &[u32; 4]) -> [f64; 4] {
    let mut inst = Instance::new(fmu, "bench");
    inst.setup(TOLERANCE, 0.0, Some(STOP));
    inst.initialize();
    let mut values = [0.0; 4];
    for i in 0..2000u32 {
        let t = f64::from(i) * DEFAULT_STEP;
        assert_eq!(inst.do_step(t, DEFAULT_STEP), OK);
        assert_eq!(inst.get_reals(vrs, &mut values), OK);
        black_box(&values);
    }
    inst.terminate();
    values
}

fn bench_default_run(c: &mut Criterion) {
    let fmu = Api::open_release().expect("FMU library");
    let vrs = outputs();
    c.bench_function(
        "fmu_c_api/default run 2 s, 1 ms steps, GetReal x4, tol 1e-8",
        |b| b.iter(|| default_run(&fmu, &vrs)),
    );
}

/// The same default run through the FMI 3.0 functions of the same library
/// (fmi3InstantiateCoSimulation, fmi3EnterInitializationMode, fmi3DoStep,
/// fmi3GetFloat64), without event mode or early return; returns the last outputs.
fn default_run_fmi3(fmu: &fmi_sys::fmi3::Fmi3Binding, token: &CStr, vrs: &[u32; 4]) -> [f64; 4] {
    let mut values = [0.0; 4];
    // SAFETY: the FMI 3.0 calling sequence on one live instance, with valid strings and
    // pointers for the counts given; a NULL environment and logger are allowed.
    unsafe {
        let inst = fmu.fmi3InstantiateCoSimulation(
            c"bench3".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            false,
            false,
            false,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
            None,
            None,
        );
        assert!(!inst.is_null());
        assert_eq!(
            fmu.fmi3EnterInitializationMode(inst, true, TOLERANCE, 0.0, true, STOP),
            0
        );
        assert_eq!(fmu.fmi3ExitInitializationMode(inst), 0);
        let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
        for i in 0..2000u32 {
            let t = f64::from(i) * DEFAULT_STEP;
            let s = fmu.fmi3DoStep(
                inst,
                t,
                DEFAULT_STEP,
                true,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            );
            assert_eq!(s, 0);
            let s = fmu.fmi3GetFloat64(inst, vrs.as_ptr(), 4, values.as_mut_ptr(), 4);
            assert_eq!(s, 0);
            black_box(&values);
        }
        assert_eq!(fmu.fmi3Terminate(inst), 0);
        fmu.fmi3FreeInstance(inst);
    }
    values
}

fn bench_default_run_fmi3(c: &mut Criterion) {
    // SAFETY: the FMU's library (as Api::open_release loads it).
    let fmu = unsafe { fmi_sys::fmi3::Fmi3Binding::new(fmi_api::release_library()) }
        .expect("FMU library with the fmi3 functions");
    let token = CString::new(instantiation_token()).expect("no NUL");
    let vrs = outputs();
    let fmi2 = Api::open_release().expect("FMU library");
    assert_eq!(
        default_run_fmi3(&fmu, &token, &vrs),
        default_run(&fmi2, &vrs),
        "FMI 3.0 and 2.0 give the same outputs"
    );
    c.bench_function(
        "fmu_c_api/fmi3 default run 2 s, 1 ms steps, GetFloat64 x4, tol 1e-8",
        |b| b.iter(|| default_run_fmi3(&fmu, &token, &vrs)),
    );
}

/// An instance at the start of the 2 s impact, stepped at 10 us; restarted (untimed)
/// when it reaches the stop time, so every timed call is part of an impact.
struct SmallSteps<'a> {
    inst: Instance<'a>,
    step: u32,
}

impl<'a> SmallSteps<'a> {
    fn new(fmu: &'a Api) -> Self {
        let mut s = Self {
            inst: Instance::new(fmu, "bench-10us"),
            step: 0,
        };
        s.restart();
        s
    }

    fn restart(&mut self) {
        self.inst.reset();
        self.inst.setup(TOLERANCE, 0.0, Some(STOP));
        self.inst.initialize();
        self.step = 0;
    }

    /// Time of `iters` calls of `fmi2DoStep` (and `read` after each).
    fn time(&mut self, iters: u64, mut read: impl FnMut(&Instance)) -> Duration {
        let mut total = Duration::ZERO;
        let mut left = iters;
        while left > 0 {
            if self.step == SMALL_STEPS_PER_RUN {
                self.restart();
            }
            let n = left.min(u64::from(SMALL_STEPS_PER_RUN - self.step)) as u32;
            let start = Instant::now();
            for i in self.step..self.step + n {
                let t = f64::from(i) * SMALL_STEP;
                let s = self.inst.do_step(black_box(t), SMALL_STEP);
                debug_assert_eq!(s, OK);
                black_box(s);
                read(&self.inst);
            }
            total += start.elapsed();
            self.step += n;
            left -= u64::from(n);
        }
        total
    }
}

fn bench_small_steps(c: &mut Criterion) {
    let fmu = Api::open_release().expect("FMU library");
    let vrs = outputs();
    let mut steps = SmallSteps::new(&fmu);
    c.bench_function("fmu_c_api/one fmi2DoStep at 10 us steps", |b| {
        b.iter_custom(|iters| steps.time(iters, |_| {}))
    });
    let mut values = [0.0; 4];
    c.bench_function(
        "fmu_c_api/one fmi2DoStep + GetReal x4 at 10 us steps",
        |b| {
            b.iter_custom(|iters| {
                steps.time(iters, |inst| {
                    inst.get_reals(&vrs, &mut values);
                    black_box(&values);
                })
            })
        },
    );
}

/// Allocations made by 200 000 calls of `fmi2DoStep` at 10 us (a whole 2 s impact),
/// in-process through this crate's exports, logging off.
fn count_do_step_allocations() -> u64 {
    use fmi_sys::fmi2::*;
    use qzs_isolator::fmi::exports;
    let callbacks = fmi_api::callbacks();
    let guid = std::ffi::CString::new(qzs_isolator::fmi::model_description::guid()).unwrap();
    // SAFETY: valid arguments throughout, as a host passes them; one instance, freed
    // at the end.
    unsafe {
        let c = exports::fmi2Instantiate(
            c"alloc-check".as_ptr(),
            fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            c"file:///tmp".as_ptr(),
            &callbacks,
            0,
            0,
        );
        assert!(!c.is_null());
        assert_eq!(
            exports::fmi2SetupExperiment(c, 1, TOLERANCE, 0.0, 1, STOP),
            OK
        );
        assert_eq!(exports::fmi2EnterInitializationMode(c), OK);
        assert_eq!(exports::fmi2ExitInitializationMode(c), OK);
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        for i in 0..SMALL_STEPS_PER_RUN {
            let t = f64::from(i) * SMALL_STEP;
            assert_eq!(exports::fmi2DoStep(c, t, SMALL_STEP, 1), OK);
        }
        let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
        exports::fmi2FreeInstance(c);
        allocations
    }
}

fn allocation_check(_: &mut Criterion) {
    let allocations = count_do_step_allocations();
    println!(
        "allocations in {SMALL_STEPS_PER_RUN} fmi2DoStep calls at 10 us (2 s impact, in-process): {allocations}"
    );
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/report/bench");
    if std::fs::create_dir_all(&dir).is_ok() {
        let _ = std::fs::write(
            dir.join("fmu_c_api_alloc.json"),
            format!(
                "{{\"do_step_calls\": {SMALL_STEPS_PER_RUN}, \"step\": {SMALL_STEP:e}, \"allocations\": {allocations}}}\n"
            ),
        );
    }
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = allocation_check, bench_default_run, bench_default_run_fmi3, bench_small_steps
}
criterion_main!(benches);
