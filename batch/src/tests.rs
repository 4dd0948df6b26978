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
            value_refs: self.refs.as_ptr(),
            kinds: self.kinds.as_ptr(),
            stop_times: self.stop.as_ptr(),
            tolerances: self.tol.as_ptr(),
            pulse_peaks: null(),
            pulse_durations: null(),
            pulse_vr: 200,
            pulse_steps: 64,
            steps: 1,
            n_out: self.out_refs.len(),
            out_refs: self.out_refs.as_ptr(),
            out_kinds: self.out_kinds.as_ptr(),
            outputs: self.outputs.as_mut_ptr(),
            status: self.status.as_mut_ptr(),
            messages: self.messages.as_mut_ptr(),
            message_len: MESSAGE_LEN,
        }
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
    spec.abi_version = 2;
    refused(&spec, "abi_version 2");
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
    refused(&spec, "give both or neither");
    let mut spec = f.spec();
    spec.pulse_peaks = peaks.as_ptr();
    spec.pulse_durations = peaks.as_ptr();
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
    refused(&spec, "values is not aligned to 8 bytes");
    let mut ints = [0i32; 4];
    let mut spec = f.spec();
    spec.status = ints.as_mut_ptr().cast::<u8>().wrapping_add(1).cast::<i32>();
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
