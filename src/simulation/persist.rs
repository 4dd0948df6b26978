//! Writing and reading a whole [`Simulation`] as words (for FMU state serialization).

use super::{
    DEFAULT_MAX_STEPS_PER_ADVANCE, Excursion, Inputs, MAX_STEP_CANDIDATES, RunningExtremes, Signal,
    Simulation, StepCandidates,
};
use crate::model::coupling::Frame;
use crate::model::dynamics::{self, Event, Mode, Piece, piece_at};
use crate::model::end_stops::Contact;
use crate::model::indicators::DiscreteState;
use crate::model::{FrictionModel, FrictionPiece, KinkSite, Parameters, SpringModel, StopLaw};
use crate::persist::{DecodeError, WordReader, WordWriter};
use crate::solver::Integrator;

const MODES: [Mode; 3] = [Mode::SlidingDown, Mode::SlidingUp, Mode::Stuck];
const EVENTS: [Event; 8] = [
    Event::Stop,
    Event::FrictionKink(KinkSite::RampStart),
    Event::FrictionKink(KinkSite::RampEnd),
    Event::Breakaway,
    Event::CompressionLimit,
    Event::ReboundLimit,
    Event::CompressionSeparation,
    Event::ReboundSeparation,
];

/// Writes a piece of the right-hand side: friction piece, then contact.
fn encode_piece(piece: &Piece, w: &mut WordWriter) {
    w.u64(code_of(&FrictionPiece::ALL, &piece.friction));
    w.u64(code_of(&Contact::ALL, &piece.contact));
}

fn decode_piece(r: &mut WordReader) -> Result<Piece, DecodeError> {
    Ok(Piece {
        friction: FrictionPiece::ALL[r.index(3, "friction piece")? as usize],
        contact: Contact::ALL[r.index(Contact::ALL.len() as u64, "end stop contact")? as usize],
    })
}

/// Writes an optional time: a flag, then the time if there is one.
fn encode_time(t: Option<f64>, w: &mut WordWriter) {
    match t {
        None => w.u64(0),
        Some(t) => {
            w.u64(1);
            w.f64(t);
        }
    }
}

fn decode_time(r: &mut WordReader, name: &str) -> Result<Option<f64>, DecodeError> {
    Ok(match r.index(2, name)? {
        0 => None,
        _ => Some(r.finite(name)?),
    })
}

fn code_of<T: PartialEq>(table: &[T], value: &T) -> u64 {
    table.iter().position(|t| t == value).expect("in table") as u64
}

/// Writes the parameters, in field order.
pub fn encode_parameters(p: &Parameters, w: &mut WordWriter) {
    w.f64s(&[p.m, p.g, p.h, p.k, p.d, p.a, p.x0, p.l1, p.l2, p.c1, p.c2]);
    w.f64s(&[p.alpha1, p.alpha2, p.c_lin, p.b0, p.x_star, p.c_v]);
    w.f64s(&[p.x_start, p.v_start, p.m_base]);
    w.f64s(&[
        p.x_stroke_max,
        p.x_stroke_min,
        p.k_stop,
        p.c_stop,
        p.stop_exponent,
    ]);
    w.u64(p.spring_model as u64);
    w.u64(p.friction_model as u64);
    w.u64(p.stop_law as u64);
    w.bool(p.start_in_equilibrium);
    w.bool(p.end_stops);
}

