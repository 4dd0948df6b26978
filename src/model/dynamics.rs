//! Equation of motion, friction modes and event functions (SPEC section 1).
//!
//! While sliding, `M*x'' = m*g - m*a_drive - R(x) - c_v*v - sign(v)*f(x)`, where
//! `a_drive` is the base's acceleration while the body is held and `M` the moving
//! mass: `a_base` and `m` against a prescribed base, the centre of mass's acceleration
//! and the reduced mass against a free base mass (see [`super::coupling`]). Friction is
//! classical Coulomb: when the body comes to rest and the other forces are within the
//! friction level it sticks, and it breaks away when they exceed it. Every switch is
//! an event: the right-hand side for each mode is smooth, so the integrator can
//! integrate each mode separately and restart at the switch.

use super::coupling::{base_acceleration, moving_mass};
use super::end_stops::{
    Contact, Limit, contact_at, contact_at_rest, separation_function, separation_velocity,
    stop_damper_force, stop_damper_gradient_at, stop_force, stop_force_gradient_at, stop_potential,
};
use super::friction::{
    FrictionPiece, KinkSite, friction_level, friction_piece, piece_friction_level,
    piece_friction_slope,
};
use super::parameters::{FrictionModel, Parameters};
use super::spring::{restoring_force, restoring_stiffness, spring_potential};
use nalgebra::RowVector3;

/// Number of integrated state components: displacement, velocity, dissipated energy.
pub const STATE_LEN: usize = 3;
/// The integrated state `[x, v, E_dissipated]`.
pub type State = [f64; STATE_LEN];
/// Index of the displacement `x`, m, + down.
pub const X: usize = 0;
/// Index of the velocity `v`, m/s.
pub const V: usize = 1;
/// Index of the work done by friction and damper since the start, J.
pub const DISSIPATED: usize = 2;

/// Friction mode: the direction the body slides in, or held by static friction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// `v > 0`: friction acts upward with level `f(x)`.
    SlidingDown,
    /// `v < 0`: friction acts downward with level `f(x)`.
    SlidingUp,
    /// `v = 0` held by static friction; the friction force balances the others.
    Stuck,
}

impl Mode {
    /// `+1` sliding down, `-1` sliding up, `0` stuck: the `sign(v)` of the equation of motion.
    pub fn direction(self) -> f64 {
        match self {
            Self::SlidingDown => 1.0,
            Self::SlidingUp => -1.0,
            Self::Stuck => 0.0,
        }
    }

    /// The mode of a body that moves with velocity `v`, or is at rest at `x`.
    pub fn of_motion(p: &Parameters, x: f64, v: f64, a_drive: f64) -> Self {
        if v > 0.0 {
            Self::SlidingDown
        } else if v < 0.0 {
            Self::SlidingUp
        } else {
            Self::at_rest(p, x, a_drive)
        }
    }

    /// The mode of a body at rest at `x`: stuck while the applied forces are within the
    /// friction level (static level = sliding level), otherwise sliding the way the net
    /// force pushes (breakaway).
    pub fn at_rest(p: &Parameters, x: f64, a_drive: f64) -> Self {
        let applied = applied_force(p, x, 0.0, a_drive);
        if applied.abs() <= friction_level(p, x) {
            Self::Stuck
        } else if applied > 0.0 {
            Self::SlidingDown
        } else {
            Self::SlidingUp
        }
    }
}

/// Every force on the body in the base's frame except friction, N, + down: gravity,
/// the inertial force of the base's acceleration (`a_drive`: the body is at rest on
/// the base), the spring, an end stop it presses into and the damper. It is
/// the friction force static friction would have to supply, so it is read off the
/// equation of motion in the stuck mode.
pub fn applied_force(p: &Parameters, x: f64, v: f64, a_drive: f64) -> f64 {
    let piece = Piece {
        friction: FrictionPiece::Saturated,
        contact: contact_at_rest(p, x),
    };
    segment_forces(p, Mode::Stuck, piece, a_drive, &[x, v, 0.0]).friction
}

