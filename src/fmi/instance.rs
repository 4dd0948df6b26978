//! One FMU instance: the calling-sequence state, the values the host has set, and
//! the running simulation. Everything here is safe Rust on Rust types; the raw C
//! arguments are checked and converted in `exports` before they get here.

use super::logging::{LogCategory, Logger};
pub use super::state_machine::Interface;
use super::state_machine::MachineState;
use super::status::Status;
use super::variables::{
    self, BaseType, Causality, PresentSlot, RealText, STATES, format_real, integer_output,
    integer_parameter, lookup, real_output, real_parameter, set_integer_parameter,
};
use crate::model::dynamics::{DISSIPATED, V, X};
use crate::model::indicators::EVENT_INDICATORS;
use crate::model::{Mode, Parameters};
use crate::simulation::{
    DEFAULT_TOLERANCE, EventRecord, Input, MAX_TOLERANCE, ME_STATE_LEN, ModelExchange, Outputs,
    Simulation, SimulationError, tolerance_to_use,
};
use crate::solver::StepError;

/// What a failed call reports: its status and a message naming the problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    pub status: Status,
    pub message: String,
}

impl Failure {
    pub fn error(message: impl Into<String>) -> Self {
        Self {
            status: Status::Error,
            message: message.into(),
        }
    }

