//! Event indicators: the event functions of [`super::dynamics`] as a Model Exchange
//! importer sees them, relative to a frozen discrete state, and the rules that
//! change that state.
//!
//! Each indicator is **positive while the discrete state is valid** and crosses zero
//! where it stops being valid. Each carries a small margin, so that it is strictly
//! positive right after the switch it causes (FMI requires an indicator to leave zero
//! after its event) and so that a switch is only made once the body is really past
//! the threshold. The margins are the hysteresis of the mode logic:
//!
//! | # | indicator | while | zero where |
//! |---|---|---|---|
//! | 0 | `s v + VELOCITY_MARGIN` (m/s) | sliding in direction `s` | the velocity has reversed by the margin: a stop |
//! | 1 | `(f(x) - abs(F_applied)) / (m g) + FORCE_MARGIN` | stuck | the force needed to hold the body exceeds the friction level by `FORCE_MARGIN m g`: breakaway |
//! | 2 | `sigma (x - 0) + POSITION_MARGIN` (m) | variable friction | the body is past the kink at `x = 0` by the margin (`sigma` = +1 on the ramp side, -1 below) |
//! | 3 | `sigma (x - x_star) + POSITION_MARGIN` (m) | variable friction | the same for the kink at `x_star` (`sigma` = +1 beyond it) |
//! | 4 | `sigma j / JERK_SCALE + JERK_MARGIN` | sliding | the jerk `j` has changed sign: an extreme of `a_body` and `F_base` (`sigma` = the jerk's sign so far) |
//! | 5 | `sigma (x - x_stroke_max) + POSITION_MARGIN` (m) | end stops | the body is past the compression limit by the margin (`sigma` = +1 past it) |
//! | 6 | `sigma (x - x_stroke_min) + POSITION_MARGIN` (m) | end stops | the same for the rebound limit (`sigma` = -1 past it) |
//! | 7 | distance inside the valid range `+ POSITION_MARGIN` (m) | in the valid range so far, with a bounded one | the motion leaves the range where the restoring-force characteristic is valid |
//! | 8 | `sigma s + VELOCITY_MARGIN` (m/s) | past a limit, with a damped stop | the stop's separation function `s` ([`separation_function`]: the penetration's rate plus the stop's recovery speed, of the sign of its law) has changed sign: the stop lets go (`sigma` = +1 pressing) or takes hold again (`sigma` = -1 let go) |
//!
//! An indicator that does not apply in the current state (the stop while stuck, the
//! kinks with constant friction, the limits without end stops, the valid range once
//! left, the separation between the limits or with `c_stop = 0`) is the constant 1. Leaving the valid range changes no equation: its event
//! only records when (the outputs `in_valid_range`, `t_left_valid_range`).
//!
//! **No chattering.** A switch needs its own indicator past its margin, and after
//! every switch every indicator is at least its margin away from zero: a stop leaves
//! the body at rest (stuck: the breakaway indicator is `>= FORCE_MARGIN`) or sliding
//! back with `v = 0` and the net force pushing it along (`s a >= FORCE_MARGIN g`), and a
//! breakaway leaves it with `v = 0` and the same push. So no switch can be undone at
//! the instant it is made; every switch is followed by motion or rest that takes a
//! finite time to reach the next threshold. This is the mode logic of the Modelica
//! friction elements (forward, stuck, backward; a start phase until `v` leaves 0),
//! with the thresholds as margins.

use super::dynamics::{self, Mode, Piece, STATE_LEN, State, V, X, piece_at, segment_jerk};
use super::end_stops::{Limit, separation_function, stroke_limits};
use super::friction::{FrictionPiece, KinkSite, friction_kinks, friction_level};
use super::parameters::Parameters;
use super::spring::valid_displacements;

/// Number of event indicators (fixed: indicators that do not apply are constant).
pub const EVENT_INDICATORS: usize = 9;

/// Hysteresis of the stop, m/s.
pub const VELOCITY_MARGIN: f64 = 1e-9;
/// Hysteresis of breakaway, as a fraction of the weight `m g`.
pub const FORCE_MARGIN: f64 = 1e-9;
/// Hysteresis of the friction-law kinks, m.
pub const POSITION_MARGIN: f64 = 1e-10;
/// Jerk of order 1 in the indicator, m/s3 (a stop of the default impact brings the
/// acceleration from 0 to ~40 m/s2 in ~0.1 s).
pub const JERK_SCALE: f64 = 1e3;
/// Hysteresis of the jerk's sign change, in units of `JERK_SCALE`.
pub const JERK_MARGIN: f64 = 1e-9;

