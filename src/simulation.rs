//! Simulation state on top of the model and the solver: time, state, friction mode,
//! located events, running extremes and the outputs of SPEC section 2.
//!
//! The integrator steps on its own grid, independent of the times the caller asks
//! for: while the parameters and the base acceleration stay unchanged, a step may run
//! past the requested time and the state there is taken from the dense output. Only
//! when an input changes does the integrator restart, from the state at that time.
//! The results therefore do not depend on how a co-simulation master slices time,
//! and a master with small communication steps costs one dense-output evaluation per
//! step instead of a restart.

use crate::model::dynamics::{self, DISSIPATED, Event, MAX_EVENTS, Mode, STATE_LEN, State, V, X};
use crate::model::{FrictionPiece, ParameterError, Parameters, friction, friction_piece, spring};
use crate::solver::location::{SAMPLE_INTERVALS, StepSamples};
use crate::solver::{Integrator, SolverStats, StepError};

/// Relative tolerance used when the caller gives none (SPEC: DefaultExperiment).
pub const DEFAULT_TOLERANCE: f64 = 1e-8;

/// Absolute tolerance of each state component per unit of relative tolerance: the
/// magnitude below which a component is controlled absolutely (1 mm, 1 cm/s, 1 mJ).
const ABSOLUTE_SCALE: State = [1e-3, 1e-2, 1e-3];

/// Internal steps one call of [`Simulation::advance_to`] may take before it gives up,
/// so that no input can make a call run unbounded: about 65 ms of CPU in a release
/// build (1 s unoptimized) on the stiff model of the robustness tests. The paper's
/// whole 2 s impact takes 40 steps, so only absurd input (a stiffness far beyond the
/// model's range, a step of years) reaches it; a shorter communication step then gets
/// further, since the budget is per call.
pub const DEFAULT_MAX_STEPS_PER_ADVANCE: u64 = 100_000;

/// Why the simulation could not do what was asked. The state before the call is kept
/// wherever the error is found before anything changed; see each method.
#[derive(Debug, Clone, PartialEq)]
pub enum SimulationError {
    InvalidParameter(ParameterError),
    /// The relative tolerance must be finite and in `(0, 1)`.
    InvalidTolerance(f64),
    /// An input (base acceleration) or target time was NaN or infinite.
    NonFiniteInput {
        name: &'static str,
        value: f64,
    },
    /// A target time before the current time.
    TimeBackwards {
        now: f64,
        target: f64,
    },
    /// The integrator could not meet the tolerance.
    Solver(StepError),
    /// `start_in_equilibrium`: the spring cannot carry the load `m (g - a_base)`
    /// anywhere within the search range.
    NoEquilibrium {
        a_base: f64,
    },
    /// The step budget of one call was used up before the target time.
    TooManySteps {
        t: f64,
        steps: u64,
    },
}

impl std::fmt::Display for SimulationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::InvalidParameter(e) => e.fmt(f),
            Self::InvalidTolerance(t) => {
                write!(
                    f,
                    "tolerance {t} is out of range: 0 < tolerance < 1 is required"
                )
            }
            Self::NonFiniteInput { name, value } => {
                write!(f, "{name} = {value} is refused: it must be finite")
            }
            Self::TimeBackwards { now, target } => {
                write!(
                    f,
                    "cannot go back in time from t = {now} s to t = {target} s"
                )
            }
            Self::Solver(e) => e.fmt(f),
            Self::NoEquilibrium { a_base } => write!(
                f,
                "start_in_equilibrium: the spring carries m (g - a_base) (a_base = {a_base} m/s2) nowhere within {} m of the neutral position",
                crate::model::spring::EQUILIBRIUM_SEARCH
            ),
            Self::TooManySteps { t, steps } => write!(
                f,
                "gave up at t = {t} s after {steps} internal steps in one call (the input is too extreme for the tolerance)"
            ),
        }
    }
}

impl std::error::Error for SimulationError {}

