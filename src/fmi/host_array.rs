//! Whether a host's `(pointer, length)` pair can be read as a Rust slice: the one rule
//! of both C boundaries of this repository, the FMU's glue (`glue::input_slice`) and
//! the batch runner's C ABI (batch/src/lib.rs, which includes this file with
//! `#[path]`, so that the importer shares the rule without linking the model).
//!
//! `std::slice::from_raw_parts(p, n)` needs `p` non-NULL and aligned and
//! `n * size_of::<T>() <= isize::MAX`; a call that breaks one of them is undefined
//! behaviour (a debug build aborts the process on its precondition check, which no
//! `catch_unwind` can catch). This module checks all three, safely (no pointer is
//! read); a caller makes the slice only after [`check`] said `Ok(true)`.

/// What makes `(ptr, n)` unusable as a slice.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Problem {
    /// NULL with `n > 0` elements.
    Null,
    /// `n` elements of the type take more than `isize::MAX` bytes: no array has them.
    TooLong,
    /// The pointer is not aligned for the type (e.g. a NumPy array unpickled from a
    /// byte buffer, which can start at any byte).
    Misaligned,
}

/// The largest number of elements of `T` an array can have (`isize::MAX` bytes).
pub const fn max_len<T>() -> usize {
    isize::MAX as usize
        / if size_of::<T>() == 0 {
            1
        } else {
            size_of::<T>()
        }
}

/// `Ok(false)` for an empty array (`n == 0`, whatever the pointer), `Ok(true)` for a
/// non-NULL, aligned pointer to `n <= max_len::<T>()` elements, else the problem.
#[inline(always)]
pub fn check<T>(ptr: *const T, n: usize) -> Result<bool, Problem> {
    if n == 0 {
        return Ok(false);
    }
    if ptr.is_null() {
        Err(Problem::Null)
    } else if n > max_len::<T>() {
        Err(Problem::TooLong)
    } else if !ptr.is_aligned() {
        Err(Problem::Misaligned)
    } else {
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_conditions_of_from_raw_parts_are_checked() {
        let words = [0u64; 4];
        let p = words.as_ptr();
        assert_eq!(check(p, 4), Ok(true));
        // Empty: any pointer, even NULL or misaligned, is an empty array.
        assert_eq!(check(std::ptr::null::<u64>(), 0), Ok(false));
        assert_eq!(
            check(p.cast::<u8>().wrapping_add(1).cast::<u64>(), 0),
            Ok(false)
        );
        assert_eq!(check(std::ptr::null::<u64>(), 1), Err(Problem::Null));
        assert_eq!(
            check(p.cast::<u8>().wrapping_add(1).cast::<u64>(), 1),
            Err(Problem::Misaligned)
        );
        // isize::MAX bytes: 2^60 8-byte elements are too many, 2^60 bytes are not.
        assert_eq!(check(p, 1 << 60), Err(Problem::TooLong));
        assert_eq!(check(p, max_len::<u64>() + 1), Err(Problem::TooLong));
        assert_eq!(check(p, max_len::<u64>()), Ok(true));
        assert_eq!(check(p.cast::<u8>(), 1 << 60), Ok(true));
        assert_eq!(max_len::<u64>(), isize::MAX as usize / 8);
        assert_eq!(max_len::<()>(), isize::MAX as usize);
    }
}
