//! Integration tests of the physics core: the paper's published numbers, analytic
//! solutions, self-convergence, energy balance, stick-slip and the independence of the
//! results from how a co-simulation master slices time.
//!
//! Every expected number says where it comes from (paper equation, analytic formula,
//! tight-tolerance run) and why its tolerance is what it is. The measured figures quoted
//! in comments are from `cargo test --release --test physics -- --nocapture` (the
//! tests print them).

use qzs_isolator::model::dynamics::{
    DISSIPATED, Event, Mode, V, X, applied_force, mechanical_energy,
};
use qzs_isolator::model::{
    FrictionModel, KinkSite, Parameters, SpringModel, friction_level, restoring_stiffness,
};
use qzs_isolator::scenarios::{paper_case_1, paper_case_2, run_first_oscillation};
use qzs_isolator::simulation::{
    DEFAULT_MAX_STEPS_PER_ADVANCE, DEFAULT_TOLERANCE, EventRecord, Outputs, Simulation,
    SimulationError,
};

/// Impact energy of the paper's experiments, J (SPEC section 4).
const IMPACT_ENERGY: f64 = 2000.0;

/// Runs `params` from t = 0 with communication points `i/points_per_second` up to
/// `last_point`, as a co-simulation master would, and returns the outputs at every
/// point (index 0 is the start), the events and the final simulation.
///
/// Times are computed as `i / points_per_second`, never accumulated, so that runs with
/// different communication steps meet at bitwise identical times (`i/n` is the
/// correctly rounded value of the same rational number for every `n`).
/// How [`sampled_run`] advances: on the integrator's own grid (as the FMU does), or
/// restarting at every point (as a naive co-simulation FMU does).
#[derive(Clone, Copy)]
enum Stepping {
    OwnGrid,
    Restarting,
}

fn sampled_run(
    params: Parameters,
    tolerance: f64,
    points_per_second: u32,
    last_point: u32,
    stepping: Stepping,
) -> (Vec<Outputs>, Vec<EventRecord>, Simulation) {
    let mut sim = Simulation::new(params, 0.0, tolerance).expect("valid parameters");
    let mut outputs = vec![sim.outputs()];
    let mut events = Vec::new();
    for i in 1..=last_point {
        let t = f64::from(i) / f64::from(points_per_second);
        let on_event = |e: &EventRecord| events.push(*e);
        match stepping {
            Stepping::OwnGrid => sim.advance_to(t, on_event),
            Stepping::Restarting => sim.advance_to_restarting(t, on_event),
        }
        .expect("advance");
        outputs.push(sim.outputs());
    }
    (outputs, events, sim)
}

/// Bisection for a root of a continuous `f` with a sign change
/// `f(lo) < 0 < f(hi)`, down to adjacent `f64` values.
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    assert!(f(lo) < 0.0 && f(hi) > 0.0, "root not bracketed");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The tanh fit's integral `int_0^x (h*tanh(k*u + d) - a) du` (paper eq. 4, left-hand
/// side), evaluated here independently of the crate's `spring_potential`.
fn tanh_fit_work(p: &Parameters, x: f64) -> f64 {
    p.h / p.k * ((p.k * x + p.d).cosh() / p.d.cosh()).ln() - p.a * x
}

fn max_abs_diff(a: impl IntoIterator<Item = f64>, b: impl IntoIterator<Item = f64>) -> f64 {
    a.into_iter()
        .zip(b)
        .map(|(u, w)| (u - w).abs())
        .fold(0.0, f64::max)
}

// ---------------------------------------------------------------------------------------
// 1. Paper case 1: constant friction, x0 = 0, b0 = 2805.57 N, 2000 J.
// ---------------------------------------------------------------------------------------

#[test]
fn case1_lower_stop_solves_the_exact_energy_balance_and_paper_eq_4() {
    let p = paper_case_1();
    let energy = 0.5 * p.m * p.v_start * p.v_start;
    // v_start is sqrt(2*2000/142.85) to 16 digits (parameters.rs).
    assert!((energy - IMPACT_ENERGY).abs() < 1e-9);
    let (first, _) = run_first_oscillation(p, 2.0, DEFAULT_TOLERANCE).unwrap();

    // Exact energy balance of the model on the way down (v > 0, friction b0/2 up):
    //   m*x'' = m*g - R(x) - b0/2   =>   int_0^x1 (R(x) - (m*g - b0/2)) dx = m*V0^2/2,
    // with R(x) = h*tanh(k*x + d) - a (x0 = 0). m*g - b0/2 = 1402.787 - 1402.785 = 0.002 N:
    // the paper's eq. 2 (m*g = b0/2) holds only to the rounding of m.
    let residual = p.m * p.g - 0.5 * p.b0;
    assert!((residual - 0.002).abs() < 1e-3, "m*g - b0/2 = {residual}");
    let exact = bisect(|x| tanh_fit_work(&p, x) - residual * x - energy, 0.1, 2.0);
    // Tolerance 1e-8 m: the integrator's relative tolerance (1e-8) times x1 ~ 0.7 m,
    // plus the event location (1e-15 in theta). Measured: 2.1e-9 m.
    let err_exact = (first.x_max - exact).abs();
    println!(
        "case 1: x_max = {:.12}, exact balance {exact:.12}, error {err_exact:.2e}",
        first.x_max
    );
    assert!(err_exact < 1e-8, "x_max {} vs exact {exact}", first.x_max);

    // The paper's eq. 4 literally (it takes m*g = b0/2 exactly):
    //   (h/k)*ln(cosh(k*x1 + d)/cosh(d)) - a*x1 = m*V0^2/2,   paper: x1 = 0.703 m.
    // Its root differs from the model's by residual*x1/F(x1) ~ 0.002*0.7/3198 = 4.4e-7 m,
    // so the tolerance is 1e-6 m.
    let eq4 = bisect(|x| tanh_fit_work(&p, x) - energy, 0.1, 2.0);
    println!(
        "case 1: eq. 4 root {eq4:.12}, model - eq. 4 = {:.2e}",
        first.x_max - eq4
    );
    assert!((first.x_max - eq4).abs() < 1e-6);
    // and the paper's printed x1 = 0.703 m: eq. 4's root is 0.70350 m, which the paper
    // truncates to three digits, so the tolerance is one unit of the last digit.
    assert!((eq4 - 0.703).abs() < 0.001, "eq. 4 gives {eq4}");
}

