//! Simulation state on top of the model and the solver: time, state, friction mode,
//! located events, running extremes and the outputs of SPEC section 2.
//!
//! The integrator steps on its own grid, independent of the times the caller asks
//! for: while the parameters and the inputs stay unchanged, a step may run past the
//! requested time and the state there is taken from the dense output. Only when an
//! input changes does the integrator restart, from the state at that time. The
//! results therefore do not depend on how a co-simulation master slices time, and a
//! master with small communication steps costs one dense-output evaluation per step
//! instead of a restart.
//!
//! The inputs (`a_base`, `F_ext`) are held, or follow the Taylor polynomial a master
//! gives with their derivatives ([`input`]); the model sees them as the drive
//! acceleration of the coupling form ([`crate::model::coupling`]). The base's own
//! motion comes from the frame that moves with the drive, integrated exactly.

use crate::model::coupling::{self, Frame};
use crate::model::dynamics::{
    self, DISSIPATED, Event, MAX_EVENTS, Mode, Piece, STATE_LEN, State, V, X, piece_at,
};
use crate::model::end_stops;
use crate::model::indicators::is_in_valid_range;
use crate::model::{FrictionPiece, ParameterError, Parameters, friction, spring};
use crate::solver::location::{SAMPLE_INTERVALS, StepSamples};
use crate::solver::roots::first_crossing;
use crate::solver::{Integrator, SolverStats, StepError};
use crate::text::RealText;
pub use extremes::{Discrete, Excursion, RunningExtremes};
pub use input::{Drive, Input, Inputs, MAX_INPUT_ORDER, Signal};

/// Relative tolerance used when the caller gives none (SPEC: DefaultExperiment).
pub const DEFAULT_TOLERANCE: f64 = 1e-8;

/// The smallest relative tolerance the integrator is run at: double precision cannot
/// meet a smaller one (each step rounds at ~1e-16, and below ~100 ulp the steps
/// multiply without gaining a digit: the paper's run takes 277 steps at 1e-14, 1662 at
/// 1e-15 and 17059 at 1e-16 for the same 13 digits of x_max; 1e-20 uses up the step
/// budget 9 us into the run). Smaller ones are refused.
pub const MIN_TOLERANCE: f64 = 1e-14;

/// The largest relative tolerance the integrator is run at; a larger one is clamped to
/// it (see [`tolerance_to_use`]). Measured on the paper's run against tolerance 1e-12:
/// at 1e-3 x_min is 1.3e-4 m and a_body_peak 0.2 % off; at 1e-2 they are 2.8e-3 m and
/// 4.6 %, at 0.1 2.9e-3 m and 4.6 %, and at 0.5 x_max is 0.27 m (38 %) too deep. The
/// step count hardly changes above 1e-3 (25 accepted steps at 1e-3, 20 at 1e-2), so a
/// looser tolerance buys nothing but error.
pub const MAX_TOLERANCE: f64 = 1e-3;

/// The relative tolerance the integrator runs at for a `requested` one: refused if it
/// is not finite or below [`MIN_TOLERANCE`], clamped to [`MAX_TOLERANCE`] above it.
pub fn tolerance_to_use(requested: f64) -> Result<f64, SimulationError> {
    if requested.is_finite() && requested >= MIN_TOLERANCE {
        Ok(requested.min(MAX_TOLERANCE))
    } else {
        Err(SimulationError::InvalidTolerance(requested))
    }
}

/// Absolute tolerance of each state component per unit of relative tolerance: the
/// magnitude below which a component is controlled absolutely (1 mm, 1 cm/s, 1 mJ).
const ABSOLUTE_SCALE: State = [1e-3, 1e-2, 1e-3];

/// Internal steps one call of [`Simulation::advance_to`] may take before it gives up,
/// so that no input can make a call run unbounded: about 65 ms of CPU in a release
/// build (1 s unoptimized) on the stiff spring of the robustness tests, 570 ms on a
/// stiff damper (every step locates extremes of a_body there). The paper's
/// whole 2 s impact takes 40 steps, so only absurd input (a stiffness far beyond the
/// model's range, a step of years) reaches it; a shorter communication step then gets
/// further, since the budget is per call.
pub const DEFAULT_MAX_STEPS_PER_ADVANCE: u64 = 100_000;

/// Why the simulation could not do what was asked. The state before the call is kept
/// wherever the error is found before anything changed; see each method.
#[derive(Debug, Clone, PartialEq)]
pub enum SimulationError {
    InvalidParameter(ParameterError),
    /// The relative tolerance must be finite and within
    /// `[MIN_TOLERANCE, MAX_TOLERANCE]` (see [`tolerance_to_use`]).
    InvalidTolerance(f64),
    /// An input, an input's derivative or a target time was NaN or infinite.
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
    /// `start_in_equilibrium`: the spring cannot carry the load `m (g - a_drive)`
    /// anywhere within the search range (`a_drive`: the base's acceleration with the
    /// body held, from `a_base` or `F_ext`).
    NoEquilibrium {
        a_drive: f64,
    },
    /// An input derivative of an order the FMU does not interpolate.
    InputOrder {
        order: i64,
    },
    /// The step budget of one call was used up before the target time.
    TooManySteps {
        t: f64,
        steps: u64,
    },
    /// The solution left the range of finite numbers at `t` (the state there would
    /// not be finite); the simulation stays at the last point that was.
    LeftFiniteRange {
        t: f64,
    },
}

impl std::fmt::Display for SimulationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::InvalidParameter(e) => e.fmt(f),
            Self::InvalidTolerance(t) => {
                write!(
                    f,
                    "tolerance = {} is out of range: the relative tolerance must be at least \
                     {MIN_TOLERANCE:e}, the smallest double precision can meet, and at most \
                     {MAX_TOLERANCE:e}, beyond which the results lose their accuracy",
                    RealText(*t)
                )
            }
            Self::NonFiniteInput { name, value } => {
                write!(
                    f,
                    "{name} = {} is refused: it must be finite",
                    RealText(*value)
                )
            }
            Self::TimeBackwards { now, target } => {
                write!(
                    f,
                    "cannot go back in time from t = {} s to t = {} s",
                    RealText(*now),
                    RealText(*target)
                )
            }
            Self::Solver(e) => e.fmt(f),
            Self::NoEquilibrium { a_drive } => write!(
                f,
                "start_in_equilibrium: the spring carries m (g - a) (the base accelerating at a = {} m/s2) nowhere within {} m of the neutral position",
                RealText(*a_drive),
                crate::model::spring::EQUILIBRIUM_SEARCH
            ),
            Self::InputOrder { order } => write!(
                f,
                "input derivative of order {order} is refused: orders 1 to {MAX_INPUT_ORDER} are interpolated"
            ),
            Self::LeftFiniteRange { t } => write!(
                f,
                "the solution leaves the range of finite numbers at t = {} s",
                RealText(*t)
            ),
            Self::TooManySteps { t, steps } => write!(
                f,
                "gave up at t = {} s after {steps} internal steps in one call (the input is too extreme for the tolerance)",
                RealText(*t)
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
    /// Absolute position and velocity of the base since the start, m and m/s, + down.
    pub x_base: f64,
    pub v_base: f64,
    pub stuck: bool,
    /// `+1` sliding down, `-1` sliding up, `0` stuck.
    pub sliding: i32,
    /// Contacts with an end stop since the start.
    pub stop_contacts: i32,
    /// The smallest distance left to either stroke limit since the start, m
    /// ([`end_stops::stroke_margin`]).
    pub stroke_margin: f64,
    /// The motion has stayed inside the valid range of the restoring force.
    pub in_valid_range: bool,
    /// When it first left that range, s (-1: never).
    pub t_left_valid_range: f64,
    /// When the body last came to rest held by friction, s (-1: never).
    pub t_last_stick: f64,
    /// Half the last swing of `x` between two stops, m: half the distance between
    /// the `x` of the last two stops, while the body moves; 0 before the second stop,
    /// and 0 while friction holds the body (a stuck body has no residual oscillation).
    pub residual_amplitude: f64,
    /// `x` minus the static equilibrium with the base at rest, m.
    pub x_offset: f64,
}