/// One smooth piece of the right-hand side: the friction law's piece and the end stop
/// the body presses into. Each segment between events integrates with one piece,
/// continued smoothly past the kink or limit it is heading for, so that a step across
/// it stays smooth; the crossing is located as an event and the next segment takes
/// the next piece.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Piece {
    pub friction: FrictionPiece,
    pub contact: Contact,
}

impl Piece {
    /// `friction`'s piece, with no end stop in contact.
    pub const fn free(friction: FrictionPiece) -> Self {
        Self {
            friction,
            contact: Contact::Free,
        }
    }
}

/// The piece in force for a body at `y` in `mode`, with drive acceleration `a_drive`:
/// exactly on a kink, a limit or a separation, the one the body is moving into
/// ([`contact_at`]; the acceleration it needs there is the body's with no stop
/// acting, which is what it is on either side).
pub fn piece_at(p: &Parameters, mode: Mode, a_drive: f64, y: &State) -> Piece {
    let direction = mode.direction();
    let friction = friction_piece(p, y[X], direction);
    let free = Piece {
        friction,
        contact: Contact::Free,
    };
    Piece {
        friction,
        contact: contact_at(p, y[X], y[V], direction, || {
            segment_forces(p, mode, free, a_drive, y).relative_acceleration
        }),
    }
}

/// All forces at one state, each computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forces {
    /// `R(x)`, N, + up.
    pub spring: f64,
    /// The end stop's contact force, N, + up (0 out of contact).
    pub stop: f64,
    /// Friction on the body, N, + up: `sign(v)*f(x)` sliding, whatever balances the
    /// applied forces when stuck.
    pub friction: f64,
    /// Passed to the base: spring + end stop + friction + damper, N, + down.
    pub base: f64,
    /// Relative acceleration `x''`, m/s2.
    pub relative_acceleration: f64,
}

impl Forces {
    /// The body's absolute acceleration `a_b + x''`, m/s2, + down, with drive
    /// acceleration `a_drive` (`a_base + x''` against a prescribed base).
    pub fn body_acceleration(&self, p: &Parameters, a_drive: f64) -> f64 {
        base_acceleration(p, a_drive, self.relative_acceleration) + self.relative_acceleration
    }
}

/// The equation of motion, stated once: the forces and the acceleration at state `y`
/// in `mode`, with the friction level by the formula of `piece` (continued smoothly
/// past the segment's kink events, see [`FrictionPiece`]). Every other function here
/// that needs a force or an acceleration goes through this one (or through
/// [`Segment`], which it is).
pub fn segment_forces(p: &Parameters, mode: Mode, piece: Piece, a_drive: f64, y: &State) -> Forces {
    Segment::new(p, mode, piece).forces(a_drive, y)
}

/// The equation of motion of one segment between events: a mode and a friction
/// piece, with what stays the same along the segment resolved once (the friction
/// formula, its direction, the moving mass), for the integrator, which evaluates it
/// hundreds of times per segment. The same arithmetic as evaluating from the
/// parameters each time, to the last bit.
#[derive(Debug, Clone, Copy)]
pub struct Segment<'a> {
    p: &'a Parameters,
    /// Static friction balances the applied force (v = 0 when stuck).
    stuck: bool,
    /// `sign(v)` of the sliding mode.
    direction: f64,
    friction: PieceLevel,
    contact: Contact,
    moving_mass: f64,
}

/// The friction level along one piece of the law, as [`piece_friction_level`] has it.
#[derive(Debug, Clone, Copy)]
enum PieceLevel {
    Constant(f64),
    /// `half_b0 * x / x_star` (paper eq. 9's ramp).
    Ramp {
        half_b0: f64,
        x_star: f64,
    },
}

impl<'a> Segment<'a> {
    pub fn new(p: &'a Parameters, mode: Mode, piece: Piece) -> Self {
        let friction = match (p.friction_model, piece.friction) {
            (FrictionModel::Variable, FrictionPiece::Ramp) => PieceLevel::Ramp {
                half_b0: 0.5 * p.b0,
                x_star: p.x_star,
            },
            // Constant on every other piece: the level there is the same at each x.
            _ => PieceLevel::Constant(piece_friction_level(p, piece.friction, p.x_star)),
        };
        Self {
            p,
            stuck: mode == Mode::Stuck,
            direction: mode.direction(),
            friction,
            contact: piece.contact,
            moving_mass: moving_mass(p),
        }
    }

