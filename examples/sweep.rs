//! Sweep throughput: 10 000 impact scenarios through the FMI 2.0 C API of the release
//! library (`./build-fmu`; `QZS_FMU_LIB` overrides the path), one instance per thread,
//! two threads (`std::thread::scope`), tolerance 1e-6.
//!
//! Grid: impact energy 500..5000 J (25 values, into the default 142.85 kg) x friction
//! scale b0 1500..5300 N (20) x end of the friction ramp x_star 0.1..0.575 m (20); the
//! other parameters are the defaults (tanh spring, variable friction). Each scenario:
//! fmi2Reset, fmi2SetReal of v_start, b0, x_star, setup, initialize, one fmi2DoStep of
//! 2 s, then x_max, x_min, a_body_peak (running extremes since the start),
//! E_dissipated, x, v and stuck. Peak dynamic force on the base = m*a_body_peak
//! (= max |F_base - m*g| with a_base = 0).
//!
//! Writes `target/report/bench/sweep.csv` and `sweep.json` (scenarios per second with
//! 2 threads and with 1, median of 3 sweeps each); `benches/sweep_plot.py` draws the
//! design chart. `--tolerance T` sweeps at tolerance T instead and writes
//! `sweep_tol<T>.csv` and `.json` (e.g. `sweep_tol1e-8.json`; `benches/bench_dask.py`
//! runs it beside its Dask sweeps at each tolerance).
//!
//! `cargo run --release --example sweep [-- --smoke] [-- --tolerance T]` (`--smoke`:
//! 200 scenarios).

#[path = "support/fmi_api.rs"]
mod fmi_api;

use fmi_api::{Api, Instance, OK, vr};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// The default tolerance, and the files' names without a suffix.
const TOLERANCE: f64 = 1e-6;
const DURATION: f64 = 2.0;
const MASS: f64 = qzs_isolator::model::parameters::PAPER_MASS;

#[derive(Clone, Copy)]
struct Scenario {
    energy: f64,
    b0: f64,
    x_star: f64,
}

#[derive(Clone, Copy, Default)]
struct Outcome {
    x_max: f64,
    x_min: f64,
    a_body_peak: f64,
    e_dissipated: f64,
    x: f64,
    v: f64,
    stuck: bool,
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![a];
    }
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

fn grid(n_energy: usize, n_b0: usize, n_x_star: usize) -> Vec<Scenario> {
    let mut out = Vec::with_capacity(n_energy * n_b0 * n_x_star);
    for &x_star in &linspace(0.1, 0.575, n_x_star) {
        for &b0 in &linspace(1500.0, 5300.0, n_b0) {
            for &energy in &linspace(500.0, 5000.0, n_energy) {
                out.push(Scenario { energy, b0, x_star });
            }
        }
    }
    out
}

/// Value references the sweep sets and reads.
struct Refs {
    inputs: [u32; 3],
    outputs: [u32; 6],
    stuck: u32,
}

fn simulate(inst: &mut Instance, refs: &Refs, s: &Scenario, tolerance: f64) -> Outcome {
    inst.reset();
    let v_start = (2.0 * s.energy / MASS).sqrt();
    inst.set_reals(&refs.inputs, &[v_start, s.b0, s.x_star]);
    inst.setup(tolerance, 0.0, Some(DURATION));
    inst.initialize();
    assert_eq!(inst.do_step(0.0, DURATION), OK, "fmi2DoStep of 2 s");
    let mut v = [0.0; 6];
    assert_eq!(inst.get_reals(&refs.outputs, &mut v), OK);
    Outcome {
        x_max: v[0],
        x_min: v[1],
        a_body_peak: v[2],
        e_dissipated: v[3],
        x: v[4],
        v: v[5],
        stuck: inst.get_boolean(refs.stuck),
    }
}