/// `value` if it is finite, else the error naming it: inputs and times are refused
/// unless finite.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, SimulationError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SimulationError::NonFiniteInput { name, value })
    }
}

impl From<StepError> for SimulationError {
    fn from(e: StepError) -> Self {
        Self::Solver(e)
    }
}

/// An event as located: when, what, and the modes either side of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventRecord {
    pub time: f64,
    pub event: Event,
    /// State at the event, with the event function's zero made exact.
    pub state: State,
    pub mode_before: Mode,
    pub mode_after: Mode,
}

/// The outputs of SPEC section 2 at the current time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outputs {
    pub x: f64,
    pub v: f64,
    pub a_body: f64,
    pub f_spring: f64,
    pub f_friction: f64,
    pub f_base: f64,
    pub e_dissipated: f64,
    pub x_max: f64,
    pub x_min: f64,
    pub a_body_peak: f64,
    pub a_body_max: f64,
    pub a_body_min: f64,
    pub f_base_max: f64,
    pub f_base_min: f64,
    pub stuck: bool,
    /// `+1` sliding down, `-1` sliding up, `0` stuck.
    pub sliding: i32,
}

/// Signed extremes of the body's absolute acceleration and of the base force over a
/// stretch of the trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremes {
    pub a_body_max: f64,
    pub a_body_min: f64,
    pub f_base_max: f64,
    pub f_base_min: f64,
}

impl Extremes {
    /// The extremes of a single point.
    pub fn at(a_body: f64, f_base: f64) -> Self {
        Self {
            a_body_max: a_body,
            a_body_min: a_body,
            f_base_max: f_base,
            f_base_min: f_base,
        }
    }

    pub fn include(&mut self, a_body: f64, f_base: f64) {
        self.a_body_max = self.a_body_max.max(a_body);
        self.a_body_min = self.a_body_min.min(a_body);
        self.f_base_max = self.f_base_max.max(f_base);
        self.f_base_min = self.f_base_min.min(f_base);
    }
}

/// Most candidate extremes one step can hold: one per sample bracket, plus the end.
const MAX_STEP_CANDIDATES: usize = SAMPLE_INTERVALS + 1;

/// The points of the integrator's current step where `a_body` and `F_base` may take
/// their extremes: where the jerk vanishes inside the step (located on the dense
/// output), and the end of the step (the left limit: an event may make them jump
/// there). They join the running extremes as the simulation passes them; a restart
/// drops those not yet reached, since that part of the step is never lived.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StepCandidates {
    len: usize,
    /// `(time, a_body, F_base)`, in time order.
    points: [(f64, f64, f64); MAX_STEP_CANDIDATES],
}

impl Default for StepCandidates {
    fn default() -> Self {
        Self {
            len: 0,
            points: [(0.0, 0.0, 0.0); MAX_STEP_CANDIDATES],
        }
    }
}

impl StepCandidates {
    fn push(&mut self, time: f64, a_body: f64, f_base: f64) {
        if self.len < MAX_STEP_CANDIDATES {
            self.points[self.len] = (time, a_body, f_base);
            self.len += 1;
        }
    }

    /// The candidates reached by time `t`.
    fn up_to(&self, t: f64) -> impl Iterator<Item = &(f64, f64, f64)> {
        self.points[..self.len]
            .iter()
            .take_while(move |(time, _, _)| *time <= t)
    }
}

/// How [`Simulation::advance`] treats the requested time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stepping {
    /// The integrator keeps its own grid; the requested time is read off the dense output.
    OwnGrid,
    /// Integrate exactly to the requested time and restart there, as a naive
    /// co-simulation FMU does (for comparisons only).
    RestartAtEachRequest,
}

