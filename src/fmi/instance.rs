//! One FMU instance: the calling-sequence state, the values the host has set, and
//! the running simulation. Everything here is safe Rust on Rust types; the raw C
//! arguments are checked and converted in `exports` before they get here.

use super::logging::{LogCategory, Logger};
use super::state_machine::MachineState;
use super::variables::{
    self, BaseType, Causality, Var, enumeration_parameter, format_real, integer_output, lookup,
    real_output, real_parameter, set_enumeration_parameter,
};
use crate::model::{Mode, Parameters};
use crate::simulation::{DEFAULT_TOLERANCE, EventRecord, Outputs, Simulation, SimulationError};
use crate::solver::StepError;
use fmi_sys::fmi2;

/// What a failed call reports: its status and a message naming the problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    pub status: fmi2::fmi2Status,
    pub message: String,
}

impl Failure {
    pub fn error(message: impl Into<String>) -> Self {
        Self {
            status: fmi2::fmi2Status_fmi2Error,
            message: message.into(),
        }
    }

    pub fn discard(message: impl Into<String>) -> Self {
        Self {
            status: fmi2::fmi2Status_fmi2Discard,
            message: message.into(),
        }
    }
}

pub type Outcome<T = ()> = Result<T, Failure>;

/// Relative mismatch allowed between `currentCommunicationPoint` and the FMU's time.
const TIME_MATCH_TOLERANCE: f64 = 1e-9;

/// Everything an FMU state holds: the instance without its logger. Plain data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InstanceCore {
    pub machine: MachineState,
    /// Values set by the host; the simulation is built from them at initialization.
    pub params: Parameters,
    pub a_base: f64,
    pub tolerance: f64,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    /// Exists from the first use in initialization mode on.
    pub simulation: Option<Simulation>,
    pub last_successful_time: f64,
    /// The last step failed in a way no shorter step gets past: the answer to
    /// fmi2GetBooleanStatus(fmi2Terminated).
    pub terminate_requested: bool,
}

impl InstanceCore {
    pub fn new() -> Self {
        Self {
            machine: MachineState::Instantiated,
            params: Parameters::default(),
            a_base: 0.0,
            tolerance: DEFAULT_TOLERANCE,
            start_time: 0.0,
            stop_time: None,
            simulation: None,
            last_successful_time: 0.0,
            terminate_requested: false,
        }
    }
}

impl Default for InstanceCore {
    fn default() -> Self {
        Self::new()
    }
}

/// An instance as the host sees it.
#[derive(Debug)]
pub struct Instance {
    pub logger: Logger,
    pub core: InstanceCore,
}

fn name_of(vr: u32) -> String {
    lookup(vr).map_or_else(|| format!("#{vr}"), |v| v.name.to_owned())
}

/// A simulation error as the host should read it. A right-hand side that is not finite
/// means the state (or the input) is where the model's forces overflow: say where.
fn explain(e: &SimulationError, state: [f64; 2], a_base: f64) -> String {
    match e {
        SimulationError::Solver(StepError::NonFiniteDerivative { t }) => format!(
            "the model is not defined at x = {} m, v = {} m/s with a_base = {} m/s2 \
             (t = {} s): its forces are not finite there",
            format_real(state[0]),
            format_real(state[1]),
            format_real(a_base),
            format_real(*t)
        ),
        e => e.to_string(),
    }
}

/// The first Real output that is not finite, with its value.
fn non_finite_output(o: &Outputs) -> Option<(&'static str, f64)> {
    variables::VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .find_map(|v| {
            real_output(o, v.var)
                .filter(|x| !x.is_finite())
                .map(|x| (v.name, x))
        })
}

/// Refuses a simulation whose outputs are not all finite: NaN never leaves the FMU as
/// a valid result.
fn check_outputs(sim: &Simulation, function: &str) -> Outcome {
    match non_finite_output(&sim.outputs()) {
        None => Ok(()),
        Some((name, value)) => {
            let [x, v, _] = *sim.state();
            Err(Failure::error(format!(
                "{function}: at t = {} s (x = {} m, v = {} m/s) the model is outside the \
                 range where it is defined: {name} = {value}",
                format_real(sim.time()),
                format_real(x),
                format_real(v)
            )))
        }
    }
}

impl Instance {
    pub fn new(logger: Logger) -> Self {
        Self {
            logger,
            core: InstanceCore::new(),
        }
    }