    /// The forces and the acceleration at `y`, with drive acceleration `a_drive`.
    #[inline]
    pub fn forces(&self, a_drive: f64, y: &State) -> Forces {
        let p = self.p;
        let (x, v) = (y[X], y[V]);
        let spring = restoring_force(p, x);
        let stop = stop_force(p, self.contact, x, v);
        let applied = p.m * (p.g - a_drive) - spring - stop - p.c_v * v;
        let friction = if self.stuck {
            applied
        } else {
            self.direction
                * match self.friction {
                    PieceLevel::Constant(level) => level,
                    PieceLevel::Ramp { half_b0, x_star } => half_b0 * x / x_star,
                }
        };
        Forces {
            spring,
            stop,
            friction,
            base: spring + stop + friction + p.c_v * v,
            relative_acceleration: (applied - friction) / self.moving_mass,
        }
    }

    /// Right-hand side `dy/dt` (see [`segment_derivatives`]).
    #[inline]
    pub fn derivatives(&self, a_drive: f64, y: &State) -> State {
        if self.stuck {
            return [0.0; STATE_LEN];
        }
        self.derivatives_from(&self.forces(a_drive, y), y)
    }

    /// `dy/dt` at `y` from the forces there ([`Segment::forces`]): for a caller that
    /// needs both (a restart notes the point's forces in the running extremes).
    #[inline]
    pub fn derivatives_from(&self, f: &Forces, y: &State) -> State {
        if self.stuck {
            return [0.0; STATE_LEN];
        }
        let v = y[V];
        [
            v,
            f.relative_acceleration,
            (f.friction + self.p.c_v * v + self.stop_damping(y[X], v)) * v,
        ]
    }

    /// The force of the stop that is not its spring's ([`stop_damper_force`]; 0
    /// between the limits): its share of the dissipated power.
    #[inline]
    fn stop_damping(&self, x: f64, v: f64) -> f64 {
        match self.contact {
            Contact::Free => 0.0,
            contact => stop_damper_force(self.p, contact, x, v),
        }
    }
}

/// The forces and the acceleration at state `y` in `mode`, with the friction law's
/// piece at `y` (the piece the body moves into when exactly on a kink).
pub fn forces(p: &Parameters, mode: Mode, y: &State, a_drive: f64) -> Forces {
    let piece = piece_at(p, mode, a_drive, y);
    segment_forces(p, mode, piece, a_drive, y)
}

/// Right-hand side `dy/dt` in a given mode. The sign of friction comes from the mode,
/// not from `v`, so each mode's right-hand side stays smooth up to and past its events.
pub fn derivatives(p: &Parameters, mode: Mode, a_drive: f64, y: &State) -> State {
    let piece = piece_at(p, mode, a_drive, y);
    segment_derivatives(p, mode, piece, a_drive, y)
}

/// Right-hand side of one segment between events: friction by the formula of
/// `piece`, continued smoothly past the segment's kink events (see
/// [`Piece`]). Inside the piece's range it equals [`derivatives`]. The dissipated
/// power is the work rate of friction and the dampers, `F_friction*v + c_v*v^2` (and
/// the stop's force other than its spring's times `v` past a limit,
/// [`stop_damper_force`]).
pub fn segment_derivatives(
    p: &Parameters,
    mode: Mode,
    piece: Piece,
    a_drive: f64,
    y: &State,
) -> State {
    Segment::new(p, mode, piece).derivatives(a_drive, y)
}