/// Reads parameters and checks them with [`Parameters::validate`].
pub fn decode_parameters(r: &mut WordReader) -> Result<Parameters, DecodeError> {
    let mut p = Parameters::default();
    for field in [
        &mut p.m,
        &mut p.g,
        &mut p.h,
        &mut p.k,
        &mut p.d,
        &mut p.a,
        &mut p.x0,
        &mut p.l1,
        &mut p.l2,
        &mut p.c1,
        &mut p.c2,
        &mut p.alpha1,
        &mut p.alpha2,
        &mut p.c_lin,
        &mut p.b0,
        &mut p.x_star,
        &mut p.c_v,
        &mut p.x_start,
        &mut p.v_start,
        &mut p.m_base,
        &mut p.x_stroke_max,
        &mut p.x_stroke_min,
        &mut p.k_stop,
        &mut p.c_stop,
        &mut p.stop_exponent,
    ] {
        *field = r.f64()?;
    }
    let spring = r.u64()?;
    p.spring_model = i32::try_from(spring)
        .ok()
        .and_then(SpringModel::from_index)
        .ok_or_else(|| DecodeError(format!("spring_model code {spring} is invalid")))?;
    let friction = r.u64()?;
    p.friction_model = i32::try_from(friction)
        .ok()
        .and_then(FrictionModel::from_index)
        .ok_or_else(|| DecodeError(format!("friction_model code {friction} is invalid")))?;
    let law = r.u64()?;
    p.stop_law = i32::try_from(law)
        .ok()
        .and_then(StopLaw::from_index)
        .ok_or_else(|| DecodeError(format!("stop_law code {law} is invalid")))?;
    p.start_in_equilibrium = r.bool()?;
    p.end_stops = r.bool()?;
    p.validate().map_err(|e| DecodeError(e.to_string()))?;
    Ok(p)
}

/// Writes both inputs: anchor, then value and derivatives of each.
pub(crate) fn encode_inputs(i: &Inputs, w: &mut WordWriter) {
    w.f64(i.anchor);
    for s in [&i.a_base, &i.f_ext] {
        w.f64(s.value);
        w.f64s(&s.rates);
    }
}

pub(crate) fn decode_inputs(r: &mut WordReader) -> Result<Inputs, DecodeError> {
    let anchor = r.finite("input anchor time")?;
    let mut signal = |name: &str| -> Result<Signal, DecodeError> {
        Ok(Signal {
            value: r.finite(name)?,
            rates: r.finite_array(name)?,
        })
    };
    Ok(Inputs {
        anchor,
        a_base: signal("a_base")?,
        f_ext: signal("F_ext")?,
    })
}

/// Writes an optional excursion: a flag, then its time and side.
fn encode_excursion(e: Option<Excursion>, w: &mut WordWriter) {
    encode_time(e.map(|e| e.t), w);
    if let Some(e) = e {
        w.bool(e.below);
    }
}

fn decode_excursion(r: &mut WordReader, name: &str) -> Result<Option<Excursion>, DecodeError> {
    match decode_time(r, name)? {
        None => Ok(None),
        Some(t) => Ok(Some(Excursion {
            t,
            below: r.bool()?,
        })),
    }
}

/// Writes the running extremes: those of `x`, `a_body` and `F_base`, then the
/// records (contacts, the exit from the valid range, the last stick, the last two
/// stops, the excursions outside the valid range and those reported).
pub(crate) fn encode_extremes(e: &RunningExtremes, w: &mut WordWriter) {
    w.f64s(&[e.x_max, e.x_min]);
    w.f64s(&[e.a_body_max, e.a_body_min, e.f_base_max, e.f_base_min]);
    w.u64(u64::from(e.stop_contacts));
    encode_time(e.t_left_valid_range, w);
    encode_time(e.t_last_stick, w);
    for x in e.last_stops {
        encode_time(x, w);
    }
    w.u64(u64::from(e.excursions));
    encode_excursion(e.last_excursion, w);
    w.bool(e.outside_valid_range);
    w.u64(u64::from(e.excursions_reported));
}

pub(crate) fn decode_extremes(r: &mut WordReader) -> Result<RunningExtremes, DecodeError> {
    let count = |r: &mut WordReader, name: &str| -> Result<u32, DecodeError> {
        Ok(r.index(u64::from(u32::MAX) + 1, name)? as u32)
    };
    let extremes = RunningExtremes {
        x_max: r.finite("x_max")?,
        x_min: r.finite("x_min")?,
        a_body_max: r.finite("a_body_max")?,
        a_body_min: r.finite("a_body_min")?,
        f_base_max: r.finite("F_base_max")?,
        f_base_min: r.finite("F_base_min")?,
        stop_contacts: count(r, "stop_contacts")?,
        t_left_valid_range: decode_time(r, "t_left_valid_range")?,
        t_last_stick: decode_time(r, "t_last_stick")?,
        last_stops: [
            decode_time(r, "x at a stop")?,
            decode_time(r, "x at a stop")?,
        ],
        excursions: count(r, "excursions")?,
        last_excursion: decode_excursion(r, "the latest excursion")?,
        outside_valid_range: r.bool()?,
        excursions_reported: count(r, "excursions reported")?,
    };
    check_extremes(&extremes, None)?;
    Ok(extremes)
}