    /// Logs a message under a debug category.
    pub fn log_debug(&self, category: LogCategory, message: impl FnOnce() -> String) {
        if self.logger.is_enabled(category) {
            self.logger
                .log(fmi2::fmi2Status_fmi2OK, category, &message());
        }
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Outcome {
        if let Some(t) = tolerance
            && !(t.is_finite() && t > 0.0 && t < 1.0)
        {
            return Err(Failure::error(format!(
                "fmi2SetupExperiment: tolerance = {t} is out of range: 0 < tolerance < 1 is required"
            )));
        }
        if !start_time.is_finite() {
            return Err(Failure::error(format!(
                "fmi2SetupExperiment: startTime = {start_time} must be finite"
            )));
        }
        if let Some(stop) = stop_time
            && !(stop.is_finite() && stop >= start_time)
        {
            return Err(Failure::error(format!(
                "fmi2SetupExperiment: stopTime = {stop} must be finite and not before startTime = {start_time}"
            )));
        }
        let c = &mut self.core;
        c.tolerance = tolerance.unwrap_or(DEFAULT_TOLERANCE);
        c.start_time = start_time;
        c.stop_time = stop_time;
        c.last_successful_time = start_time;
        Ok(())
    }

    pub fn enter_initialization_mode(&mut self) -> Outcome {
        self.core.machine = MachineState::InitializationMode;
        self.core.simulation = None;
        self.core.terminate_requested = false;
        Ok(())
    }

    /// The simulation, built from the values set so far if it does not exist yet
    /// (initialization mode): this is where parameters are validated.
    fn simulation(&mut self, function: &str) -> Outcome<&mut Simulation> {
        let c = &mut self.core;
        if c.simulation.is_none() {
            let p = &c.params;
            let mut sim = Simulation::new(c.params, c.start_time, c.tolerance).map_err(|e| {
                let text = explain(&e, [p.x_start, p.v_start], 0.0);
                Failure::error(format!("{function}: {text}"))
            })?;
            sim.set_base_acceleration(c.a_base).map_err(|e| {
                let [x, v, _] = *sim.state();
                let text = explain(&e, [x, v], c.a_base);
                Failure::error(format!("{function}: {text}"))
            })?;
            check_outputs(&sim, function)?;
            c.simulation = Some(sim);
        }
        Ok(c.simulation.as_mut().expect("just built"))
    }

    pub fn exit_initialization_mode(&mut self) -> Outcome {
        self.simulation("fmi2ExitInitializationMode")?;
        self.core.machine = MachineState::StepComplete;
        Ok(())
    }

    pub fn terminate(&mut self) -> Outcome {
        self.core.machine = MachineState::Terminated;
        Ok(())
    }

    /// Back to `instantiated` with every start value, time and extreme restored.
    pub fn reset(&mut self) -> Outcome {
        self.core = InstanceCore::new();
        Ok(())
    }

    /// The value reference's table row, checked against the type the call expects.
    fn variable(
        function: &str,
        vr: u32,
        expected: fn(BaseType) -> bool,
        type_name: &str,
    ) -> Outcome<&'static variables::Variable> {
        let v = lookup(vr)
            .ok_or_else(|| Failure::error(format!("{function}: unknown value reference {vr}")))?;
        if !expected(v.base_type) {
            return Err(Failure::error(format!(
                "{function}: variable {} (value reference {vr}) is not of type {type_name}",
                v.name
            )));
        }
        Ok(v)
    }

