//! What the Runge-Kutta steppers share: tolerances, the current point, the step size
//! to try next, the span of the last step (which its dense output covers), the
//! bookkeeping of an accepted step, restarts, counters and serialization. Each
//! stepper adds its stages, error estimate, controller and interpolant.

use super::control::initial_step;
use super::{SolverStats, StepError};
use crate::persist::{DecodeError, WordReader, WordWriter};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepperBase<const N: usize> {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance, in the units of each component.
    pub atol: [f64; N],
    /// Largest step allowed, s.
    pub max_step: f64,
    /// Current point: the end of the last step, or the restart point.
    pub t: f64,
    pub y: [f64; N],
    /// `f(t, y)`, reused as the first stage of the next step (FSAL).
    pub f: [f64; N],
    /// Step size to try next; 0 until the first step chooses one.
    pub h: f64,
    /// The last step: from `y_old` at `t_old`, of length `h_dense` (0: none yet).
    pub t_old: f64,
    pub h_dense: f64,
    pub y_old: [f64; N],
    /// The last step was shortened to end at a time limit (its length says nothing
    /// about the step size the error control allows).
    pub clamped: bool,
    pub stats: SolverStats,
}

impl<const N: usize> StepperBase<N> {
    pub fn new(rtol: f64, atol: [f64; N]) -> Self {
        Self {
            rtol,
            atol,
            max_step: f64::INFINITY,
            t: 0.0,
            y: [0.0; N],
            f: [0.0; N],
            h: 0.0,
            t_old: 0.0,
            h_dense: 0.0,
            y_old: [0.0; N],
            clamped: false,
            stats: SolverStats::default(),
        }
    }