/// Time derivative of the body's absolute acceleration along the motion (its jerk),
/// m/s3. The body's own Newton law is `m a_body = m g - F_base` in every coupling
/// form and for any input, so `m a_body' = -F_base' = -(R'(x) + k_s + sign(v) f'(x)) v
/// - (c_v + c_s) x''` (`k_s`, `c_s`: the stop force's partial derivatives in `x` and
/// `v`, pressing): the input's rate enters
/// only through `x''`. Zero while stuck (then
/// `a_body = a_drive`, whose extremes the caller takes from the input). Its sign
/// changes bracket the extremes of `a_body` and of `F_base` inside a step.
pub fn segment_jerk(p: &Parameters, mode: Mode, piece: Piece, a_drive: f64, y: &State) -> f64 {
    match mode {
        Mode::Stuck => 0.0,
        sliding => {
            let (x, v) = (y[X], y[V]);
            let (k_stop, c_stop) = stop_force_gradient_at(p, piece.contact, x, v);
            let stiffness = restoring_stiffness(p, x)
                + k_stop
                + sliding.direction() * piece_friction_slope(p, piece.friction);
            let c = p.c_v + c_stop;
            let damping = if c == 0.0 {
                0.0
            } else {
                c * segment_forces(p, mode, piece, a_drive, y).relative_acceleration
            };
            -(stiffness * v + damping) / p.m
        }
    }
}

/// A gradient with respect to `(x, v, a_drive)`: the state components the forces
/// depend on and the input.
pub type Gradient = RowVector3<f64>;

/// The partial derivatives of [`Forces`] at one state, each a [`Gradient`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceGradients {
    pub spring: Gradient,
    pub friction: Gradient,
    pub base: Gradient,
    pub relative_acceleration: Gradient,
}

/// The exact derivatives of [`segment_forces`] with respect to `x`, `v` and `a_drive`,
/// in the same mode and with the same friction piece: the analytic Jacobian that
/// directional derivatives are built from. Sliding, friction is `sign(v) f(x)`;
/// stuck, it is the applied force, so there `F_base = m (g - a_drive)` and
/// `dF_base/da_drive = -m`. The caller maps `a_drive` to its input
/// ([`super::coupling::drive_per_input`]).
pub fn segment_force_gradients(
    p: &Parameters,
    mode: Mode,
    piece: Piece,
    y: &State,
) -> ForceGradients {
    let stiffness = restoring_stiffness(p, y[X]);
    let spring = Gradient::new(stiffness, 0.0, 0.0);
    let (k_stop, c_stop) = stop_force_gradient_at(p, piece.contact, y[X], y[V]);
    let stop = Gradient::new(k_stop, c_stop, 0.0);
    match mode {
        Mode::Stuck => ForceGradients {
            spring,
            // applied = m (g - a_drive) - R(x) - F_stop(x, v) - c_v v
            friction: Gradient::new(-stiffness - k_stop, -p.c_v - c_stop, -p.m),
            base: Gradient::new(0.0, 0.0, -p.m),
            relative_acceleration: Gradient::zeros(),
        },
        sliding => {
            let friction = Gradient::new(
                sliding.direction() * piece_friction_slope(p, piece.friction),
                0.0,
                0.0,
            );
            let base = spring + stop + friction + Gradient::new(0.0, p.c_v, 0.0);
            ForceGradients {
                spring,
                friction,
                base,
                // M x'' = m (g - a_drive) - F_base
                relative_acceleration: (Gradient::new(0.0, 0.0, -p.m) - base) / moving_mass(p),
            }
        }
    }
}

/// The Jacobian of [`segment_derivatives`]: row `i` is the gradient of `dy_i/dt` with
/// respect to `(x, v, a_drive)` (no derivative depends on `E_dissipated`).
pub fn segment_derivative_gradients(
    p: &Parameters,
    mode: Mode,
    piece: Piece,
    a_drive: f64,
    y: &State,
) -> [Gradient; STATE_LEN] {
    match mode {
        Mode::Stuck => [Gradient::zeros(); STATE_LEN],
        _ => {
            let v = y[V];
            let f = segment_forces(p, mode, piece, a_drive, y);
            let g = segment_force_gradients(p, mode, piece, y);
            // d/dt E = (F_friction + c_v v + D(x, v)) v, D the stop's force other
            // than its spring's.
            let damper = stop_damper_force(p, piece.contact, y[X], v);
            let (damper_x, damper_v) = stop_damper_gradient_at(p, piece.contact, y[X], v);
            let power = g.friction * v
                + Gradient::new(
                    damper_x * v,
                    f.friction + 2.0 * p.c_v * v + damper + damper_v * v,
                    0.0,
                );
            [Gradient::new(0.0, 1.0, 0.0), g.relative_acceleration, power]
        }
    }
}