#[test]
fn case1_friction_work_is_exact_and_eq_8_hysteresis_balance_holds() {
    let p = paper_case_1();
    let (first, _) = run_first_oscillation(p, 2.0, DEFAULT_TOLERANCE).unwrap();
    let (x_max, x_2) = (
        first.x_max,
        first.t_x_2.is_finite().then_some(first.x_2).unwrap(),
    );
    // The upper stop is above the neutral position (paper: x_2 < 0 is required).
    assert!(x_2 < 0.0, "x_2 = {x_2}");

    // Friction work with the constant level b0/2 over the path 0 -> x_max -> x_2:
    //   W = (b0/2)*(x_max + (x_max - x_2)) = (b0/2)*(2*x_max - x_min).
    // E_dissipated is integrated by the solver as a third state with E' = (b0/2)*|v|.
    // Within each sliding segment E -/+ (b0/2)*x is a linear invariant, which every
    // Runge-Kutta method preserves exactly, and the events snap x exactly: so W is
    // exact to rounding, not just to the tolerance. Tolerance 1e-12 relative (a few
    // hundred ulps; measured: 2e-16), much tighter than the 1e-6 a tolerance-level
    // check would need.
    let work = 0.5 * p.b0 * (2.0 * x_max - x_2);
    let rel = (first.dissipated - work).abs() / work;
    println!(
        "case 1: E_dissipated at x_2 = {:.6} J, (b0/2)(2x_max - x_min) = {work:.6} J, rel {rel:.2e}",
        first.dissipated
    );
    assert!(rel < 1e-12);

    // Paper eq. 8: (x1 - x2)*b0 = m*V0^2/2 (hysteresis loop area = impact energy).
    // The model gives ~1998.4 J. Eq. 8 is the paper's design condition, not an identity:
    // it leaves out the potential energy the body still has at x_2 != 0 and the
    // (b0/2)*|x_2| of the loop not travelled on the way down, and b0 itself was tuned
    // on plots (pictures 4, 9). SPEC section 4 expects about 2% from plot-read values,
    // so the tolerance is 2%.
    let loop_area = (x_max - x_2) * p.b0;
    println!("case 1: eq. 8 loop area {loop_area:.4} J (x_max {x_max:.6}, x_2 {x_2:.6})");
    assert!(
        (loop_area / IMPACT_ENERGY - 1.0).abs() < 0.02,
        "loop area {loop_area}"
    );

    // What does hold exactly: energy at the upper stop (v = 0),
    //   E_impact = W + [U_net(x_2) - U_net(0)],   U_net(x) = int_0^x (R - m*g) du,
    // and b0*(x_max - x_2) = W - (b0/2)*x_2, hence
    //   b0*(x_max - x_2) = E_impact - U_net(x_2) - (b0/2)*x_2      (U_net(0) = 0).
    // Tolerance 1e-6 relative, as for W.
    let u_net = tanh_fit_work(&p, x_2) - p.m * p.g * x_2;
    let predicted = IMPACT_ENERGY - u_net - 0.5 * p.b0 * x_2;
    println!("case 1: loop area from the exact balance {predicted:.6} J");
    assert!((loop_area - predicted).abs() < 1e-6 * IMPACT_ENERGY);
}

// ---------------------------------------------------------------------------------------
// 2. Paper case 2 (the defaults): SPEC section 4's table.
// ---------------------------------------------------------------------------------------

#[test]
fn case2_reproduces_every_published_number_within_two_percent() {
    let p = paper_case_2();
    assert_eq!(p, Parameters::default());
    let (c, _) = run_first_oscillation(p, 2.0, DEFAULT_TOLERANCE).unwrap();
    let Parameters { h, a, m, g, b0, .. } = p;
    // (name, paper value from SPEC section 4 / the paper's text, model value).
    // The paper's values are read off plots: 2% is the agreement SPEC section 4 expects.
    let rows = [
        (
            "velocity at x = x_star going down, m/s",
            4.12,
            c.v_at_x_star_down,
        ),
        ("lower stop x_max, m", 0.70, c.x_max),
        (
            "velocity at x = x_star coming up, m/s",
            -0.74,
            c.v_at_x_star_up,
        ),
        ("velocity at x = 0 coming up, m/s", -1.82, c.v_at_zero_up),
        ("upper stop x_2, m", -0.11, c.x_2),
        ("F(x_2) = R(x_2) - m*g, N", -5450.0, c.force_at_x_2),
        (
            "ratio |F(x_2)|/(h - a - m*g + b0/2)",
            1.56,
            c.force_at_x_2.abs() / (h - a - m * g + b0 / 2.0),
        ),
        (
            "share of impact energy dissipated",
            0.88,
            c.dissipated / IMPACT_ENERGY,
        ),
    ];
    for (name, paper, model) in rows {
        let rel = (model - paper) / paper;
        println!(
            "case 2: {name:<42} paper {paper:>9.4} model {model:>12.6} ({:+.2} %)",
            100.0 * rel
        );
        assert!(rel.abs() < 0.02, "{name}: paper {paper}, model {model}");
    }
    // The paper's c_1 and c_2 of eqs. 12-13 follow from the parameters (text after eq. 11):
    // c_1 = h - a - m*g + b0/2 = 3478.43 N, c_2 = h - a - m*g - b0/2 = 111.744 N.
    // With m*g = 1402.787 N they are 3478.438 and 111.748 N: the paper rounded m*g
    // slightly differently, so the tolerance is 0.01 N.
    assert!((h - a - m * g + b0 / 2.0 - 3478.43).abs() < 0.01);
    assert!((h - a - m * g - b0 / 2.0 - 111.744).abs() < 0.01);
    // Every event of the first oscillation was seen, and the body turns back at x_2
    // (f = 0 for x <= 0, so it cannot stick there).
    assert!(!c.stuck_at_x_2);
    assert!(c.t_x_max > 0.0 && c.t_x_2 > c.t_x_max);
    // The peak acceleration of the body is at the upper stop: with a_base = 0 and no
    // damper, x'' depends on x alone and is monotone between events except on the ramp
    // going up, where it stays far smaller; so a_body_peak = |F(x_2)|/m (37.6 m/s2),
    // taken at the located stop: exact to rounding (1e-12 relative).
    let (_, sim) = run_first_oscillation(p, 2.0, DEFAULT_TOLERANCE).unwrap();
    let peak = c.force_at_x_2.abs() / m;
    let got = sim.outputs().a_body_peak;
    assert!(
        (got - peak).abs() < 1e-12 * peak,
        "a_body_peak {got} vs |F(x_2)|/m {peak}"
    );
}