/// A running simulation of the isolator. Plain `Copy` data: an FMU state is a copy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Simulation {
    params: Parameters,
    a_base: f64,
    /// Friction mode of the current segment (between events).
    mode: Mode,
    /// Piece of the friction law the current segment integrates with.
    piece: FrictionPiece,
    integrator: Integrator<STATE_LEN>,
    /// Current time and the state there.
    time: f64,
    state: State,
    /// Event located at the end of the integrator's current step, not yet reached.
    pending: Option<Event>,
    /// Extremes of `x` at the stops located so far (and at the start).
    stop_x_max: f64,
    stop_x_min: f64,
    /// Extremes of `a_body` and `F_base` over the trajectory up to the start of the
    /// integrator's current step (events and restarts included, both limits).
    extremes: Extremes,
    /// Candidate extremes inside the integrator's current step.
    candidates: StepCandidates,
    /// The jerk at the end of the integrator's current step, which is where the next
    /// step starts unless the integrator restarts (then `None`): saves evaluating it
    /// twice.
    step_end_jerk: Option<f64>,
    /// Number of events located since the start.
    pub event_count: u64,
    /// Step budget of one call of [`Simulation::advance_to`].
    pub max_steps_per_advance: u64,
}

impl Simulation {
    /// A simulation at `start_time` with the initial state of `params`, no base
    /// acceleration, and relative tolerance `tolerance`.
    pub fn new(
        params: Parameters,
        start_time: f64,
        tolerance: f64,
    ) -> Result<Self, SimulationError> {
        Self::with_base_acceleration(params, start_time, tolerance, 0.0)
    }

    /// As [`Simulation::new`], with base acceleration `a_base` from the start (which
    /// decides the static equilibrium of `start_in_equilibrium`).
    pub fn with_base_acceleration(
        params: Parameters,
        start_time: f64,
        tolerance: f64,
        a_base: f64,
    ) -> Result<Self, SimulationError> {
        params
            .validate()
            .map_err(SimulationError::InvalidParameter)?;
        finite("a_base", a_base)?;
        if !(tolerance.is_finite() && tolerance > 0.0 && tolerance < 1.0) {
            return Err(SimulationError::InvalidTolerance(tolerance));
        }
        finite("startTime", start_time)?;
        let mut atol = ABSOLUTE_SCALE;
        for a in &mut atol {
            *a *= tolerance;
        }
        let x = params
            .initial_displacement(a_base)
            .ok_or(SimulationError::NoEquilibrium { a_base })?;
        let state = [x, params.v_start, 0.0];
        let mut sim = Self {
            params,
            a_base,
            mode: Mode::of_motion(&params, state[X], state[V], a_base),
            piece: FrictionPiece::Saturated,
            integrator: Integrator::for_tolerance(tolerance, atol),
            time: start_time,
            state,
            pending: None,
            stop_x_max: state[X],
            stop_x_min: state[X],
            extremes: Extremes::at(0.0, 0.0),
            candidates: StepCandidates::default(),
            step_end_jerk: None,
            event_count: 0,
            max_steps_per_advance: DEFAULT_MAX_STEPS_PER_ADVANCE,
        };
        sim.restart_here()?;
        let (a_body, f_base) = sim.acceleration_and_base_force();
        sim.extremes = Extremes::at(a_body, f_base);
        Ok(sim)
    }

