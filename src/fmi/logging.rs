//! Log categories and the call into the host's logger.

use super::status::Status;
use fmi_sys::{fmi2, fmi3};
use std::ffi::{CStr, CString};

/// The log categories declared in `modelDescription.xml`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogCategory {
    /// Friction mode switches and other located events.
    Events,
    /// Every FMI function call, with its arguments.
    Calls,
    /// Warnings.
    StatusWarning,
    /// Errors: invalid arguments, illegal call sequence, failed steps.
    StatusError,
    /// Fatal errors (an internal panic).
    StatusFatal,
}

impl LogCategory {
    pub const ALL: [Self; 5] = [
        Self::Events,
        Self::Calls,
        Self::StatusWarning,
        Self::StatusError,
        Self::StatusFatal,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::Events => "logEvents",
            Self::Calls => "logCalls",
            Self::StatusWarning => "logStatusWarning",
            Self::StatusError => "logStatusError",
            Self::StatusFatal => "logStatusFatal",
        }
    }

    /// The same name as a C string, for the logger's category argument.
    fn c_name(self) -> &'static CStr {
        match self {
            Self::Events => c"logEvents",
            Self::Calls => c"logCalls",
            Self::StatusWarning => c"logStatusWarning",
            Self::StatusError => c"logStatusError",
            Self::StatusFatal => c"logStatusFatal",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Self::Events => {
                "Friction mode switches (stop, stick, breakaway) and friction-law kinks"
            }
            Self::Calls => "FMI function calls",
            Self::StatusWarning => "Warnings",
            Self::StatusError => "Errors: invalid arguments, illegal calls, failed steps",
            Self::StatusFatal => "Fatal errors",
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// The host's logger and the per-category switches of one instance.
#[derive(Debug)]
pub struct Logger {
    sink: Sink,
    instance_name: CString,
    enabled: [bool; LogCategory::ALL.len()],
}

/// The host's logging callback, as the FMI version in use defines it.
#[derive(Debug, Clone, Copy)]
enum Sink {
    Fmi2(fmi2::fmi2CallbackLogger, fmi2::fmi2ComponentEnvironment),
    Fmi3(fmi3::fmi3LogMessageCallback, fmi3::fmi3InstanceEnvironment),
}

// SAFETY: the logger is a C function pointer and an opaque environment pointer given by
// the host; FMI 2.0 and 3.0 allow an instance to be used from any one thread at a time, and
// calling the host's logger from that thread is what the standard prescribes.
unsafe impl Send for Logger {}

impl Logger {
    pub fn new(
        callback: fmi2::fmi2CallbackLogger,
        environment: fmi2::fmi2ComponentEnvironment,
        instance_name: CString,
        logging_on: bool,
    ) -> Self {
        Self::with_sink(Sink::Fmi2(callback, environment), instance_name, logging_on)
    }

    /// The logger of an FMI 3.0 instance (`logMessage` may be NULL: nothing is logged).
    pub fn new_fmi3(
        callback: fmi3::fmi3LogMessageCallback,
        environment: fmi3::fmi3InstanceEnvironment,
        instance_name: CString,
        logging_on: bool,
    ) -> Self {
        Self::with_sink(Sink::Fmi3(callback, environment), instance_name, logging_on)
    }

    fn with_sink(sink: Sink, instance_name: CString, logging_on: bool) -> Self {
        let mut logger = Self {
            sink,
            instance_name,
            enabled: [false; LogCategory::ALL.len()],
        };
        logger.set_all(logging_on);
        logger
    }

    /// Debug categories follow `logging_on`; warnings and errors are always reported.
    pub fn set_all(&mut self, logging_on: bool) {
        for c in LogCategory::ALL {
            self.enabled[c.index()] = logging_on || Self::is_status(c);
        }
    }

    fn is_status(c: LogCategory) -> bool {
        matches!(
            c,
            LogCategory::StatusWarning | LogCategory::StatusError | LogCategory::StatusFatal
        )
    }

    pub fn set(&mut self, category: LogCategory, on: bool) {
        self.enabled[category.index()] = on;
    }

    pub fn is_enabled(&self, category: LogCategory) -> bool {
        self.enabled[category.index()]
    }

    pub fn instance_name(&self) -> &CStr {
        &self.instance_name
    }

    /// Sends `message` to the host's logger if `category` is enabled. The message is
    /// passed as the argument of a `"%s"` format, never as the format itself.
    pub fn log(&self, status: Status, category: LogCategory, message: &str) {
        self.log_args(status, category, format_args!("{message}"));
    }

    /// [`Logger::log`] of a message given as format arguments. It is formatted into a
    /// buffer on the stack, so that a message logged inside a step allocates nothing
    /// in the FMU (the host's logger may still allocate). Messages name the function
    /// called as its caller passed it: nothing here rewrites them.
    pub fn log_args(&self, status: Status, category: LogCategory, args: std::fmt::Arguments) {
        if !self.is_enabled(category) {
            return;
        }
        match self.sink {
            Sink::Fmi2(callback, environment) => with_c_text(
                |out| out.write_fmt(args),
                |text| {
                    call_fmi2(
                        callback,
                        environment,
                        Some(&self.instance_name),
                        status,
                        category,
                        text,
                    )
                },
            ),
            Sink::Fmi3(callback, environment) => with_c_text(
                |out| out.write_fmt(args),
                |text| call_fmi3(callback, environment, status, category, text),
            ),
        }
    }
}

/// Calls `send` with what `write` writes, as a C string: from a buffer on the stack,
/// or from the heap if it is too long for it (messages are short; a long one is not
/// cut).
fn with_c_text(
    write: impl Fn(&mut dyn std::fmt::Write) -> std::fmt::Result,
    send: impl FnOnce(&CStr),
) {
    let mut text = StackText::<1024>::new();
    if write(&mut text).is_ok() {
        send(text.as_c_str());
    } else {
        let mut heap = String::new();
        // Writing to a String cannot fail.
        let _ = write(&mut heap);
        send(&c_text(&heap));
    }
}

/// A NUL-terminated message of at most `N - 1` bytes in a fixed buffer; interior NULs
/// become spaces (as in [`c_text`]). Writing more than fits is an error, and the
/// text is then not to be used.
struct StackText<const N: usize> {
    bytes: [u8; N],
    len: usize,
}

impl<const N: usize> StackText<N> {
    fn new() -> Self {
        Self {
            bytes: [0; N],
            len: 0,
        }
    }

    fn as_c_str(&self) -> &CStr {
        CStr::from_bytes_until_nul(&self.bytes[..=self.len]).unwrap_or(c"")
    }
}

impl<const N: usize> std::fmt::Write for StackText<N> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        // Room for the terminating NUL, which the zeroed buffer already holds.
        let end = self.len + s.len();
        if end >= N {
            return Err(std::fmt::Error);
        }
        for (dst, &b) in self.bytes[self.len..end].iter_mut().zip(s.as_bytes()) {
            *dst = if b == 0 { b' ' } else { b };
        }
        self.len = end;
        Ok(())
    }
}