// ---------------------------------------------------------------------------------------
// 3. Self-convergence against a tight-tolerance run.
// ---------------------------------------------------------------------------------------

#[test]
fn default_tolerance_run_agrees_with_a_tight_tolerance_run() {
    let p = Parameters::default();
    let (normal, _, sim_normal) = sampled_run(p, DEFAULT_TOLERANCE, 1000, 2000, Stepping::OwnGrid);
    let (tight, _, sim_tight) = sampled_run(p, 1e-12, 1000, 2000, Stepping::OwnGrid);
    // The 1e-12 run is the reference: its own error is ~1e-4 of the 1e-8 run's (the
    // error is tolerance-proportional). Measured against it at tol 1e-8: max |dx|
    // 2.8e-9 m, |dx_max| 3.6e-10 m, |dx_min| 4.2e-10 m (DOP853, which the simulation
    // uses at 1e-8 and below; DOPRI5 at 1e-8 gave 1.8e-8 m). The bound is the required
    // 1e-7 m.
    //
    // The largest |dx| comes after the slow ~1 s creep back up the QZS plateau under
    // a net force of only c_2 ~ 112 N, which turns small errors into a phase error.
    // (Before the integrator continued the friction law smoothly past its kinks, the
    // steps across x = 0 and x = x_star were non-smooth and this error was 1e-7 m.)
    let err_x = max_abs_diff(normal.iter().map(|o| o.x), tight.iter().map(|o| o.x));
    let err_v = max_abs_diff(normal.iter().map(|o| o.v), tight.iter().map(|o| o.v));
    let last = (normal.last().unwrap(), tight.last().unwrap());
    let err_max = (last.0.x_max - last.1.x_max).abs();
    let err_min = (last.0.x_min - last.1.x_min).abs();
    println!(
        "self-convergence 1e-8 vs 1e-12: max |dx| {err_x:.2e} m, max |dv| {err_v:.2e} m/s, |dx_max| {err_max:.2e}, |dx_min| {err_min:.2e}; steps {} vs {}",
        sim_normal.solver_stats().accepted_steps,
        sim_tight.solver_stats().accepted_steps
    );
    assert!(err_x < 1e-7, "max |dx| = {err_x}");
    assert!(err_max < 1e-7 && err_min < 1e-7);
    // Velocity: largest at the upper stop x_2 (t ~ 1.58 s), where |x''| ~ 40 m/s2 turns
    // a small phase error into a velocity error. Tolerance 5e-6 m/s: the 1e-7 m of x
    // times the largest |x''/v| rate near that stop, ~50 1/s. Measured: 3.6e-7 m/s.
    assert!(err_v < 5e-6, "max |dv| = {err_v}");
    assert_eq!(sim_normal.event_count, sim_tight.event_count);

    // Tolerance proportionality: at tol 1e-10 the error is ~100x smaller (measured
    // 8.7e-11 m, by DOP853, which the simulation uses below 1e-8); bound 1e-9 m, 1/100
    // of the bound above.
    let (tol10, _, _) = sampled_run(p, 1e-10, 1000, 2000, Stepping::OwnGrid);
    let err_x10 = max_abs_diff(tol10.iter().map(|o| o.x), tight.iter().map(|o| o.x));
    println!("self-convergence 1e-10 vs 1e-12: max |dx| {err_x10:.2e} m");
    assert!(err_x10 < 1e-9, "max |dx| at tol 1e-10 = {err_x10}");
}

// ---------------------------------------------------------------------------------------
// 4. Analytic linear spring without friction.
// ---------------------------------------------------------------------------------------

/// Linear spring, no friction, starting at the static equilibrium with the impact
/// velocity: `x(t) = x_eq + (V0/omega)*sin(omega*t)`, `omega = sqrt(c_lin/m)`.
fn linear_oscillator() -> (Parameters, f64, f64) {
    let base = Parameters::default();
    let x_eq = base.m * base.g / base.c_lin - base.x0;
    let p = Parameters {
        spring_model: SpringModel::Linear,
        friction_model: FrictionModel::None,
        x_start: x_eq,
        ..base
    };
    let omega = (p.c_lin / p.m).sqrt();
    (p, x_eq, omega)
}

