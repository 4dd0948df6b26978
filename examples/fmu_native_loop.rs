//! The FMU's default experiment driven from a native loop through the FMI 2.0 C API
//! of the release library (`./build-fmu`; `QZS_FMU_LIB` overrides the path): per run,
//! instantiate, setup (tolerance 1e-8, 0..2 s), initialize, 2000 `fmi2DoStep` of 1 ms
//! with `fmi2GetReal` of x, v, a_body and F_base stored after each, x_max and x_min
//! at the end, terminate, free. Prints one JSON line with the time per run.
//!
//! `cargo run --release --example fmu_native_loop -- [--runs N] [--csv PATH]`
//! - `--runs N`: timed runs (default: as many as fit in 1 s, at least 20);
//! - `--csv PATH`: writes t, x, v, a_body, F_base, x_max, x_min of one run;
//! - `--steps-10us N`: instead, one instance makes N `fmi2DoStep` calls of 10 us and
//!   nothing else (for counting the allocations of the library under valgrind);
//! - `--count N [--api c|rust-loop|rust-solver]`: instead, N untimed runs of the C-API
//!   loop above, or of the same experiment through the Rust API (`rust-loop`:
//!   `Simulation::advance_to` every 1 ms and `outputs()`; `rust-solver`: one
//!   `advance_to(2.0)`), each in a function `fmu_native_loop::measured_*`, for
//!   counting instructions with `valgrind --tool=callgrind --toggle-collect=...`
//!   (`scripts/bench`).
//!
//! `benches/compare_scipy.py` runs it as a subprocess, next to scipy and fmpy.

#[path = "support/fmi_api.rs"]
mod fmi_api;

use fmi_api::{Api, Instance, OK, vr};
use qzs_isolator::model::Parameters;
use qzs_isolator::simulation::Simulation;
use std::time::{Duration, Instant};

const STEPS: usize = 2000;
const H: f64 = 1e-3;

/// What one run records: (x, v, a_body, F_base) after each step, and x_max, x_min.
struct Record {
    samples: Vec<[f64; 4]>,
    x_max: f64,
    x_min: f64,
}

fn run(fmu: &Api, record: &mut Record) {
    let vrs = [vr("x"), vr("v"), vr("a_body"), vr("F_base")];
    let extremes = [vr("x_max"), vr("x_min")];
    let mut inst = Instance::new(fmu, "native-loop");
    inst.setup(1e-8, 0.0, Some(2.0));
    inst.initialize();
    assert_eq!(inst.get_reals(&vrs, &mut record.samples[0]), OK);
    for i in 0..STEPS {
        assert_eq!(inst.do_step(i as f64 * H, H), OK);
        assert_eq!(inst.get_reals(&vrs, &mut record.samples[i + 1]), OK);
    }
    let mut e = [0.0; 2];
    assert_eq!(inst.get_reals(&extremes, &mut e), OK);
    [record.x_max, record.x_min] = e;
    inst.terminate();
}

#[inline(never)]
fn measured_c(fmu: &Api, record: &mut Record) {
    run(fmu, record);
}

#[inline(never)]
fn measured_rust_loop(params: Parameters) -> f64 {
    let mut sim = Simulation::new(params, 0.0, 1e-8).expect("valid defaults");
    for i in 1..=STEPS {
        sim.advance_to(i as f64 / 1000.0, |_| {}).expect("advance");
        std::hint::black_box(sim.outputs());
    }
    sim.outputs().x_max
}

#[inline(never)]
fn measured_rust_solver(params: Parameters) -> f64 {
    let mut sim = Simulation::new(params, 0.0, 1e-8).expect("valid defaults");
    sim.advance_to(2.0, |_| {}).expect("advance");
    sim.outputs().x_max
}

fn arg_value(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let fmu = Api::open_release().unwrap_or_else(|e| panic!("{e}"));

    if let Some(n) = arg_value(&args, "--steps-10us") {
        let n: u32 = n.parse().expect("--steps-10us N");
        let mut inst = Instance::new(&fmu, "steps-10us");
        inst.setup(1e-8, 0.0, None);
        inst.initialize();
        for i in 0..n {
            assert_eq!(inst.do_step(f64::from(i) * 1e-5, 1e-5), OK);
        }
        println!("{{\"do_step_calls\": {n}}}");
        return;
    }

    let mut record = Record {
        samples: vec![[0.0; 4]; STEPS + 1],
        x_max: 0.0,
        x_min: 0.0,
    };
    if let Some(n) = arg_value(&args, "--count") {
        let n: u32 = n.parse().expect("--count N");
        let api = arg_value(&args, "--api").unwrap_or_else(|| "c".into());
        let params = std::hint::black_box(Parameters::default());
        for _ in 0..n {
            match api.as_str() {
                "c" => measured_c(&fmu, &mut record),
                "rust-loop" => record.x_max = measured_rust_loop(params),
                "rust-solver" => record.x_max = measured_rust_solver(params),
                other => panic!("--api {other}: c, rust-loop or rust-solver"),
            }
        }
        println!(
            "{{\"runs\": {n}, \"api\": \"{api}\", \"x_max\": {:e}}}",
            record.x_max
        );
        return;
    }
    // Warm-up, and the run whose results are written.
    run(&fmu, &mut record);
    if let Some(path) = arg_value(&args, "--csv") {
        let mut csv = String::from("t,x,v,a_body,F_base,x_max,x_min\n");
        for (i, s) in record.samples.iter().enumerate() {
            csv += &format!(
                "{},{:e},{:e},{:e},{:e},{:e},{:e}\n",
                i as f64 * H,
                s[0],
                s[1],
                s[2],
                s[3],
                record.x_max,
                record.x_min
            );
        }
        std::fs::write(&path, csv).unwrap_or_else(|e| panic!("writing {path}: {e}"));
    }

    let runs: Option<usize> = arg_value(&args, "--runs").map(|n| n.parse().expect("--runs N"));
    let budget = Duration::from_secs(1);
    let started = Instant::now();
    let mut times = Vec::with_capacity(runs.unwrap_or(100_000));
    while match runs {
        Some(n) => times.len() < n,
        None => times.len() < 20 || started.elapsed() < budget,
    } {
        let t0 = Instant::now();
        run(&fmu, &mut record);
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    println!(
        "{{\"runs\": {}, \"per_run_s_median\": {median:e}, \"per_run_s_min\": {:e}, \"per_run_s_mean\": {mean:e}, \"x_max\": {:e}, \"x_min\": {:e}}}",
        times.len(),
        times[0],
        record.x_max,
        record.x_min
    );
}
