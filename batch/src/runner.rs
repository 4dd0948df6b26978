//! One batch: an FMI 2.0 Co-Simulation instance reused across the rows of a table.
//!
//! The call sequence per row is the one of qzs/sweep.py's `FmuRunner.run`
//! through fmpy, call for call, so that the FMU computes the same numbers:
//! - `fmi2Reset`, except for the first row after instantiation;
//! - one `fmi2SetReal` / `fmi2SetInteger` / `fmi2SetBoolean` per value that is set, in
//!   the order of the columns (NaN: the column is not set for this row);
//! - `fmi2SetupExperiment` (tolerance defined unless NaN, start 0, the stop time),
//!   `fmi2EnterInitializationMode`, `fmi2ExitInitializationMode`;
//! - a half-sine pulse of `a_base`, when the row has one: `pulse_steps` steps, each
//!   with the sine's value and first two derivatives at its start, then `a_base` 0;
//! - `steps` equal `fmi2DoStep`s to the stop time;
//! - or, with an input signal (samples s_k at t_k = k dt), instead of the pulse and
//!   the steps: s_0 set with the column values (the input's start value), the stop
//!   time (n - 1) dt; then at each sample k: `fmi2SetReal` of s_k (k > 0), the traces
//!   read (one fmi2GetReal / GetBoolean / GetInteger, as the outputs below), and for
//!   k < n - 1 `fmi2SetRealInputDerivatives` of order 1 with the slope
//!   (s_{k+1} - s_k) / dt and one `fmi2DoStep` from t_k to t_{k+1}: the input is
//!   piecewise linear, as the samples say, never held;
//! - one `fmi2GetReal` of the Real outputs, one `fmi2GetBoolean` of the Boolean and
//!   one `fmi2GetInteger` of the Integer ones.
//!
//! A call that returns more than fmi2Warning fails the row (as fmpy raises then); the
//! row gets that status and the message "<function> failed with status <n> (<label>)."
//! (fmpy's words) with the FMU's log messages of the row, and the instance is
//! recovered with `fmi2Reset`, or freed and instantiated again when the FMU refuses
//! the reset. The other rows still run.

use crate::api::Api;
use crate::log_sink;
use fmi_sys::fmi2::*;
use std::ffi::CStr;

/// The type of a column or an output (the C ABI's codes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Real = 0,
    Integer = 1,
    Boolean = 2,
}

impl Kind {
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Self::Real),
            1 => Some(Self::Integer),
            2 => Some(Self::Boolean),
            _ => None,
        }
    }
}

/// Row status: run to the end.
pub const ROW_OK: i32 = 0;
/// Row status: a value cannot be given to the FMU (an Integer column's value is not a
/// 32-bit integer); nothing of the row was set.
pub const ROW_BAD_VALUE: i32 = -1;
/// Row status: there is no instance to run it on (instantiating again failed).
pub const ROW_NO_INSTANCE: i32 = -2;

/// A batch, checked: every slice has the length its counts say.
pub struct Batch<'a> {
    pub guid: &'a CStr,
    pub resources: &'a CStr,
    pub instance_name: &'a CStr,
    pub n_rows: usize,
    /// (value reference, type) of each column.
    pub columns: Vec<(u32, Kind)>,
    /// n_rows x columns, row-major; NaN: not set.
    pub values: &'a [f64],
    pub stop_times: &'a [f64],
    /// NaN: no tolerance given to fmi2SetupExperiment.
    pub tolerances: &'a [f64],
    pub pulse: Option<Pulse<'a>>,
    /// The input signal, if any (then no pulse, and the signal's end is the stop time).
    pub signal: Option<Signal<'a>>,
    /// fmi2DoStep calls to the stop time (after the pulse, if any).
    pub steps: u32,
    /// (value reference, type) of each output, in the order of the out array.
    pub outputs: Vec<(u32, Kind)>,
}

/// The half-sine base shocks: peak (m/s2) and duration (s) per row, NaN: none.
pub struct Pulse<'a> {
    pub peaks: &'a [f64],
    pub durations: &'a [f64],
    /// Value reference of the input the pulse drives (a_base).
    pub vr: u32,
    /// Communication steps over a whole pulse.
    pub steps: u32,
}