impl Outputs {
    pub fn flags(&self) -> Flags {
        Flags {
            stuck: self.stuck,
            in_valid_range: self.in_valid_range,
        }
    }
}

/// The Boolean outputs of SPEC section 2, as [`Outputs`] has them: they need none of
/// the forces, so they are read on their own ([`Simulation::flags`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Flags {
    pub stuck: bool,
    pub in_valid_range: bool,
}

impl Flags {
    /// The flags of a point in `mode`, with the running extremes up to it.
    fn at(mode: Mode, extremes: &RunningExtremes) -> Self {
        Self {
            stuck: mode == Mode::Stuck,
            in_valid_range: extremes.t_left_valid_range.is_none(),
        }
    }
}

/// Most candidate extremes one step can hold: one per sample bracket, plus the end.
const MAX_STEP_CANDIDATES: usize = SAMPLE_INTERVALS + 1;

/// A point of the trajectory as the running extremes take it: `(time, x, a_body, F_base)`.
type Point = (f64, f64, f64, f64);

/// The points of the integrator's current step where `a_body` and `F_base` may take
/// their extremes: where the jerk vanishes inside the step (located on the dense
/// output), and the end of the step (the left limit: an event may make them jump
/// there). They join the running extremes as the simulation passes them; a restart
/// drops those not yet reached, since that part of the step is never lived.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StepCandidates {
    len: usize,
    /// In time order.
    points: [Point; MAX_STEP_CANDIDATES],
    /// Where the step leaves the valid range of the restoring force, if it does,
    /// located on the dense output.
    left_valid_range: Option<Excursion>,
}

impl Default for StepCandidates {
    fn default() -> Self {
        Self {
            len: 0,
            points: [(0.0, 0.0, 0.0, 0.0); MAX_STEP_CANDIDATES],
            left_valid_range: None,
        }
    }
}

impl StepCandidates {
    fn push(&mut self, point: Point) {
        if self.len < MAX_STEP_CANDIDATES {
            self.points[self.len] = point;
            self.len += 1;
        }
    }

    /// The candidates reached by time `t`.
    fn up_to(&self, t: f64) -> impl Iterator<Item = &Point> {
        self.points[..self.len]
            .iter()
            .take_while(move |(time, _, _, _)| *time <= t)
    }

    /// The exit from the valid range the step has reached by time `t`, if any.
    fn excursion_up_to(&self, t: f64) -> Option<Excursion> {
        self.left_valid_range.filter(|e| e.t <= t)
    }

