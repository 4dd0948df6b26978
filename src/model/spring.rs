//! Restoring force `R(x)` of the elastic system, its stiffness `dR/dx` and its
//! potential energy, for the three spring models of SPEC section 1.
//!
//! `R` is positive when it pushes the body up (against `+x`). Every model is evaluated
//! at the shifted coordinate `s = x + x0`, so that `x0` can put the static equilibrium
//! at the neutral position.
//!
//! # The geometric model (paper eq. 1, picture 2), derived
//!
//! The transcribed eq. 1 is dimensionally wrong (`2*l1*x*cos(alpha1)`, in m^2, stands
//! outside the square root), so the force is derived here from the geometry.
//!
//! Pair `i` is two springs, mirror images of each other about the axis of motion, each
//! with rate `c_i`, unstrained length `l_i` and, at `s = 0`, unstrained inclination
//! `alpha_i` measured from the axis of motion. One end of each spring is on the body,
//! the other on the frame, *below* the body's end (in `+x`) by `l_i*cos(alpha_i)` and to
//! the side by `l_i*sin(alpha_i)`. When the body moves down by `s`, the vector from
//! the body's end to the frame's end is `(l_i*sin(alpha_i), l_i*cos(alpha_i) - s)`, so
//! the spring's current length is
//!
//! ```text
//!     L_i(s) = sqrt(l_i^2 - 2*l_i*s*cos(alpha_i) + s^2)      (>= l_i*sin(alpha_i) > 0)
//! ```
//!
//! (this is where the paper's `2*l1*x*cos(alpha1)` belongs). Its elastic energy is
//! `c_i*(L_i - l_i)^2 / 2`, the pair's is twice that:
//!
//! ```text
//!     U_i(s) = c_i*(L_i(s) - l_i)^2,     U_i(0) = 0.
//! ```
//!
//! The force on the body along `-x` is `dU_i/ds`; with `dL_i/ds = (s - l_i*cos(alpha_i))/L_i`:
//!
//! ```text
//!     F_i(s) = 2*c_i*(l_i*cos(alpha_i) - s)*(l_i/L_i(s) - 1)
//!            = 2*c_i*l_i^2*cos(alpha_i)/L_i - 2*c_i*l_i*s/L_i - 2*c_i*l_i*cos(alpha_i) + 2*c_i*s,
//! ```
//!
//! which has every term of the transcribed eq. 1 (with its overall sign flipped: eq. 1
//! gives the force along `+x`). `F_sigma = F_1 + F_2`, `F_sigma(0) = 0`, and
//!
//! ```text
//!     dF_i/ds = 2*c_i*(1 - l_i/L_i + l_i*(l_i*cos(alpha_i) - s)^2 / L_i^3).
//! ```
//!
//! Each pair is a von Mises truss: it pushes up while compressed and above its
//! horizontal position `s = l_i*cos(alpha_i)`, and snaps through beyond it. With the
//! paper's parameters the steep, snapping pair 1 (65 deg) cancels the growth of the
//! soft, nearly axial pair 2 (12 deg): `F_sigma` stays near 3180 N over
//! `0.2 < s < 0.5 m` (the quasi-zero-stiffness plateau, close to the tanh fit's
//! `h - a = 3197.88 N`) and then drops into the "depression" of picture 3 once pair 2
//! passes its own horizontal position near `s = 0.577 m`.

use super::parameters::{Parameters, SpringModel};

/// Restoring force `R(x)`, N, positive upward.
pub fn restoring_force(p: &Parameters, x: f64) -> f64 {
    let s = x + p.x0;
    match p.spring_model {
        SpringModel::Tanh => p.h * tanh(p.k * s + p.d) - p.a,
        SpringModel::Geometric => geometric_force(p, s),
        SpringModel::Linear => p.c_lin * s,
    }
}

/// Stiffness `dR/dx`, N/m.
pub fn restoring_stiffness(p: &Parameters, x: f64) -> f64 {
    let s = x + p.x0;
    match p.spring_model {
        SpringModel::Tanh => {
            // sech^2 z = 1 - tanh^2 z = 4 e / (1 + e)^2 with e = exp(-2|z|): one exp, as
            // in `tanh`, and no cancellation where tanh z is close to 1.
            let e = (-2.0 * (p.k * s + p.d).abs()).exp();
            p.h * p.k * 4.0 * e / ((1.0 + e) * (1.0 + e))
        }
        SpringModel::Geometric => geometric_stiffness(p, s),
        SpringModel::Linear => p.c_lin,
    }
}