    /// Reads Reals. Parameters and the input are read as set; outputs need the
    /// simulation, which is built (and the parameters checked) only if one is asked for.
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Outcome {
        let mut params = None;
        let mut outputs = None;
        for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
            let v = Self::variable("fmi2GetReal", vr, |t| t == BaseType::Real, "Real")?;
            *value = match v.causality {
                Causality::Parameter => {
                    let p = params.get_or_insert_with(|| self.current_parameters());
                    *real_parameter(p, v.var).expect("Real parameter")
                }
                Causality::Input => self.core.a_base,
                Causality::Output => {
                    let o = match outputs {
                        Some(o) => o,
                        None => *outputs.insert(self.simulation("fmi2GetReal")?.outputs()),
                    };
                    real_output(&o, v.var).expect("Real output")
                }
            };
            if !value.is_finite() {
                return Err(Failure::error(format!(
                    "fmi2GetReal: {} = {value} is not finite: the model is outside the range \
                     where it is defined",
                    v.name
                )));
            }
        }
        Ok(())
    }

    fn current_parameters(&self) -> Parameters {
        self.core
            .simulation
            .as_ref()
            .map_or(self.core.params, |s| *s.parameters())
    }

    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Outcome {
        let params = self.current_parameters();
        for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
            let v = Self::variable(
                "fmi2GetInteger",
                vr,
                |t| matches!(t, BaseType::Enumeration(_) | BaseType::Integer),
                "Integer or Enumeration",
            )?;
            *value = match v.causality {
                Causality::Output => {
                    let o = self.simulation("fmi2GetInteger")?.outputs();
                    integer_output(&o, v.var).expect("Integer output")
                }
                _ => enumeration_parameter(&params, v.var).expect("enumeration"),
            };
        }
        Ok(())
    }

    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [i32]) -> Outcome {
        for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
            let v = Self::variable("fmi2GetBoolean", vr, |t| t == BaseType::Boolean, "Boolean")?;
            debug_assert_eq!(v.var, Var::Stuck);
            *value = i32::from(self.simulation("fmi2GetBoolean")?.outputs().stuck);
        }
        Ok(())
    }

    /// There are no String variables: any value reference is unknown.
    pub fn get_or_set_string(&mut self, function: &str, vrs: &[u32]) -> Outcome {
        match vrs.first() {
            None => Ok(()),
            Some(&vr) => Err(Failure::error(format!(
                "{function}: there are no String variables; {} (value reference {vr}) is not one",
                name_of(vr)
            ))),
        }
    }

    /// Checks that `v` may be set now.
    fn check_settable(&self, function: &str, v: &variables::Variable) -> Outcome {
        match v.causality {
            Causality::Output => Err(Failure::error(format!(
                "{function}: variable {} is an output and cannot be set",
                v.name
            ))),
            Causality::Parameter
                if !matches!(
                    self.core.machine,
                    MachineState::Instantiated | MachineState::InitializationMode
                ) =>
            {
                Err(Failure::error(format!(
                    "{function}: variable {} is a fixed parameter and cannot be set after initialization",
                    v.name
                )))
            }
            _ => Ok(()),
        }
    }

    /// Sets Real values: all are checked first, so a refused call changes nothing.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Outcome {
        for (&vr, &value) in vrs.iter().zip(values) {
            let v = Self::variable("fmi2SetReal", vr, |t| t == BaseType::Real, "Real")?;
            self.check_settable("fmi2SetReal", v)?;
            if !value.is_finite() {
                return Err(Failure::error(format!(
                    "fmi2SetReal: {} = {value} is refused: values must be finite",
                    v.name
                )));
            }
        }
        for (&vr, &value) in vrs.iter().zip(values) {
            let v = lookup(vr).expect("checked");
            match v.causality {
                Causality::Parameter => {
                    *real_parameter(&mut self.core.params, v.var).expect("Real parameter") = value;
                    self.core.simulation = None;
                }
                Causality::Input => self.set_base_acceleration(value)?,
                Causality::Output => unreachable!("refused above"),
            }
        }
        Ok(())
    }

    fn set_base_acceleration(&mut self, value: f64) -> Outcome {
        self.core.a_base = value;
        if self.core.machine != MachineState::StepComplete {
            // Before or during initialization the simulation is (re)built on demand.
            self.core.simulation = None;
            return Ok(());
        }
        let sim = self.simulation("fmi2SetReal")?;
        let time = sim.time();
        let switch = sim.set_base_acceleration(value).map_err(|e| {
            // The simulation is unchanged: report the state it is in.
            let [x, v, _] = *sim.state();
            let text = explain(&e, [x, v], value);
            Failure::error(format!("fmi2SetReal: a_base = {value} is refused: {text}"))
        })?;
        if let Some((before, after)) = switch {
            self.log_debug(LogCategory::Events, || {
                format!(
                    "t = {time} s: a_base = {value} m/s2 switches the friction mode from {} to {}",
                    mode_name(before),
                    mode_name(after)
                )
            });
        }
        Ok(())
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Outcome {
        let mut params = self.core.params;
        for (&vr, &value) in vrs.iter().zip(values) {
            let v = Self::variable(
                "fmi2SetInteger",
                vr,
                |t| matches!(t, BaseType::Enumeration(_) | BaseType::Integer),
                "Integer or Enumeration",
            )?;
            self.check_settable("fmi2SetInteger", v)?;
            set_enumeration_parameter(&mut params, v.var, value).map_err(|allowed| {
                Failure::error(format!(
                    "fmi2SetInteger: {} = {value} is out of range: {allowed} is required",
                    v.name
                ))
            })?;
        }
        if !vrs.is_empty() {
            self.core.params = params;
            self.core.simulation = None;
        }
        Ok(())
    }

    pub fn set_boolean(&mut self, vrs: &[u32]) -> Outcome {
        for &vr in vrs {
            let v = Self::variable("fmi2SetBoolean", vr, |t| t == BaseType::Boolean, "Boolean")?;
            self.check_settable("fmi2SetBoolean", v)?;
        }
        Ok(())
    }

    /// Advances from `current` by `step` to exactly `current + step`.
    pub fn do_step(&mut self, current: f64, step: f64) -> Outcome {
        if !(step.is_finite() && step > 0.0) {
            return Err(Failure::error(format!(
                "fmi2DoStep: communicationStepSize = {step} must be positive and finite"
            )));
        }
        let stop_time = self.core.stop_time;
        let logger_events = self.logger.is_enabled(LogCategory::Events);
        self.simulation("fmi2DoStep")?;
        let sim = self.core.simulation.as_mut().expect("built above");
        let now = sim.time();
        if !current.is_finite() || (current - now).abs() > TIME_MATCH_TOLERANCE * now.abs().max(1.0)
        {
            return Err(Failure::error(format!(
                "fmi2DoStep: expected currentCommunicationPoint = {now} but was {current}"
            )));
        }
        // The master's time may differ from ours within the slack above; the step
        // runs from our own time, so that rounding in the master's clock cannot make
        // the FMU step backwards or drift.
        let target = now + step;
        if let Some(stop) = stop_time
            && target > stop + TIME_MATCH_TOLERANCE * stop.abs().max(1.0)
        {
            return Err(Failure::error(format!(
                "fmi2DoStep: a step to t = {target} s goes past the stop time {stop} s"
            )));
        }
        let logger = &self.logger;
        let result = sim.advance_to(target, |e| {
            if logger_events {
                log_event(logger, e);
            }
        });
        // On an error the simulation is at the last consistent point it reached.
        let reached = sim.time();
        let [x, v, _] = *sim.state();
        let a_base = sim.base_acceleration();
        // The outputs are not computed here: fmi2GetReal/fmi2GetBoolean compute them
        // from the state when they are read, and refuse any that is not finite. The
        // integrator itself never accepts a non-finite state.
        let c = &mut self.core;
        match result {
            Ok(()) => {
                c.last_successful_time = target;
                c.terminate_requested = false;
                Ok(())
            }
            // fmi2Discard: the step got as far as `reached`. Past a used-up step budget
            // a shorter communication step gets further (the budget is per call); past
            // a step size at the resolution of t nothing does, so the slave asks to end.
            Err(
                e @ (SimulationError::TooManySteps { .. }
                | SimulationError::Solver(StepError::StepSizeTooSmall { .. })),
            ) => {
                c.last_successful_time = reached;
                c.machine = MachineState::StepFailed;
                c.terminate_requested = !matches!(e, SimulationError::TooManySteps { .. });
                Err(Failure::discard(format!(
                    "fmi2DoStep: {e}; the step ended early at t = {reached} s"
                )))
            }
            Err(e) => Err(Failure::error(format!(
                "fmi2DoStep: {}",
                explain(&e, [x, v], a_base)
            ))),
        }
    }

    /// The time up to which the last step succeeded (the current time).
    pub fn last_successful_time(&self) -> f64 {
        self.core.last_successful_time
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::SlidingDown => "sliding down",
        Mode::SlidingUp => "sliding up",
        Mode::Stuck => "stuck",
    }
}

fn log_event(logger: &Logger, e: &EventRecord) {
    use crate::model::Event;
    use crate::model::dynamics::{V, X};
    let what = match e.event {
        Event::Stop => "stop (v = 0)",
        Event::FrictionKink(crate::model::KinkSite::RampStart) => {
            "crossing x = 0 (friction ramp start)"
        }
        Event::FrictionKink(crate::model::KinkSite::RampEnd) => {
            "crossing x = x_star (friction ramp end)"
        }
    };
    let message = format!(
        "t = {:.12} s: {what} at x = {:.9} m, v = {:.9} m/s; mode {} -> {}",
        e.time,
        e.state[X],
        e.state[V],
        mode_name(e.mode_before),
        mode_name(e.mode_after)
    );
    logger.log(fmi2::fmi2Status_fmi2OK, LogCategory::Events, &message);
}