    /// Notes into `extremes` what the step has reached by time `t`.
    fn note_up_to(&self, t: f64, extremes: &mut RunningExtremes) {
        for &(_, x, a_body, f_base) in self.up_to(t) {
            extremes.note(x, a_body, f_base);
        }
        if let Some(excursion) = self.excursion_up_to(t) {
            extremes.note_excursion(excursion);
        }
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
    /// The inputs as set, anchored where they last changed.
    inputs: Inputs,
    /// The drive acceleration they make ([`Inputs::drive`]), anchored with them.
    drive: Drive,
    /// Inputs set since the simulation last moved (anchored now) that differ from
    /// those it integrates with. They take effect when it moves on
    /// ([`Simulation::settle_inputs`]); until then the outputs show the point they
    /// make, but nothing is recorded: a value replaced before the next step leaves no
    /// trace, and an input set back to the value it had changes nothing at all. The
    /// point they show is computed once, when they are set ([`NewInputs`]).
    new_inputs: Option<NewInputs>,
    /// The frame that moves with the drive, at the drive's anchor (the base is at
    /// `frame - rho * (x, v)`, [`coupling::Frame`]).
    frame: Frame,
    /// Friction mode of the current segment (between events).
    mode: Mode,
    /// Piece of the right-hand side (friction law, end stop) the current segment
    /// integrates with.
    piece: Piece,
    /// The static equilibrium with the base at rest (`R(x) = m g` nearest to 0; 0 if
    /// there is none within the search range): what `x_offset` is measured from.
    x_rest: f64,
    integrator: Integrator<STATE_LEN>,
    /// Current time and the state there.
    time: f64,
    state: State,
    /// Event located at the end of the integrator's current step, not yet reached.
    pending: Option<Event>,
    /// Running extremes over the trajectory up to the start of the integrator's
    /// current step (events and restarts included, both limits).
    extremes: RunningExtremes,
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
    /// acceleration and no external force, and relative tolerance `tolerance`.
    pub fn new(
        params: Parameters,
        start_time: f64,
        tolerance: f64,
    ) -> Result<Self, SimulationError> {
        Self::with_inputs(params, start_time, tolerance, 0.0, 0.0)
    }

    /// As [`Simulation::new`], with base acceleration `a_base` from the start (which
    /// decides the static equilibrium of `start_in_equilibrium`).
    pub fn with_base_acceleration(
        params: Parameters,
        start_time: f64,
        tolerance: f64,
        a_base: f64,
    ) -> Result<Self, SimulationError> {
        Self::with_inputs(params, start_time, tolerance, a_base, 0.0)
    }

    /// As [`Simulation::new`], with the inputs `a_base` and `F_ext` held from the
    /// start; the coupling form of `params` reads one of them (SPEC 2.3).
    pub fn with_inputs(
        params: Parameters,
        start_time: f64,
        tolerance: f64,
        a_base: f64,
        f_ext: f64,
    ) -> Result<Self, SimulationError> {
        params
            .validate()
            .map_err(SimulationError::InvalidParameter)?;
        finite("a_base", a_base)?;
        finite("F_ext", f_ext)?;
        if tolerance_to_use(tolerance) != Ok(tolerance) {
            return Err(SimulationError::InvalidTolerance(tolerance));
        }
        finite("startTime", start_time)?;
        let mut atol = ABSOLUTE_SCALE;
        for a in &mut atol {
            *a *= tolerance;
        }
        let inputs = Inputs::held(start_time, a_base, f_ext);
        let drive = inputs.drive(&params);
        let x = params
            .initial_displacement(drive.value)
            .ok_or(SimulationError::NoEquilibrium {
                a_drive: drive.value,
            })?;
        let state = [x, params.v_start, 0.0];
        let mut sim = Self {
            params,
            inputs,
            drive,
            new_inputs: None,
            frame: Frame::at_start(&params, state[X], state[V]),
            mode: Mode::of_motion(&params, state[X], state[V], drive.value),
            piece: Piece::free(FrictionPiece::Saturated),
            x_rest: resting_position(&params),
            integrator: Integrator::for_tolerance(tolerance, atol),
            time: start_time,
            state,
            pending: None,
            extremes: RunningExtremes::start(state[X], 0.0, 0.0),
            candidates: StepCandidates::default(),
            step_end_jerk: None,
            event_count: 0,
            max_steps_per_advance: DEFAULT_MAX_STEPS_PER_ADVANCE,
        };
        let (a_body, f_base) = sim.restart_here(None, false)?;
        sim.extremes = RunningExtremes::start(state[X], a_body, f_base);
        // The records a run starts with: a body that starts at rest and held has
        // stuck now, one that starts in contact with a stop has begun a contact, and
        // one that starts outside the valid range has left it now.
        sim.extremes
            .note_switch(start_time, state[X], false, None, sim.discrete());
        sim.extremes
            .note_validity(start_time, outside_valid_range_at(&params, state[X]));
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

    /// The friction mode now (the one the inputs just set call for, if any).
    pub fn mode(&self) -> Mode {
        self.shown().mode
    }

    /// The inputs, drive, frame and mode of the present point as the outputs show it:
    /// those the simulation integrates with, or those the inputs set since it last
    /// moved make ([`NewInputs`]).
    #[inline]
    fn shown(&self) -> Shown<'_> {
        match &self.new_inputs {
            None => Shown {
                inputs: &self.inputs,
                drive: &self.drive,
                frame: &self.frame,
                mode: self.mode,
            },
            Some(n) => Shown {
                inputs: &n.inputs,
                drive: &n.drive,
                frame: &n.frame,
                mode: n.mode,
            },
        }
    }

    /// The present value of `input` (on its polynomial, when interpolated).
    pub fn input(&self, input: Input) -> f64 {
        let inputs = self.inputs();
        inputs.signal(input).at(self.time - inputs.anchor)
    }

    /// The present value of `a_base`.
    pub fn base_acceleration(&self) -> f64 {
        self.input(Input::BaseAcceleration)
    }

    /// Whether both inputs are held (no derivatives set): `is_held` of each, by one
    /// test of the bits of all their rates (`+0.0` and `-0.0` are both zero).
    #[inline]
    pub fn inputs_are_held(&self) -> bool {
        let inputs = self.inputs();
        let bits = (inputs.a_base.rates.iter())
            .chain(&inputs.f_ext.rates)
            .fold(0u64, |bits, r| bits | r.to_bits());
        bits << 1 == 0
    }

    /// The inputs as set, with their derivatives, anchored where they last changed.
    pub fn inputs(&self) -> &Inputs {
        self.shown().inputs
    }

    pub fn tolerance(&self) -> f64 {
        self.integrator.rtol()
    }

    pub fn solver_stats(&self) -> SolverStats {
        self.integrator.stats()
    }

    /// Sets the base acceleration from now on (m/s2, + down); see [`Simulation::set_input`].
    pub fn set_base_acceleration(
        &mut self,
        a_base: f64,
    ) -> Result<Option<(Mode, Mode)>, SimulationError> {
        self.set_input(Input::BaseAcceleration, a_base)
    }

    /// Sets the value of `input` from now on; its derivatives (if any were set) stay.
    /// A change of the input the coupling form reads restarts the integrator here and
    /// may break a stuck body away, or stick a body at rest; returns the mode switch
    /// if there is one. NaN or infinite values are refused and change nothing.
    pub fn set_input(
        &mut self,
        input: Input,
        value: f64,
    ) -> Result<Option<(Mode, Mode)>, SimulationError> {
        finite(input.name(), value)?;
        self.change_inputs(|inputs| inputs.signal_mut(input).value = value, true)
    }

    /// Sets the time derivative of order `order` (1 or 2) of `input` from now on:
    /// the input follows its Taylor polynomial from here (`fmi2SetRealInputDerivatives`).
    pub fn set_input_derivative(
        &mut self,
        input: Input,
        order: i64,
        value: f64,
    ) -> Result<Option<(Mode, Mode)>, SimulationError> {
        if !(1..=MAX_INPUT_ORDER as i64).contains(&order) {
            return Err(SimulationError::InputOrder { order });
        }
        finite(input.name(), value)?;
        self.change_inputs(
            |inputs| inputs.signal_mut(input).rates[order as usize - 1] = value,
            true,
        )
    }

    /// Holds both inputs at their present values from now on (their derivatives set
    /// to zero): the end of an interpolated communication step. Not checked against
    /// the model as a value set is: the inputs keep the values they have reached, at
    /// the point the step has just ended on (were the forces not finite there, the
    /// restart that takes the hold would say so, with nothing changed).
    pub fn hold_inputs(&mut self) -> Result<Option<(Mode, Mode)>, SimulationError> {
        self.change_inputs(
            |inputs| {
                inputs.a_base = Signal::held(inputs.a_base.value);
                inputs.f_ext = Signal::held(inputs.f_ext.value);
            },
            false,
        )
    }

    /// Applies `change` to the inputs as set, anchored now. They take effect when
    /// the simulation moves on ([`Simulation::settle_inputs`]); if they are the same
    /// functions of time as those it integrates with, nothing is pending at all.
    /// Returns the mode switch the inputs as set now call for, if there is one. With
    /// `check_model`, inputs at which the model's forces are not finite are refused
    /// and change nothing.
    fn change_inputs(
        &mut self,
        change: impl FnOnce(&mut Inputs),
        check_model: bool,
    ) -> Result<Option<(Mode, Mode)>, SimulationError> {
        let integrated = self.inputs.reanchored(self.time);
        let mut inputs = self.new_inputs.as_ref().map_or(integrated, |n| n.inputs);
        change(&mut inputs);
        let mode_before = self.mode();
        if inputs == integrated {
            self.new_inputs = None;
        } else {
            let mut new = self.shown_with(inputs);
            // Refused at once where the model is not defined (its forces overflow),
            // by the restart that would apply them, prepared here and kept for it and
            // for the outputs. Inputs with the restart of inputs already admitted
            // here ([`Simulation::shown_with`]) were checked then.
            if check_model && new.restart.is_none() {
                new.restart = Some(self.prepare_restart(Some(new.mode), &new.drive)?);
            }
            self.new_inputs = Some(new);
        }
        let mode_after = self.mode();
        Ok((mode_after != mode_before).then_some((mode_before, mode_after)))
    }

    /// Makes the inputs set since the simulation last moved take effect, as it moves
    /// on from here ([`Simulation::advance_to`] does this first). If they change the
    /// drive, the left limit here (the inputs and mode so far) joins the running
    /// extremes, the integrator restarts in the mode the new drive calls for (which
    /// may break a stuck body away, or stick a body at rest), and the right limit
    /// joins them too: the trajectory goes on from it. On an error nothing changes.
    pub fn settle_inputs(&mut self) -> Result<(), SimulationError> {
        let Some(new) = self.new_inputs.as_ref() else {
            return Ok(());
        };
        // Checked before anything changes: refused, the simulation stays as it was.
        let restart = match (new.drive_changed, new.restart) {
            (false, _) => None,
            (true, Some(prepared)) => Some(prepared),
            (true, None) => Some(self.prepare_restart(Some(new.mode), &new.drive)?),
        };
        self.adopt_inputs();
        if let Some(restart) = restart {
            self.commit_restart_noting_right_limit(restart, false);
        }
        Ok(())
    }

    /// Takes the pending inputs (their view made by [`Simulation::shown_with`] here) as
    /// those integrated with from now on, the step closed first if the drive changes
    /// (its reached part and the left limit join the running extremes, the rest is
    /// dropped; the caller then restarts, in the view's mode).
    fn adopt_inputs(&mut self) {
        let Some(new) = self.new_inputs.take() else {
            return;
        };
        if new.drive_changed {
            self.extremes = new.extremes;
            self.candidates = StepCandidates::default();
        }
        self.frame = new.frame;
        self.inputs = new.inputs;
        self.drive = new.drive;
    }

    /// `inputs` (anchored now) applied to the integrated point, as the simulation
    /// takes them when it moves on ([`Simulation::settle_inputs`]) and as the outputs
    /// show them before: the drive they make, the frame, and, if the drive changes,
    /// the running extremes with the step closed here and the mode the new drive
    /// calls for; without restarting the integrator and without recording anything.
    ///
    /// Inputs already pending were applied to the same point (they are dropped
    /// whenever the point changes), so what depends on the point alone is taken from
    /// them: the left limit, and the mode if the drive is the same there.
    fn shown_with(&self, inputs: Inputs) -> NewInputs {
        let drive = inputs.drive(&self.params);
        let drive_changed = drive != self.drive_anchored_now();
        let (mode, extremes) = if drive_changed {
            let a_drive = drive.at(self.time);
            let pending = self.new_inputs.as_ref().filter(|n| n.drive_changed);
            let mode = match pending {
                Some(n) if n.drive.at(self.time).to_bits() == a_drive.to_bits() => n.mode,
                _ => {
                    let [x, v, _] = self.state;
                    Mode::of_motion(&self.params, x, v, a_drive)
                }
            };
            let extremes = pending.map_or_else(|| self.extremes_at_left_limit(), |n| n.extremes);
            (mode, extremes)
        } else {
            (self.mode, self.extremes_up_to_now())
        };
        // The restart here depends on the mode and on the drive's value now, not on
        // its rates: that of pending inputs with both the same stands (a derivative
        // set after its value).
        let a_drive = drive.at(self.time);
        let restart = self.new_inputs.as_ref().and_then(|n| {
            (n.mode == mode && n.drive.at(self.time).to_bits() == a_drive.to_bits())
                .then_some(n.restart)
                .flatten()
        });
        NewInputs {
            inputs,
            drive,
            frame: self.frame_now(),
            mode,
            extremes,
            drive_changed,
            restart,
        }
    }

    /// The running extremes up to the present point of the integrated trajectory:
    /// those up to the start of the current step and the candidates of the step
    /// reached so far.
    fn extremes_up_to_now(&self) -> RunningExtremes {
        let mut extremes = self.extremes;
        self.candidates.note_up_to(self.time, &mut extremes);
        extremes
    }

    /// The present drive polynomial, anchored at the present time.
    fn drive_anchored_now(&self) -> Drive {
        self.inputs.reanchored(self.time).drive(&self.params)
    }

    /// The frame at the present time.
    fn frame_now(&self) -> Frame {
        self.drive.frame_at(&self.frame, self.time)
    }

    /// Ends the integrator's current step at the current time, before a restart: the
    /// candidate extremes reached so far and the point here (the left limit, with the
    /// input and mode so far) join the running extremes; the rest of the step, never
    /// lived, is dropped.
    fn close_step(&mut self) {
        self.extremes = self.extremes_at_left_limit();
        self.candidates = StepCandidates::default();
    }

    /// The running extremes of a step closed here ([`Simulation::close_step`]).
    fn extremes_at_left_limit(&self) -> RunningExtremes {
        let mut extremes = self.extremes_up_to_now();
        if !self.at_a_noted_step_end() {
            let (a_body, f_base) = self.acceleration_and_base_force();
            extremes.note(self.state[X], a_body, f_base);
        }
        extremes
    }

    /// Whether the present point is the end of the integrator's last step, reached
    /// and noted in the running extremes, in that step's segment: then the left limit
    /// here is that end point (the same forces of the same state, mode, piece and
    /// drive), and noting it again would change nothing. The common case of inputs
    /// set at a communication point.
    fn at_a_noted_step_end(&self) -> bool {
        let a_drive = self.drive.at(self.time);
        self.candidates.len == 0
            && self.integrator.has_stepped()
            && self.time == self.integrator.time()
            && self.state == *self.integrator.state()
            && piece_at(&self.params, self.mode, a_drive, &self.state) == self.piece
    }

    /// Restarts the integrator from the current time and state, in `mode`, or in
    /// the mode the state calls for, and keeps the records of the switch
    /// ([`RunningExtremes::note_switch`]; `stopped`: the body has just come to rest
    /// here). Every switch of the mode or the contact in co-simulation is made here.
    ///
    /// Returns the right limit here, `(a_body, F_base)` in the new segment, from the
    /// restart's own evaluation of the forces (the callers that note it in the running
    /// extremes need not evaluate them again).
    fn restart_here(
        &mut self,
        mode: Option<Mode>,
        stopped: bool,
    ) -> Result<(f64, f64), SimulationError> {
        let restart = self.prepare_restart(mode, &self.drive)?;
        Ok(self.commit_restart(restart, stopped))
    }

    /// A restart here with `drive`, in `mode` or the one the state calls for, worked
    /// out before anything changes: its segment (mode and friction piece), the
    /// derivative it starts from and the right limit. Refused, with nothing changed,
    /// where the derivative is not finite.
    fn prepare_restart(
        &self,
        mode: Option<Mode>,
        drive: &Drive,
    ) -> Result<Restart, SimulationError> {
        let (p, y) = (&self.params, &self.state);
        let a_drive = drive.at(self.time);
        let mode = mode.unwrap_or_else(|| Mode::of_motion(p, y[X], y[V], a_drive));
        let piece = piece_at(p, mode, a_drive, y);
        let law = dynamics::Segment::new(p, mode, piece);
        let forces = law.forces(a_drive, y);
        let derivative = law.derivatives_from(&forces, y);
        if !derivative.iter().all(|v| v.is_finite()) {
            return Err(StepError::NonFiniteDerivative { t: self.time }.into());
        }
        Ok(Restart {
            mode,
            piece,
            derivative,
            a_body: forces.body_acceleration(p, a_drive),
            forces,
        })
    }

    /// Makes `restart` (prepared here, [`Simulation::prepare_restart`]) the present
    /// segment and keeps the records of the switch; returns its right limit.
    fn commit_restart(&mut self, restart: Restart, stopped: bool) -> (f64, f64) {
        let before = self.discrete();
        self.pending = None;
        self.candidates = StepCandidates::default();
        self.step_end_jerk = None;
        self.mode = restart.mode;
        self.piece = restart.piece;
        // The restart's evaluation of the right-hand side is the prepared one.
        let restarted = self
            .integrator
            .restart(self.time, self.state, &mut |_, _| restart.derivative);
        debug_assert!(restarted.is_ok(), "the derivative was checked finite");
        self.extremes.note_switch(
            self.time,
            self.state[X],
            stopped,
            Some(before),
            self.discrete(),
        );
        (restart.a_body, restart.forces.base)
    }

    /// [`Simulation::commit_restart`], the right limit then noted in the running
    /// extremes (the trajectory goes on from it).
    fn commit_restart_noting_right_limit(&mut self, restart: Restart, stopped: bool) {
        let (a_body, f_base) = self.commit_restart(restart, stopped);
        self.extremes.note(self.state[X], a_body, f_base);
    }

    /// [`Simulation::restart_here`], the right limit then noted in the running
    /// extremes ([`Simulation::commit_restart_noting_right_limit`]).
    fn restart_noting_right_limit(
        &mut self,
        mode: Option<Mode>,
        stopped: bool,
    ) -> Result<(), SimulationError> {
        let restart = self.prepare_restart(mode, &self.drive)?;
        self.commit_restart_noting_right_limit(restart, stopped);
        Ok(())
    }

    /// The friction mode and end-stop contact of the present segment.
    fn discrete(&self) -> Discrete {
        Discrete {
            mode: self.mode,
            contact: self.piece.contact,
        }
    }

    /// Completes the dense output of `integrator`'s last step, which was taken in the
    /// current mode, friction piece and drive (see [`Integrator::complete_dense_output`]),
    /// keeping its counters: for saving a state, not for a run.
    pub(crate) fn complete_dense_output_of(&self, integrator: &mut Integrator<STATE_LEN>) {
        let (p, mode, piece, drive) = (self.params, self.mode, self.piece, self.drive);
        let stats = integrator.stats();
        let law = dynamics::Segment::new(&p, mode, piece);
        // The drive as take_step evaluates it (a held one by its value).
        let held = drive.is_constant();
        integrator.complete_dense_output(&mut |t, y| {
            law.derivatives(if held { drive.value } else { drive.at(t) }, y)
        });
        integrator.set_stats(stats);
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

    /// [`Simulation::advance_to`] (and [`Simulation::advance_to_first_event`]) in the
    /// common case of a target inside the integrator's current step, with the body
    /// moving and no inputs to settle: the case of [`Simulation::advance`] that only
    /// reads the dense output ([`Simulation::move_within_step`]), no step and no event
    /// to take. `false`, with nothing changed, in every other case (and where the
    /// state there is not finite: `advance` then makes the error).
    #[inline]
    pub fn advance_within_step(&mut self, t_target: f64) -> bool {
        self.mode != Mode::Stuck
            && self.new_inputs.is_none()
            && self.time <= t_target
            && t_target < self.integrator.time()
            && self.move_within_step(t_target).is_ok()
    }

    /// Moves to `t`, inside the integrator's current step, along its dense output:
    /// how the simulation reaches every time inside a step. Refused, with nothing
    /// changed, where the state there is not finite.
    #[inline(always)]
    fn move_within_step(&mut self, t: f64) -> Result<(), SimulationError> {
        let state = self.integrator.dense(t);
        if !state.iter().all(|v| v.is_finite()) {
            return Err(SimulationError::LeftFiniteRange { t });
        }
        self.state = state;
        self.time = t;
        Ok(())
    }

    /// `Ok(true)`: stopped at an event before `t_target` (only with `stop_at_event`).
    fn advance(
        &mut self,
        t_target: f64,
        stepping: Stepping,
        stop_at_event: bool,
        mut on_event: impl FnMut(&EventRecord),
    ) -> Result<bool, SimulationError> {
        // (A target inside the step is finite and not in the past.)
        if stepping == Stepping::OwnGrid && self.advance_within_step(t_target) {
            return Ok(false);
        }
        finite("target time", t_target)?;
        if t_target < self.time {
            return Err(SimulationError::TimeBackwards {
                now: self.time,
                target: t_target,
            });
        }
        self.settle_inputs()?;
        let restart_at_target = stepping == Stepping::RestartAtEachRequest;
        let mut steps = 0u64;
        loop {
            if self.mode == Mode::Stuck {
                // No motion until the drive breaks the body away.
                match self.hold_until(t_target)? {
                    None => return Ok(false),
                    Some(record) => {
                        on_event(&record);
                        if stop_at_event && record.time < t_target {
                            return Ok(true);
                        }
                        continue;
                    }
                }
            }
            let segment_end = self.integrator.time();
            if t_target < segment_end {
                self.move_within_step(t_target)?;
                if restart_at_target {
                    self.close_step();
                    self.restart_here(None, false)?;
                }
                return Ok(false);
            }
            // The simulation reaches the end of the current step.
            self.candidates
                .note_up_to(f64::INFINITY, &mut self.extremes);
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
                    self.restart_here(None, false)?;
                }
                return Ok(false);
            }
            if steps == self.max_steps_per_advance {
                return Err(SimulationError::TooManySteps {
                    t: self.integrator.time(),
                    steps,
                });
            }
            // An interpolated drive is the inputs' polynomial up to `t_target` only:
            // the co-simulation step holds the inputs there, which changes the drive,
            // so the part of a step beyond it would be dropped (and its state read
            // from the dense output). Such steps end at the target.
            let limit = if restart_at_target || !self.drive.is_constant() {
                t_target
            } else {
                f64::INFINITY
            };
            self.take_step(limit, t_target)?;
            steps += 1;
        }
    }

