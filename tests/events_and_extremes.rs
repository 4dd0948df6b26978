//! Located events and running extremes against an independent solution
//! (`tests/independent`: fixed-step RK4, every switch an event found by bisection, its
//! own equation of motion and friction law).
//!
//! Each test below was written against a defect of an earlier version and fails there:
//! a kink crossed and recrossed inside one step, a peak taken from a look-ahead step
//! that a restart abandoned, a peak missed inside a long step, the base-excited
//! stick-slip sequence.

mod independent;

use qzs_isolator::model::parameters::PAPER_MASS;
use qzs_isolator::model::{FrictionModel, Parameters};
use qzs_isolator::simulation::{DEFAULT_TOLERANCE, Outputs, Simulation};

/// Runs the simulation through the same held-input sequence as the reference
/// (`(t_end, a_base)` pairs), as a co-simulation master does: set the input, advance,
/// read the outputs.
fn simulate(p: Parameters, inputs: &[(f64, f64)], tolerance: f64) -> (Vec<Outputs>, Simulation) {
    let mut sim = Simulation::new(p, 0.0, tolerance).expect("valid parameters");
    let mut out = Vec::with_capacity(inputs.len());
    for &(t_end, a) in inputs {
        sim.set_base_acceleration(a).expect("finite input");
        sim.advance_to(t_end, |_| {}).expect("advance");
        out.push(sim.outputs());
    }
    (out, sim)
}

/// Times `i * dt` for `i = 1..=n`, computed as `i / (1/dt)` so that different grids
/// meet at bitwise identical times.
fn grid(points_per_second: u32, n: u32) -> Vec<f64> {
    (1..=n)
        .map(|i| f64::from(i) / f64::from(points_per_second))
        .collect()
}

