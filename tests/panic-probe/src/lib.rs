//! TEST ONLY (see Cargo.toml): panics on purpose below an `extern "C"` function and
//! catches the panic there, with `catch_unwind` as the FMU's exports do.
//!
//! What a caught panic needs of a platform's build, and what this exercises: unwind
//! tables for every frame (`.eh_frame`), the landing pads that run each frame's
//! destructors (`.gcc_except_table`), the personality routine and the unwinder linked
//! in (zig's libunwind for aarch64-linux), and the panic machinery of std (the hook,
//! a formatted payload).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicU32, Ordering};

/// Destructors run while unwinding, counted.
static CLEANUPS: AtomicU32 = AtomicU32::new(0);

struct Cleanup;

impl Drop for Cleanup {
    fn drop(&mut self) {
        CLEANUPS.fetch_add(1, Ordering::SeqCst);
    }
}

/// `depth` frames, each with a destructor to run, then a panic with a formatted
/// payload. Not inlined and not a tail call, so the frames are real ones.
#[inline(never)]
fn descend(depth: u32, value: f64) -> f64 {
    let _cleanup = Cleanup;
    if depth == 0 {
        panic!("injected panic at depth 0, value {value}");
    }
    descend(std::hint::black_box(depth - 1), value) * 2.0
}

/// Panics `depth` frames down and catches it here. Returns 0 if the panic was caught
/// with its message and every frame's destructor ran; 1 if nothing panicked, 2 if the
/// payload was wrong, 3 if destructors were skipped. (A platform whose unwinding is
/// broken does not return at all: the process aborts.)
#[unsafe(no_mangle)]
pub extern "C" fn panic_probe(depth: u32) -> i32 {
    CLEANUPS.store(0, Ordering::SeqCst);
    let value = std::hint::black_box(0.5);
    match catch_unwind(AssertUnwindSafe(|| descend(depth, value))) {
        Ok(_) => 1,
        Err(payload) => {
            let expected = format!("injected panic at depth 0, value {value}");
            if payload.downcast_ref::<String>() != Some(&expected) {
                2
            } else if CLEANUPS.load(Ordering::SeqCst) != depth + 1 {
                3
            } else {
                0
            }
        }
    }
}