/// A sampled input: n_samples samples at t_k = k dt, shared by the rows
/// (`samples.len() == n_samples`) or one row each (n_rows x n_samples, row-major).
pub struct Signal<'a> {
    pub samples: &'a [f64],
    pub n_samples: usize,
    pub dt: f64,
    /// Value reference of the input it drives (a_base).
    pub vr: u32,
    /// (value reference, type) of each variable recorded at every sample.
    pub traces: Vec<(u32, Kind)>,
}

impl Signal<'_> {
    /// The samples of `row`.
    fn of_row(&self, row: usize) -> &[f64] {
        if self.samples.len() == self.n_samples {
            self.samples
        } else {
            &self.samples[row * self.n_samples..(row + 1) * self.n_samples]
        }
    }

    /// t_k = k dt (the same product for every k, never a running sum).
    fn time(&self, k: usize) -> f64 {
        k as f64 * self.dt
    }
}

/// Where the results go: n_rows x outputs values (NaN for a failed row), a status per
/// row and a message slot of `message_len` bytes per row (NUL-terminated for a failed
/// row; the slot of a row that ran is not written, so that a caller's buffer for a
/// large batch costs no memory where no row fails).
pub struct Results<'a> {
    pub outputs: &'a mut [f64],
    /// n_rows x traces x n_samples (empty without a signal); NaN in a failed row.
    pub traces: &'a mut [f64],
    pub status: &'a mut [i32],
    pub messages: &'a mut [u8],
    pub message_len: usize,
}

struct Failure {
    status: i32,
    text: String,
}

fn failed(function: &str, status: fmi2Status) -> Failure {
    // fmpy's FMICallException text, so that both paths report a failure alike.
    let label = match status {
        0 => "ok",
        1 => "warning",
        2 => "discard",
        3 => "error",
        4 => "fatal",
        _ => "illegal return code",
    };
    Failure {
        status: i32::try_from(status).unwrap_or(i32::MAX),
        text: format!("{function} failed with status {status} ({label})."),
    }
}

/// `Ok` for fmi2OK and fmi2Warning, else the row's failure.
fn check(function: &str, status: fmi2Status) -> Result<(), Failure> {
    if status > fmi2Status_fmi2Warning {
        Err(failed(function, status))
    } else {
        Ok(())
    }
}

/// An instance of the FMU (freed on drop), its callbacks kept alive beside it.
struct Instance<'a> {
    api: &'a Api,
    c: fmi2Component,
    _callbacks: Box<fmi2CallbackFunctions>,
}

impl<'a> Instance<'a> {
    fn new(api: &'a Api, batch: &Batch) -> Option<Self> {
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: Some(fmi_sys::fmi2::logger::callback_logger_handler),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        });
        // SAFETY: NUL-terminated strings and the callbacks, all alive for the call; the
        // callbacks stay alive (boxed, beside the instance) until it is freed.
        let c = unsafe {
            (api.instantiate)(
                batch.instance_name.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                batch.guid.as_ptr(),
                batch.resources.as_ptr(),
                &*callbacks,
                0,
                0,
            )
        };
        (!c.is_null()).then_some(Self {
            api,
            c,
            _callbacks: callbacks,
        })
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        // SAFETY: a live instance, freed once, here.
        unsafe { (self.api.free_instance)(self.c) };
    }
}

