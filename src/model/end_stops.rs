//! Optional end stops: a compression limit `x_stroke_max` (the body bottoms out on the
//! base) and a rebound limit `x_stroke_min` (it tops out), off by default.
//!
//! Past a limit the body presses into a stop. The stop's law acts on the penetration
//! `delta` (how far past the limit `x` is) and its rate `delta'`; it is chosen by
//! `stop_law`:
//!
//! ```text
//!     1 Kelvin-Voigt:    F_law = k_stop delta + c_stop delta'
//!     2 Hunt-Crossley:   F_law = k_stop delta^n + c_stop delta^n delta'   (n = stop_exponent)
//!     F_stop = max(0, F_law),    + against the penetration,
//! ```
//!
//! and nothing before the limit. A contact can push, never pull: where the law would
//! pull (the body leaves faster than the stop springs back) the stop lets go and the
//! body flies free, although it is still past the limit. The stop takes hold again
//! where the law pushes again, or when the body comes back to the limit. The stops sit
//! on the base, so the contact force is passed to the base with the spring's and the
//! friction's (`F_base`).
//!
//! **Kelvin-Voigt** is linear: the contact's natural period `2 pi sqrt(m / k_stop)` and
//! damping ratio `zeta = c_stop / (2 sqrt(k_stop m))` follow from the parameters. Its
//! force steps at the entry from 0 to `c_stop v_in` (`v_in` the entry speed: 44 kN,
//! 31 g on the default 142.85 kg body, for the default stop hit at 2.2 m/s), so
//! `a_body` jumps by `c_stop v_in / m` there: the measured peak acceleration of a
//! damped stop includes that step, and `c_stop = 0` (an elastic stop) has none. The
//! body leaves the stop where `k_stop delta + c_stop delta' = 0`, before it is back at
//! the limit: the separation is an event; the force goes to zero continuously there.
//!
//! **Hunt-Crossley** scales the damper with the penetration, so the force starts from
//! 0 at the entry (no step in `a_body`) and is continuous throughout. `k_stop` is then in
//! N/m^n and `c_stop` in N.s/m^(n+1). To choose them: for an entry speed `v_in` and a
//! penetration `delta_max` the stop may take, `k_stop = (n + 1) m v_in^2 / (2
//! delta_max^(n+1))` (the elastic stop's energy balance; damping makes the penetration
//! a little smaller), and for a coefficient of restitution `e` near 1, `c_stop = 3
//! k_stop (1 - e) / (2 v_in)` (Hunt and Crossley's relation; Lankarani and Nikravesh's
//! `3 k_stop (1 - e^2) / (4 v_in)` is the same for `e` near 1). `n = 1.5` is Hertz's
//! exponent for a curved contact; `n = 1` is a linear spring with a damper that
//! vanishes at the entry. It lets go where `delta' < -k_stop / c_stop`.
//!
//! **Energy.** The stop's spring part `k_stop delta^n` stores the potential
//! `k_stop delta^(n+1) / (n + 1)` while the body is past the limit (the stop follows
//! the body as it recovers); the rest of the force, `F_stop - k_stop delta^n` (the
//! damper's, and after the stop lets go minus the spring's, so that nothing pulls),
//! does work on the body that is dissipated: `E_dissipated` counts it, and the
//! mechanical energy plus `E_dissipated` stays the initial energy.
//!
//! The limits and the separation are kinks of the right-hand side, like those of the
//! friction law: each segment between events integrates with the contact it starts
//! in, continued smoothly past the limit or separation it is heading for, and the
//! crossing is an event ([`super::dynamics::Event::CompressionLimit`],
//! [`super::dynamics::Event::ReboundLimit`], [`super::dynamics::Event::CompressionSeparation`],
//! [`super::dynamics::Event::ReboundSeparation`]).

use super::parameters::{Parameters, StopLaw};