    pub fn discard(message: impl Into<String>) -> Self {
        Self {
            status: Status::Discard,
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
    pub interface: Interface,
    pub machine: MachineState,
    /// Values set by the host; the simulation is built from them at initialization.
    pub params: Parameters,
    /// The inputs' start values and their derivatives (orders 1, 2, by
    /// [`Input::index`]), which apply from the start: the inputs until initialization
    /// ends. From then on the model owns the inputs and these are neither read nor
    /// written ([`Instance::model_owns_inputs`]).
    pub a_base: f64,
    pub f_ext: f64,
    pub input_rates: [[f64; crate::simulation::MAX_INPUT_ORDER]; 2],
    pub tolerance: f64,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    /// Co-Simulation: exists from the first use in initialization mode on.
    pub simulation: Option<Simulation>,
    /// Model Exchange: the same.
    pub model_exchange: Option<ModelExchange>,
    pub last_successful_time: f64,
    /// The last step failed in a way no shorter step gets past: the answer to
    /// fmi2GetBooleanStatus(fmi2Terminated).
    pub terminate_requested: bool,
    /// A warning that the motion left the range where the restoring-force
    /// characteristic is valid has been given in this run. (Which excursions were
    /// warned about is kept by the simulation, one warning each.)
    pub range_warned: bool,
    /// The host has set `F_ext` (or a derivative of it) since instantiation or reset:
    /// with a base mass (`m_base > 0`) initialization needs it ([`force_port_check`]).
    pub f_ext_set: bool,
}

impl InstanceCore {
    pub fn new(interface: Interface) -> Self {
        Self {
            interface,
            machine: MachineState::Instantiated,
            params: Parameters::default(),
            a_base: 0.0,
            f_ext: 0.0,
            input_rates: [[0.0; crate::simulation::MAX_INPUT_ORDER]; 2],
            tolerance: DEFAULT_TOLERANCE,
            start_time: 0.0,
            stop_time: None,
            simulation: None,
            model_exchange: None,
            last_successful_time: 0.0,
            terminate_requested: false,
            range_warned: false,
            f_ext_set: false,
        }
    }
}

impl Default for InstanceCore {
    fn default() -> Self {
        Self::new(Interface::CoSimulation)
    }
}

/// An instance as the host sees it.
#[derive(Debug)]
pub struct Instance {
    pub logger: Logger,
    pub core: InstanceCore,
    /// FMI 3.0 Co-Simulation instantiated with `eventModeUsed`: initialization ends
    /// in event mode, and fmi3EnterEventMode is allowed from step mode. Fixed for
    /// the instance (not part of an FMU state); false for FMI 2.0 and Model Exchange.
    pub event_mode_used: bool,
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
pub(super) fn non_finite_output(o: &Outputs) -> Option<(&'static str, f64)> {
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
fn check_outputs(sim: &Simulation) -> Outcome {
    match non_finite_output(&sim.outputs()) {
        None => Ok(()),
        Some((name, value)) => {
            let [x, v, _] = *sim.state();
            Err(Failure::error(format!(
                "at t = {} s (x = {} m, v = {} m/s) the model is outside the \
                 range where it is defined: {name} = {value}",
                format_real(sim.time()),
                format_real(x),
                format_real(v)
            )))
        }
    }
}

impl Instance {
    pub fn new(logger: Logger, interface: Interface, event_mode_used: bool) -> Self {
        Self {
            logger,
            core: InstanceCore::new(interface),
            event_mode_used: event_mode_used && interface == Interface::CoSimulation,
        }
    }

    /// The gate's transition after a call that returned an error (a panic: `fatal`).
    /// `fatal` is final.
    pub fn enter_error(&mut self) {
        if self.core.machine != MachineState::Fatal {
            self.core.machine = MachineState::Error;
        }
    }

    /// The gate's transition after a panic inside a call.
    pub fn enter_fatal(&mut self) {
        self.core.machine = MachineState::Fatal;
    }

    /// Logs a warning (logStatusWarning) that belongs to no call's status, such as one
    /// about an instantiation argument the FMU accepts but cannot honour.
    pub fn log_warning(&self, message: &str) {
        self.logger
            .log(Status::Warning, LogCategory::StatusWarning, message);
    }

    /// Logs a message under a debug category.
    pub fn log_debug(&self, category: LogCategory, message: impl FnOnce() -> String) {
        if self.logger.is_enabled(category) {
            self.logger.log(Status::Ok, category, &message());
        }
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Outcome {
        let used = match tolerance {
            None => DEFAULT_TOLERANCE,
            Some(t) => tolerance_to_use(t).map_err(|e| Failure::error(e.to_string()))?,
        };
        if !start_time.is_finite() {
            return Err(Failure::error(format!(
                "startTime = {} must be finite",
                RealText(start_time)
            )));
        }
        if let Some(stop) = stop_time
            && !(stop.is_finite() && stop >= start_time)
        {
            return Err(Failure::error(format!(
                "stopTime = {} must be finite and not before startTime = {}",
                RealText(stop),
                RealText(start_time)
            )));
        }
        let c = &mut self.core;
        c.tolerance = used;
        c.start_time = start_time;
        c.stop_time = stop_time;
        c.last_successful_time = start_time;
        match tolerance {
            // Taken, with a warning: the run goes on at the tolerance that is used.
            Some(t) if t != used => Err(Failure {
                status: Status::Warning,
                message: format!(
                    "tolerance = {} is looser than {MAX_TOLERANCE:e}, \
                     beyond which the results lose their accuracy (the paper's peak \
                     acceleration is 4.6 % off at 1e-2); the integrator runs at {used:e}",
                    RealText(t)
                ),
            }),
            _ => Ok(()),
        }
    }

    pub fn enter_initialization_mode(&mut self) -> Outcome {
        self.core.machine = MachineState::InitializationMode;
        self.core.simulation = None;
        self.core.model_exchange = None;
        self.core.terminate_requested = false;
        Ok(())
    }

    /// The simulation, built from the values set so far if it does not exist yet
    /// (initialization mode): this is where parameters are validated.
    #[inline]
    fn simulation(&mut self) -> Outcome<&mut Simulation> {
        if self.core.simulation.is_none() {
            self.build_simulation()?;
        }
        Ok(self.core.simulation.as_mut().expect("just built"))
    }

    /// Builds the simulation [`Self::simulation`] returns.
    #[inline(never)]
    fn build_simulation(&mut self) -> Outcome {
        // The calling-sequence table gives no Co-Simulation function to a Model
        // Exchange instance, so none gets here.
        debug_assert_eq!(self.core.interface, Interface::CoSimulation);
        let c = &mut self.core;
        {
            let p = &c.params;
            let sim =
                Simulation::with_inputs(c.params, c.start_time, c.tolerance, c.a_base, c.f_ext)
                    .and_then(|mut sim| {
                        for (input, rates) in Input::ALL.into_iter().zip(c.input_rates) {
                            for (order, rate) in (1..).zip(rates) {
                                sim.set_input_derivative(input, order, rate)?;
                            }
                        }
                        Ok(sim)
                    })
                    .map_err(|e| {
                        let text = explain(&e, [p.x_start, p.v_start], c.a_base);
                        Failure::error(text)
                    })?;
            check_outputs(&sim)?;
            c.simulation = Some(sim);
        }
        Ok(())
    }

    /// The Model Exchange model, built from the values set so far if it does not
    /// exist yet (initialization mode): this is where parameters are validated.
    pub fn model(&mut self) -> Outcome<&mut ModelExchange> {
        let c = &mut self.core;
        if c.model_exchange.is_none() {
            let p = &c.params;
            let me =
                ModelExchange::new(c.params, c.start_time, c.a_base, c.f_ext).map_err(|e| {
                    let text = explain(&e, [p.x_start, p.v_start], c.a_base);
                    Failure::error(text)
                })?;
            c.model_exchange = Some(me);
        }
        Ok(c.model_exchange.as_mut().expect("just built"))
    }

    /// The outputs now, from whichever interface the instance runs, as the host
    /// reads them.
    pub fn outputs(&mut self) -> Outcome<Outputs> {
        match self.core.interface {
            Interface::CoSimulation => Ok(self.simulation()?.outputs()),
            // The importer reads them: the point joins the running extremes.
            Interface::ModelExchange => Ok(self.model()?.read_outputs()),
        }
    }

    /// Ends initialization in step mode (Co-Simulation; FMI 3.0 with eventModeUsed:
    /// in event mode) or event mode (Model Exchange).
    pub fn exit_initialization_mode(&mut self) -> Outcome {
        force_port_check(&self.core)?;
        match self.core.interface {
            Interface::CoSimulation => {
                self.simulation()?;
                self.core.machine = if self.event_mode_used {
                    MachineState::EventMode
                } else {
                    MachineState::StepComplete
                };
            }
            Interface::ModelExchange => {
                let me = self.model()?;
                if let Some((name, value)) = non_finite_output(&me.outputs()) {
                    return Err(Failure::error(format!(
                        "the model is outside the range where it \
                         is defined at the start: {name} = {value}"
                    )));
                }
                self.core.machine = MachineState::EventMode;
            }
        }
        Ok(())
    }

    pub fn terminate(&mut self) -> Outcome {
        self.core.machine = MachineState::Terminated;
        Ok(())
    }

    /// Back to `instantiated` with every start value, time and extreme restored.
    pub fn reset(&mut self) -> Outcome {
        self.core = InstanceCore::new(self.core.interface);
        Ok(())
    }

    /// The value reference's table row, checked against the type the call expects.
    fn variable(
        vr: u32,
        expected: fn(BaseType) -> bool,
        type_name: &str,
    ) -> Outcome<&'static variables::Variable> {
        let v =
            lookup(vr).ok_or_else(|| Failure::error(format!("unknown value reference {vr}")))?;
        if !expected(v.base_type) {
            return Err(Failure::error(format!(
                "variable {} (value reference {vr}) is not of type {type_name}",
                v.name
            )));
        }
        Ok(v)
    }

    /// Reads Reals. Parameters and the input are read as set; outputs need the
    /// simulation, which is built (and the parameters checked) only if one is asked for.
    #[inline]
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Outcome {
        if self.core.interface == Interface::CoSimulation
            && let Some(sim) = self.core.simulation.as_ref()
            && present_outputs(sim, vrs, values)
        {
            return Ok(());
        }
        self.get_real_in_general(vrs, values)
    }

    /// [`Self::get_real`] of any value references, with every check and message.
    #[inline(never)]
    fn get_real_in_general(&mut self, vrs: &[u32], values: &mut [f64]) -> Outcome {
        let mut params = None;
        let mut outputs = None;
        let mut forces = None;
        for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
            // The check as `Self::variable` makes it, with its message built out of line.
            let v = match lookup(vr) {
                Some(v) if v.base_type == BaseType::Real => v,
                _ => return Err(not_a_real(vr)),
            };
            *value = match v.causality {
                Causality::Parameter => {
                    let p = params.get_or_insert_with(|| self.current_parameters());
                    *real_parameter(p, v.var).expect("Real parameter")
                }
                Causality::Input => self.input(variables::input_of(v.var).expect("the inputs")),
                Causality::Output => {
                    match (self.core.interface, self.core.simulation.as_ref()) {
                        // Co-Simulation: the integrated state is read as it is; only
                        // what needs the forces (with an exp) or the extremes computes
                        // them, once per call.
                        (Interface::CoSimulation, Some(sim)) => {
                            match present_value(sim, variables::present_slot(vr), &mut forces) {
                                Some(value) => value,
                                None => {
                                    let o = outputs.get_or_insert_with(|| sim.outputs());
                                    real_output(o, v.var).expect("Real output")
                                }
                            }
                        }
                        _ => {
                            let o = match outputs {
                                Some(o) => o,
                                None => *outputs.insert(self.outputs()?),
                            };
                            real_output(&o, v.var).expect("Real output")
                        }
                    }
                }
                Causality::Local => {
                    let index = STATES
                        .iter()
                        .position(|&(_, der)| der == v.var)
                        .expect("the locals are the state derivatives");
                    self.state_derivatives()?[index]
                }
            };
            if !value.is_finite() {
                return Err(not_finite(v.name, *value));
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
            let v = Self::variable(vr, |t| t == BaseType::Integer, "Integer")?;
            *value = match v.causality {
                Causality::Output => {
                    let o = self.outputs()?;
                    integer_output(&o, v.var).expect("Integer output")
                }
                _ => integer_parameter(&params, v.var).expect("Integer parameter"),
            };
        }
        Ok(())
    }

    pub fn get_boolean(&mut self, vrs: &[u32], values: &mut [i32]) -> Outcome {
        for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
            let v = Self::variable(vr, |t| t == BaseType::Boolean, "Boolean")?;
            *value = i32::from(match v.causality {
                Causality::Parameter => {
                    variables::boolean_parameter(&self.current_parameters(), v.var)
                        .expect("Boolean parameter")
                }
                _ => {
                    // Co-Simulation: the Booleans alone, without the forces.
                    let flags = match (self.core.interface, self.core.simulation.as_ref()) {
                        (Interface::CoSimulation, Some(sim)) => sim.flags(),
                        _ => self.outputs()?.flags(),
                    };
                    variables::boolean_output(&flags, v.var).expect("Boolean output")
                }
            });
        }
        Ok(())
    }

    /// There are no String variables: any value reference is unknown.
    pub fn get_or_set_string(&mut self, vrs: &[u32]) -> Outcome {
        match vrs.first() {
            None => Ok(()),
            Some(&vr) => Err(Failure::error(format!(
                "there are no String variables; {} (value reference {vr}) is not one",
                name_of(vr)
            ))),
        }
    }

    /// `dy/dt` of `[x, v, E_dissipated, x_base, v_base]` now: Model Exchange's
    /// derivatives, or in Co-Simulation those of the present state in the present mode.
    fn state_derivatives(&mut self) -> Outcome<[f64; ME_STATE_LEN]> {
        match self.core.interface {
            Interface::ModelExchange => Ok(self.model()?.derivatives()),
            Interface::CoSimulation => {
                let rates = self.simulation()?.state_and_input_rates();
                Ok(std::array::from_fn(|i| rates[i]))
            }
        }
    }

    /// Checks that `v` may be set now.
    fn check_settable(&self, v: &variables::Variable) -> Outcome {
        match v.causality {
            Causality::Output => Err(Failure::error(format!(
                "variable {} is an output and cannot be set",
                v.name
            ))),
            Causality::Local => Err(Failure::error(format!(
                "variable {} is calculated by the model and cannot be set",
                v.name
            ))),
            Causality::Parameter
                if !matches!(
                    self.core.machine,
                    MachineState::Instantiated | MachineState::InitializationMode
                ) =>
            {
                Err(Failure::error(format!(
                    "variable {} is a fixed parameter and cannot be set after initialization",
                    v.name
                )))
            }
            _ => Ok(()),
        }
    }

    /// Sets Real values: all are checked first, so a refused call changes nothing.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Outcome {
        for (&vr, &value) in vrs.iter().zip(values) {
            let v = Self::variable(vr, |t| t == BaseType::Real, "Real")?;
            self.check_settable(v)?;
            if !value.is_finite() {
                return Err(Failure::error(format!(
                    "{} = {value} is refused: values must be finite",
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
                    self.core.model_exchange = None;
                }
                Causality::Input => {
                    self.set_input(variables::input_of(v.var).expect("the inputs"), value)?
                }
                Causality::Output | Causality::Local => unreachable!("refused above"),
            }
        }
        Ok(())
    }

    /// Whether the model (the simulation, or Model Exchange's model) owns the
    /// inputs: from the end of initialization on. Until then the inputs are the
    /// start values kept in [`InstanceCore`], and the model is (re)built from them;
    /// from then on only the model holds them, and the core's copy is not read or
    /// written again. Every read and write of an input goes by this one rule.
    fn model_owns_inputs(&self) -> bool {
        !matches!(
            self.core.machine,
            MachineState::Instantiated | MachineState::InitializationMode
        )
    }

    /// The present value of `input` (on its polynomial when a co-simulation master
    /// interpolates it).
    fn input(&self, input: Input) -> f64 {
        let c = &self.core;
        if self.model_owns_inputs() {
            match (c.interface, &c.simulation, &c.model_exchange) {
                (Interface::CoSimulation, Some(sim), _) => return sim.input(input),
                (Interface::ModelExchange, _, Some(me)) => {
                    return match input {
                        Input::BaseAcceleration => me.base_acceleration(),
                        Input::ExternalForce => me.external_force(),
                    };
                }
                // Not built (the model could not be): the start values stand.
                _ => {}
            }
        }
        match input {
            Input::BaseAcceleration => c.a_base,
            Input::ExternalForce => c.f_ext,
        }
    }

    fn set_input(&mut self, input: Input, value: f64) -> Outcome {
        if input == Input::ExternalForce {
            self.core.f_ext_set = true;
        }
        if !self.model_owns_inputs() {
            // A start value: the model is rebuilt from it on demand (the start, its
            // equilibrium, depends on it).
            match input {
                Input::BaseAcceleration => self.core.a_base = value,
                Input::ExternalForce => self.core.f_ext = value,
            }
            self.core.simulation = None;
            self.core.model_exchange = None;
            return Ok(());
        }
        if self.core.interface == Interface::ModelExchange {
            // Event and continuous-time mode: the indicators tell the importer
            // whether the new input breaks a stuck body away.
            let me = self.model()?;
            return match input {
                Input::BaseAcceleration => me.set_base_acceleration(value),
                Input::ExternalForce => me.set_external_force(value),
            }
            .map_err(|e| Failure::error(format!("{e}")));
        }
        let sim = self.simulation()?;
        let time = sim.time();
        let switch = sim.set_input(input, value).map_err(|e| {
            // The simulation is unchanged: report the state it is in.
            let [x, v, _] = *sim.state();
            let text = explain(&e, [x, v], sim.base_acceleration());
            Failure::error(format!("{} = {value} is refused: {text}", input.name()))
        })?;
        self.log_switch(time, switch, || format!("{} = {value}", input.name()));
        Ok(())
    }

    fn log_switch(&self, time: f64, switch: Option<(Mode, Mode)>, cause: impl FnOnce() -> String) {
        if let Some((before, after)) = switch {
            self.log_debug(LogCategory::Events, || {
                format!(
                    "t = {time} s: {} switches the friction mode from {} to {}",
                    cause(),
                    mode_name(before),
                    mode_name(after)
                )
            });
        }
    }

    /// fmi2SetRealInputDerivatives (Co-Simulation, `canInterpolateInputs`): the input
    /// follows its Taylor polynomial from now over the next communication step, with
    /// the derivatives given (orders 1 and 2); after the step it is held at the value
    /// the polynomial reached, unless the master sets it again. All are checked
    /// first, so a refused call changes nothing.
    pub fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> Outcome {
        // All are checked first, so that a refused call changes nothing.
        for ((&vr, &order), &value) in vrs.iter().zip(orders).zip(values) {
            let v = Self::variable(vr, |t| t == BaseType::Real, "Real")?;
            if variables::input_of(v.var).is_none() {
                return Err(Failure::error(format!(
                    "{} is not an input: only a_base and F_ext take derivatives",
                    v.name
                )));
            }
            if !(1..=crate::simulation::MAX_INPUT_ORDER as i32).contains(&order) {
                return Err(Failure::error(format!(
                    "order {order} for {} is refused: orders 1 to {} are interpolated",
                    v.name,
                    crate::simulation::MAX_INPUT_ORDER
                )));
            }
            if !value.is_finite() {
                return Err(Failure::error(format!(
                    "the derivative of order {order} of {} = {value} is refused: it must be finite",
                    v.name
                )));
            }
        }
        let checked = || {
            vrs.iter()
                .zip(orders)
                .zip(values)
                .map(|((&vr, &order), &value)| {
                    let var = lookup(vr).expect("checked").var;
                    (variables::input_of(var).expect("checked"), order, value)
                })
        };
        if checked().any(|(input, _, _)| input == Input::ExternalForce) {
            self.core.f_ext_set = true;
        }
        if !self.model_owns_inputs() {
            // Start values, applied from the start.
            for (input, order, value) in checked() {
                self.core.input_rates[input.index()][order as usize - 1] = value;
            }
            self.core.simulation = None;
            return Ok(());
        }
        let sim = self.simulation()?;
        // A refused change changes nothing by itself: a copy to go back to is needed
        // only for the changes before it in the same call.
        let before = (vrs.len() > 1).then_some(*sim);
        let time = sim.time();
        let mut switch = None;
        for (input, order, value) in checked() {
            match sim.set_input_derivative(input, i64::from(order), value) {
                Ok(s) => switch = switch.or(s),
                Err(e) => {
                    if let Some(before) = before {
                        *sim = before;
                    }
                    return Err(Failure::error(format!("{e}; nothing was changed")));
                }
            }
        }
        self.log_switch(time, switch, || "an input derivative".to_owned());
        Ok(())
    }

    /// fmi2GetRealOutputDerivatives (Co-Simulation, `maxOutputDerivativeOrder` 1):
    /// the time derivative of each Real output at the present point, along the motion
    /// and the inputs' polynomials (the exact Jacobian times the rates of states and
    /// inputs). A running extreme moves only while it is reached.
    pub fn get_real_output_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &mut [f64],
    ) -> Outcome {
        for (&vr, &order) in vrs.iter().zip(orders) {
            let v = Self::variable(vr, |t| t == BaseType::Real, "Real")?;
            if v.causality != Causality::Output {
                return Err(Failure::error(format!("{} is not an output", v.name)));
            }
            if order != 1 {
                return Err(Failure::error(format!(
                    "order {order} for {} is refused: maxOutputDerivativeOrder is 1",
                    v.name
                )));
            }
        }
        let sim = self.simulation()?;
        let (sensitivities, rates) = (sim.sensitivities(), sim.state_and_input_rates());
        for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
            let v = lookup(vr).expect("checked");
            let row = variables::real_sensitivity(&sensitivities, v.var).expect("a Real output");
            *value = row.dot(&rates);
            if !value.is_finite() {
                return Err(not_finite(v.name, *value));
            }
        }
        Ok(())
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Outcome {
        let mut params = self.core.params;
        for (&vr, &value) in vrs.iter().zip(values) {
            let v = Self::variable(vr, |t| t == BaseType::Integer, "Integer")?;
            self.check_settable(v)?;
            set_integer_parameter(&mut params, v.var, value).map_err(|allowed| {
                Failure::error(format!(
                    "{} = {value} is out of range: {allowed} is required",
                    v.name
                ))
            })?;
        }
        if !vrs.is_empty() {
            self.core.params = params;
            self.core.simulation = None;
            self.core.model_exchange = None;
        }
        Ok(())
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[i32]) -> Outcome {
        for &vr in vrs {
            let v = Self::variable(vr, |t| t == BaseType::Boolean, "Boolean")?;
            self.check_settable(v)?;
        }
        for (&vr, &value) in vrs.iter().zip(values) {
            let v = lookup(vr).expect("checked");
            *variables::boolean_parameter_mut(&mut self.core.params, v.var)
                .expect("a Boolean parameter") = value != 0;
            self.core.simulation = None;
            self.core.model_exchange = None;
        }
        Ok(())
    }

    /// Advances from `current` by `step` to exactly `current + step`.
    #[inline(always)]
    pub fn do_step(&mut self, function: &str, current: f64, step: f64) -> Outcome {
        if self.usual_step(function, current, step) {
            return Ok(());
        }
        self.do_step_in_general(function, current, step)
    }

    /// The common case of a step (fmi2DoStep's and fmi3DoStep's): one begin_step
    /// accepts, ending inside the integrator's step with the inputs held, done as
    /// step_to does it, without events. `false`, with nothing changed, otherwise: the
    /// caller then takes the general path, which also answers every refusal.
    #[inline(always)]
    pub fn usual_step(&mut self, function: &str, current: f64, step: f64) -> bool {
        if let Some(sim) = self.core.simulation.as_ref()
            && let Ok(target) = step_end(sim.time(), current, step, self.core.stop_time)
        {
            self.step_within_the_integrator_step(function, target)
        } else {
            false
        }
    }

    /// [`Self::do_step`] of any step, and of any refusal.
    #[inline(never)]
    fn do_step_in_general(&mut self, function: &str, current: f64, step: f64) -> Outcome {
        self.begin_step(current, step)
            .and_then(|target| self.step_to(function, target, false))
            .map(|_| ())
    }

    /// Checks a step from `current` by `step` and returns the time it ends at.
    pub fn begin_step(&mut self, current: f64, step: f64) -> Outcome<f64> {
        // Refused before the simulation is built (which has its own refusals).
        if !step_size_is_valid(step) {
            return Err(step_size_refused(step));
        }
        let stop_time = self.core.stop_time;
        let now = self.simulation()?.time();
        step_end(now, current, step, stop_time).map_err(|refusal| refusal.failure())
    }

    /// The body of a step checked by [`Self::begin_step`]: advances to `target`, or with
    /// `stop_at_event` to the first event before it (FMI 3.0's early return).
    pub fn step_to(
        &mut self,
        function: &str,
        target: f64,
        stop_at_event: bool,
    ) -> Outcome<StepEnd> {
        if self.step_within_the_integrator_step(function, target) {
            return Ok(StepEnd {
                early: false,
                events: 0,
            });
        }
        self.step_to_in_general(function, target, stop_at_event)
    }

    /// [`Self::step_to`] in the common case: the target is inside the integrator's
    /// current step, with the inputs held (nothing to hold after the step); the dense
    /// output alone, as the general path would do it. `false`, with nothing changed,
    /// in any other case.
    #[inline(always)]
    fn step_within_the_integrator_step(&mut self, function: &str, target: f64) -> bool {
        let Some(sim) = self.core.simulation.as_mut() else {
            return false;
        };
        if !(sim.inputs_are_held() && sim.advance_within_step(target)) {
            return false;
        }
        self.core.last_successful_time = target;
        self.core.terminate_requested = false;
        self.warn_once_outside_the_valid_range(function);
        true
    }

    /// [`Self::step_to`] of any step: integrator steps, events, interpolated inputs.
    #[inline(never)]
    fn step_to_in_general(
        &mut self,
        function: &str,
        target: f64,
        stop_at_event: bool,
    ) -> Outcome<StepEnd> {
        let logger_events = self.logger.is_enabled(LogCategory::Events);
        if self.core.simulation.is_none() {
            self.simulation()?;
        }
        let sim = self.core.simulation.as_mut().expect("built above");
        let logger = &self.logger;
        let mut events = 0usize;
        let mut on_event = |e: &EventRecord| {
            events += 1;
            if logger_events {
                log_event(logger, e);
            }
        };
        let mut result = if stop_at_event {
            sim.advance_to_first_event(target, &mut on_event)
        } else {
            sim.advance_to(target, &mut on_event).map(|()| false)
        };
        // The input derivatives were for this step: once it is complete, the inputs are
        // held at the values their polynomials reached.
        let interpolated = !(sim.inputs().a_base.is_held() && sim.inputs().f_ext.is_held());
        if interpolated && matches!(result, Ok(false)) {
            result = sim.hold_inputs().map(|_| false);
        }
        // On an error the simulation is at the last consistent point it reached.
        let reached = sim.time();
        // The outputs are not computed here: fmi2GetReal/fmi2GetBoolean compute them
        // from the state when they are read, and refuse any that is not finite. The
        // integrator itself never accepts a non-finite state.
        let c = &mut self.core;
        match result {
            Ok(early) => {
                c.last_successful_time = reached;
                c.terminate_requested = false;
                self.warn_once_outside_the_valid_range(function);
                Ok(StepEnd { early, events })
            }
            // fmi2Discard: the step got as far as `reached`, and the state there is the
            // last good one. Past a used-up step budget a shorter communication step
            // gets further (the budget is per call); past a step size at the resolution
            // of t, or where the solution or the model's forces leave the finite
            // numbers, nothing does, so the slave asks to end.
            Err(
                e @ (SimulationError::TooManySteps { .. }
                | SimulationError::LeftFiniteRange { .. }
                | SimulationError::Solver(_)),
            ) => {
                c.last_successful_time = reached;
                c.machine = MachineState::StepFailed;
                c.terminate_requested = !matches!(e, SimulationError::TooManySteps { .. });
                let sim = c.simulation.as_ref().expect("stepped above");
                let [x, v, _] = *sim.state();
                let text = explain(&e, [x, v], sim.base_acceleration());
                Err(Failure::discard(format!(
                    "{text}; the step ended early at t = {reached} s"
                )))
            }
            Err(e) => {
                // Read only here: a successful step needs none of it.
                let sim = c.simulation.as_ref().expect("stepped above");
                let [x, v, _] = *sim.state();
                let a_base = sim.base_acceleration();
                Err(Failure::error(explain(&e, [x, v], a_base)))
            }
        }
    }

    /// The time up to which the last step succeeded (the current time).
    pub fn last_successful_time(&self) -> f64 {
        self.core.last_successful_time
    }
}

/// How a step ended: at an event before its end (`early`, only when asked to stop
/// there), and how many events it located.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepEnd {
    pub early: bool,
    pub events: usize,
}

/// The value of the co-simulation output in `slot` (the state or a force at the
/// present point; `None` for [`PresentSlot::None`], every other output), the forces
/// computed once per call into `forces`, and only if one is asked for: the one
/// source of these values for both paths of [`Instance::get_real`].
#[inline(always)]
fn present_value(
    sim: &Simulation,
    slot: PresentSlot,
    forces: &mut Option<(f64, crate::model::dynamics::Forces)>,
) -> Option<f64> {
    let state = sim.state();
    Some(match slot {
        PresentSlot::None => return None,
        PresentSlot::X => state[X],
        PresentSlot::V => state[V],
        PresentSlot::EDissipated => state[DISSIPATED],
        force => {
            let (a_body, f) = *forces.get_or_insert_with(|| sim.present_forces());
            match force {
                PresentSlot::ABody => a_body,
                PresentSlot::FSpring => f.spring,
                PresentSlot::FFriction => f.friction,
                _ => f.base,
            }
        }
    })
}

/// [`Instance::get_real`] of outputs that are the state or the forces at the present
/// point of a co-simulation, the reads a master makes after every fmi2DoStep: the
/// general path's [`present_value`] without its lookups and checks of the other
/// kinds of variable. `false` if any value reference is something else, or a value
/// is not finite: the general path then reads them all, and makes the error
/// (reading has no side effects).
#[inline(always)]
fn present_outputs(sim: &Simulation, vrs: &[u32], values: &mut [f64]) -> bool {
    let mut forces = None;
    for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
        match present_value(sim, variables::present_slot(vr), &mut forces) {
            Some(v) if v.is_finite() => *value = v,
            _ => return false,
        }
    }
    true
}

/// A communication step size fmi2DoStep accepts: positive and finite.
#[inline(always)]
fn step_size_is_valid(step: f64) -> bool {
    step.is_finite() && step > 0.0
}

/// Why [`step_end`] refuses a step.
#[derive(Debug, Clone, Copy)]
enum StepRefusal {
    StepSize { step: f64 },
    CommunicationPoint { now: f64, current: f64 },
    PastTheStopTime { target: f64, stop: f64 },
}

impl StepRefusal {
    #[cold]
    #[inline(never)]
    fn failure(self) -> Failure {
        match self {
            Self::StepSize { step } => step_size_refused(step),
            Self::CommunicationPoint { now, current } => Failure::error(format!(
                "expected currentCommunicationPoint = {now} but was {current}"
            )),
            Self::PastTheStopTime { target, stop } => Failure::error(format!(
                "a step to t = {target} s goes past the stop time {stop} s"
            )),
        }
    }
}

#[cold]
#[inline(never)]
fn step_size_refused(step: f64) -> Failure {
    Failure::error(format!(
        "communicationStepSize = {step} must be positive and finite"
    ))
}

/// The time a step from `current` by `step` ends at, for an FMU at time `now` with
/// the stop time `stop_time`, or why the step is refused.
#[inline(always)]
fn step_end(now: f64, current: f64, step: f64, stop_time: Option<f64>) -> Result<f64, StepRefusal> {
    if !step_size_is_valid(step) {
        return Err(StepRefusal::StepSize { step });
    }
    if !current.is_finite() || (current - now).abs() > TIME_MATCH_TOLERANCE * now.abs().max(1.0) {
        return Err(StepRefusal::CommunicationPoint { now, current });
    }
    // The master's time may differ from ours within the slack above; the step runs
    // from our own time, so that rounding in the master's clock cannot make the FMU
    // step backwards or drift.
    let target = now + step;
    if let Some(stop) = stop_time
        && target > stop + TIME_MATCH_TOLERANCE * stop.abs().max(1.0)
    {
        return Err(StepRefusal::PastTheStopTime { target, stop });
    }
    Ok(target)
}

/// The failure of a value reference that is unknown or not a Real.
#[cold]
#[inline(never)]
fn not_a_real(vr: u32) -> Failure {
    match Instance::variable(vr, |t| t == BaseType::Real, "Real") {
        Err(failure) => failure,
        Ok(_) => unreachable!("value reference {vr} is a Real"),
    }
}

#[cold]
#[inline(never)]
fn not_finite(name: &str, value: f64) -> Failure {
    Failure::error(format!(
        "{name} = {value} is not finite: the model is outside the range \
         where it is defined"
    ))
}

/// A base mass (`m_base > 0`) is driven by `F_ext` alone, so initialization refuses to
/// guess it: a master that never sets `F_ext` would otherwise get a base in free fall
/// (its start value 0 means no support at all), and with `start_in_equilibrium` a
/// body that starts unloaded, 0.045 m up, with a peak acceleration from t = 0. The
/// message says which value holds the base at rest.
pub fn force_port_check(core: &InstanceCore) -> Outcome {
    let p = &core.params;
    if p.m_base > 0.0 && !core.f_ext_set {
        return Err(Failure::error(format!(
            "m_base = {} kg makes the base a free mass driven by the input F_ext, which was \
             never set: set F_ext before ending initialization (F_ext = -(m + m_base) g = {} N \
             holds the system at rest on its support; F_ext = 0 lets the base fall freely), \
             or set m_base = 0 for a base whose motion the input a_base prescribes",
            RealText(p.m_base),
            RealText(-(p.m + p.m_base) * p.g),
        )));
    }
    Ok(())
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
    let what = match e.event {
        Event::Stop => "stop (v = 0)",
        Event::FrictionKink(crate::model::KinkSite::RampStart) => {
            "crossing x = 0 (friction ramp start)"
        }
        Event::FrictionKink(crate::model::KinkSite::RampEnd) => {
            "crossing x = x_star (friction ramp end)"
        }
        Event::Breakaway => "breakaway (the input exceeds static friction)",
        Event::CompressionLimit => "crossing x = x_stroke_max (compression end stop)",
        Event::ReboundLimit => "crossing x = x_stroke_min (rebound end stop)",
        Event::CompressionSeparation => {
            "compression end stop lets go or takes hold again (its contact law reaches 0)"
        }
        Event::ReboundSeparation => {
            "rebound end stop lets go or takes hold again (its contact law reaches 0)"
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
    logger.log(Status::Ok, LogCategory::Events, &message);
}

impl Instance {
    /// fmi2GetDirectionalDerivative: `dv_unknown = J dv_known`, with the exact
    /// Jacobian from the model layer. The knowns are the input `a_base` and, in Model
    /// Exchange, the continuous states; the unknowns are Real outputs and state
    /// derivatives.
    pub fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Outcome {
        let mut columns = [0usize; crate::simulation::column::COUNT];
        let mut seed = crate::simulation::Sensitivity::zeros();
        for (i, &vr) in knowns.iter().enumerate() {
            let v = Self::variable(vr, |t| t == BaseType::Real, "Real")?;
            let column = variables::known_column(v.var)
                .filter(|_| {
                    variables::input_of(v.var).is_some()
                        || self.core.interface == Interface::ModelExchange
                })
                .ok_or_else(|| {
                    Failure::error(format!(
                        "{} is not a known: the knowns are a_base and F_ext{}",
                        v.name,
                        if self.core.interface == Interface::ModelExchange {
                            " and the continuous states x, v, E_dissipated, x_base, v_base"
                        } else {
                            " (in Co-Simulation the states are not inputs)"
                        }
                    ))
                })?;
            if !dv_known[i].is_finite() {
                return Err(Failure::error(format!(
                    "dvKnown[{i}] = {} is not finite",
                    dv_known[i]
                )));
            }
            columns[column] += 1;
            if columns[column] > 1 {
                return Err(Failure::error(format!("{} is listed twice", v.name)));
            }
            seed[column] = dv_known[i];
        }
        let sensitivities = match self.core.interface {
            Interface::CoSimulation => self.simulation()?.sensitivities(),
            Interface::ModelExchange => self.model()?.sensitivities(),
        };
        for (&vr, out) in unknowns.iter().zip(dv_unknown.iter_mut()) {
            let v = Self::variable(vr, |t| t == BaseType::Real, "Real")?;
            let row = variables::real_sensitivity(&sensitivities, v.var).ok_or_else(|| {
                Failure::error(format!(
                    "{} is not an unknown: the unknowns are Real outputs and state derivatives",
                    v.name
                ))
            })?;
            let value = row.dot(&seed);
            if !value.is_finite() {
                return Err(Failure::error(format!(
                    "the derivative of {} is not finite here",
                    v.name
                )));
            }
            *out = value;
        }
        Ok(())
    }
}

impl Instance {
    /// Logs a warning, once for each excursion, that the motion left the range where
    /// the restoring-force characteristic is valid (`spring::valid_displacements`):
    /// the time it left, the bound it passed and why the characteristic ends there,
    /// and `x` now. The call itself succeeds (the results go on, but that part of the
    /// motion is the characteristic's extrapolation), so it still returns fmi2OK: the
    /// paper's own rebound reaches x = -0.11 m, past the tanh fit's range, and a
    /// master should not treat the default experiment as degraded.
    #[inline(always)]
    fn warn_once_outside_the_valid_range(&mut self, function: &str) {
        let c = &mut self.core;
        let excursion = match c.interface {
            Interface::CoSimulation => c
                .simulation
                .as_mut()
                .and_then(|s| s.excursion_to_report().map(|e| (e, s.state()[X], s.time()))),
            Interface::ModelExchange => c
                .model_exchange
                .as_mut()
                .and_then(|m| m.excursion_to_report().map(|e| (e, m.state()[X], m.time()))),
        };
        if let Some((excursion, x, t)) = excursion {
            self.warn_outside_the_valid_range(function, excursion, x, t);
        }
    }

    /// The warning of [`Self::warn_once_outside_the_valid_range`].
    #[cold]
    #[inline(never)]
    fn warn_outside_the_valid_range(
        &mut self,
        function: &str,
        excursion: crate::simulation::Excursion,
        x: f64,
        t: f64,
    ) {
        self.core.range_warned = true;
        let p = self.current_parameters();
        let (bound, why) = crate::model::spring::validity_limit(&p, excursion.below);
        // Formatted without allocating (Logger::log_args): it is logged from inside a
        // step, which allocates nothing.
        self.logger.log_args(
            Status::Warning,
            LogCategory::StatusWarning,
            format_args!(
                "{function}: at t = {} s x passed {} m and left the range where the \
                 restoring-force characteristic (spring_model {}) is valid, at {why}; \
                 x = {} m at t = {} s",
                RealText(excursion.t),
                RealText(bound + 0.0), // + 0.0: -0.0 (x0 = 0) prints as 0
                p.spring_model as i32,
                RealText(x),
                RealText(t),
            ),
        );
    }
}

/// What fmi2NewDiscreteStates reports (the fields of `fmi2EventInfo`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EventInfo {
    pub values_of_continuous_states_changed: bool,
}

/// Model Exchange.
impl Instance {
    /// Checks that the host's array has the length the model's vector has.
    fn check_length(what: &str, got: usize, expected: usize) -> Outcome {
        if got == expected {
            Ok(())
        } else {
            Err(Failure::error(format!(
                "{what} = {got}, but this model has {expected}"
            )))
        }
    }

    pub fn set_time(&mut self, t: f64) -> Outcome {
        self.model()?
            .set_time(t)
            .map_err(|e| Failure::error(format!("{e}")))
    }

    pub fn set_continuous_states(&mut self, x: &[f64]) -> Outcome {
        Self::check_length("nx", x.len(), STATES.len())?;
        let y = std::array::from_fn(|i| x[i]);
        self.model()?
            .set_state(y)
            .map_err(|e| Failure::error(format!("{e}; the state is kept")))
    }

    pub fn get_continuous_states(&mut self, x: &mut [f64]) -> Outcome {
        Self::check_length("nx", x.len(), STATES.len())?;
        x.copy_from_slice(&self.model()?.state());
        Ok(())
    }

    pub fn get_nominals_of_continuous_states(&mut self, x: &mut [f64]) -> Outcome {
        Self::check_length("nx", x.len(), STATES.len())?;
        x.copy_from_slice(&crate::simulation::model_exchange::NOMINALS);
        Ok(())
    }

    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> Outcome {
        Self::check_length("nx", dx.len(), STATES.len())?;
        let me = self.model()?;
        let d = me.derivatives();
        if let Some(i) = d.iter().position(|v| !v.is_finite()) {
            let [x, v, ..] = me.state();
            return Err(Failure::error(format!(
                "der({}) = {} at x = {} m, v = {} m/s: the model is not defined there",
                variables::VARIABLES
                    .iter()
                    .find(|var| var.var == STATES[i].0)
                    .map_or("?", |var| var.name),
                d[i],
                format_real(x),
                format_real(v)
            )));
        }
        dx.copy_from_slice(&d);
        Ok(())
    }

    pub fn get_event_indicators(&mut self, z: &mut [f64]) -> Outcome {
        Self::check_length("ni", z.len(), EVENT_INDICATORS)?;
        z.copy_from_slice(&self.event_indicator_values()?);
        Ok(())
    }

    /// The event indicators as FMI 3.0's Float64 variables `event_indicator_0..4`
    /// show them, in either interface: Model Exchange's, relative to the discrete
    /// state the importer's event updates froze; in Co-Simulation those of the run's
    /// own discrete state (`Simulation::event_indicators`: the FMU has handled every
    /// event up to now, so each is the distance to the next switch of its kind).
    pub fn event_indicator_values(&mut self) -> Outcome<[f64; EVENT_INDICATORS]> {
        let values = match self.core.interface {
            Interface::ModelExchange => self.model()?.event_indicators(),
            Interface::CoSimulation => self.simulation()?.event_indicators(),
        };
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(Failure::error(format!(
                "indicator {i} = {} is not finite: the model is not defined at this state",
                values[i]
            )));
        }
        Ok(values)
    }

    /// fmi2EnterEventMode, fmi3EnterEventMode: Model Exchange notes nothing here (an
    /// input the importer sets in event mode is not yet a point of the motion; see
    /// `ModelExchange`); FMI 3.0 Co-Simulation needs eventModeUsed (an instantiation
    /// option, not a calling-sequence state).
    pub fn enter_event_mode(&mut self) -> Outcome {
        match self.core.interface {
            Interface::ModelExchange => {
                self.model()?;
            }
            Interface::CoSimulation if self.event_mode_used => {}
            Interface::CoSimulation => {
                return Err(Failure::error(
                    "the instance was instantiated with eventModeUsed = false",
                ));
            }
        }
        self.core.machine = MachineState::EventMode;
        Ok(())
    }

    /// fmi3EnterStepMode: from Co-Simulation's event mode back to step mode.
    pub fn enter_step_mode(&mut self) -> Outcome {
        self.core.machine = MachineState::StepComplete;
        Ok(())
    }

    /// FMI 3.0 Co-Simulation: the FMU is about to call the importer's
    /// intermediate-update callback from inside fmi3DoStep.
    pub fn begin_intermediate_update(&mut self) {
        self.core.machine = MachineState::IntermediateUpdate;
    }

    /// The callback returned: back in step mode, unless a call inside it was an error
    /// (then the state it left stays). Whether the step may go on.
    pub fn end_intermediate_update(&mut self) -> bool {
        if self.core.machine == MachineState::IntermediateUpdate {
            self.core.machine = MachineState::StepComplete;
        }
        self.core.machine == MachineState::StepComplete
    }

    /// fmi2NewDiscreteStates, fmi3UpdateDiscreteStates. In FMI 3.0 Co-Simulation's
    /// event mode there is nothing to update: the step handled its events, and an
    /// input set in event mode was applied when it was set.
    pub fn new_discrete_states(&mut self) -> Outcome<EventInfo> {
        if self.core.interface == Interface::CoSimulation {
            return Ok(EventInfo {
                values_of_continuous_states_changed: false,
            });
        }
        let logging = self.logger.is_enabled(LogCategory::Events);
        let me = self.model()?;
        let mode_before = me.mode();
        let (update, changed) = me.new_discrete_states();
        let (t, [x, v, ..], mode) = (me.time(), me.state(), me.mode());
        if logging && update != Default::default() {
            let mut what = Vec::new();
            if update.stopped {
                what.push("stop (v = 0)");
            }
            if update.piece_changed {
                what.push("friction-law kink");
            }
            if update.extremum {
                what.push("extreme of a_body and F_base");
            }
            if update.mode_changed && !update.stopped {
                what.push("breakaway");
            }
            let message = format!(
                "t = {t:.12} s: {} at x = {x:.9} m, v = {v:.9} m/s; mode {} -> {}",
                what.join(", "),
                mode_name(mode_before),
                mode_name(mode)
            );
            self.logger.log(Status::Ok, LogCategory::Events, &message);
        }
        Ok(EventInfo {
            values_of_continuous_states_changed: changed,
        })
    }

    pub fn enter_continuous_time_mode(&mut self) -> Outcome {
        self.model()?.enter_continuous_time_mode();
        self.core.machine = MachineState::ContinuousTimeMode;
        Ok(())
    }

    /// Returns `enterEventMode`: never, the model has no step events (its events are
    /// all state events, seen by the indicators).
    pub fn completed_integrator_step(&mut self, function: &str) -> Outcome<bool> {
        self.model()?.completed_step();
        self.warn_once_outside_the_valid_range(function);
        Ok(false)
    }
}

#[cfg(test)]
mod tests {
    //! The fast paths of fmi2DoStep and fmi2GetReal against the general ones they
    //! stand in for: the same results, bit for bit.
    use super::*;
    use crate::fmi::variables::{Var, value_reference_of};

