//! Optional end stops: a compression limit `x_stroke_max` (the body bottoms out on the
//! base) and a rebound limit `x_stroke_min` (it tops out), off by default.
//!
//! Past a limit the body presses into a stop with a Kelvin-Voigt contact: a spring
//! `k_stop` and a damper `c_stop` in parallel, acting on the penetration `delta`
//! (how far past the limit `x` is) and its rate,
//!
//! ```text
//!     F_stop = k_stop * delta + c_stop * delta',    + against the penetration,
//! ```
//!
//! and nothing before the limit. The stops sit on the base, so the contact force is
//! passed to the base with the spring's and the friction's (`F_base`). The law is
//! linear, so the contact's natural period `2 pi sqrt(m / k_stop)` and damping ratio
//! `c_stop / (2 sqrt(k_stop m))` follow from the parameters, and a single contact
//! ends with the coefficient of restitution `exp(-pi zeta / sqrt(1 - zeta^2))`. As
//! with every Kelvin-Voigt contact, the damper can pull briefly as the body leaves
//! the stop (by at most `c_stop` times the leaving speed, at the last instant); with
//! `c_stop = 0` the contact is elastic.
//!
//! The limits are kinks of the right-hand side, like those of the friction law: each
//! segment between events integrates with the contact it starts in, continued
//! smoothly past the limit it is heading for, and the crossing is an event
//! ([`super::dynamics::Event::CompressionLimit`], [`super::dynamics::Event::ReboundLimit`]).

use super::parameters::Parameters;

/// Which stop the body presses into, if any.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    /// Between the limits (or end stops off): no contact force.
    Free,
    /// Past `x_stroke_max`: pressing into the compression stop (the force pushes up).
    Compression,
    /// Past `x_stroke_min`: pressing into the rebound stop (the force pushes down).
    Rebound,
}

impl Contact {
    pub const ALL: [Self; 3] = [Self::Free, Self::Compression, Self::Rebound];
}

/// One of the two stroke limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// `x_stroke_max`, m.
    Compression,
    /// `x_stroke_min`, m.
    Rebound,
}

impl Limit {
    pub const ALL: [Self; 2] = [Self::Compression, Self::Rebound];

    /// Where the limit is, m.
    pub fn position(self, p: &Parameters) -> f64 {
        match self {
            Self::Compression => p.x_stroke_max,
            Self::Rebound => p.x_stroke_min,
        }
    }

    /// The contact on the far side of the limit.
    pub fn contact(self) -> Contact {
        match self {
            Self::Compression => Contact::Compression,
            Self::Rebound => Contact::Rebound,
        }
    }
}

/// The stroke limits that are kinks of the right-hand side: both with end stops,
/// none without.
pub fn stroke_limits(p: &Parameters) -> &'static [Limit] {
    if p.end_stops { &Limit::ALL } else { &[] }
}

/// The contact in force at `x` for a body moving in `direction` (`+1` down, `-1` up,
/// `0` at rest): exactly on a limit, the side the body is moving into (at rest on it:
/// free, the contact force would be zero anyway).
pub fn contact_at(p: &Parameters, x: f64, direction: f64) -> Contact {
    if !p.end_stops {
        Contact::Free
    } else if x > p.x_stroke_max || (x == p.x_stroke_max && direction > 0.0) {
        Contact::Compression
    } else if x < p.x_stroke_min || (x == p.x_stroke_min && direction < 0.0) {
        Contact::Rebound
    } else {
        Contact::Free
    }
}

/// The force of the stop in `contact` on the body at `(x, v)`, N, + up (like the
/// spring's), by the contact law continued past the limit: `k_stop (x - limit) +
/// c_stop v` for either stop (negative, pushing down, on the rebound side).
#[inline]
pub fn stop_force(p: &Parameters, contact: Contact, x: f64, v: f64) -> f64 {
    match contact {
        Contact::Free => 0.0,
        Contact::Compression => p.k_stop * (x - p.x_stroke_max) + p.c_stop * v,
        Contact::Rebound => p.k_stop * (x - p.x_stroke_min) + p.c_stop * v,
    }
}

/// `d F_stop / dx` and `d F_stop / dv` in `contact`.
pub fn stop_force_gradient(p: &Parameters, contact: Contact) -> (f64, f64) {
    match contact {
        Contact::Free => (0.0, 0.0),
        Contact::Compression | Contact::Rebound => (p.k_stop, p.c_stop),
    }
}

/// Elastic energy stored in the stop in `contact` at `x`, J (the spring part).
pub fn stop_potential(p: &Parameters, contact: Contact, x: f64) -> f64 {
    let delta = match contact {
        Contact::Free => return 0.0,
        Contact::Compression => x - p.x_stroke_max,
        Contact::Rebound => x - p.x_stroke_min,
    };
    0.5 * p.k_stop * delta * delta
}

/// The smallest distance left to either stroke limit over a motion that has covered
/// `(x_min, x_max)`, m: negative once a limit was passed (by as much). Computed with
/// or without end stops: without them it says how far a stop would have been passed.
pub fn stroke_margin(p: &Parameters, (x_min, x_max): (f64, f64)) -> f64 {
    (p.x_stroke_max - x_max).min(x_min - p.x_stroke_min)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_stops() -> Parameters {
        Parameters {
            end_stops: true,
            ..Parameters::default()
        }
    }

    #[test]
    fn the_stops_act_only_past_their_limits_and_push_back() {
        let p = with_stops();
        assert_eq!(contact_at(&p, 0.5, 1.0), Contact::Free);
        assert_eq!(contact_at(&p, p.x_stroke_max, 1.0), Contact::Compression);
        assert_eq!(contact_at(&p, p.x_stroke_max, -1.0), Contact::Free);
        assert_eq!(contact_at(&p, p.x_stroke_min, -1.0), Contact::Rebound);
        assert_eq!(contact_at(&p, p.x_stroke_min - 1e-3, 1.0), Contact::Rebound);
        let off = Parameters::default();
        assert_eq!(contact_at(&off, 5.0, 1.0), Contact::Free);
        assert!(stroke_limits(&off).is_empty() && stroke_limits(&p).len() == 2);
        // 1 mm into the compression stop, at rest: k_stop * 1e-3 up.
        let f = stop_force(&p, Contact::Compression, p.x_stroke_max + 1e-3, 0.0);
        assert!((f - p.k_stop * 1e-3).abs() < 1e-9 * f);
        // 1 mm into the rebound stop: the same force down.
        let f = stop_force(&p, Contact::Rebound, p.x_stroke_min - 1e-3, 0.0);
        assert!((f + p.k_stop * 1e-3).abs() < 1e-9 * f.abs());
        assert_eq!(stop_force(&p, Contact::Free, 9.0, 9.0), 0.0);
    }

    #[test]
    fn the_stroke_margin_is_the_distance_left_to_the_nearer_limit() {
        let p = Parameters::default();
        // 0.8 - 0.5 = 0.3 left below, -0.1 - (-0.3) = 0.2 left above.
        assert!((stroke_margin(&p, (-0.1, 0.5)) - 0.2).abs() < 1e-15);
        assert!((stroke_margin(&p, (0.0, 0.85)) + 0.05).abs() < 1e-15);
    }
}
