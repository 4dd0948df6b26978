//! Unit checks of the Dormand-Prince 5(4) stepper through its public API: the step
//! itself (against the method's known stability polynomial), 5th-order convergence,
//! dense output, the rejection path, and failure reporting.

use qzs_isolator::solver::roots::first_crossing;
use qzs_isolator::solver::{Dopri5, StepError};

/// A stepper that takes steps of exactly `h` from `(t0, y0)`: tolerances so loose that
/// every step is accepted, `max_step = h`, and warm-up steps until the controller's
/// proposal has grown to `h` (it grows 10x per accepted step); then a restart, which
/// keeps the proposed step.
fn fixed_step<const N: usize>(
    h: f64,
    t0: f64,
    y0: [f64; N],
    rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
) -> Dopri5<N> {
    let mut s = Dopri5::new(1.0, [1e6; N]);
    s.base.max_step = h;
    s.restart(t0, y0, rhs).unwrap();
    for _ in 0..20 {
        s.step(rhs).unwrap();
    }
    s.restart(t0, y0, rhs).unwrap();
    s
}

/// Integrates `rhs` over `n` fixed steps of `(t1 - t0)/n`; returns the stepper.
fn integrate_fixed<const N: usize>(
    n: u32,
    t0: f64,
    t1: f64,
    y0: [f64; N],
    rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
) -> Dopri5<N> {
    let h = (t1 - t0) / f64::from(n);
    let mut s = fixed_step(h, t0, y0, rhs);
    for _ in 0..n {
        s.step(rhs).unwrap();
        let taken = s.time() - s.dense_start();
        assert!(
            (taken - h).abs() <= 1e-12 * h,
            "step {taken} instead of {h}"
        );
    }
    assert!((s.time() - t1).abs() < 1e-12);
    s
}

#[test]
fn one_step_on_linear_decay_equals_the_dopri5_stability_polynomial() {
    // For y' = lambda*y one DOPRI5 step multiplies y by R(z), z = h*lambda, with
    //   R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 + z^5/120 + z^6/600
    // (Hairer & Wanner, Solving ODEs II, section IV.2): the 5th-order Taylor polynomial
    // plus the method's own z^6 term. This checks every coefficient of the tableau that
    // a linear problem sees. Tolerance 1e-15: a few ulps of y ~ 1.
    let mut rhs = |_: f64, y: &[f64; 1]| [-y[0]];
    for h in [0.05, 0.1, 0.2, 0.4] {
        let mut s = fixed_step(h, 0.0, [1.0], &mut rhs);
        s.step(&mut rhs).unwrap();
        let z: f64 = -h;
        let r = 1.0
            + z
            + z.powi(2) / 2.0
            + z.powi(3) / 6.0
            + z.powi(4) / 24.0
            + z.powi(5) / 120.0
            + z.powi(6) / 600.0;
        assert!(
            (s.state()[0] - r).abs() < 1e-15,
            "h = {h}: {} vs R(z) = {r}",
            s.state()[0]
        );
        // Local error against exp(z): (1/600 - 1/720)*z^6 = z^6/3600 to leading order
        // (analytic); the next term, -z^7/5040, is 0.71*|z| of it, so the tolerance on
        // the ratio is |z| = h.
        let local = s.state()[0] - z.exp();
        let leading = z.powi(6) / 3600.0;
        assert!(
            (local / leading - 1.0).abs() < h,
            "h = {h}: local error {local} vs {leading}"
        );
    }
}

#[test]
fn global_error_is_fifth_order() {
    // y' = cos(t)*y, y(0) = 1: y = exp(sin t) (analytic), over [0, 2], non-autonomous so
    // the nodes c_i are exercised too. Halving h divides the error by 2^5 = 32 for a
    // 5th-order method; the observed order must be within 0.3 of 5 (measured values
    // printed: 5.26, 5.16, 5.09 for h = 0.2 -> 0.1 -> 0.05 -> 0.025).
    let mut rhs = |t: f64, y: &[f64; 1]| [t.cos() * y[0]];
    let exact = 2f64.sin().exp();
    let errors: Vec<f64> = [10u32, 20, 40, 80]
        .iter()
        .map(|&n| (integrate_fixed(n, 0.0, 2.0, [1.0], &mut rhs).state()[0] - exact).abs())
        .collect();
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!(
            "global error {:.3e} -> {:.3e}: order {order:.3}",
            w[0], w[1]
        );
        assert!((order - 5.0).abs() < 0.3, "observed order {order}");
    }
    // and the errors are far above rounding (so the orders mean something).
    // (the smallest is ~2e-12, rounding over 80 steps is ~1e-14).
    assert!(errors[3] > 1e-12);
}