/// Runs every scenario on `threads` threads (one instance each, scenarios dealt out
/// in turn); returns the outcomes in scenario order and the wall time, s.
fn sweep(
    fmu: &Api,
    refs: &Refs,
    scenarios: &[Scenario],
    threads: usize,
    tolerance: f64,
) -> (Vec<Outcome>, f64) {
    let mut outcomes = vec![Outcome::default(); scenarios.len()];
    let start = Instant::now();
    let parts: Vec<Vec<(usize, Outcome)>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|k| {
                scope.spawn(move || {
                    let mut inst = Instance::new(fmu, &format!("sweep-{k}"));
                    let mut done = Vec::with_capacity(scenarios.len() / threads + 1);
                    for (i, s) in scenarios.iter().enumerate().skip(k).step_by(threads) {
                        done.push((i, simulate(&mut inst, refs, s, tolerance)));
                    }
                    done
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("sweep thread"))
            .collect()
    });
    let wall = start.elapsed().as_secs_f64();
    for (i, o) in parts.into_iter().flatten() {
        outcomes[i] = o;
    }
    (outcomes, wall)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let smoke = args.iter().any(|a| a == "--smoke");
    let tolerance: f64 = match args.iter().position(|a| a == "--tolerance") {
        Some(i) => args
            .get(i + 1)
            .and_then(|t| t.parse().ok())
            .expect("--tolerance needs a number"),
        None => TOLERANCE,
    };
    let suffix = if tolerance == TOLERANCE {
        String::new()
    } else {
        format!("_tol{tolerance:e}")
    };
    let scenarios = if smoke {
        grid(10, 5, 4)
    } else {
        grid(25, 20, 20)
    };
    let fmu = Api::open_release().unwrap_or_else(|e| panic!("{e}"));
    let refs = Refs {
        inputs: [vr("v_start"), vr("b0"), vr("x_star")],
        outputs: [
            vr("x_max"),
            vr("x_min"),
            vr("a_body_peak"),
            vr("E_dissipated"),
            vr("x"),
            vr("v"),
        ],
        stuck: vr("stuck"),
    };
    // Warm-up (page faults, caches), then three sweeps on two threads and three on
    // one, interleaved; the median wall time of each.
    let warm = scenarios.len().min(200);
    sweep(&fmu, &refs, &scenarios[..warm], 2, tolerance);
    let (mut walls_1, mut walls_2, mut outcomes) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..3 {
        let (o, wall) = sweep(&fmu, &refs, &scenarios, 2, tolerance);
        walls_2.push(wall);
        outcomes = o;
        walls_1.push(sweep(&fmu, &refs, &scenarios, 1, tolerance).1);
    }
    let median = |w: &mut Vec<f64>| {
        w.sort_by(f64::total_cmp);
        w[w.len() / 2]
    };
    let (wall_1, wall_2) = (median(&mut walls_1), median(&mut walls_2));
    let n = scenarios.len();
    let rate_2 = n as f64 / wall_2;
    let rate_1 = n as f64 / wall_1;

    let mut csv = String::from(
        "energy_J,b0_N,x_star_m,x_max_m,x_min_m,a_body_peak_m_s2,peak_force_N,E_dissipated_J,x_end_m,v_end_m_s,stuck\n",
    );
    for (s, o) in scenarios.iter().zip(&outcomes) {
        let _ = writeln!(
            csv,
            "{},{},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{}",
            s.energy,
            s.b0,
            s.x_star,
            o.x_max,
            o.x_min,
            o.a_body_peak,
            MASS * o.a_body_peak,
            o.e_dissipated,
            o.x,
            o.v,
            u8::from(o.stuck)
        );
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/report/bench");
    std::fs::create_dir_all(&dir).expect("create target/report/bench");
    std::fs::write(dir.join(format!("sweep{suffix}.csv")), csv).expect("write sweep.csv");
    let json = format!(
        "{{\"scenarios\": {n}, \"tolerance\": {tolerance:e}, \"duration_s\": {DURATION}, \"threads\": 2, \"wall_s\": {wall_2:e}, \"scenarios_per_s\": {rate_2:.1}, \"wall_s_1_thread\": {wall_1:e}, \"scenarios_per_s_1_thread\": {rate_1:.1}, \"us_per_scenario_1_thread\": {:.3}}}\n",
        1e6 * wall_1 / n as f64
    );
    std::fs::write(dir.join(format!("sweep{suffix}.json")), &json).expect("write sweep.json");
    print!("{json}");
}
