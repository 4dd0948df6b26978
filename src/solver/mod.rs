//! Solver layer: adaptive explicit Runge-Kutta integration with dense output, and
//! event location on the dense output. It knows nothing about the isolator: the
//! caller supplies the right-hand side and the event functions.
//!
//! Two steppers with one interface: Dormand-Prince 5(4) ([`Dopri5`]) and, for tight
//! tolerances, DOP853 ([`Dop853`]). [`Integrator`] picks one by tolerance.

pub mod control;
pub mod dop853;
pub mod dop853_coefficients;
pub mod dopri5;
pub mod location;
pub mod roots;
pub mod stepper;

pub use dop853::Dop853;
pub use dopri5::{Dopri5, SolverStats, StepError};

/// Relative tolerances at or below this use DOP853, looser ones DOPRI5. Measured on
/// the isolator (BENCHMARKS.md, work-precision): at tolerance 1e-8 DOPRI5 needs 861
/// right-hand-side evaluations for an error of 1.8e-8 m, DOP853 at 3.2e-9 needs 855
/// for 1.3e-9 m; at 1e-7 and looser DOPRI5 needs fewer for the same error.
pub const HIGH_ORDER_AT_OR_BELOW: f64 = 1e-8;

/// The stepper of a simulation: DOPRI5 or DOP853, behind one interface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator<const N: usize> {
    Dopri5(Dopri5<N>),
    Dop853(Dop853<N>),
}

/// Calls the same method on whichever stepper is inside.
macro_rules! delegate {
    ($self:expr, $s:ident => $call:expr) => {
        match $self {
            Integrator::Dopri5($s) => $call,
            Integrator::Dop853($s) => $call,
        }
    };
}

impl<const N: usize> Integrator<N> {
    /// The stepper suited to relative tolerance `rtol` (see [`HIGH_ORDER_AT_OR_BELOW`]).
    pub fn for_tolerance(rtol: f64, atol: [f64; N]) -> Self {
        if rtol <= HIGH_ORDER_AT_OR_BELOW {
            Self::Dop853(Dop853::new(rtol, atol))
        } else {
            Self::Dopri5(Dopri5::new(rtol, atol))
        }
    }

    pub fn rtol(&self) -> f64 {
        delegate!(self, s => s.base.rtol)
    }

    /// An error when `h` is below the resolution of the current time (the rule every
    /// step is checked by).
    pub fn check_step_size(&self, h: f64) -> Result<(), StepError> {
        delegate!(self, s => s.base.check_step_size(h))
    }

    pub fn stats(&self) -> SolverStats {
        delegate!(self, s => s.base.stats)
    }

    /// Sets the counters (for a copy that must count what the original did).
    pub fn set_stats(&mut self, stats: SolverStats) {
        delegate!(self, s => s.base.stats = stats)
    }

    pub fn time(&self) -> f64 {
        delegate!(self, s => s.time())
    }

    pub fn state(&self) -> &[f64; N] {
        delegate!(self, s => s.state())
    }

    pub fn restart(
        &mut self,
        t: f64,
        y: [f64; N],
        rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
    ) -> Result<(), StepError> {
        delegate!(self, s => s.restart(t, y, rhs))
    }

    pub fn truncate(&mut self, t: f64) {
        delegate!(self, s => s.truncate(t))
    }

    pub fn step_until(
        &mut self,
        rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
        t_limit: f64,
    ) -> Result<(), StepError> {
        delegate!(self, s => s.step_until(rhs, t_limit))
    }

    /// Completes the dense output of the last step where it is computed only on
    /// demand (DOP853's extra stages; DOPRI5's needs no more evaluations). `rhs`
    /// must be the right-hand side of that step. Call it before reading the dense
    /// output inside the step ([`Integrator::dense`], [`Integrator::dense_theta`]).
    pub fn complete_dense_output(&mut self, rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N]) {
        if let Self::Dop853(s) = self {
            s.complete_dense_output(rhs);
        }
    }

    /// Whether [`Integrator::complete_dense_output`] has work left to do.
    pub fn dense_pending(&self) -> bool {
        matches!(self, Self::Dop853(s) if s.dense_pending())
    }

    /// The interpolant of the last step as it stands, complete or not (while
    /// DOP853's is pending: the cubic Hermite interpolant of the step's ends). For
    /// deciding whether a step needs its dense output at all.
    pub fn interpolant(&self, theta: f64) -> [f64; N] {
        match self {
            Self::Dopri5(s) => s.dense_theta(theta),
            Self::Dop853(s) => s.interpolant(theta),
        }
    }

    pub fn dense(&self, t: f64) -> [f64; N] {
        delegate!(self, s => s.dense(t))
    }

    pub fn dense_theta(&self, theta: f64) -> [f64; N] {
        delegate!(self, s => s.dense_theta(theta))
    }

    pub fn time_at(&self, theta: f64) -> f64 {
        delegate!(self, s => s.time_at(theta))
    }

    /// Writes a tag word (0 DOPRI5, 1 DOP853) and the stepper.
    pub fn encode(&self, w: &mut crate::persist::WordWriter) {
        match self {
            Self::Dopri5(s) => {
                w.u64(0);
                s.encode(w);
            }
            Self::Dop853(s) => {
                w.u64(1);
                s.encode(w);
            }
        }
    }

    pub fn decode(r: &mut crate::persist::WordReader) -> Result<Self, crate::persist::DecodeError> {
        Ok(match r.index(2, "integration method")? {
            0 => Self::Dopri5(Dopri5::decode(r)?),
            _ => Self::Dop853(Dop853::decode(r)?),
        })
    }
}
