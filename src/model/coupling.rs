//! How the base moves (SPEC 2.3): prescribed by the surrounding model, or a mass the
//! isolator carries.
//!
//! - **Kinematic** (`m_base = 0`): the base's acceleration `a_base` is the input. The
//!   body's relative motion obeys `m x'' = m (g - a_base) - F_base`.
//! - **Force** (`m_base > 0`): the base is a mass driven by the structure's force
//!   `F_ext` and by the isolator, `m_base a_b = m_base g + F_ext + F_base`, and the
//!   body by `m (a_b + x'') = m g - F_base`. Eliminating `a_b`:
//!   `mu x'' = m (g - a_drive) - F_base`, with the reduced mass
//!   `mu = m m_base / (m + m_base)` and `a_drive = g + F_ext / (m + m_base)`, the
//!   acceleration of the centre of mass. While the body sticks (`x'' = 0`) both move
//!   as one with `a_drive`.
//!
//! Both forms are one equation, `moving_mass * x'' = m (g - a_drive) - F_base`, with
//! `a_drive` the base's acceleration while the body is held and `moving_mass` `m` or
//! `mu`; everything in [`super::dynamics`] is written in `a_drive` and
//! `moving_mass`. The base itself follows `a_b = a_drive - rho x''`, where
//! `rho = m / (m + m_base)` is the body's share of the total mass (0 kinematic), so
//! `v_b = V_c - rho v` and `x_b = X_c - rho x` with `V_c, X_c` the motion of the frame
//! that moves with `a_drive` (the centre of mass). No quantity of the body depends
//! on `F_ext` except through `a_drive`, and the base's position and velocity are
//! integrals of it: an explicit master that computes `F_ext` from `x_base` and
//! `v_base` has no algebraic loop.

use super::parameters::Parameters;

/// The base is a mass the isolator carries (`m_base > 0`), driven by `F_ext`.
pub fn is_force_coupled(p: &Parameters) -> bool {
    p.m_base > 0.0
}

/// The base's acceleration while the body is held by friction, m/s2 (+ down), from
/// the input of the coupling form: `a_base`, or `g + F_ext / (m + m_base)`.
pub fn drive_acceleration(p: &Parameters, a_base: f64, f_ext: f64) -> f64 {
    if is_force_coupled(p) {
        p.g + f_ext * drive_per_input(p)
    } else {
        a_base
    }
}

/// `d a_drive / d input`: 1 per m/s2 of `a_base`, or `1 / (m + m_base)` per N of `F_ext`.
pub fn drive_per_input(p: &Parameters) -> f64 {
    if is_force_coupled(p) {
        1.0 / (p.m + p.m_base)
    } else {
        1.0
    }
}

/// `rho`: the body's share of the total mass, `m / (m + m_base)`; 0 for a prescribed
/// base (it does not give way to the body).
pub fn body_share(p: &Parameters) -> f64 {
    if is_force_coupled(p) {
        p.m / (p.m + p.m_base)
    } else {
        0.0
    }
}

/// The mass that the relative motion's forces accelerate, kg: `m` against a
/// prescribed base, the reduced mass `m m_base / (m + m_base)` against a free one.
pub fn moving_mass(p: &Parameters) -> f64 {
    if is_force_coupled(p) {
        p.m * p.m_base / (p.m + p.m_base)
    } else {
        p.m
    }
}

/// The base's acceleration, m/s2: `a_drive - rho x''` (`a_base` itself when the base
/// is prescribed, `a_drive` while the body sticks).
pub fn base_acceleration(p: &Parameters, a_drive: f64, relative_acceleration: f64) -> f64 {
    a_drive - body_share(p) * relative_acceleration
}

/// Position and velocity of the frame that moves with `a_drive` (the centre of mass
/// of body and base when the base is free, the base itself when it is prescribed),
/// m and m/s, + down, from the start. The base is at `x - rho x_rel` of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub x: f64,
    pub v: f64,
}

impl Frame {
    /// The frame of a base at rest at 0 with the body at relative `(x, v)`.
    pub fn at_start(p: &Parameters, x: f64, v: f64) -> Self {
        let rho = body_share(p);
        Self {
            x: rho * x,
            v: rho * v,
        }
    }

    /// The base's position and velocity with the body at relative `(x, v)`.
    pub fn base(&self, p: &Parameters, x: f64, v: f64) -> (f64, f64) {
        let rho = body_share(p);
        (self.x - rho * x, self.v - rho * v)
    }

    /// The frame whose base is at `(x_base, v_base)` with the body at relative `(x, v)`.
    pub fn of_base(p: &Parameters, x_base: f64, v_base: f64, x: f64, v: f64) -> Self {
        let rho = body_share(p);
        Self {
            x: x_base + rho * x,
            v: v_base + rho * v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_free_base_and_the_body_obey_newton_and_share_momentum() {
        // Sliding with F_base given: the reduced-mass equation must give the same x''
        // and a_b as the two Newton equations it was derived from.
        let p = Parameters {
            m_base: 50.0,
            ..Parameters::default()
        };
        let (f_ext, f_base) = (-1500.0, 2100.0);
        let a_drive = drive_acceleration(&p, 123.0, f_ext);
        let x_dd = (p.m * (p.g - a_drive) - f_base) / moving_mass(&p);
        let a_b = base_acceleration(&p, a_drive, x_dd);
        assert!((p.m_base * a_b - (p.m_base * p.g + f_ext + f_base)).abs() < 1e-9);
        assert!((p.m * (a_b + x_dd) - (p.m * p.g - f_base)).abs() < 1e-9);
        // The frame's velocity is the centre of mass's: momentum / total mass.
        let frame = Frame::of_base(&p, 0.2, 1.5, 0.3, -2.0);
        let momentum = p.m_base * 1.5 + p.m * (1.5 - 2.0);
        assert!((frame.v - momentum / (p.m + p.m_base)).abs() < 1e-12);
        assert_eq!(frame.base(&p, 0.3, -2.0), (0.2, 1.5));
    }

    #[test]
    fn a_prescribed_base_ignores_the_force_input() {
        let p = Parameters::default();
        assert_eq!(drive_acceleration(&p, 3.5, 1e6), 3.5);
        assert_eq!(moving_mass(&p), p.m);
        assert_eq!(base_acceleration(&p, 3.5, 99.0), 3.5);
        assert_eq!(Frame::at_start(&p, 0.4, 5.0), Frame { x: 0.0, v: 0.0 });
    }
}
