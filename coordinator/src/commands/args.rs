//! The command line's argument groups, declared once and flattened into every command
//! that takes them, so a flag has the same name, meaning and help everywhere.

use super::{MethodArg, TheoryArg};
use std::path::PathBuf;

/// What a command's CASE argument accepts.
pub const CASE_HELP: &str = "A case file (TOML) or a built-in case name (see `floquet cases`); \
                             default: the built-in `paper-q3-e5-h1`, the paper's smallest rotor model";

/// The case to run and its size guard.
#[derive(clap::Args, Clone)]
pub struct CaseArgs {
    #[arg(help = CASE_HELP)]
    pub case: Option<String>,
    /// Run a case whose estimated memory exceeds the limit (8 GiB or 60 % of the
    /// available memory).
    #[arg(long)]
    pub allow_large: bool,
}

/// Which Floquet theory: the fast one (ΔT and the blade shift) or the classical one (2π).
#[derive(clap::Args, Clone)]
pub struct TheoryArgs {
    /// Floquet theory (default: fast; classical for a case whose blades are not identical).
    #[arg(long, value_enum)]
    pub theory: Option<TheoryArg>,
}

impl TheoryArgs {
    /// The theory asked for, or the case's default; `--theory fast` where it does not apply
    /// is refused before anything starts (exit 2, with the reason).
    pub fn for_case(
        &self,
        case: &floquet_models::case::Case,
    ) -> Result<floquet_shared::shooting::Theory, crate::exit::Failure> {
        use floquet_shared::shooting::{SetupError, Theory};
        let theory = match self.theory {
            Some(t) => t.theory(),
            None => case.default_theory(),
        };
        if theory == Theory::Fast {
            if let Some(why) = case.fast_unsupported() {
                return Err(crate::exit::Failure::input(format!(
                    "{}: {}",
                    case.name,
                    SetupError::FastUnsupported(why)
                )));
            }
        }
        Ok(theory)
    }
}

/// How many worker processes integrate the columns.
#[derive(clap::Args, Clone)]
pub struct WorkersArgs {
    /// Worker processes integrating the columns (default: the available cores);
    /// 0 = in-process sequential.
    #[arg(long)]
    pub workers: Option<usize>,
}

/// What each command writes besides its table.
#[derive(clap::Args, Clone)]
pub struct OutputArgs {
    /// Write the results as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// No progress lines on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The step density a fixed-step run uses (and the first step of an adaptive one).
pub const STEPS_HELP: &str = "Fixed-step density per 2π, a multiple of the blade count \
                              (overrides the case's [integration] steps_per_rev)";

/// The integrator and its settings, overriding the case's `[integration]`.
#[derive(clap::Args, Clone)]
pub struct IntegrationArgs {
    /// Integrator (overrides the case's [integration] method).
    #[arg(long, value_enum)]
    pub integrator: Option<MethodArg>,
    #[arg(long, help = STEPS_HELP)]
    pub steps_per_rev: Option<usize>,
    /// Relative tolerance of the adaptive integrator (dp45, dop853).
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of the adaptive integrator (dp45, dop853).
    #[arg(long)]
    pub atol: Option<f64>,
}
