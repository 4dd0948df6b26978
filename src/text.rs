//! Numbers as text: one format for the model description and for every message of
//! every layer, the shortest text that reads back to the same bits (Rust's
//! round-trip form: `0.001`, `5e-324`, `1e300`; an integral value without its `.0`).
//! A denormal or huge value stays a few characters long, never hundreds of digits as
//! `{}` writes them.

/// A Real as the XML and the messages write it: the shortest text that reads back to
/// the same bits.
pub fn format_real(v: f64) -> String {
    RealText(v).to_string()
}

/// A Real as [`format_real`] writes it, for formatting without a `String`.
#[derive(Debug, Clone, Copy)]
pub struct RealText(pub f64);

impl std::fmt::Display for RealText {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v.is_finite() && v == v.trunc() && v.abs() < 1e16 {
            // What `{:?}` writes for these is the integer and ".0".
            write!(f, "{v:.0}")
        } else {
            write!(f, "{v:?}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every text reads back to the same bits, and stays short (the longest
    /// round-trip form of a double is 17 significant digits, an exponent and signs).
    #[test]
    fn numbers_read_back_and_stay_short() {
        for v in [
            5e-324,
            1e-310,
            f64::MIN_POSITIVE,
            1e-12,
            0.1 + 0.2,
            1.0,
            -0.0,
            1e15,
            1e16,
            1e300,
            f64::MAX,
        ] {
            let text = format_real(v);
            assert_eq!(
                text.parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "{text}"
            );
            assert!(text.len() <= 24, "{v:e} as {text}");
        }
        assert_eq!(format_real(5e-324), "5e-324");
        assert_eq!(format_real(2.0), "2");
    }
}
