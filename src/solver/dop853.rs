//! Dormand-Prince 8(5,3) (Hairer's DOP853) with its 7th-order dense output: the
//! stepper for tight tolerances, where its order beats DOPRI5's 5 (HNW I, II.10).
//!
//! Same interface and the same plain-`Copy` state as [`super::Dopri5`]. The dense output
//! needs 3 more stages per step; they are computed for every accepted step, since
//! a co-simulation reads the state inside nearly every step.

use super::StepError;
use super::control::weighted_rms;
use super::dop853_coefficients::{A, C, D, E3, E5, STAGES, STAGES_EXTENDED};
use super::stepper::StepperBase;

// Step-size control as in Hairer's dop853.f (HNW I, II.4 and II.10): a PI
// (Gustafsson) controller, `h_new = h * SAFETY * err^-EXPONENT * err_old^BETA`, with the
// step-size change limited to [MIN_FACTOR, MAX_FACTOR] (dop853.f's fac1, fac2), and
// never larger than what Gustafsson's predictive controller gives (see `step_until`).
// dop853.f takes `beta` as a parameter (default 0, the plain I controller; HNW
// recommend 0.04..0.08 for DOPRI5). 0.03 here: measured on the isolator (2 spring
// models x 5 energies x tolerances 1e-8, 1e-10), 0.02, 0.03 and 0.04 all keep
// rejections at 5-7 % of the accepted steps (the I controller: 19 %); 0.04 let the
// energy drift of the linear oscillator at tolerance 1e-12 double (tests/physics.rs).
const SAFETY: f64 = 0.9;
const MIN_FACTOR: f64 = 0.333;
const MAX_FACTOR: f64 = 6.0;
const BETA: f64 = 0.03;
/// `1/8 - 0.2 * BETA` (dop853.f's `expo1`): the error estimate is of order 7
/// (`err ~ h^8`).
const EXPONENT: f64 = 1.0 / 8.0 - 0.2 * BETA;
/// The controller's memory after a (re)start: dop853.f's initial `facold`.
const ERR_OLD_START: f64 = 1e-4;
/// Largest growth of the very first step, whose size comes from the crude
/// first-step heuristic rather than from a measured error: SUNDIALS CVODE's `ETAMX1`.
/// The heuristic often undershoots by orders of magnitude (err ~ 1e-11), and
/// MAX_FACTOR alone would need several steps to recover.
const MAX_FACTOR_FIRST_STEP: f64 = 1e4;
const MAX_ATTEMPTS: u32 = 100;

/// Adaptive DOP853 stepper for `N` components, with dense output over its last step.
#[derive(Debug, Clone, Copy)]
pub struct Dop853<const N: usize> {
    /// Tolerances, current point, last step, counters (shared with DOPRI5).
    pub base: StepperBase<N>,
    /// Error norm of the last accepted step (at least 1e-4), for the PI controller.
    err_old: f64,
    /// Size and error norm (at least 1e-2) of the last accepted step since the
    /// restart, for the predictive controller; `h_acc = 0` before the first.
    h_acc: f64,
    err_acc: f64,
    /// The 7 coefficients of the interpolant over the last step.
    coefficients: [[f64; N]; 7],
    /// The stages of the last accepted step, kept while its 7th-order dense output is
    /// still to be completed (`dense_pending`): the 3 extra stages it needs cost 3
    /// right-hand-side evaluations, spent only for a step whose dense output is read.
    stages: [[f64; N]; STAGES + 1],
    dense_pending: bool,
}

/// `sum_j w[j] k[j]` over the stages `j < len`, each term written out for the 16
/// stage indices, so that the test `w[j] != 0.0` on a constant weight folds at
/// compile time and the zeros of the tableau cost nothing. Left as a loop, the
/// optimizer kept some of these sums rolled inside the large inlined step, with a
/// runtime test per stage. The terms are added in the order of `j`, as a loop would.
/// Equal when they step and interpolate alike: the kept stages count only while the
/// dense output is pending (a decoded stepper, whose dense output is complete, has
/// none).
impl<const N: usize> PartialEq for Dop853<N> {
    fn eq(&self, other: &Self) -> bool {
        self.base == other.base
            && self.err_old == other.err_old
            && self.h_acc == other.h_acc
            && self.err_acc == other.err_acc
            && self.coefficients == other.coefficients
            && self.dense_pending == other.dense_pending
            && (!self.dense_pending || self.stages == other.stages)
    }
}

