//! Scalar root finding for event location (Brent's method).

/// Finds the zero crossing of `g` in `[a, b]`, where `g(a)` is taken to be `> 0`
/// (passed as `ga`, which may be a stand-in for an exact zero at `a`) and `g(b) <= 0`.
///
/// Returns a point `t` with `g(t) <= 0` within `tolerance` of the crossing, so the
/// event has really happened at the returned point. This is Brent's zeroin (inverse
/// quadratic interpolation, secant and bisection, after R. P. Brent, "Algorithms for
/// Minimization without Derivatives", 1973, ch. 4), which never leaves the bracket and
/// converges superlinearly on smooth functions such as a dense-output polynomial.
pub fn first_crossing(
    mut g: impl FnMut(f64) -> f64,
    a: f64,
    ga: f64,
    b: f64,
    gb: f64,
    tolerance: f64,
) -> f64 {
    debug_assert!(ga > 0.0 && gb <= 0.0);
    if gb == 0.0 {
        return b;
    }
    let (mut a, mut fa, mut b, mut fb) = (a, ga, b, gb);
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5 * tolerance;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            break;
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            // Interpolate: secant when two points, inverse quadratic with three.
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = g(b);
    }
    // b and c bracket the crossing; return the one past it.
    if fb <= 0.0 { b } else { c }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_polynomial_root_to_the_tolerance_from_the_far_side() {
        // 1 - 3t has its root at t = 1/3.
        let g = |t: f64| 1.0 - 3.0 * t;
        let t = first_crossing(g, 0.0, 1.0, 1.0, -2.0, 1e-15);
        assert!((t - 1.0 / 3.0).abs() < 1e-15);
        assert!(g(t) <= 0.0);
    }

    #[test]
    fn leaves_an_exact_zero_at_the_left_end_behind() {
        // g(0) = 0 exactly (a restart right after the same event); the crossing sought is t = 0.7.
        let g = |t: f64| t * (0.7 - t);
        let t = first_crossing(g, 0.0, f64::MIN_POSITIVE, 1.0, g(1.0), 1e-15);
        assert!((t - 0.7).abs() < 1e-14, "t = {t}");
    }
}