    pub fn parameters(&self) -> &Parameters {
        &self.params
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    pub fn base_acceleration(&self) -> f64 {
        self.a_base
    }

    pub fn tolerance(&self) -> f64 {
        self.integrator.rtol()
    }

    pub fn solver_stats(&self) -> SolverStats {
        self.integrator.stats()
    }

    /// Sets the base acceleration from now on (m/s2, + down). A change restarts the
    /// integrator here and may break a stuck body away, or stick a body at rest;
    /// returns the mode switch if there is one. NaN or infinite values are refused and
    /// change nothing.
    pub fn set_base_acceleration(
        &mut self,
        a_base: f64,
    ) -> Result<Option<(Mode, Mode)>, SimulationError> {
        finite("a_base", a_base)?;
        if a_base == self.a_base {
            return Ok(None);
        }
        let before = *self;
        let mode_before = self.mode;
        self.close_step();
        self.a_base = a_base;
        if let Err(e) = self.restart_here() {
            *self = before;
            return Err(e);
        }
        self.note_extremes_here();
        Ok((self.mode != mode_before).then_some((mode_before, self.mode)))
    }

    /// Ends the integrator's current step at the current time, before a restart: the
    /// candidate extremes reached so far and the point here (the left limit, with the
    /// input and mode so far) join the running extremes; the rest of the step, never
    /// lived, is dropped.
    fn close_step(&mut self) {
        for &(_, a_body, f_base) in self.candidates.up_to(self.time) {
            self.extremes.include(a_body, f_base);
        }
        self.candidates = StepCandidates::default();
        self.note_extremes_here();
    }

    /// Restarts the integrator from the current time and state, in the mode the state
    /// calls for.
    fn restart_here(&mut self) -> Result<(), SimulationError> {
        self.pending = None;
        self.candidates = StepCandidates::default();
        self.step_end_jerk = None;
        self.mode = Mode::of_motion(&self.params, self.state[X], self.state[V], self.a_base);
        self.piece = friction_piece(&self.params, self.state[X], self.mode.direction());
        let (p, mode, piece, a_base) = (self.params, self.mode, self.piece, self.a_base);
        self.integrator
            .restart(self.time, self.state, &mut |_, y| {
                dynamics::segment_derivatives(&p, mode, piece, a_base, y)
            })?;
        Ok(())
    }

    /// Advances to `t_target` (>= the current time), calling `on_event` for each event
    /// located on the way, in time order. On an error the simulation stays at the last
    /// consistent point reached (an event or the start of the call) and can be
    /// inspected, but should not be advanced further.
    pub fn advance_to(
        &mut self,
        t_target: f64,
        on_event: impl FnMut(&EventRecord),
    ) -> Result<(), SimulationError> {
        self.advance(t_target, Stepping::OwnGrid, false, on_event)
            .map(|_| ())
    }

    /// As [`Simulation::advance_to`], but returns right after the first event located
    /// before `t_target`, at its time, with `Ok(true)` (`Ok(false)`: `t_target` was
    /// reached without one). Calling it again from there continues exactly as
    /// `advance_to` would have (the integrator restarts at every event anyway), so
    /// results do not depend on where a master lets the simulation stop.
    pub fn advance_to_first_event(
        &mut self,
        t_target: f64,
        on_event: impl FnMut(&EventRecord),
    ) -> Result<bool, SimulationError> {
        self.advance(t_target, Stepping::OwnGrid, true, on_event)
    }

    /// As [`Simulation::advance_to`], but integrates exactly to `t_target` and
    /// restarts the integrator there, as a naive co-simulation FMU would. Only for
    /// comparisons (benchmarks, tests): the results agree to the tolerance either way,
    /// at the cost of at least one step per call.
    pub fn advance_to_restarting(
        &mut self,
        t_target: f64,
        on_event: impl FnMut(&EventRecord),
    ) -> Result<(), SimulationError> {
        self.advance(t_target, Stepping::RestartAtEachRequest, false, on_event)
            .map(|_| ())
    }

    /// `Ok(true)`: stopped at an event before `t_target` (only with `stop_at_event`).
    fn advance(
        &mut self,
        t_target: f64,
        stepping: Stepping,
        stop_at_event: bool,
        mut on_event: impl FnMut(&EventRecord),
    ) -> Result<bool, SimulationError> {
        finite("target time", t_target)?;
        if t_target < self.time {
            return Err(SimulationError::TimeBackwards {
                now: self.time,
                target: t_target,
            });
        }
        let restart_at_target = stepping == Stepping::RestartAtEachRequest;
        let mut steps = 0u64;
        loop {
            if self.mode == Mode::Stuck {
                // No motion until an input changes (see `dynamics::active_events`).
                self.time = t_target;
                return Ok(false);
            }
            let segment_end = self.integrator.time();
            if t_target < segment_end {
                self.state = self.integrator.dense(t_target);
                self.time = t_target;
                if restart_at_target {
                    self.close_step();
                    self.restart_here()?;
                }
                return Ok(false);
            }
            // The simulation reaches the end of the current step.
            for &(_, a_body, f_base) in self.candidates.up_to(f64::INFINITY) {
                self.extremes.include(a_body, f_base);
            }
            self.candidates = StepCandidates::default();
            if let Some(event) = self.pending.take() {
                let record = self.apply_event(event)?;
                on_event(&record);
                if stop_at_event && record.time < t_target {
                    return Ok(true);
                }
                continue;
            }
            self.state = *self.integrator.state();
            self.time = segment_end;
            if t_target == segment_end {
                if restart_at_target {
                    self.restart_here()?;
                }
                return Ok(false);
            }
            if steps == self.max_steps_per_advance {
                return Err(SimulationError::TooManySteps {
                    t: self.integrator.time(),
                    steps,
                });
            }
            let limit = if restart_at_target {
                t_target
            } else {
                f64::INFINITY
            };
            self.take_step(limit)?;
            steps += 1;
        }
    }

    /// One integrator step in the current mode. The step is cut back to the earliest
    /// zero of any event function inside it, and that event left pending; then the
    /// candidate extremes of `a_body` and `F_base` on the part kept are located.
    fn take_step(&mut self, t_limit: f64) -> Result<(), SimulationError> {
        let (p, mode, piece, a_base) = (self.params, self.mode, self.piece, self.a_base);
        let (events, count) = dynamics::active_events(&p, mode);
        let start = *self.integrator.state();
        // Side of each event function at the start; 0 for a kink the step starts on.
        // While sliding, x is strictly monotone until the Stop event ends the segment,
        // so a kink the body is just leaving cannot be crossed again in this segment.
        // Watching it would find a spurious root at the start: the dense output near
        // theta = 0 rounds to x = x_star exactly, and a step that runs past the stop
        // (the continued solution turns back across x_star) hands the root finder a
        // bracket whose first zero is the start itself, so the event repeated forever.
        let mut sides = [1.0; MAX_EVENTS];
        for (side, &event) in sides.iter_mut().zip(&events[..count]) {
            let g = dynamics::event_function(&p, mode, event, &start);
            *side = match (g == 0.0, event) {
                (true, Event::FrictionKink(_)) => 0.0,
                (true, Event::Stop) => dynamics::event_side_when_zero(mode, event),
                (false, _) => g.signum(),
            };
        }
        self.integrator.step_until(
            &mut |_, y| dynamics::segment_derivatives(&p, mode, piece, a_base, y),
            t_limit,
        )?;
        // The earliest zero of every event function on the part of the step kept so
        // far: each search is limited to what the ones before it left, so the last cut
        // is the earliest event. Scanning brackets inside the step (not just its ends)
        // sees a kink the body crosses and recrosses before the step ends.
        let mut samples = StepSamples::of_last_step(&self.integrator, start);
        let mut earliest = None;
        for (&side, &event) in sides.iter().zip(&events[..count]) {
            if side == 0.0 {
                continue;
            }
            let g = |y: &State| side * dynamics::event_function(&p, mode, event, y);
            let g_start = g(&start).max(f64::MIN_POSITIVE);
            if samples
                .cut_at_earliest_zero(&self.integrator, g_start, g)
                .is_some()
            {
                earliest = Some(event);
            }
        }
        if let Some(event) = earliest {
            let t_event = self
                .integrator
                .time_at(samples.end().0)
                .min(self.integrator.time());
            self.integrator.truncate(t_event);
            samples.set_end_state(*self.integrator.state());
            self.pending = Some(event);
        }
        // Extremes of a_body (and so of F_base = m (g - a_body)) inside the kept part:
        // where the jerk changes sign, located on the dense output; and the end of the
        // step in the mode of the step (the left limit at an event).
        let integrator = &self.integrator;
        let candidates = &mut self.candidates;
        *candidates = StepCandidates::default();
        let point = |y: &State| {
            let f = dynamics::segment_forces(&p, mode, piece, a_base, y);
            (a_base + f.relative_acceleration, f.base)
        };
        // Without a damper the jerk is -(R'(x) + sign(v) f'(x)) v / m. When the
        // stiffness has one sign for every x (tanh, linear) and the friction slope of
        // this segment does not oppose it, the jerk keeps one sign while v does (up to
        // the stop that ends the segment): a_body is monotone on the step, its
        // extremes are at the step's ends, and there is nothing to locate inside.
        let monotone = p.c_v == 0.0
            && spring::stiffness_sign(&p).is_some_and(|sign| {
                sign * mode.direction() * friction::piece_friction_slope(&p, piece) >= 0.0
            });
        self.step_end_jerk = if monotone {
            None
        } else {
            Some(samples.for_each_sign_change(
                integrator,
                self.step_end_jerk,
                |y| dynamics::segment_jerk(&p, mode, piece, a_base, y),
                |theta, y| {
                    let (a_body, f_base) = point(&y);
                    candidates.push(integrator.time_at(theta), a_body, f_base);
                },
            ))
        };
        let (a_body, f_base) = point(&samples.end().1);
        // The end last: it is the latest point, and the buffer keeps room for it.
        candidates.len = candidates.len.min(MAX_STEP_CANDIDATES - 1);
        candidates.push(integrator.time(), a_body, f_base);
        Ok(())
    }

    /// Applies the pending event at the end of the integrator's step: records the stop,
    /// decides the new mode and restarts the integrator there.
    fn apply_event(&mut self, event: Event) -> Result<EventRecord, SimulationError> {
        let p = self.params;
        let y = dynamics::snap_to_event(&p, event, *self.integrator.state());
        let mode_before = self.mode;
        if event == Event::Stop {
            self.stop_x_max = self.stop_x_max.max(y[X]);
            self.stop_x_min = self.stop_x_min.min(y[X]);
        }
        self.time = self.integrator.time();
        self.state = y;
        // Saturating: a restored FMU state may start the count anywhere.
        self.event_count = self.event_count.saturating_add(1);
        // A stop decides stick or turn back; a kink keeps the mode.
        self.restart_here()?;
        // The right limit: a stop can make the acceleration jump.
        self.note_extremes_here();
        Ok(EventRecord {
            time: self.time,
            event,
            state: y,
            mode_before,
            mode_after: self.mode,
        })
    }

    /// `a_body` and `F_base` at the current time and state, in the current mode.
    fn acceleration_and_base_force(&self) -> (f64, f64) {
        let f = dynamics::forces(&self.params, self.mode, &self.state, self.a_base);
        (self.a_base + f.relative_acceleration, f.base)
    }

    fn note_extremes_here(&mut self) {
        let (a_body, f_base) = self.acceleration_and_base_force();
        self.extremes.include(a_body, f_base);
    }

    /// `a_body` and the forces at the current time: the outputs that need the model's
    /// forces, as [`Simulation::outputs`] has them, without the running extremes.
    pub fn present_forces(&self) -> (f64, dynamics::Forces) {
        let f = dynamics::forces(&self.params, self.mode, &self.state, self.a_base);
        (self.a_base + f.relative_acceleration, f)
    }

    /// The present point: the state in its mode and friction piece, and the running
    /// extremes up to it (those up to the start of the current step and the
    /// candidates of the step reached so far).
    fn present(&self) -> Present<'_> {
        let mut extremes = self.extremes;
        for &(_, a, f) in self.candidates.up_to(self.time) {
            extremes.include(a, f);
        }
        Present {
            params: &self.params,
            mode: self.mode,
            piece: friction_piece(&self.params, self.state[X], self.mode.direction()),
            a_base: self.a_base,
            state: &self.state,
            stops: (self.stop_x_min, self.stop_x_max),
            extremes,
        }
    }