macro_rules! stage_sum {
    ($w:expr, $k:expr, $len:expr; $($j:literal)*) => {{
        let (w, k) = ($w, $k);
        let mut sum = [0.0; N];
        $(
            if $j < $len && w[$j] != 0.0 {
                for i in 0..N {
                    sum[i] += w[$j] * k[$j][i];
                }
            }
        )*
        sum
    }};
}

/// `h * sum_j A[S][j] k[j]` over the stages before stage `S`, with the tableau's
/// zeros left out at compile time (`S` and `A` are constants).
#[inline(always)]
fn stage_increment<const S: usize, const N: usize>(
    h: f64,
    k: &[[f64; N]; STAGES_EXTENDED],
) -> [f64; N] {
    let mut sum = stage_sum!(&A[S], k, S; 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15);
    for s in &mut sum {
        *s *= h;
    }
    sum
}

/// `y + h * sum_j A[S][j] k[j]`: the point of stage `S`.
#[inline(always)]
fn stage_point<const S: usize, const N: usize>(
    y: &[f64; N],
    h: f64,
    k: &[[f64; N]; STAGES_EXTENDED],
) -> [f64; N] {
    let d = stage_increment::<S, N>(h, k);
    let mut p = *y;
    for i in 0..N {
        p[i] += d[i];
    }
    p
}

/// Evaluates stage `S` into `k[S]`.
#[inline(always)]
fn stage<const S: usize, const N: usize>(
    t: f64,
    y: &[f64; N],
    h: f64,
    k: &mut [[f64; N]; STAGES_EXTENDED],
    rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
) {
    let p = stage_point::<S, N>(y, h, k);
    k[S] = rhs(t + C[S] * h, &p);
}

/// `sum_j w[j] k[j]` over the first `J` stages, the zeros of the constant weights
/// `w` left out at compile time.
#[inline(always)]
fn weighted_sum<const J: usize, const N: usize>(
    w: &[f64; J],
    k: &[[f64; N]; STAGES_EXTENDED],
) -> [f64; N] {
    stage_sum!(w, k, J; 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15)
}

impl<const N: usize> Dop853<N> {
    pub fn new(rtol: f64, atol: [f64; N]) -> Self {
        Self {
            base: StepperBase::new(rtol, atol),
            err_old: ERR_OLD_START,
            h_acc: 0.0,
            err_acc: 1e-2,
            coefficients: [[0.0; N]; 7],
            stages: [[0.0; N]; STAGES + 1],
            dense_pending: false,
        }
    }

    pub fn time(&self) -> f64 {
        self.base.t
    }

    pub fn state(&self) -> &[f64; N] {
        &self.base.y
    }

    /// Starts afresh from `(t, y)`; keeps the proposed step size as a first guess, at
    /// most the last accepted step (see [`StepperBase::restart`]), and clears the
    /// controller's memory.
    pub fn restart(
        &mut self,
        t: f64,
        y: [f64; N],
        rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
    ) -> Result<(), StepError> {
        self.coefficients = [[0.0; N]; 7];
        self.dense_pending = false;
        self.err_old = ERR_OLD_START;
        self.h_acc = 0.0;
        self.base.restart(t, y, rhs)
    }

    /// Moves the current point back to `t` inside the last step (see `Dopri5::truncate`).
    pub fn truncate(&mut self, t: f64) {
        debug_assert!(t >= self.base.t_old && t <= self.base.t);
        debug_assert!(!self.dense_pending, "truncate reads the dense output");
        self.base.y = self.dense(t);
        self.base.t = t;
        self.base.cap_step_after_cut();
    }

