//! The C ABI's argument checks: every wrong argument is refused with a code and a
//! message naming it, before anything is loaded or run.

use super::*;
use std::ptr::{null, null_mut};

/// A well-formed batch of `n_rows` x 2 columns and 3 outputs, its arrays owned here.
struct Fixture {
    library: std::ffi::CString,
    values: Vec<f64>,
    refs: Vec<u32>,
    kinds: Vec<u8>,
    stop: Vec<f64>,
    tol: Vec<f64>,
    out_refs: Vec<u32>,
    out_kinds: Vec<u8>,
    outputs: Vec<f64>,
    status: Vec<i32>,
    messages: Vec<c_char>,
    signal: Vec<f64>,
    traces: Vec<f64>,
}

const MESSAGE_LEN: usize = 64;

impl Fixture {
    fn new(n_rows: usize) -> Self {
        Self {
            library: c"/nonexistent/QzsIsolator.so".to_owned(),
            values: vec![1.0; n_rows * 2],
            refs: vec![0, 14],
            kinds: vec![0, 0],
            stop: vec![2.0; n_rows],
            tol: vec![1e-6; n_rows],
            out_refs: vec![307, 310, 318],
            out_kinds: vec![0, 2, 1],
            outputs: vec![0.0; n_rows * 3],
            status: vec![0; n_rows],
            messages: vec![0; n_rows * MESSAGE_LEN],
            signal: Vec::new(),
            traces: Vec::new(),
        }
    }

    fn spec(&mut self) -> QzsBatchSpec {
        QzsBatchSpec {
            abi_version: QZS_BATCH_ABI_VERSION,
            library: self.library.as_ptr(),
            guid: c"{guid}".as_ptr(),
            resource_uri: null(),
            instance_name: null(),
            n_rows: self.stop.len(),
            n_cols: self.refs.len(),
            values: self.values.as_ptr(),
            values_len: self.values.len(),
            value_refs: self.refs.as_ptr(),
            value_refs_len: self.refs.len(),
            kinds: self.kinds.as_ptr(),
            kinds_len: self.kinds.len(),
            stop_times: self.stop.as_ptr(),
            stop_times_len: self.stop.len(),
            tolerances: self.tol.as_ptr(),
            tolerances_len: self.tol.len(),
            pulse_peaks: null(),
            pulse_peaks_len: 0,
            pulse_durations: null(),
            pulse_durations_len: 0,
            pulse_vr: 200,
            pulse_steps: 64,
            steps: 1,
            signal: null(),
            signal_len: 0,
            n_samples: 0,
            signal_dt: 0.0,
            signal_vr: 200,
            n_out: self.out_refs.len(),
            out_refs: self.out_refs.as_ptr(),
            out_refs_len: self.out_refs.len(),
            out_kinds: self.out_kinds.as_ptr(),
            out_kinds_len: self.out_kinds.len(),
            outputs: self.outputs.as_mut_ptr(),
            outputs_len: self.outputs.len(),
            n_traces: 0,
            trace_refs: null(),
            trace_refs_len: 0,
            trace_kinds: null(),
            trace_kinds_len: 0,
            traces: null_mut(),
            traces_len: 0,
            status: self.status.as_mut_ptr(),
            status_len: self.status.len(),
            messages: self.messages.as_mut_ptr(),
            messages_len: self.messages.len(),
            message_len: MESSAGE_LEN,
        }
    }

    /// The spec with a signal of `n_samples` (shared, or one per row) at 1 ms and the
    /// traces x, a_body, stuck.
    fn signal_spec(&mut self, n_samples: usize, per_row: bool) -> QzsBatchSpec {
        let n_rows = self.stop.len();
        // Room for one signal per row in both cases: a shared one is its first part.
        self.signal = vec![0.5; n_rows * n_samples];
        self.traces = vec![0.0; n_rows * 3 * n_samples];
        let mut spec = self.spec();
        spec.stop_times = null();
        spec.stop_times_len = 0;
        spec.signal = self.signal.as_ptr();
        spec.signal_len = if per_row {
            n_rows * n_samples
        } else {
            n_samples
        };
        spec.n_samples = n_samples;
        spec.signal_dt = 1e-3;
        spec.n_traces = self.out_refs.len();
        spec.trace_refs = self.out_refs.as_ptr();
        spec.trace_refs_len = self.out_refs.len();
        spec.trace_kinds = self.out_kinds.as_ptr();
        spec.trace_kinds_len = self.out_kinds.len();
        spec.traces = self.traces.as_mut_ptr();
        spec.traces_len = self.traces.len();
        spec
    }
}