/// Which stop the body presses into, if any, or which it is past without touching.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    /// Between the limits (or end stops off): no contact force.
    Free,
    /// Past `x_stroke_max`: pressing into the compression stop (the force pushes up).
    Compression,
    /// Past `x_stroke_min`: pressing into the rebound stop (the force pushes down).
    Rebound,
    /// Past `x_stroke_max`, leaving faster than the compression stop springs back:
    /// no force (the law would pull).
    LeavingCompression,
    /// The same past `x_stroke_min`.
    LeavingRebound,
}

impl Contact {
    pub const ALL: [Self; 5] = [
        Self::Free,
        Self::Compression,
        Self::Rebound,
        Self::LeavingCompression,
        Self::LeavingRebound,
    ];

    /// The limit the body is past, if any (pressing into its stop or not).
    pub fn limit(self) -> Option<Limit> {
        match self {
            Self::Free => None,
            Self::Compression | Self::LeavingCompression => Some(Limit::Compression),
            Self::Rebound | Self::LeavingRebound => Some(Limit::Rebound),
        }
    }

    /// Whether the stop pushes: the body presses into it.
    pub fn is_pressing(self) -> bool {
        matches!(self, Self::Compression | Self::Rebound)
    }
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

    /// The contact of a body past the limit that presses into its stop.
    pub fn contact(self) -> Contact {
        match self {
            Self::Compression => Contact::Compression,
            Self::Rebound => Contact::Rebound,
        }
    }

    /// The contact of a body past the limit that has let go of its stop.
    pub fn leaving(self) -> Contact {
        match self {
            Self::Compression => Contact::LeavingCompression,
            Self::Rebound => Contact::LeavingRebound,
        }
    }

    /// `+1` for the compression limit (the penetration grows with `x`), `-1` for the
    /// rebound limit.
    pub fn sense(self) -> f64 {
        match self {
            Self::Compression => 1.0,
            Self::Rebound => -1.0,
        }
    }

    /// The penetration `delta` at `x`, m: how far past the limit (negative before it).
    #[inline]
    pub fn penetration(self, p: &Parameters, x: f64) -> f64 {
        self.sense() * (x - self.position(p))
    }
}

/// The stroke limits that are kinks of the right-hand side: both with end stops,
/// none without.
pub fn stroke_limits(p: &Parameters) -> &'static [Limit] {
    if p.end_stops { &Limit::ALL } else { &[] }
}

/// The stroke limits at which the stop can let go of the body: those of a damped
/// stop (with `c_stop = 0` the law never pulls, and the body leaves at the limit).
pub fn separating_limits(p: &Parameters) -> &'static [Limit] {
    if p.c_stop > 0.0 {
        stroke_limits(p)
    } else {
        &[]
    }
}

/// `delta^n` of the law for a penetration `delta`: `delta` for Kelvin-Voigt (linear
/// even past the limit, so a segment continues smoothly), `max(delta, 0)^n` for
/// Hunt-Crossley (continuous with its first derivative at the limit for `n >= 1`).
#[inline]
fn law_power(p: &Parameters, delta: f64) -> f64 {
    match p.stop_law {
        StopLaw::KelvinVoigt => delta,
        StopLaw::HuntCrossley => delta.max(0.0).powf(p.stop_exponent),
    }
}

/// `d (delta^n) / d delta`, as [`law_power`] has it.
#[inline]
fn law_power_slope(p: &Parameters, delta: f64) -> f64 {
    match p.stop_law {
        StopLaw::KelvinVoigt => 1.0,
        StopLaw::HuntCrossley => {
            let n = p.stop_exponent;
            if delta > 0.0 {
                n * delta.powf(n - 1.0)
            } else {
                0.0
            }
        }
    }
}

/// The contact law at penetration `delta` and rate `rate`, N, against the
/// penetration, before it is kept from pulling: negative where it would pull.
#[inline]
pub fn law_force(p: &Parameters, delta: f64, rate: f64) -> f64 {
    match p.stop_law {
        // As k delta + c delta', to the bit.
        StopLaw::KelvinVoigt => p.k_stop * delta + p.c_stop * rate,
        StopLaw::HuntCrossley => law_power(p, delta) * (p.k_stop + p.c_stop * rate),
    }
}

