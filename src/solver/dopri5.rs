//! Dormand-Prince 5(4) with PI step-size control and Shampine's 4th-order dense output.
//!
//! The stepper owns its whole state as plain `Copy` data (no heap, no trait objects),
//! so an FMU can copy and serialize it. The right-hand side is passed to every call,
//! which lets the caller switch the equations (a friction mode) between steps.

use super::stepper::StepperBase;

/// Nodes of the Dormand-Prince 5(4) pair: J. R. Dormand, P. J. Prince, "A family of
/// embedded Runge-Kutta formulae", J. Comp. Appl. Math. 6 (1980); the same tableau as
/// Hairer's DOPRI5 and scipy's `RK45`.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
/// Runge-Kutta matrix (lower triangular; row `i` has `i` entries).
const A: [[f64; 6]; 7] = [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    // Last row: the 5th-order weights b, so the 7th stage is evaluated at the new
    // solution and reused as the first stage of the next step (FSAL).
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Error weights: 5th- minus 4th-order solution.
const E: [f64; 7] = [
    -71.0 / 57600.0,
    0.0,
    71.0 / 16695.0,
    -71.0 / 1920.0,
    17253.0 / 339200.0,
    -22.0 / 525.0,
    1.0 / 40.0,
];
/// Dense output: `y(t0 + theta*h) = y0 + h * sum_k (sum_i K_i*P[i][k]) * theta^(k+1)`.
/// Shampine's continuous extension with the optimal `c6` (L. F. Shampine, "Some
/// Practical Runge-Kutta Formulas", Math. Comp. 46 (1986)), as in scipy's `RK45.P`.
const P: [[f64; 4]; 7] = [
    [
        1.0,
        -8048581381.0 / 2820520608.0,
        8663915743.0 / 2820520608.0,
        -12715105075.0 / 11282082432.0,
    ],
    [0.0, 0.0, 0.0, 0.0],
    [
        0.0,
        131558114200.0 / 32700410799.0,
        -68118460800.0 / 10900136933.0,
        87487479700.0 / 32700410799.0,
    ],
    [
        0.0,
        -1754552775.0 / 470086768.0,
        14199869525.0 / 1410260304.0,
        -10690763975.0 / 1880347072.0,
    ],
    [
        0.0,
        127303824393.0 / 49829197408.0,
        -318862633887.0 / 49829197408.0,
        701980252875.0 / 199316789632.0,
    ],
    [
        0.0,
        -282668133.0 / 205662961.0,
        2019193451.0 / 616988883.0,
        -1453857185.0 / 822651844.0,
    ],
    [
        0.0,
        40617522.0 / 29380423.0,
        -110615467.0 / 29380423.0,
        69997945.0 / 29380423.0,
    ],
];

/// Step-size controller constants (Hairer, Norsett, Wanner, "Solving Ordinary
/// Differential Equations I", section II.4, and the DOPRI5 code).
const SAFETY: f64 = 0.9;
/// Smallest and largest factor by which one step may change the step size.
const MIN_FACTOR: f64 = 0.2;
const MAX_FACTOR: f64 = 10.0;
/// PI control: `h_new = h * SAFETY * err^-ALPHA * err_old^BETA` (Gustafsson).
const BETA: f64 = 0.04;
const ALPHA: f64 = 0.2 - 0.75 * BETA;
/// Step attempts (accepted or rejected) one call of [`Dopri5::step`] may make.
const MAX_ATTEMPTS: u32 = 100;

/// Stage `S` of a step of size `h` from `(t, y)`: its point (returned) and `k[S]`,
/// the derivative there. One function per stage (`S` a constant), so that the
/// compiler unrolls the sum and drops the tableau's zeros; the arithmetic is the
/// sum `y + h a_S0 k_0 + h a_S1 k_1 + ...` in that order.
#[inline(always)]
fn stage<const S: usize, const N: usize>(
    t: f64,
    y: &[f64; N],
    h: f64,
    k: &mut [[f64; N]; 7],
    rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
) -> [f64; N] {
    let mut point = *y;
    for (j, kj) in k.iter().enumerate().take(S) {
        let a = A[S][j];
        if a != 0.0 {
            for i in 0..N {
                point[i] += h * a * kj[i];
            }
        }
    }
    k[S] = rhs(t + C[S] * h, &point);
    point
}

/// Counters of the work done, for benchmarks and reports. They saturate rather than
/// overflow: a stepper restored from a (possibly foreign) saved state may start
/// anywhere.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SolverStats {
    pub accepted_steps: u64,
    pub rejected_steps: u64,
    pub rhs_evaluations: u64,
}