#[test]
fn linear_spring_first_stop_is_located_at_a_quarter_period() {
    let (p, x_eq, omega) = linear_oscillator();
    let mut sim = Simulation::new(p, 0.0, DEFAULT_TOLERANCE).unwrap();
    let mut stops = Vec::new();
    sim.advance_to(1.0, |e| stops.push(*e)).unwrap();
    assert!(stops.iter().all(|e| e.event == Event::Stop));
    // Analytic: v = V0*cos(omega*t) = 0 first at t = pi/(2*omega), x = x_eq + V0/omega.
    let t_stop = std::f64::consts::FRAC_PI_2 / omega;
    let x_stop = x_eq + p.v_start / omega;
    let first = stops[0];
    let dt = (first.time - t_stop).abs();
    println!(
        "linear: first stop at {:.15} s, analytic {t_stop:.15} s, error {dt:.2e} s; x error {:.2e} m",
        first.time,
        (first.state[X] - x_stop).abs()
    );
    // Tolerance 1e-10 s. The stop is the root of v on the dense output, found to 1e-15
    // of the step, so its time error is the velocity's integration error there divided
    // by the deceleration omega*V0 = 78 m/s2: the global v error after a quarter period
    // at tol 1e-8 is ~2e-9 m/s, i.e. ~2e-11 s (measured: 2.2e-11 s).
    assert!(dt < 1e-10, "stop time error {dt}");
    // Amplitude: tolerance 4e-9 m, rtol 1e-8 x the 0.36 m amplitude. Measured: 6e-10 m.
    assert!((first.state[X] - x_stop).abs() < 4e-9);
    assert_eq!(first.state[V], 0.0, "the stop is snapped to v = 0 exactly");
    assert_eq!(
        (first.mode_before, first.mode_after),
        (Mode::SlidingDown, Mode::SlidingUp)
    );
    // The next stop is half a period later (analytic), at the upper turning point. The
    // errors grow with the number of half periods (measured: 7e-11 s, 1.8e-9 m), so
    // the tolerances are 1e-9 s and 4e-9 m (as above).
    let second = stops[1];
    assert_eq!(second.event, Event::Stop);
    assert!((second.time - 3.0 * t_stop).abs() < 1e-9);
    assert!((second.state[X] - (x_eq - p.v_start / omega)).abs() < 4e-9);
}

/// Largest relative drift of the mechanical energy over `periods` periods, sampled at
/// every event and every 5 ms.
fn linear_energy_drift(tolerance: f64, periods: f64) -> (f64, f64, u64) {
    let (p, _, omega) = linear_oscillator();
    let t_end = periods * 2.0 * std::f64::consts::PI / omega;
    let e0 = mechanical_energy(&p, p.x_start, p.v_start);
    let mut sim = Simulation::new(p, 0.0, tolerance).unwrap();
    let mut drift: f64 = 0.0;
    let mut last_stop_error: f64 = 0.0;
    let mut stops = 0u32;
    let n = (t_end / 0.005).ceil() as u32;
    for i in 1..=n {
        let t = (f64::from(i) * 0.005).min(t_end);
        sim.advance_to(t, |e| {
            let e_now = mechanical_energy(&p, e.state[X], e.state[V]);
            drift = drift.max((e_now - e0).abs() / e0);
            stops += 1;
            // k-th stop at (2k - 1)*pi/(2*omega).
            let t_analytic = f64::from(2 * stops - 1) * std::f64::consts::FRAC_PI_2 / omega;
            last_stop_error = (e.time - t_analytic).abs();
        })
        .unwrap();
        let y = sim.state();
        drift = drift.max((mechanical_energy(&p, y[X], y[V]) - e0).abs() / e0);
    }
    assert_eq!(f64::from(stops), 2.0 * periods, "two stops per period");
    (drift, last_stop_error, sim.solver_stats().accepted_steps)
}

#[test]
fn linear_spring_conserves_energy_over_100_periods() {
    // The energy of an exact solution is constant: E0 = m*V0^2/2 + c_lin*(x_eq + x0)^2/2
    // - m*g*x_eq = 2031.56 J (analytic). Runge-Kutta methods are not symplectic: the
    // energy error grows linearly in time, proportionally to the tolerance. Measured
    // drift over 100 periods (42.5 s, 200 stop events): tol 1e-8 (default): 1.3e-6;
    // tol 1e-12: 6.3e-11 (both DOP853). So below 1e-9 relative
    // needs a tight tolerance; the test uses 1e-12.
    let drift_at = |tol| {
        let (drift, stop_error, steps) = linear_energy_drift(tol, 100.0);
        println!(
            "linear, tol {tol:.0e}: energy drift over 100 periods {drift:.2e} relative, 200th stop time error {stop_error:.2e} s, {steps} steps"
        );
        (drift, stop_error)
    };
    let (drift, stop_error) = drift_at(1e-12);
    assert!(drift < 1e-9, "energy drift {drift}");
    // The phase error accumulates too; after 200 stops it is ~3.5e-12 s (measured): the
    // tolerance 1e-11 s is the first stop's 1e-10 s scaled down with the tolerance.
    assert!(stop_error < 1e-11, "200th stop time error {stop_error}");
    // The default tolerance: drift below 1e-5 = 1000 x tol (7x the measured 1.3e-6,
    // which is ~1.4e-8 per period: 1.4 x tol per period).
    let (drift_default, _) = drift_at(1e-8);
    assert!(
        drift_default < 1e-5,
        "default-tolerance drift {drift_default}"
    );
    // and the drift is tolerance-proportional: 1e4 less tolerance, >= 1e3 less drift.
    assert!(drift < drift_default / 1e3);
}

// ---------------------------------------------------------------------------------------
// 5. Energy balance: mechanical energy + dissipated work is constant.
// ---------------------------------------------------------------------------------------

/// Largest `|E_mech + E_dissipated - E0| / E0` at every 1 ms output point over 2 s, and
/// the run's outputs.
fn energy_balance_error(p: Parameters) -> (f64, Vec<Outputs>, Vec<EventRecord>) {
    let e0 = mechanical_energy(&p, p.x_start, p.v_start);
    let (outputs, events, _) = sampled_run(p, DEFAULT_TOLERANCE, 1000, 2000, Stepping::OwnGrid);
    let err = outputs
        .iter()
        .map(|o| (mechanical_energy(&p, o.x, o.v) + o.e_dissipated - e0).abs() / e0.abs())
        .fold(0.0, f64::max);
    (err, outputs, events)
}

