//! The isolator for Model Exchange: the importer integrates the continuous states
//! `[x, v, E_dissipated, x_base, v_base]`, this holds the discrete state (friction mode, friction-law
//! piece, the jerk's sign), answers with derivatives and event indicators from the
//! model layer, and makes the event updates. No integrator here, and no second copy
//! of the physics: derivatives, indicators and updates are `model::dynamics` and
//! `model::indicators`.
//!
//! Running extremes follow the rule of [`super::RunningExtremes`]: a point counts
//! once the importer has integrated through it, that is at `completed_step` (which
//! is also the left limit of an event the importer located there) and where
//! continuous time resumes after an event update (`enter_continuous_time_mode`, the
//! right limit, in the discrete state the update decided), and once the importer has
//! read its outputs ([`ModelExchange::read_outputs`]): an output shown is never taken
//! back. So the extremes never decrease and bound every output, however exactly the
//! importer locates the stops (one that updates at the end of a fixed step has the
//! body past its turning point there). The extremes of `a_body` and `F_base` inside
//! a step are events of their own (indicator 4, the jerk's sign change).
//!
//! The records of a switch (stops, sticks, contacts) are made by
//! [`RunningExtremes::note_switch`], at the start and at each event update, as in
//! co-simulation.

use super::{
    Discrete, Excursion, ME_STATE_LEN, Outputs, Present, RunningExtremes, Sensitivities,
    SimulationError, finite, outside_valid_range_at,
};
use crate::model::coupling;
use crate::model::dynamics::{self, STATE_LEN, State, V, X};
use crate::model::indicators::{self, DiscreteState, EVENT_INDICATORS, Update};
use crate::model::{Mode, Parameters};

/// The continuous states: `[x, v, E_dissipated, x_base, v_base]`.
pub type MeState = [f64; ME_STATE_LEN];

/// Index of `x_base` and `v_base` in [`MeState`].
pub const X_BASE: usize = STATE_LEN;
pub const V_BASE: usize = STATE_LEN + 1;

/// Nominal magnitudes of the states (m, m/s, J, m, m/s), for importers that scale
/// their absolute tolerances by them.
pub const NOMINALS: MeState = [0.1, 1.0, 1000.0, 0.1, 1.0];

/// A Model Exchange instance's model state. Plain `Copy` data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelExchange {
    params: Parameters,
    a_base: f64,
    f_ext: f64,
    time: f64,
    state: State,
    /// `(x_base, v_base)`.
    base: (f64, f64),
    discrete: DiscreteState,
    extremes: RunningExtremes,
    /// What `x_offset` is measured from ([`super::resting_position`]).
    x_rest: f64,
    /// Events with a switch (stop, breakaway, kink, extreme) since the start.
    pub event_count: u64,
}

impl ModelExchange {
    /// The initial state of `params` at `start_time`, with the inputs `a_base` and
    /// `F_ext` (the coupling form reads one of them).
    pub fn new(
        params: Parameters,
        start_time: f64,
        a_base: f64,
        f_ext: f64,
    ) -> Result<Self, SimulationError> {
        params
            .validate()
            .map_err(SimulationError::InvalidParameter)?;
        finite("startTime", start_time)?;
        finite("a_base", a_base)?;
        finite("F_ext", f_ext)?;
        let a_drive = coupling::drive_acceleration(&params, a_base, f_ext);
        let x = params
            .initial_displacement(a_drive)
            .ok_or(SimulationError::NoEquilibrium { a_drive })?;
        let state = [x, params.v_start, 0.0];
        let discrete = DiscreteState::of(&params, a_drive, &state);
        let mut me = Self {
            params,
            a_base,
            f_ext,
            time: start_time,
            state,
            base: (0.0, 0.0),
            discrete,
            extremes: RunningExtremes::start(state[X], 0.0, 0.0),
            x_rest: super::resting_position(&params),
            event_count: 0,
        };
        let (a_body, f_base) = me.acceleration_and_base_force();
        me.extremes = RunningExtremes::start(state[X], a_body, f_base);
        me.extremes
            .note_switch(start_time, state[X], false, None, me.switch_state());
        me.note_validity_here();
        Ok(me)
    }

