//! Interpolated inputs (`canInterpolateInputs`): a master that gives the slope of the
//! input with its value gets the solution for a piecewise-linear input, exactly, and
//! a stuck body breaks away inside a step when the ramp gets there.

mod independent;

use qzs_isolator::model::{FrictionModel, Mode, Parameters};
use qzs_isolator::simulation::{Input, Simulation};

/// Communication step of the shock test, s.
const H: f64 = 1e-3;
/// Half-sine shock from below: 15 g over 11 ms (a classic drop-table pulse), on the
/// communication grid.
fn shock(t: f64) -> f64 {
    let (peak, duration) = (15.0 * 9.81, 0.011);
    if (0.0..=duration).contains(&t) {
        -peak * (std::f64::consts::PI * t / duration).sin()
    } else {
        0.0
    }
}

/// A body at rest in equilibrium on the paper's isolator with constant friction, so
/// that it is stuck until the shock breaks it away.
fn at_rest() -> Parameters {
    Parameters {
        friction_model: FrictionModel::Constant,
        v_start: 0.0,
        start_in_equilibrium: true,
        ..Parameters::default()
    }
}

/// Runs the shock table through a master that sets, at each point, the value and
/// (with `forward_slope`) the slope of the table segment ahead; returns x at every
/// point.
fn master(forward_slope: bool, points: u32) -> Vec<f64> {
    let mut sim = Simulation::new(at_rest(), 0.0, 1e-10).unwrap();
    let mut xs = vec![sim.state()[0]];
    let mut breakaways = 0;
    for i in 0..points {
        let (t, t_next) = (f64::from(i) * H, f64::from(i + 1) * H);
        let (a, a_next) = (shock(t), shock(t_next));
        sim.set_input(Input::BaseAcceleration, a).unwrap();
        if forward_slope {
            sim.set_input_derivative(Input::BaseAcceleration, 1, (a_next - a) / H)
                .unwrap();
        }
        sim.advance_to(t_next, |e| {
            breakaways += usize::from(e.event == qzs_isolator::model::Event::Breakaway)
        })
        .unwrap();
        if forward_slope {
            sim.hold_inputs().unwrap();
        }
        xs.push(sim.state()[0]);
    }
    if forward_slope {
        assert!(
            breakaways >= 1,
            "the ramp must break the body away inside a step"
        );
    }
    xs
}

#[test]
fn a_forward_slope_master_gets_the_piecewise_linear_input_exactly() {
    // Reference: independent RK4 (2e-6 s) with the input interpolated linearly
    // between the same table points, breakaway bisected. The simulation at
    // tolerance 1e-10 agrees to 2.6e-12 m (measured); the staircase of the same table
    // (the value held over each step) is 4.1e-4 m off, which is what interpolation
    // removes. 1e-6 m is the bound a user asks for.
    let points = 60;
    let knots: Vec<(f64, f64)> = (0..=points)
        .map(|i| (f64::from(i) * H, shock(f64::from(i) * H)))
        .collect();
    let mut p = at_rest();
    p.x_start = Simulation::new(p, 0.0, 1e-10).unwrap().state()[0];
    p.start_in_equilibrium = false;
    let reference = independent::run_linear(p, &knots, f64::from(points) * H, 2e-6);
    let interpolated = master(true, points);
    let staircase = master(false, points);
    let error = |xs: &[f64]| {
        xs[1..]
            .iter()
            .zip(&reference)
            .map(|(x, r)| (x - r.x).abs())
            .fold(0.0, f64::max)
    };
    let (e_interpolated, e_staircase) = (error(&interpolated), error(&staircase));
    println!(
        "shock table at 1 ms: interpolated {e_interpolated:.2e} m, staircase {e_staircase:.2e} m"
    );
    assert!(
        reference.iter().any(|s| s.sliding != 0),
        "the shock must slide the body"
    );
    assert!(e_interpolated < 1e-6, "{e_interpolated}");
    assert!(
        e_staircase > 100.0 * e_interpolated.max(1e-7),
        "{e_staircase}"
    );
}

#[test]
fn a_ramp_breaks_a_stuck_body_away_where_the_force_reaches_the_friction_level() {
    // Stuck at equilibrium, R(x0) = m g; a_base falls at 1000 m/s3 from 0: the body
    // needs m |a_base| of friction, and b0/2 runs out at t = b0 / (2 m 1000).
    let p = at_rest();
    let mut sim = Simulation::new(p, 0.0, 1e-10).unwrap();
    assert_eq!(sim.mode(), Mode::Stuck);
    sim.set_input_derivative(Input::BaseAcceleration, 1, -1000.0)
        .unwrap();
    let mut at = None;
    sim.advance_to(0.1, |e| {
        if at.is_none() {
            at = Some((e.time, e.mode_after));
        }
    })
    .unwrap();
    let (t, mode) = at.expect("a breakaway");
    let expected = p.b0 / (2.0 * p.m * 1000.0);
    assert!((t - expected).abs() < 1e-12, "{t} vs {expected}");
    assert_eq!(mode, Mode::SlidingDown);
    // The input's value follows the ramp.
    assert!((sim.base_acceleration() + 100.0).abs() < 1e-12);
}