/// Writes a Model Exchange discrete state: mode, piece, jerk sign, validity.
pub(crate) fn encode_discrete(d: &DiscreteState, w: &mut WordWriter) {
    w.u64(code_of(&MODES, &d.mode));
    encode_piece(&d.piece, w);
    w.bool(d.jerk_sign > 0.0);
    w.bool(d.in_valid_range);
}

pub(crate) fn decode_discrete(r: &mut WordReader) -> Result<DiscreteState, DecodeError> {
    let mode = MODES[r.index(3, "friction mode")? as usize];
    let piece = decode_piece(r)?;
    let jerk_sign = if r.bool()? { 1.0 } else { -1.0 };
    let in_valid_range = r.bool()?;
    Ok(DiscreteState {
        mode,
        piece,
        jerk_sign,
        in_valid_range,
    })
}

impl Simulation {
    /// Writes the complete simulation, so that [`Simulation::decode`] continues it
    /// bit for bit.
    pub fn encode(&self, w: &mut WordWriter) {
        encode_parameters(&self.params, w);
        encode_inputs(&self.inputs, w);
        w.f64s(&[self.frame.x, self.frame.v]);
        w.u64(code_of(&MODES, &self.mode));
        encode_piece(&self.piece, w);
        // The integrator is saved with its dense output complete (the format keeps no
        // stages). A step whose dense output is still pending ends at the current time
        // and is never read again; completing it on a copy, with the counters as they
        // were, changes nothing the run would have done.
        let mut integrator = self.integrator;
        if integrator.dense_pending() {
            self.complete_dense_output_of(&mut integrator);
        }
        integrator.encode(w);
        w.f64(self.time);
        w.f64s(&self.state);
        match self.pending {
            None => w.u64(0),
            Some(e) => w.u64(1 + code_of(&EVENTS, &e)),
        }
        encode_extremes(&self.extremes, w);
        w.u64(self.candidates.len as u64);
        for &(time, x, a_body, f_base) in &self.candidates.points[..self.candidates.len] {
            w.f64s(&[time, x, a_body, f_base]);
        }
        encode_excursion(self.candidates.left_valid_range, w);
        match self.step_end_jerk {
            None => w.u64(0),
            Some(j) => {
                w.u64(1);
                w.f64(j);
            }
        }
        w.u64(self.event_count);
        w.u64(self.max_steps_per_advance);
        match &self.new_inputs {
            None => w.u64(0),
            Some(new) => {
                w.u64(1);
                encode_inputs(&new.inputs, w);
            }
        }
    }