/// Why a step could not be taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepError {
    /// The step size fell below the resolution of `t`: the tolerance cannot be met
    /// (a stiff or singular right-hand side, or absurd input).
    StepSizeTooSmall { t: f64, h: f64 },
    /// The right-hand side gave a non-finite value at the current point.
    NonFiniteDerivative { t: f64 },
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::StepSizeTooSmall { t, h } => write!(
                f,
                "the integrator cannot meet the tolerance at t = {t} s (step size fell to {h:e} s)"
            ),
            Self::NonFiniteDerivative { t } => {
                write!(f, "the right-hand side is not finite at t = {t} s")
            }
        }
    }
}

impl std::error::Error for StepError {}

/// Adaptive Dormand-Prince 5(4) stepper for `N` components, with dense output over
/// its last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dopri5<const N: usize> {
    /// Tolerances, current point, last step, counters (shared with DOP853).
    pub base: StepperBase<N>,
    /// Error norm of the last accepted step, for the PI controller.
    err_old: f64,
    /// Size and error norm (at least 1e-2) of the last accepted step since the
    /// restart, for the predictive controller; `h_acc = 0` before the first.
    h_acc: f64,
    err_acc: f64,
    /// Dense output coefficients of the last step.
    q: [[f64; N]; 4],
}

impl<const N: usize> Dopri5<N> {
    /// A stepper with relative tolerance `rtol` and absolute tolerances `atol`, not yet
    /// started: call [`Dopri5::restart`] first.
    pub fn new(rtol: f64, atol: [f64; N]) -> Self {
        Self {
            base: StepperBase::new(rtol, atol),
            err_old: 1e-4,
            h_acc: 0.0,
            err_acc: 1e-2,
            q: [[0.0; N]; 4],
        }
    }

    /// Current time (end of the last step).
    pub fn time(&self) -> f64 {
        self.base.t
    }

    /// Current state (at [`Dopri5::time`]).
    pub fn state(&self) -> &[f64; N] {
        &self.base.y
    }

    /// Derivative at the current point.
    pub fn derivative(&self) -> &[f64; N] {
        &self.base.f
    }

    /// Start of the interval covered by the dense output.
    pub fn dense_start(&self) -> f64 {
        self.base.t_old
    }

    /// Starts integrating afresh from `(t, y)`, for example after an event changed the
    /// right-hand side. The step size proposed so far is kept as a first guess; the
    /// controller's memory is cleared. The dense output is reset to the single point.
    pub fn restart(
        &mut self,
        t: f64,
        y: [f64; N],
        rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
    ) -> Result<(), StepError> {
        self.err_old = 1e-4;
        self.h_acc = 0.0;
        self.q = [[0.0; N]; 4];
        self.base.restart(t, y, rhs)
    }

    /// Moves the current point back to `t` inside the last step (the time of an event
    /// found there), keeping the dense output. The derivative there is not known: the
    /// caller must [`Dopri5::restart`] before the next step.
    pub fn truncate(&mut self, t: f64) {
        debug_assert!(t >= self.base.t_old && t <= self.base.t);
        self.base.y = self.dense(t);
        self.base.t = t;
        self.base.cap_step_after_cut();
    }

    fn error_norm(&self, e: &[f64; N], a: &[f64; N], b: &[f64; N]) -> f64 {
        super::control::weighted_rms(e, a, b, self.base.rtol, &self.base.atol)
    }

    /// Takes one accepted step from the current point (retrying with smaller steps as
    /// the error control demands) and sets up the dense output over it.
    pub fn step(
        &mut self,
        rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
    ) -> Result<(), StepError> {
        self.step_until(rhs, f64::INFINITY)
    }

