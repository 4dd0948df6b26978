//! The running extremes of SPEC 2.2 (`x_max`, `x_min`, `a_body_max`, `a_body_min`,
//! `F_base_max`, `F_base_min`, `a_body_peak`) and the run's records (`stop_contacts`,
//! `t_left_valid_range`, `t_last_stick`, `residual_amplitude`): one type for
//! Co-Simulation and Model Exchange, one rule for when a point counts, and one
//! transition function for the records a switch of the discrete state makes.
//!
//! **The points.** A point joins the running extremes once the trajectory actually
//! integrated has passed through it, with the inputs and the friction mode it was
//! integrated with, or once its outputs were shown to the caller as the present point
//! of the run: an output shown is never taken back, so the extremes never decrease
//! and always bound every value of `x`, `a_body` and `F_base` that was output.
//! - Co-Simulation: the points passed while advancing (located extremes inside a
//!   step, step ends, both limits of each event) and the start of each stretch the
//!   simulation advances from, with the inputs it advances with. The stops are
//!   located exactly, so between them `x` is monotone and the extremes of `x` are
//!   those at the stops and the present `x`. (An input set and replaced before the
//!   next step is shown with the present point, but leaves no trace: the co-simulation
//!   never integrates with it.)
//! - Model Exchange: each point the importer accepts (`fmi2CompletedIntegratorStep`),
//!   the point where continuous time resumes after the event update
//!   (`fmi2EnterContinuousTimeMode`), with the discrete state that update decided,
//!   and each point whose outputs the importer reads. The importer decides how
//!   exactly it locates a stop: one that updates at the end of a fixed step sees the
//!   body past its turning point, so the `x` extremes are noted at every one of these
//!   points, not only at the stops.
//!
//! `a_body` and `F_base` take their extremes where the jerk vanishes, which each
//! interface locates on its own (a candidate of a step in CS, an event indicator in
//! ME).
//!
//! **The switches.** Every path that changes the friction mode or the end-stop contact
//! (an event, the start, an input that sticks a body at rest or breaks it away, an
//! event update of Model Exchange) goes through [`RunningExtremes::note_switch`],
//! which keeps the records: the stops, the sticks and the contacts.

use crate::model::dynamics::Mode;
use crate::model::end_stops::Contact;

/// The part of the discrete state the records depend on: the friction mode and the
/// contact with an end stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Discrete {
    pub mode: Mode,
    pub contact: Contact,
}

/// An excursion outside the valid range of the restoring force: when it began, and
/// whether past the lower bound of `x` (the rebound side) or the upper one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excursion {
    pub t: f64,
    pub below: bool,
}

/// The running extremes and records up to (not including) the present point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunningExtremes {
    /// `x` at the stops and at every point noted so far, the start included.
    pub x_max: f64,
    pub x_min: f64,
    pub a_body_max: f64,
    pub a_body_min: f64,
    pub f_base_max: f64,
    pub f_base_min: f64,
    /// Contacts with an end stop begun so far.
    pub stop_contacts: u32,
    /// When the motion first left the valid range of the restoring force.
    pub t_left_valid_range: Option<f64>,
    /// When the body last came to rest held by friction.
    pub t_last_stick: Option<f64>,
    /// `x` at the last two stops, the latest last.
    pub last_stops: [Option<f64>; 2],
    /// Excursions outside the valid range begun so far (each exit from it counts),
    /// and the latest.
    pub excursions: u32,
    pub last_excursion: Option<Excursion>,
    /// Whether the latest point noted with [`RunningExtremes::note_validity`] was
    /// outside the valid range (Model Exchange's way of seeing an exit).
    pub outside_valid_range: bool,
    /// Excursions the caller has been told of ([`RunningExtremes::excursion_to_report`]).
    pub excursions_reported: u32,
}

impl RunningExtremes {
    /// The extremes of the start point alone.
    pub fn start(x: f64, a_body: f64, f_base: f64) -> Self {
        Self {
            x_max: x,
            x_min: x,
            a_body_max: a_body,
            a_body_min: a_body,
            f_base_max: f_base,
            f_base_min: f_base,
            stop_contacts: 0,
            t_left_valid_range: None,
            t_last_stick: None,
            last_stops: [None; 2],
            excursions: 0,
            last_excursion: None,
            outside_valid_range: false,
            excursions_reported: 0,
        }
    }