#[test]
fn dense_output_is_continuous_and_fourth_order_accurate() {
    // Harmonic oscillator y'' = -y, (y, y') = (sin t, cos t) (analytic).
    let mut rhs = |_: f64, y: &[f64; 2]| [y[1], -y[0]];
    // Continuity and end points on one step of 0.3: dense(t_old) is y_old exactly,
    // dense_theta(1) reproduces the step's 5th-order solution to rounding (1e-15).
    let mut s = fixed_step(0.3, 0.0, [0.0, 1.0], &mut rhs);
    s.step(&mut rhs).unwrap();
    assert_eq!(s.dense_theta(0.0), [0.0, 1.0]);
    let end = s.dense_theta(1.0);
    assert!((end[0] - s.state()[0]).abs() < 1e-15 && (end[1] - s.state()[1]).abs() < 1e-15);
    assert_eq!(s.dense(s.time()), *s.state());
    assert_eq!(s.time_at(0.5), 0.15);

    // Order: the interpolation error inside a step is O(h^5) (4th-order continuous
    // extension): halving h divides the worst error over theta in (0, 1) by ~32.
    // Required: observed local order within 0.5 of 5.
    let worst_dense_error = |h: f64| {
        let mut rhs = |_: f64, y: &[f64; 2]| [y[1], -y[0]];
        let mut s = fixed_step(h, 0.0, [0.0, 1.0], &mut rhs);
        s.step(&mut rhs).unwrap();
        (1..20)
            .map(|i| {
                let theta = f64::from(i) / 20.0;
                let t = s.time_at(theta);
                (s.dense_theta(theta)[0] - t.sin()).abs()
            })
            .fold(0.0, f64::max)
    };
    let errors: Vec<f64> = [0.4, 0.2, 0.1]
        .iter()
        .map(|&h| worst_dense_error(h))
        .collect();
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!(
            "dense output error {:.3e} -> {:.3e}: local order {order:.3}",
            w[0], w[1]
        );
        assert!((order - 5.0).abs() < 0.5, "dense output order {order}");
    }

    // In an adaptive run at rtol 1e-10, atol 1e-12 over 10 s (1.6 periods) the dense
    // output between steps is as accurate as the steps themselves: the global error at
    // the steps is 7e-11 and in the dense output (50 points per step) 8.5e-11
    // (measured). Tolerance 1e-9: 10x the tolerance-level global error.
    let mut s = Dopri5::new(1e-10, [1e-12; 2]);
    s.restart(0.0, [0.0, 1.0], &mut rhs).unwrap();
    let mut worst: f64 = 0.0;
    let mut worst_at_steps: f64 = 0.0;
    while s.time() < 10.0 {
        s.step(&mut rhs).unwrap();
        worst_at_steps = worst_at_steps.max((s.state()[0] - s.time().sin()).abs());
        for i in 1..50 {
            let t = s.dense_start() + (s.time() - s.dense_start()) * f64::from(i) / 50.0;
            let y = s.dense(t);
            worst = worst
                .max((y[0] - t.sin()).abs())
                .max((y[1] - t.cos()).abs());
        }
    }
    println!(
        "adaptive rtol 1e-10: {} steps, worst error at steps {worst_at_steps:.2e}, in dense output {worst:.2e}",
        s.base.stats.accepted_steps
    );
    assert!(worst < 1e-9, "dense output error {worst}");
}

#[test]
fn a_step_too_large_for_the_tolerance_is_rejected_and_retried_smaller() {
    let mut rhs = |_: f64, y: &[f64; 1]| [-y[0]];
    // Loose tolerance: the controller proposes large steps.
    let mut s = Dopri5::new(1e-3, [1e-6]);
    s.restart(0.0, [1.0], &mut rhs).unwrap();
    for _ in 0..5 {
        s.step(&mut rhs).unwrap();
    }
    let loose_step = s.time() - s.dense_start();
    let before = s.base.stats;
    assert_eq!(before.rejected_steps, 0);
    // Tighten by 1e9: the proposed step now fails the error test and must be retried.
    s.base.rtol = 1e-12;
    s.base.atol = [1e-15];
    let (t0, y0) = (s.time(), s.state()[0]);
    s.step(&mut rhs).unwrap();
    let after = s.base.stats;
    let h = s.time() - t0;
    println!(
        "rejection: loose step {loose_step:.3e}, tight step {h:.3e}, {} rejections",
        after.rejected_steps
    );
    assert!(after.rejected_steps > before.rejected_steps, "no rejection");
    assert_eq!(after.accepted_steps, before.accepted_steps + 1);
    // Each attempt costs 6 evaluations (FSAL): accepted and rejected ones are counted.
    let attempts = (after.accepted_steps + after.rejected_steps)
        - (before.accepted_steps + before.rejected_steps);
    assert_eq!(after.rhs_evaluations - before.rhs_evaluations, 6 * attempts);
    // The step finally taken is much smaller and meets the new tolerance: its local
    // error (against y0*exp(-h), analytic) is within the 1e-12 relative tolerance.
    assert!(h < 0.1 * loose_step);
    let local = (s.state()[0] - y0 * (-h).exp()).abs();
    assert!(local < 1e-12 * y0.abs(), "local error {local}");
}

