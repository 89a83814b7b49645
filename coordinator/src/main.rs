//! `floquet`: trim and stability of Q-bladed periodic systems by fast Floquet theory.
//!
//! Exit codes: 0 success; 2 bad input or usage; 3 Newton did not converge; 4 numerical
//! failure (non-finite integration, eigenvalue iteration failure); 1 I/O failure.

mod analysis;
mod builtin;
mod report;

use analysis::{analyze, AnalysisError};
use clap::{Parser, Subcommand, ValueEnum};
use floquet_shared::case::{check_integration, parse_case, Case};
use floquet_shared::farm::{Farm, SequentialFarm};
use floquet_shared::integrate::Method;
use floquet_shared::shooting::{column_error, ShootingError, ShootingSetup, Theory};
use floquet_shared::system::PeriodicSystem;
use floquet_shared::with_system;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "floquet",
    version,
    about = "Trim and stability of periodic systems with blade symmetry by fast Floquet theory",
    long_about = "Finds the periodic trim (initial state and controls) by shooting with damped \
                  Newton iteration and the stability (modal damping and frequency) from the \
                  eigenvalues of the equivalent Floquet transition matrix."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Trim and stability of one case.
    Analyze(AnalyzeArgs),
    /// List the built-in cases with their orders.
    Cases,
}

#[derive(Clone, Copy, ValueEnum)]
enum TheoryArg {
    /// Integrate through ΔT = 2π/Q and apply the blade permutation.
    Fast,
    /// Integrate through the full period 2π.
    Classical,
}

#[derive(Clone, Copy, ValueEnum)]
enum MethodArg {
    /// Fixed-step fourth-order Runge-Kutta.
    Rk4,
    /// Adaptive Dormand-Prince 5(4).
    Dp45,
}

#[derive(clap::Args)]
struct AnalyzeArgs {
    /// A case file (TOML) or a built-in case name (see `floquet cases`);
    /// default: the built-in `duffing-ring`.
    case: Option<String>,
    /// Floquet theory.
    #[arg(long, value_enum, default_value = "fast")]
    theory: TheoryArg,
    /// Worker processes integrating the columns; 0 = in-process sequential.
    #[arg(long, default_value_t = 0)]
    workers: usize,
    /// Integrator (overrides the case's [integration] method).
    #[arg(long, value_enum)]
    integrator: Option<MethodArg>,
    /// Fixed-step density per 2π (a multiple of the blade count).
    #[arg(long)]
    steps_per_rev: Option<usize>,
    /// Relative tolerance of the adaptive integrator.
    #[arg(long)]
    rtol: Option<f64>,
    /// Absolute tolerance of the adaptive integrator.
    #[arg(long)]
    atol: Option<f64>,
    /// Write the results as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// No progress lines on stderr.
    #[arg(long, short)]
    quiet: bool,
}

/// A failure with its exit code.
struct Failure {
    code: u8,
    message: String,
}