    pub fn parameters(&self) -> &Parameters {
        &self.params
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// The continuous states `[x, v, E_dissipated, x_base, v_base]`.
    pub fn state(&self) -> MeState {
        let [x, v, e] = self.state;
        [x, v, e, self.base.0, self.base.1]
    }

    pub fn mode(&self) -> Mode {
        self.discrete.mode
    }

    pub fn base_acceleration(&self) -> f64 {
        self.a_base
    }

    pub fn external_force(&self) -> f64 {
        self.f_ext
    }

    /// The drive acceleration the inputs make ([`coupling::drive_acceleration`]).
    fn a_drive(&self) -> f64 {
        coupling::drive_acceleration(&self.params, self.a_base, self.f_ext)
    }

    /// fmi2SetTime. The model is autonomous between input changes; the time is kept
    /// for the outputs and the FMU state.
    pub fn set_time(&mut self, t: f64) -> Result<(), SimulationError> {
        self.time = finite("time", t)?;
        Ok(())
    }

    /// fmi2SetContinuousStates: the importer's (trial) state. Refused unless finite.
    pub fn set_state(&mut self, y: MeState) -> Result<(), SimulationError> {
        for &value in &y {
            finite("continuous state", value)?;
        }
        let [x, v, e, x_base, v_base] = y;
        self.state = [x, v, e];
        self.base = (x_base, v_base);
        Ok(())
    }

    pub fn set_base_acceleration(&mut self, a_base: f64) -> Result<(), SimulationError> {
        self.a_base = finite("a_base", a_base)?;
        Ok(())
    }

    pub fn set_external_force(&mut self, f_ext: f64) -> Result<(), SimulationError> {
        self.f_ext = finite("F_ext", f_ext)?;
        Ok(())
    }

    /// `dy/dt` in the frozen discrete state: the body's (zero while stuck), then the
    /// base's, `d/dt (x_base, v_base) = (v_base, a_b)`.
    pub fn derivatives(&self) -> MeState {
        let d = &self.discrete;
        let a_drive = self.a_drive();
        let [dx, dv, de] =
            dynamics::segment_derivatives(&self.params, d.mode, d.piece, a_drive, &self.state);
        let a_b = coupling::base_acceleration(&self.params, a_drive, dv);
        [dx, dv, de, self.base.1, a_b]
    }

    pub fn event_indicators(&self) -> [f64; EVENT_INDICATORS] {
        indicators::event_indicators(&self.params, &self.discrete, self.a_drive(), &self.state)
    }

    /// fmi2NewDiscreteStates: the event update. Returns what changed and whether the
    /// continuous state did (a stop sets `v` to exactly 0).
    pub fn new_discrete_states(&mut self) -> (Update, bool) {
        let before = self.state;
        let a_drive = self.a_drive();
        let switch_before = self.switch_state();
        let u = indicators::update(&self.params, &mut self.discrete, a_drive, &mut self.state);
        // The records of the switch the update made (the discrete state decided).
        self.extremes.note_switch(
            self.time,
            self.state[X],
            u.stopped,
            Some(switch_before),
            self.switch_state(),
        );
        // The point of the update, as the motion reached it (its x is the left limit's).
        self.note_validity_here();
        if u.stopped || u.mode_changed || u.piece_changed || u.extremum {
            self.event_count = self.event_count.saturating_add(1);
        }
        let changed = self.state[V].to_bits() != before[V].to_bits();
        (u, changed)
    }

    /// The friction mode and end-stop contact of the discrete state.
    fn switch_state(&self) -> Discrete {
        Discrete {
            mode: self.discrete.mode,
            contact: self.discrete.piece.contact,
        }
    }

    /// fmi2CompletedIntegratorStep: the importer accepted the current state.
    pub fn completed_step(&mut self) {
        self.note_point_here();
    }

    /// Whether the present point is inside the valid range, noted: an excursion
    /// begins at the first point outside after one inside. (Indicator 7 lets an
    /// importer locate the first exit; an importer that does not, and every later
    /// excursion, are seen at the points the importer hands over.)
    fn note_validity_here(&mut self) {
        let outside = outside_valid_range_at(&self.params, self.state[X]);
        self.extremes.note_validity(self.time, outside);
    }

    /// fmi2EnterContinuousTimeMode: the importer integrates on from here, the right
    /// limit of the event just handled (a stop or breakaway can make the
    /// acceleration jump), with the inputs and discrete state as they are now.
    pub fn enter_continuous_time_mode(&mut self) {
        self.note_point_here();
    }

    /// The present point joins the running extremes and records.
    fn note_point_here(&mut self) {
        self.note_extremes_here();
        self.note_validity_here();
    }

    fn acceleration_and_base_force(&self) -> (f64, f64) {
        let d = &self.discrete;
        let a_drive = self.a_drive();
        let f = dynamics::segment_forces(&self.params, d.mode, d.piece, a_drive, &self.state);
        (f.body_acceleration(&self.params, a_drive), f.base)
    }

    fn note_extremes_here(&mut self) {
        let (a_body, f_base) = self.acceleration_and_base_force();
        self.extremes.note(self.state[X], a_body, f_base);
    }

    /// The present (possibly trial) point, with the extremes of the accepted points.
    fn present(&self) -> Present<'_> {
        Present {
            params: &self.params,
            mode: self.discrete.mode,
            piece: self.discrete.piece,
            x_rest: self.x_rest,
            a_drive: self.a_drive(),
            state: &self.state,
            base: self.base,
            extremes: self.extremes,
        }
    }