/// Runs `spec`; (return code, error text).
fn call(spec: &QzsBatchSpec) -> (i32, String) {
    let mut error = vec![0 as c_char; 256];
    // SAFETY: the fixture's arrays have the lengths the spec gives; the error buffer
    // has 256 bytes.
    let code = unsafe { qzs_batch_run(spec, error.as_mut_ptr(), error.len()) };
    // SAFETY: qzs_batch_run NUL-terminates what it writes (and the buffer is zeroed).
    let text = unsafe { CStr::from_ptr(error.as_ptr()) };
    (code, text.to_str().unwrap().to_string())
}

fn refused(spec: &QzsBatchSpec, words: &str) {
    let (code, text) = call(spec);
    assert_eq!(code, QZS_BATCH_BAD_ARGUMENT, "{text}");
    assert!(text.contains(words), "{text:?} does not say {words:?}");
}

#[test]
fn a_null_spec_is_refused() {
    let (code, text) = call_null();
    assert_eq!(code, QZS_BATCH_BAD_ARGUMENT);
    assert_eq!(text, "spec is NULL");
}

fn call_null() -> (i32, String) {
    let mut error = vec![0 as c_char; 64];
    // SAFETY: a NULL spec is allowed (refused); the buffer has 64 bytes.
    let code = unsafe { qzs_batch_run(null(), error.as_mut_ptr(), error.len()) };
    // SAFETY: NUL-terminated by qzs_batch_run.
    let text = unsafe { CStr::from_ptr(error.as_ptr()) };
    (code, text.to_str().unwrap().to_string())
}

#[test]
fn another_abi_version_is_refused() {
    let mut f = Fixture::new(2);
    let mut spec = f.spec();
    spec.abi_version = 1;
    refused(&spec, "abi_version 1 is not this library's 2");
}

#[test]
fn null_strings_and_arrays_with_elements_are_refused_by_name() {
    let mut f = Fixture::new(3);
    let mut spec = f.spec();
    spec.library = null();
    refused(&spec, "library is NULL");
    let mut spec = f.spec();
    spec.guid = null();
    refused(&spec, "guid is NULL");
    let mut spec = f.spec();
    spec.values = null();
    refused(&spec, "values is NULL but 6 elements");
    let mut spec = f.spec();
    spec.tolerances = null();
    refused(&spec, "tolerances is NULL but 3 elements");
    let mut spec = f.spec();
    spec.outputs = null_mut();
    refused(&spec, "outputs is NULL but 9 elements");
    let mut spec = f.spec();
    spec.status = null_mut();
    refused(&spec, "status is NULL");
    let mut spec = f.spec();
    spec.messages = null_mut();
    refused(&spec, "messages is NULL");
}

#[test]
fn bad_counts_and_type_codes_are_refused() {
    let mut f = Fixture::new(2);
    f.kinds[1] = 7;
    refused(&f.spec(), "kinds[1] = 7 is not a type code");
    let mut f = Fixture::new(2);
    f.out_kinds[2] = 3;
    refused(&f.spec(), "out_kinds[2] = 3");
    let mut f = Fixture::new(2);
    let mut spec = f.spec();
    spec.steps = 0;
    refused(&spec, "steps must be >= 1");
    let mut spec = f.spec();
    spec.message_len = 0;
    refused(&spec, "message_len");
    let mut spec = f.spec();
    spec.n_rows = usize::MAX;
    refused(&spec, "overflow");
    let peaks = [1.0, 2.0];
    let mut spec = f.spec();
    spec.pulse_peaks = peaks.as_ptr();
    spec.pulse_peaks_len = 2;
    refused(&spec, "pulse_durations has 0 elements but n_rows needs 2");
    let mut spec = f.spec();
    spec.pulse_peaks = peaks.as_ptr();
    spec.pulse_peaks_len = 2;
    spec.pulse_durations = peaks.as_ptr();
    spec.pulse_durations_len = 2;
    spec.pulse_steps = 0;
    refused(&spec, "pulse_steps");
}