/// A sign `s` (`+1` or `-1`) with `s * dR/dx >= 0` at every `x`, when the model has
/// one (tanh: `h*k*sech^2`, linear: `c_lin`); `None` for the geometric springs, whose
/// stiffness changes sign (snap-through).
pub fn stiffness_sign(p: &Parameters) -> Option<f64> {
    let scale = match p.spring_model {
        SpringModel::Tanh => p.h * p.k,
        SpringModel::Linear => p.c_lin,
        SpringModel::Geometric => return None,
    };
    Some(if scale >= 0.0 { 1.0 } else { -1.0 })
}

/// How far from the neutral position [`static_equilibrium`] searches, m.
pub const EQUILIBRIUM_SEARCH: f64 = 4.0;

/// The displacement nearest to 0 where the spring carries `load` (N, + down):
/// `R(x) = load`. The characteristics need not be monotone (the geometric one has a
/// depression), so the search walks outward from 0 in both directions in 1 mm
/// brackets up to [`EQUILIBRIUM_SEARCH`] and bisects the first sign change to full
/// precision.
pub fn static_equilibrium(p: &Parameters, load: f64) -> Option<f64> {
    let g = |x: f64| restoring_force(p, x) - load;
    let g0 = g(0.0);
    if g0 == 0.0 {
        return Some(0.0);
    }
    let h = 1e-3;
    let steps = (EQUILIBRIUM_SEARCH / h) as u32;
    let (mut below, mut above) = (g0, g0);
    for i in 1..=steps {
        for (side, last) in [(1.0, &mut below), (-1.0, &mut above)] {
            let x = side * f64::from(i) * h;
            let gx = g(x);
            if !gx.is_finite() {
                continue;
            }
            if gx == 0.0 {
                return Some(x);
            }
            if (gx > 0.0) != (*last > 0.0) {
                let (mut lo, mut hi) = (x - side * h, x);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if mid == lo || mid == hi {
                        break;
                    }
                    if (g(mid) > 0.0) == (g(lo) > 0.0) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                return Some(if g(lo).abs() <= g(hi).abs() { lo } else { hi });
            }
            *last = gx;
        }
    }
    None
}

/// The displacements where the restoring-force characteristic is valid.
///
/// - The lower end of the tanh fit (paper eq. 10): it describes the springs from
///   their unstrained point on (`x + x0 >= 0`); below it the fit heads toward
///   `-(h + a)` and pulls much harder than the springs' geometry does (1.2x the
///   geometric model's force at x = -0.05 m, 1.5x at -0.11 m, 2.2x at -0.2 m, with
///   the defaults).
/// - The stroke, for every characteristic: the device has no travel past
///   `x_stroke_min` and `x_stroke_max`. With end stops a contact force takes over
///   there; without them (`end_stops = false`) the model goes on with the
///   characteristic, which no longer describes the device: the characteristic is
///   valid only inside the stroke.
///
/// The geometric model is the springs themselves and the linear reference is linear
/// everywhere, so with end stops both are valid at every `x`.
pub fn valid_displacements(p: &Parameters) -> (f64, f64) {
    let (mut lo, mut hi) = match p.spring_model {
        SpringModel::Tanh => (-p.x0, f64::INFINITY),
        SpringModel::Geometric | SpringModel::Linear => (f64::NEG_INFINITY, f64::INFINITY),
    };
    if !p.end_stops {
        lo = lo.max(p.x_stroke_min);
        hi = hi.min(p.x_stroke_max);
    }
    (lo, hi)
}

/// The bound of [`valid_displacements`] on one side (`below`: the lower one), and
/// what ends the validity there, in words for a warning.
pub fn validity_limit(p: &Parameters, below: bool) -> (f64, &'static str) {
    let (lo, hi) = valid_displacements(p);
    let bound = if below { lo } else { hi };
    let stroke = if below {
        p.x_stroke_min
    } else {
        p.x_stroke_max
    };
    let why = if !p.end_stops && bound == stroke {
        if below {
            "the rebound limit x_stroke_min: the device has no stroke past it, and \
             without end stops (end_stops = false) the model goes on with the \
             restoring-force characteristic beyond the device's travel"
        } else {
            "the compression limit x_stroke_max: the device has no stroke past it, and \
             without end stops (end_stops = false) the model goes on with the \
             restoring-force characteristic beyond the device's travel"
        }
    } else {
        "the tanh fit's lower end x + x0 = 0: the fit holds for x + x0 >= 0 and heads \
         toward -(h + a) below it, much stiffer than the springs' geometry; the results go \
         on with the fit's extrapolation"
    };
    (bound, why)
}

