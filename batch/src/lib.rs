//! qzs_batch: runs a table of scenarios through an FMI 2.0 Co-Simulation FMU in one
//! call, over the FMU's own C API.
//!
//! It is an importer, not a model: it loads the FMU's binary (the `.so` of an
//! extracted FMU) with libloading and calls its FMI 2.0 functions, one instance per
//! call, reused across the rows (`runner` has the call sequence, which is that of
//! examples/qzs_sweep.py's fmpy runner, so the results are the same bits). The C ABI
//! is one function, [`qzs_batch_run`], called once per batch (a Dask partition) by
//! examples/qzs_batch.py through ctypes with NumPy arrays:
//!
//! ```c
//! int32_t qzs_batch_run(const QzsBatchSpec *spec, char *error, size_t error_len);
//! ```
//!
//! It returns [`QZS_BATCH_OK`] when every row ran, each with its status and message
//! (a row that fails does not stop the others), or a negative code with a message in
//! `error` when the arguments are wrong or the FMU cannot be loaded or instantiated;
//! then no row ran.
//!
//! `unsafe` lives at the C boundaries only: here (the arguments' pointers become
//! slices and strings, after the checks of [`check`]), in `api` (loading the library)
//! and in `runner` (each call into the FMU).

mod api;
mod log_sink;
mod runner;

use runner::{Batch, Kind, Pulse, Results};
use std::ffi::{CStr, c_char};
use std::path::Path;

/// The ABI version a caller must put in [`QzsBatchSpec::abi_version`].
pub const QZS_BATCH_ABI_VERSION: u32 = 1;

/// Every row ran (each has its status).
pub const QZS_BATCH_OK: i32 = 0;
/// An argument is wrong (a NULL pointer where data is needed, a bad count, type code,
/// ABI version or string); nothing was run.
pub const QZS_BATCH_BAD_ARGUMENT: i32 = -1;
/// The FMU's library cannot be loaded, or lacks an FMI 2.0 function.
pub const QZS_BATCH_CANNOT_LOAD: i32 = -2;
/// `fmi2Instantiate` returned NULL for the batch's first instance.
pub const QZS_BATCH_CANNOT_INSTANTIATE: i32 = -3;
/// A bug of this library (a panic, caught at the boundary).
pub const QZS_BATCH_INTERNAL: i32 = -4;

/// One batch. Arrays are C arrays of the lengths given; a table is row-major.
#[repr(C)]
pub struct QzsBatchSpec {
    /// [`QZS_BATCH_ABI_VERSION`].
    pub abi_version: u32,
    /// Path of the FMU's shared library (NUL-terminated).
    pub library: *const c_char,
    /// The model description's guid (NUL-terminated).
    pub guid: *const c_char,
    /// fmi2Instantiate's fmuResourceLocation, a file URI (NUL-terminated), or NULL
    /// for an empty string.
    pub resource_uri: *const c_char,
    /// The instance's name (NUL-terminated), or NULL for "batch".
    pub instance_name: *const c_char,
    pub n_rows: usize,
    pub n_cols: usize,
    /// n_rows x n_cols start values; NaN: the column is not set in that row.
    pub values: *const f64,
    /// n_cols value references.
    pub value_refs: *const u32,
    /// n_cols type codes: 0 Real, 1 Integer (the value is truncated toward zero),
    /// 2 Boolean (nonzero is true).
    pub kinds: *const u8,
    /// n_rows stop times, s.
    pub stop_times: *const f64,
    /// n_rows tolerances; NaN: fmi2SetupExperiment without a tolerance.
    pub tolerances: *const f64,
    /// n_rows half-sine pulse peaks and durations (NaN: no pulse), or both NULL.
    pub pulse_peaks: *const f64,
    pub pulse_durations: *const f64,
    /// The input a pulse drives (a_base), and its communication steps per pulse.
    pub pulse_vr: u32,
    pub pulse_steps: u32,
    /// fmi2DoStep calls from the start (or the pulse's end) to the stop time, >= 1.
    pub steps: u32,
    pub n_out: usize,
    /// n_out value references and type codes of the outputs read at the stop time.
    pub out_refs: *const u32,
    pub out_kinds: *const u8,
    /// Out: n_rows x n_out values (Booleans 0 or 1), NaN in a failed row.
    pub outputs: *mut f64,
    /// Out: n_rows statuses: 0 ok; 2, 3, 4 the fmi2Status (discard, error, fatal) of
    /// the call that failed; -1 a value that is not a 32-bit integer; -2 no instance
    /// (instantiating again after a failure failed).
    pub status: *mut i32,
    /// Out: n_rows message slots of message_len bytes: for a failed row, the failure
    /// and the FMU's log messages of the row, NUL-terminated (cut to fit, ending in
    /// "..."); the slot of a row that ran is not written.
    pub messages: *mut c_char,
    pub message_len: usize,
}