/// What the indicators are relative to: the friction mode, the piece of the
/// right-hand side (friction law and end stop), the sign the jerk had so far, and
/// whether the motion is still in the valid range. Frozen in continuous time, changed
/// only by [`update`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteState {
    pub mode: Mode,
    pub piece: Piece,
    /// `+1` or `-1`.
    pub jerk_sign: f64,
    /// The motion has not left the range where the restoring-force characteristic is
    /// valid ([`valid_displacements`]).
    pub in_valid_range: bool,
}

/// Whether `x` lies in the range where the restoring-force characteristic is valid.
pub fn is_in_valid_range(p: &Parameters, x: f64) -> bool {
    let (lo, hi) = valid_displacements(p);
    lo <= x && x <= hi
}

impl DiscreteState {
    /// The discrete state of a body at `y` (mode by the stick and breakaway rules,
    /// the piece it is in or moving into, the sign its jerk is taking).
    pub fn of(p: &Parameters, a_base: f64, y: &State) -> Self {
        let mode = Mode::of_motion(p, y[X], y[V], a_base);
        Self::with_mode(p, mode, a_base, y)
    }

    /// The discrete state of a body at `y` in `mode` (the piece it is in or moving
    /// into, the sign its jerk is taking).
    pub fn with_mode(p: &Parameters, mode: Mode, a_base: f64, y: &State) -> Self {
        let piece = piece_at(p, mode, a_base, y);
        Self {
            mode,
            piece,
            jerk_sign: jerk_sign(p, mode, piece, a_base, y),
            in_valid_range: is_in_valid_range(p, y[X]),
        }
    }
}

/// The sign the jerk takes from `y` on: its own sign, or where it is exactly zero (at
/// the start of a slide, `j ~ v = 0`) the sign it has a moment later along the motion.
fn jerk_sign(p: &Parameters, mode: Mode, piece: Piece, a_base: f64, y: &State) -> f64 {
    let j = segment_jerk(p, mode, piece, a_base, y);
    if j != 0.0 {
        return j.signum();
    }
    let dy = dynamics::segment_derivatives(p, mode, piece, a_base, y);
    let dt = 1e-6;
    let mut ahead = *y;
    for i in 0..STATE_LEN {
        ahead[i] += dt * dy[i];
    }
    let later = segment_jerk(p, mode, piece, a_base, &ahead);
    if later < 0.0 { -1.0 } else { 1.0 }
}

/// The event indicators at state `y` (see the module documentation for the table).
pub fn event_indicators(
    p: &Parameters,
    d: &DiscreteState,
    a_base: f64,
    y: &State,
) -> [f64; EVENT_INDICATORS] {
    let mut z = [1.0; EVENT_INDICATORS];
    let (x, v) = (y[X], y[V]);
    match d.mode {
        Mode::Stuck => {
            let applied = dynamics::applied_force(p, x, 0.0, a_base);
            z[1] = (friction_level(p, x) - applied.abs()) / (p.m * p.g) + FORCE_MARGIN;
        }
        sliding => {
            z[0] = sliding.direction() * v + VELOCITY_MARGIN;
            let j = segment_jerk(p, d.mode, d.piece, a_base, y);
            z[4] = d.jerk_sign * j / JERK_SCALE + JERK_MARGIN;
        }
    }
    for &site in friction_kinks(p) {
        let (index, beyond) = match site {
            KinkSite::RampStart => (2, d.piece.friction != FrictionPiece::Zero),
            KinkSite::RampEnd => (3, d.piece.friction == FrictionPiece::Saturated),
        };
        let sigma = if beyond { 1.0 } else { -1.0 };
        z[index] = sigma * (x - site.position(p)) + POSITION_MARGIN;
    }
    for &limit in stroke_limits(p) {
        let (index, sigma) = match limit {
            Limit::Compression => (5, 1.0),
            Limit::Rebound => (6, -1.0),
        };
        // sigma (x - limit) is the penetration; positive past the limit.
        let inside = if d.piece.contact.limit() == Some(limit) {
            1.0
        } else {
            -1.0
        };
        z[index] = inside * sigma * (x - limit.position(p)) + POSITION_MARGIN;
    }
    if let Some(limit) = d.piece.contact.limit()
        && let Some(s) = separation_function(p, limit, x, v)
    {
        let sigma = if d.piece.contact.is_pressing() {
            1.0
        } else {
            -1.0
        };
        z[8] = sigma * s + VELOCITY_MARGIN;
    }
    let (lo, hi) = valid_displacements(p);
    if d.in_valid_range && (lo.is_finite() || hi.is_finite()) {
        z[7] = (x - lo).min(hi - x) + POSITION_MARGIN;
    }
    z
}