    /// A stuck body up to `t_target`: its state stays, the time moves on. With a
    /// held input nothing else changes. With an interpolated one, `a_body = a_drive`
    /// follows the input (its extremes are the ends and the parabola's vertex), and
    /// the body breaks away where the force needed to hold it reaches the friction
    /// level: then the simulation restarts there sliding and returns the event.
    fn hold_until(&mut self, t_target: f64) -> Result<Option<EventRecord>, SimulationError> {
        if self.drive.is_constant() {
            self.time = t_target;
            return Ok(None);
        }
        let breakaway = self.breakaway_before(t_target);
        let t_end = breakaway.map_or(t_target, |(t, _)| t);
        if let Some(t) = self.drive.stationary_point_within(self.time, t_end) {
            self.time = t;
            self.note_extremes_here();
        }
        self.time = t_end;
        self.note_extremes_here();
        let Some((_, direction)) = breakaway else {
            return Ok(None);
        };
        self.restart_here(Some(direction), false)?;
        self.event_count = self.event_count.saturating_add(1);
        Ok(Some(EventRecord {
            time: self.time,
            event: Event::Breakaway,
            state: self.state,
            mode_before: Mode::Stuck,
            mode_after: direction,
        }))
    }

    /// Where in `(now, t_target]` the drive breaks a stuck body away, and the
    /// direction it slides: the first time `a_drive` reaches the level at which the
    /// force needed to hold the body, `m (g - a_drive) - R(x)`, equals `-f(x)` (it
    /// slides up) or `+f(x)` (down). `a_drive` is a parabola, monotone on each side
    /// of its vertex, so the brackets are the present, the vertex and the target.
    fn breakaway_before(&self, t_target: f64) -> Option<(f64, Mode)> {
        let p = &self.params;
        let x = self.state[X];
        // The spring's and an end stop's push at rest.
        let contact = end_stops::contact_at_rest(p, x);
        let (spring, level) = (
            spring::restoring_force(p, x) + end_stops::stop_force(p, contact, x, 0.0),
            friction::friction_level(p, x),
        );
        // Breakaway down below `a_low`, up above `a_high`.
        let a_low = p.g - (spring + level) / p.m;
        let a_high = p.g - (spring - level) / p.m;
        let drive = self.drive;
        let margin = |t: f64| {
            let a = drive.at(t);
            (a - a_low).min(a_high - a)
        };
        let mut points = [self.time, t_target, t_target];
        if let Some(t) = drive.stationary_point_within(self.time, t_target) {
            points[1] = t;
        }
        let mut g_a = margin(self.time).max(f64::MIN_POSITIVE);
        for pair in points.windows(2) {
            let g_b = margin(pair[1]);
            if g_b <= 0.0 {
                let t = first_crossing(
                    margin,
                    pair[0],
                    g_a,
                    pair[1],
                    g_b,
                    1e-15 * t_target.abs().max(1.0),
                );
                let direction = if drive.at(t) <= a_low {
                    Mode::SlidingDown
                } else {
                    Mode::SlidingUp
                };
                return Some((t, direction));
            }
            g_a = g_b;
        }
        None
    }