    fn initialized() -> Instance {
        let logger = Logger::new(None, std::ptr::null_mut(), c"fast_paths".into(), false);
        let mut inst = Instance::new(logger, Interface::CoSimulation, false);
        inst.setup_experiment(Some(1e-8), 0.0, Some(2.0)).unwrap();
        inst.enter_initialization_mode().unwrap();
        inst.exit_initialization_mode().unwrap();
        inst
    }

    #[test]
    fn the_usual_step_and_read_agree_with_the_general_paths() {
        let (mut fast, mut general) = (initialized(), initialized());
        let outputs = [
            Var::X,
            Var::V,
            Var::ABody,
            Var::FBase,
            Var::FSpring,
            Var::FFriction,
        ]
        .map(value_reference_of);
        let mut fast_steps = 0;
        for i in 0..2000 {
            let t = f64::from(i) * 1e-3;
            if fast.core.simulation.as_ref().is_some_and(|sim| {
                let mut probe = *sim;
                probe.advance_within_step(sim.time() + 1e-3)
            }) {
                fast_steps += 1;
            }
            fast.do_step("fmi2DoStep", t, 1e-3).unwrap();
            let target = general.begin_step(t, 1e-3).unwrap();
            general
                .step_to_in_general("fmi2DoStep", target, false)
                .unwrap();
            assert_eq!(fast.core, general.core, "after the step at t = {t}");
            let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
            fast.get_real(&outputs, &mut a).unwrap();
            general.get_real_in_general(&outputs, &mut b).unwrap();
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "at t = {t}");
        }
        assert!(
            fast_steps > 1900,
            "{fast_steps} of 2000 steps took the fast path"
        );
    }