    /// Where the motion so far has left the range in which the restoring-force
    /// characteristic is valid, if it has: the `x` reached and the bound passed.
    pub fn outside_valid_range(&self) -> Option<(f64, f64)> {
        self.present().outside_valid_range()
    }

    /// `dy/dt` at the present state in the present mode.
    pub fn derivatives(&self) -> State {
        dynamics::derivatives(&self.params, self.mode, self.a_base, &self.state)
    }

    /// The outputs of SPEC section 2 at the current time.
    pub fn outputs(&self) -> Outputs {
        self.present().outputs()
    }

    /// The partial derivatives of the outputs at the present point (see
    /// [`Sensitivities`]); in co-simulation the input is the only known.
    pub fn sensitivities(&self) -> Sensitivities {
        self.present().sensitivities()
    }
}

/// The present point of a run, co-simulation or Model Exchange: what its outputs and
/// their sensitivities are computed from.
pub(crate) struct Present<'a> {
    pub params: &'a Parameters,
    pub mode: Mode,
    /// The friction law's piece the present segment uses.
    pub piece: FrictionPiece,
    pub a_base: f64,
    pub state: &'a State,
    /// `(x_min, x_max)` at the stops so far.
    pub stops: (f64, f64),
    /// Running extremes of `a_body` and `F_base` before the present point, which
    /// joins them in [`Present::outputs`].
    pub extremes: Extremes,
}