    /// One integrator step in the current mode. The step is cut back to the earliest
    /// zero of any event function inside it, and that event left pending; then the
    /// candidate extremes of `a_body` and `F_base` on the part kept are located.
    /// One integrator step, ending no later than `t_limit`, with the events and the
    /// candidate extremes inside it. `t_target` is the time the caller advances to:
    /// if the step ends past it, its dense output is read there.
    fn take_step(&mut self, t_limit: f64, t_target: f64) -> Result<(), SimulationError> {
        // A held input (the common case) makes the drive a constant, and the
        // right-hand side skips the polynomial.
        let drive = self.drive;
        if drive.is_constant() {
            let a = drive.value;
            self.take_step_with(t_limit, t_target, move |_| a)
        } else {
            self.take_step_with(t_limit, t_target, move |t| drive.at(t))
        }
    }

    /// [`Simulation::take_step`] with the drive acceleration `a_drive(t)`.
    fn take_step_with(
        &mut self,
        t_limit: f64,
        t_target: f64,
        a_drive: impl Fn(f64) -> f64 + Copy,
    ) -> Result<(), SimulationError> {
        let (p, mode, piece) = (self.params, self.mode, self.piece);
        let law = dynamics::Segment::new(&p, mode, piece);
        let mut rhs = |t: f64, y: &State| law.derivatives(a_drive(t), y);
        let (events, count) = dynamics::active_events(&p, mode);
        let start = *self.integrator.state();
        let a_start = a_drive(self.integrator.time());
        // Side of each event function at the start; 0 for a kink the step starts on.
        // While sliding, x is strictly monotone until the Stop event ends the segment,
        // so a kink the body is just leaving cannot be crossed again in this segment.
        // Watching it would find a spurious root at the start: the dense output near
        // theta = 0 rounds to x = x_star exactly, and a step that runs past the stop
        // (the continued solution turns back across x_star) hands the root finder a
        // bracket whose first zero is the start itself, so the event repeated forever.
        let mut sides = [1.0; MAX_EVENTS];
        for (side, &event) in sides.iter_mut().zip(&events[..count]) {
            *side = dynamics::event_side(&p, mode, piece, event, a_start, &start);
        }
        self.integrator.step_until(&mut rhs, t_limit)?;
        // Without a damper the jerk is -(R'(x) + sign(v) f'(x)) v / m. When the
        // stiffness has one sign for every x (tanh, linear) and the friction slope of
        // this segment does not oppose it, the jerk keeps one sign while v does (up to
        // the stop that ends the segment): a_body is monotone on the step, its
        // extremes are at the step's ends, and there is nothing to locate inside.
        // In contact with a stop, its spring adds to the stiffness (and must not oppose
        // it either) and its damper is a damper.
        let (k_stop, c_stop) = end_stops::stop_force_gradient(&p, piece.contact);
        let monotone = p.c_v == 0.0
            && c_stop == 0.0
            && spring::stiffness_sign(&p).is_some_and(|sign| {
                sign * mode.direction() * friction::piece_friction_slope(&p, piece.friction) >= 0.0
                    && sign * k_stop >= 0.0
            });
        // The samples of the step, and the event functions' signs on them, say whether
        // anything inside the step is to be located. DOP853's dense output costs 3 more
        // evaluations; it is completed for a step where something is (an event function
        // or the jerk changes sign between samples) or where the caller reads the state
        // inside the step, and the samples are then taken again on it. While it is
        // pending, the middle sample is the cubic Hermite interpolant's, which only
        // decides this.
        if self.integrator.time() > t_target {
            self.integrator.complete_dense_output(&mut rhs);
        }
        let mut samples = StepSamples::of_last_step(&self.integrator, start);
        if self.integrator.dense_pending() {
            let event_inside = sides.iter().zip(&events[..count]).any(|(&side, &event)| {
                side != 0.0
                    && samples.reaches_zero(|y| {
                        side * dynamics::event_function(&p, mode, event, a_start, y)
                    })
            });
            let integrator = &self.integrator;
            let jerk = |theta: f64, y: &State| {
                dynamics::segment_jerk(&p, mode, piece, a_drive(integrator.time_at(theta)), y)
            };
            let extreme_inside = !monotone && samples.has_sign_change(self.step_end_jerk, jerk);
            if event_inside || extreme_inside {
                self.integrator.complete_dense_output(&mut rhs);
                samples = StepSamples::of_last_step(&self.integrator, start);
            }
        }
        // The earliest zero of every event function on the part of the step kept so
        // far: each search is limited to what the ones before it left, so the last cut
        // is the earliest event. Scanning brackets inside the step (not just its ends)
        // sees a kink the body crosses and recrosses before the step ends. (The events
        // of a sliding body do not depend on the drive.)
        let mut earliest = None;
        for (&side, &event) in sides.iter().zip(&events[..count]) {
            if side == 0.0 {
                continue;
            }
            let g = |y: &State| side * dynamics::event_function(&p, mode, event, a_start, y);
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
        let left_valid_range = self.locate_exit_from_valid_range(&start, &mut rhs);
        // Extremes of a_body (and so of F_base = m (g - a_body)) inside the kept part:
        // where the jerk changes sign, located on the dense output; and the end of the
        // step in the mode of the step (the left limit at an event).
        let integrator = &self.integrator;
        let candidates = &mut self.candidates;
        *candidates = StepCandidates::default();
        let point = |t: f64, y: &State| {
            let a = a_drive(t);
            let f = law.forces(a, y);
            (t, y[X], f.body_acceleration(&p, a), f.base)
        };
        self.step_end_jerk = if monotone {
            None
        } else {
            Some(samples.for_each_sign_change(
                integrator,
                self.step_end_jerk,
                |theta, y| {
                    dynamics::segment_jerk(&p, mode, piece, a_drive(integrator.time_at(theta)), y)
                },
                |theta, y| {
                    let t = integrator.time_at(theta);
                    candidates.push(point(t, &y));
                },
            ))
        };
        let end = point(integrator.time(), &samples.end().1);
        // The end last: it is the latest point, and the buffer keeps room for it.
        candidates.len = candidates.len.min(MAX_STEP_CANDIDATES - 1);
        candidates.push(end);
        candidates.left_valid_range = left_valid_range;
        Ok(())
    }

    /// Where the integrator's step (as kept, from `start`) leaves the range in which
    /// the restoring force is valid, if it does: the crossing of the bound, located
    /// on the dense output (each excursion is one). No event and no restart (the
    /// equations stay the same), so the trajectory's bits do not change. A sliding
    /// segment moves `x` monotonically, so a step that starts inside and ends outside
    /// crosses the bound once.
    fn locate_exit_from_valid_range(
        &mut self,
        start: &State,
        rhs: &mut impl FnMut(f64, &State) -> State,
    ) -> Option<Excursion> {
        let p = &self.params;
        let end = self.integrator.state()[X];
        if is_in_valid_range(p, end) || !is_in_valid_range(p, start[X]) {
            return None;
        }
        let (lo, hi) = spring::valid_displacements(p);
        let bound = if end < lo { lo } else { hi };
        // Positive inside, non-positive once past the bound.
        let side = if end < lo { 1.0 } else { -1.0 };
        if self.integrator.dense_pending() {
            self.integrator.complete_dense_output(rhs);
        }
        let integrator = &self.integrator;
        let (t0, t1) = (integrator.time_at(0.0), integrator.time());
        let g_start = (side * (start[X] - bound)).max(f64::MIN_POSITIVE);
        let g_end = side * (end - bound);
        let t = first_crossing(
            |t| side * (integrator.dense(t)[X] - bound),
            t0,
            g_start,
            t1,
            g_end,
            1e-15 * t1.abs().max(1.0),
        );
        Some(Excursion { t, below: end < lo })
    }

    /// Applies the pending event at the end of the integrator's step: records the stop,
    /// decides the new mode and restarts the integrator there.
    fn apply_event(&mut self, event: Event) -> Result<EventRecord, SimulationError> {
        let p = self.params;
        let y = dynamics::snap_to_event(&p, event, *self.integrator.state());
        let mode_before = self.mode;
        self.time = self.integrator.time();
        self.state = y;
        // Saturating: a restored FMU state may start the count anywhere.
        self.event_count = self.event_count.saturating_add(1);
        // A stop decides stick or turn back; a kink keeps the mode. The right limit
        // joins the extremes: a stop can make the acceleration jump.
        self.restart_noting_right_limit(None, event == Event::Stop)?;
        Ok(EventRecord {
            time: self.time,
            event,
            state: y,
            mode_before,
            mode_after: self.mode,
        })
    }

    /// `a_body` and `F_base` at the current time and state, in the current mode.
    /// On the integrated trajectory (the inputs set since it last moved left out).
    fn acceleration_and_base_force(&self) -> (f64, f64) {
        let (a_body, f) = self.forces_in(self.mode, &self.drive);
        (a_body, f.base)
    }

    fn note_extremes_here(&mut self) {
        let (a_body, f_base) = self.acceleration_and_base_force();
        self.extremes.note(self.state[X], a_body, f_base);
    }

    /// `a_body` and the forces at the current time: the outputs that need the model's
    /// forces, as [`Simulation::outputs`] has them, without the running extremes.
    pub fn present_forces(&self) -> (f64, dynamics::Forces) {
        if let Some(r) = self.new_inputs.as_ref().and_then(|n| n.restart) {
            return (r.a_body, r.forces);
        }
        let shown = self.shown();
        self.forces_in(shown.mode, shown.drive)
    }

    /// `a_body` and the forces at the current time and state in `mode` with `drive`.
    fn forces_in(&self, mode: Mode, drive: &Drive) -> (f64, dynamics::Forces) {
        let a_drive = drive.at(self.time);
        let f = dynamics::forces(&self.params, mode, &self.state, a_drive);
        (f.body_acceleration(&self.params, a_drive), f)
    }

    /// The present point: the state in its mode and friction piece, and the running
    /// extremes up to it (those up to the start of the current step and the
    /// candidates of the step reached so far).
    fn present(&self) -> Present<'_> {
        let extremes = match &self.new_inputs {
            None => self.extremes_up_to_now(),
            Some(n) => n.extremes,
        };
        let shown = self.shown();
        let frame = shown.drive.frame_at(shown.frame, self.time);
        Present {
            params: &self.params,
            mode: shown.mode,
            piece: piece_at(
                &self.params,
                shown.mode,
                shown.drive.at(self.time),
                &self.state,
            ),
            x_rest: self.x_rest,
            a_drive: shown.drive.at(self.time),
            state: &self.state,
            base: frame.base(&self.params, self.state[X], self.state[V]),
            extremes,
        }
    }