/// Runs every row; `Err` (with the FMU's messages) only when the first instantiation
/// fails, before any row ran.
pub fn run(api: &Api, batch: &Batch, results: &mut Results) -> Result<(), String> {
    log_sink::install();
    log_sink::clear();
    let mut instance =
        Some(Instance::new(api, batch).ok_or_else(|| instantiation_failed(log_sink::problems()))?);
    let mut fresh = true;
    let n_out = batch.outputs.len();
    let per_row = batch
        .signal
        .as_ref()
        .map_or(0, |s| s.traces.len() * s.n_samples);
    let mut outputs = Reader::new(&batch.outputs);
    let mut traces = Reader::new(batch.signal.as_ref().map_or(&[][..], |s| &s.traces[..]));
    let mut out = vec![0.0; n_out];
    for row in 0..batch.n_rows {
        log_sink::clear();
        let trace_slot = &mut results.traces[row * per_row..(row + 1) * per_row];
        let outcome = match instance.as_ref() {
            Some(inst) => {
                let mut readers = Readers {
                    outputs: &mut outputs,
                    traces: &mut traces,
                };
                let r = run_row(inst, batch, row, fresh, &mut readers, &mut out, trace_slot);
                fresh = false;
                r
            }
            None => Err(Failure {
                status: ROW_NO_INSTANCE,
                text: "Failed to instantiate model".to_string(),
            }),
        };
        let slot = &mut results.outputs[row * n_out..(row + 1) * n_out];
        match outcome {
            Ok(()) => {
                slot.copy_from_slice(&out);
                results.status[row] = ROW_OK;
            }
            Err(failure) => {
                slot.fill(f64::NAN);
                trace_slot.fill(f64::NAN);
                results.status[row] = failure.status;
                // The message of the failing call, with what the FMU logged for this
                // row (collected before the recovery below logs anything).
                let log = log_sink::problems();
                let text = if log.is_empty() {
                    failure.text
                } else {
                    format!("{} [FMU log: {log}]", failure.text)
                };
                write_message(results, row, &text);
                if let Some(inst) = instance.as_ref() {
                    // SAFETY: a live instance.
                    if unsafe { (inst.api.reset)(inst.c) } > fmi2Status_fmi2Warning {
                        // Free the refused instance before making its successor.
                        drop(instance.take());
                        instance = Instance::new(api, batch);
                    }
                } else {
                    instance = Instance::new(api, batch);
                }
                fresh = true;
            }
        }
    }
    Ok(())
}

fn instantiation_failed(log: String) -> String {
    if log.is_empty() {
        "fmi2Instantiate returned NULL (Failed to instantiate model)".to_string()
    } else {
        format!("fmi2Instantiate returned NULL (Failed to instantiate model) [FMU log: {log}]")
    }
}

/// Writes `text` into the row's message slot, NUL-terminated; a text longer than the
/// slot is cut at a character boundary and ends in "...".
fn write_message(results: &mut Results, row: usize, text: &str) {
    let len = results.message_len;
    let slot = &mut results.messages[row * len..(row + 1) * len];
    let room = len - 1;
    let bytes = if text.len() <= room {
        text.as_bytes().to_vec()
    } else {
        let mut cut = room.saturating_sub(3);
        while cut > 0 && !text.is_char_boundary(cut) {
            cut -= 1;
        }
        let mut b = text.as_bytes()[..cut].to_vec();
        b.extend_from_slice(&b"..."[..room.min(3)]);
        b
    };
    slot[..bytes.len()].copy_from_slice(&bytes);
    slot[bytes.len()] = 0;
}

/// The readers of the outputs at the stop time and of the traces at each sample.
struct Readers<'r> {
    outputs: &'r mut Reader,
    traces: &'r mut Reader,
}