#[test]
fn a_misaligned_array_is_refused_not_read() {
    // A NumPy array unpickled from a byte buffer can start at any byte.
    let mut f = Fixture::new(2);
    let words = [0.0f64; 5];
    let mut spec = f.spec();
    spec.values = words.as_ptr().cast::<u8>().wrapping_add(1).cast::<f64>();
    spec.values_len = 4;
    refused(&spec, "values is not aligned to 8 bytes");
    let mut ints = [0i32; 4];
    let mut spec = f.spec();
    spec.status = ints.as_mut_ptr().cast::<u8>().wrapping_add(1).cast::<i32>();
    spec.status_len = 2;
    refused(&spec, "status is not aligned to 4 bytes");
}

#[test]
fn a_library_that_cannot_be_loaded_is_named_and_nothing_runs() {
    let mut f = Fixture::new(2);
    f.status = vec![99; 2];
    let spec = f.spec();
    let (code, text) = call(&spec);
    assert_eq!(code, QZS_BATCH_CANNOT_LOAD);
    assert!(text.contains("/nonexistent/QzsIsolator.so"), "{text}");
    assert_eq!(f.status, [99, 99], "no row touched");
}

#[test]
fn an_empty_batch_needs_no_arrays() {
    let mut f = Fixture::new(0);
    let mut spec = f.spec();
    spec.values = null();
    spec.stop_times = null();
    spec.tolerances = null();
    spec.outputs = null_mut();
    spec.status = null_mut();
    spec.messages = null_mut();
    spec.message_len = 0;
    spec.values_len = 0;
    spec.stop_times_len = 0;
    spec.tolerances_len = 0;
    spec.outputs_len = 0;
    spec.status_len = 0;
    spec.messages_len = 0;
    // SAFETY: every array the spec names has the length its counts give (0).
    assert!(unsafe { check(&spec) }.is_ok());
}

#[test]
fn a_long_error_is_cut_to_the_buffer_and_terminated() {
    let mut buf = [1 as c_char; 8];
    write_error(buf.as_mut_ptr(), buf.len(), "0123456789");
    // SAFETY: NUL-terminated by write_error.
    let text = unsafe { CStr::from_ptr(buf.as_ptr()) };
    assert_eq!(text.to_str().unwrap(), "0123456");
    write_error(null_mut(), 8, "no buffer: nothing written, no crash");
}

