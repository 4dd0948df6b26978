//! qzs_batch: runs a table of scenarios through an FMI 2.0 Co-Simulation FMU in one
//! call, over the FMU's own C API.
//!
//! It is an importer, not a model: it loads the FMU's binary (the `.so` of an
//! extracted FMU) with libloading and calls its FMI 2.0 functions, one instance per
//! call, reused across the rows (`runner` has the call sequence, which is that of
//! qzs/sweep.py's fmpy runner, so the results are the same bits). The C ABI
//! is one function, [`qzs_batch_run`], called once per batch (a Dask partition) by
//! qzs/batch.py through ctypes with NumPy arrays:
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
//! slices and strings, after the checks of [`check`]: each array carries its length,
//! checked against the counts and by the FMU's own rule for a host array), in `api` (loading the library)
//! and in `runner` (each call into the FMU).

mod api;
// The rule for a caller's (pointer, length) pair: the FMU's own (its C glue uses the
// same file), included rather than linked, so that this importer depends on nothing of
// the model.
#[path = "../../src/fmi/host_array.rs"]
mod host_array;
mod log_sink;
mod runner;

use runner::{Batch, Kind, Pulse, Results, Signal};
use std::ffi::{CStr, c_char};
use std::path::Path;

/// The ABI version a caller must put in [`QzsBatchSpec::abi_version`].
pub const QZS_BATCH_ABI_VERSION: u32 = 2;

/// Every row ran (each has its status).
pub const QZS_BATCH_OK: i32 = 0;
/// An argument is wrong (a NULL pointer where data is needed, an array whose length is
/// not the one the counts need, a count no array can have, a bad type code, ABI
/// version, string or signal); nothing was run.
pub const QZS_BATCH_BAD_ARGUMENT: i32 = -1;
/// The FMU's library cannot be loaded, or lacks an FMI 2.0 function.
pub const QZS_BATCH_CANNOT_LOAD: i32 = -2;
/// `fmi2Instantiate` returned NULL for the batch's first instance.
pub const QZS_BATCH_CANNOT_INSTANTIATE: i32 = -3;
/// A bug of this library (a panic, caught at the boundary).
pub const QZS_BATCH_INTERNAL: i32 = -4;

