//! Benchmarks of the physics core: the default 2 s run as a co-simulation master drives
//! it (1 ms communication steps), the same run in one call (solver only: divided by
//! the accepted steps it is the time per accepted step, events included), advancing
//! at 10 us communication steps, one solver step and one evaluation of the isolator's
//! right-hand side.
//!
//! The solver's counters of the default run (accepted and rejected steps, RHS
//! evaluations, per simulated second) are printed and written to
//! `target/report/bench/solver_stats.json`.
//!
//! Run: `cargo bench --bench simulation`. Kept short: 20 samples, ~2 s of measurement
//! per benchmark.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use qzs_isolator::model::dynamics::Piece;
use qzs_isolator::model::dynamics::{self, Mode, STATE_LEN, V, X};
use qzs_isolator::model::{FrictionPiece, Parameters};
use qzs_isolator::simulation::{DEFAULT_TOLERANCE, Simulation};
use qzs_isolator::solver::{Dopri5, SolverStats};

/// The FMU's default experiment: start 0, stop 2 s, 1 ms communication steps, tol 1e-8.
fn default_run(params: Parameters, restart_at_each_advance: bool) -> f64 {
    let mut sim = Simulation::new(params, 0.0, DEFAULT_TOLERANCE).expect("valid defaults");
    for i in 1..=2000u32 {
        let t = f64::from(i) / 1000.0;
        if restart_at_each_advance {
            sim.advance_to_restarting(t, |_| {})
        } else {
            sim.advance_to(t, |_| {})
        }
        .expect("advance");
        black_box(sim.outputs());
    }
    sim.outputs().x_max
}

fn bench_default_run(c: &mut Criterion) {
    let params = Parameters::default();
    c.bench_function("default run 2 s, 1 ms communication steps", |b| {
        b.iter(|| default_run(black_box(params), false))
    });
    c.bench_function("default run 2 s, 1 ms steps, restart at each step", |b| {
        b.iter(|| default_run(black_box(params), true))
    });
}

/// The default run in one `advance_to(2.0)`: the solver's work without an output loop.
fn one_call_run(params: Parameters) -> Simulation {
    let mut sim = Simulation::new(params, 0.0, DEFAULT_TOLERANCE).expect("valid defaults");
    sim.advance_to(2.0, |_| {}).expect("advance");
    sim
}

fn bench_solver_only(c: &mut Criterion) {
    let params = Parameters::default();
    c.bench_function("default run 2 s in one advance_to (solver only)", |b| {
        b.iter(|| black_box(one_call_run(black_box(params))).outputs().x_max)
    });
}

/// Advancing at 10 us communication steps through the whole 2 s impact (200 000
/// calls); the simulation starts afresh (untimed) when it reaches 2 s.
fn bench_small_advance(c: &mut Criterion) {
    const STEPS: u32 = 200_000;
    let params = Parameters::default();
    let fresh = || Simulation::new(params, 0.0, DEFAULT_TOLERANCE).expect("valid defaults");
    let (mut sim, mut step) = (fresh(), 0u32);
    c.bench_function("advance_to at 10 us communication steps", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut left = iters;
            while left > 0 {
                if step == STEPS {
                    (sim, step) = (fresh(), 0);
                }
                let n = left.min(u64::from(STEPS - step)) as u32;
                let start = Instant::now();
                for i in step + 1..=step + n {
                    sim.advance_to(black_box(f64::from(i) * 1e-5), |_| {})
                        .expect("advance");
                }
                total += start.elapsed();
                step += n;
                left -= u64::from(n);
            }
            total
        })
    });
}

fn bench_rhs(c: &mut Criterion) {
    let p = Parameters::default();
    let y = [0.2, 4.5, 300.0];
    c.bench_function("one RHS evaluation (tanh spring, friction ramp)", |b| {
        b.iter(|| {
            dynamics::segment_derivatives(
                black_box(&p),
                Mode::SlidingDown,
                Piece::free(FrictionPiece::Ramp),
                0.0,
                black_box(&y),
            )
        })
    });
}