#[test]
fn output_derivatives_are_the_rates_of_the_outputs() {
    // fmi2GetRealOutputDerivatives' source: sensitivities times the rates of states
    // and inputs. Against a central difference of the outputs over +-1 us along the
    // motion with a ramped input (smooth there), by the second-order one-sided
    // difference over 1 and 2 us (the input's polynomial starts here): error
    // ~1e-9 relative, bound 1e-5.
    let mut sim = Simulation::new(Parameters::default(), 0.0, 1e-12).unwrap();
    sim.advance_to(0.05, |_| {}).unwrap();
    sim.set_input_derivative(Input::BaseAcceleration, 1, 40.0)
        .unwrap();
    let (s, rates) = (sim.sensitivities(), sim.state_and_input_rates());
    let dt = 1e-6;
    let (mut ahead, mut ahead2) = (sim, sim);
    ahead.advance_to(0.05 + dt, |_| {}).unwrap();
    ahead2.advance_to(0.05 + 2.0 * dt, |_| {}).unwrap();
    let (o0, o1, o2) = (sim.outputs(), ahead.outputs(), ahead2.outputs());
    let d = |f: fn(&qzs_isolator::simulation::Outputs) -> f64| {
        (-3.0 * f(&o0) + 4.0 * f(&o1) - f(&o2)) / (2.0 * dt)
    };
    for (name, row, numeric) in [
        ("x", s.x, d(|o| o.x)),
        ("v", s.v, d(|o| o.v)),
        ("a_body", s.a_body, d(|o| o.a_body)),
        ("F_base", s.f_base, d(|o| o.f_base)),
        ("F_spring", s.f_spring, d(|o| o.f_spring)),
        ("E_dissipated", s.e_dissipated, d(|o| o.e_dissipated)),
        ("x_base", s.x_base, d(|o| o.x_base)),
        ("v_base", s.v_base, d(|o| o.v_base)),
        ("x_max", s.x_max, d(|o| o.x_max)),
    ] {
        let analytic = row.dot(&rates);
        assert!(
            (analytic - numeric).abs() < 1e-5 * analytic.abs().max(1.0),
            "{name}: {analytic} vs {numeric}"
        );
    }
}

/// A seeded random floor at 1 kHz (5 m/s2 r.m.s., about Gaussian: the sum of 12
/// uniform numbers), the kind of signal `qzs vibration random` drives the FMU with.
fn random_floor(samples: usize) -> Vec<f64> {
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut uniform = move || {
        // Knuth's MMIX linear congruential generator, top 53 bits.
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..samples)
        .map(|_| 5.0 * ((0..12).map(|_| uniform()).sum::<f64>() - 6.0))
        .collect()
}

/// `a_body` at every sample of `signal` (interval `H`) driven as a co-simulation
/// master with `canInterpolateInputs` drives it: the value and the slope to the next
/// sample, one step, the hold at its end.
fn a_body_under(params: Parameters, signal: &[f64], tolerance: f64) -> Vec<f64> {
    let mut sim = Simulation::new(params, 0.0, tolerance).unwrap();
    let mut a_body = Vec::with_capacity(signal.len());
    for (k, pair) in signal.windows(2).enumerate() {
        sim.set_input(Input::BaseAcceleration, pair[0]).unwrap();
        a_body.push(sim.outputs().a_body);
        sim.set_input_derivative(Input::BaseAcceleration, 1, (pair[1] - pair[0]) / H)
            .unwrap();
        sim.advance_to((k + 1) as f64 * H, |_| {}).unwrap();
        sim.hold_inputs().unwrap();
    }
    a_body
}

#[test]
fn a_random_interpolated_input_converges_with_the_tolerance() {
    // The undamped, frictionless isolator (nothing forgets an error) under 10 s of a
    // random floor, at the default tolerance against 1e-12. Each step ends at its
    // communication point, where the input's slope changes, so each is one
    // integrator step whose error the control bounds (seen: 8.5e-10 m/s2 in a_body
    // over the run). When steps ran past the point with the slope that ends there and
    // the state was read from the dense output, the same run was off by 2.6e-6 m/s2
    // (6.6e-4 over 60 s): a bound of 1e-7 tells the two apart with a factor of 26 on
    // one side and 100 on the other.
    let params = Parameters {
        friction_model: FrictionModel::None,
        v_start: 0.0,
        start_in_equilibrium: true,
        ..Parameters::default()
    };
    let signal = random_floor(10_001);
    let loose = a_body_under(params, &signal, 1e-8);
    let tight = a_body_under(params, &signal, 1e-12);
    let worst = loose
        .iter()
        .zip(&tight)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-7, "a_body differs by up to {worst:e} m/s2");
}