/// One batch. The counts (`n_rows`, `n_cols`, `n_out`, `n_samples`, `n_traces`,
/// `message_len`) give the shape; every array comes with its own length (`*_len`, in
/// elements), which must be the one the counts need, else the batch is refused
/// ([`QZS_BATCH_BAD_ARGUMENT`], a message naming the array and both lengths). An array
/// of length 0 may be NULL. A table is row-major.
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
    pub values_len: usize,
    /// n_cols value references.
    pub value_refs: *const u32,
    pub value_refs_len: usize,
    /// n_cols type codes: 0 Real, 1 Integer (the value is truncated toward zero),
    /// 2 Boolean (nonzero is true).
    pub kinds: *const u8,
    pub kinds_len: usize,
    /// n_rows stop times, s; none (length 0) with a signal, whose end is the stop time.
    pub stop_times: *const f64,
    pub stop_times_len: usize,
    /// n_rows tolerances; NaN: fmi2SetupExperiment without a tolerance.
    pub tolerances: *const f64,
    pub tolerances_len: usize,
    /// n_rows half-sine pulse peaks and durations (NaN: no pulse), or both of length 0
    /// (no pulses; always so with a signal).
    pub pulse_peaks: *const f64,
    pub pulse_peaks_len: usize,
    pub pulse_durations: *const f64,
    pub pulse_durations_len: usize,
    /// The input a pulse drives (a_base), and its communication steps per pulse.
    pub pulse_vr: u32,
    pub pulse_steps: u32,
    /// fmi2DoStep calls from the start (or the pulse's end) to the stop time, >= 1
    /// (not used with a signal: one step per sample interval).
    pub steps: u32,
    /// An input signal: `n_samples` samples at t_k = k dt (k = 0 .. n_samples - 1),
    /// shared by the rows (`signal_len` = n_samples) or one per row (`signal_len` =
    /// n_rows x n_samples, row-major); `signal_len` 0: no signal. Each row then runs
    /// from 0 to (n_samples - 1) dt, the input `signal_vr` piecewise linear between
    /// the samples: sample k is set with fmi2SetReal, the slope to sample k + 1 with
    /// fmi2SetRealInputDerivatives (order 1), then one fmi2DoStep of dt.
    pub signal: *const f64,
    pub signal_len: usize,
    /// Samples per row, >= 2 with a signal.
    pub n_samples: usize,
    /// The sample interval, s (finite, > 0).
    pub signal_dt: f64,
    /// The input the signal drives (a_base); no column may set it.
    pub signal_vr: u32,
    pub n_out: usize,
    /// n_out value references and type codes of the outputs read at the stop time.
    pub out_refs: *const u32,
    pub out_refs_len: usize,
    pub out_kinds: *const u8,
    pub out_kinds_len: usize,
    /// Out: n_rows x n_out values (Booleans 0 or 1), NaN in a failed row.
    pub outputs: *mut f64,
    pub outputs_len: usize,
    /// Time histories at the signal's samples (only with a signal): n_traces value
    /// references and type codes of the variables recorded.
    pub n_traces: usize,
    pub trace_refs: *const u32,
    pub trace_refs_len: usize,
    pub trace_kinds: *const u8,
    pub trace_kinds_len: usize,
    /// Out: n_rows x n_traces x n_samples values (trace j of row r at sample k is
    /// element (r n_traces + j) n_samples + k; Booleans 0 or 1), each read after the
    /// sample's input is set and before its step; NaN throughout a failed row.
    pub traces: *mut f64,
    pub traces_len: usize,
    /// Out: n_rows statuses: 0 ok; 2, 3, 4 the fmi2Status (discard, error, fatal) of
    /// the call that failed; -1 a value that is not a 32-bit integer; -2 no instance
    /// (instantiating again after a failure failed).
    pub status: *mut i32,
    pub status_len: usize,
    /// Out: n_rows message slots of message_len bytes (messages_len = n_rows x
    /// message_len): for a failed row, the failure and the FMU's log messages of the
    /// row, NUL-terminated (cut to fit, ending in "..."); the slot of a row that ran is
    /// not written.
    pub messages: *mut c_char,
    pub messages_len: usize,
    pub message_len: usize,
}

/// What is wrong with the arguments.
#[derive(Debug, PartialEq, Eq)]
pub struct ArgError(pub String);

/// A caller's array whose pointer and length passed every check: a slice can be made
/// of it ([`Array::slice`]). All arrays of a spec are checked before any slice is
/// made, so that a refused spec never has a slice made of its memory.
struct Array<T> {
    ptr: *const T,
    len: usize,
}

/// The array `(ptr, len)` named `name`, which must have `want` elements (`shape` says
/// why, e.g. "n_rows"): a wrong length, a NULL pointer with elements, a misaligned
/// pointer or more than isize::MAX bytes (the rule of `host_array::check`, the FMU's
/// own) is refused.
fn array<T>(
    ptr: *const T,
    len: usize,
    want: usize,
    shape: &str,
    name: &str,
) -> Result<Array<T>, ArgError> {
    use host_array::Problem;
    if len != want {
        return Err(ArgError(format!(
            "{name} has {len} elements but {shape} needs {want}"
        )));
    }
    match host_array::check(ptr, len) {
        Ok(_) => Ok(Array { ptr, len }),
        Err(Problem::Null) => Err(ArgError(format!(
            "{name} is NULL but {len} elements are needed"
        ))),
        Err(Problem::TooLong) => Err(ArgError(format!(
            "{name}: {len} elements of {} bytes are more than an array can hold (isize::MAX bytes)",
            std::mem::size_of::<T>()
        ))),
        Err(Problem::Misaligned) => Err(ArgError(format!(
            "{name} is not aligned to {} bytes: pass an aligned array",
            std::mem::align_of::<T>()
        ))),
    }
}

