//! Writing and reading a whole [`Simulation`] as words (for FMU state serialization).

use super::{
    DEFAULT_MAX_STEPS_PER_ADVANCE, Excursion, Inputs, MAX_STEP_CANDIDATES, RunningExtremes, Signal,
    Simulation, StepCandidates,
};
use crate::model::coupling::Frame;
use crate::model::dynamics::{Event, Mode, Piece};
use crate::model::end_stops::Contact;
use crate::model::indicators::DiscreteState;
use crate::model::{FrictionModel, FrictionPiece, KinkSite, Parameters, SpringModel};
use crate::persist::{DecodeError, WordReader, WordWriter};
use crate::solver::Integrator;

const MODES: [Mode; 3] = [Mode::SlidingDown, Mode::SlidingUp, Mode::Stuck];
const EVENTS: [Event; 6] = [
    Event::Stop,
    Event::FrictionKink(KinkSite::RampStart),
    Event::FrictionKink(KinkSite::RampEnd),
    Event::Breakaway,
    Event::CompressionLimit,
    Event::ReboundLimit,
];

/// Writes a piece of the right-hand side: friction piece, then contact.
fn encode_piece(piece: &Piece, w: &mut WordWriter) {
    w.u64(code_of(&FrictionPiece::ALL, &piece.friction));
    w.u64(code_of(&Contact::ALL, &piece.contact));
}

fn decode_piece(r: &mut WordReader) -> Result<Piece, DecodeError> {
    Ok(Piece {
        friction: FrictionPiece::ALL[r.index(3, "friction piece")? as usize],
        contact: Contact::ALL[r.index(3, "end stop contact")? as usize],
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
    w.f64s(&[p.x_stroke_max, p.x_stroke_min, p.k_stop, p.c_stop]);
    w.u64(p.spring_model as u64);
    w.u64(p.friction_model as u64);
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
    let e = RunningExtremes {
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
    // The records agree with each other: each excursion has its start, the first is
    // the exit from the valid range, and none is reported before it began.
    let consistent = e.x_min <= e.x_max
        && e.a_body_min <= e.a_body_max
        && e.f_base_min <= e.f_base_max
        && (e.excursions == 0) == e.last_excursion.is_none()
        && (e.excursions == 0) == e.t_left_valid_range.is_none()
        && e.excursions_reported <= e.excursions.saturating_add(1)
        && (e.last_stops[0].is_none() || e.last_stops[1].is_some());
    if !consistent {
        return Err(DecodeError(
            "the running extremes and records are inconsistent".into(),
        ));
    }
    Ok(e)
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
            Some(inputs) => {
                w.u64(1);
                encode_inputs(inputs, w);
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
        let integrator = Integrator::decode(r)?;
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
        Ok(Self {
            params,
            inputs,
            drive: inputs.drive(&params),
            new_inputs,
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
        })
    }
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
