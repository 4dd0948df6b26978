//! Benchmarks of the physics core: the default 2 s run as a co-simulation master drives
//! it (1 ms communication steps), and one solver step on the isolator's right-hand side.
//!
//! Run: `cargo bench --bench simulation`. Kept short: 20 samples, ~2 s of measurement
//! per benchmark.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use qzs_isolator::model::Parameters;
use qzs_isolator::model::dynamics::{self, Mode, STATE_LEN};
use qzs_isolator::simulation::{DEFAULT_TOLERANCE, Simulation};
use qzs_isolator::solver::Dopri5;

/// The FMU's default experiment: start 0, stop 2 s, 1 ms communication steps, tol 1e-8.
fn default_run(params: Parameters, restart_at_each_advance: bool) -> f64 {
    let mut sim = Simulation::new(params, 0.0, DEFAULT_TOLERANCE).expect("valid defaults");
    sim.restart_at_each_advance = restart_at_each_advance;
    for i in 1..=2000u32 {
        sim.advance_to(f64::from(i) / 1000.0, |_| {})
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
    targets = bench_default_run, bench_solver_step
}
criterion_main!(benches);
