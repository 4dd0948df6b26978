//! The inputs over time. A co-simulation master either holds an input over the
//! communication step (a staircase) or gives its time derivatives with it
//! (`canInterpolateInputs`): then the input follows its Taylor polynomial from the
//! time it was set, `u(t) = u + u' tau + u'' tau^2 / 2` with `tau = t - anchor`, and
//! the integrator integrates that exactly, with no staircase.
//!
//! The model sees one quantity, the drive acceleration `a_drive` (the base's
//! acceleration while the body is held, [`crate::model::coupling`]), which is affine in
//! the input of the coupling form; so it is a polynomial of the same degree. The frame
//! that moves with it (the centre of mass, or a prescribed base) is its exact double
//! integral.

use crate::model::Parameters;
use crate::model::coupling::{self, Frame};

/// Highest time derivative of an input a master may give (first order: a linear
/// ramp over the step; second: a parabola).
pub const MAX_INPUT_ORDER: usize = 2;

/// One input from `anchor` on: its value there and its first two time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signal {
    pub value: f64,
    /// `[du/dt, d2u/dt2]` at the anchor.
    pub rates: [f64; MAX_INPUT_ORDER],
}

impl Signal {
    pub const fn held(value: f64) -> Self {
        Self {
            value,
            rates: [0.0; MAX_INPUT_ORDER],
        }
    }

    /// The value `tau` after the anchor.
    pub fn at(&self, tau: f64) -> f64 {
        self.value + tau * (self.rates[0] + 0.5 * tau * self.rates[1])
    }

    /// The same polynomial, anchored `tau` later.
    pub fn shifted(&self, tau: f64) -> Self {
        Self {
            value: self.at(tau),
            rates: [self.rates[0] + tau * self.rates[1], self.rates[1]],
        }
    }

    pub fn is_held(&self) -> bool {
        self.rates == [0.0; MAX_INPUT_ORDER]
    }
}

/// Which input of the FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// `a_base`, m/s2: the prescribed base's acceleration (`m_base = 0`).
    BaseAcceleration,
    /// `F_ext`, N: the structure's force on the base mass (`m_base > 0`).
    ExternalForce,
}

impl Input {
    /// Both inputs, in the order of [`Input::index`].
    pub const ALL: [Self; 2] = [Self::BaseAcceleration, Self::ExternalForce];

    /// The input's place in [`Input::ALL`] (and in arrays kept per input).
    pub fn index(self) -> usize {
        match self {
            Self::BaseAcceleration => 0,
            Self::ExternalForce => 1,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::BaseAcceleration => "a_base",
            Self::ExternalForce => "F_ext",
        }
    }

    /// The input the coupling form of `p` reads; the other is ignored.
    pub fn active(p: &Parameters) -> Self {
        if coupling::is_force_coupled(p) {
            Self::ExternalForce
        } else {
            Self::BaseAcceleration
        }
    }
}

/// Both inputs, anchored at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    pub anchor: f64,
    pub a_base: Signal,
    pub f_ext: Signal,
}

impl Inputs {
    pub fn held(anchor: f64, a_base: f64, f_ext: f64) -> Self {
        Self {
            anchor,
            a_base: Signal::held(a_base),
            f_ext: Signal::held(f_ext),
        }
    }

    pub fn signal(&self, input: Input) -> &Signal {
        match input {
            Input::BaseAcceleration => &self.a_base,
            Input::ExternalForce => &self.f_ext,
        }
    }

    pub fn signal_mut(&mut self, input: Input) -> &mut Signal {
        match input {
            Input::BaseAcceleration => &mut self.a_base,
            Input::ExternalForce => &mut self.f_ext,
        }
    }

    /// Both inputs anchored at `t` instead (the same polynomials).
    pub fn reanchored(&self, t: f64) -> Self {
        let tau = t - self.anchor;
        Self {
            anchor: t,
            a_base: self.a_base.shifted(tau),
            f_ext: self.f_ext.shifted(tau),
        }
    }

    /// The drive acceleration these inputs make for the coupling form of `p`.
    pub fn drive(&self, p: &Parameters) -> Drive {
        let signal = self.signal(Input::active(p));
        let scale = coupling::drive_per_input(p);
        let offset = coupling::drive_acceleration(p, 0.0, 0.0);
        Drive {
            anchor: self.anchor,
            value: offset + scale * signal.value,
            rates: signal.rates.map(|r| scale * r),
        }
    }
}

/// `a_drive(t)`: a polynomial of degree <= 2 in `t - anchor`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    pub anchor: f64,
    pub value: f64,
    pub rates: [f64; MAX_INPUT_ORDER],
}

impl Drive {
    pub fn at(&self, t: f64) -> f64 {
        let tau = t - self.anchor;
        self.value + tau * (self.rates[0] + 0.5 * tau * self.rates[1])
    }

    /// `d a_drive / dt` at `t`.
    pub fn rate(&self, t: f64) -> f64 {
        self.rates[0] + (t - self.anchor) * self.rates[1]
    }

    pub fn is_constant(&self) -> bool {
        self.rates == [0.0; MAX_INPUT_ORDER]
    }

    /// Where on `(t0, t1)` the drive has a stationary point (the vertex of the
    /// parabola), if it has one there: where `a_drive` may have an extreme inside.
    pub fn stationary_point_within(&self, t0: f64, t1: f64) -> Option<f64> {
        if self.rates[1] == 0.0 {
            return None;
        }
        let t = self.anchor - self.rates[0] / self.rates[1];
        (t > t0 && t < t1).then_some(t)
    }

    /// The frame `frame` (at the anchor) moved on to `t` by integrating the drive
    /// exactly: `v += int a`, `x += int v`.
    pub fn frame_at(&self, frame: &Frame, t: f64) -> Frame {
        let tau = t - self.anchor;
        let [a1, a2] = self.rates;
        let dv = tau * (self.value + tau * (a1 / 2.0 + tau * a2 / 6.0));
        let dx = tau * (frame.v + tau * (self.value / 2.0 + tau * (a1 / 6.0 + tau * a2 / 24.0)));
        Frame {
            x: frame.x + dx,
            v: frame.v + dv,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shifted_signal_is_the_same_polynomial() {
        let s = Signal {
            value: 1.0,
            rates: [2.0, -3.0],
        };
        let later = s.shifted(0.7);
        for tau in [0.0, 0.3, 1.9] {
            assert!((later.at(tau) - s.at(tau + 0.7)).abs() < 1e-14);
        }
        assert!(Signal::held(4.0).is_held() && !s.is_held());
    }

    #[test]
    fn the_frame_is_the_exact_double_integral_of_the_drive() {
        // a = 1 + 2 tau + (-3) tau^2 / 2 from rest: v = tau + tau^2 - tau^3 / 2,
        // x = tau^2 / 2 + tau^3 / 3 - tau^4 / 8.
        let d = Drive {
            anchor: 10.0,
            value: 1.0,
            rates: [2.0, -3.0],
        };
        let f = d.frame_at(&Frame { x: 0.5, v: 0.25 }, 12.0);
        let tau: f64 = 2.0;
        let v = 0.25 + tau + tau * tau - tau.powi(3) / 2.0;
        let x = 0.5 + 0.25 * tau + tau * tau / 2.0 + tau.powi(3) / 3.0 - tau.powi(4) / 8.0;
        assert!((f.v - v).abs() < 1e-13 && (f.x - x).abs() < 1e-13, "{f:?}");
        assert_eq!(
            d.stationary_point_within(10.0, 12.0),
            Some(10.0 + 2.0 / 3.0)
        );
    }
}