/// The RHS as a Runge-Kutta stage sees it: the next point depends on this
/// acceleration, so the evaluations cannot overlap. Its latency (against the
/// throughput above) bounds how fast a step's sequential stages can go.
fn bench_rhs_chained(c: &mut Criterion) {
    let p = Parameters::default();
    let mut y = [0.2, 4.5, 300.0];
    c.bench_function("one RHS evaluation, chained (latency)", |b| {
        b.iter(|| {
            let d = dynamics::segment_derivatives(
                black_box(&p),
                Mode::SlidingDown,
                Piece::free(FrictionPiece::Ramp),
                0.0,
                &y,
            );
            // Stage-like update: x from the acceleration (a multiply and an add).
            y[X] = 0.2 + 1e-9 * d[V];
            d
        })
    });
}

fn stats_json(name: &str, s: SolverStats, events: u64, duration: f64) -> String {
    format!(
        "\"{name}\": {{\"accepted_steps\": {}, \"rejected_steps\": {}, \"rhs_evaluations\": {}, \"events\": {events}, \"simulated_s\": {duration}, \"rhs_per_simulated_s\": {}, \"accepted_steps_per_simulated_s\": {}}}",
        s.accepted_steps,
        s.rejected_steps,
        s.rhs_evaluations,
        s.rhs_evaluations as f64 / duration,
        s.accepted_steps as f64 / duration,
    )
}

/// Prints the solver's counters of the default run and writes them as JSON.
fn solver_stats(_: &mut Criterion) {
    let params = Parameters::default();
    let mut loop_1ms = Simulation::new(params, 0.0, DEFAULT_TOLERANCE).expect("valid defaults");
    for i in 1..=2000u32 {
        loop_1ms
            .advance_to(f64::from(i) / 1000.0, |_| {})
            .expect("advance");
    }
    let mut loop_10us = Simulation::new(params, 0.0, DEFAULT_TOLERANCE).expect("valid defaults");
    for i in 1..=200_000u32 {
        loop_10us
            .advance_to(f64::from(i) * 1e-5, |_| {})
            .expect("advance");
    }
    let one_call = one_call_run(params);
    let mut entries = Vec::new();
    for (name, sim) in [
        ("default_1ms_loop", &loop_1ms),
        ("default_10us_loop", &loop_10us),
        ("default_one_call", &one_call),
    ] {
        let s = sim.solver_stats();
        println!(
            "solver stats {name}: {} accepted + {} rejected steps, {} RHS evaluations ({:.0} per simulated second), {} events",
            s.accepted_steps,
            s.rejected_steps,
            s.rhs_evaluations,
            s.rhs_evaluations as f64 / 2.0,
            sim.event_count
        );
        entries.push(stats_json(name, s, sim.event_count, 2.0));
    }
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/report/bench");
    if std::fs::create_dir_all(&dir).is_ok() {
        let _ = std::fs::write(
            dir.join("solver_stats.json"),
            format!("{{{}}}\n", entries.join(", ")),
        );
    }
}

fn bench_solver_step(c: &mut Criterion) {
    let p = Parameters::default();
    let (mode, a_base) = (Mode::SlidingDown, 0.0);
    let mut rhs = move |_: f64, y: &[f64; STATE_LEN]| dynamics::derivatives(&p, mode, a_base, y);
    // A stepper in the middle of the impact's downward stroke, with its step size
    // already adapted (the simulation's tolerances: rtol 1e-8, atol 1e-11, 1e-10, 1e-11).
    let mut warm = Dopri5::new(DEFAULT_TOLERANCE, [1e-11, 1e-10, 1e-11]);
    warm.restart(0.0, [0.0, p.v_start, 0.0], &mut rhs)
        .expect("finite derivative");
    for _ in 0..10 {
        warm.step(&mut rhs).expect("step");
    }
    c.bench_function("one Dopri5 step on the isolator right-hand side", |b| {
        b.iter(|| {
            let mut s = black_box(warm);
            s.step(&mut rhs).expect("step");
            black_box(s.time())
        })
    });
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
    targets = solver_stats, bench_default_run, bench_solver_only, bench_small_advance,
        bench_solver_step, bench_rhs, bench_rhs_chained
}
criterion_main!(benches);