    /// The latest excursion outside the range in which the restoring-force
    /// characteristic is valid, if it began after the last one this returned (or
    /// [`ModelExchange::excursion_to_report`]): each is returned once, for a warning.
    #[inline]
    pub fn excursion_to_report(&mut self) -> Option<Excursion> {
        // Two integers compared in the common case: fmi2DoStep asks after every step.
        let pending = self.candidates.excursion_up_to(self.time);
        if pending.is_none() && self.extremes.excursions == self.extremes.excursions_reported {
            return None;
        }
        let report = self.extremes.excursion_to_report(pending);
        // The point pending inputs show carries the running extremes: made again.
        if let Some(NewInputs { inputs, .. }) = self.new_inputs.take() {
            self.new_inputs = Some(self.shown_with(inputs));
        }
        report
    }

    /// The Model Exchange event indicators ([`crate::model::indicators`]) at the
    /// present point, relative to this run's own discrete state: its friction mode,
    /// the piece of the friction law it is in, and the sign the jerk takes from here.
    /// The co-simulation has handled every switch up to now, so each indicator is the
    /// (positive) distance to the next switch of its kind, as Model Exchange shows it
    /// right after an event update at this point.
    pub fn event_indicators(&self) -> [f64; crate::model::indicators::EVENT_INDICATORS] {
        use crate::model::indicators::{DiscreteState, event_indicators};
        // As the other outputs: with the inputs set since the simulation last moved.
        let shown = self.shown();
        let a_drive = shown.drive.at(self.time);
        let mut discrete = DiscreteState::with_mode(&self.params, shown.mode, a_drive, &self.state);
        // Leaving the valid range is recorded once, as Model Exchange latches it.
        discrete.in_valid_range = self.present().extremes.t_left_valid_range.is_none();
        event_indicators(&self.params, &discrete, a_drive, &self.state)
    }

