//! The bodies of the FMU-state functions of both FMI versions: fmi2GetFMUstate and
//! fmi3GetFMUState, and so on. Both versions' state handle is the same opaque pointer
//! (`fmi2FMUstate`, `fmi3FMUState`: `void*`) to a tagged copy of an instance's core;
//! each version's exports hold only its C signatures, and the gate names the caller
//! in messages. The serialized form is [`super::fmu_state`]'s.

use super::fmu_state;
use super::glue::{input_slice, output_slice};
use super::instance::{Failure, Instance, InstanceCore, Interface, Outcome};
use super::state_machine::MachineState;

/// An FMU state as both versions pass it.
pub(crate) type StatePtr = *mut std::ffi::c_void;

/// What a state handle points to: a tagged copy of an instance's core. The tag
/// catches states that were freed or never came from this FMU (as far as reading a
/// host-given pointer can).
struct StateBox {
    tag: u64,
    core: InstanceCore,
}

const STATE_TAG: u64 = 0x515A_5349_534F_5354; // "QZSISOST"

/// The state behind a handle, or an error naming the problem.
///
/// # Safety
/// A non-NULL `state` must be NULL or come from this library's fmi2GetFMUstate or
/// fmi2DeSerializeFMUstate and not have been freed.
unsafe fn state_ref<'a>(state: StatePtr) -> Outcome<&'a mut StateBox> {
    if state.is_null() {
        return Err(Failure::error("FMUstate is NULL"));
    }
    // SAFETY: by the caller's contract the pointer is a live StateBox.
    let b = unsafe { &mut *state.cast::<StateBox>() };
    if b.tag != STATE_TAG {
        return Err(Failure::error(
            "FMUstate is not a state of this FMU (or was freed)",
        ));
    }
    Ok(b)
}

/// Stores `core` into `*target`, reusing the state already there if there is one.
///
/// # Safety
/// `target` must be valid for reads and writes; `*target` NULL or a live state.
unsafe fn store_state(target: *mut StatePtr, core: InstanceCore) -> Outcome {
    // SAFETY: the caller guarantees `target` is valid.
    let slot = unsafe { &mut *target };
    if slot.is_null() {
        *slot = Box::into_raw(Box::new(StateBox {
            tag: STATE_TAG,
            core,
        }))
        .cast();
    } else {
        // SAFETY: a non-NULL entry is a state from this library (FMI: overwrite it).
        unsafe { state_ref(*slot)? }.core = core;
    }
    Ok(())
}

/// Copies the instance's core into `*slot` (a new state, or the one already there).
///
/// # Safety
/// `slot` must be NULL (refused) or valid for reads and writes, holding NULL or a state
/// from this library.
pub(crate) unsafe fn get_state(inst: &Instance, slot: *mut StatePtr) -> Outcome {
    if slot.is_null() {
        return Err(Failure::error("FMUstate is NULL"));
    }
    // SAFETY: checked non-NULL; valid by the caller's contract.
    unsafe { store_state(slot, inst.core) }
}

/// Restores the instance from a state of the same interface.
///
/// # Safety
/// `state` must be NULL (refused) or a live state from this library.
pub(crate) unsafe fn set_state(inst: &mut Instance, state: StatePtr) -> Outcome {
    // SAFETY: by the caller's contract.
    let state = unsafe { state_ref(state)? };
    if state.core.interface != inst.core.interface {
        return Err(Failure::error(format!(
            "the state is of a {} instance, this one is {}",
            state.core.interface.name(),
            inst.core.interface.name()
        )));
    }
    // FMI 3.0 Co-Simulation's event mode is reachable only with eventModeUsed.
    if !inst.event_mode_used
        && state.core.interface == Interface::CoSimulation
        && state.core.machine == MachineState::EventMode
    {
        return Err(Failure::error(
            "the state is in event mode, but this instance was instantiated with \
             eventModeUsed = false",
        ));
    }
    inst.core = state.core;
    Ok(())
}

/// Frees the state in `*slot` (if any) and clears the slot.
///
/// # Safety
/// `slot` must be NULL or valid for reads and writes, holding NULL or a live state from
/// this library.
pub(crate) unsafe fn free_state(slot: *mut StatePtr) -> Outcome {
    if slot.is_null() {
        return Ok(());
    }
    // SAFETY: non-NULL slot given by the host.
    let slot = unsafe { &mut *slot };
    if slot.is_null() {
        return Ok(());
    }
    // SAFETY: a non-NULL entry is a state from this library.
    let state = unsafe { state_ref(*slot)? };
    state.tag = 0;
    // SAFETY: it was made by Box::into_raw in store_state and is freed once: the
    // slot is cleared and the tag wiped.
    drop(unsafe { Box::from_raw(std::ptr::from_mut(state)) });
    *slot = std::ptr::null_mut();
    Ok(())
}

/// Writes the serialized size of `state` to `*size`.
///
/// # Safety
/// `state` as for [`set_state`]; `size` NULL (refused) or writable.
pub(crate) unsafe fn serialized_size(state: StatePtr, size: *mut usize) -> Outcome {
    // SAFETY: by the caller's contract.
    let state = unsafe { state_ref(state)? };
    if size.is_null() {
        return Err(Failure::error("size is NULL"));
    }
    // SAFETY: checked non-NULL.
    unsafe { *size = fmu_state::serialize(&state.core).len() };
    Ok(())
}

/// Serializes `state` into the host's buffer of `size` bytes.
///
/// # Safety
/// `state` as for [`set_state`]; `buffer` NULL (refused) or writable for `size` bytes.
pub(crate) unsafe fn serialize_state(
    state: StatePtr,
    buffer: *mut u8,
    size: usize,
    size_function: &str,
) -> Outcome {
    // SAFETY: by the caller's contract.
    let state = unsafe { state_ref(state)? };
    let bytes = fmu_state::serialize(&state.core);
    if size < bytes.len() {
        return Err(Failure::error(format!(
            "size = {size} is too small: the state needs {} bytes (see {size_function})",
            bytes.len()
        )));
    }
    // SAFETY: the host passes a buffer of `size` >= bytes.len() bytes.
    let out = unsafe { output_slice(buffer, bytes.len(), "serializedState")? };
    out.copy_from_slice(&bytes);
    Ok(())
}

/// Reads a serialized state (checked) into `*slot`.
///
/// # Safety
/// `bytes` NULL (refused unless `size` is 0) or readable for `size` bytes; `slot` as for
/// [`get_state`].
pub(crate) unsafe fn deserialize_state(
    bytes: *const u8,
    size: usize,
    slot: *mut StatePtr,
) -> Outcome {
    // SAFETY: by the caller's contract.
    let bytes = unsafe { input_slice(bytes, size, "serializedState")? };
    let core = fmu_state::deserialize(bytes).map_err(|e| Failure::error(format!("{e}")))?;
    if slot.is_null() {
        return Err(Failure::error("FMUstate is NULL"));
    }
    // SAFETY: checked non-NULL; valid by the caller's contract.
    unsafe { store_state(slot, core) }
}
