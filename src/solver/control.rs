//! Error norm and first step size, shared by the Runge-Kutta steppers.

/// Weighted RMS norm of `e` with scale `atol + rtol*max(|a|, |b|)` (Hairer's norm).
pub fn weighted_rms<const N: usize>(
    e: &[f64; N],
    a: &[f64; N],
    b: &[f64; N],
    rtol: f64,
    atol: &[f64; N],
) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        let scale = atol[i] + rtol * a[i].abs().max(b[i].abs());
        let r = e[i] / scale;
        sum += r * r;
    }
    (sum / N as f64).sqrt()
}

/// First step size by Hairer's algorithm (HNW I, section II.4) for a method of the
/// given `order`: makes the local error of the first step about the tolerance. Costs
/// one right-hand-side evaluation.
#[allow(clippy::too_many_arguments)] // the stepper's fields, passed apart to share the code
pub fn initial_step<const N: usize>(
    order: i32,
    t: f64,
    y: &[f64; N],
    f: &[f64; N],
    rtol: f64,
    atol: &[f64; N],
    max_step: f64,
    rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
) -> f64 {
    let zero = [0.0; N];
    let d0 = weighted_rms(y, y, &zero, rtol, atol);
    let d1 = weighted_rms(f, y, &zero, rtol, atol);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    }
    .min(max_step);
    let mut y1 = *y;
    for (y, f) in y1.iter_mut().zip(f) {
        *y += h0 * f;
    }
    let f1 = rhs(t + h0, &y1);
    let mut df = [0.0; N];
    for i in 0..N {
        df[i] = f1[i] - f[i];
    }
    let d2 = weighted_rms(&df, y, &zero, rtol, atol) / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / f64::from(order + 1))
    };
    (100.0 * h0).min(h1).min(max_step)
}
