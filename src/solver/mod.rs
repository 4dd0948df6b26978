//! Solver layer: adaptive explicit Runge-Kutta integration with dense output, and
//! event location on the dense output. It knows nothing about the isolator: the
//! caller supplies the right-hand side and the event functions.
//!
//! Two steppers with one interface: Dormand-Prince 5(4) ([`Dopri5`]) and, for tight
//! tolerances, DOP853 ([`Dop853`]). [`Integrator`] picks one by tolerance, and DOPRI5
//! for a segment that one step covers up to its time limit
//! ([`Integrator::step_until`]).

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

/// How far inside DOP853's proposed step a segment must end for DOPRI5 to take it
/// in one step ([`Integrator::step_until`]). On the isolator at tolerance 1e-8
/// DOPRI5's steps are about half as long as DOP853's (BENCHMARKS.md,
/// work-precision: 861 evaluations in steps of 6 against 855 in steps of 12), so a
/// sixth of DOP853's (its largest growth factor per step) leaves a factor 3.
pub const LOW_ORDER_MARGIN: f64 = 6.0;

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

    /// Whether a step has been taken since the last restart (its dense output covers
    /// it).
    pub fn has_stepped(&self) -> bool {
        delegate!(self, s => s.base.h_dense != 0.0)
    }

    pub fn truncate(&mut self, t: f64) {
        delegate!(self, s => s.truncate(t))
    }

    /// One accepted step, ending at `t_limit` at the latest. The first step of a
    /// segment (right after a restart) chooses its method first
    /// ([`Integrator::choose_method`]).
    pub fn step_until(
        &mut self,
        rhs: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
        t_limit: f64,
    ) -> Result<(), StepError> {
        self.choose_method(t_limit);
        delegate!(self, s => s.step_until(rhs, t_limit))
    }

    /// The method of a segment, chosen where it starts (after a restart, before its
    /// first step; the restart has cleared the controller's memory, so the switch
    /// loses nothing): DOPRI5 when one of its steps covers the segment up to
    /// `t_limit`, else the tolerance's ([`Integrator::for_tolerance`]). A segment that
    /// ends at a limit well inside the step the error allows (a communication point
    /// where the inputs' interpolation ends, 1 ms for a 1 kHz signal) is one step of
    /// either method, its length set by the limit, not by the error control: the
    /// order buys nothing there, and DOPRI5 takes it with 6 evaluations to DOP853's
    /// 12 (and 3 more for its dense output). "Covers": within DOPRI5's own proposal
    /// while it is the method; within [`LOW_ORDER_MARGIN`] of DOP853's when that one
    /// is. Without a limit (held inputs) the tolerance alone decides, as before.
    /// DOPRI5's error is checked as usual: where it rejects, its proposal falls below
    /// the segment and the next segment goes back to the tolerance's method.
    fn choose_method(&mut self, t_limit: f64) {
        let base = delegate!(self, s => s.base);
        // (No proposal yet, h = 0: the first step's heuristic picks it, in the tolerance's method.)
        if base.h_dense != 0.0 || base.h <= 0.0 || base.h.is_nan() {
            return;
        }
        let reach = match self {
            Self::Dopri5(_) => base.h,
            Self::Dop853(_) => base.h / LOW_ORDER_MARGIN,
        };
        let low_order =
            t_limit - base.t <= reach.min(base.max_step) || base.rtol > HIGH_ORDER_AT_OR_BELOW;
        // A stepper made new and given the restarted base is in the state its own
        // restart leaves (the controller's memory cleared, no dense output).
        match self {
            Self::Dop853(_) if low_order => {
                let mut low = Dopri5::new(base.rtol, base.atol);
                low.base = base;
                *self = Self::Dopri5(low);
            }
            Self::Dopri5(_) if !low_order => {
                let mut high = Dop853::new(base.rtol, base.atol);
                high.base = base;
                *self = Self::Dop853(high);
            }
            _ => {}
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// `y' = -y`: smooth, with a step size the error control sets.
    fn decay(_: f64, y: &[f64; 1]) -> [f64; 1] {
        [-y[0]]
    }

    /// A stepper at the default tolerance (DOP853) after one free step from t = 0,
    /// restarted at its end: a proposal from a measured error, at a segment's start.
    fn restarted_after_a_step() -> Integrator<1> {
        let mut integrator = Integrator::for_tolerance(1e-8, [1e-8]);
        integrator.restart(0.0, [1.0], &mut decay).unwrap();
        integrator.step_until(&mut decay, f64::INFINITY).unwrap();
        assert!(matches!(integrator, Integrator::Dop853(_)));
        let (t, y) = (integrator.time(), *integrator.state());
        integrator.restart(t, y, &mut decay).unwrap();
        integrator
    }

    fn proposal(integrator: &Integrator<1>) -> f64 {
        delegate!(integrator, s => s.base.h)
    }

    #[test]
    fn a_segment_one_step_covers_up_to_its_limit_is_taken_by_dopri5() {
        let mut integrator = restarted_after_a_step();
        let (t, h) = (integrator.time(), proposal(&integrator));
        let end = t + 0.9 * h / LOW_ORDER_MARGIN;
        let evaluations = integrator.stats().rhs_evaluations;
        integrator.step_until(&mut decay, end).unwrap();
        assert!(matches!(integrator, Integrator::Dopri5(_)));
        assert_eq!(integrator.time(), end);
        // One step of DOPRI5: 6 evaluations (its first stage is the restart's).
        assert_eq!(integrator.stats().rhs_evaluations - evaluations, 6);
        // Within its tolerance of the exact solution.
        let exact = (-end).exp();
        assert!((integrator.state()[0] - exact).abs() < 1e-8);
    }

    #[test]
    fn without_a_limit_or_with_a_far_one_the_tolerance_decides() {
        for far in [f64::INFINITY, 1e3, 1.1 / LOW_ORDER_MARGIN] {
            let mut integrator = restarted_after_a_step();
            let limit = integrator.time() + far * proposal(&integrator);
            integrator.step_until(&mut decay, limit).unwrap();
            assert!(matches!(integrator, Integrator::Dop853(_)), "limit {limit}");
        }
        // A loose tolerance is DOPRI5's with or without a limit.
        let mut integrator = Integrator::for_tolerance(1e-6, [1e-6]);
        integrator.restart(0.0, [1.0], &mut decay).unwrap();
        integrator.step_until(&mut decay, f64::INFINITY).unwrap();
        assert!(matches!(integrator, Integrator::Dopri5(_)));
    }

    #[test]
    fn the_method_changes_only_where_a_segment_starts() {
        let mut integrator = restarted_after_a_step();
        let (t, h) = (integrator.time(), proposal(&integrator));
        integrator.step_until(&mut decay, t + 0.1 * h).unwrap();
        assert!(matches!(integrator, Integrator::Dopri5(_)));
        // The same segment goes on without a limit: still DOPRI5 (no restart).
        integrator.step_until(&mut decay, f64::INFINITY).unwrap();
        assert!(matches!(integrator, Integrator::Dopri5(_)));
        // A restart without a limit: the tolerance's method again.
        let (t, y) = (integrator.time(), *integrator.state());
        integrator.restart(t, y, &mut decay).unwrap();
        integrator.step_until(&mut decay, f64::INFINITY).unwrap();
        assert!(matches!(integrator, Integrator::Dop853(_)));
    }

    #[test]
    fn where_dopri5_rejects_the_segment_the_next_one_goes_back_to_the_tolerances_method() {
        // A proposal far beyond what DOPRI5 can take at 1e-8 (set as a restored state
        // could have it), and a segment that long: DOPRI5 is tried, rejects, and
        // ends the step short of the limit with a proposal below the segment.
        let mut integrator = restarted_after_a_step();
        let t = integrator.time();
        delegate!(&mut integrator, s => s.base.h = 2.0 * LOW_ORDER_MARGIN);
        integrator.step_until(&mut decay, t + 2.0).unwrap();
        assert!(matches!(integrator, Integrator::Dopri5(_)));
        assert!(integrator.stats().rejected_steps > 0);
        assert!(integrator.time() < t + 2.0);
        let (t, y) = (integrator.time(), *integrator.state());
        integrator.restart(t, y, &mut decay).unwrap();
        assert!(proposal(&integrator) < 2.0);
        integrator.step_until(&mut decay, t + 2.0).unwrap();
        assert!(matches!(integrator, Integrator::Dop853(_)));
    }
}