    /// The 12 stages of a step of size `h` from the current point (the first is the
    /// derivative there) and the 8th-order solution, with `k[12]` its derivative.
    #[inline(always)]
    fn stages(
        &self,
        h: f64,
        k: &mut [[f64; N]; STAGES_EXTENDED],
        rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
    ) -> [f64; N] {
        let (t, y) = (self.base.t, &self.base.y);
        k[0] = self.base.f;
        stage::<1, N>(t, y, h, k, rhs);
        stage::<2, N>(t, y, h, k, rhs);
        stage::<3, N>(t, y, h, k, rhs);
        stage::<4, N>(t, y, h, k, rhs);
        stage::<5, N>(t, y, h, k, rhs);
        stage::<6, N>(t, y, h, k, rhs);
        stage::<7, N>(t, y, h, k, rhs);
        stage::<8, N>(t, y, h, k, rhs);
        stage::<9, N>(t, y, h, k, rhs);
        stage::<10, N>(t, y, h, k, rhs);
        stage::<11, N>(t, y, h, k, rhs);
        // Row STAGES of A holds the 8th-order weights; the derivative at the new
        // point is the next step's first stage (FSAL).
        let y_new = stage_point::<STAGES, N>(y, h, k);
        k[STAGES] = rhs(t + h, &y_new);
        y_new
    }

    /// One accepted step, ending at `t_limit` at the latest.
    pub fn step_until(
        &mut self,
        rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
        t_limit: f64,
    ) -> Result<(), StepError> {
        // A step size from the first-step heuristic (7th-order error estimate), not
        // from a measured error, may grow by more than MAX_FACTOR.
        let first_step = self.base.h <= 0.0 || !self.base.h.is_finite();
        let (mut h, mut clamped) = self.base.trial_step(7, rhs, t_limit);
        let mut rejected = false;
        for _ in 0..MAX_ATTEMPTS {
            self.base.check_step_size(h)?;
            let mut k = [[0.0; N]; STAGES_EXTENDED];
            let y_new = self.stages(h, &mut k, rhs);
            self.base.stats.rhs_evaluations = self.base.stats.rhs_evaluations.saturating_add(12);
            let err = if y_new.iter().all(|v| v.is_finite()) {
                self.error_norm(&k, h, &y_new)
            } else {
                // A step that leaves the finite range is rejected like one that
                // misses the tolerance (the norm alone would scale it to 0).
                f64::NAN
            };
            if err.is_finite() && err <= 1.0 {
                self.start_dense_output(&k, h, &y_new);
                let mut factor = if first_step && !rejected {
                    // No error history yet: plain I control on the measured error.
                    (SAFETY * err.max(1e-300).powf(-1.0 / 8.0))
                        .clamp(MIN_FACTOR, MAX_FACTOR_FIRST_STEP)
                } else {
                    (SAFETY * err.max(1e-10).powf(-EXPONENT) * self.err_old.powf(BETA))
                        .clamp(MIN_FACTOR, MAX_FACTOR)
                };
                if self.h_acc > 0.0 {
                    // Gustafsson's predictive controller (as in Hairer's RADAU5): the
                    // trend of the last two errors, so that a growing error shrinks
                    // the step before it is rejected. Never larger than the PI step.
                    let predicted = SAFETY
                        * (h / self.h_acc)
                        * (self.err_acc / (err * err).max(f64::MIN_POSITIVE)).powf(1.0 / 8.0);
                    factor = factor.min(predicted.clamp(MIN_FACTOR, MAX_FACTOR));
                }
                if rejected {
                    factor = factor.min(1.0);
                }
                self.h_acc = h;
                self.err_acc = err.max(1e-2);
                self.err_old = err.max(ERR_OLD_START);
                self.base
                    .accept(h, clamped.then_some(t_limit), y_new, k[STAGES], factor);
                return Ok(());
            }
            self.base.reject();
            rejected = true;
            let factor = if err.is_finite() {
                (SAFETY * err.powf(-EXPONENT)).max(MIN_FACTOR)
            } else {
                MIN_FACTOR
            };
            h *= factor;
            clamped = false;
        }
        Err(StepError::StepSizeTooSmall { t: self.base.t, h })
    }

    /// Hairer's DOP853 error norm: the 5th-order estimate, damped by the 3rd-order one
    /// where that is much larger (HNW I, II.10).
    fn error_norm(&self, k: &[[f64; N]; STAGES_EXTENDED], h: f64, y_new: &[f64; N]) -> f64 {
        let e5 = weighted_sum(&E5, k);
        let e3 = weighted_sum(&E3, k);
        // weighted_rms^2 * N is the plain sum of squares of the scaled estimates.
        let (b, n) = (&self.base, N as f64);
        let e5_2 = weighted_rms(&e5, &b.y, y_new, b.rtol, &b.atol).powi(2) * n;
        let e3_2 = weighted_rms(&e3, &b.y, y_new, b.rtol, &b.atol).powi(2) * n;
        if e5_2 == 0.0 && e3_2 == 0.0 {
            return 0.0;
        }
        h.abs() * e5_2 / (n * (e5_2 + 0.01 * e3_2)).sqrt()
    }

