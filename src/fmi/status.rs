//! The status of a call, independent of the FMI version: `Failure` carries it and the
//! logger reports it; each glue layer (`exports` for FMI 2.0, `crate::fmi3` for FMI
//! 3.0) maps it to its own C enum.

/// What a call reports. The variants are the statuses both FMI 2.0 and 3.0 have, with
/// the standards' order (both number them 0..=4 in this order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
}

impl Status {
    /// The FMI 2.0 `fmi2Status`.
    pub fn fmi2(self) -> fmi_sys::fmi2::fmi2Status {
        use fmi_sys::fmi2::*;
        match self {
            Self::Ok => fmi2Status_fmi2OK,
            Self::Warning => fmi2Status_fmi2Warning,
            Self::Discard => fmi2Status_fmi2Discard,
            Self::Error => fmi2Status_fmi2Error,
            Self::Fatal => fmi2Status_fmi2Fatal,
        }
    }

    /// The FMI 3.0 `fmi3Status`.
    pub fn fmi3(self) -> fmi_sys::fmi3::fmi3Status {
        use fmi_sys::fmi3::*;
        match self {
            Self::Ok => fmi3Status_fmi3OK,
            Self::Warning => fmi3Status_fmi3Warning,
            Self::Discard => fmi3Status_fmi3Discard,
            Self::Error => fmi3Status_fmi3Error,
            Self::Fatal => fmi3Status_fmi3Fatal,
        }
    }
}