#[test]
fn each_array_shorter_or_longer_than_its_count_is_refused_by_name_and_both_lengths() {
    // 4 rows with 1-element stop times and tolerances: refused, nothing read.
    let mut f = Fixture::new(4);
    let mut spec = f.spec();
    spec.stop_times_len = 1;
    refused(&spec, "stop_times has 1 elements but n_rows needs 4");
    let mut spec = f.spec();
    spec.tolerances_len = 1;
    refused(&spec, "tolerances has 1 elements but n_rows needs 4");
    let mut spec = f.spec();
    spec.values_len = 7;
    refused(&spec, "values has 7 elements but n_rows x n_cols needs 8");
    let mut spec = f.spec();
    spec.value_refs_len = 1;
    refused(&spec, "value_refs has 1 elements but n_cols needs 2");
    let mut spec = f.spec();
    spec.kinds_len = 3;
    refused(&spec, "kinds has 3 elements but n_cols needs 2");
    let mut spec = f.spec();
    spec.out_refs_len = 2;
    refused(&spec, "out_refs has 2 elements but n_out needs 3");
    let mut spec = f.spec();
    spec.out_kinds_len = 0;
    refused(&spec, "out_kinds has 0 elements but n_out needs 3");
    let mut spec = f.spec();
    spec.outputs_len = 11;
    refused(&spec, "outputs has 11 elements but n_rows x n_out needs 12");
    let mut spec = f.spec();
    spec.status_len = 5;
    refused(&spec, "status has 5 elements but n_rows needs 4");
    let mut spec = f.spec();
    spec.messages_len = 4 * MESSAGE_LEN - 1;
    refused(
        &spec,
        "messages has 255 elements but n_rows x message_len needs 256",
    );
    let peaks = [1.0];
    let mut spec = f.spec();
    spec.pulse_peaks = peaks.as_ptr();
    spec.pulse_peaks_len = 1;
    spec.pulse_durations = peaks.as_ptr();
    spec.pulse_durations_len = 1;
    refused(&spec, "pulse_peaks has 1 elements but n_rows needs 4");
    // A row count larger than the arrays: every n_rows array is then short.
    let mut spec = f.spec();
    spec.n_rows = 5;
    refused(&spec, "has 8 elements but n_rows x n_cols needs 10");
    assert_eq!(f.status, [0; 4], "no row touched");
}

/// 2^60 rows whose arrays claim 2^60 elements: 8-byte stop times of 2^63 bytes, more
/// than isize::MAX. Before the FMU's rule was applied here, a debug build aborted the
/// process in slice::from_raw_parts (a precondition panic no catch_unwind catches).
#[test]
fn counts_whose_bytes_exceed_isize_max_are_refused_not_sliced() {
    let mut f = Fixture::new(2);
    let huge = 1usize << 60;
    let mut spec = f.spec();
    spec.n_rows = huge;
    spec.n_cols = 0;
    spec.values_len = 0;
    spec.value_refs_len = 0;
    spec.kinds_len = 0;
    spec.n_out = 0;
    spec.out_refs_len = 0;
    spec.out_kinds_len = 0;
    spec.outputs_len = 0;
    spec.message_len = 1;
    spec.messages_len = huge;
    spec.stop_times_len = huge;
    spec.tolerances_len = huge;
    spec.status_len = huge;
    refused(
        &spec,
        "stop_times: 1152921504606846976 elements of 8 bytes are more than an array can hold",
    );
    // The same for an output array: 2^60 rows x 1 output of 8 bytes.
    let mut spec = f.spec();
    spec.n_rows = huge;
    spec.n_cols = 0;
    spec.values_len = 0;
    spec.value_refs_len = 0;
    spec.kinds_len = 0;
    spec.n_out = 1;
    spec.out_refs_len = 1;
    spec.out_kinds_len = 1;
    spec.outputs_len = huge;
    spec.message_len = 1;
    spec.messages_len = huge;
    spec.stop_times = [0.0f64; 0].as_ptr();
    spec.stop_times_len = huge - 1;
    refused(
        &spec,
        "stop_times has 1152921504606846975 elements but n_rows needs",
    );
    assert_eq!(f.status, [0, 0]);
}

