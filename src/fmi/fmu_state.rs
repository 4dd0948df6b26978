//! FMU state: copies of an instance's [`InstanceCore`], and their serialized form.
//!
//! Serialized layout (all little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 0..8 | magic `QZSISOST` |
//! | 8..12 | format version (u32) |
//! | 12..16 | payload length in bytes (u32) |
//! | 16..24 | FNV-1a 64 checksum of the payload |
//! | 24.. | payload: 64-bit words (see `persist`) |
//!
//! Truncated, corrupted or foreign bytes are refused with a message; a state read
//! back continues bit-identically.

use super::instance::{InstanceCore, Interface};
use super::state_machine::MachineState;
use crate::persist::{DecodeError, WordReader, WordWriter};
use crate::simulation::{ModelExchange, Simulation};

const MAGIC: &[u8; 8] = b"QZSISOST";
/// Version 2: the Simulation's friction piece and the instance's
/// `terminate_requested` were added. Version 3: the integration method (DOPRI5 or
/// DOP853) is recorded before the stepper. Version 4: the running extremes of `a_body`
/// and `F_base` with the current step's candidates; the interface type (Co-Simulation
/// or Model Exchange) first, and the Model Exchange model last. Version 5: the
/// steppers' step-size controller memory (predictive, and DOP853's PI) and whether the
/// last step was shortened to a time limit. Version 6: `start_in_equilibrium` with the
/// parameters, and whether the range warning was given. Version 8: the
/// co-simulation's inputs set since it last moved (applied when it moves on). Version
/// 9: the end stops' parameters, the run's records (stop contacts, the exit from the
/// valid range, the last stick, the last two stops), the end stop in the piece of the
/// right-hand side, and whether the host has set `F_ext`. Version 10: the end stops'
/// contact law and exponent, the contacts of a body past a limit that the stop has let
/// go of, and the separation events. Version 11: `x` with each candidate extreme of
/// the current step, and the excursions outside the valid range (their count, the
/// latest, whether the last point noted was outside, and how many were reported)
/// with the records.
const VERSION: u32 = 11;
const HEADER_LEN: usize = 24;