    /// Reads a simulation written by [`Simulation::encode`], checking every value.
    pub fn decode(r: &mut WordReader) -> Result<Self, DecodeError> {
        let params = decode_parameters(r)?;
        let inputs = decode_inputs(r)?;
        let frame = Frame {
            x: r.finite("frame position")?,
            v: r.finite("frame velocity")?,
        };
        let mode = MODES[r.index(3, "friction mode")? as usize];
        let piece = decode_piece(r)?;
        let integrator_start = r.position();
        let integrator = Integrator::decode(r)?;
        let integrator_words = r.read_since(integrator_start);
        let time = r.finite("time")?;
        let state = r.finite_array("state")?;
        let pending = match r.index(EVENTS.len() as u64 + 1, "pending event")? {
            0 => None,
            code => Some(EVENTS[code as usize - 1]),
        };
        let extremes = decode_extremes(r)?;
        let mut candidates = StepCandidates::default();
        let len = r.index(
            MAX_STEP_CANDIDATES as u64 + 1,
            "number of candidate extremes",
        )?;
        for _ in 0..len {
            let time = r.finite("time of a candidate extreme")?;
            // In time order, as a step lists them (the outputs take them in order).
            if candidates.len > 0 && time < candidates.points[candidates.len - 1].0 {
                return Err(DecodeError(
                    "candidate extremes are not in time order".into(),
                ));
            }
            let x = r.finite("x at a candidate extreme")?;
            let a_body = r.finite("a_body at a candidate extreme")?;
            let f_base = r.finite("F_base at a candidate extreme")?;
            candidates.push((time, x, a_body, f_base));
        }
        candidates.left_valid_range = decode_excursion(r, "exit from the valid range")?;
        let step_end_jerk = match r.index(2, "jerk flag")? {
            0 => None,
            _ => Some(r.finite("jerk at the step end")?),
        };
        let event_count = r.u64()?;
        // The work one call may do: a state must not lift the bound (a foreign or
        // corrupted one could otherwise make a single step run for ever).
        let max_steps_per_advance = r.u64()?;
        if !(1..=DEFAULT_MAX_STEPS_PER_ADVANCE).contains(&max_steps_per_advance) {
            return Err(DecodeError(format!(
                "step budget {max_steps_per_advance} is out of range: 1 to \
                 {DEFAULT_MAX_STEPS_PER_ADVANCE} is required"
            )));
        }
        let new_inputs = match r.index(2, "new-inputs flag")? {
            0 => None,
            _ => Some(decode_inputs(r)?),
        };
        let mut sim = Self {
            params,
            inputs,
            drive: inputs.drive(&params),
            new_inputs: None,
            frame,
            mode,
            piece,
            x_rest: super::resting_position(&params),
            integrator,
            time,
            state,
            pending,
            extremes,
            candidates,
            step_end_jerk,
            event_count,
            max_steps_per_advance,
        };
        // The point they show is derived, not stored.
        sim.new_inputs = new_inputs.map(|inputs| sim.shown_with(inputs));
        check_consistency(&sim, integrator_words)?;
        Ok(sim)
    }
}

/// Where the stepper's words lie in what [`Integrator::encode`] writes: the method's
/// tag, then `StepperBase::encode` (rtol, atol[3], max_step, t, y[3], f[3], h, t_old,
/// h_dense, ...).
const ATOL_WORDS: std::ops::Range<usize> = 2..5;
const MAX_STEP_WORD: usize = 5;
const DERIVATIVE_WORDS: std::ops::Range<usize> = 10..13;
const STEP_SIZE_WORD: usize = 13;
const STEP_START_WORD: usize = 14;
const STEP_LENGTH_WORD: usize = 15;

fn refuse(what: impl Into<String>) -> DecodeError {
    DecodeError(what.into())
}

/// The friction mode agrees with the sign of `v`: held by static friction means at
/// rest (the Stuck mode integrates `v' = 0`), sliding down means `v >= 0` (`v = 0` at a
/// breakaway), sliding up `v <= 0`. For the simulation and the Model Exchange model.
pub(crate) fn check_mode_agrees_with_v(mode: Mode, v: f64) -> Result<(), DecodeError> {
    let agrees = match mode {
        Mode::Stuck => v == 0.0,
        Mode::SlidingDown => v >= 0.0,
        Mode::SlidingUp => v <= 0.0,
    };
    if agrees {
        Ok(())
    } else {
        Err(refuse(format!(
            "friction mode {mode:?} disagrees with v = {v:e} m/s"
        )))
    }
}