    /// As [`Dopri5::step`], but the step ends at `t_limit` at the latest (exactly there
    /// if the step size would pass it). The proposed step size for later steps is not
    /// shortened by the limit.
    pub fn step_until(
        &mut self,
        rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
        t_limit: f64,
    ) -> Result<(), StepError> {
        // The first-step heuristic for a 4th-order error estimate.
        let (mut h, mut clamped) = self.base.trial_step(4, rhs, t_limit);
        let mut rejected = false;
        for _ in 0..MAX_ATTEMPTS {
            self.base.check_step_size(h)?;
            let (t, y) = (self.base.t, self.base.y);
            let mut k = [[0.0; N]; 7];
            k[0] = self.base.f;
            stage::<1, N>(t, &y, h, &mut k, rhs);
            stage::<2, N>(t, &y, h, &mut k, rhs);
            stage::<3, N>(t, &y, h, &mut k, rhs);
            stage::<4, N>(t, &y, h, &mut k, rhs);
            stage::<5, N>(t, &y, h, &mut k, rhs);
            // Stage 7 is evaluated at the 5th-order solution (FSAL).
            let y_new = stage::<6, N>(t, &y, h, &mut k, rhs);
            self.base.stats.rhs_evaluations = self.base.stats.rhs_evaluations.saturating_add(6);
            let mut e = [0.0; N];
            for (j, kj) in k.iter().enumerate() {
                for i in 0..N {
                    e[i] += h * E[j] * kj[i];
                }
            }
            let err = if y_new.iter().all(|v| v.is_finite()) {
                self.error_norm(&e, &y, &y_new)
            } else {
                // A step that leaves the finite range is rejected like one that
                // misses the tolerance (the norm alone would scale it to 0).
                f64::NAN
            };
            if err.is_finite() && err <= 1.0 {
                // PI controller (HNW I, II.4, eq. 4.13 and the DOPRI5 code).
                let err_clamped = err.max(1e-10);
                let mut factor =
                    SAFETY * err_clamped.powf(-ALPHA) * self.err_old.max(1e-4).powf(BETA);
                factor = factor.clamp(MIN_FACTOR, MAX_FACTOR);
                if self.h_acc > 0.0 {
                    // Gustafsson's predictive controller, as in `Dop853::step_until`.
                    let predicted = SAFETY
                        * (h / self.h_acc)
                        * (self.err_acc / (err * err).max(f64::MIN_POSITIVE)).powf(0.2);
                    factor = factor.min(predicted.clamp(MIN_FACTOR, MAX_FACTOR));
                }
                if rejected {
                    factor = factor.min(1.0);
                }
                self.h_acc = h;
                self.err_acc = err.max(1e-2);
                self.err_old = err;
                // Dense output coefficients over this step.
                let mut q = [[0.0; N]; 4];
                for (j, kj) in k.iter().enumerate() {
                    for (c, qc) in q.iter_mut().enumerate() {
                        let p = P[j][c];
                        if p != 0.0 {
                            for i in 0..N {
                                qc[i] += kj[i] * p;
                            }
                        }
                    }
                }
                self.q = q;
                self.base
                    .accept(h, clamped.then_some(t_limit), y_new, k[6], factor);
                return Ok(());
            }
            self.base.reject();
            rejected = true;
            let factor = if err.is_finite() {
                (SAFETY * err.powf(-ALPHA)).max(MIN_FACTOR)
            } else {
                MIN_FACTOR
            };
            h *= factor;
            clamped = false;
        }
        Err(StepError::StepSizeTooSmall { t: self.base.t, h })
    }

    /// Solution at `t` in the last step, from the dense output (4th order).
    pub fn dense(&self, t: f64) -> [f64; N] {
        // The current point itself is the 5th-order solution at a step's end.
        self.base
            .theta_of(t)
            .map_or(self.base.y, |theta| self.dense_theta(theta))
    }

    /// Dense output at the fraction `theta` of the last step.
    pub fn dense_theta(&self, theta: f64) -> [f64; N] {
        let mut y = self.base.y_old;
        let [q0, q1, q2, q3] = &self.q;
        for (i, yi) in y.iter_mut().enumerate() {
            // Horner: h * theta * (q0 + theta*(q1 + theta*(q2 + theta*q3)))
            let poly = q0[i] + theta * (q1[i] + theta * (q2[i] + theta * q3[i]));
            *yi += self.base.h_dense * theta * poly;
        }
        y
    }

    /// Time at the fraction `theta` of the last step.
    pub fn time_at(&self, theta: f64) -> f64 {
        self.base.time_at(theta)
    }

    /// End time of the last step as taken (before any truncation).
    pub fn step_end(&self) -> f64 {
        self.base.t_old + self.base.h_dense
    }

    /// Writes the whole stepper state (see [`crate::persist`]).
    pub fn encode(&self, w: &mut crate::persist::WordWriter) {
        self.base.encode(w);
        w.f64(self.err_old);
        w.f64(self.h_acc);
        w.f64(self.err_acc);
        for q in &self.q {
            w.f64s(q);
        }
    }

    /// Reads a stepper written by [`Dopri5::encode`], checking that every value is usable.
    pub fn decode(r: &mut crate::persist::WordReader) -> Result<Self, crate::persist::DecodeError> {
        let base = StepperBase::decode(r)?;
        let err_old = r.finite("solver error memory")?;
        let h_acc = r.finite("solver last accepted step")?;
        let err_acc = r.finite("solver last accepted error")?;
        if !(err_acc > 0.0 && h_acc >= 0.0) {
            return Err(crate::persist::DecodeError(
                "solver controller memory is out of range".into(),
            ));
        }
        let mut q = [[0.0; N]; 4];
        for row in &mut q {
            *row = r.finite_array("dense output")?;
        }
        Ok(Self {
            base,
            err_old,
            h_acc,
            err_acc,
            q,
        })
    }
}
