//! Work-precision of the FMU's integrator (DOPRI5 at tolerances >= 1e-8, DOP853
//! below, both with dense output, restarted only at events) on the default 2 s impact, for both QZS spring models:
//! - `tanh`: the defaults (paper case 2);
//! - `geometric`: the derived spring geometry with `x0 = 0.05 m` (R(0) ~ m*g, as
//!   tests/physics.rs uses; the body ends stuck in the depression).
//!
//! For relative tolerances 1e-4 ... 1e-12 in half decades (absolute tolerances scale
//! with them, as in
//! the FMU), it measures against a reference run at 1e-13: the error of x_max and of
//! x_min at the end, the largest error of x at the 1 ms output points, the RHS
//! evaluations and the time per run (Rust level, the 1 ms advance loop of a master).
//!
//! Writes into `target/report/bench/`: `wp_rust.csv`, `wp_rust.md`, and
//! `wp_reference_<model>.csv` (the reference x on the 1 ms grid, for
//! `benches/work_precision.py`, which adds scipy's DOP853 and RK45 and the plots).
//!
//! `cargo run --release --example work_precision [-- --smoke]` (`--smoke`: 3
//! tolerances and short timing).

use qzs_isolator::model::{Parameters, SpringModel};
use qzs_isolator::simulation::Simulation;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const STOP: f64 = 2.0;
const STEPS: u32 = 2000;
const REFERENCE_TOLERANCE: f64 = 1e-13;

/// Output of one run on the 1 ms grid.
struct Run {
    x: Vec<f64>,
    x_max: f64,
    x_min: f64,
    rhs_evaluations: u64,
    accepted: u64,
    rejected: u64,
    events: u64,
}

fn run(params: Parameters, tolerance: f64, x: &mut Vec<f64>) -> Run {
    let mut sim = Simulation::new(params, 0.0, tolerance).expect("valid parameters");
    x.clear();
    x.push(sim.outputs().x);
    for i in 1..=STEPS {
        sim.advance_to(f64::from(i) * STOP / f64::from(STEPS), |_| {})
            .expect("advance");
        x.push(sim.outputs().x);
    }
    let o = sim.outputs();
    let s = sim.solver_stats();
    Run {
        x: std::mem::take(x),
        x_max: o.x_max,
        x_min: o.x_min,
        rhs_evaluations: s.rhs_evaluations,
        accepted: s.accepted_steps,
        rejected: s.rejected_steps,
        events: sim.event_count,
    }
}

/// Median time of one run, repeated for at least `budget` (and 3 times).
fn time_run(params: Parameters, tolerance: f64, budget: Duration) -> f64 {
    let mut buffer = Vec::with_capacity(STEPS as usize + 1);
    let mut times = Vec::new();
    let started = Instant::now();
    while times.len() < 3 || started.elapsed() < budget {
        let t0 = Instant::now();
        let r = run(params, tolerance, &mut buffer);
        times.push(t0.elapsed().as_secs_f64());
        buffer = r.x;
    }
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn report_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/report/bench");
    std::fs::create_dir_all(&dir).expect("create target/report/bench");
    dir
}

