//! The running extremes of SPEC 2.2 (`x_max`, `x_min`, `a_body_max`, `a_body_min`,
//! `F_base_max`, `F_base_min`, `a_body_peak`): one type for Co-Simulation and Model
//! Exchange, and one rule for when a point counts.
//!
//! **The rule.** A point joins the running extremes once the trajectory actually
//! integrated has passed through it, with the inputs and the friction mode it was
//! integrated with. Both sides of an event count (the left limit, where the motion
//! arrives, and the right limit, where it goes on). A point the caller only looks at
//! (an input set and replaced before the next step, an importer's trial state, an
//! input applied to a stuck body before the event update decides that it breaks
//! away) does not: the outputs show it as the present point, but it leaves no trace.
//! - Co-Simulation: the points passed while advancing (located extremes inside a
//!   step, step ends, both limits of each event) and the start of each stretch the
//!   simulation advances from, with the inputs it advances with.
//! - Model Exchange: each point the importer accepts (`fmi2CompletedIntegratorStep`)
//!   and the point where continuous time resumes after the event update
//!   (`fmi2EnterContinuousTimeMode`), with the discrete state that update decided.
//!
//! Between stops `x` is monotone, so the extremes of `x` are those at the stops
//! (kept here) and the present `x`; `a_body` and `F_base` take theirs where the jerk
//! vanishes, which each interface locates on its own (a candidate of a step in CS,
//! an event indicator in ME).
//!
//! The same rule keeps the run's records of SPEC 2.2 that are not extremes: the
//! contacts with an end stop (`stop_contacts`), the first time the motion left the
//! valid range of the restoring force (`t_left_valid_range`), the last time the body
//! stuck (`t_last_stick`) and the last swing between two stops (`residual_amplitude`).

/// The running extremes and records up to (not including) the present point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunningExtremes {
    /// `x` at the stops so far, and at the start.
    pub stop_x_max: f64,
    pub stop_x_min: f64,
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
}

impl RunningExtremes {
    /// The extremes of the start point alone.
    pub fn start(x: f64, a_body: f64, f_base: f64) -> Self {
        Self {
            stop_x_max: x,
            stop_x_min: x,
            a_body_max: a_body,
            a_body_min: a_body,
            f_base_max: f_base,
            f_base_min: f_base,
            stop_contacts: 0,
            t_left_valid_range: None,
            t_last_stick: None,
            last_stops: [None; 2],
        }
    }

    /// The same extremes of the start point, with the records kept.
    pub fn restart(&self, x: f64, a_body: f64, f_base: f64) -> Self {
        Self {
            stop_contacts: self.stop_contacts,
            t_left_valid_range: self.t_left_valid_range,
            t_last_stick: self.t_last_stick,
            last_stops: self.last_stops,
            ..Self::start(x, a_body, f_base)
        }
    }

    /// The start of a contact with an end stop.
    pub fn note_contact(&mut self) {
        self.stop_contacts = self.stop_contacts.saturating_add(1);
    }

    /// The motion is outside the valid range at `t` (only the first time counts).
    pub fn note_outside_valid_range(&mut self, t: f64) {
        self.t_left_valid_range.get_or_insert(t);
    }

    /// The body came to rest held by friction at `t`.
    pub fn note_stick(&mut self, t: f64) {
        self.t_last_stick = Some(t);
    }

    /// Half the last swing of `x`: half the distance between the last two stops (0
    /// before the second).
    pub fn residual_amplitude(&self) -> f64 {
        match self.last_stops {
            [Some(a), Some(b)] => 0.5 * (b - a).abs(),
            _ => 0.0,
        }
    }

    /// A point of the trajectory: `a_body` and `F_base` there.
    pub fn note(&mut self, a_body: f64, f_base: f64) {
        self.a_body_max = self.a_body_max.max(a_body);
        self.a_body_min = self.a_body_min.min(a_body);
        self.f_base_max = self.f_base_max.max(f_base);
        self.f_base_min = self.f_base_min.min(f_base);
    }

    /// A stop (`v = 0`) of the trajectory at `x`.
    pub fn note_stop(&mut self, x: f64) {
        self.stop_x_max = self.stop_x_max.max(x);
        self.stop_x_min = self.stop_x_min.min(x);
        self.last_stops = [self.last_stops[1], Some(x)];
    }

    /// `(x_min, x_max)` up to a present `x`.
    pub fn displacement_range(&self, x: f64) -> (f64, f64) {
        (self.stop_x_min.min(x), self.stop_x_max.max(x))
    }

    /// The largest `|a_body|`.
    pub fn a_body_peak(&self) -> f64 {
        self.a_body_max.abs().max(self.a_body_min.abs())
    }

    /// These extremes with the present point shown (not noted).
    pub fn with_present(mut self, a_body: f64, f_base: f64) -> Self {
        self.note(a_body, f_base);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extremes_only_grow_and_a_shown_point_leaves_no_trace() {
        let mut e = RunningExtremes::start(0.1, 2.0, -3.0);
        e.note(5.0, -1.0);
        e.note(-4.0, 7.0);
        e.note_stop(0.7);
        e.note_stop(-0.2);
        assert_eq!(e.displacement_range(0.3), (-0.2, 0.7));
        assert_eq!(e.displacement_range(0.9), (-0.2, 0.9));
        assert_eq!(
            (e.a_body_max, e.a_body_min, e.f_base_max, e.f_base_min),
            (5.0, -4.0, 7.0, -3.0)
        );
        assert_eq!(e.a_body_peak(), 5.0);
        let shown = e.with_present(-9.0, 1.0);
        assert_eq!((shown.a_body_min, shown.a_body_peak()), (-9.0, 9.0));
        assert_eq!(e.a_body_min, -4.0, "showing a point does not note it");
        // The last swing: from 0.7 down to -0.2.
        assert!((e.residual_amplitude() - 0.45).abs() < 1e-15);
    }

    #[test]
    fn records_keep_the_first_exit_and_the_last_stick() {
        let mut e = RunningExtremes::start(0.0, 0.0, 0.0);
        assert_eq!(e.residual_amplitude(), 0.0);
        e.note_stop(0.5);
        assert_eq!(e.residual_amplitude(), 0.0, "one stop is no swing yet");
        e.note_outside_valid_range(1.5);
        e.note_outside_valid_range(2.5);
        e.note_stick(1.0);
        e.note_stick(3.0);
        e.note_contact();
        let r = e.restart(0.1, 1.0, 2.0);
        assert_eq!(
            (r.t_left_valid_range, r.t_last_stick, r.stop_contacts),
            (Some(1.5), Some(3.0), 1)
        );
        assert_eq!(r.stop_x_max, 0.1);
    }
}