#[test]
fn energy_balance_holds_at_every_output_point_for_tanh_and_geometric_springs() {
    // With a_base = 0, d/dt E_mech = -(friction + damper power) = -d/dt E_dissipated
    // exactly, so the sum is E0 (analytic). Tolerance 1e-6 relative: 100x the
    // integrator's relative tolerance, for the energy error accumulated over the run's
    // ~10 events. Measured values are printed.
    let tanh = Parameters::default();
    // Geometric model (paper eq. 1 derived, picture 2), two offsets:
    // - x0 = 0.05 m: R(0) = 1448 N ~ m*g = 1403 N, the static equilibrium near the
    //   neutral position, as x0 = 0.045 m is for the tanh fit. The 2000 J impact drives
    //   the body through the plateau into the depression (s = x + x0 ~ 0.6 m), where it
    //   sticks on the way back: the balance must also hold across the stick.
    // - x0 = 0.2 m: the body starts on the plateau (R(0) = 3169 N); it passes the
    //   depression and reaches the stiffening branch beyond it, then oscillates.
    // R(s) stays above 1590 N > m*g for s > 0.2 m and grows again beyond s ~ 0.65 m (the
    // springs are stretched), so neither run leaves the physically meaningful range.
    let geometric = |x0| Parameters {
        spring_model: SpringModel::Geometric,
        x0,
        ..Parameters::default()
    };
    // With the optional viscous damper (c_v = 200 N.s/m), whose work is in
    // E_dissipated too.
    let damped = Parameters { c_v: 200.0, ..tanh };
    for (name, p) in [
        ("tanh", tanh),
        ("tanh with damper", damped),
        ("geometric x0 = 0.05", geometric(0.05)),
        ("geometric x0 = 0.2", geometric(0.2)),
    ] {
        let (err, outputs, events) = energy_balance_error(p);
        let last = outputs.last().unwrap();
        println!(
            "energy balance {name}: max error {err:.2e} relative; x_max {:.4}, x_min {:.4}, stuck at end {}, {} events",
            last.x_max,
            last.x_min,
            last.stuck,
            events.len()
        );
        assert!(err < 1e-6, "{name}: energy balance error {err}");
        // The runs do what the comments above say.
        assert!(
            last.x_max > 0.5 && last.x_max < 0.75,
            "{name}: x_max {}",
            last.x_max
        );
        assert!(events.iter().any(|e| e.event == Event::Stop));
    }
    let (_, outputs, events) = energy_balance_error(geometric(0.05));
    assert!(outputs.last().unwrap().stuck);
    assert!(events.iter().any(|e| e.mode_after == Mode::Stuck));
}

// ---------------------------------------------------------------------------------------
// 6. Stick-slip.
// ---------------------------------------------------------------------------------------

/// Constant friction b0/2 = 1683 N, body at rest at the neutral position, where
/// R(0) = 1395 N ~ m*g: the applied force (8 N) is far within the friction level.
fn at_rest_with_constant_friction() -> Parameters {
    Parameters {
        friction_model: FrictionModel::Constant,
        x_start: 0.0,
        v_start: 0.0,
        ..Parameters::default()
    }
}

#[test]
fn body_at_rest_within_the_friction_level_stays_stuck_exactly() {
    let p = at_rest_with_constant_friction();
    assert!(applied_force(&p, 0.0, 0.0, 0.0).abs() < friction_level(&p, 0.0));
    let (outputs, events, mut sim) =
        sampled_run(p, DEFAULT_TOLERANCE, 1000, 2000, Stepping::OwnGrid);
    // Stuck means exactly stuck: no drift of x, v exactly 0, no event (SPEC section 1).
    for o in &outputs {
        assert!(o.stuck);
        assert_eq!((o.x, o.v, o.e_dissipated), (0.0, 0.0, 0.0));
        // Static friction balances the applied force; the base carries the weight.
        assert_eq!(o.f_friction, applied_force(&p, 0.0, 0.0, 0.0));
        assert_eq!(o.a_body, 0.0);
        assert!((o.f_base - p.m * p.g).abs() < 1e-9);
    }
    assert!(events.is_empty());
    // A long advance in one call changes nothing either.
    sim.advance_to(1.0e4, |_| panic!("no event while stuck"))
        .unwrap();
    assert_eq!(*sim.state(), [0.0, 0.0, 0.0]);
    assert_eq!(sim.mode(), Mode::Stuck);
    assert_eq!(sim.time(), 1.0e4);
}