    #[test]
    fn inputs_are_held_is_is_held_of_both_inputs() {
        let mut inst = initialized();
        let sim = inst.core.simulation.as_mut().unwrap();
        let held = |s: &Simulation| s.inputs().a_base.is_held() && s.inputs().f_ext.is_held();
        assert!(sim.inputs_are_held() && held(sim));
        for (input, order) in [(Input::BaseAcceleration, 1), (Input::ExternalForce, 2)] {
            sim.set_input_derivative(input, order, -1.0).unwrap();
            assert!(!sim.inputs_are_held() && !held(sim));
            sim.hold_inputs().unwrap();
            assert!(sim.inputs_are_held() && held(sim));
        }
    }

    #[test]
    fn a_read_the_fast_path_does_not_serve_falls_back_to_the_general_one() {
        let mut inst = initialized();
        inst.do_step("fmi2DoStep", 0.0, 1e-3).unwrap();
        let vrs = [Var::X, Var::XMax, Var::ABody].map(value_reference_of);
        let mut values = [0.0; 3];
        inst.get_real(&vrs, &mut values).unwrap();
        let o = inst.core.simulation.as_ref().unwrap().outputs();
        assert_eq!(values, [o.x, o.x_max, o.a_body]);
        let unknown = [value_reference_of(Var::X), 9999];
        let failure = inst.get_real(&unknown, &mut values[..2]).unwrap_err();
        // The gate puts the function called in front of it.
        assert_eq!(failure.message, "unknown value reference 9999");
    }
}