/// `message` as a C string for a host logger. Interior NULs would cut it short:
/// they become spaces.
fn c_text(message: &str) -> CString {
    CString::new(message.replace('\0', " ")).unwrap_or_default()
}

/// Calls a host logger directly (also used before an instance exists).
pub(super) fn log_to(
    callback: fmi2::fmi2CallbackLogger,
    environment: fmi2::fmi2ComponentEnvironment,
    instance_name: Option<&CStr>,
    status: Status,
    category: LogCategory,
    message: &str,
) {
    if callback.is_none() {
        return;
    }
    call_fmi2(
        callback,
        environment,
        instance_name,
        status,
        category,
        &c_text(message),
    );
}

/// The call into an FMI 2.0 host logger with a message ready as a C string.
fn call_fmi2(
    callback: fmi2::fmi2CallbackLogger,
    environment: fmi2::fmi2ComponentEnvironment,
    instance_name: Option<&CStr>,
    status: Status,
    category: LogCategory,
    text: &CStr,
) {
    let Some(callback) = callback else {
        return;
    };
    let name = instance_name.unwrap_or(c"?").as_ptr();
    // SAFETY: `callback` is the host's fmi2CallbackLogger; every pointer passed is a
    // valid NUL-terminated string that outlives the call, and "%s" consumes exactly
    // the one string argument given.
    unsafe {
        callback(
            environment,
            name,
            status.fmi2(),
            category.c_name().as_ptr(),
            c"%s".as_ptr(),
            text.as_ptr(),
        );
    }
}

/// Calls an FMI 3.0 host logger directly (also used before an instance exists). Its
/// message is a plain string (no format), so it needs no C shim.
pub(super) fn log_to_fmi3(
    callback: fmi3::fmi3LogMessageCallback,
    environment: fmi3::fmi3InstanceEnvironment,
    status: Status,
    category: LogCategory,
    message: &str,
) {
    if callback.is_none() {
        return;
    }
    call_fmi3(callback, environment, status, category, &c_text(message));
}

/// The call into an FMI 3.0 host logger with a message ready as a C string.
fn call_fmi3(
    callback: fmi3::fmi3LogMessageCallback,
    environment: fmi3::fmi3InstanceEnvironment,
    status: Status,
    category: LogCategory,
    text: &CStr,
) {
    let Some(callback) = callback else {
        return;
    };
    // SAFETY: `callback` is the host's fmi3LogMessageCallback; both strings passed are
    // valid and NUL-terminated and outlive the call.
    unsafe {
        callback(
            environment,
            status.fmi3(),
            category.c_name().as_ptr(),
            text.as_ptr(),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sent(message: &str) -> String {
        let mut got = String::new();
        with_c_text(
            |out| out.write_str(message),
            |text| got = text.to_str().expect("UTF-8").to_owned(),
        );
        got
    }

    #[test]
    fn a_message_reaches_the_host_whole_from_the_stack_or_the_heap() {
        assert_eq!(sent("fmi2DoStep: short"), "fmi2DoStep: short");
        // 1023 bytes fit the stack buffer with its NUL; 1024 and more go to the heap.
        for len in [1023, 1024, 5000] {
            let long = "x".repeat(len);
            assert_eq!(sent(&long), long, "{len} bytes");
        }
        // Interior NULs would cut a C string short: they become spaces either way.
        assert_eq!(sent("a\0b"), "a b");
        assert_eq!(
            sent(&format!("{}\0", "y".repeat(2000))),
            format!("{} ", "y".repeat(2000))
        );
    }
}