/// The running extremes are ordered (each maximum at least its minimum), and the
/// records' times, if given, are not after `now` (if known).
pub(crate) fn check_extremes(e: &RunningExtremes, now: Option<f64>) -> Result<(), DecodeError> {
    for (name, max, min) in [
        ("x", e.x_max, e.x_min),
        ("a_body", e.a_body_max, e.a_body_min),
        ("F_base", e.f_base_max, e.f_base_min),
    ] {
        // (Decoded finite: no NaN to compare.)
        if max < min {
            return Err(refuse(format!(
                "running extremes of {name}: maximum {max:e} below minimum {min:e}"
            )));
        }
    }
    // The records agree with each other: each excursion has its start, the first is
    // the exit from the valid range, none is reported before it began, and the last
    // two stops fill from the latest.
    if (e.excursions == 0) != e.last_excursion.is_none()
        || (e.excursions == 0) != e.t_left_valid_range.is_none()
        || e.excursions_reported > e.excursions.saturating_add(1)
        || (e.last_stops[0].is_some() && e.last_stops[1].is_none())
    {
        return Err(refuse(
            "the records of the excursions outside the valid range, or of the stops, \
             disagree with each other"
                .to_owned(),
        ));
    }
    if let Some(now) = now {
        for (name, t) in [
            ("t_left_valid_range", e.t_left_valid_range),
            ("t_last_stick", e.t_last_stick),
            ("the latest excursion", e.last_excursion.map(|x| x.t)),
        ] {
            if let Some(t) = t
                && t > now
            {
                return Err(refuse(format!(
                    "{name} = {t:e} s is after the state's time {now:e} s"
                )));
            }
        }
    }
    Ok(())
}

/// Whether `a` and `b` agree to within what the integrator's tolerances allow for a
/// value it computes twice along two paths (the cubic Hermite interpolant a state may
/// have been read from, and the complete dense output it is saved with): a thousand
/// times the error it controls per step.
fn agree(a: &[f64; 3], b: &[f64; 3], rtol: f64, atol: &[f64; 3]) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() <= 1e3 * (atol[i] + rtol * a[i].abs().max(b[i].abs())))
}