/// Potential energy of the elastic system, J, with `dU/dx = R(x)` and `U = 0` where the
/// characteristic starts (`x = -x0`). Closed form for all three models.
pub fn spring_potential(p: &Parameters, x: f64) -> f64 {
    let s = x + p.x0;
    match p.spring_model {
        // Integral of h*tanh(k*s + d) - a: (h/k)*ln(cosh(k*s + d)/cosh(d)) - a*s (paper eq. 4).
        SpringModel::Tanh => p.h / p.k * (ln_cosh(p.k * s + p.d) - ln_cosh(p.d)) - p.a * s,
        SpringModel::Geometric => geometric_pairs(p).iter().map(|q| q.energy(s)).sum(),
        SpringModel::Linear => 0.5 * p.c_lin * s * s,
    }
}

/// `tanh(z)` from one `exp`: `(1 - e^-2|z|) / (1 + e^-2|z|)`, signed. libm's `tanh`
/// goes through `expm1` and costs about three times as much; this form loses
/// relative accuracy only for `|z| << 1` (absolute error stays ~1e-16), which is
/// harmless in `h*tanh(...) - a`, where absolute accuracy is what counts.
fn tanh(z: f64) -> f64 {
    let e = (-2.0 * z.abs()).exp();
    ((1.0 - e) / (1.0 + e)).copysign(z)
}

/// `ln(cosh(z))` without overflow for large `|z|`.
fn ln_cosh(z: f64) -> f64 {
    let a = z.abs();
    // cosh(z) = e^a (1 + e^-2a) / 2
    a + (-2.0 * a).exp().ln_1p() - std::f64::consts::LN_2
}

/// One symmetric pair of inclined linear springs (see the module documentation).
#[derive(Debug, Clone, Copy)]
struct SpringPair {
    /// Unstrained length, m.
    length: f64,
    /// Rate of one spring, N/m.
    rate: f64,
    /// Axial distance from the body's end to the frame's end, `l*cos(alpha)`, m.
    axial_offset: f64,
}

// The geometric model's functions are kept out of line: inlined, the optimizer
// hoists the pairs' `cos` calls out of the `match`, so that every evaluation of the
// tanh model paid for them too.
#[inline(never)]
fn geometric_force(p: &Parameters, s: f64) -> f64 {
    geometric_pairs(p).iter().map(|q| q.force(s)).sum()
}

#[inline(never)]
fn geometric_stiffness(p: &Parameters, s: f64) -> f64 {
    geometric_pairs(p).iter().map(|q| q.stiffness(s)).sum()
}

fn geometric_pairs(p: &Parameters) -> [SpringPair; 2] {
    [
        SpringPair::new(p.l1, p.c1, p.alpha1),
        SpringPair::new(p.l2, p.c2, p.alpha2),
    ]
}

impl SpringPair {
    fn new(length: f64, rate: f64, inclination: f64) -> Self {
        Self {
            length,
            rate,
            axial_offset: length * inclination.cos(),
        }
    }

    /// Current length `L(s)` of each spring of the pair.
    fn current_length(&self, s: f64) -> f64 {
        (self.length * self.length - 2.0 * self.axial_offset * s + s * s).sqrt()
    }

    /// Elongation `L(s) - l`, written as `(L^2 - l^2)/(L + l)` so it keeps its relative
    /// accuracy for small `s`, where `L` and `l` nearly cancel.
    fn elongation(&self, s: f64) -> f64 {
        let current = self.current_length(s);
        s * (s - 2.0 * self.axial_offset) / (current + self.length)
    }

    fn force(&self, s: f64) -> f64 {
        let current = self.current_length(s);
        // (l/L - 1) = -(L - l)/L
        -2.0 * self.rate * (self.axial_offset - s) * self.elongation(s) / current
    }

    fn stiffness(&self, s: f64) -> f64 {
        let current = self.current_length(s);
        let arm = self.axial_offset - s;
        2.0 * self.rate * (self.elongation(s) / current + self.length * arm * arm / current.powi(3))
    }