#[test]
fn base_acceleration_step_breaks_a_stuck_body_away_exactly_at_the_step_time() {
    let p = at_rest_with_constant_friction();
    let tolerance = 1e-10;
    let mut sim = Simulation::new(p, 0.0, tolerance).unwrap();
    let mut events = Vec::new();
    // Up to 0.5 s: stuck.
    for i in 1..=500 {
        sim.advance_to(f64::from(i) / 1000.0, |e| events.push(*e))
            .unwrap();
        assert_eq!(sim.mode(), Mode::Stuck);
    }
    // A step the friction can still hold: a_base = -0.5 g adds 0.5*m*g = 701 N down;
    // applied force 8 + 701 = 709 N < b0/2 = 1683 N: no switch, still exactly at rest.
    assert_eq!(sim.set_base_acceleration(-0.5 * p.g).unwrap(), None);
    for i in 501..=1000 {
        sim.advance_to(f64::from(i) / 1000.0, |e| events.push(*e))
            .unwrap();
        assert_eq!(sim.mode(), Mode::Stuck);
        assert_eq!(sim.state()[X], 0.0);
    }
    assert!(events.is_empty());
    // At t = 1 s, a_base = -2 g: applied m*3g - R(0) = 2813 N > 1683 N: breakaway
    // downward, at exactly this time (the switch is reported by the setter itself).
    let a_step = -2.0 * p.g;
    let t_step = 1.0;
    assert_eq!(sim.time(), t_step);
    let switch = sim.set_base_acceleration(a_step).unwrap();
    assert_eq!(switch, Some((Mode::Stuck, Mode::SlidingDown)));
    assert_eq!(sim.mode(), Mode::SlidingDown);
    assert_eq!(
        *sim.state(),
        [0.0, 0.0, 0.0],
        "the state at the switch is the stuck one"
    );

    // Motion just after the step, from the Taylor series of the equation of motion at
    // x = 0, v = 0 (R' = dR/dx at 0, friction constant so f' = 0):
    //   x'' = a0 = (applied - b0/2)/m,  x''' = -(R'/m)*v = 0,  x'''' = -(R'/m)*a0
    //   x(t_step + s) = a0*s^2/2 - (R'/m)*a0*s^4/24 + O(s^6).
    // A breakaway delayed by delta would give x ~ a0*(s - delta)^2/2, a relative change
    // of 2*delta/s. With s = 1 ms, the 1e-7 relative tolerance (integration at 1e-10
    // plus the neglected s^6 term, ~1e-10) proves |delta| < 5e-11 s.
    let a0 = (applied_force(&p, 0.0, 0.0, a_step) - 0.5 * p.b0) / p.m;
    let stiffness = restoring_stiffness(&p, 0.0);
    for j in 1..=10 {
        let s = f64::from(j) * 1e-4;
        sim.advance_to(t_step + s, |e| events.push(*e)).unwrap();
        let expected = a0 * s * s / 2.0 - stiffness / p.m * a0 * s.powi(4) / 24.0;
        let rel = (sim.state()[X] - expected).abs() / expected;
        if j == 10 {
            println!(
                "breakaway: x(t_step + 1 ms) = {:.12e} m, Taylor {expected:.12e} m, rel {rel:.2e}",
                sim.state()[X]
            );
        }
        assert!(rel < 1e-7, "s = {s}: x = {} vs {expected}", sim.state()[X]);
        assert!(sim.state()[V] > 0.0);
    }
    assert!(events.is_empty());
}

#[test]
fn body_sliding_to_rest_sticks_with_exactly_zero_velocity() {
    // From the neutral position with 0.5 m/s down and constant friction b0/2: the body
    // stops within ~1 cm, where |m*g - R(x)| ~ 250 N < 1683 N, so it must stick.
    let p = Parameters {
        v_start: 0.5,
        ..at_rest_with_constant_friction()
    };
    let (outputs, events, sim) = sampled_run(p, DEFAULT_TOLERANCE, 1000, 2000, Stepping::OwnGrid);
    assert_eq!(events.len(), 1, "one stop, then nothing: {events:?}");
    let stop = events[0];
    assert_eq!(stop.event, Event::Stop);
    assert_eq!(
        (stop.mode_before, stop.mode_after),
        (Mode::SlidingDown, Mode::Stuck)
    );
    let x_stop = stop.state[X];

    // Where it stops: energy balance on the way down,
    //   m*v0^2/2 = int_0^xs (R(x) - m*g + b0/2) dx,  R = h*tanh(k*(x + x0) + d) - a,
    // solved by bisection. Tolerance 1e-9 m: the 1e-8 tolerance on a 1 cm travel.
    let shifted = |x: f64| tanh_fit_work(&p, x + p.x0) - tanh_fit_work(&p, p.x0);
    let kinetic = 0.5 * p.m * p.v_start * p.v_start;
    let exact = bisect(
        |x| shifted(x) - (p.m * p.g - 0.5 * p.b0) * x - kinetic,
        1e-6,
        0.1,
    );
    println!(
        "stick after sliding: stops at {x_stop:.12} m (t = {:.6} s), exact {exact:.12}",
        stop.time
    );
    assert!((x_stop - exact).abs() < 1e-9);
    // The applied force there is within the friction level (the reason it sticks).
    assert!(applied_force(&p, x_stop, 0.0, 0.0).abs() < friction_level(&p, x_stop));

    // After the stop: v exactly 0, x exactly the stop, stuck, friction work b0/2 * x_stop.
    let first_after = (stop.time * 1000.0).ceil() as usize;
    for o in &outputs[first_after..] {
        assert!(o.stuck);
        assert_eq!(o.v, 0.0);
        assert_eq!(o.x, x_stop);
        assert_eq!(o.e_dissipated, outputs[first_after].e_dissipated);
        assert_eq!(o.f_friction, applied_force(&p, x_stop, 0.0, 0.0));
        assert!((o.f_base - p.m * p.g).abs() < 1e-9);
    }
    // Before it: sliding.
    assert!(outputs[..first_after].iter().all(|o| !o.stuck && o.v > 0.0));
    let work = 0.5 * p.b0 * x_stop;
    assert!((outputs.last().unwrap().e_dissipated - work).abs() < 1e-6 * work);
    assert!(sim.outputs().stuck && sim.mode() == Mode::Stuck);
    assert_eq!(sim.outputs().x_max, x_stop);
}

// ---------------------------------------------------------------------------------------
// 7. Results do not depend on how time is sliced.
// ---------------------------------------------------------------------------------------

