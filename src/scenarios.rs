//! The paper's experiments (SPEC section 4) as parameter sets, and the quantities the
//! paper reports, extracted from the located events of a run.

use crate::model::dynamics::{Event, Mode, V, X};
use crate::model::{FrictionModel, KinkSite, Parameters, restoring_force};
use crate::simulation::{EventRecord, Simulation, SimulationError};

/// Case 1 (pictures 3-9): constant friction, no offset, `b0 = 2805.57 N`.
pub fn paper_case_1() -> Parameters {
    Parameters {
        friction_model: FrictionModel::Constant,
        x0: 0.0,
        b0: 2805.57,
        ..Parameters::default()
    }
}

/// Case 2 (picture 10): variable friction; the FMU's defaults.
pub fn paper_case_2() -> Parameters {
    Parameters::default()
}

/// What the paper reports about the first oscillation after the impact.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FirstOscillation {
    /// Velocity when crossing `x_star` on the way down, m/s (NaN if never).
    pub v_at_x_star_down: f64,
    /// Lower stop `x_1`, m, and its time, s.
    pub x_max: f64,
    pub t_x_max: f64,
    /// Velocity crossing `x_star` on the way up, m/s (NaN if never).
    pub v_at_x_star_up: f64,
    /// Velocity crossing `x = 0` on the way up, m/s (NaN if never).
    pub v_at_zero_up: f64,
    /// Upper stop `x_2`, m, and its time, s.
    pub x_2: f64,
    pub t_x_2: f64,
    /// `F(x_2) = R(x_2) - m*g`, N.
    pub force_at_x_2: f64,
    /// Energy dissipated between the impact and the upper stop, J.
    pub dissipated: f64,
    /// Whether the body stuck at the upper stop.
    pub stuck_at_x_2: bool,
}

/// Records the first oscillation from the stream of events of a run.
#[derive(Debug, Clone, Copy)]
pub struct FirstOscillationRecorder {
    result: FirstOscillation,
    stops: u32,
}

impl Default for FirstOscillationRecorder {
    fn default() -> Self {
        Self {
            result: FirstOscillation {
                v_at_x_star_down: f64::NAN,
                v_at_x_star_up: f64::NAN,
                v_at_zero_up: f64::NAN,
                x_max: f64::NAN,
                t_x_max: f64::NAN,
                x_2: f64::NAN,
                t_x_2: f64::NAN,
                force_at_x_2: f64::NAN,
                dissipated: f64::NAN,
                stuck_at_x_2: false,
            },
            stops: 0,
        }
    }
}

impl FirstOscillationRecorder {
    /// Takes one event; events after the upper stop are ignored.
    pub fn record(&mut self, p: &Parameters, e: &EventRecord) {
        let r = &mut self.result;
        match (e.event, self.stops) {
            (Event::FrictionKink(KinkSite::RampEnd), 0) => r.v_at_x_star_down = e.state[V],
            (Event::FrictionKink(KinkSite::RampEnd), 1) => r.v_at_x_star_up = e.state[V],
            (Event::FrictionKink(KinkSite::RampStart), 1) if e.mode_before == Mode::SlidingUp => {
                r.v_at_zero_up = e.state[V]
            }
            (Event::Stop, 0) => {
                r.x_max = e.state[X];
                r.t_x_max = e.time;
                self.stops = 1;
            }
            (Event::Stop, 1) => {
                r.x_2 = e.state[X];
                r.t_x_2 = e.time;
                r.force_at_x_2 = restoring_force(p, e.state[X]) - p.m * p.g;
                r.dissipated = e.state[crate::model::dynamics::DISSIPATED];
                r.stuck_at_x_2 = e.mode_after == Mode::Stuck;
                self.stops = 2;
            }
            _ => {}
        }
    }

    /// Whether both stops of the first oscillation have been seen.
    pub fn is_complete(&self) -> bool {
        self.stops >= 2
    }

    pub fn result(&self) -> FirstOscillation {
        self.result
    }
}

/// Runs `params` from their initial state to `stop_time` and returns what the paper
/// reports of the first oscillation, and the simulation at `stop_time`.
pub fn run_first_oscillation(
    params: Parameters,
    stop_time: f64,
    tolerance: f64,
) -> Result<(FirstOscillation, Simulation), SimulationError> {
    let mut sim = Simulation::new(params, 0.0, tolerance)?;
    let mut recorder = FirstOscillationRecorder::default();
    sim.advance_to(stop_time, |e| recorder.record(&params, e))?;
    Ok((recorder.result(), sim))
}