fn run_row(
    inst: &Instance,
    batch: &Batch,
    row: usize,
    fresh: bool,
    readers: &mut Readers,
    out: &mut [f64],
    traces: &mut [f64],
) -> Result<(), Failure> {
    let api = inst.api;
    let c = inst.c;
    let n_cols = batch.columns.len();
    let values = &batch.values[row * n_cols..(row + 1) * n_cols];
    // Integer values are checked before any call, so that a bad one fails the row as
    // a whole (fmpy's ctypes conversion would wrap it instead).
    for (&(vr, kind), &v) in batch.columns.iter().zip(values) {
        if kind == Kind::Integer && !v.is_nan() && !(v > -2147483649.0 && v < 2147483648.0) {
            return Err(Failure {
                status: ROW_BAD_VALUE,
                text: format!(
                    "value {v} of the Integer variable with value reference {vr} is not a 32-bit integer"
                ),
            });
        }
    }
    if !fresh {
        // SAFETY: a live instance.
        check("fmi2Reset", unsafe { (api.reset)(c) })?;
    }
    for (&(vr, kind), &v) in batch.columns.iter().zip(values) {
        if v.is_nan() {
            continue;
        }
        // SAFETY (each call): one value reference and one value, both alive for the call.
        match kind {
            Kind::Real => check("fmi2SetReal", unsafe { (api.set_real)(c, &vr, 1, &v) })?,
            Kind::Integer => {
                let i = v as fmi2Integer; // toward zero, as Python's int()
                check("fmi2SetInteger", unsafe {
                    (api.set_integer)(c, &vr, 1, &i)
                })?
            }
            Kind::Boolean => {
                let b = fmi2Boolean::from(v != 0.0);
                check("fmi2SetBoolean", unsafe {
                    (api.set_boolean)(c, &vr, 1, &b)
                })?
            }
        }
    }
    let signal = batch.signal.as_ref().map(|sig| (sig, sig.of_row(row)));
    if let Some((sig, samples)) = signal {
        // The input's start value: the first sample.
        // SAFETY: one value reference and one value, alive for the call.
        check("fmi2SetReal", unsafe {
            (api.set_real)(c, &sig.vr, 1, &samples[0])
        })?;
    }
    let t_stop = match signal {
        Some((sig, _)) => sig.time(sig.n_samples - 1),
        None => batch.stop_times[row],
    };
    let tol = batch.tolerances[row];
    let (tol_defined, tol) = if tol.is_nan() { (0, 0.0) } else { (1, tol) };
    // SAFETY (the three calls): a live instance.
    check("fmi2SetupExperiment", unsafe {
        (api.setup_experiment)(c, tol_defined, tol, 0.0, 1, t_stop)
    })?;
    check("fmi2EnterInitializationMode", unsafe {
        (api.enter_initialization_mode)(c)
    })?;
    check("fmi2ExitInitializationMode", unsafe {
        (api.exit_initialization_mode)(c)
    })?;
    if let Some((sig, samples)) = signal {
        step_signal(inst, sig, samples, readers.traces, traces)?;
        return readers.outputs.read(inst, |i, v| out[i] = v);
    }
    let mut t_rest = 0.0;
    if let Some(pulse) = &batch.pulse {
        let (peak, duration) = (pulse.peaks[row], pulse.durations[row]);
        if !peak.is_nan() && !duration.is_nan() && duration > 0.0 {
            t_rest = step_pulse(inst, pulse, peak, duration, t_stop)?;
        }
    }
    let steps = f64::from(batch.steps);
    for i in 0..batch.steps {
        if t_rest >= t_stop {
            break;
        }
        let t0 = t_rest + (t_stop - t_rest) * f64::from(i) / steps;
        let t1 = t_rest + (t_stop - t_rest) * f64::from(i + 1) / steps;
        // SAFETY: a live instance.
        check("fmi2DoStep", unsafe { (api.do_step)(c, t0, t1 - t0, 1) })?;
    }
    readers.outputs.read(inst, |i, v| out[i] = v)
}

/// Drives `sig.vr` through the samples of one row, piecewise linear (see the module's
/// documentation), and records the traces at each sample into `traces` (traces x
/// n_samples).
fn step_signal(
    inst: &Instance,
    sig: &Signal,
    samples: &[f64],
    reader: &mut Reader,
    traces: &mut [f64],
) -> Result<(), Failure> {
    let (api, c, vr) = (inst.api, inst.c, sig.vr);
    let n = sig.n_samples;
    let order: fmi2Integer = 1;
    for k in 0..n {
        if k > 0 {
            // SAFETY: a live instance; one value reference and one value.
            check("fmi2SetReal", unsafe {
                (api.set_real)(c, &vr, 1, &samples[k])
            })?;
        }
        reader.read(inst, |j, v| traces[j * n + k] = v)?;
        if k + 1 < n {
            let (t0, t1) = (sig.time(k), sig.time(k + 1));
            let slope = (samples[k + 1] - samples[k]) / sig.dt;
            // SAFETY (both calls): a live instance; one value reference, order and
            // value, alive for the call.
            check("fmi2SetRealInputDerivatives", unsafe {
                (api.set_real_input_derivatives)(c, &vr, 1, &order, &slope)
            })?;
            check("fmi2DoStep", unsafe { (api.do_step)(c, t0, t1 - t0, 1) })?;
        }
    }
    Ok(())
}