/// What [`update`] did at an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Update {
    /// The body came to a stop (`v` was set to exactly 0).
    pub stopped: bool,
    /// The friction mode changed (sticking, turning back, breakaway).
    pub mode_changed: bool,
    /// The friction law's piece changed (a kink was crossed).
    pub piece_changed: bool,
    /// The jerk changed sign: `a_body` and `F_base` have an extreme here.
    pub extremum: bool,
    /// The motion left the valid range of the restoring-force characteristic.
    pub left_valid_range: bool,
}

/// The event update: decides the new discrete state from the state it is handed, with
/// the same stick and breakaway rules as the co-simulation ([`Mode::at_rest`],
/// [`friction_piece`]). A switch is made only where its own indicator says the
/// threshold is passed (its value without the margin is `< 0`, or `<= 0`); a call
/// where none is, as importers make with stale indicators, changes nothing. May set
/// `v` to exactly 0 (a stop).
pub fn update(p: &Parameters, d: &mut DiscreteState, a_base: f64, y: &mut State) -> Update {
    let mut u = Update::default();
    let before = *d;
    match d.mode {
        Mode::Stuck => {
            let applied = dynamics::applied_force(p, y[X], 0.0, a_base);
            if applied.abs() > friction_level(p, y[X]) {
                // Breakaway, the way the net force pushes; v stays 0.
                *d = DiscreteState::with_mode(p, Mode::at_rest(p, y[X], a_base), a_base, y);
            } else {
                // A stuck body does not move, but an importer may set its state: keep
                // the kink indicators relative to where it is.
                d.piece = piece_at(p, Mode::Stuck, a_base, y);
            }
        }
        sliding => {
            if sliding.direction() * y[V] < 0.0 {
                u.stopped = true;
                y[V] = 0.0;
                *d = DiscreteState::with_mode(p, Mode::at_rest(p, y[X], a_base), a_base, y);
            } else {
                let piece = piece_at(p, sliding, a_base, y);
                if piece != d.piece {
                    *d = DiscreteState::with_mode(p, sliding, a_base, y);
                } else if d.jerk_sign * segment_jerk(p, d.mode, d.piece, a_base, y) < 0.0 {
                    d.jerk_sign = -d.jerk_sign;
                    u.extremum = true;
                }
            }
        }
    }
    if before.in_valid_range && !is_in_valid_range(p, y[X]) {
        d.in_valid_range = false;
    } else {
        d.in_valid_range = before.in_valid_range;
    }
    u.mode_changed = d.mode != before.mode;
    u.piece_changed = d.piece != before.piece;
    u.left_valid_range = before.in_valid_range && !d.in_valid_range;
    u
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::FrictionModel;
    use crate::model::end_stops::Contact;

    #[test]
    fn indicators_are_positive_in_a_valid_state_and_after_each_switch() {
        let p = Parameters::default();
        // Sliding down on the ramp at 2 m/s.
        let mut y = [0.2, 2.0, 0.0];
        let mut d = DiscreteState::of(&p, 0.0, &y);
        assert_eq!(
            (d.mode, d.piece.friction),
            (Mode::SlidingDown, FrictionPiece::Ramp)
        );
        assert!(event_indicators(&p, &d, 0.0, &y).iter().all(|&z| z > 0.0));
        // Past x_star by 1 um: indicator 3 negative; the update moves to the
        // saturated piece and every indicator is positive again.
        y[X] = p.x_star + 1e-6;
        assert!(event_indicators(&p, &d, 0.0, &y)[3] < 0.0);
        let u = update(&p, &mut d, 0.0, &mut y);
        assert!(u.piece_changed && !u.mode_changed);
        assert_eq!(d.piece.friction, FrictionPiece::Saturated);
        assert!(event_indicators(&p, &d, 0.0, &y).iter().all(|&z| z > 0.0));
        // A stop with the velocity just reversed: v is set to 0 exactly; at 0.7 m
        // the spring's push beats the friction, so the body turns back.
        y = [0.7, -1e-12, 0.0];
        let u = update(&p, &mut d, 0.0, &mut y);
        assert!(u.stopped && u.mode_changed);
        assert_eq!(y[V], 0.0);
        assert_eq!(d.mode, Mode::SlidingUp);
        assert!(event_indicators(&p, &d, 0.0, &y).iter().all(|&z| z > 0.0));
    }

    #[test]
    fn a_call_with_nothing_crossed_changes_nothing() {
        let p = Parameters::default();
        for y0 in [[0.2, 2.0, 0.0], [0.5, -1.0, 3.0], [-0.05, -0.5, 1.0]] {
            let mut y = y0;
            let mut d = DiscreteState::of(&p, 0.0, &y);
            let d0 = d;
            assert_eq!(update(&p, &mut d, 0.0, &mut y), Update::default());
            assert_eq!((d, y), (d0, y0));
        }
    }

    #[test]
    fn stuck_body_breaks_away_only_past_the_friction_level() {
        let p = Parameters {
            friction_model: FrictionModel::Constant,
            ..Parameters::default()
        };
        let mut y = [0.0, 0.0, 0.0];
        let mut d = DiscreteState::of(&p, 0.0, &y);
        assert_eq!(d.mode, Mode::Stuck);
        // The base accelerating up at a: the body needs m (g - a) - R(0) ~ -m a held.
        let threshold = 0.5 * p.b0 / p.m;
        let z = event_indicators(&p, &d, -0.99 * threshold, &y);
        assert!(z[1] > 0.0);
        assert_eq!(
            update(&p, &mut d, -0.99 * threshold, &mut y),
            Update::default()
        );
        let z = event_indicators(&p, &d, -1.01 * threshold, &y);
        assert!(z[1] < 0.0);
        let u = update(&p, &mut d, -1.01 * threshold, &mut y);
        assert!(u.mode_changed && !u.stopped);
        assert_eq!(d.mode, Mode::SlidingDown);
        // Right after breakaway: v = 0, the stop indicator at its margin, and the net
        // force pushes the body along its direction.
        let z = event_indicators(&p, &d, -1.01 * threshold, &y);
        assert!(z.iter().all(|&z| z > 0.0), "{z:?}");
        let a = dynamics::derivatives(&p, d.mode, -1.01 * threshold, &y)[V];
        assert!(a > 0.0);
    }

    #[test]
    fn the_stop_lets_go_and_takes_hold_again_at_indicator_8() {
        // Kelvin-Voigt defaults, 1 mm into the compression stop: it springs back at
        // k delta / c = 0.5 m/s. Leaving at 0.4 m/s the body presses (indicator 8 =
        // 0.1 m/s + margin); at 0.6 m/s it is negative, the update lets go, and every
        // indicator is positive again (indicator 8 = 0.1 m/s + margin, the limit's
        // still counts the body as past it).
        let p = Parameters {
            end_stops: true,
            ..Parameters::default()
        };
        let mut y = [p.x_stroke_max + 1e-3, -0.4, 0.0];
        let mut d = DiscreteState::of(&p, 0.0, &y);
        assert_eq!(d.piece.contact, Contact::Compression);
        let z = event_indicators(&p, &d, 0.0, &y);
        assert!((z[8] - 0.1).abs() < 1e-8, "{z:?}");
        y[V] = -0.6;
        assert!(event_indicators(&p, &d, 0.0, &y)[8] < 0.0);
        let u = update(&p, &mut d, 0.0, &mut y);
        assert!(u.piece_changed && !u.mode_changed && !u.stopped);
        assert_eq!(d.piece.contact, Contact::LeavingCompression);
        let z = event_indicators(&p, &d, 0.0, &y);
        assert!(z.iter().all(|&z| z > 0.0), "{z:?}");
        assert!((z[8] - 0.1).abs() < 1e-8 && z[5] > 0.0, "{z:?}");
        // Slowed down to 0.4 m/s, still past the limit: the stop takes hold again.
        y[V] = -0.4;
        assert!(event_indicators(&p, &d, 0.0, &y)[8] < 0.0);
        update(&p, &mut d, 0.0, &mut y);
        assert_eq!(d.piece.contact, Contact::Compression);
        // An elastic stop never lets go: indicator 8 does not apply.
        let elastic = Parameters { c_stop: 0.0, ..p };
        let d = DiscreteState::of(&elastic, 0.0, &y);
        assert_eq!(
            event_indicators(&elastic, &d, 0.0, &[y[X], -50.0, 0.0])[8],
            1.0
        );
    }
}
