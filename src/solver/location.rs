//! What happens inside one step, found on its dense output: the earliest zero of each
//! event function, and the zeros of a derivative (where a smooth quantity has its
//! extremes).
//!
//! Both scan the brackets between samples of the step instead of comparing only the
//! step's two ends. A function can cross zero and come back within one step, so that
//! it has the same sign at both ends: `x - x_star` does when the body passes `x_star`,
//! stops and returns before the step ends, and the jerk does at every extreme of the
//! acceleration. The samples cost a few dense-output evaluations per step; the root
//! finder runs only where a bracket changes sign.

use super::Integrator;
use super::roots::first_crossing;

/// Brackets per step: the dense output is sampled at the ends and the middle of each
/// step. The step's two ends alone would do for what matters most: the event
/// functions are searched one after another, each on the part of the step the ones
/// before it left (so `x - x_star` is searched only up to the stop, where its sign
/// shows the crossing). The middle sample catches a pair of zeros of one function in
/// the same step: for two extremes of the acceleration to share half a step, the step
/// would have to span a whole period of the motion, far beyond what the error control
/// allows. Each sample costs a dense-output evaluation and a jerk evaluation; with two
/// brackets the location adds about a fifth to a default run (BENCHMARKS.md).
pub const SAMPLE_INTERVALS: usize = 2;
/// Samples per step, both ends included.
pub const SAMPLES: usize = SAMPLE_INTERVALS + 1;

/// Precision of an event's location, as a fraction of the step (Brent's method gets
/// there in a few iterations on a dense-output polynomial).
const EVENT_TOLERANCE: f64 = 1e-15;
/// Precision of a derivative's zero, as a fraction of the step. A quantity is flat at
/// its extreme, so its value there is exact to rounding long before this.
const EXTREMUM_TOLERANCE: f64 = 1e-12;

/// The dense output of the integrator's last step at `theta = 0, 1/K, ..., 1`, and
/// the part of the step that is kept: samples `0..=kept`, the last of them moved to
/// where the kept part ends once an event cuts the step short.
#[derive(Debug, Clone, Copy)]
pub struct StepSamples<const N: usize> {
    pub theta: [f64; SAMPLES],
    pub y: [[f64; N]; SAMPLES],
    pub kept: usize,
}

impl<const N: usize> StepSamples<N> {
    /// Samples of the step the integrator has just taken from `start`, on its
    /// interpolant as it stands ([`Integrator::interpolant`]): on the dense output
    /// once it is complete; while it is pending, on the cubic Hermite interpolant of
    /// the step's ends, enough to see whether the step needs its dense output at all.
    pub fn of_last_step(integrator: &Integrator<N>, start: [f64; N]) -> Self {
        let mut theta = [0.0; SAMPLES];
        let mut y = [start; SAMPLES];
        for i in 1..SAMPLE_INTERVALS {
            theta[i] = i as f64 / SAMPLE_INTERVALS as f64;
            y[i] = integrator.interpolant(theta[i]);
        }
        theta[SAMPLE_INTERVALS] = 1.0;
        y[SAMPLE_INTERVALS] = *integrator.state();
        Self {
            theta,
            y,
            kept: SAMPLE_INTERVALS,
        }
    }

    /// Where the kept part ends: its fraction of the step and the state there.
    pub fn end(&self) -> (f64, [f64; N]) {
        (self.theta[self.kept], self.y[self.kept])
    }

    /// Moves the end of the kept part to the state `y` (for instance the integrator's
    /// own state after it was truncated there, which may differ in the last bit).
    pub fn set_end_state(&mut self, y: [f64; N]) {
        self.y[self.kept] = y;
    }