    /// Starts afresh from `(t, y)`: evaluates `f` there and forgets the last step. The
    /// step size proposed so far is kept as a first guess.
    pub fn restart(
        &mut self,
        t: f64,
        y: [f64; N],
        rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
    ) -> Result<(), StepError> {
        self.t = t;
        self.y = y;
        self.f = rhs(t, &y);
        self.stats.rhs_evaluations = self.stats.rhs_evaluations.saturating_add(1);
        self.t_old = t;
        self.h_dense = 0.0;
        self.y_old = y;
        if self.f.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(StepError::NonFiniteDerivative { t })
        }
    }

    /// The first step size to try, for a method whose error estimate has order
    /// `order`, shortened to end at `t_limit` (then `true`).
    pub fn trial_step(
        &mut self,
        order: i32,
        rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
        t_limit: f64,
    ) -> (f64, bool) {
        if self.h <= 0.0 || !self.h.is_finite() {
            self.stats.rhs_evaluations = self.stats.rhs_evaluations.saturating_add(1);
            self.h = initial_step(
                order,
                self.t,
                &self.y,
                &self.f,
                self.rtol,
                &self.atol,
                self.max_step,
                rhs,
            );
        }
        let h = self.h.min(self.max_step).min(self.round_off_limit());
        if self.t + h >= t_limit {
            (t_limit - self.t, true)
        } else {
            (h, false)
        }
    }

    /// The longest step whose rounding errors stay below 1 % of the tolerance: a
    /// step's sum and its dense output carry terms of size `h f`, rounded to
    /// `EPSILON h |f|`, which must stay small against the error scale
    /// `atol + rtol |y|`. Without it a solution the method integrates exactly (a
    /// constant force: the error estimate is 0) grows the step without bound, until
    /// the dense output is all rounding (seen: steps of 1e15 s, `x` frozen while `v`
    /// moved, then NaN). It never binds on a normal run: there it is tens of seconds
    /// against steps of milliseconds.
    fn round_off_limit(&self) -> f64 {
        let mut limit = f64::INFINITY;
        for i in 0..N {
            let scale = self.atol[i] + self.rtol * self.y[i].abs();
            let rate = self.f[i].abs();
            if rate > 0.0 {
                limit = limit.min(0.01 * scale / (f64::EPSILON * rate));
            }
        }
        limit
    }

    /// An error when `h` is below the resolution of `t`: the tolerance cannot be met.
    pub fn check_step_size(&self, h: f64) -> Result<(), StepError> {
        if h <= 16.0 * f64::EPSILON * self.t.abs().max(1e-300) || h < 1e-300 {
            Err(StepError::StepSizeTooSmall { t: self.t, h })
        } else {
            Ok(())
        }
    }

    /// Records an accepted step of size `h` to `y_new` (derivative `f_new`), and the
    /// step size `h * factor` to try next. A step shortened to hit `t_limit` ends
    /// exactly there and does not shrink the next proposal: it says little about it.
    pub fn accept(
        &mut self,
        h: f64,
        clamped_to: Option<f64>,
        y_new: [f64; N],
        f_new: [f64; N],
        factor: f64,
    ) {
        self.y_old = self.y;
        self.t_old = self.t;
        self.h_dense = h;
        self.y = y_new;
        self.f = f_new;
        self.t = clamped_to.unwrap_or(self.t + h);
        self.clamped = clamped_to.is_some();
        self.h = match clamped_to {
            Some(_) => self.h.max(h * factor),
            None => h * factor,
        }
        .min(self.max_step);
        self.stats.accepted_steps = self.stats.accepted_steps.saturating_add(1);
    }

    /// After the last step was cut back to an event: the step size proposed for the
    /// next step was predicted for the old right-hand side beyond the event, so
    /// it may be no larger than the last accepted step.
    pub fn cap_step_after_cut(&mut self) {
        if self.h_dense > 0.0 && !self.clamped {
            self.h = self.h.min(self.h_dense);
        }
    }

    pub fn reject(&mut self) {
        self.stats.rejected_steps = self.stats.rejected_steps.saturating_add(1);
    }

    /// The fraction of the last step at which `t` lies, or `None` for the current point
    /// itself (or when there is no last step).
    pub fn theta_of(&self, t: f64) -> Option<f64> {
        (self.h_dense != 0.0 && t != self.t).then(|| (t - self.t_old) / self.h_dense)
    }

    pub fn time_at(&self, theta: f64) -> f64 {
        self.t_old + theta * self.h_dense
    }

    pub fn encode(&self, w: &mut WordWriter) {
        w.f64(self.rtol);
        w.f64s(&self.atol);
        w.f64(self.max_step);
        w.f64(self.t);
        w.f64s(&self.y);
        w.f64s(&self.f);
        w.f64(self.h);
        w.f64(self.t_old);
        w.f64(self.h_dense);
        w.f64s(&self.y_old);
        w.bool(self.clamped);
        w.u64(self.stats.accepted_steps);
        w.u64(self.stats.rejected_steps);
        w.u64(self.stats.rhs_evaluations);
    }

    /// Reads what [`StepperBase::encode`] wrote, checking that every value is usable.
    pub fn decode(r: &mut WordReader) -> Result<Self, DecodeError> {
        let rtol = r.finite("solver tolerance")?;
        if !(rtol > 0.0 && rtol < 1.0) {
            return Err(DecodeError(format!(
                "solver tolerance {rtol} is out of range"
            )));
        }
        let atol = r.finite_array("absolute tolerance")?;
        let max_step = r.f64()?;
        if max_step.is_nan() || max_step <= 0.0 {
            return Err(DecodeError("solver maximum step is invalid".into()));
        }
        let mut s = Self::new(rtol, atol);
        s.max_step = max_step;
        s.t = r.finite("solver time")?;
        s.y = r.finite_array("solver state")?;
        s.f = r.finite_array("solver derivative")?;
        s.h = r.finite("solver step size")?;
        s.t_old = r.finite("solver step start")?;
        s.h_dense = r.finite("solver step length")?;
        s.y_old = r.finite_array("solver step start state")?;
        s.clamped = r.bool()?;
        s.stats.accepted_steps = r.u64()?;
        s.stats.rejected_steps = r.u64()?;
        s.stats.rhs_evaluations = r.u64()?;
        Ok(s)
    }
}