#[test]
fn results_do_not_depend_on_the_communication_step() {
    let p = Parameters::default();
    // Communication steps 1e-4, 1e-3, 1e-2 and 0.1 s over 2 s; common points every 0.1 s.
    let runs: Vec<(u32, Vec<Outputs>, Simulation)> = [10_000u32, 1000, 100, 10]
        .into_iter()
        .map(|n| {
            let (outputs, _, sim) = sampled_run(p, DEFAULT_TOLERANCE, n, 2 * n, Stepping::OwnGrid);
            let every = (n / 10) as usize;
            (n, outputs.into_iter().step_by(every).collect(), sim)
        })
        .collect();
    let (_, reference, reference_sim) = &runs[3];
    assert_eq!(reference.len(), 21);
    for (n, outputs, sim) in &runs {
        let dx = max_abs_diff(outputs.iter().map(|o| o.x), reference.iter().map(|o| o.x));
        let dv = max_abs_diff(outputs.iter().map(|o| o.v), reference.iter().map(|o| o.v));
        let (a, b) = (outputs.last().unwrap(), reference.last().unwrap());
        let dext = (a.x_max - b.x_max).abs().max((a.x_min - b.x_min).abs());
        println!(
            "slicing 1/{n} s vs 0.1 s: max |dx| {dx:.2e}, |dv| {dv:.2e}, extremes {dext:.2e}; {} steps",
            sim.solver_stats().accepted_steps
        );
        // SPEC section 2: results at communication points do not depend on the step
        // beyond the tolerance: 1e-7 m (as in the self-convergence test), 1e-6 m/s.
        // Measured: 0 (bitwise identical), since the steps are the same (below).
        assert!(
            dx < 1e-7 && dext < 1e-7,
            "1/{n} s: dx {dx}, extremes {dext}"
        );
        assert!(dv < 1e-6, "1/{n} s: dv {dv}");
        // By design (dense output, no restart at communication points) the integrator
        // takes exactly the same steps whatever the slicing.
        assert_eq!(
            sim.solver_stats().accepted_steps,
            reference_sim.solver_stats().accepted_steps
        );
        assert_eq!(sim.event_count, reference_sim.event_count);
    }
}

/// DOP853 completes a step's dense output (3 more right-hand-side evaluations) only
/// where something is read inside the step: an event, an extreme of a_body, a
/// communication point. A run with no communication points inside its steps skips the
/// rest, and must end exactly where a finely sliced run ends.
#[test]
fn unread_dense_outputs_are_skipped_without_changing_any_result() {
    for (name, p) in [
        ("default (tanh)", Parameters::default()),
        (
            "geometric",
            Parameters {
                spring_model: SpringModel::Geometric,
                ..Parameters::default()
            },
        ),
        (
            "tanh with a damper",
            Parameters {
                c_v: 300.0,
                ..Parameters::default()
            },
        ),
    ] {
        let mut one_call = Simulation::new(p, 0.0, DEFAULT_TOLERANCE).unwrap();
        one_call.advance_to(2.0, |_| {}).unwrap();
        let mut sliced = Simulation::new(p, 0.0, DEFAULT_TOLERANCE).unwrap();
        for i in 1..=2000 {
            sliced.advance_to(f64::from(i) / 1000.0, |_| {}).unwrap();
        }
        let (a, b) = (one_call.solver_stats(), sliced.solver_stats());
        println!("{name}: one call {a:?}, 1 ms slices {b:?}");
        // The same steps, events and results to the last bit.
        assert_eq!(one_call.outputs(), sliced.outputs(), "{name}");
        assert_eq!(one_call.event_count, sliced.event_count, "{name}");
        assert_eq!(
            (a.accepted_steps, a.rejected_steps),
            (b.accepted_steps, b.rejected_steps),
            "{name}"
        );
        // Fewer evaluations, by 3 per skipped dense output. Measured (default): 627
        // against 729, 34 of 45 steps skipped.
        assert!(a.rhs_evaluations < b.rhs_evaluations, "{name}: {a:?} {b:?}");
        assert_eq!((b.rhs_evaluations - a.rhs_evaluations) % 3, 0, "{name}");
    }
}

#[test]
fn restarting_at_each_communication_point_agrees_to_the_tolerance() {
    let p = Parameters::default();
    let (normal, _, sim_normal) = sampled_run(p, DEFAULT_TOLERANCE, 1000, 2000, Stepping::OwnGrid);
    let (restarted, _, sim_restarted) =
        sampled_run(p, DEFAULT_TOLERANCE, 1000, 2000, Stepping::Restarting);
    let dx = max_abs_diff(normal.iter().map(|o| o.x), restarted.iter().map(|o| o.x));
    let (a, b) = (normal.last().unwrap(), restarted.last().unwrap());
    let dext = (a.x_max - b.x_max).abs().max((a.x_min - b.x_min).abs());
    println!(
        "restart at each 1 ms: max |dx| {dx:.2e} m, extremes {dext:.2e} m; steps {} vs {}",
        sim_restarted.solver_stats().accepted_steps,
        sim_normal.solver_stats().accepted_steps
    );
    // The restarting run integrates exactly to each communication point (no dense
    // output) with steps of at most 1 ms, so it is far more accurate than the normal
    // run, and their difference is the normal run's own error: measured 2.8e-9 m,
    // extremes 6e-10 m. Both are held to the self-convergence bound, 1e-7 m.
    assert!(dx < 1e-7 && dext < 1e-7, "dx {dx}, extremes {dext}");
    assert_eq!(sim_normal.event_count, sim_restarted.event_count);
    // The restarts cost steps: at least one per communication point.
    assert!(sim_restarted.solver_stats().accepted_steps >= 2000);

    // The difference is tolerance-proportional: at tol 1e-10 it is ~100x smaller
    // (measured 8.8e-11 m), so bound 1e-9 m.
    let (normal, _, _) = sampled_run(p, 1e-10, 1000, 2000, Stepping::OwnGrid);
    let (restarted, _, _) = sampled_run(p, 1e-10, 1000, 2000, Stepping::Restarting);
    let dx_tight = max_abs_diff(normal.iter().map(|o| o.x), restarted.iter().map(|o| o.x));
    println!("restart at each 1 ms, tol 1e-10: max |dx| {dx_tight:.2e} m");
    assert!(dx_tight < 1e-9, "dx at tol 1e-10: {dx_tight}");
}

// ---------------------------------------------------------------------------------------
// Guards: bounded work and refused input.
// ---------------------------------------------------------------------------------------

