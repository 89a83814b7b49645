//! `floquet analyze`: trim and stability of one case, reported for people and as JSON.

use super::*;
use floquet_shared::analysis::{analyze, Analysis, AnalysisError, AnalysisOptions};
use floquet_shared::diagnosis::diagnose;
use floquet_shared::farm::FarmError;
use floquet_shared::shooting::{IterationRecord, ShootingError, TrimSolution};
use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::time::Instant;

#[derive(clap::Args)]
pub struct AnalyzeArgs {
    #[command(flatten)]
    pub input: CaseArgs,
    #[command(flatten)]
    pub theory: TheoryArgs,
    #[command(flatten)]
    pub workers: WorkersArgs,
    #[command(flatten)]
    pub integration: IntegrationArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Attach to hand-started workers of this farm (`floquet worker --farm NAME`)
    /// instead of spawning them.
    #[arg(long, value_name = "NAME")]
    pub farm: Option<String>,
    /// Seconds without progress from a worker before it is declared hung (an integrating
    /// worker sends heartbeats, so one chunk may take longer).
    #[arg(long, default_value_t = 60.0)]
    pub worker_timeout: f64,
    /// Seconds to wait for workers to report ready.
    #[arg(long, default_value_t = 30.0)]
    pub startup_timeout: f64,
    /// iceoryx2 log messages on stderr.
    #[arg(long, short)]
    pub verbose: bool,
    /// Newton Jacobian between iterations (overrides the case's [newton] jacobian).
    #[arg(long, value_enum)]
    pub jacobian: Option<JacobianArg>,
    /// Jacobians from the variational equations or by differences (overrides the case's
    /// [newton] derivatives).
    #[arg(long, value_enum)]
    pub derivatives: Option<DerivativesArg>,
    /// How each Newton step is solved: the full Jacobian (dense) or GMRES on directional
    /// derivatives (krylov, matrix-free); auto is dense below M = 4000 (overrides the
    /// case's [newton] solver).
    #[arg(long, value_enum)]
    pub solver: Option<SolverArg>,
    /// How many modes: `all` (every eigenpair of the formed EFTM, dense), a count K (the K
    /// least damped by Krylov-Schur, matrix-free), or `auto` (all below M = 1000, else 40).
    #[arg(long, value_name = "K|all|auto", default_value = "auto", value_parser = parse_modes)]
    pub modes: floquet_shared::stability::ModeMethod,
    /// List every mode in the table (by default the first 40 rows).
    #[arg(long)]
    pub all: bool,
    /// List only the modes whose frames are resolved (the blade modes; no stall or wake
    /// modes).
    #[arg(long)]
    pub blade_modes: bool,
    /// Start Newton from a previous run's trim (its `--json` output: `trim.initial_state`
    /// and `trim.controls`) instead of the case's initial guess.
    #[arg(long, value_name = "FILE.json")]
    pub start: Option<PathBuf>,
    /// Print the shape of mode N (its row in the table) after the table: amplitude and
    /// phase of every displacement state, and its multiblade components.
    #[arg(long, value_name = "N")]
    pub mode: Option<usize>,
    /// Write the matrices to this directory (created if missing) in NumPy's .npy format:
    /// monodromy.npy, eftm.npy (fast theory), eigenvalues.npy, right_vectors.npy,
    /// left_vectors.npy, state_names.json.
    #[arg(long, value_name = "DIR")]
    pub export: Option<PathBuf>,
    /// With --export: also A(ψ) = ∂F/∂x on the periodic orbit at N azimuths over the
    /// period (a_matrices.npy, N × n × n; azimuths.npy).
    #[arg(long, value_name = "N", requires = "export")]
    pub export_linearization: Option<usize>,
}

/// (x(0), c) from a previous `--json` report, checked against the case's sizes.
pub fn read_start(path: &Path, case: &Case) -> Result<(Vec<f64>, Vec<f64>), Failure> {
    let where_ = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::input(format!("--start {where_}: cannot read: {e}")))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Failure::input(format!("--start {where_}: not JSON: {e}")))?;
    let field = |key: &str, len: usize| -> Result<Vec<f64>, Failure> {
        let arr = v["trim"][key].as_array().ok_or_else(|| {
            Failure::input(format!(
                "--start {where_}: trim.{key}: expected an array of numbers (a `floquet analyze --json` report)"
            ))
        })?;
        let x: Option<Vec<f64>> = arr
            .iter()
            .map(|a| a.as_f64().filter(|f| f.is_finite()))
            .collect();
        match x {
            Some(x) if x.len() == len => Ok(x),
            Some(x) => Err(Failure::input(format!(
                "--start {where_}: trim.{key}: expected {len} values for this case, found {}",
                x.len()
            ))),
            None => Err(Failure::input(format!(
                "--start {where_}: trim.{key}: expected finite numbers"
            ))),
        }
    };
    Ok((
        field("initial_state", case.states())?,
        field("controls", case.controls())?,
    ))
}