/// Kinetic plus potential (spring, end stop and gravity) energy, J, with the base at
/// rest. With `a_drive = 0` its decrease equals the dissipated work.
pub fn mechanical_energy(p: &Parameters, x: f64, v: f64) -> f64 {
    0.5 * p.m * v * v + spring_potential(p, x) + stop_potential(p, x) - p.m * p.g * x
}

/// A point where the right-hand side of the current mode stops being valid or smooth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// The velocity reaches zero: the body stops (and sticks or turns back).
    Stop,
    /// The body crosses a kink of the friction law.
    FrictionKink(KinkSite),
    /// A stuck body breaks away: the force needed to hold it exceeds the friction
    /// level. The state of a stuck body does not change, only the drive does, so the
    /// simulation locates this on the drive's polynomial, not on a step.
    Breakaway,
    /// The body reaches the compression limit `x_stroke_max`: it starts or ends
    /// pressing into the compression end stop.
    CompressionLimit,
    /// The same at the rebound limit `x_stroke_min`.
    ReboundLimit,
    /// Past the compression limit, the law of its stop reaches zero: the stop lets
    /// go of a body that leaves faster than it springs back, or takes hold again.
    CompressionSeparation,
    /// The same past the rebound limit.
    ReboundSeparation,
}

// One dataful variant keeps `Event` one byte with every bit defined (the kink sites
// fill the niche). With a second one (a `StrokeLimit(Limit)`), `Stop` left a payload
// byte uninitialised, and the optimised event function, which computes the
// positions' arms before it selects by variant, branched on it (valgrind memcheck).
const _: () = assert!(std::mem::size_of::<Event>() == 1);

impl Event {
    /// The event at a stroke limit.
    pub fn stroke_limit(limit: Limit) -> Self {
        match limit {
            Limit::Compression => Self::CompressionLimit,
            Limit::Rebound => Self::ReboundLimit,
        }
    }

    /// The stroke limit of a limit event.
    pub fn limit(self) -> Option<Limit> {
        match self {
            Self::CompressionLimit => Some(Limit::Compression),
            Self::ReboundLimit => Some(Limit::Rebound),
            _ => None,
        }
    }

    /// The separation event past `limit`.
    pub fn separation(limit: Limit) -> Self {
        match limit {
            Limit::Compression => Self::CompressionSeparation,
            Limit::Rebound => Self::ReboundSeparation,
        }
    }

    /// The stroke limit a separation event lies past.
    pub fn separation_limit(self) -> Option<Limit> {
        match self {
            Self::CompressionSeparation => Some(Limit::Compression),
            Self::ReboundSeparation => Some(Limit::Rebound),
            _ => None,
        }
    }
}

/// Upper bound on the number of event functions of any mode: the stop, two kinks of
/// the friction law, two stroke limits and two separations.
pub const MAX_EVENTS: usize = 7;

/// The events that can end a sliding segment of `mode`, located on the integrator's
/// steps, in a fixed order. A stuck body has none here: its state is constant, so
/// breakaway depends on the drive alone. With a held input it can only happen when
/// the input changes, and is decided then by [`Mode::at_rest`]; with an interpolated
/// input the simulation finds it on the drive's polynomial ([`Event::Breakaway`]).
pub fn active_events(p: &Parameters, mode: Mode) -> ([Event; MAX_EVENTS], usize) {
    let mut events = [Event::Stop; MAX_EVENTS];
    if mode == Mode::Stuck {
        return (events, 0);
    }
    let mut count = 1;
    for &site in super::friction::friction_kinks(p) {
        events[count] = Event::FrictionKink(site);
        count += 1;
    }
    for &limit in super::end_stops::stroke_limits(p) {
        events[count] = Event::stroke_limit(limit);
        count += 1;
    }
    for &limit in super::end_stops::separating_limits(p) {
        events[count] = Event::separation(limit);
        count += 1;
    }
    (events, count)
}