#[test]
fn step_size_underflow_is_reported_not_looped() {
    // At t = 1e20 no step below 16 ulps of t (~3.6e5 s) can be resolved: the first step
    // proposal (~1e-2 s) is refused at once, and the state is left untouched.
    let mut rhs = |_: f64, y: &[f64; 1]| [-y[0]];
    let mut s = Dopri5::new(1e-6, [1e-9]);
    s.restart(1e20, [1.0], &mut rhs).unwrap();
    match s.step(&mut rhs) {
        Err(StepError::StepSizeTooSmall { t, .. }) => assert_eq!(t, 1e20),
        other => panic!("expected StepSizeTooSmall, got {other:?}"),
    }
    assert_eq!((s.time(), s.state()[0]), (1e20, 1.0));

    // y' = y^2, y(0) = 1: y = 1/(1 - t) blows up at t = 1 (analytic). The controller
    // shrinks the step towards t = 1 until it falls below the resolution of t: an error
    // after a bounded number of steps, just short of the singularity.
    let mut blow_up = |_: f64, y: &[f64; 1]| [y[0] * y[0]];
    let mut s = Dopri5::new(1e-8, [1e-10]);
    s.restart(0.0, [1.0], &mut blow_up).unwrap();
    let mut steps = 0;
    let error = loop {
        match s.step(&mut blow_up) {
            Ok(()) => steps += 1,
            Err(e) => break e,
        }
        assert!(steps < 100_000, "no error before 100000 steps");
    };
    println!(
        "blow-up: {error} after {steps} steps, y = {:.3e}",
        s.state()[0]
    );
    assert!(matches!(error, StepError::StepSizeTooSmall { .. }));
    // The numerical solution's own singularity is within the tolerance-level error of
    // t = 1 (measured: 1 + 5e-10).
    assert!((s.time() - 1.0).abs() < 1e-6, "stopped at t = {}", s.time());
    assert!(s.state()[0].is_finite());
}

#[test]
fn non_finite_derivative_is_reported_not_looped() {
    // At the starting point: restart reports it.
    let mut nan = |_: f64, _: &[f64; 1]| [f64::NAN];
    let mut s = Dopri5::new(1e-8, [1e-10]);
    assert_eq!(
        s.restart(0.5, [1.0], &mut nan),
        Err(StepError::NonFiniteDerivative { t: 0.5 })
    );

    // Beyond y = 2 the right-hand side is NaN (like sqrt of a negative number): every
    // attempt that reaches there is rejected, no non-finite state is ever accepted, and
    // the stepper gives up with an error once the step cannot shrink any further.
    let mut wall = |_: f64, y: &[f64; 1]| [if y[0] < 2.0 { 1.0 } else { f64::NAN }];
    let mut s = Dopri5::new(1e-8, [1e-10]);
    s.restart(0.0, [0.0], &mut wall).unwrap();
    let mut steps = 0;
    let error = loop {
        match s.step(&mut wall) {
            Ok(()) => steps += 1,
            Err(e) => break e,
        }
        assert!(s.state()[0] < 2.0 && s.state()[0].is_finite());
        assert!(steps < 100_000, "no error before 100000 steps");
    };
    println!(
        "NaN wall: {error} after {steps} steps at y = {}",
        s.state()[0]
    );
    assert!(matches!(error, StepError::StepSizeTooSmall { .. }));
    // y' = 1 is integrated exactly, so y = t (to rounding, 1e-12), and the wall is
    // approached until the step underflows (measured: 2 - 1.6e-14; asserted 2 - 1e-9).
    assert!((s.state()[0] - s.time()).abs() < 1e-12);
    assert!(s.state()[0] > 2.0 - 1e-9);
}

#[test]
fn event_root_on_dense_output_is_located_to_the_tolerance() {
    // y' = -y from 1 with one step of 0.4; locate y = exp(-0.3) (analytic: t = 0.3,
    // theta = 0.75) on the dense output with Brent's method, as the simulation locates
    // its events, from an exact zero-side stand-in at theta = 0 as after an event.
    let mut rhs = |_: f64, y: &[f64; 1]| [-y[0]];
    let mut s = fixed_step(0.4, 0.0, [1.0], &mut rhs);
    s.step(&mut rhs).unwrap();
    let level = (-0.3f64).exp();
    let g = |theta: f64| s.dense_theta(theta)[0] - level;
    let theta = first_crossing(g, 0.0, g(0.0), 1.0, g(1.0), 1e-15);
    assert!(g(theta) <= 0.0, "the returned point is past the crossing");
    // Against the interpolant's root found by plain bisection: 1e-14 in theta (the
    // requested 1e-15 plus rounding of the polynomial near its root).
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    assert!(
        (theta - hi).abs() < 1e-14,
        "Brent {theta} vs bisection {hi}"
    );
    // Against the analytic time: the dense output's error at h = 0.4 (~3e-6, see the
    // order test) over |y'| = 0.74 is ~4e-6 s, so the tolerance is 1e-5 s.
    assert!((s.time_at(theta) - 0.3).abs() < 1e-5);
}
