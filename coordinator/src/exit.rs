//! The one exit-code table of the `floquet` binary, and how every engine error maps to it.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | I/O or system failure: an output that cannot be written, a farm that cannot start or loses every worker |
//! | 2 | bad input or usage: the case file, a flag, a setup the engine refuses |
//! | 3 | Newton did not converge (the report of the last iterate is still printed) |
//! | 4 | numerical failure: a non-finite integration, a failed adaptive step selection or eigenanalysis |
//! | 130 | interrupted (Ctrl-C, SIGTERM) |

use floquet_models::case::CaseError;
use floquet_shared::analysis::AnalysisError;
use floquet_shared::farm::FarmError;
use floquet_shared::shooting::ShootingError;

pub const IO: u8 = 1;
pub const INPUT: u8 = 2;
pub const NOT_CONVERGED: u8 = 3;
pub const NUMERICAL: u8 = 4;
pub const INTERRUPTED: u8 = 130;

/// A failure with its exit code; `main` prints the message and exits with the code.
#[derive(Debug)]
pub struct Failure {
    pub code: u8,
    pub message: String,
}

impl Failure {
    pub fn input(message: impl Into<String>) -> Failure {
        Failure {
            code: INPUT,
            message: message.into(),
        }
    }

    pub fn io(message: impl Into<String>) -> Failure {
        Failure {
            code: IO,
            message: message.into(),
        }
    }

    /// The same failure, its message prefixed with where it happened.
    pub fn context(self, what: &str) -> Failure {
        Failure {
            code: self.code,
            message: format!("{what}: {}", self.message),
        }
    }
}

pub fn stdout_failed(e: std::io::Error) -> Failure {
    Failure::io(format!("cannot write to standard output: {e}"))
}

pub fn farm_code(e: &FarmError) -> u8 {
    match e {
        FarmError::Interrupted => INTERRUPTED,
        FarmError::NonFinite(_) => NUMERICAL,
        _ => IO,
    }
}

pub fn shooting_code(e: &ShootingError) -> u8 {
    match e {
        ShootingError::Farm(f) => farm_code(f),
        ShootingError::Setup(_) => INPUT,
        ShootingError::NotConverged { .. } => NOT_CONVERGED,
        _ => NUMERICAL,
    }
}

pub fn analysis_code(e: &AnalysisError) -> u8 {
    match e {
        AnalysisError::Shooting(s) => shooting_code(s),
        _ => NUMERICAL,
    }
}

impl From<CaseError> for Failure {
    fn from(e: CaseError) -> Failure {
        Failure::input(e.to_string())
    }
}

/// A farm that failed to start or to run a batch outside an analysis.
impl From<FarmError> for Failure {
    fn from(e: FarmError) -> Failure {
        Failure {
            code: farm_code(&e),
            message: format!("worker farm: {e}"),
        }
    }
}

impl From<AnalysisError> for Failure {
    fn from(e: AnalysisError) -> Failure {
        Failure {
            code: analysis_code(&e),
            message: e.to_string(),
        }
    }
}