    /// Finds the earliest zero of `g` on the kept part, where `g` starts positive
    /// (`g_start` stands in for its value at the start, which may be an exact zero the
    /// step leaves behind) and has its zero where it first becomes `<= 0`. If there
    /// is one, the kept part ends there and the fraction of the step is returned.
    pub fn cut_at_earliest_zero(
        &mut self,
        integrator: &Integrator<N>,
        g_start: f64,
        g: impl Fn(&[f64; N]) -> f64,
    ) -> Option<f64> {
        let mut g_a = g_start;
        for i in 1..=self.kept {
            let g_b = g(&self.y[i]);
            if g_b <= 0.0 {
                let theta = first_crossing(
                    |theta| g(&integrator.dense_theta(theta)),
                    self.theta[i - 1],
                    g_a,
                    self.theta[i],
                    g_b,
                    EVENT_TOLERANCE,
                );
                self.kept = i;
                self.theta[i] = theta;
                self.y[i] = integrator.dense_theta(theta);
                return Some(theta);
            }
            g_a = g_b;
        }
        None
    }

    /// Whether `g` reaches zero (`<= 0`) at a sample of the kept part after its start:
    /// whether [`StepSamples::cut_at_earliest_zero`] would find a zero (without
    /// locating it).
    pub fn reaches_zero(&self, g: impl Fn(&[f64; N]) -> f64) -> bool {
        self.y[1..=self.kept].iter().any(|y| g(y) <= 0.0)
    }

    /// Whether `d(theta, y)` changes sign between two samples of the kept part: whether
    /// [`StepSamples::for_each_sign_change`] would find a zero (without locating it).
    pub fn has_sign_change(&self, d_start: Option<f64>, d: impl Fn(f64, &[f64; N]) -> f64) -> bool {
        let mut d_a = d_start.unwrap_or_else(|| d(self.theta[0], &self.y[0]));
        for i in 1..=self.kept {
            let d_b = d(self.theta[i], &self.y[i]);
            if changes_sign(d_a, d_b) {
                return true;
            }
            d_a = d_b;
        }
        false
    }

    /// Calls `found(theta, y)` at each zero of `d(theta, y)` on the kept part, in time order,
    /// where `d` changes sign between two samples (a zero exactly at a sample counts
    /// once). With `d` the time derivative of a quantity, these are its extremes
    /// inside the step. `d_start` is `d` at the start of the step, if already known
    /// (the end value of the step before, when the integrator did not restart in
    /// between); returns `d` at the end of the kept part.
    pub fn for_each_sign_change(
        &self,
        integrator: &Integrator<N>,
        d_start: Option<f64>,
        d: impl Fn(f64, &[f64; N]) -> f64,
        mut found: impl FnMut(f64, [f64; N]),
    ) -> f64 {
        let mut d_a = d_start.unwrap_or_else(|| d(self.theta[0], &self.y[0]));
        for i in 1..=self.kept {
            let d_b = d(self.theta[i], &self.y[i]);
            if changes_sign(d_a, d_b) {
                // Orient the bracket so the root finder sees `> 0` then `<= 0`.
                let sign = d_a.signum();
                let theta = first_crossing(
                    |theta| sign * d(theta, &integrator.dense_theta(theta)),
                    self.theta[i - 1],
                    sign * d_a,
                    self.theta[i],
                    sign * d_b,
                    EXTREMUM_TOLERANCE,
                );
                let y = if theta == self.theta[i] {
                    self.y[i]
                } else {
                    integrator.dense_theta(theta)
                };
                found(theta, y);
            }
            d_a = d_b;
        }
        d_a
    }
}