/// The spring part of the law, `k_stop delta^n`, N (against the penetration).
#[inline]
fn elastic_force(p: &Parameters, delta: f64) -> f64 {
    p.k_stop * law_power(p, delta)
}

/// How fast the stop springs back with nothing on it at penetration `delta`, m/s:
/// `k_stop delta / c_stop` (Kelvin-Voigt), `k_stop / c_stop` (Hunt-Crossley). `None`
/// for an undamped stop, which springs back at once.
#[inline]
fn recovery_speed(p: &Parameters, delta: f64) -> Option<f64> {
    (p.c_stop > 0.0).then(|| match p.stop_law {
        StopLaw::KelvinVoigt => p.k_stop * delta / p.c_stop,
        StopLaw::HuntCrossley => p.k_stop / p.c_stop,
    })
}

/// The separation function of the stop at `limit` for a body at `(x, v)`, m/s:
/// `delta' + ` the stop's recovery speed, positive while the law pushes (the body
/// leaves slower than the stop springs back, or presses in) and zero where the stop
/// lets go or takes hold again; it has the sign of the law for `delta > 0`. `None`
/// for an undamped stop, which never lets go before the limit.
#[inline]
pub fn separation_function(p: &Parameters, limit: Limit, x: f64, v: f64) -> Option<f64> {
    recovery_speed(p, limit.penetration(p, x)).map(|speed| limit.sense() * v + speed)
}

/// The velocity at which the separation function of `limit` is zero at `x` (the
/// state of a separation made exact). `None` for an undamped stop.
pub fn separation_velocity(p: &Parameters, limit: Limit, x: f64) -> Option<f64> {
    recovery_speed(p, limit.penetration(p, x)).map(|speed| -limit.sense() * speed)
}

/// The contact in force at `(x, v)` for a body moving in `direction` (`+1` down, `-1`
/// up, `0` at rest), with relative acceleration `acceleration()` while no stop acts.
/// Past a limit (exactly on it: moving into it; at rest on it: free), pressing where
/// the separation function is positive and leaving where it is negative; where it is
/// exactly zero (at a separation or a renewed hold), the side it moves into, which
/// the acceleration decides (the stop's force is zero there on either side).
pub fn contact_at(
    p: &Parameters,
    x: f64,
    v: f64,
    direction: f64,
    acceleration: impl FnOnce() -> f64,
) -> Contact {
    if !p.end_stops {
        return Contact::Free;
    }
    let limit = if x > p.x_stroke_max || (x == p.x_stroke_max && direction > 0.0) {
        Limit::Compression
    } else if x < p.x_stroke_min || (x == p.x_stroke_min && direction < 0.0) {
        Limit::Rebound
    } else {
        return Contact::Free;
    };
    let Some(s) = separation_function(p, limit, x, v) else {
        return limit.contact();
    };
    let pressing = if s != 0.0 {
        s > 0.0
    } else {
        // ds/dt = sense a + d(recovery speed)/dt.
        let rate = limit.sense() * acceleration()
            + match p.stop_law {
                StopLaw::KelvinVoigt => p.k_stop / p.c_stop * limit.sense() * v,
                StopLaw::HuntCrossley => 0.0,
            };
        rate > 0.0
    };
    if pressing {
        limit.contact()
    } else {
        limit.leaving()
    }
}

/// The contact of a body at rest at `x` (pressing past a limit, where a stop with
/// `k_stop > 0` pushes it back).
pub fn contact_at_rest(p: &Parameters, x: f64) -> Contact {
    contact_at(p, x, 0.0, 0.0, || 0.0)
}

