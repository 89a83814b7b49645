//! Systems that come with the engine: linear periodic systems from other codes, a
//! nonlinear Q-fold symmetric test system with controls and trim, and the rotor model.
//!
//! Each model validates its own parameters (`try_new`), naming the parameter by its case
//! key (`blade.lock_number`), so a library user and a case file get the same error; the
//! case loader only maps TOML onto the parameters.

pub mod campbell;
pub mod case;
pub mod duffing;
pub mod linear;
pub mod rotor;
pub mod rotorcraft;
pub mod sweep;

/// A parameter a model refuses: its case key and what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    pub key: String,
    pub message: String,
}

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "key `{}`: {}", self.key, self.message)
    }
}

impl std::error::Error for ParamError {}

/// Largest magnitude of a scalar parameter.
pub const MAX_SCALAR: f64 = 1e6;

/// Largest magnitude of a matrix or vector coefficient.
pub const MAX_COEFFICIENT: f64 = 1e12;

/// A number as a user wrote it, short: 1e300 rather than three hundred digits.
pub fn compact(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Parameter checks that build [`ParamError`]s with the standard messages.
pub(crate) mod check {
    use super::{compact, ParamError, MAX_SCALAR};

    pub fn err(key: &str, message: impl Into<String>) -> ParamError {
        ParamError {
            key: key.to_string(),
            message: message.into(),
        }
    }

    pub fn finite(key: &str, v: f64) -> Result<f64, ParamError> {
        if v.is_finite() && v.abs() <= MAX_SCALAR {
            Ok(v)
        } else {
            Err(err(
                key,
                format!(
                    "expected a finite number of magnitude at most {}, found {}",
                    compact(MAX_SCALAR),
                    compact(v)
                ),
            ))
        }
    }

    pub fn positive(key: &str, v: f64) -> Result<f64, ParamError> {
        finite(key, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(err(
                key,
                format!("expected a positive number, found {}", compact(v)),
            ))
        }
    }

    pub fn nonneg(key: &str, v: f64) -> Result<f64, ParamError> {
        finite(key, v)?;
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(err(
                key,
                format!("expected a number ≥ 0, found {}", compact(v)),
            ))
        }
    }

    /// `lo ≤ v ≤ hi` (`lo_open`: `lo < v`), the range stated in the message with its
    /// meaning.
    pub fn within(
        key: &str,
        v: f64,
        lo: f64,
        lo_open: bool,
        hi: f64,
        what: &str,
    ) -> Result<f64, ParamError> {
        let above = if lo_open { v > lo } else { v >= lo };
        if v.is_finite() && above && v <= hi {
            Ok(v)
        } else {
            let op = if lo_open { "<" } else { "≤" };
            Err(err(
                key,
                format!(
                    "expected {} {op} {what} ≤ {}, found {}",
                    compact(lo),
                    compact(hi),
                    compact(v)
                ),
            ))
        }
    }

    /// A whole-number parameter in `lo..=hi`.
    pub fn count(key: &str, v: usize, lo: usize, hi: usize) -> Result<usize, ParamError> {
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(err(
                key,
                format!("expected a whole number from {lo} to {hi}, found {v}"),
            ))
        }
    }
}