    /// The records a switch of the discrete state at `(t, x)` from `before` to `after`
    /// makes (`before` is `None` at the start of a run): a stop (`stopped`: the body
    /// came to rest there, `v = 0`) notes `x`; reaching `Stuck` from another mode (or
    /// starting stuck) is a stick at `t`; reaching a contact from none (or starting in
    /// one) begins a contact. The one place these records are made: every path that
    /// switches the mode or the contact calls it.
    pub fn note_switch(
        &mut self,
        t: f64,
        x: f64,
        stopped: bool,
        before: Option<Discrete>,
        after: Discrete,
    ) {
        if stopped {
            self.note_stop(x);
        }
        if after.mode == Mode::Stuck && before.is_none_or(|b| b.mode != Mode::Stuck) {
            self.t_last_stick = Some(t);
        }
        if after.contact != Contact::Free && before.is_none_or(|b| b.contact == Contact::Free) {
            self.stop_contacts = self.stop_contacts.saturating_add(1);
        }
    }

    /// An excursion outside the valid range of the restoring force begins (the first
    /// one is `t_left_valid_range`).
    pub fn note_excursion(&mut self, excursion: Excursion) {
        self.t_left_valid_range.get_or_insert(excursion.t);
        self.excursions = self.excursions.saturating_add(1);
        self.last_excursion = Some(excursion);
        self.outside_valid_range = true;
    }

    /// A point at `t`, inside the valid range (`below` is `None`) or outside it: an
    /// excursion begins where the point noted before was inside (or at the first).
    pub fn note_validity(&mut self, t: f64, below: Option<bool>) {
        if let Some(below) = below
            && !self.outside_valid_range
        {
            self.note_excursion(Excursion { t, below });
        }
        self.outside_valid_range = below.is_some();
    }

    /// The latest excursion, if it began after the last one reported here, with
    /// `pending` (one located but not noted yet) counted too. Each excursion is
    /// reported once.
    pub fn excursion_to_report(&mut self, pending: Option<Excursion>) -> Option<Excursion> {
        let total = self.excursions.saturating_add(u32::from(pending.is_some()));
        if total == self.excursions_reported {
            return None;
        }
        self.excursions_reported = total;
        pending.or(self.last_excursion)
    }

    /// Half the last swing of `x`: half the distance between the last two stops (0
    /// before the second), while the body moves; 0 while friction holds it, since a
    /// stuck body has no residual oscillation.
    pub fn residual_amplitude(&self, mode: Mode) -> f64 {
        match (mode, self.last_stops) {
            (Mode::Stuck, _) => 0.0,
            (_, [Some(a), Some(b)]) => 0.5 * (b - a).abs(),
            _ => 0.0,
        }
    }

    /// A point of the trajectory: `x`, `a_body` and `F_base` there.
    pub fn note(&mut self, x: f64, a_body: f64, f_base: f64) {
        self.note_x(x);
        self.a_body_max = self.a_body_max.max(a_body);
        self.a_body_min = self.a_body_min.min(a_body);
        self.f_base_max = self.f_base_max.max(f_base);
        self.f_base_min = self.f_base_min.min(f_base);
    }

    fn note_x(&mut self, x: f64) {
        self.x_max = self.x_max.max(x);
        self.x_min = self.x_min.min(x);
    }

    /// A stop (`v = 0`) of the trajectory at `x`.
    fn note_stop(&mut self, x: f64) {
        self.note_x(x);
        self.last_stops = [self.last_stops[1], Some(x)];
    }

    /// `(x_min, x_max)` up to a present `x`.
    pub fn displacement_range(&self, x: f64) -> (f64, f64) {
        (self.x_min.min(x), self.x_max.max(x))
    }

    /// The largest `|a_body|`.
    pub fn a_body_peak(&self) -> f64 {
        self.a_body_max.abs().max(self.a_body_min.abs())
    }