/// The force of the stop in `contact` on the body at `(x, v)`, N, + up (like the
/// spring's), by the contact law continued past the limit and past the separation
/// (a segment's right-hand side stays smooth up to its events): the law for the stop
/// the body presses into (negative, pushing down, on the rebound side), 0 otherwise.
#[inline]
pub fn stop_force(p: &Parameters, contact: Contact, x: f64, v: f64) -> f64 {
    match contact {
        Contact::Compression => law_force(p, x - p.x_stroke_max, v),
        Contact::Rebound => -law_force(p, p.x_stroke_min - x, -v),
        _ => 0.0,
    }
}

/// The stop's force that is not its spring's, N, + up: `F_stop - k_stop delta^n`
/// (+ up for compression), the damper's share while pressing and minus the spring's
/// once the stop has let go. Its power `F * v` is dissipated.
#[inline]
pub fn stop_damper_force(p: &Parameters, contact: Contact, x: f64, v: f64) -> f64 {
    let Some(limit) = contact.limit() else {
        return 0.0;
    };
    let spring = limit.sense() * elastic_force(p, limit.penetration(p, x));
    stop_force(p, contact, x, v) - spring
}

/// Signs of `d F_stop / dx` and `d F_stop / dv` in `contact`, as coefficients: `(k_stop,
/// c_stop)` pressing (the partial derivatives are these times non-negative factors),
/// `(0, 0)` otherwise. Enough to tell whether the stop can make `a_body` turn.
pub fn stop_force_gradient(p: &Parameters, contact: Contact) -> (f64, f64) {
    if contact.is_pressing() {
        (p.k_stop, p.c_stop)
    } else {
        (0.0, 0.0)
    }
}

/// `d F_stop / dx` and `d F_stop / dv` in `contact` at `(x, v)`.
#[inline]
pub fn stop_force_gradient_at(p: &Parameters, contact: Contact, x: f64, v: f64) -> (f64, f64) {
    match contact.limit() {
        Some(limit) if contact.is_pressing() => {
            let delta = limit.penetration(p, x);
            let rate = limit.sense() * v;
            // F = sense * law(delta, rate), d delta/dx = sense, d rate/dv = sense.
            match p.stop_law {
                StopLaw::KelvinVoigt => (p.k_stop, p.c_stop),
                StopLaw::HuntCrossley => (
                    law_power_slope(p, delta) * (p.k_stop + p.c_stop * rate),
                    p.c_stop * law_power(p, delta),
                ),
            }
        }
        _ => (0.0, 0.0),
    }
}

/// `d / dx` and `d / dv` of [`stop_damper_force`].
pub fn stop_damper_gradient_at(p: &Parameters, contact: Contact, x: f64, v: f64) -> (f64, f64) {
    let Some(limit) = contact.limit() else {
        return (0.0, 0.0);
    };
    let (dx, dv) = stop_force_gradient_at(p, contact, x, v);
    let spring_dx = p.k_stop * law_power_slope(p, limit.penetration(p, x));
    (dx - spring_dx, dv)
}

