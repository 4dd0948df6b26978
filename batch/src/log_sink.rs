//! The FMU's log messages, collected per thread.
//!
//! fmi-sys's C logger (`callback_logger_handler`, the logger a batch hands to
//! `fmi2Instantiate`) formats the FMU's printf-style message and passes it to the `log`
//! crate, with the FMI status as the level. An FMU calls its logger from inside the FMI
//! call, on the calling thread, so a thread-local list holds exactly the messages of
//! the batch running on this thread, whatever other batches run meanwhile.

use std::cell::RefCell;
use std::sync::Once;

thread_local! {
    static MESSAGES: RefCell<Vec<(log::Level, String)>> = const { RefCell::new(Vec::new()) };
}

struct Sink;

impl log::Log for Sink {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }

    fn log(&self, record: &log::Record) {
        let text = record.args().to_string();
        MESSAGES.with(|m| m.borrow_mut().push((record.level(), text)));
    }

    fn flush(&self) {}
}

static SINK: Sink = Sink;

/// Makes the sink this library's `log` logger (once; this library's own copy of the
/// `log` crate, so no other logger of the process is touched).
pub fn install() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if log::set_logger(&SINK).is_ok() {
            log::set_max_level(log::LevelFilter::Trace);
        }
    });
}

/// Forgets this thread's messages.
pub fn clear() {
    MESSAGES.with(|m| m.borrow_mut().clear());
}

/// This thread's messages of FMI status warning or worse (fmi-sys's levels: Warn for
/// fmi2Warning, Trace for fmi2Discard, Error for fmi2Error and fmi2Fatal; Info is
/// fmi2OK), joined by "; ", as fmpy's sweep runner reports them.
pub fn problems() -> String {
    MESSAGES.with(|m| {
        m.borrow()
            .iter()
            .filter(|(level, _)| *level != log::Level::Info)
            .map(|(_, text)| text.as_str())
            .collect::<Vec<_>>()
            .join("; ")
    })
}