#[test]
fn a_signal_is_checked_for_length_samples_interval_and_conflicts() {
    let mut f = Fixture::new(3);
    // A shared signal and one per row are both accepted (the library is then missing).
    let spec = f.signal_spec(10, false);
    assert_eq!(call(&spec).0, QZS_BATCH_CANNOT_LOAD, "{}", call(&spec).1);
    let spec = f.signal_spec(10, true);
    assert_eq!(call(&spec).0, QZS_BATCH_CANNOT_LOAD, "{}", call(&spec).1);
    let mut spec = f.signal_spec(10, true);
    spec.signal_len = 29;
    assert_eq!(f.signal.len(), 30);
    refused(
        &spec,
        "signal has 29 elements but n_rows x n_samples (or n_samples for a shared signal) needs 30",
    );
    let mut spec = f.signal_spec(10, false);
    spec.traces_len = 89;
    refused(
        &spec,
        "traces has 89 elements but n_rows x n_traces x n_samples needs 90",
    );
    let mut spec = f.signal_spec(10, false);
    spec.trace_refs_len = 2;
    refused(&spec, "trace_refs has 2 elements but n_traces needs 3");
    let mut spec = f.signal_spec(10, false);
    spec.trace_kinds_len = 4;
    refused(&spec, "trace_kinds has 4 elements but n_traces needs 3");
    let mut spec = f.signal_spec(10, false);
    spec.stop_times = f.stop.as_ptr();
    spec.stop_times_len = 3;
    refused(&spec, "stop_times has 3 elements but a signal needs 0");
    let mut spec = f.signal_spec(10, false);
    spec.pulse_peaks = f.stop.as_ptr();
    spec.pulse_peaks_len = 3;
    spec.pulse_durations = f.stop.as_ptr();
    spec.pulse_durations_len = 3;
    refused(&spec, "a signal and pulses");
    let mut spec = f.signal_spec(1, false);
    spec.signal_len = 1;
    refused(&spec, "n_samples = 1 with a signal");
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        let mut spec = f.signal_spec(10, false);
        spec.signal_dt = dt;
        refused(&spec, "signal_dt");
    }
    let mut spec = f.signal_spec(10, false);
    f.signal[7] = f64::NAN;
    spec.signal = f.signal.as_ptr();
    refused(&spec, "signal[7] = NaN is not finite");
    let mut spec = f.signal_spec(10, false);
    spec.signal_vr = 14; // the fixture's second column sets value reference 14
    refused(
        &spec,
        "column 1 sets value reference 14, the input the signal drives",
    );
    // Traces without a signal.
    let mut spec = f.spec();
    spec.trace_refs = f.out_refs.as_ptr();
    spec.trace_refs_len = 3;
    refused(&spec, "trace_refs has 3 elements but no signal needs 0");
    // 2^60 samples of a shared signal: more bytes than an array can hold.
    let mut spec = f.signal_spec(10, false);
    spec.n_samples = 1 << 60;
    spec.signal_len = 1 << 60;
    spec.n_traces = 0;
    spec.trace_refs_len = 0;
    spec.trace_kinds_len = 0;
    spec.traces_len = 0;
    refused(
        &spec,
        "signal: 1152921504606846976 elements of 8 bytes are more than",
    );
}

/// splitmix64: a tiny deterministic generator for the randomized test below.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: u64) -> usize {
        (self.next() % n) as usize
    }

    /// A count: small, near a power of two, or near the limits of usize and isize.
    fn count(&mut self) -> usize {
        let near = match self.below(6) {
            0 => return self.below(6),
            1 => 1usize << self.below(64),
            2 => usize::MAX,
            3 => isize::MAX as usize,
            4 => isize::MAX as usize / 8,
            _ => isize::MAX as usize / 4,
        };
        match self.below(3) {
            0 => near.wrapping_sub(1),
            1 => near,
            _ => near.wrapping_add(1),
        }
    }
}