impl Present<'_> {
    /// `x_min` and `x_max` up to now: between stops x moves monotonically, so they
    /// are the stops' extremes and the present x.
    pub fn displacement_range(&self) -> (f64, f64) {
        let x = self.state[X];
        (self.stops.0.min(x), self.stops.1.max(x))
    }

    /// See [`Simulation::outside_valid_range`].
    pub fn outside_valid_range(&self) -> Option<(f64, f64)> {
        let (x_min, x_max) = self.displacement_range();
        let (lo, hi) = crate::model::spring::valid_displacements(self.params);
        if x_min < lo {
            Some((x_min, lo))
        } else if x_max > hi {
            Some((x_max, hi))
        } else {
            None
        }
    }

    fn forces(&self) -> dynamics::Forces {
        dynamics::segment_forces(self.params, self.mode, self.piece, self.a_base, self.state)
    }

    /// The outputs of SPEC section 2 at this point.
    pub fn outputs(&self) -> Outputs {
        let forces = self.forces();
        let a_body = self.a_base + forces.relative_acceleration;
        let mut extremes = self.extremes;
        extremes.include(a_body, forces.base);
        let (x_min, x_max) = self.displacement_range();
        Outputs {
            x: self.state[X],
            v: self.state[V],
            a_body,
            f_spring: forces.spring,
            f_friction: forces.friction,
            f_base: forces.base,
            e_dissipated: self.state[DISSIPATED],
            x_max,
            x_min,
            a_body_peak: extremes.a_body_max.abs().max(extremes.a_body_min.abs()),
            a_body_max: extremes.a_body_max,
            a_body_min: extremes.a_body_min,
            f_base_max: extremes.f_base_max,
            f_base_min: extremes.f_base_min,
            stuck: self.mode == Mode::Stuck,
            sliding: self.mode.direction() as i32,
        }
    }

    /// The sensitivities at this point (see [`Sensitivities`]).
    pub fn sensitivities(&self) -> Sensitivities {
        let (p, mode, piece, a_base, y) =
            (self.params, self.mode, self.piece, self.a_base, self.state);
        let (stop_x_min, stop_x_max) = self.stops;
        let extremes = self.extremes;
        let f = self.forces();
        let g = dynamics::segment_force_gradients(p, mode, piece, y);
        let a_body = a_base + f.relative_acceleration;
        let d_a_body = lift(&g.relative_acceleration) + Sensitivity::new(0.0, 0.0, 0.0, 1.0);
        let d_f_base = lift(&g.base);
        let zero = Sensitivity::zeros();
        let where_extreme = |present: f64, extreme: f64, is_max: bool, d: Sensitivity| {
            let reached = if is_max {
                present >= extreme
            } else {
                present <= extreme
            };
            if reached { d } else { zero }
        };
        let d_x = Sensitivity::new(1.0, 0.0, 0.0, 0.0);
        let peak_before = extremes.a_body_max.abs().max(extremes.a_body_min.abs());
        let rows = dynamics::segment_derivative_gradients(p, mode, piece, a_base, y);
        Sensitivities {
            x: d_x,
            v: Sensitivity::new(0.0, 1.0, 0.0, 0.0),
            a_body: d_a_body,
            f_spring: lift(&g.spring),
            f_friction: lift(&g.friction),
            f_base: d_f_base,
            e_dissipated: Sensitivity::new(0.0, 0.0, 1.0, 0.0),
            x_max: where_extreme(y[X], stop_x_max, true, d_x),
            x_min: where_extreme(y[X], stop_x_min, false, d_x),
            a_body_peak: where_extreme(a_body.abs(), peak_before, true, d_a_body * a_body.signum()),
            a_body_max: where_extreme(a_body, extremes.a_body_max, true, d_a_body),
            a_body_min: where_extreme(a_body, extremes.a_body_min, false, d_a_body),
            f_base_max: where_extreme(f.base, extremes.f_base_max, true, d_f_base),
            f_base_min: where_extreme(f.base, extremes.f_base_min, false, d_f_base),
            derivatives: rows.map(|r| lift(&r)),
        }
    }
}