/// a_base(t) = peak sin(pi t / duration) over [0, min(duration, t_stop)], as
/// `FmuRunner._step_pulse` steps it (the same arithmetic, term for term); returns the
/// time reached. After the pulse a_base is 0, held.
fn step_pulse(
    inst: &Instance,
    pulse: &Pulse,
    peak: f64,
    duration: f64,
    t_stop: f64,
) -> Result<f64, Failure> {
    let (api, c, vr) = (inst.api, inst.c, pulse.vr);
    let n_pulse = f64::from(pulse.steps);
    let omega = std::f64::consts::PI / duration;
    let t_end = if duration <= t_stop { duration } else { t_stop };
    let n = ((n_pulse * t_end / duration).ceil() as u64).max(1);
    let vrs = [vr, vr];
    let orders: [fmi2Integer; 2] = [1, 2];
    for i in 0..n {
        let t0 = duration * i as f64 / n_pulse;
        let t1 = (duration * (i + 1) as f64 / n_pulse).min(t_end);
        let value = peak * (omega * t0).sin();
        let derivatives = [
            peak * omega * (omega * t0).cos(),
            -peak * omega * omega * (omega * t0).sin(),
        ];
        // SAFETY (the three calls): a live instance; one value reference and one
        // value, then two of each with their orders, alive for the calls.
        check("fmi2SetReal", unsafe { (api.set_real)(c, &vr, 1, &value) })?;
        check("fmi2SetRealInputDerivatives", unsafe {
            (api.set_real_input_derivatives)(
                c,
                vrs.as_ptr(),
                2,
                orders.as_ptr(),
                derivatives.as_ptr(),
            )
        })?;
        check("fmi2DoStep", unsafe { (api.do_step)(c, t0, t1 - t0, 1) })?;
    }
    let zero = 0.0;
    let zeros = [0.0, 0.0];
    // SAFETY (both calls): as above.
    check("fmi2SetReal", unsafe { (api.set_real)(c, &vr, 1, &zero) })?;
    check("fmi2SetRealInputDerivatives", unsafe {
        (api.set_real_input_derivatives)(c, vrs.as_ptr(), 2, orders.as_ptr(), zeros.as_ptr())
    })?;
    Ok(t_end)
}

/// A list of variables, read with one fmi2GetReal of the Real ones, then one
/// fmi2GetBoolean and one fmi2GetInteger (as fmpy's runner reads them); the value
/// references are grouped once, so that a read allocates nothing.
pub struct Reader {
    /// (positions in the list, value references) of the Reals, Booleans, Integers.
    reals: (Vec<usize>, Vec<u32>),
    booleans: (Vec<usize>, Vec<u32>),
    integers: (Vec<usize>, Vec<u32>),
    real_values: Vec<fmi2Real>,
    boolean_values: Vec<fmi2Boolean>,
    integer_values: Vec<fmi2Integer>,
}

impl Reader {
    pub fn new(vars: &[(u32, Kind)]) -> Self {
        let of = |kind: Kind| -> (Vec<usize>, Vec<u32>) {
            vars.iter()
                .enumerate()
                .filter(|(_, (_, k))| *k == kind)
                .map(|(i, (vr, _))| (i, *vr))
                .unzip()
        };
        let (reals, booleans, integers) = (of(Kind::Real), of(Kind::Boolean), of(Kind::Integer));
        Self {
            real_values: vec![0.0; reals.0.len()],
            boolean_values: vec![0; booleans.0.len()],
            integer_values: vec![0; integers.0.len()],
            reals,
            booleans,
            integers,
        }
    }

    /// Reads every variable; `put(i, value)` for the i-th of the list (Booleans 0 or
    /// 1, Integers as f64).
    fn read(&mut self, inst: &Instance, mut put: impl FnMut(usize, f64)) -> Result<(), Failure> {
        let (api, c) = (inst.api, inst.c);
        let (at, vrs) = &self.reals;
        if !vrs.is_empty() {
            let v = &mut self.real_values;
            // SAFETY: `vrs.len()` value references and room for as many values.
            check("fmi2GetReal", unsafe {
                (api.get_real)(c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr())
            })?;
            for (&i, &x) in at.iter().zip(v.iter()) {
                put(i, x);
            }
        }
        let (at, vrs) = &self.booleans;
        if !vrs.is_empty() {
            let v = &mut self.boolean_values;
            // SAFETY: as above.
            check("fmi2GetBoolean", unsafe {
                (api.get_boolean)(c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr())
            })?;
            for (&i, &x) in at.iter().zip(v.iter()) {
                put(i, if x != 0 { 1.0 } else { 0.0 });
            }
        }
        let (at, vrs) = &self.integers;
        if !vrs.is_empty() {
            let v = &mut self.integer_values;
            // SAFETY: as above.
            check("fmi2GetInteger", unsafe {
                (api.get_integer)(c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr())
            })?;
            for (&i, &x) in at.iter().zip(v.iter()) {
                put(i, f64::from(x));
            }
        }
        Ok(())
    }
}