/// Event function: positive on the side the segment started on, zero at the event.
/// `Stop`: the velocity along the sliding direction; `FrictionKink` and
/// `StrokeLimit`: `x` minus the kink or limit; `Separation`: the separation function
/// of the stop ([`separation_function`], of the sign of its law); `Breakaway`: the
/// friction level minus the force needed to hold the body at drive acceleration
/// `a_drive` (which only this one reads).
#[inline]
pub fn event_function(p: &Parameters, mode: Mode, event: Event, a_drive: f64, y: &State) -> f64 {
    match event {
        Event::Stop => mode.direction() * y[V],
        Event::FrictionKink(site) => y[X] - site.position(p),
        Event::CompressionLimit => y[X] - p.x_stroke_max,
        Event::ReboundLimit => y[X] - p.x_stroke_min,
        Event::CompressionSeparation => {
            separation_function(p, Limit::Compression, y[X], y[V]).unwrap_or(1.0)
        }
        Event::ReboundSeparation => {
            separation_function(p, Limit::Rebound, y[X], y[V]).unwrap_or(1.0)
        }
        Event::Breakaway => friction_level(p, y[X]) - applied_force(p, y[X], 0.0, a_drive).abs(),
    }
}

/// The side (`+1` or `-1`) an event function moves into when it starts a segment at
/// exactly zero, as it does right after its own event: `Stop` starts at `v = 0` and
/// the body moves along the new direction; a kink or a limit is left along the
/// direction too.
pub fn event_side_when_zero(mode: Mode, event: Event) -> f64 {
    match event {
        Event::Stop | Event::Breakaway => 1.0,
        Event::FrictionKink(_) | Event::CompressionLimit | Event::ReboundLimit => mode.direction(),
        // Only watched past the limit, where the piece says the side.
        Event::CompressionSeparation | Event::ReboundSeparation => 1.0,
    }
}

/// The side (`+1` or `-1`) of its event function a segment of `mode` in `piece`
/// starting at `y` watches `event` from, or `0` where it does not watch it: a kink or a
/// limit the segment starts on (while sliding, `x` is strictly monotone until the
/// Stop ends the segment, so it cannot be crossed again), and a separation anywhere
/// but past its limit. A separation is watched from the side the piece is on
/// (positive pressing, negative once let go), which also holds where the segment
/// starts on it.
pub fn event_side(
    p: &Parameters,
    mode: Mode,
    piece: Piece,
    event: Event,
    a_drive: f64,
    y: &State,
) -> f64 {
    if let Some(limit) = event.separation_limit() {
        return if piece.contact == limit.contact() {
            1.0
        } else if piece.contact == limit.leaving() {
            -1.0
        } else {
            0.0
        };
    }
    let g = event_function(p, mode, event, a_drive, y);
    match (g == 0.0, event) {
        (true, Event::FrictionKink(_) | Event::CompressionLimit | Event::ReboundLimit) => 0.0,
        (true, _) => event_side_when_zero(mode, event),
        (false, _) => g.signum(),
    }
}