/// The consistency of a decoded [`Simulation`]: every field the next step relies on
/// agrees with the others as a run leaves them. A state that does not was not written
/// by this FMU (or was changed since), and would continue arbitrarily; it is refused
/// with the field named. `integrator_words` are the integrator's words as read.
fn check_consistency(sim: &Simulation, integrator_words: &[u64]) -> Result<(), DecodeError> {
    let [x, v, _] = sim.state;
    let integrator = &sim.integrator;
    let word = |i: usize| f64::from_bits(integrator_words[i]);
    // The integrator's tolerances are those of the run's tolerance (Simulation::new).
    let rtol = integrator.rtol();
    let mut atol = [0.0; 3];
    for (k, i) in ATOL_WORDS.enumerate() {
        atol[k] = word(i);
        if atol[k] != super::ABSOLUTE_SCALE[k] * rtol {
            return Err(refuse(format!(
                "solver absolute tolerance {:e} of state {k} is not the one of the relative \
                 tolerance {rtol:e}",
                atol[k]
            )));
        }
    }
    super::tolerance_to_use(rtol)
        .ok()
        .filter(|&t| t == rtol)
        .ok_or_else(|| refuse(format!("solver tolerance {rtol:e} is out of range")))?;
    // The simulation never limits the solver's step (Integrator::for_tolerance).
    let max_step = word(MAX_STEP_WORD);
    if max_step != f64::INFINITY {
        return Err(refuse(format!(
            "solver maximum step {max_step:e} s: this FMU does not limit the step"
        )));
    }
    // The next step's size: 0 where the solver is to choose it (after a restart),
    // otherwise one the solver takes at the current time.
    let h = word(STEP_SIZE_WORD);
    if h != 0.0 && (!h.is_finite() || integrator.check_step_size(h).is_err()) {
        return Err(refuse(format!(
            "solver step size {h:e} s: 0 or a finite step above the resolution of t is \
             required"
        )));
    }
    // The last step, as taken and as far as it was kept (shortened to a time limit or
    // an event).
    let (t_old, h_dense) = (word(STEP_START_WORD), word(STEP_LENGTH_WORD));
    let t_end = integrator.time();
    if !(h_dense >= 0.0 && t_old <= t_end && t_end <= t_old + h_dense) {
        return Err(refuse(format!(
            "solver step [{t_old:e}, {t_end:e}] s of length {h_dense:e} s is not a step"
        )));
    }
    check_mode_agrees_with_v(sim.mode, v)?;
    // The integrator's time against the simulation's: a stuck body's integrator waits
    // at the point it stuck (or broke away and stuck again), with the state there; a
    // moving body is within the integrator's last step, at its end with its state, or
    // inside it where the dense output puts it.
    if sim.mode == Mode::Stuck {
        if t_end > sim.time {
            return Err(refuse(format!(
                "time {:e} s of a stuck body is before its solver's time {t_end:e} s",
                sim.time
            )));
        }
        if sim.state != *integrator.state() {
            return Err(refuse(
                "state of a stuck body is not where its solver holds it",
            ));
        }
    } else {
        if !(t_old <= sim.time && sim.time <= t_end) {
            return Err(refuse(format!(
                "time {:e} s is outside the solver's step [{t_old:e}, {t_end:e}] s",
                sim.time
            )));
        }
        if sim.time == t_end {
            if sim.state != *integrator.state() {
                return Err(refuse("state is not the solver's state at its time"));
            }
        } else if !agree(&sim.state, &integrator.dense(sim.time), rtol, &atol) {
            return Err(refuse(
                "state is not the solver's dense output at the state's time",
            ));
        }
        // (dense() at the step's end returns the state itself: the interpolant there.)
        if h_dense > 0.0
            && !agree(
                integrator.state(),
                &integrator.dense_theta((t_end - t_old) / h_dense),
                rtol,
                &atol,
            )
        {
            return Err(refuse(
                "solver dense output does not end at the solver's state",
            ));
        }
    }
    // The derivative the next step starts from (first-same-as-last) is the segment's
    // right-hand side at the solver's point, but after a step shortened to a located
    // event (the event restarts the solver, with a new derivative).
    if sim.pending.is_none() {
        let y = integrator.state();
        let rhs =
            dynamics::segment_derivatives(&sim.params, sim.mode, sim.piece, sim.drive.at(t_end), y);
        let f = [
            word(DERIVATIVE_WORDS.start),
            word(DERIVATIVE_WORDS.start + 1),
            word(DERIVATIVE_WORDS.start + 2),
        ];
        if !(0..3).all(|i| (f[i] - rhs[i]).abs() <= 1e-6 * f[i].abs().max(rhs[i].abs()).max(1.0)) {
            return Err(refuse(format!(
                "solver derivative {f:?} is not the right-hand side {rhs:?} at its state"
            )));
        }
    }
    // The piece of the right-hand side is the one at the state, but where a located
    // event (the switch to the next piece) is pending.
    if sim.pending.is_none()
        && sim.piece != piece_at(&sim.params, sim.mode, sim.drive.at(sim.time), &sim.state)
    {
        return Err(refuse(format!(
            "friction piece / end stop contact {:?} is not the one at x = {x:e} m",
            sim.piece
        )));
    }
    // A located event waits for the end of the step it was located in.
    if sim.pending.is_some() && !(sim.mode != Mode::Stuck && sim.time < t_end) {
        return Err(refuse(
            "pending event: no step of a moving body is left to end at it",
        ));
    }
    // The inputs: anchored where they last changed, those set since the simulation
    // last moved anchored now.
    if sim.inputs.anchor > sim.time {
        return Err(refuse(format!(
            "input anchor time {:e} s is after the state's time {:e} s",
            sim.inputs.anchor, sim.time
        )));
    }
    if let Some(new) = sim.new_inputs.as_ref().map(|n| &n.inputs)
        && new.anchor != sim.time
    {
        return Err(refuse(format!(
            "inputs set at {:e} s are not anchored at the state's time {:e} s",
            new.anchor, sim.time
        )));
    }
    // The candidate extremes of the current step lie within it.
    let candidates = &sim.candidates.points[..sim.candidates.len];
    if let (Some(first), Some(last)) = (candidates.first(), candidates.last())
        && !(t_old <= first.0 && last.0 <= t_end)
    {
        return Err(refuse(format!(
            "candidate extremes at [{:e}, {:e}] s lie outside the solver's step \
             [{t_old:e}, {t_end:e}] s",
            first.0, last.0
        )));
    }
    if let Some(t) = sim.candidates.left_valid_range.map(|e| e.t)
        && !(t_old <= t && t <= t_end)
    {
        return Err(refuse(format!(
            "exit from the valid range at {t:e} s lies outside the solver's step"
        )));
    }
    check_extremes(&sim.extremes, Some(sim.time))?;
    // The model is defined at the state with its inputs: the rule the inputs are set
    // by (Simulation::change_inputs), at the state's time.
    let (a_body, forces) = sim.present_forces();
    if !(a_body.is_finite()
        && forces.base.is_finite()
        && sim.derivatives().iter().all(|d| d.is_finite()))
    {
        return Err(refuse(format!(
            "the model is not defined at the state: x = {x:e} m, v = {v:e} m/s with \
             a_base = {:e} m/s^2, F_ext = {:e} N",
            sim.inputs().a_base.value,
            sim.inputs().f_ext.value
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_decoded_simulation_continues_bit_identically() {
        let mut a = Simulation::new(Parameters::default(), 0.0, 1e-8).unwrap();
        a.advance_to(0.123, |_| {}).unwrap();
        let mut w = WordWriter::default();
        a.encode(&mut w);
        let mut r = WordReader::new(&w.words);
        let mut b = Simulation::decode(&mut r).unwrap();
        assert!(r.is_at_end());
        assert_eq!(a, b);
        a.advance_to(1.5, |_| {}).unwrap();
        b.advance_to(1.5, |_| {}).unwrap();
        assert_eq!(a.outputs(), b.outputs());
    }

    #[test]
    fn a_simulation_saved_between_interpolated_steps_continues_bit_identically() {
        // Saved with inputs pending (a value and its slope set, the restart their
        // check prepared kept, a DOPRI5 segment behind): the decoded one remakes their
        // view without it, and both go on to the same bits.
        let p =
            crate::simulation::tests::at_rest_in_equilibrium(crate::model::FrictionModel::Variable);
        let sample = |k: usize| 3.0 * (k as f64 * 0.05).sin() + (k as f64 * 0.77).cos();
        let dt = 1e-3;
        let step = |sim: &mut Simulation, k: usize, set_value: bool| {
            if set_value {
                sim.set_base_acceleration(sample(k)).unwrap();
            }
            let slope = (sample(k + 1) - sample(k)) / dt;
            sim.set_input_derivative(crate::simulation::Input::BaseAcceleration, 1, slope)
                .unwrap();
            sim.advance_to((k + 1) as f64 * dt, |_| {}).unwrap();
            sim.hold_inputs().unwrap();
        };
        let mut a = Simulation::new(p, 0.0, 1e-8).unwrap();
        for k in 0..400 {
            step(&mut a, k, true);
        }
        a.set_base_acceleration(sample(400)).unwrap();
        let mut w = WordWriter::default();
        a.encode(&mut w);
        let mut b = Simulation::decode(&mut WordReader::new(&w.words)).unwrap();
        assert_eq!(a.outputs(), b.outputs());
        for k in 400..800 {
            step(&mut a, k, k > 400);
            step(&mut b, k, k > 400);
            assert_eq!(a.outputs(), b.outputs(), "sample {k}");
        }
        assert_eq!(a.solver_stats(), b.solver_stats());
    }

    #[test]
    fn truncated_or_invalid_words_are_refused() {
        let a = Simulation::new(Parameters::default(), 0.0, 1e-8).unwrap();
        let mut w = WordWriter::default();
        a.encode(&mut w);
        for len in [0, 5, w.words.len() - 1] {
            assert!(Simulation::decode(&mut WordReader::new(&w.words[..len])).is_err());
        }
        let mut bad = w.words.clone();
        bad[0] = (-1.0f64).to_bits(); // m < 0
        assert!(Simulation::decode(&mut WordReader::new(&bad)).is_err());
    }
}