/// A sign change from `a` to `b` (a zero at `b` counts, one at `a` was counted before).
fn changes_sign(a: f64, b: f64) -> bool {
    (a > 0.0 && b <= 0.0) || (a < 0.0 && b >= 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One step of length 2.5 from t = 0 of `y' = [1 - t, -1]`, whose solution
    /// `y = [t - t^2/2, 1 - t]` the Runge-Kutta formulas and their dense output
    /// reproduce exactly (a polynomial of low degree). `y0` rises to 0.5 at t = 1 and
    /// falls to -0.625 at the step's end.
    fn one_long_step() -> Integrator<2> {
        let mut rhs = |t: f64, _: &[f64; 2]| [1.0 - t, -1.0];
        let mut integrator = Integrator::for_tolerance(1e-8, [1e-8; 2]);
        integrator.restart(0.0, [0.0, 1.0], &mut rhs).unwrap();
        match &mut integrator {
            Integrator::Dopri5(s) => s.base.h = 2.5,
            Integrator::Dop853(s) => s.base.h = 2.5,
        }
        // No time limit: the tolerance's method (DOP853) takes the whole step (its
        // error is 0), as it would with a limit beyond the proposal.
        integrator.step_until(&mut rhs, f64::INFINITY).unwrap();
        integrator.complete_dense_output(&mut rhs);
        assert!(matches!(integrator, Integrator::Dop853(_)));
        assert_eq!(integrator.time(), 2.5);
        integrator
    }

    #[test]
    fn a_zero_pair_inside_a_step_is_found_although_the_ends_agree() {
        let integrator = one_long_step();
        let mut samples = StepSamples::of_last_step(&integrator, [0.0, 1.0]);
        // 0.3 - y0 is positive at both ends (0.3 and 0.925) and crosses zero at
        // t = 1 - sqrt(0.4) and 1 + sqrt(0.4): the earliest is the event.
        let g = |y: &[f64; 2]| 0.3 - y[0];
        assert!(g(integrator.state()) > 0.0);
        let theta = samples
            .cut_at_earliest_zero(&integrator, 0.3, g)
            .expect("the zero pair is seen");
        let t = integrator.time_at(theta);
        assert!((t - (1.0 - 0.4f64.sqrt())).abs() < 1e-14, "t = {t}");
        assert_eq!(samples.end().0, theta);
        assert!(g(&samples.end().1) <= 0.0);
        // A second function is searched on the kept part only: y0 - 0.45 has its first
        // zero past the cut, so it is not an event of this step.
        assert_eq!(
            samples.cut_at_earliest_zero(&integrator, 0.45, |y| 0.45 - y[0]),
            None
        );
    }

    #[test]
    fn a_pending_dense_output_still_shows_the_zero_pair_on_its_middle_sample() {
        // The same step before its dense output is completed: the middle sample is
        // the cubic Hermite interpolant's, exact for this quadratic, and the pair of
        // zeros of 0.3 - y0 shows there (ends positive, middle negative), which is
        // what makes the simulation complete the dense output and locate it.
        let mut rhs = |t: f64, _: &[f64; 2]| [1.0 - t, -1.0];
        let mut integrator = Integrator::for_tolerance(1e-8, [1e-8; 2]);
        integrator.restart(0.0, [0.0, 1.0], &mut rhs).unwrap();
        if let Integrator::Dop853(s) = &mut integrator {
            s.base.h = 2.5;
        }
        integrator.step_until(&mut rhs, f64::INFINITY).unwrap();
        assert_eq!(integrator.time(), 2.5);
        assert!(integrator.dense_pending());
        let samples = StepSamples::of_last_step(&integrator, [0.0, 1.0]);
        let g = |y: &[f64; 2]| 0.3 - y[0];
        assert!(g(&samples.y[0]) > 0.0 && g(&samples.y[SAMPLE_INTERVALS]) > 0.0);
        assert!(g(&samples.y[1]) <= 0.0, "middle sample {:?}", samples.y[1]);
        integrator.complete_dense_output(&mut rhs);
        assert!(!integrator.dense_pending());
        assert_eq!(integrator.interpolant(0.5), integrator.dense_theta(0.5));
    }

    #[test]
    fn the_extreme_of_a_smooth_quantity_is_located_at_its_derivative_zero() {
        let integrator = one_long_step();
        let samples = StepSamples::of_last_step(&integrator, [0.0, 1.0]);
        let mut extremes = Vec::new();
        // d/dt y0 = y1; y0 has its maximum 0.5 at t = 1.
        samples.for_each_sign_change(
            &integrator,
            None,
            |_, y| y[1],
            |theta, y| extremes.push((integrator.time_at(theta), y[0])),
        );
        assert_eq!(extremes.len(), 1, "{extremes:?}");
        assert!((extremes[0].0 - 1.0).abs() < 1e-11);
        assert!((extremes[0].1 - 0.5).abs() < 1e-15);
    }
}