/// Elastic energy stored in a stop at `x`, J: `k_stop delta^(n+1) / (n + 1)` past a
/// limit (`n = 1` for Kelvin-Voigt), whether the stop presses or has let go (it
/// follows the body back), 0 between the limits.
pub fn stop_potential(p: &Parameters, x: f64) -> f64 {
    if !p.end_stops {
        return 0.0;
    }
    let delta = if x > p.x_stroke_max {
        x - p.x_stroke_max
    } else if x < p.x_stroke_min {
        p.x_stroke_min - x
    } else {
        return 0.0;
    };
    match p.stop_law {
        StopLaw::KelvinVoigt => 0.5 * p.k_stop * delta * delta,
        StopLaw::HuntCrossley => {
            let n = p.stop_exponent;
            p.k_stop * delta.powf(n + 1.0) / (n + 1.0)
        }
    }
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

    fn hunt_crossley() -> Parameters {
        Parameters {
            stop_law: StopLaw::HuntCrossley,
            ..with_stops()
        }
    }

    #[test]
    fn the_stops_act_only_past_their_limits_and_push_back() {
        let p = with_stops();
        let at = |x: f64, v: f64| contact_at(&p, x, v, v.signum(), || 0.0);
        assert_eq!(at(0.5, 1.0), Contact::Free);
        assert_eq!(at(p.x_stroke_max, 1.0), Contact::Compression);
        assert_eq!(at(p.x_stroke_max, -1.0), Contact::Free);
        assert_eq!(at(p.x_stroke_min, -1.0), Contact::Rebound);
        assert_eq!(contact_at_rest(&p, p.x_stroke_min - 1e-3), Contact::Rebound);
        let off = Parameters::default();
        assert_eq!(contact_at_rest(&off, 5.0), Contact::Free);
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
    fn a_stop_lets_go_of_a_body_that_leaves_faster_than_it_springs_back() {
        // Kelvin-Voigt, 1 mm in: the stop springs back at k delta / c = 1e7 * 1e-3 /
        // 2e4 = 0.5 m/s. Leaving at 0.4 m/s it still pushes (1e4 - 8e3 = 2 kN); at
        // 0.6 m/s the law would pull (-2 kN), so the body has left it: no force.
        let p = with_stops();
        let x = p.x_stroke_max + 1e-3;
        let contact = |v: f64| contact_at(&p, x, v, -1.0, || 0.0);
        assert_eq!(contact(-0.4), Contact::Compression);
        assert!((stop_force(&p, Contact::Compression, x, -0.4) - 2e3).abs() < 1e-6);
        assert_eq!(contact(-0.6), Contact::LeavingCompression);
        assert_eq!(stop_force(&p, Contact::LeavingCompression, x, -0.6), 0.0);
        let s = separation_function(&p, Limit::Compression, x, -0.6).unwrap();
        assert!((s + 0.1).abs() < 1e-12, "{s}");
        assert!((separation_velocity(&p, Limit::Compression, x).unwrap() + 0.5).abs() < 1e-12);
        // Exactly at the separation the acceleration decides: the law's rate is
        // a + (k / c) v; leaving at 0.5 m/s, a must exceed 250 m/s2 down for the stop
        // to take hold again.
        let v = separation_velocity(&p, Limit::Compression, x).unwrap();
        assert_eq!(separation_function(&p, Limit::Compression, x, v), Some(0.0));
        assert_eq!(
            contact_at(&p, x, v, -1.0, || 200.0),
            Contact::LeavingCompression
        );
        assert_eq!(contact_at(&p, x, v, -1.0, || 300.0), Contact::Compression);
        // The rebound stop mirrors it: 1 mm above x_stroke_min, moving down at 0.6 m/s.
        let x = p.x_stroke_min - 1e-3;
        assert_eq!(contact_at(&p, x, 0.6, 1.0, || 0.0), Contact::LeavingRebound);
        assert_eq!(contact_at(&p, x, 0.4, 1.0, || 0.0), Contact::Rebound);
        assert!((stop_force(&p, Contact::Rebound, x, 0.4) + 2e3).abs() < 1e-6);
        // An elastic stop never lets go before the limit.
        let elastic = Parameters { c_stop: 0.0, ..p };
        assert_eq!(contact_at(&elastic, x, 50.0, 1.0, || 0.0), Contact::Rebound);
        assert!(separating_limits(&elastic).is_empty());
    }

    #[test]
    fn hunt_crossley_starts_from_zero_and_lets_go_below_minus_k_over_c() {
        let p = hunt_crossley();
        // At the entry the force is 0 whatever the speed (Kelvin-Voigt: c v).
        let x = p.x_stroke_max;
        assert_eq!(contact_at(&p, x, 3.0, 1.0, || 0.0), Contact::Compression);
        assert_eq!(stop_force(&p, Contact::Compression, x, 3.0), 0.0);
        assert_eq!(
            stop_force(&with_stops(), Contact::Compression, x, 3.0),
            3.0 * p.c_stop
        );
        // 4 mm in at 1 m/s: delta^1.5 (k + c v) = 2.53e-4 * (1e7 + 2e4) N.
        let delta: f64 = 4e-3;
        let f = stop_force(&p, Contact::Compression, x + delta, 1.0);
        assert!((f - delta.powf(1.5) * (1e7 + 2e4)).abs() < 1e-9 * f);
        // It lets go where delta' < -k / c = -500 m/s.
        assert_eq!(
            contact_at(&p, x + delta, -499.0, -1.0, || 0.0),
            Contact::Compression
        );
        assert_eq!(
            contact_at(&p, x + delta, -501.0, -1.0, || 0.0),
            Contact::LeavingCompression
        );
    }

    #[test]
    fn the_gradients_are_those_of_the_forces() {
        // Central differences (step 1e-7 m, 1e-6 m/s; error ~1e-8 relative) of the
        // force and of its part other than the spring's, on both stops and laws,
        // pressing and let go.
        for p in [with_stops(), hunt_crossley()] {
            let cases = [
                (Contact::Compression, p.x_stroke_max + 2e-3, 1.5),
                (Contact::Compression, p.x_stroke_max + 2e-3, -0.2),
                (Contact::Rebound, p.x_stroke_min - 3e-3, -1.0),
                (Contact::LeavingCompression, p.x_stroke_max + 1e-3, -2.0),
                (Contact::LeavingRebound, p.x_stroke_min - 1e-3, 2.0),
            ];
            for (contact, x, v) in cases {
                let (hx, hv) = (1e-7, 1e-6);
                let check = |f: &dyn Fn(f64, f64) -> f64, (gx, gv): (f64, f64)| {
                    let nx = (f(x + hx, v) - f(x - hx, v)) / (2.0 * hx);
                    let nv = (f(x, v + hv) - f(x, v - hv)) / (2.0 * hv);
                    let scale = gx.abs().max(1.0);
                    assert!((gx - nx).abs() < 1e-6 * scale, "{contact:?}: {gx} vs {nx}");
                    let scale = gv.abs().max(1.0);
                    assert!((gv - nv).abs() < 1e-6 * scale, "{contact:?}: {gv} vs {nv}");
                };
                check(
                    &|x, v| stop_force(&p, contact, x, v),
                    stop_force_gradient_at(&p, contact, x, v),
                );
                check(
                    &|x, v| stop_damper_force(&p, contact, x, v),
                    stop_damper_gradient_at(&p, contact, x, v),
                );
            }
        }
    }

    #[test]
    fn the_stop_potential_is_the_work_of_its_spring() {
        // d/dx of k delta^(n+1) / (n + 1) is k delta^n: central difference, 1e-8 rel.
        for p in [with_stops(), hunt_crossley()] {
            let x = p.x_stroke_max + 5e-3;
            let h = 1e-7;
            let slope = (stop_potential(&p, x + h) - stop_potential(&p, x - h)) / (2.0 * h);
            let spring = stop_force(&p, Contact::Compression, x, 0.0);
            assert!(
                (slope - spring).abs() < 1e-6 * spring,
                "{slope} vs {spring}"
            );
            assert_eq!(
                stop_potential(&p, 0.5 * (p.x_stroke_max + p.x_stroke_min)),
                0.0
            );
        }
    }

    #[test]
    fn the_stroke_margin_is_the_distance_left_to_the_nearer_limit() {
        let p = Parameters::default();
        // 0.8 - 0.5 = 0.3 left below, -0.1 - (-0.3) = 0.2 left above.
        assert!((stroke_margin(&p, (-0.1, 0.5)) - 0.2).abs() < 1e-15);
        assert!((stroke_margin(&p, (0.0, 0.85)) + 0.05).abs() < 1e-15);
    }
}