    /// As [`super::Simulation::excursion_to_report`], over the points noted.
    pub fn excursion_to_report(&mut self) -> Option<Excursion> {
        self.extremes.excursion_to_report(None)
    }

    /// The outputs of SPEC section 2 at the current (possibly trial) state, without
    /// noting it: for a look that the importer does not see.
    pub fn outputs(&self) -> Outputs {
        self.present().outputs()
    }

    /// The outputs of SPEC section 2 at the current state as the importer reads them
    /// (fmi2GetReal and the like): the point joins the running extremes and records,
    /// so that no later output shows less than this one did.
    pub fn read_outputs(&mut self) -> Outputs {
        self.note_point_here();
        self.present().outputs()
    }

    /// The partial derivatives of the outputs and derivatives at the present state.
    pub fn sensitivities(&self) -> Sensitivities {
        self.present().sensitivities()
    }

    /// Writes the complete state, so that [`ModelExchange::decode`] continues it bit for bit.
    pub fn encode(&self, w: &mut crate::persist::WordWriter) {
        super::encode_parameters(&self.params, w);
        w.f64s(&[self.a_base, self.f_ext, self.time]);
        w.f64s(&self.state);
        w.f64s(&[self.base.0, self.base.1]);
        super::persist::encode_discrete(&self.discrete, w);
        super::persist::encode_extremes(&self.extremes, w);
        w.u64(self.event_count);
    }