impl<T> Array<T> {
    /// # Safety
    /// The caller's promise: `ptr` points to `len` initialised elements that stay valid
    /// and unchanged for `'a`.
    unsafe fn slice<'a>(self) -> &'a [T] {
        if self.len == 0 {
            return &[];
        }
        // SAFETY: non-NULL, aligned, at most isize::MAX bytes (checked by `array`), and
        // the caller's promise.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }

    /// # Safety
    /// As [`Array::slice`], writable, and no other reference to those elements exists
    /// for `'a`.
    unsafe fn slice_mut<'a>(self) -> &'a mut [T] {
        if self.len == 0 {
            return &mut [];
        }
        // SAFETY: as in `slice`; exclusive by the caller's promise.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.cast_mut(), self.len) }
    }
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
/// arrays of the lengths it gives (strings NUL-terminated), valid for `'a`, the out
/// arrays not aliased.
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
    let n = s.n_rows;
    let with_signal = s.signal_len > 0;
    let with_pulses = s.pulse_peaks_len > 0 || s.pulse_durations_len > 0;
    if !with_signal && s.steps == 0 {
        return Err(ArgError("steps must be >= 1".into()));
    }
    if with_pulses && s.pulse_steps == 0 {
        return Err(ArgError("pulse_steps must be >= 1 with pulses".into()));
    }
    if with_signal && with_pulses {
        return Err(ArgError(
            "a signal and pulses: give one input or the other".into(),
        ));
    }
    if n > 0 && s.message_len == 0 {
        return Err(ArgError(
            "message_len must be >= 1 (room for the NUL)".into(),
        ));
    }
    // Every array, checked before any slice is made of one.
    let values = array(
        s.values,
        s.values_len,
        product(n, s.n_cols, "n_rows x n_cols")?,
        "n_rows x n_cols",
        "values",
    )?;
    let value_refs = array(
        s.value_refs,
        s.value_refs_len,
        s.n_cols,
        "n_cols",
        "value_refs",
    )?;
    let col_kinds = array(s.kinds, s.kinds_len, s.n_cols, "n_cols", "kinds")?;
    let stop_times = if with_signal {
        array(s.stop_times, s.stop_times_len, 0, "a signal", "stop_times")?
    } else {
        array(s.stop_times, s.stop_times_len, n, "n_rows", "stop_times")?
    };
    let tolerances = array(s.tolerances, s.tolerances_len, n, "n_rows", "tolerances")?;
    let pulse_rows = if with_pulses { n } else { 0 };
    let pulse_shape = if with_pulses { "n_rows" } else { "no pulses" };
    let peaks = array(
        s.pulse_peaks,
        s.pulse_peaks_len,
        pulse_rows,
        pulse_shape,
        "pulse_peaks",
    )?;
    let durations = array(
        s.pulse_durations,
        s.pulse_durations_len,
        pulse_rows,
        pulse_shape,
        "pulse_durations",
    )?;
    let out_refs = array(s.out_refs, s.out_refs_len, s.n_out, "n_out", "out_refs")?;
    let out_kinds = array(s.out_kinds, s.out_kinds_len, s.n_out, "n_out", "out_kinds")?;
    let outputs = array(
        s.outputs.cast_const(),
        s.outputs_len,
        product(n, s.n_out, "n_rows x n_out")?,
        "n_rows x n_out",
        "outputs",
    )?;
    let status = array(s.status.cast_const(), s.status_len, n, "n_rows", "status")?;
    let messages = array(
        s.messages.cast_const().cast::<u8>(),
        s.messages_len,
        product(n, s.message_len, "n_rows x message_len")?,
        "n_rows x message_len",
        "messages",
    )?;
    let (signal, trace_refs, trace_kinds, traces) = if with_signal {
        if s.n_samples < 2 {
            return Err(ArgError(format!(
                "n_samples = {} with a signal: it needs >= 2 samples (one interval)",
                s.n_samples
            )));
        }
        if !(s.signal_dt.is_finite() && s.signal_dt > 0.0) {
            return Err(ArgError(format!(
                "signal_dt = {:e} must be finite and > 0",
                s.signal_dt
            )));
        }
        let per_row = product(n, s.n_samples, "n_rows x n_samples")?;
        let signal = if s.signal_len == s.n_samples {
            array(s.signal, s.signal_len, s.n_samples, "n_samples", "signal")?
        } else {
            array(
                s.signal,
                s.signal_len,
                per_row,
                "n_rows x n_samples (or n_samples for a shared signal)",
                "signal",
            )?
        };
        let n_traces = product(per_row, s.n_traces, "n_rows x n_samples x n_traces")?;
        (
            signal,
            array(
                s.trace_refs,
                s.trace_refs_len,
                s.n_traces,
                "n_traces",
                "trace_refs",
            )?,
            array(
                s.trace_kinds,
                s.trace_kinds_len,
                s.n_traces,
                "n_traces",
                "trace_kinds",
            )?,
            array(
                s.traces.cast_const(),
                s.traces_len,
                n_traces,
                "n_rows x n_traces x n_samples",
                "traces",
            )?,
        )
    } else {
        (
            array(s.signal, 0, 0, "no signal", "signal")?,
            array(s.trace_refs, s.trace_refs_len, 0, "no signal", "trace_refs")?,
            array(
                s.trace_kinds,
                s.trace_kinds_len,
                0,
                "no signal",
                "trace_kinds",
            )?,
            array(
                s.traces.cast_const(),
                s.traces_len,
                0,
                "no signal",
                "traces",
            )?,
        )
    };
    // SAFETY (every slice below): checked above, and the caller's promise for each
    // pointer and its length; the out arrays are not aliased.
    let value_refs = unsafe { value_refs.slice() };
    let columns = kinds(unsafe { col_kinds.slice() }, value_refs, "kinds")?;
    let out_refs = unsafe { out_refs.slice() };
    let out_list = kinds(unsafe { out_kinds.slice() }, out_refs, "out_kinds")?;
    let trace_refs = unsafe { trace_refs.slice() };
    let trace_list = kinds(unsafe { trace_kinds.slice() }, trace_refs, "trace_kinds")?;
    let signal = if with_signal {
        let samples = unsafe { signal.slice() };
        if let Some(k) = samples.iter().position(|v| !v.is_finite()) {
            return Err(ArgError(format!(
                "signal[{k}] = {} is not finite",
                samples[k]
            )));
        }
        if let Some(i) = columns.iter().position(|&(vr, _)| vr == s.signal_vr) {
            return Err(ArgError(format!(
                "column {i} sets value reference {}, the input the signal drives",
                s.signal_vr
            )));
        }
        Some(Signal {
            samples,
            n_samples: s.n_samples,
            dt: s.signal_dt,
            vr: s.signal_vr,
            traces: trace_list,
        })
    } else {
        None
    };
    let pulse = with_pulses.then(|| Pulse {
        peaks: unsafe { peaks.slice() },
        durations: unsafe { durations.slice() },
        vr: s.pulse_vr,
        steps: s.pulse_steps,
    });
    let batch = Batch {
        guid,
        resources,
        instance_name,
        n_rows: n,
        columns,
        values: unsafe { values.slice() },
        stop_times: unsafe { stop_times.slice() },
        tolerances: unsafe { tolerances.slice() },
        pulse,
        signal,
        steps: s.steps,
        outputs: out_list,
    };
    let results = Results {
        outputs: unsafe { outputs.slice_mut() },
        traces: unsafe { traces.slice_mut() },
        status: unsafe { status.slice_mut() },
        messages: unsafe { messages.slice_mut() },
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