/// Random counts and lengths around a well-formed batch (with and without a signal):
/// every spec that is not exactly the fixture's own shape is refused with
/// QZS_BATCH_BAD_ARGUMENT, whatever the sizes (huge, overflowing, past isize::MAX),
/// and never aborts or touches the out arrays; the fixture's own shape gets past the
/// checks (the library is missing: QZS_BATCH_CANNOT_LOAD).
#[test]
fn random_counts_and_lengths_are_refused_unless_they_are_the_arrays_own() {
    let mut rng = Rng(0x0005_EED0_BA7C_4AB1);
    let (mut refused_n, mut accepted_n) = (0, 0);
    for case in 0..20_000 {
        let n_rows = 1 + rng.below(4);
        let mut f = Fixture::new(n_rows);
        let mut spec = if rng.below(2) == 0 {
            f.spec()
        } else {
            f.signal_spec(2 + rng.below(5), rng.below(2) == 0)
        };
        let honest = (
            spec.n_rows,
            spec.n_cols,
            spec.n_out,
            spec.n_samples,
            spec.n_traces,
            spec.message_len,
        );
        let lengths = [
            spec.values_len,
            spec.value_refs_len,
            spec.kinds_len,
            spec.stop_times_len,
            spec.tolerances_len,
            spec.pulse_peaks_len,
            spec.pulse_durations_len,
            spec.signal_len,
            spec.out_refs_len,
            spec.out_kinds_len,
            spec.outputs_len,
            spec.trace_refs_len,
            spec.trace_kinds_len,
            spec.traces_len,
            spec.status_len,
            spec.messages_len,
        ];
        // Change 1 to 3 counts or lengths at random.
        let _ = &f.signal;
        for _ in 0..1 + rng.below(3) {
            let v = rng.count();
            match rng.below(22) {
                0 => spec.n_rows = v,
                1 => spec.n_cols = v,
                2 => spec.n_out = v,
                3 => spec.n_samples = v,
                4 => spec.n_traces = v,
                5 => spec.message_len = v,
                6 => spec.values_len = v,
                7 => spec.value_refs_len = v,
                8 => spec.kinds_len = v,
                9 => spec.stop_times_len = v,
                10 => spec.tolerances_len = v,
                11 => spec.pulse_peaks_len = v,
                12 => spec.pulse_durations_len = v,
                13 => spec.signal_len = v,
                14 => spec.out_refs_len = v,
                15 => spec.out_kinds_len = v,
                16 => spec.outputs_len = v,
                17 => spec.trace_refs_len = v,
                18 => spec.trace_kinds_len = v,
                19 => spec.traces_len = v,
                20 => spec.status_len = v,
                _ => spec.messages_len = v,
            }
        }
        let now = [
            spec.values_len,
            spec.value_refs_len,
            spec.kinds_len,
            spec.stop_times_len,
            spec.tolerances_len,
            spec.pulse_peaks_len,
            spec.pulse_durations_len,
            spec.signal_len,
            spec.out_refs_len,
            spec.out_kinds_len,
            spec.outputs_len,
            spec.trace_refs_len,
            spec.trace_kinds_len,
            spec.traces_len,
            spec.status_len,
            spec.messages_len,
        ];
        let shape = (
            spec.n_rows,
            spec.n_cols,
            spec.n_out,
            spec.n_samples,
            spec.n_traces,
            spec.message_len,
        );
        let (code, text) = call(&spec);
        // A changed count whose arrays do not name it, or a changed length: refused.
        // (n_samples and n_traces are no one's shape without a signal, and a changed
        // count may equal the old one: then the spec is still the fixture's own.)
        // A signal's length may be either n_samples (shared) or n_rows x n_samples (one
        // per row): the fixture's buffer holds both.
        let mut same_lengths = now == lengths;
        if !same_lengths
            && shape == honest
            && (spec.signal_len == spec.n_samples
                || Some(spec.signal_len) == spec.n_rows.checked_mul(spec.n_samples))
        {
            let mut other = lengths;
            other[7] = spec.signal_len;
            same_lengths = now == other;
        }
        let unchanged = same_lengths
            && (shape == honest
                || (spec.signal_len == 0
                    && (shape.0, shape.1, shape.2, shape.5)
                        == (honest.0, honest.1, honest.2, honest.5)));
        if unchanged {
            assert_eq!(code, QZS_BATCH_CANNOT_LOAD, "case {case}: {text}");
            accepted_n += 1;
        } else {
            assert_eq!(
                code, QZS_BATCH_BAD_ARGUMENT,
                "case {case}: {text} {honest:?} {shape:?} {lengths:?} {now:?}"
            );
            refused_n += 1;
        }
        assert!(
            f.status.iter().all(|&s| s == 0),
            "case {case}: status written"
        );
        assert!(
            f.outputs.iter().all(|&v| v == 0.0),
            "case {case}: outputs written"
        );
    }
    assert!(
        refused_n > 19_000,
        "{refused_n} refused, {accepted_n} accepted"
    );
}