    pub fn decode(r: &mut crate::persist::WordReader) -> Result<Self, crate::persist::DecodeError> {
        let params = super::decode_parameters(r)?;
        let a_base = r.finite("a_base")?;
        let f_ext = r.finite("F_ext")?;
        let time = r.finite("time")?;
        let state = r.finite_array("continuous state")?;
        let base = (r.finite("x_base")?, r.finite("v_base")?);
        let discrete = super::persist::decode_discrete(r)?;
        let extremes = super::persist::decode_extremes(r)?;
        let event_count = r.u64()?;
        Ok(Self {
            params,
            a_base,
            f_ext,
            time,
            state,
            base,
            discrete,
            extremes,
            x_rest: super::resting_position(&params),
            event_count,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One forward-Euler step of all states from `t`, as a simple importer takes it.
    fn euler_step(me: &mut ModelExchange, t: &mut f64, h: f64) {
        let dy = me.derivatives();
        let mut y = me.state();
        for i in 0..ME_STATE_LEN {
            y[i] += h * dy[i];
        }
        *t += h;
        me.set_time(*t).unwrap();
        me.set_state(y).unwrap();
    }

    /// Forward Euler with event handling as a simple importer does it (no root
    /// location): the paper's impact, to the first stop and back.
    #[test]
    fn a_fixed_step_importer_reproduces_the_lower_stop() {
        let mut me = ModelExchange::new(Parameters::default(), 0.0, 0.0, 0.0).unwrap();
        let h = 1e-6;
        let mut z = me.event_indicators();
        let mut t = 0.0;
        while t < 0.5 {
            euler_step(&mut me, &mut t, h);
            let z_new = me.event_indicators();
            // As FMI's importers: every accepted step first, then the event there.
            me.completed_step();
            if z.iter().zip(&z_new).any(|(a, b)| (*a > 0.0) != (*b > 0.0)) {
                me.new_discrete_states();
                me.enter_continuous_time_mode();
            }
            z = me.event_indicators();
        }
        // CS and the scipy reference: x_max = 0.6999221 m. Euler's error is O(h):
        // ~1e-6 m at h = 1e-6 s.
        let x_max = me.outputs().x_max;
        assert!((x_max - 0.699_922_1).abs() < 2e-5, "x_max {x_max}");
    }

    #[test]
    fn noise_near_the_breakaway_threshold_gives_no_event_cascade() {
        // Constant friction, body at rest at the neutral position, the base's
        // acceleration held for 1 ms at a time at 98..102 % of the breakaway level
        // (xorshift noise). An importer with fixed Euler steps of 10 us: every event
        // update must leave all indicators strictly positive (so the importer cannot
        // fire the same event again at the same instant), and the events stay
        // bounded by the input changes (a breakaway and a stop per change at most).
        let p = Parameters {
            friction_model: crate::model::FrictionModel::Constant,
            v_start: 0.0,
            ..Parameters::default()
        };
        let threshold = 0.5 * p.b0 / p.m;
        let mut me = ModelExchange::new(p, 0.0, 0.0, 0.0).unwrap();
        let mut rng: u64 = 0x2545_f491_4f6c_dd1d;
        let (h, mut t, mut events, mut changes, mut stuck_samples) = (1e-5, 0.0, 0, 0, 0);
        for _ in 0..1000 {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            let noise = (rng >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            me.set_base_acceleration(-threshold * (1.0 + 0.02 * noise))
                .unwrap();
            changes += 1;
            // The input change itself may have crossed an indicator.
            let mut z = [1.0; EVENT_INDICATORS];
            for _ in 0..100 {
                let z_now = me.event_indicators();
                if z.iter().zip(&z_now).any(|(a, b)| (*a > 0.0) != (*b > 0.0)) {
                    let (u, _) = me.new_discrete_states();
                    me.enter_continuous_time_mode();
                    events += usize::from(u != Update::default());
                    let after = me.event_indicators();
                    assert!(after.iter().all(|&v| v > 0.0), "t = {t}: {after:?}");
                }
                z = me.event_indicators();
                euler_step(&mut me, &mut t, h);
                me.completed_step();
            }
            stuck_samples += usize::from(me.mode() == Mode::Stuck);
        }
        assert!(
            events > 10,
            "{events} events: the noise should break the body away"
        );
        assert!(
            events <= 3 * changes,
            "{events} events for {changes} input changes"
        );
        assert!(
            stuck_samples > 0 && stuck_samples < 1000,
            "{stuck_samples} stuck"
        );
    }

    #[test]
    fn encode_decode_round_trips() {
        let me = ModelExchange::new(Parameters::default(), 0.0, 1.5, 0.0).unwrap();
        let mut w = crate::persist::WordWriter::default();
        me.encode(&mut w);
        let mut r = crate::persist::WordReader::new(&w.words);
        assert_eq!(ModelExchange::decode(&mut r).unwrap(), me);
        assert!(r.is_at_end());
    }
}