pub fn run_analyze(a: AnalyzeArgs) -> Result<(), Failure> {
    let wall = Instant::now();
    let (mut case, text) = load_for_run(
        &a.input,
        &a.integration,
        &[("--json", a.output.json.as_ref())],
    )?;
    if let Some(s) = a.solver {
        // The size guard again with the command line's solver (the dense path's M²).
        case.newton.solver = s.solver();
        check_size(&case, a.input.allow_large)?;
    }
    if let Some(f) = &a.farm {
        if !floquet_farm::messages::valid_farm_name(f) {
            return Err(Failure::input(format!(
                "--farm {f}: expected letters, digits and '-' (at most 64)"
            )));
        }
    }
    if a.farm.is_some() && a.workers.workers.is_some() {
        return Err(Failure::input(
            "--workers with --farm: an attached farm has the workers that were started by hand; \
             give one of the two",
        ));
    }
    if a.farm.as_deref() == Some(floquet_farm::MPI_FARM_NAME) {
        // Under MPI: at least one worker rank (the error is the command line's, exit 2).
        farm_workers(a.farm.as_deref(), a.workers.workers)?;
    }
    if let Some(dir) = &a.export {
        let m = case.states() + case.controls();
        let solver = a.solver.map_or(case.newton.solver, SolverArg::solver);
        let dense = solver.resolve(m) != floquet_shared::shooting::Solver::Krylov;
        if !dense || a.modes.resolve(m) != floquet_shared::stability::ModeMethod::Dense {
            return Err(Failure::input(format!(
                "--export writes the formed transition matrix and every eigenpair: it needs \
                 the dense paths (--solver dense --modes all), which this run (M = {m}) \
                 would not take"
            )));
        }
        crate::export::check_dir(dir)?;
    }
    crate::export::check_azimuths("--export-linearization", a.export_linearization)?;
    if a.mode == Some(0) {
        return Err(Failure::input(
            "--mode: expected a row of the mode table, from 1",
        ));
    }
    check_fixed_step(&case)?;
    warn_dense_eigen_time(&case, a.modes);
    iceoryx_log(a.verbose);
    let workers = check_workers(a.workers.workers.unwrap_or_else(report::cores))?;
    let worker_timeout = floquet_worker::timeout("--worker-timeout", a.worker_timeout, false)
        .map_err(Failure::input)?;
    let startup_timeout = floquet_worker::timeout("--startup-timeout", a.startup_timeout, false)
        .map_err(Failure::input)?;
    let farm = if workers == 0 && a.farm.is_none() {
        None
    } else {
        Some(floquet_farm::FarmOptions {
            workers,
            attach: a.farm.clone(),
            worker_timeout,
            startup_timeout,
            worker_exe: None,
        })
    };
    let setup = ShootingSetup {
        theory: a.theory.for_case(&case)?,
        integration: case.integration,
        newton: newton_with(case.newton, a.jacobian, a.derivatives, a.solver),
    };
    let start = match &a.start {
        Some(p) => Some(read_start(p, &case)?),
        None => None,
    };
    let progress = !a.output.quiet && std::io::stderr().is_terminal();
    let run = Run {
        start,
        case: &case,
        text: &text,
        setup: &setup,
        farm,
        progress,
        json: a.output.json.as_deref(),
        rows: report::TableRows {
            all: a.all,
            blade_only: a.blade_modes,
        },
        wall,
        mode: a.mode,
        export: a.export.clone(),
        linearization: a.export_linearization,
        quiet: a.output.quiet,
        modes: a.modes,
    };
    with_system!(case, sys => run.go(sys))
}

/// The dense EFTM eigenanalysis's time at N states, scaled as N³ from the one measured
/// on the 2-core machine of docs/large-models.md (DENSE_EIGEN_MEASURED at N = 1990, its
/// clusters of repeated eigenvalues and their repairs included): an order of magnitude
/// for a warning.
fn dense_eigen_estimate_s(n: usize) -> f64 {
    const DENSE_EIGEN_MEASURED: (f64, f64) = (95.0, 1990.0);
    DENSE_EIGEN_MEASURED.0 * (n as f64 / DENSE_EIGEN_MEASURED.1).powi(3)
}

/// Says before the run starts when the dense eigenanalysis will take minutes, and how
/// to avoid it (a warning, not a progress line: `--quiet` keeps it).
fn warn_dense_eigen_time(case: &Case, modes: floquet_shared::stability::ModeMethod) {
    let n = case.states();
    let method = modes.resolve(n + case.controls());
    let t = dense_eigen_estimate_s(n);
    if method != floquet_shared::stability::ModeMethod::Dense || t < 30.0 {
        return;
    }
    let time = if t < 120.0 {
        format!("{:.0} s", t)
    } else {
        format!("{:.0} min", t / 60.0)
    };
    eprintln!(
        "warning: the dense eigenanalysis of every mode at N = {n} takes of the order of \
         {time} on a 2-core workstation (it grows as N³); --modes 40 computes the 40 \
         least-damped modes by Krylov-Schur in seconds to minutes"
    );
}