/// What is wrong with the arguments.
#[derive(Debug, PartialEq, Eq)]
pub struct ArgError(pub String);

/// `Err` if `p` is NULL, or not aligned for `T` (a NumPy array can be unaligned,
/// e.g. one unpickled from a byte buffer), when `n > 0` elements are needed.
fn usable<T>(p: *const T, n: usize, name: &str) -> Result<(), ArgError> {
    if p.is_null() {
        return Err(ArgError(format!(
            "{name} is NULL but {n} elements are needed"
        )));
    }
    if !p.is_aligned() {
        return Err(ArgError(format!(
            "{name} is not aligned to {} bytes: pass an aligned array",
            std::mem::align_of::<T>()
        )));
    }
    Ok(())
}

/// A slice of `n` elements at `p`: `Err` if `p` is NULL or misaligned and `n > 0`.
///
/// # Safety
/// A non-NULL `p` points to `n` initialised elements that stay valid and unchanged
/// for `'a`.
unsafe fn slice<'a, T>(p: *const T, n: usize, name: &str) -> Result<&'a [T], ArgError> {
    if n == 0 {
        return Ok(&[]);
    }
    usable(p, n, name)?;
    // SAFETY: the caller's promise (n elements, alive for 'a); non-NULL and aligned.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// # Safety
/// As [`slice`], for writing: no other reference to those elements exists for `'a`.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, name: &str) -> Result<&'a mut [T], ArgError> {
    if n == 0 {
        return Ok(&mut []);
    }
    usable(p.cast_const(), n, name)?;
    // SAFETY: the caller's promise (n elements, exclusive for 'a); non-NULL and aligned.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// # Safety
/// A non-NULL `p` is a NUL-terminated string valid for `'a`.
unsafe fn string<'a>(p: *const c_char, name: &str) -> Result<Option<&'a CStr>, ArgError> {
    if p.is_null() {
        return Ok(None);
    }
    // SAFETY: the caller's promise.
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str()
        .map_err(|_| ArgError(format!("{name} is not UTF-8")))?;
    Ok(Some(s))
}

fn product(a: usize, b: usize, what: &str) -> Result<usize, ArgError> {
    a.checked_mul(b)
        .ok_or_else(|| ArgError(format!("{what}: {a} x {b} elements overflow")))
}

fn kinds(codes: &[u8], refs: &[u32], what: &str) -> Result<Vec<(u32, Kind)>, ArgError> {
    codes
        .iter()
        .zip(refs)
        .enumerate()
        .map(|(i, (&code, &vr))| {
            Kind::from_code(code).map(|k| (vr, k)).ok_or_else(|| {
                ArgError(format!(
                    "{what}[{i}] = {code} is not a type code (0 Real, 1 Integer, 2 Boolean)"
                ))
            })
        })
        .collect()
}

/// The checked batch: library path, what to run, where the results go.
pub struct Checked<'a> {
    library: &'a Path,
    batch: Batch<'a>,
    results: Results<'a>,
}