    /// `dy/dt` at the present state in the present mode.
    pub fn derivatives(&self) -> State {
        let shown = self.shown();
        dynamics::derivatives(
            &self.params,
            shown.mode,
            shown.drive.at(self.time),
            &self.state,
        )
    }

    /// The outputs of SPEC section 2 at the current time.
    pub fn outputs(&self) -> Outputs {
        self.present().outputs()
    }

    /// The Boolean outputs at the current time, as [`Simulation::outputs`] has them
    /// (the mode and running extremes of [`Simulation::present`], without the rest).
    pub fn flags(&self) -> Flags {
        match &self.new_inputs {
            Some(n) => Flags::at(n.mode, &n.extremes),
            None => Flags::at(self.mode, &self.extremes_up_to_now()),
        }
    }

    /// The partial derivatives of the outputs at the present point (see
    /// [`Sensitivities`]); in co-simulation the inputs are the only knowns.
    pub fn sensitivities(&self) -> Sensitivities {
        self.present().sensitivities()
    }

    /// The time derivatives of the states and inputs at the present point, in the
    /// columns of a [`Sensitivity`]: a sensitivity row times this is the output's
    /// rate of change along the motion (`fmi2GetRealOutputDerivatives`, order 1).
    pub fn state_and_input_rates(&self) -> Sensitivity {
        // One evaluation of the forces: the body's rates, and the base's from them.
        let dy = self.derivatives();
        let shown = self.shown();
        let (_, v_base) = shown.drive.frame_at(shown.frame, self.time).base(
            &self.params,
            self.state[X],
            self.state[V],
        );
        let a_base = coupling::base_acceleration(&self.params, shown.drive.at(self.time), dy[V]);
        let t = self.time - shown.inputs.anchor;
        let input_rate = |s: &Signal| s.shifted(t).rates[0];
        Sensitivity::from_row_slice(&[
            dy[X],
            dy[V],
            dy[DISSIPATED],
            v_base,
            a_base,
            input_rate(&shown.inputs.a_base),
            input_rate(&shown.inputs.f_ext),
        ])
    }
}

/// Inputs set since a simulation last moved (anchored now), with the present point as
/// they show it ([`Simulation::shown_with`]): computed once, when they are set, and
/// read by every output until the simulation moves on or they change again.
#[derive(Debug, Clone, Copy, PartialEq)]
struct NewInputs {
    pub inputs: Inputs,
    /// The drive they make, the frame and the friction mode at the present point.
    drive: Drive,
    frame: Frame,
    mode: Mode,
    /// The running extremes up to the present point (the left limit noted, if the
    /// drive changes).
    extremes: RunningExtremes,
    /// They change the drive: the simulation restarts when it takes them.
    drive_changed: bool,
    /// The restart that takes them, where it has been prepared (to check the inputs
    /// against the model): its forces are what [`Simulation::present_forces`] would
    /// compute, bit for bit.
    restart: Option<Restart>,
}

/// A restart worked out before anything changes ([`Simulation::prepare_restart`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Restart {
    mode: Mode,
    piece: Piece,
    /// The right-hand side at the restart point, in that segment.
    derivative: State,
    /// `a_body` and the forces there, in that segment (its right limit).
    a_body: f64,
    forces: dynamics::Forces,
}

/// The present point's inputs, drive, frame and mode as the outputs show them
/// ([`Simulation::shown`]).
struct Shown<'a> {
    inputs: &'a Inputs,
    drive: &'a Drive,
    frame: &'a Frame,
    mode: Mode,
}

/// The static equilibrium of the body with the base at rest, `R(x) = m g` nearest to
/// 0, m (0 where the spring carries the weight nowhere within the search range):
/// where the body would settle without friction, which `x_offset` is measured from.
pub fn resting_position(p: &Parameters) -> f64 {
    spring::static_equilibrium(p, p.m * p.g).unwrap_or(0.0)
}

/// Where `x` lies relative to the range where the restoring-force characteristic is
/// valid: `None` inside, `Some(true)` below it, `Some(false)` above it.
pub(crate) fn outside_valid_range_at(p: &Parameters, x: f64) -> Option<bool> {
    let (lo, hi) = spring::valid_displacements(p);
    if x < lo {
        Some(true)
    } else if x > hi {
        Some(false)
    } else {
        None
    }
}

/// The present point of a run, co-simulation or Model Exchange: what its outputs and
/// their sensitivities are computed from.
pub(crate) struct Present<'a> {
    pub params: &'a Parameters,
    pub mode: Mode,
    /// The piece of the right-hand side the present segment uses.
    pub piece: Piece,
    /// What `x_offset` is measured from ([`resting_position`]).
    pub x_rest: f64,
    /// The drive acceleration now ([`coupling`]).
    pub a_drive: f64,
    pub state: &'a State,
    /// The base's position and velocity now.
    pub base: (f64, f64),
    /// Running extremes before the present point, which is shown with them in
    /// [`Present::outputs`].
    pub extremes: RunningExtremes,
}