    /// These extremes with the present point shown (not noted).
    pub fn with_present(mut self, x: f64, a_body: f64, f_base: f64) -> Self {
        self.note(x, a_body, f_base);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FREE_SLIDING: Discrete = Discrete {
        mode: Mode::SlidingDown,
        contact: Contact::Free,
    };

    #[test]
    fn extremes_only_grow_and_a_shown_point_leaves_no_trace() {
        let mut e = RunningExtremes::start(0.1, 2.0, -3.0);
        e.note(0.2, 5.0, -1.0);
        e.note(0.15, -4.0, 7.0);
        let up = Discrete {
            mode: Mode::SlidingUp,
            ..FREE_SLIDING
        };
        e.note_switch(1.0, 0.7, true, Some(FREE_SLIDING), up);
        e.note_switch(2.0, -0.2, true, Some(up), FREE_SLIDING);
        assert_eq!(e.displacement_range(0.3), (-0.2, 0.7));
        assert_eq!(e.displacement_range(0.9), (-0.2, 0.9));
        assert_eq!(
            (e.a_body_max, e.a_body_min, e.f_base_max, e.f_base_min),
            (5.0, -4.0, 7.0, -3.0)
        );
        assert_eq!(e.a_body_peak(), 5.0);
        let shown = e.with_present(0.95, -9.0, 1.0);
        assert_eq!((shown.a_body_min, shown.a_body_peak()), (-9.0, 9.0));
        assert_eq!(shown.x_max, 0.95);
        assert_eq!(e.a_body_min, -4.0, "showing a point does not note it");
        // The last swing: from 0.7 down to -0.2; none while the body is held.
        assert!((e.residual_amplitude(Mode::SlidingDown) - 0.45).abs() < 1e-15);
        assert_eq!(e.residual_amplitude(Mode::Stuck), 0.0);
        assert_eq!(e.t_last_stick, None, "turning back is no stick");
    }

    #[test]
    fn the_switches_keep_the_stops_sticks_and_contacts() {
        let stuck = Discrete {
            mode: Mode::Stuck,
            contact: Contact::Free,
        };
        let mut e = RunningExtremes::start(0.0, 0.0, 0.0);
        // Starting held is a stick; starting in contact a contact.
        e.note_switch(0.0, 0.0, false, None, stuck);
        assert_eq!((e.t_last_stick, e.stop_contacts), (Some(0.0), 0));
        // Breakaway: no record. Sticking again (at an input change, no stop).
        e.note_switch(1.0, 0.0, false, Some(stuck), FREE_SLIDING);
        e.note_switch(1.5, 0.1, false, Some(FREE_SLIDING), stuck);
        assert_eq!(e.t_last_stick, Some(1.5));
        assert_eq!(e.last_stops, [None, None], "no stop was made");
        // Staying stuck is no new stick.
        e.note_switch(2.0, 0.1, false, Some(stuck), stuck);
        assert_eq!(e.t_last_stick, Some(1.5));
        let pressing = Discrete {
            contact: Contact::Compression,
            ..FREE_SLIDING
        };
        e.note_switch(3.0, 0.8, false, Some(FREE_SLIDING), pressing);
        e.note_switch(3.1, 0.81, false, Some(pressing), pressing);
        assert_eq!(e.stop_contacts, 1);
        let mut s = RunningExtremes::start(0.9, 0.0, 0.0);
        s.note_switch(0.0, 0.9, false, None, pressing);
        assert_eq!((s.stop_contacts, s.t_last_stick), (1, None));
    }

    #[test]
    fn each_excursion_is_reported_once() {
        let at = |t: f64, below: bool| Some(Excursion { t, below });
        let mut e = RunningExtremes::start(0.0, 0.0, 0.0);
        e.note_validity(0.5, None);
        assert_eq!(e.excursion_to_report(None), None);
        e.note_validity(1.0, Some(false));
        e.note_validity(1.1, Some(false));
        assert_eq!(e.excursion_to_report(None), at(1.0, false));
        assert_eq!(e.excursion_to_report(None), None);
        e.note_validity(1.2, None);
        e.note_validity(1.5, Some(true));
        assert_eq!((e.excursions, e.t_left_valid_range), (2, Some(1.0)));
        assert_eq!(e.excursion_to_report(None), at(1.5, true));
        // One located inside a step, not noted yet, is reported once too.
        assert_eq!(e.excursion_to_report(at(2.5, false)), at(2.5, false));
        e.note_excursion(Excursion {
            t: 2.5,
            below: false,
        });
        assert_eq!(e.excursion_to_report(None), None);
    }
}