impl Failure {
    fn input(message: impl Into<String>) -> Failure {
        Failure {
            code: 2,
            message: message.into(),
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Analyze(a) => run_analyze(a),
        Command::Cases => {
            list_cases();
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn list_cases() {
    println!(
        "{:<18} {:>3} {:>6} {:>3} {:>6}  description",
        "name", "Q", "N", "c", "M"
    );
    for b in builtin::BUILTINS {
        match parse_case(b.text, b.name) {
            Ok(c) => println!(
                "{:<18} {:>3} {:>6} {:>3} {:>6}  {}",
                b.name,
                c.blades(),
                c.states(),
                c.controls(),
                c.states() + c.controls(),
                b.summary
            ),
            Err(e) => println!("{:<18} (invalid: {e})", b.name),
        }
    }
}

/// Reads CASE as a file if one exists there, else as a built-in name.
fn load_case(arg: Option<&str>) -> Result<Case, Failure> {
    let name = arg.unwrap_or(builtin::DEFAULT_CASE);
    let path = Path::new(name);
    if path.is_file() {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Failure::input(format!("{}: cannot read: {e}", path.display())))?;
        return parse_case(&text, &path.display().to_string())
            .map_err(|e| Failure::input(e.to_string()));
    }
    if let Some(b) = builtin::find(name) {
        return parse_case(b.text, &format!("built-in case `{}`", b.name))
            .map_err(|e| Failure::input(e.to_string()));
    }
    let names: Vec<&str> = builtin::BUILTINS.iter().map(|b| b.name).collect();
    if path.exists() {
        return Err(Failure::input(format!("{name}: not a regular file")));
    }
    Err(Failure::input(format!(
        "{name}: no such file, and no built-in case of that name (built-in: {})",
        names.join(", ")
    )))
}

fn run_analyze(a: AnalyzeArgs) -> Result<(), Failure> {
    let wall = Instant::now();
    let mut case = load_case(a.case.as_deref())?;
    if let Some(m) = a.integrator {
        case.integration.method = match m {
            MethodArg::Rk4 => Method::Rk4,
            MethodArg::Dp45 => Method::Dp45,
        };
    }
    if let Some(s) = a.steps_per_rev {
        case.integration.steps_per_rev = s;
    }
    if let Some(r) = a.rtol {
        case.integration.rtol = r;
    }
    if let Some(r) = a.atol {
        case.integration.atol = r;
    }
    check_integration(&case.integration, case.blades())
        .map_err(|(k, m)| Failure::input(format!("--{}: {m}", k.replace('_', "-"))))?;
    if a.workers > 0 {
        return Err(Failure::input(format!(
            "--workers {}: the multi-process farm is not available yet; use --workers 0 \
             (in-process sequential)",
            a.workers
        )));
    }
    let setup = ShootingSetup {
        theory: match a.theory {
            TheoryArg::Fast => Theory::Fast,
            TheoryArg::Classical => Theory::Classical,
        },
        integration: case.integration,
        newton: case.newton,
    };
    let progress = !a.quiet && std::io::stderr().is_terminal();
    print!("{}", report::header(&case, &setup, a.workers));
    let _ = std::io::stdout().flush();
    with_system!(case, sys => run_system(sys, &case, &setup, a.workers, progress, a.json.as_deref(), wall))
}

fn run_system<S: PeriodicSystem>(
    sys: &S,
    case: &Case,
    setup: &ShootingSetup,
    workers: usize,
    progress: bool,
    json: Option<&Path>,
    wall: Instant,
) -> Result<(), Failure> {
    let names = report::Names {
        states: sys.state_names(),
        controls: sys.control_names(),
    };
    let mut farm: Box<dyn Farm + '_> = Box::new(SequentialFarm::new(sys));
    if progress {
        eprintln!("{}", report::ITERATION_HEADER);
    }
    let mut observer = |r: &floquet_shared::shooting::IterationRecord| {
        if progress {
            eprintln!("{}", report::iteration_line(r));
        }
    };
    let outcome = analyze(sys, farm.as_mut(), setup, &mut observer);
    let (rep, failure) = match outcome {
        Ok(an) => (
            report::build(
                case,
                setup,
                workers,
                &names,
                &an.trim,
                Some(&an),
                wall.elapsed().as_secs_f64(),
            ),
            None,
        ),
        Err(AnalysisError::Shooting(ShootingError::NotConverged { reason, solution })) => (
            report::build(
                case,
                setup,
                workers,
                &names,
                &solution,
                None,
                wall.elapsed().as_secs_f64(),
            ),
            Some(Failure {
                code: 3,
                message: format!("Newton iteration did not converge: {reason}"),
            }),
        ),
        Err(AnalysisError::Shooting(e)) => {
            let message = match column_error(&e) {
                Some(c) => describe_column_error(c, &names, sys.states(), sys.controls()),
                None => e.to_string(),
            };
            let code = if matches!(e, ShootingError::Setup(_)) {
                2
            } else {
                4
            };
            return Err(Failure { code, message });
        }
        Err(AnalysisError::Eigen(m)) => {
            return Err(Failure {
                code: 4,
                message: format!("EFTM eigenanalysis failed: {m}"),
            })
        }
    };
    print!("{}", report::human(&rep));
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(&rep).expect("report serializes");
        std::fs::write(path, text + "\n").map_err(|e| Failure {
            code: 1,
            message: format!("{}: cannot write JSON: {e}", path.display()),
        })?;
    }
    match failure {
        Some(f) => Err(f),
        None => Ok(()),
    }
}

fn describe_column_error(
    c: &floquet_shared::columns::ColumnError,
    names: &report::Names,
    n: usize,
    nc: usize,
) -> String {
    let m = n + nc;
    let which = if c.column == m || c.column == 0 && m == 0 {
        "the unperturbed column s".to_string()
    } else if c.column < n {
        format!(
            "column {} (perturbing initial state {})",
            c.column, names.states[c.column]
        )
    } else if c.column < m {
        format!(
            "column {} (perturbing control {})",
            c.column,
            names.controls[c.column - n]
        )
    } else {
        format!("column {}", c.column)
    };
    let row = if c.row < n {
        names.states[c.row].clone()
    } else {
        format!("trim integrand {}", c.row - n)
    };
    format!(
        "the integration of {which} became non-finite in {row} at step {} (psi = {:.6}); \
         try a smaller step (--steps-per-rev) or a better initial guess",
        c.step, c.t
    )
}