    fn energy(&self, s: f64) -> f64 {
        let e = self.elongation(s);
        self.rate * e * e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_spring(model: SpringModel) -> Parameters {
        Parameters {
            spring_model: model,
            ..Parameters::default()
        }
    }

    /// Central difference, for checking stiffness and potential against the force.
    fn derivative(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let dx = 1e-6;
        (f(x + dx) - f(x - dx)) / (2.0 * dx)
    }

    #[test]
    fn stiffness_and_potential_agree_with_the_force_for_every_model() {
        for model in [
            SpringModel::Tanh,
            SpringModel::Geometric,
            SpringModel::Linear,
        ] {
            let p = with_spring(model);
            for i in 0..=40 {
                let x = -0.3 + 1.1 * f64::from(i) / 40.0;
                let r = restoring_force(&p, x);
                let k = restoring_stiffness(&p, x);
                let r_numeric = derivative(|y| spring_potential(&p, y), x);
                let k_numeric = derivative(|y| restoring_force(&p, y), x);
                // Central differences with dx = 1e-6 are good to ~1e-6 relative here.
                assert!(
                    (r - r_numeric).abs() < 1e-5 * (1.0 + r.abs()),
                    "{model:?} x={x}: R={r} dU/dx={r_numeric}"
                );
                assert!(
                    (k - k_numeric).abs() < 1e-4 * (1.0 + k.abs()),
                    "{model:?} x={x}: dR/dx={k} numeric={k_numeric}"
                );
            }
        }
    }

    #[test]
    fn tanh_fit_carries_the_static_load_at_the_neutral_position() {
        // Paper eq. 10: x0 = 0.045 m makes R(0) ~= m*g (1402.8 N); the fit gives
        // 1392.4 N, 0.7 % short (x0 is given to two digits).
        let p = Parameters::default();
        let r0 = restoring_force(&p, 0.0);
        assert!((r0 / (p.m * p.g) - 1.0).abs() < 0.01, "R(0) = {r0}");
        // The plateau of the fit is h - a = 3197.88 N (paper, after eq. 4).
        assert!((restoring_force(&p, 10.0) - 3197.88).abs() < 1e-6);
    }

    /// Independent evaluation of the geometric model from vectors: the spring force
    /// `c*(l - L)` along the unit vector from the frame's end to the body's end, summed
    /// over both springs of both pairs, axial component taken upward.
    fn geometric_force_from_vectors(p: &Parameters, s: f64) -> f64 {
        let mut up = 0.0;
        for (l, c, alpha) in [(p.l1, p.c1, p.alpha1), (p.l2, p.c2, p.alpha2)] {
            for side in [-1.0, 1.0] {
                // frame end relative to the body's end at s = 0: (lateral, axial)
                let frame = (side * l * alpha.sin(), l * alpha.cos());
                let body = (0.0, s);
                let (dx, dy) = (body.0 - frame.0, body.1 - frame.1);
                let length = dx.hypot(dy);
                let compression = l - length;
                // Force on the body along (dx, dy)/length; its +x component is dy/length.
                up -= c * compression * dy / length;
            }
        }
        up
    }

    #[test]
    fn geometric_model_matches_a_vector_evaluation_of_the_four_springs() {
        let p = Parameters {
            x0: 0.0,
            ..with_spring(SpringModel::Geometric)
        };
        for i in 0..=100 {
            let s = -0.5 + 1.7 * f64::from(i) / 100.0;
            let expected = geometric_force_from_vectors(&p, s);
            let got = restoring_force(&p, s);
            assert!(
                (got - expected).abs() < 1e-9 * (1.0 + expected.abs()),
                "s={s}: {got} vs {expected}"
            );
        }
    }

    #[test]
    fn geometric_model_has_the_papers_plateau_and_depression() {
        let p = Parameters {
            x0: 0.0,
            ..with_spring(SpringModel::Geometric)
        };
        assert_eq!(restoring_force(&p, 0.0), 0.0);
        // Plateau near h - a = 3197.88 N over 0.2 < s < 0.5 m (SPEC section 1): the
        // derived force stays between 3099 N (s = 0.35) and 3282 N (s = 0.45), that is
        // within 3.5 % of the tanh fit's plateau.
        for i in 0..=30 {
            let s = 0.2 + 0.3 * f64::from(i) / 30.0;
            let r = restoring_force(&p, s);
            assert!((r / 3197.88 - 1.0).abs() < 0.035, "s={s}: R={r}");
        }
        // Depression beyond the plateau (picture 3): the force falls to about half of
        // it near s = 0.6 m, with negative stiffness on the way down.
        let r_depression = restoring_force(&p, 0.6);
        assert!(r_depression < 0.55 * 3197.88, "R(0.6) = {r_depression}");
        assert!(restoring_stiffness(&p, 0.55) < 0.0);
    }

    #[test]
    fn one_exp_tanh_is_accurate() {
        for i in -400..=400 {
            let z = f64::from(i) * 0.05;
            assert!((tanh(z) - z.tanh()).abs() < 4e-16, "z = {z}");
        }
        assert_eq!(tanh(1e6), 1.0);
        assert_eq!(tanh(-1e6), -1.0);
    }

    #[test]
    fn ln_cosh_is_accurate_and_does_not_overflow() {
        for z in [-3.0, -0.1, 0.0, 0.5, 2.0, 10.0] {
            assert!((ln_cosh(z) - f64::cosh(z).ln()).abs() < 1e-14);
        }
        assert!((ln_cosh(1000.0) - (1000.0 - std::f64::consts::LN_2)).abs() < 1e-12);
    }
}