/// FNV-1a, 64 bit: a few lines, and enough to catch corruption (not tampering).
fn checksum(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn encode_core(core: &InstanceCore, w: &mut WordWriter) {
    w.u64(match core.interface {
        Interface::CoSimulation => 0,
        Interface::ModelExchange => 1,
    });
    w.u64(u64::from(core.machine.code()));
    crate::simulation::encode_parameters(&core.params, w);
    w.f64s(&[core.a_base, core.f_ext]);
    for rates in &core.input_rates {
        w.f64s(rates);
    }
    w.f64(core.tolerance);
    w.f64(core.start_time);
    match core.stop_time {
        None => w.u64(0),
        Some(t) => {
            w.u64(1);
            w.f64(t);
        }
    }
    w.f64(core.last_successful_time);
    w.bool(core.terminate_requested);
    w.bool(core.range_warned);
    w.bool(core.f_ext_set);
    match &core.simulation {
        None => w.u64(0),
        Some(sim) => {
            w.u64(1);
            sim.encode(w);
        }
    }
    match &core.model_exchange {
        None => w.u64(0),
        Some(me) => {
            w.u64(1);
            me.encode(w);
        }
    }
}

fn decode_core(r: &mut WordReader) -> Result<InstanceCore, DecodeError> {
    let interface = match r.index(2, "interface type")? {
        0 => Interface::CoSimulation,
        _ => Interface::ModelExchange,
    };
    let machine = MachineState::from_code(
        r.index(MachineState::ALL.len() as u64, "calling-sequence state")? as u8,
    )
    .expect("index checked");
    // Only states the interface reaches (FMI 3.0 Co-Simulation's event mode
    // included), and none inside a step or the intermediate-update callback:
    // fmi2GetFMUstate and fmi3GetFMUState are not allowed there.
    if !interface.reaches(machine) {
        return Err(DecodeError(format!(
            "calling-sequence state {} does not belong to the state's interface",
            machine.name()
        )));
    }
    if matches!(
        machine,
        MachineState::StepInProgress | MachineState::Fatal | MachineState::IntermediateUpdate
    ) {
        return Err(DecodeError(format!(
            "calling-sequence state {} cannot be stored in an FMU state",
            machine.name()
        )));
    }
    let params = crate::simulation::decode_parameters(r)?;
    let a_base = r.finite("a_base")?;
    let f_ext = r.finite("F_ext")?;
    let input_rates = [
        r.finite_array("a_base derivatives")?,
        r.finite_array("F_ext derivatives")?,
    ];
    let tolerance = r.finite("tolerance")?;
    let start_time = r.finite("start time")?;
    let stop_time = match r.bool()? {
        false => None,
        true => Some(r.finite("stop time")?),
    };
    let last_successful_time = r.finite("last successful time")?;
    let terminate_requested = r.bool()?;
    let range_warned = r.bool()?;
    let f_ext_set = r.bool()?;
    let simulation = match r.bool()? {
        false => None,
        true => Some(Simulation::decode(r)?),
    };
    let model_exchange = match r.bool()? {
        false => None,
        true => Some(ModelExchange::decode(r)?),
    };
    if (interface == Interface::CoSimulation && model_exchange.is_some())
        || (interface == Interface::ModelExchange && simulation.is_some())
    {
        return Err(DecodeError(
            "the state holds a model of the other interface".into(),
        ));
    }
    let core = InstanceCore {
        interface,
        machine,
        params,
        a_base,
        f_ext,
        input_rates,
        tolerance,
        start_time,
        stop_time,
        simulation,
        model_exchange,
        last_successful_time,
        terminate_requested,
        range_warned,
        f_ext_set,
    };
    check_core(&core)?;
    Ok(core)
}

/// The consistency of a decoded instance beyond what each part checks of itself (the
/// simulation and the Model Exchange model check theirs as they are read): the parts
/// agree with each other and with the calling-sequence state, as an instance leaves
/// them. The message names the field.
fn check_core(core: &InstanceCore) -> Result<(), DecodeError> {
    // The rule fmi2SetupExperiment and fmi3EnterInitializationMode apply.
    if crate::simulation::tolerance_to_use(core.tolerance) != Ok(core.tolerance) {
        return Err(DecodeError(format!(
            "tolerance {:e} is not one the FMU runs at",
            core.tolerance
        )));
    }
    if let Some(stop) = core.stop_time
        && stop < core.start_time
    {
        return Err(DecodeError(format!(
            "stop time {stop:e} s is before the start time {:e} s",
            core.start_time
        )));
    }
    if !(core.last_successful_time >= core.start_time
        && core
            .stop_time
            .is_none_or(|stop| core.last_successful_time <= stop))
    {
        return Err(DecodeError(format!(
            "last successful time {:e} s is outside the experiment [{:e}, {:?}] s",
            core.last_successful_time, core.start_time, core.stop_time
        )));
    }
    // Before initialization there is no model; from its end on there is one.
    let has_model = core.simulation.is_some() || core.model_exchange.is_some();
    let needs_model = matches!(
        core.machine,
        MachineState::StepComplete
            | MachineState::StepFailed
            | MachineState::StepCanceled
            | MachineState::EventMode
            | MachineState::ContinuousTimeMode
    );
    if (core.machine == MachineState::Instantiated && has_model) || (needs_model && !has_model) {
        return Err(DecodeError(format!(
            "calling-sequence state {} {} a model",
            core.machine.name(),
            if has_model { "cannot have" } else { "needs" }
        )));
    }
    if let Some(sim) = &core.simulation {
        // Outside `error` the last successful time is the simulation's own time, from
        // which the next step runs.
        if core.machine != MachineState::Error && sim.time() != core.last_successful_time {
            return Err(DecodeError(format!(
                "last successful time {:e} s is not the simulation's time {:e} s",
                core.last_successful_time,
                sim.time()
            )));
        }
        // Until initialization ends the inputs are the instance's start values, and
        // the simulation is built from them; from then on the simulation alone holds
        // them (`Instance::model_owns_inputs`).
        let inputs = sim.inputs();
        if inputs_are_start_values(core)
            && (inputs.a_base.value != core.a_base || inputs.f_ext.value != core.f_ext)
        {
            return Err(DecodeError(format!(
                "the simulation's inputs (a_base = {:e}, F_ext = {:e}) are not the \
                 instance's ({:e}, {:e})",
                inputs.a_base.value, inputs.f_ext.value, core.a_base, core.f_ext
            )));
        }
        // Inputs change from the start on (their anchor), and the FMU never lowers its
        // step budget: a lower one would end the next steps early.
        if sim.inputs().anchor < core.start_time {
            return Err(DecodeError(format!(
                "input anchor time {:e} s is before the start time {:e} s",
                sim.inputs().anchor,
                core.start_time
            )));
        }
        if sim.max_steps_per_advance != crate::simulation::DEFAULT_MAX_STEPS_PER_ADVANCE {
            return Err(DecodeError(format!(
                "step budget {} is not this FMU's",
                sim.max_steps_per_advance
            )));
        }
        // What the next read returns is defined (the rule fmi2GetReal applies).
        if let Some((name, value)) = super::instance::non_finite_output(&sim.outputs()) {
            return Err(DecodeError(format!(
                "output {name} = {value} at the state is not finite"
            )));
        }
        if sim.tolerance() != core.tolerance {
            return Err(DecodeError(format!(
                "solver tolerance {:e} is not the instance's tolerance {:e}",
                sim.tolerance(),
                core.tolerance
            )));
        }
        // The parameters are fixed from the end of initialization mode on; before, the
        // simulation is built from (and rebuilt after a change of) the values set.
        if *sim.parameters() != core.params {
            return Err(DecodeError(
                "the simulation's parameters are not the instance's".into(),
            ));
        }
    }
    if let Some(me) = &core.model_exchange {
        if *me.parameters() != core.params {
            return Err(DecodeError(
                "the model's parameters are not the instance's".into(),
            ));
        }
        if inputs_are_start_values(core)
            && (me.base_acceleration() != core.a_base || me.external_force() != core.f_ext)
        {
            return Err(DecodeError(
                "the model's inputs are not the instance's".into(),
            ));
        }
        // (Its outputs may be undefined at a state the importer set: fmi2GetReal then
        // refuses them, as it would have before the state was saved.)
        crate::simulation::check_mode_agrees_with_v(me.mode(), me.state()[1])?;
    }
    Ok(())
}

/// The serialized bytes of an FMU state.
pub fn serialize(core: &InstanceCore) -> Vec<u8> {
    let mut w = WordWriter::default();
    encode_core(core, &mut w);
    let payload: Vec<u8> = w.words.iter().flat_map(|x| x.to_le_bytes()).collect();
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(&checksum(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
}

/// Reads bytes written by [`serialize`], refusing anything else.
pub fn deserialize(bytes: &[u8]) -> Result<InstanceCore, DecodeError> {
    if bytes.len() < HEADER_LEN {
        return Err(DecodeError(format!(
            "{} bytes is too short for a QzsIsolator FMU state (header alone is {HEADER_LEN})",
            bytes.len()
        )));
    }
    if &bytes[..8] != MAGIC {
        return Err(DecodeError(
            "the bytes are not a QzsIsolator FMU state (wrong magic number)".into(),
        ));
    }
    let word = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().expect("4 bytes"));
    let version = word(8);
    if version != VERSION {
        return Err(DecodeError(format!(
            "FMU state format version {version} is not supported (this FMU reads version {VERSION})"
        )));
    }
    let length = word(12) as usize;
    let payload = &bytes[HEADER_LEN..];
    if payload.len() != length || !length.is_multiple_of(8) {
        return Err(DecodeError(format!(
            "FMU state is truncated or padded: header says {length} payload bytes, found {}",
            payload.len()
        )));
    }
    let stored = u64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes"));
    if checksum(payload) != stored {
        return Err(DecodeError(
            "FMU state is corrupted (checksum mismatch)".into(),
        ));
    }
    let words: Vec<u64> = payload
        .chunks_exact(8)
        .map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    let mut r = WordReader::new(&words);
    let core = decode_core(&mut r)?;
    if !r.is_at_end() {
        return Err(DecodeError("FMU state has trailing data".into()));
    }
    Ok(core)
}

/// Whether the instance's start values are its inputs, from which the model is built:
/// until initialization ends (then the model owns them).
fn inputs_are_start_values(core: &InstanceCore) -> bool {
    matches!(
        core.machine,
        MachineState::Instantiated | MachineState::InitializationMode
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn running_core() -> InstanceCore {
        let mut core = InstanceCore::new(Interface::CoSimulation);
        let mut sim = Simulation::new(core.params, 0.0, 1e-8).unwrap();
        sim.advance_to(0.25, |_| {}).unwrap();
        core.simulation = Some(sim);
        core.last_successful_time = 0.25;
        core.machine = MachineState::StepComplete;
        core.stop_time = Some(2.0);
        core
    }

    #[test]
    fn round_trip_is_exact() {
        let core = running_core();
        let bytes = serialize(&core);
        assert_eq!(deserialize(&bytes).unwrap(), core);
    }

    /// FMI 3.0 Co-Simulation with eventModeUsed is in event mode right after
    /// initialization: such a state reads back; the states
    /// inside a step or the intermediate-update callback, and Model Exchange's
    /// continuous-time mode, never belong to a Co-Simulation state.
    #[test]
    fn co_simulation_event_mode_reads_back_and_foreign_states_do_not() {
        let mut core = running_core();
        core.machine = MachineState::EventMode;
        assert_eq!(deserialize(&serialize(&core)).unwrap(), core);
        for (machine, says) in [
            (MachineState::ContinuousTimeMode, "does not belong"),
            (MachineState::IntermediateUpdate, "cannot be stored"),
            (MachineState::StepInProgress, "cannot be stored"),
        ] {
            core.machine = machine;
            let e = deserialize(&serialize(&core)).unwrap_err();
            assert!(e.0.contains(says), "{machine:?}: {e:?}");
        }
    }

    #[test]
    fn a_last_successful_time_off_the_simulation_is_refused() {
        let mut core = running_core();
        core.last_successful_time = 0.25 + 1e-12;
        let e = deserialize(&serialize(&core)).unwrap_err();
        assert!(e.0.contains("is not the simulation's time"), "{e:?}");
        // In `error` the two may differ (the step failed after an event).
        core.machine = MachineState::Error;
        assert_eq!(deserialize(&serialize(&core)).unwrap(), core);
    }

    #[test]
    fn every_truncation_and_single_bit_flip_is_refused() {
        let bytes = serialize(&running_core());
        for len in 0..bytes.len() {
            assert!(deserialize(&bytes[..len]).is_err(), "length {len}");
        }
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x10;
            assert!(deserialize(&b).is_err(), "flip in byte {i}");
        }
    }
}