/// The state to restart from after `event`: the event function's zero made exact, so
/// that rounding cannot report the same event twice.
pub fn snap_to_event(p: &Parameters, event: Event, mut y: State) -> State {
    match event {
        Event::Stop => y[V] = 0.0,
        Event::FrictionKink(site) => y[X] = site.position(p),
        Event::CompressionLimit => y[X] = p.x_stroke_max,
        Event::ReboundLimit => y[X] = p.x_stroke_min,
        Event::CompressionSeparation | Event::ReboundSeparation => {
            let limit = event.separation_limit().expect("a separation");
            if let Some(v) = separation_velocity(p, limit, y[X]) {
                y[V] = v;
            }
        }
        Event::Breakaway => {}
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::parameters::FrictionModel;

    #[test]
    fn body_sticks_only_within_the_friction_level() {
        let p = Parameters {
            friction_model: FrictionModel::Constant,
            ..Parameters::default()
        };
        // At the neutral position R(0) ~= m*g, so the applied force is ~0: stuck.
        assert_eq!(Mode::at_rest(&p, 0.0, 0.0), Mode::Stuck);
        // A base acceleration of -3 g adds 3*m*g = 4208 N down, more than b0/2 = 1683 N.
        assert_eq!(Mode::at_rest(&p, 0.0, -3.0 * p.g), Mode::SlidingDown);
        assert_eq!(Mode::at_rest(&p, 0.0, 3.0 * p.g), Mode::SlidingUp);
    }

    #[test]
    fn friction_opposes_motion_and_dissipates() {
        let p = Parameters::default();
        let y = [0.5, 2.0, 0.0];
        let down = derivatives(&p, Mode::SlidingDown, 0.0, &y);
        let f = friction_level(&p, 0.5);
        // m*x'' = m*g - R - f
        let expected = (p.m * p.g - restoring_force(&p, 0.5) - f) / p.m;
        assert!((down[V] - expected).abs() < 1e-12);
        assert!((down[DISSIPATED] - f * 2.0).abs() < 1e-9);
        assert_eq!(forces(&p, Mode::SlidingDown, &y, 0.0).friction, f);
        assert_eq!(forces(&p, Mode::SlidingUp, &y, 0.0).friction, -f);
        assert_eq!(derivatives(&p, Mode::Stuck, 0.0, &y), [0.0; STATE_LEN]);
    }

    #[test]
    fn stuck_friction_balances_and_base_sees_the_whole_load() {
        let p = Parameters {
            friction_model: FrictionModel::Constant,
            ..Parameters::default()
        };
        let y = [0.0, 0.0, 0.0];
        // Static: the base carries the weight, m*g, whatever spring/friction share.
        let f = forces(&p, Mode::Stuck, &y, 0.0);
        assert!((f.base - p.m * p.g).abs() < 1e-9);
        assert_eq!(f.relative_acceleration, 0.0);
    }

    #[test]
    fn base_force_is_newtons_law_for_the_body() {
        // The body's absolute acceleration is g - F_base/m in every mode: the isolator's
        // force on it is -F_base. So the extremes of F_base are those of a_body.
        let p = Parameters {
            c_v: 300.0,
            ..Parameters::default()
        };
        for mode in [Mode::SlidingDown, Mode::SlidingUp, Mode::Stuck] {
            for x in [-0.1, 0.0, 0.2, 0.35, 0.6] {
                let v = if mode == Mode::Stuck {
                    0.0
                } else {
                    1.5 * mode.direction()
                };
                let f = forces(&p, mode, &[x, v, 0.0], 0.7);
                let a_body = 0.7 + f.relative_acceleration;
                let newton = p.m * (p.g - a_body);
                assert!((f.base - newton).abs() < 1e-9 * p.m * p.g, "{mode:?} x={x}");
            }
        }
    }

    #[test]
    fn jerk_is_the_time_derivative_of_the_acceleration() {
        // Central difference of x'' along the motion (x + v dt, v + x'' dt) against the
        // analytic jerk, on every piece of the friction law and with a damper. The
        // difference quotient's error is O(dt^2) ~ 1e-8 relative at dt = 1e-5 s.
        let p = Parameters {
            c_v: 500.0,
            ..Parameters::default()
        };
        for mode in [Mode::SlidingDown, Mode::SlidingUp] {
            for x in [-0.05, 0.1, 0.5] {
                let v = 2.0 * mode.direction();
                let piece = piece_at(&p, mode, 0.3, &[x, v, 0.0]);
                let acceleration =
                    |y: &State| segment_forces(&p, mode, piece, 0.3, y).relative_acceleration;
                let y = [x, v, 0.0];
                let a = acceleration(&y);
                let dt = 1e-5;
                let ahead = acceleration(&[x + v * dt, v + a * dt, 0.0]);
                let behind = acceleration(&[x - v * dt, v - a * dt, 0.0]);
                let numeric = (ahead - behind) / (2.0 * dt);
                let jerk = segment_jerk(&p, mode, piece, 0.3, &y);
                assert!(
                    (jerk - numeric).abs() < 1e-6 * jerk.abs().max(1.0),
                    "{mode:?} x={x}: {jerk} vs {numeric}"
                );
            }
        }
        assert_eq!(
            segment_jerk(
                &p,
                Mode::Stuck,
                Piece::free(FrictionPiece::Ramp),
                0.0,
                &[0.1, 0.0, 0.0]
            ),
            0.0
        );
    }

    #[test]
    fn variable_friction_has_stop_and_two_kink_events_while_sliding() {
        let p = Parameters::default();
        assert_eq!(active_events(&p, Mode::SlidingDown).1, 3);
        assert_eq!(active_events(&p, Mode::Stuck).1, 0);
    }
}