#[test]
fn step_budget_and_bad_input_are_errors_not_hangs() {
    let mut sim = Simulation::new(Parameters::default(), 0.0, DEFAULT_TOLERANCE).unwrap();
    sim.max_steps_per_advance = 3;
    match sim.advance_to(2.0, |_| {}) {
        Err(SimulationError::TooManySteps { steps: 3, .. }) => {}
        other => panic!("expected TooManySteps, got {other:?}"),
    }
    // The work of one call is bounded by counted steps, not by time: a model far too
    // stiff for the tolerance (1e12 N/m on 1 g) stops after exactly the budget.
    let stiff = Parameters {
        spring_model: qzs_isolator::model::SpringModel::Linear,
        c_lin: 1e12,
        m: 1e-3,
        ..Parameters::default()
    };
    let mut sim = Simulation::new(stiff, 0.0, DEFAULT_TOLERANCE).unwrap();
    let steps_before = sim.solver_stats().accepted_steps;
    match sim.advance_to(1.0, |_| {}) {
        Err(SimulationError::TooManySteps { steps, t }) => {
            assert_eq!(steps, DEFAULT_MAX_STEPS_PER_ADVANCE);
            assert!(t > 0.0 && t < 1.0);
        }
        other => panic!("expected TooManySteps, got {other:?}"),
    }
    let accepted = sim.solver_stats().accepted_steps - steps_before;
    assert_eq!(accepted, DEFAULT_MAX_STEPS_PER_ADVANCE);
    let mut sim = Simulation::new(Parameters::default(), 0.0, DEFAULT_TOLERANCE).unwrap();
    sim.advance_to(0.5, |_| {}).unwrap();
    let before = sim;
    assert!(matches!(
        sim.advance_to(0.4, |_| {}),
        Err(SimulationError::TimeBackwards { .. })
    ));
    assert!(matches!(
        sim.advance_to(f64::NAN, |_| {}),
        Err(SimulationError::NonFiniteInput { .. })
    ));
    assert!(matches!(
        sim.set_base_acceleration(f64::INFINITY),
        Err(SimulationError::NonFiniteInput { .. })
    ));
    assert_eq!(sim, before, "refused input changes nothing");
    assert!(matches!(
        Simulation::new(Parameters::default(), 0.0, 0.0),
        Err(SimulationError::InvalidTolerance(_))
    ));
    let bad = Parameters {
        m: -1.0,
        ..Parameters::default()
    };
    assert!(matches!(
        Simulation::new(bad, 0.0, 1e-8),
        Err(SimulationError::InvalidParameter(_))
    ));
}

/// The friction kinks of the default run are events at x = x_star on the way down and
/// up and at x = 0 each time it is crossed, with x snapped exactly onto the kink.
#[test]
fn friction_kinks_are_located_on_the_kink() {
    let p = Parameters::default();
    let mut sim = Simulation::new(p, 0.0, DEFAULT_TOLERANCE).unwrap();
    let mut events = Vec::new();
    sim.advance_to(2.0, |e| events.push(*e)).unwrap();
    for e in &events {
        if let Event::FrictionKink(site) = e.event {
            let x_kink = match site {
                KinkSite::RampStart => 0.0,
                KinkSite::RampEnd => p.x_star,
            };
            assert_eq!(e.state[X], x_kink, "snapped exactly onto the kink");
            assert_eq!(e.mode_before, e.mode_after, "a kink keeps the mode");
        }
    }
    // Events come in time order, and E_dissipated never decreases.
    for w in events.windows(2) {
        assert!(w[1].time > w[0].time);
        assert!(w[1].state[DISSIPATED] >= w[0].state[DISSIPATED]);
    }
    assert!(
        events
            .iter()
            .filter(|e| matches!(e.event, Event::FrictionKink(_)))
            .count()
            >= 3
    );
}

#[test]
fn start_in_equilibrium_puts_the_body_where_the_spring_carries_it() {
    use qzs_isolator::model::{SpringModel, restoring_force};
    // A 100 kg body on the default isolator (tuned for 142.85 kg): from x = 0 it
    // would rise to -32 mm and oscillate for ever about -16 mm (no friction below
    // x = 0). Started in
    // equilibrium it stays put. For every spring model, and with the base accelerating
    // upward at 1 g (a_base = -g doubles the load). Tolerance: R(x) = load to 1e-9
    // relative (bisection to full precision); x constant to 1e-12 m over 2 s.
    for spring_model in [
        SpringModel::Tanh,
        SpringModel::Geometric,
        SpringModel::Linear,
    ] {
        for a_base in [0.0, -9.82] {
            let p = Parameters {
                m: 100.0,
                spring_model,
                v_start: 0.0,
                x_start: 0.3, // ignored
                start_in_equilibrium: true,
                ..Parameters::default()
            };
            let load = p.m * (p.g - a_base);
            let mut sim = Simulation::with_base_acceleration(p, 0.0, DEFAULT_TOLERANCE, a_base)
                .expect("an equilibrium exists");
            let x_eq = sim.state()[X];
            assert!(
                (restoring_force(&p, x_eq) - load).abs() <= 1e-9 * load,
                "{spring_model:?}, a_base {a_base}: R({x_eq}) vs {load}"
            );
            sim.advance_to(2.0, |_| {}).unwrap();
            assert!(
                (sim.state()[X] - x_eq).abs() < 1e-12,
                "{spring_model:?}: moved"
            );
            assert_eq!(sim.state()[V], 0.0);
        }
    }
    // The default mass on the tanh spring: the equilibrium is within 0.2 mm of x = 0
    // (R(0) = m g - 10.4 N; the stiffness there is ~22.8 kN/m).
    let p = Parameters {
        start_in_equilibrium: true,
        v_start: 0.0,
        ..Parameters::default()
    };
    let x_eq = Simulation::new(p, 0.0, DEFAULT_TOLERANCE).unwrap().state()[X];
    assert!(x_eq.abs() < 1e-3 && x_eq > 0.0, "x_eq {x_eq}");
    // A load no spring position carries is an error, not a silent start at x_start.
    let hopeless = Parameters {
        m: 1e6,
        start_in_equilibrium: true,
        ..Parameters::default()
    };
    assert!(matches!(
        Simulation::new(hopeless, 0.0, DEFAULT_TOLERANCE),
        Err(SimulationError::NoEquilibrium { .. })
    ));
}