fn main() {
    let smoke = std::env::args().any(|a| a == "--smoke");
    let tolerances: Vec<f64> = if smoke {
        vec![1e-4, 1e-8, 1e-12]
    } else {
        // Half decades, so that the equal-error interpolation spans small intervals.
        (8..=24).map(|k| 10f64.powf(-f64::from(k) / 2.0)).collect()
    };
    let budget = Duration::from_millis(if smoke { 20 } else { 300 });
    let models = [
        ("tanh", Parameters::default()),
        (
            "geometric",
            Parameters {
                spring_model: SpringModel::Geometric,
                x0: 0.05,
                ..Parameters::default()
            },
        ),
    ];
    let dir = report_dir();
    let mut csv = String::from(
        "model,tolerance,err_x_max_m,err_x_min_m,err_x_grid_m,rhs_evaluations,accepted_steps,rejected_steps,events,time_per_run_s,x_max_m,x_min_m\n",
    );
    let mut md = String::from(
        "| model | tolerance | error x_max, m | error x_min, m | max error x(t), m | RHS evaluations | steps (rejected) | events | time per run, us |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for (name, params) in models {
        let mut buffer = Vec::new();
        let reference = run(params, REFERENCE_TOLERANCE, &mut buffer);
        let mut reference_csv = format!(
            "# reference: the FMU's integrator (DOP853) at tolerance {REFERENCE_TOLERANCE:e}; x_max = {:.17e}, x_min = {:.17e}, {} RHS evaluations\nt,x\n",
            reference.x_max, reference.x_min, reference.rhs_evaluations
        );
        for (i, x) in reference.x.iter().enumerate() {
            let _ = writeln!(
                reference_csv,
                "{},{x:.17e}",
                f64::from(i as u32) * STOP / f64::from(STEPS)
            );
        }
        std::fs::write(dir.join(format!("wp_reference_{name}.csv")), reference_csv)
            .expect("write reference");
        eprintln!(
            "{name}: reference at {REFERENCE_TOLERANCE:e}: x_max {:.12} m, x_min {:.12} m, {} RHS evaluations",
            reference.x_max, reference.x_min, reference.rhs_evaluations
        );
        for &tol in &tolerances {
            let r = run(params, tol, &mut buffer);
            let err_grid =
                r.x.iter()
                    .zip(&reference.x)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
            let err_max = (r.x_max - reference.x_max).abs();
            let err_min = (r.x_min - reference.x_min).abs();
            let time = time_run(params, tol, budget);
            let _ = writeln!(
                csv,
                "{name},{tol:e},{err_max:e},{err_min:e},{err_grid:e},{},{},{},{},{time:e},{:.17e},{:.17e}",
                r.rhs_evaluations, r.accepted, r.rejected, r.events, r.x_max, r.x_min
            );
            let _ = writeln!(
                md,
                "| {name} | {tol:.1e} | {err_max:.2e} | {err_min:.2e} | {err_grid:.2e} | {} | {} ({}) | {} | {:.1} |",
                r.rhs_evaluations,
                r.accepted,
                r.rejected,
                r.events,
                time * 1e6
            );
            eprintln!(
                "{name} tol {tol:.1e}: err x(t) {err_grid:.2e} m, x_max {err_max:.2e} m, x_min {err_min:.2e} m, {} RHS, {:.1} us",
                r.rhs_evaluations,
                time * 1e6
            );
            buffer = r.x;
        }
    }
    std::fs::write(dir.join("wp_rust.csv"), csv).expect("write wp_rust.csv");
    std::fs::write(dir.join("wp_rust.md"), md).expect("write wp_rust.md");
    println!("wrote {}", dir.join("wp_rust.csv").display());
    energies(&models, smoke, &dir);
}

/// Impact energies of the step-controller table, J.
const ENERGIES: [f64; 5] = [500.0, 1000.0, 2000.0, 3000.0, 4000.0];

/// The FMU's integrator across impact energies (`v_start = sqrt(2 E / m)`) for both
/// spring models, at decade tolerances: error of x on the 1 ms grid against the
/// model's own 1e-13 run, RHS evaluations, accepted and rejected steps. Writes
/// `wp_energies.csv` (for `benches/bench_report.py`).
fn energies(models: &[(&str, Parameters)], smoke: bool, dir: &Path) {
    let tolerances: Vec<f64> = if smoke {
        vec![1e-6, 1e-10]
    } else {
        (5..=11).map(|k| 10f64.powi(-k)).collect()
    };
    let mut csv = String::from(
        "model,energy_j,tolerance,err_x_grid_m,err_x_max_m,rhs_evaluations,accepted_steps,rejected_steps,events\n",
    );
    let (mut accepted, mut rejected) = (0u64, 0u64);
    let mut buffer = Vec::new();
    for &(name, base) in models {
        for energy in ENERGIES {
            let params = Parameters {
                v_start: Parameters::impact_velocity(base.m, energy),
                ..base
            };
            let reference = run(params, REFERENCE_TOLERANCE, &mut buffer);
            buffer = reference.x.clone();
            for &tol in &tolerances {
                let r = run(params, tol, &mut buffer);
                let err_grid =
                    r.x.iter()
                        .zip(&reference.x)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                let err_max = (r.x_max - reference.x_max).abs();
                let _ = writeln!(
                    csv,
                    "{name},{energy},{tol:e},{err_grid:e},{err_max:e},{},{},{},{}",
                    r.rhs_evaluations, r.accepted, r.rejected, r.events
                );
                accepted += r.accepted;
                rejected += r.rejected;
                buffer = r.x;
            }
        }
    }
    std::fs::write(dir.join("wp_energies.csv"), csv).expect("write wp_energies.csv");
    eprintln!(
        "energies: {accepted} accepted, {rejected} rejected steps ({:.1} %)",
        100.0 * rejected as f64 / accepted as f64
    );
}