fn free_run(points_per_second: u32, n: u32) -> Vec<(f64, f64)> {
    grid(points_per_second, n)
        .into_iter()
        .map(|t| (t, 0.0))
        .collect()
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

// ---------------------------------------------------------------------------------
// 1. A friction kink crossed inside a step that also holds the stop.
// ---------------------------------------------------------------------------------

/// Runs the impact sweep `energies` at `tolerance` against the reference (x every
/// 1 ms over 1 s, E_dissipated at 1 s) and returns the worst |dx| and |dE|, failing
/// at the first energy beyond the bounds. Also counts the energies that carry the body
/// past x_star.
fn grazing_sweep(
    energies: &[f64],
    tolerance: f64,
    dx_bound: f64,
    de_bound: f64,
) -> (f64, f64, usize) {
    let inputs = free_run(1000, 1000);
    let (mut worst_dx, mut worst_de, mut beyond_kink) = (0.0f64, 0.0f64, 0);
    for &energy in energies {
        let p = Parameters {
            v_start: Parameters::impact_velocity(PAPER_MASS, energy),
            ..Parameters::default()
        };
        let reference = independent::run(p, &inputs, independent::STEP);
        let (outputs, _) = simulate(p, &inputs, tolerance);
        beyond_kink += usize::from(reference.extremes.x_max > p.x_star);
        let dx = outputs
            .iter()
            .zip(&reference.samples)
            .map(|(o, r)| (o.x - r.x).abs())
            .fold(0.0, f64::max);
        let de = (outputs.last().unwrap().e_dissipated
            - reference.samples.last().unwrap().e_dissipated)
            .abs();
        assert!(
            dx < dx_bound && de < de_bound,
            "{energy} J, tol {tolerance}: max |dx| {dx:.3e} m, |dE| {de:.3e} J (x_max {} vs x_star {})",
            reference.extremes.x_max,
            p.x_star
        );
        worst_dx = worst_dx.max(dx);
        worst_de = worst_de.max(de);
    }
    (worst_dx, worst_de, beyond_kink)
}

#[test]
fn a_kink_crossed_and_recrossed_inside_one_step_is_located() {
    // With the defaults, an impact of about 784 J brings the body to rest right at
    // x_star. Slightly above, it crosses x_star, stops and comes back within one
    // DOP853 step: both ends of the step are below x_star. The earlier version saw
    // only the stop and integrated the stretch beyond x_star with the ramp's friction.
    // Its error against the reference, at the default tolerance: 4e-7 m at 784.6 J,
    // 7.6e-5 m and 3e-4 J at 791.8 J, growing with the energy; at tolerance 1e-10 it
    // did not go away (2.3e-7 m at 784.5 J): it is not an integration error.
    //
    // Now the FMU's own error is all that is left, and it shrinks with the tolerance
    // (784.5 J: 3e-8 m at 1e-8, 2.3e-10 m at 1e-10, 2.6e-12 m at 1e-12, while the
    // reference moves by < 3e-12 m when its step is halved).
    // - Default tolerance, 784..800 J every 0.2 J: measured max |dx| 4.5e-8 m, |dE|
    //   4.8e-6 J (6e-9 of the 784 J dissipated: tolerance level); bounds 1e-7 m and
    //   2e-5 J, a few times the measured and far below the old error.
    // - Tolerance 1e-10, 784.2..785.2 J every 0.05 J (where the excursion beyond
    //   x_star is 0 to 0.7 mm): measured 2.5e-10 m, 8e-8 J; bounds 2e-9 m, 1e-6 J.
    let coarse: Vec<f64> = (0..=80).map(|i| 784.0 + 0.2 * f64::from(i)).collect();
    let (dx, de, beyond) = grazing_sweep(&coarse, DEFAULT_TOLERANCE, 1e-7, 2e-5);
    println!("784-800 J, tol 1e-8: max |dx| {dx:.2e} m, max |dE| {de:.2e} J");
    // The sweep really is across the band: nearly all energies pass x_star.
    assert!(beyond >= 78, "{beyond} of 81 pass x_star");
    let fine: Vec<f64> = (0..=20).map(|i| 784.2 + 0.05 * f64::from(i)).collect();
    let (dx, de, _) = grazing_sweep(&fine, 1e-10, 2e-9, 1e-6);
    println!("784.2-785.2 J, tol 1e-10: max |dx| {dx:.2e} m, max |dE| {de:.2e} J");
}

// ---------------------------------------------------------------------------------
// 2. Running extremes of a_body and F_base.
// ---------------------------------------------------------------------------------

/// The default run and a damped run without friction, whose acceleration peaks
/// inside long integrator steps.
fn extreme_cases() -> [(&'static str, Parameters); 2] {
    [
        ("default", Parameters::default()),
        (
            "c_v = 600, no friction",
            Parameters {
                c_v: 600.0,
                friction_model: FrictionModel::None,
                ..Parameters::default()
            },
        ),
    ]
}

#[test]
fn extremes_match_an_independent_solution() {
    // Judged to 0.1 %; the located extremes are far better. Measured: relative error
    // below 1e-8 for all six on both runs (the reference samples every 2e-5 s and
    // both sides of every event). Bound 1e-6 relative: 100x the tolerance, for the
    // accumulated state error at the time of the extreme.
    let inputs = free_run(1000, 2000);
    for (name, p) in extreme_cases() {
        let reference = independent::run(p, &inputs, independent::STEP).extremes;
        let (outputs, _) = simulate(p, &inputs, DEFAULT_TOLERANCE);
        let o = outputs.last().unwrap();
        let pairs = [
            ("x_max", o.x_max, reference.x_max),
            ("x_min", o.x_min, reference.x_min),
            ("a_body_max", o.a_body_max, reference.a_body_max),
            ("a_body_min", o.a_body_min, reference.a_body_min),
            ("F_base_max", o.f_base_max, reference.f_base_max),
            ("F_base_min", o.f_base_min, reference.f_base_min),
        ];
        for (what, got, want) in pairs {
            println!("{name}: {what} {got:.9} vs reference {want:.9}");
            assert!(
                relative(got, want) < 1e-6,
                "{name}: {what} = {got} vs reference {want}"
            );
        }
        let peak = reference.a_body_max.abs().max(reference.a_body_min.abs());
        assert!(relative(o.a_body_peak, peak) < 1e-6, "{name}: a_body_peak");
        assert_eq!(o.a_body_peak, o.a_body_max.abs().max(o.a_body_min.abs()));
    }
}

#[test]
fn extremes_never_decrease_and_do_not_depend_on_the_communication_step() {
    // The earlier version sampled a_body only at step ends and events: with c_v = 600
    // and no friction it reported 32.8 m/s2 where 33.35 was seen at 1 ms, and the
    // running value could fall between output points. Now every running extreme is
    // monotone at every output interval and bit-identical for steps 1e-4..0.25 s.
    for (name, p) in extreme_cases() {
        let mut finals: Vec<[f64; 7]> = Vec::new();
        for points_per_second in [10_000u32, 1000, 100, 10, 4] {
            let inputs = free_run(points_per_second, 2 * points_per_second);
            let (outputs, _) = simulate(p, &inputs, DEFAULT_TOLERANCE);
            for pair in outputs.windows(2) {
                let (a, b) = (&pair[0], &pair[1]);
                let what = format!("{name}, 1/{points_per_second} s");
                assert!(b.a_body_max >= a.a_body_max, "{what}: a_body_max fell");
                assert!(b.a_body_min <= a.a_body_min, "{what}: a_body_min rose");
                assert!(b.f_base_max >= a.f_base_max, "{what}: F_base_max fell");
                assert!(b.f_base_min <= a.f_base_min, "{what}: F_base_min rose");
                assert!(b.a_body_peak >= a.a_body_peak, "{what}: a_body_peak fell");
                assert!(
                    b.x_max >= a.x_max && b.x_min <= a.x_min,
                    "{what}: x extremes"
                );
                // The sampled values lie within the running extremes.
                assert!(
                    b.a_body <= b.a_body_max && b.a_body >= b.a_body_min,
                    "{what}"
                );
                assert!(
                    b.f_base <= b.f_base_max && b.f_base >= b.f_base_min,
                    "{what}"
                );
            }
            let o = outputs.last().unwrap();
            finals.push([
                o.a_body_max,
                o.a_body_min,
                o.f_base_max,
                o.f_base_min,
                o.a_body_peak,
                o.x_max,
                o.x_min,
            ]);
        }
        for f in &finals[1..] {
            let bits = |v: &[f64; 7]| v.map(f64::to_bits);
            assert_eq!(
                bits(f),
                bits(&finals[0]),
                "{name}: {f:?} vs {:?}",
                finals[0]
            );
        }
    }
}

#[test]
fn a_restart_drops_the_peak_of_the_abandoned_look_ahead_step() {
    // Half-sine base shock, 20 g for 11 ms, held on a 1e-4 s grid, body at rest at the
    // neutral position, c_v = 2000 N.s/m. Every input change restarts the integrator
    // and abandons the step it had taken past the communication point; the earlier
    // version still merged that step's end into a_body_peak (58-62 m/s2 reported, 19
    // real). Against the reference: measured < 1e-8 relative; bound 1e-6.
    let g = 9.82;
    let p = Parameters {
        c_v: 2000.0,
        x_start: 0.0,
        v_start: 0.0,
        ..Parameters::default()
    };
    let inputs: Vec<(f64, f64)> = grid(10_000, 5000)
        .into_iter()
        .map(|t_end| {
            let t = t_end - 1e-4; // held from the start of the interval
            let a = if t < 0.011 {
                -20.0 * g * (std::f64::consts::PI * t / 0.011).sin()
            } else {
                0.0
            };
            (t_end, a)
        })
        .collect();
    let reference = independent::run(p, &inputs, independent::STEP).extremes;
    let (outputs, _) = simulate(p, &inputs, DEFAULT_TOLERANCE);
    let o = outputs.last().unwrap();
    let peak = reference.a_body_max.abs().max(reference.a_body_min.abs());
    println!(
        "half-sine, c_v = 2000: a_body_peak {} vs reference {peak}; a_body {}..{}, F_base {}..{}",
        o.a_body_peak, o.a_body_min, o.a_body_max, o.f_base_min, o.f_base_max
    );
    assert!(peak > 10.0 && peak < 30.0, "the reference's peak {peak}");
    for (got, want) in [
        (o.a_body_peak, peak),
        (o.a_body_max, reference.a_body_max),
        (o.a_body_min, reference.a_body_min),
        (o.f_base_max, reference.f_base_max),
        (o.f_base_min, reference.f_base_min),
    ] {
        assert!(relative(got, want) < 1e-6, "{got} vs reference {want}");
    }
}

// ---------------------------------------------------------------------------------
// 3. Base-excited stick-slip.
// ---------------------------------------------------------------------------------

#[test]
fn base_excited_stick_slip_matches_an_independent_solution() {
    // A body shaken by a held base acceleration that changes every 5 ms (1.5 g at
    // 3 Hz plus 0.5 g at 11 Hz), for 1.5 s: it sticks, breaks away, slides and sticks
    // again. Constant friction (the defaults, from the neutral position) and variable
    // friction (b0 = 8000 N from x = 0.3 m on the ramp: with the default b0 the
    // variable law never holds the body, the spring's slope beats the ramp's). The
    // friction mode must match the reference at every sample. x agrees to the
    // tolerance: measured 6.5e-10 m (constant) and 1.6e-9 m (variable) at 1e-8, and
    // 5.8e-12 / 4.4e-11 m at 1e-10; bounds 2e-8 m and 5e-10 m.
    let g = 9.82;
    let inputs: Vec<(f64, f64)> = grid(200, 300)
        .into_iter()
        .map(|t_end| {
            let t = t_end - 0.005;
            let tau = std::f64::consts::TAU;
            (
                t_end,
                g * (1.5 * (tau * 3.0 * t).sin() + 0.5 * (tau * 11.0 * t).sin()),
            )
        })
        .collect();
    let cases = [
        (
            FrictionModel::Constant,
            Parameters {
                friction_model: FrictionModel::Constant,
                x_start: 0.0,
                v_start: 0.0,
                ..Parameters::default()
            },
        ),
        (
            FrictionModel::Variable,
            Parameters {
                friction_model: FrictionModel::Variable,
                b0: 8000.0,
                x_start: 0.3,
                v_start: 0.0,
                ..Parameters::default()
            },
        ),
    ];
    for (friction_model, p) in cases {
        let reference = independent::run(p, &inputs, independent::STEP);
        for (tolerance, bound) in [(DEFAULT_TOLERANCE, 2e-8), (1e-10, 5e-10)] {
            let (outputs, _) = simulate(p, &inputs, tolerance);
            let mut stuck_samples = 0;
            let mut switches = 0;
            let mut worst_dx: f64 = 0.0;
            for (i, (o, r)) in outputs.iter().zip(&reference.samples).enumerate() {
                assert_eq!(
                    o.sliding, r.sliding,
                    "{friction_model:?}, tol {tolerance}: mode at t = {} s (sample {i})",
                    r.t
                );
                assert_eq!(o.stuck, r.sliding == 0);
                worst_dx = worst_dx.max((o.x - r.x).abs());
                stuck_samples += usize::from(o.stuck);
                if i > 0 && outputs[i - 1].sliding != o.sliding {
                    switches += 1;
                }
            }
            println!(
                "{friction_model:?}, tol {tolerance}: {stuck_samples} of {} samples stuck, {switches} mode changes, max |dx| {worst_dx:.2e} m, reference events {}",
                outputs.len(),
                reference.events
            );
            assert!(worst_dx < bound, "{friction_model:?}: max |dx| {worst_dx}");
            // A real stick-slip sequence, not a body that never moves or never sticks.
            assert!(
                stuck_samples > 50 && stuck_samples < 280,
                "{stuck_samples} stuck"
            );
            assert!(switches >= 4, "{switches} mode changes");
        }
    }
}