/// Partial derivatives of a quantity with respect to `(x, v, E_dissipated, a_base)`:
/// the continuous states and the input.
pub type Sensitivity = nalgebra::RowVector4<f64>;

/// The exact partial derivatives of the Real outputs and of the state derivatives at
/// the present point, in the present mode (the interface Jacobian of SPEC 2.3). The
/// running extremes follow the present point where it is the extreme, and are
/// constant otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensitivities {
    pub x: Sensitivity,
    pub v: Sensitivity,
    pub a_body: Sensitivity,
    pub f_spring: Sensitivity,
    pub f_friction: Sensitivity,
    pub f_base: Sensitivity,
    pub e_dissipated: Sensitivity,
    pub x_max: Sensitivity,
    pub x_min: Sensitivity,
    pub a_body_peak: Sensitivity,
    pub a_body_max: Sensitivity,
    pub a_body_min: Sensitivity,
    pub f_base_max: Sensitivity,
    pub f_base_min: Sensitivity,
    /// Of `d[x, v, E_dissipated]/dt`.
    pub derivatives: [Sensitivity; STATE_LEN],
}

/// A gradient over `(x, v, a_base)` as a [`Sensitivity`] (no dependence on `E`).
fn lift(g: &dynamics::Gradient) -> Sensitivity {
    Sensitivity::new(g[0], g[1], 0.0, g[2])
}

pub mod model_exchange;
mod persist;
pub use model_exchange::ModelExchange;
pub use persist::{decode_parameters, encode_parameters};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_that_starts_on_a_kink_does_not_find_it_again() {
        // 500 J, b0 = 5300 N, x_star = 0.2 m (not exact in binary), tolerance 1e-6: the
        // body crosses x_star slowly and stops soon after, within the next step. The
        // kink the segment starts on was once found again at the start of every step
        // (500 000 events at t = 0.1153 s, then TooManySteps).
        let p = Parameters {
            b0: 5300.0,
            x_star: 0.2,
            v_start: Parameters::impact_velocity(crate::model::parameters::PAPER_MASS, 500.0),
            ..Parameters::default()
        };
        let mut sim = Simulation::new(p, 0.0, 1e-6).unwrap();
        let mut kinks_at_x_star = 0;
        sim.advance_to(2.0, |e| {
            if e.event == Event::FrictionKink(crate::model::KinkSite::RampEnd) {
                kinks_at_x_star += 1;
            }
        })
        .unwrap();
        assert!(sim.event_count < 20, "{} events", sim.event_count);
        assert!(kinks_at_x_star >= 1);
        assert!(sim.outputs().x_max > p.x_star);
    }
}