    /// The 3 extra stages and the 7 coefficients of the interpolant over the step
    /// from the current point to `y_new`.
    /// The part of the dense output that needs no more evaluations: the cubic Hermite
    /// interpolant of the step's ends (the first 3 coefficients of the nested form).
    /// The 7th-order terms follow in [`Dop853::complete_dense_output`].
    fn start_dense_output(&mut self, k: &[[f64; N]; STAGES_EXTENDED], h: f64, y_new: &[f64; N]) {
        let y = &self.base.y;
        let (f_old, f_new) = (k[0], k[STAGES]);
        let mut c = [[0.0; N]; 7];
        for i in 0..N {
            let delta = y_new[i] - y[i];
            c[0][i] = delta;
            c[1][i] = h * f_old[i] - delta;
            c[2][i] = 2.0 * delta - h * (f_new[i] + f_old[i]);
        }
        self.coefficients = c;
        self.stages.copy_from_slice(&k[..=STAGES]);
        self.dense_pending = true;
    }

    /// Whether the last step's dense output still lacks its 7th-order terms.
    pub fn dense_pending(&self) -> bool {
        self.dense_pending
    }

    /// Completes the dense output of the last step (3 extra stages and the remaining
    /// 4 coefficients), if it is pending. `rhs` must be the right-hand side the step
    /// was taken with. The step's start, length and stages are those of the step
    /// itself, so a truncation or restart in between changes nothing.
    pub fn complete_dense_output(&mut self, rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N]) {
        if !self.dense_pending {
            return;
        }
        let (t, y, h) = (self.base.t_old, self.base.y_old, self.base.h_dense);
        let mut k = [[0.0; N]; STAGES_EXTENDED];
        k[..=STAGES].copy_from_slice(&self.stages);
        stage::<13, N>(t, &y, h, &mut k, rhs);
        stage::<14, N>(t, &y, h, &mut k, rhs);
        stage::<15, N>(t, &y, h, &mut k, rhs);
        self.base.stats.rhs_evaluations = self.base.stats.rhs_evaluations.saturating_add(3);
        let rows = [
            weighted_sum(&D[0], &k),
            weighted_sum(&D[1], &k),
            weighted_sum(&D[2], &k),
            weighted_sum(&D[3], &k),
        ];
        for (c, row) in self.coefficients[3..].iter_mut().zip(&rows) {
            for (ci, ri) in c.iter_mut().zip(row) {
                *ci = h * ri;
            }
        }
        self.dense_pending = false;
    }

    pub fn dense(&self, t: f64) -> [f64; N] {
        self.base
            .theta_of(t)
            .map_or(self.base.y, |theta| self.dense_theta(theta))
    }

    /// Dense output at the fraction `theta` of the last step: the nested form
    /// `c0 + (1-x)(c1 + x(c2 + (1-x)(c3 + ...)))` times `x`, plus the start point.
    pub fn dense_theta(&self, theta: f64) -> [f64; N] {
        debug_assert!(
            !self.dense_pending,
            "the dense output is read before complete_dense_output"
        );
        self.interpolant(theta)
    }

    /// The interpolant as it stands: the 7th-order dense output once complete, the
    /// cubic Hermite interpolant of the step's ends while it is pending (then the
    /// higher coefficients are 0). For screening a step, not for its results.
    pub fn interpolant(&self, theta: f64) -> [f64; N] {
        let mut y = [0.0; N];
        for (index, c) in self.coefficients.iter().rev().enumerate() {
            let weight = if index % 2 == 0 { theta } else { 1.0 - theta };
            for i in 0..N {
                y[i] = (y[i] + c[i]) * weight;
            }
        }
        for (yi, start) in y.iter_mut().zip(&self.base.y_old) {
            *yi += start;
        }
        y
    }

    pub fn time_at(&self, theta: f64) -> f64 {
        self.base.time_at(theta)
    }

    /// Writes the stepper with its dense output, which must be complete (a state
    /// is saved with the dense output it is read from; the stages are not saved).
    pub fn encode(&self, w: &mut crate::persist::WordWriter) {
        debug_assert!(
            !self.dense_pending,
            "encode needs the complete dense output"
        );
        self.base.encode(w);
        w.f64(self.err_old);
        w.f64(self.h_acc);
        w.f64(self.err_acc);
        for c in &self.coefficients {
            w.f64s(c);
        }
    }

    pub fn decode(r: &mut crate::persist::WordReader) -> Result<Self, crate::persist::DecodeError> {
        let base = StepperBase::decode(r)?;
        let err_old = r.finite("solver error memory")?;
        let h_acc = r.finite("solver last accepted step")?;
        let err_acc = r.finite("solver last accepted error")?;
        if !(err_old > 0.0 && err_acc > 0.0 && h_acc >= 0.0) {
            return Err(crate::persist::DecodeError(
                "solver controller memory is out of range".into(),
            ));
        }
        let mut coefficients = [[0.0; N]; 7];
        for c in &mut coefficients {
            *c = r.finite_array("dense output")?;
        }
        Ok(Self {
            base,
            err_old,
            h_acc,
            err_acc,
            coefficients,
            stages: [[0.0; N]; STAGES + 1],
            dense_pending: false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y' = cos(t) y, y(0) = 1: y = exp(sin t).
    fn rhs(t: f64, y: &[f64; 1]) -> [f64; 1] {
        [t.cos() * y[0]]
    }

    #[test]
    fn an_adaptive_run_meets_a_tight_tolerance_at_steps_and_in_between() {
        let mut s = Dop853::new(1e-10, [1e-12]);
        s.restart(0.0, [1.0], &mut rhs).unwrap();
        let mut worst: f64 = 0.0;
        while s.time() < 10.0 {
            s.step_until(&mut rhs, 10.0).unwrap();
            s.complete_dense_output(&mut rhs);
            for q in 0..=8 {
                let theta = f64::from(q) / 8.0;
                let t = s.time_at(theta);
                let exact = t.sin().exp();
                worst = worst.max((s.dense_theta(theta)[0] - exact).abs());
            }
        }
        assert_eq!(s.time(), 10.0);
        // Tolerance 1e-10 on a solution of size up to e = 2.7, over 10 time units (about
        // 1.6 periods of sin): the global error is a few times rtol*|y|. Measured
        // 1.3e-9; bound 5e-9.
        assert!(worst < 5e-9, "worst error {worst}");
        // An 8th-order method needs few steps for this.
        assert!(s.base.stats.accepted_steps < 80, "{:?}", s.base.stats);
    }

    #[test]
    fn dense_output_is_continuous_at_both_ends_of_a_step() {
        let mut s = Dop853::new(1e-8, [1e-10]);
        s.restart(0.0, [1.0], &mut rhs).unwrap();
        s.step_until(&mut rhs, f64::INFINITY).unwrap();
        s.complete_dense_output(&mut rhs);
        let start = s.dense_theta(0.0)[0];
        assert!((start - 1.0).abs() < 1e-15);
        let end = s.dense_theta(1.0)[0];
        assert!((end - s.state()[0]).abs() < 1e-14);
    }

    #[test]
    fn global_error_is_eighth_order() {
        // Fixed steps (no error control): halving h divides the error by ~2^8.
        let run = |n: u32| {
            let mut s = Dop853::new(0.5, [1e10]); // tolerance so loose every step is accepted
            s.restart(0.0, [1.0], &mut rhs).unwrap();
            let h = 2.0 / f64::from(n);
            for i in 1..=n {
                s.base.h = h;
                s.step_until(&mut rhs, f64::from(i) * h).unwrap();
            }
            (s.state()[0] - 2f64.sin().exp()).abs()
        };
        let (e1, e2) = (run(4), run(8));
        let order = (e1 / e2).log2();
        assert!(order > 7.0 && order < 9.5, "order {order} ({e1:e}, {e2:e})");
    }

    #[test]
    fn encode_decode_round_trips() {
        let mut s = Dop853::new(1e-9, [1e-12]);
        s.restart(0.0, [1.0], &mut rhs).unwrap();
        s.step_until(&mut rhs, 5.0).unwrap();
        s.complete_dense_output(&mut rhs);
        let mut w = crate::persist::WordWriter::default();
        s.encode(&mut w);
        let back = Dop853::<1>::decode(&mut crate::persist::WordReader::new(&w.words)).unwrap();
        assert_eq!(back, s);
    }
}