impl Present<'_> {
    /// `x_min` and `x_max` up to now, the present `x` included.
    pub fn displacement_range(&self) -> (f64, f64) {
        self.extremes.displacement_range(self.state[X])
    }

    fn forces(&self) -> dynamics::Forces {
        dynamics::segment_forces(self.params, self.mode, self.piece, self.a_drive, self.state)
    }

    /// The Boolean outputs at this point.
    pub fn flags(&self) -> Flags {
        Flags::at(self.mode, &self.extremes)
    }

    /// The outputs of SPEC section 2 at this point.
    pub fn outputs(&self) -> Outputs {
        let flags = self.flags();
        let forces = self.forces();
        let a_body = forces.body_acceleration(self.params, self.a_drive);
        let extremes = self
            .extremes
            .with_present(self.state[X], a_body, forces.base);
        let (x_min, x_max) = (extremes.x_min, extremes.x_max);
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
            a_body_peak: extremes.a_body_peak(),
            a_body_max: extremes.a_body_max,
            a_body_min: extremes.a_body_min,
            f_base_max: extremes.f_base_max,
            f_base_min: extremes.f_base_min,
            x_base: self.base.0,
            v_base: self.base.1,
            stuck: flags.stuck,
            sliding: self.mode.direction() as i32,
            stop_contacts: i32::try_from(self.extremes.stop_contacts).unwrap_or(i32::MAX),
            stroke_margin: end_stops::stroke_margin(self.params, (x_min, x_max)),
            in_valid_range: flags.in_valid_range,
            t_left_valid_range: self.extremes.t_left_valid_range.unwrap_or(-1.0),
            t_last_stick: self.extremes.t_last_stick.unwrap_or(-1.0),
            residual_amplitude: self.extremes.residual_amplitude(self.mode),
            x_offset: self.state[X] - self.x_rest,
        }
    }

    /// A gradient over `(x, v, a_drive)` as a [`Sensitivity`]: `a_drive` maps to the
    /// input of the coupling form.
    fn lift(&self, g: &dynamics::Gradient) -> Sensitivity {
        let mut s = Sensitivity::zeros();
        s[column::X] = g[0];
        s[column::V] = g[1];
        let input = match Input::active(self.params) {
            Input::BaseAcceleration => column::A_BASE,
            Input::ExternalForce => column::F_EXT,
        };
        s[input] = g[2] * coupling::drive_per_input(self.params);
        s
    }

    /// The sensitivities at this point (see [`Sensitivities`]).
    pub fn sensitivities(&self) -> Sensitivities {
        let (p, mode, piece, a_drive, y) =
            (self.params, self.mode, self.piece, self.a_drive, self.state);
        let extremes = self.extremes;
        let f = self.forces();
        let g = dynamics::segment_force_gradients(p, mode, piece, y);
        let a_body = f.body_acceleration(p, a_drive);
        let rho = coupling::body_share(p);
        let d_drive = self.lift(&dynamics::Gradient::new(0.0, 0.0, 1.0));
        let d_relative = self.lift(&g.relative_acceleration);
        // a_body = a_drive + (1 - rho) x''; a_b = a_drive - rho x''
        let d_a_body = d_drive + d_relative * (1.0 - rho);
        let d_a_base = d_drive - d_relative * rho;
        let d_f_base = self.lift(&g.base);
        let zero = Sensitivity::zeros();
        let where_extreme = |present: f64, extreme: f64, is_max: bool, d: Sensitivity| {
            let reached = if is_max {
                present >= extreme
            } else {
                present <= extreme
            };
            if reached { d } else { zero }
        };
        let unit = |c: usize| {
            let mut s = Sensitivity::zeros();
            s[c] = 1.0;
            s
        };
        let d_x = unit(column::X);
        let peak_before = extremes.a_body_peak();
        let rows = dynamics::segment_derivative_gradients(p, mode, piece, a_drive, y);
        Sensitivities {
            x: d_x,
            v: unit(column::V),
            a_body: d_a_body,
            f_spring: self.lift(&g.spring),
            f_friction: self.lift(&g.friction),
            f_base: d_f_base,
            e_dissipated: unit(column::E_DISSIPATED),
            x_max: where_extreme(y[X], extremes.x_max, true, d_x),
            x_min: where_extreme(y[X], extremes.x_min, false, d_x),
            a_body_peak: where_extreme(a_body.abs(), peak_before, true, d_a_body * a_body.signum()),
            a_body_max: where_extreme(a_body, extremes.a_body_max, true, d_a_body),
            a_body_min: where_extreme(a_body, extremes.a_body_min, false, d_a_body),
            f_base_max: where_extreme(f.base, extremes.f_base_max, true, d_f_base),
            f_base_min: where_extreme(f.base, extremes.f_base_min, false, d_f_base),
            x_base: unit(column::X_BASE),
            v_base: unit(column::V_BASE),
            // The nearer limit's side, where the present x is that side's extreme.
            stroke_margin: {
                let (x_min, x_max) = self.displacement_range();
                let below = p.x_stroke_max - x_max;
                let above = x_min - p.x_stroke_min;
                if below <= above {
                    where_extreme(y[X], extremes.x_max, true, -d_x)
                } else {
                    where_extreme(y[X], extremes.x_min, false, d_x)
                }
            },
            derivatives: [
                self.lift(&rows[0]),
                self.lift(&rows[1]),
                self.lift(&rows[2]),
                unit(column::V_BASE),
                d_a_base,
            ],
        }
    }
}

/// The columns of a [`Sensitivity`]: the Model Exchange states, then the inputs.
pub mod column {
    pub const X: usize = 0;
    pub const V: usize = 1;
    pub const E_DISSIPATED: usize = 2;
    pub const X_BASE: usize = 3;
    pub const V_BASE: usize = 4;
    pub const A_BASE: usize = 5;
    pub const F_EXT: usize = 6;
    /// Number of columns.
    pub const COUNT: usize = 7;
}

/// Partial derivatives of a quantity with respect to the continuous states of Model
/// Exchange `(x, v, E_dissipated, x_base, v_base)` and the inputs `(a_base, F_ext)`,
/// in the order of [`mod@column`].
pub type Sensitivity = nalgebra::RowSVector<f64, { column::COUNT }>;

/// Number of Model Exchange states: the body's `[x, v, E_dissipated]` and the base's
/// `[x_base, v_base]`.
pub const ME_STATE_LEN: usize = STATE_LEN + 2;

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
    pub x_base: Sensitivity,
    pub v_base: Sensitivity,
    pub stroke_margin: Sensitivity,
    /// Of `d[x, v, E_dissipated, x_base, v_base]/dt`.
    pub derivatives: [Sensitivity; ME_STATE_LEN],
}

mod extremes;
pub mod input;

pub mod model_exchange;
mod persist;
pub use model_exchange::ModelExchange;
pub(crate) use persist::check_mode_agrees_with_v;
pub use persist::{decode_parameters, encode_parameters};

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's isolator at rest in its static equilibrium, with `friction_model`:
    /// how a vibration run starts.
    pub(super) fn at_rest_in_equilibrium(
        friction_model: crate::model::FrictionModel,
    ) -> Parameters {
        Parameters {
            friction_model,
            start_in_equilibrium: true,
            v_start: 0.0,
            ..Parameters::default()
        }
    }

    #[test]
    fn the_view_of_pending_inputs_is_what_applying_them_afresh_gives() {
        // The signal loop of the batch runner (value, slope, step, hold) with the
        // paper's isolator without friction, shaken hard enough to leave the valid
        // range of the restoring force again and again (the excursions are reported
        // after each step, which changes the running extremes the view carries).
        // After every call the view kept for the pending inputs must equal the one
        // made from the integrated point alone: exactly, as every output reads it.
        let p = at_rest_in_equilibrium(crate::model::FrictionModel::None);
        let mut sim = Simulation::new(p, 0.0, DEFAULT_TOLERANCE).unwrap();
        let fresh = |sim: &Simulation| {
            if let Some(n) = sim.new_inputs {
                let mut bare = *sim;
                bare.new_inputs = None;
                let afresh = bare.shown_with(n.inputs);
                assert_eq!(
                    NewInputs { restart: None, ..n },
                    afresh,
                    "t = {}",
                    sim.time()
                );
                // The restart kept with them is the one prepared afresh, and its
                // forces are those the outputs would compute.
                if let Some(kept) = n.restart {
                    let mut unknown = *sim;
                    unknown.new_inputs = Some(NewInputs { restart: None, ..n });
                    let prepared = unknown.prepare_restart(Some(n.mode), &n.drive);
                    assert_eq!(Ok(kept), prepared, "t = {}", sim.time());
                    let forces = (kept.a_body, kept.forces);
                    assert_eq!(forces, unknown.present_forces(), "t = {}", sim.time());
                }
            }
        };
        let (dt, mut reported) = (1e-3, 0);
        let sample = |k: usize| 20.0 * (k as f64 * 0.37).sin() + 10.0 * (k as f64 * 0.011).cos();
        for k in 0..3000 {
            sim.set_base_acceleration(sample(k)).unwrap();
            fresh(&sim);
            let slope = (sample(k + 1) - sample(k)) / dt;
            sim.set_input_derivative(Input::BaseAcceleration, 1, slope)
                .unwrap();
            fresh(&sim);
            sim.advance_to((k + 1) as f64 * dt, |_| {}).unwrap();
            sim.hold_inputs().unwrap();
            fresh(&sim);
            reported += usize::from(sim.excursion_to_report().is_some());
            fresh(&sim);
        }
        assert!(reported >= 2, "{reported} excursions reported");
    }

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