/// One `analyze` run, generic over the case's system.
struct Run<'a> {
    start: Option<(Vec<f64>, Vec<f64>)>,
    case: &'a Case,
    text: &'a str,
    setup: &'a ShootingSetup,
    farm: Option<floquet_farm::FarmOptions>,
    progress: bool,
    json: Option<&'a Path>,
    rows: report::TableRows,
    wall: Instant,
    mode: Option<usize>,
    export: Option<PathBuf>,
    linearization: Option<usize>,
    quiet: bool,
    modes: floquet_shared::stability::ModeMethod,
}

impl Run<'_> {
    fn go<S: PeriodicSystem>(&self, sys: &S) -> Result<(), Failure> {
        let mut farm: Box<dyn Farm + '_> = match &self.farm {
            None => Box::new(SequentialFarm::new(sys)),
            Some(opts) => floquet_farm::for_system(opts, self.text, sys, &self.setup.integration)?,
        };
        out!("{}", report::header(self.case, self.setup, farm.workers()));
        let _ = std::io::stdout().flush();
        self.analyze(sys, farm.as_mut())
    }

    fn analyze<S: PeriodicSystem>(&self, sys: &S, farm: &mut dyn Farm) -> Result<(), Failure> {
        let progress = self.progress;
        if progress {
            eprintln!("{}", report::ITERATION_HEADER);
        }
        let mut observer = |r: &IterationRecord| {
            if progress {
                eprintln!("{}", report::iteration_line(r));
            }
            ControlFlow::Continue(())
        };
        let outcome = analyze_reported(
            sys,
            farm,
            self.case,
            self.setup,
            self.start.clone(),
            &mut observer,
            self.wall,
            self.modes,
        )?;
        out!("{}", report::human(&outcome.report, self.rows));
        if let Some(path) = self.json {
            write_json(path, &outcome.report)?;
        }
        if let (Some(dir), Some(an)) = (&self.export, &outcome.analysis) {
            let m = crate::export::Matrices::of(sys, an, self.linearization)?;
            let files = crate::export::write(dir, &m)?;
            if !self.quiet {
                eprintln!("exported {} to {}", files.join(", "), dir.display());
            }
        }
        // Last: a row the table does not have is an error after everything is written.
        if let Some(k) = self.mode {
            out!(
                "{}",
                report::mode_shape_text(&outcome.report, self.rows, k)?
            );
        }
        match outcome.failure {
            Some(f) => Err(f),
            None => Ok(()),
        }
    }
}

/// One analysis, reported: what `floquet analyze` prints and writes, and what the Python
/// package returns.
pub struct Outcome {
    /// What `--json` writes (also for a trim that did not converge: its last iterate).
    pub report: report::Report,
    /// The converged analysis (None when the trim failed).
    pub analysis: Option<Analysis>,
    /// The trim's failure (exit 3) after a report was made.
    pub failure: Option<Failure>,
}

/// Trim and stability of `sys` on `farm`, with the report `--json` writes; an error
/// without a report (a farm failure, a non-finite column) is the `Err`.
#[allow(clippy::too_many_arguments)]
pub fn analyze_reported<S: PeriodicSystem>(
    sys: &S,
    farm: &mut dyn Farm,
    case: &Case,
    setup: &ShootingSetup,
    start: Option<(Vec<f64>, Vec<f64>)>,
    observer: &mut dyn floquet_shared::shooting::Observer,
    wall: Instant,
    modes: floquet_shared::stability::ModeMethod,
) -> Result<Outcome, Failure> {
    let workers = farm.workers();
    let names = report::Names::of(sys);
    let options = AnalysisOptions {
        setup: *setup,
        start,
        modes,
    };
    let outcome = analyze(sys, farm, &options, observer);
    let stats = farm.stats();
    let build = |trim: &TrimSolution, an: Option<&Analysis>| {
        report::build(
            case,
            setup,
            workers,
            &names,
            trim,
            an,
            &stats,
            wall.elapsed().as_secs_f64(),
        )
    };
    match outcome {
        Ok(an) => Ok(Outcome {
            report: build(&an.trim, Some(&an)),
            analysis: Some(an),
            failure: None,
        }),
        // The report of the last iterate is printed, then the run fails.
        Err(AnalysisError::Shooting(ShootingError::NotConverged { reason, solution })) => {
            let d = diagnose(sys, &solution, &reason);
            let message = format!(
                "Newton iteration did not converge: {reason}\n{}",
                d.summary()
            );
            let mut rep = build(&solution, None);
            rep.trim.diagnosis = Some(d);
            Ok(Outcome {
                report: rep,
                analysis: None,
                failure: Some(Failure {
                    code: crate::exit::NOT_CONVERGED,
                    message,
                }),
            })
        }
        Err(e) => {
            let message = match &e {
                AnalysisError::Shooting(ShootingError::Farm(FarmError::NonFinite(c))) => {
                    describe_column_error(c, &names, sys.states(), sys.controls())
                }
                other => other.to_string(),
            };
            Err(Failure {
                code: crate::exit::analysis_code(&e),
                message,
            })
        }
    }
}

pub fn describe_column_error(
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