/// Checks every argument of `spec` and turns its pointers into slices and strings.
///
/// # Safety
/// `spec` is NULL or points to a [`QzsBatchSpec`] whose non-NULL pointers point to
/// arrays of the lengths its counts give (strings NUL-terminated), valid for `'a`,
/// the out arrays not aliased.
pub unsafe fn check<'a>(spec: *const QzsBatchSpec) -> Result<Checked<'a>, ArgError> {
    use std::os::unix::ffi::OsStrExt;

    if spec.is_null() {
        return Err(ArgError("spec is NULL".into()));
    }
    // SAFETY: non-NULL, and the caller's promise.
    let s = unsafe { &*spec };
    if s.abi_version != QZS_BATCH_ABI_VERSION {
        return Err(ArgError(format!(
            "abi_version {} is not this library's {QZS_BATCH_ABI_VERSION}",
            s.abi_version
        )));
    }
    // SAFETY (the strings): the caller's promise for each pointer.
    let library = unsafe { string(s.library, "library")? }
        .ok_or_else(|| ArgError("library is NULL".into()))?;
    let guid = unsafe { string(s.guid, "guid")? }.ok_or_else(|| ArgError("guid is NULL".into()))?;
    let resources = unsafe { string(s.resource_uri, "resource_uri")? }.unwrap_or(c"");
    let instance_name = unsafe { string(s.instance_name, "instance_name")? }.unwrap_or(c"batch");
    if s.steps == 0 {
        return Err(ArgError("steps must be >= 1".into()));
    }
    if s.pulse_peaks.is_null() != s.pulse_durations.is_null() {
        return Err(ArgError(
            "pulse_peaks and pulse_durations: give both or neither".into(),
        ));
    }
    if !s.pulse_peaks.is_null() && s.pulse_steps == 0 {
        return Err(ArgError("pulse_steps must be >= 1 with pulses".into()));
    }
    if s.n_rows > 0 && s.message_len == 0 {
        return Err(ArgError(
            "message_len must be >= 1 (room for the NUL)".into(),
        ));
    }
    let n_values = product(s.n_rows, s.n_cols, "values")?;
    let n_outputs = product(s.n_rows, s.n_out, "outputs")?;
    let n_messages = product(s.n_rows, s.message_len, "messages")?;
    // SAFETY (the arrays): the caller's promise for each pointer and its count.
    let value_refs = unsafe { slice(s.value_refs, s.n_cols, "value_refs")? };
    let columns = kinds(
        unsafe { slice(s.kinds, s.n_cols, "kinds")? },
        value_refs,
        "kinds",
    )?;
    let out_refs = unsafe { slice(s.out_refs, s.n_out, "out_refs")? };
    let outputs = kinds(
        unsafe { slice(s.out_kinds, s.n_out, "out_kinds")? },
        out_refs,
        "out_kinds",
    )?;
    let pulse = if s.pulse_peaks.is_null() {
        None
    } else {
        Some(Pulse {
            peaks: unsafe { slice(s.pulse_peaks, s.n_rows, "pulse_peaks")? },
            durations: unsafe { slice(s.pulse_durations, s.n_rows, "pulse_durations")? },
            vr: s.pulse_vr,
            steps: s.pulse_steps,
        })
    };
    let batch = Batch {
        guid,
        resources,
        instance_name,
        n_rows: s.n_rows,
        columns,
        values: unsafe { slice(s.values, n_values, "values")? },
        stop_times: unsafe { slice(s.stop_times, s.n_rows, "stop_times")? },
        tolerances: unsafe { slice(s.tolerances, s.n_rows, "tolerances")? },
        pulse,
        steps: s.steps,
        outputs,
    };
    let results = Results {
        outputs: unsafe { slice_mut(s.outputs, n_outputs, "outputs")? },
        status: unsafe { slice_mut(s.status, s.n_rows, "status")? },
        // c_char and u8 have the same size and alignment.
        messages: unsafe { slice_mut(s.messages.cast::<u8>(), n_messages, "messages")? },
        message_len: s.message_len,
    };
    Ok(Checked {
        library: Path::new(std::ffi::OsStr::from_bytes(library.to_bytes())),
        batch,
        results,
    })
}

/// Writes `text` into `error` (NUL-terminated, cut to fit; nothing if NULL or 0).
fn write_error(error: *mut c_char, error_len: usize, text: &str) {
    if error.is_null() || error_len == 0 {
        return;
    }
    let n = text.len().min(error_len - 1);
    // SAFETY: the caller gives `error_len` writable bytes at `error` (see qzs_batch_run).
    let buf = unsafe { std::slice::from_raw_parts_mut(error.cast::<u8>(), error_len) };
    buf[..n].copy_from_slice(&text.as_bytes()[..n]);
    buf[n] = 0;
}

/// Runs a batch (see the crate's documentation and [`QzsBatchSpec`]).
///
/// # Safety
/// `spec` as [`check`] says; `error` is NULL or has `error_len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn qzs_batch_run(
    spec: *const QzsBatchSpec,
    error: *mut c_char,
    error_len: usize,
) -> i32 {
    let outcome = std::panic::catch_unwind(|| {
        // SAFETY: the caller's promise, passed on.
        let mut checked = match unsafe { check(spec) } {
            Ok(c) => c,
            Err(ArgError(text)) => return (QZS_BATCH_BAD_ARGUMENT, text),
        };
        let api = match api::Api::shared(checked.library) {
            Ok(api) => api,
            Err(text) => return (QZS_BATCH_CANNOT_LOAD, text),
        };
        match runner::run(&api, &checked.batch, &mut checked.results) {
            Ok(()) => (QZS_BATCH_OK, String::new()),
            Err(text) => (QZS_BATCH_CANNOT_INSTANTIATE, text),
        }
    });
    let (code, text) = outcome.unwrap_or_else(|_| {
        (
            QZS_BATCH_INTERNAL,
            "qzs_batch panicked (a bug of the batch runner)".to_string(),
        )
    });
    write_error(error, error_len, &text);
    code
}

#[cfg(test)]
mod tests;
