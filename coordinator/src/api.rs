//! The library facade the Python package calls (`python/`): the command line's own case
//! loading, checks, analysis, report and sweep, with the columns integrated in this process
//! (the sequential farm, or `workers` threads: the same results bit for bit as any farm).
//!
//! Every function returns a [`Failure`] with the exit-code table's code (`exit`), which the
//! Python package maps to its exceptions; a run can be stopped from another thread through
//! its `stop` flag (checked before every batch of columns and after every Newton
//! iteration).

use crate::commands::analyze::analyze_reported;
use crate::commands::sweep as sweep_cmd;
use crate::commands::{
    apply_integration, check_fixed_step, check_size, load_case, newton_with, parse_case, report,
    DerivativesArg, JacobianArg, MethodArg, TheoryArgs,
};
pub use crate::exit::{Failure, INPUT, INTERRUPTED, IO, NOT_CONVERGED, NUMERICAL};
pub use crate::export::Matrices;
use clap::ValueEnum;
use floquet_models::case::Case;
use floquet_models::sweep::FarmSource;
pub use floquet_models::sweep::KeyValue;
use floquet_models::with_system;
use floquet_shared::farm::{Farm, FarmError, SequentialFarm, ThreadFarm};
use floquet_shared::integrate::IntegrationConfig;
use floquet_shared::shooting::{IterationRecord, ShootingSetup};
use floquet_shared::system::PeriodicSystem;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// `floquet cases --json`: every built-in case.
pub fn cases_json() -> String {
    serde_json::to_string_pretty(&crate::commands::info::case_rows()).expect("serializes")
}

/// A case from a file path, a built-in name or TOML text (anything with a newline or an
/// `=`), with dotted keys set (`sweep --set`'s keys, numbers only). Returns its label (for
/// messages) and its text.
pub fn load(source: &str, overrides: &[(String, KeyValue)]) -> Result<(String, String), Failure> {
    let named = std::path::Path::new(source).is_file() || crate::builtin::find(source).is_some();
    let is_text = !named && (source.contains('\n') || source.contains('='));
    let (label, mut text) = if is_text {
        ("case text".to_string(), source.to_string())
    } else {
        let (_, text) = load_case(Some(source))?;
        (source.to_string(), text)
    };
    for (key, v) in overrides {
        text = floquet_models::sweep::with_key(&text, key, *v)
            .map_err(|m| Failure::input(format!("{label}: {key}: {m}")))?;
    }
    // Checked now, so a bad case fails where it is made (a file or a built-in name without
    // overrides was parsed by `load_case`).
    if is_text || !overrides.is_empty() {
        parse_case(&text, &label).map_err(|e| Failure::input(e.to_string()))?;
    }
    Ok((label, text))
}

/// The command line's run options, as the Python keywords name them.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// "fast" | "classical"; None: the case's default.
    pub theory: Option<String>,
    /// 0: in this thread; N: N threads.
    pub workers: usize,
    /// "rk4" | "dp45" | "dop853".
    pub integrator: Option<String>,
    pub steps_per_rev: Option<usize>,
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
    /// "full" | "broyden".
    pub jacobian: Option<String>,
    /// "exact" | "finite-difference".
    pub derivatives: Option<String>,
    /// "auto" | "dense" | "krylov".
    pub solver: Option<String>,
    /// "auto" | "all" | a count K (the K least damped, Krylov).
    pub modes: Option<String>,
    /// A(ψ) at this many azimuths on the orbit (the result's `a_matrices`).
    pub linearization: Option<usize>,
    pub allow_large: bool,
}

fn choice<T: ValueEnum>(keyword: &str, v: &Option<String>) -> Result<Option<T>, Failure> {
    let Some(s) = v else { return Ok(None) };
    match T::from_str(s, true) {
        Ok(t) => Ok(Some(t)),
        Err(_) => {
            let names: Vec<String> = T::value_variants()
                .iter()
                .filter_map(|t| {
                    t.to_possible_value()
                        .map(|p| format!("\"{}\"", p.get_name()))
                })
                .collect();
            Err(Failure::input(format!(
                "{keyword}: expected {}, found \"{s}\"",
                names.join(" | ")
            )))
        }
    }
}

/// The options' named choices, each checked once.
struct Choices {
    theory: TheoryArgs,
    integrator: Option<MethodArg>,
    jacobian: Option<JacobianArg>,
    derivatives: Option<DerivativesArg>,
    solver: Option<crate::commands::SolverArg>,
    modes: floquet_shared::stability::ModeMethod,
}

impl Choices {
    fn of(o: &Options) -> Result<Choices, Failure> {
        crate::commands::check_workers(o.workers)?;
        Ok(Choices {
            theory: TheoryArgs {
                theory: choice("theory", &o.theory)?,
            },
            integrator: choice("integrator", &o.integrator)?,
            jacobian: choice("jacobian", &o.jacobian)?,
            derivatives: choice("derivatives", &o.derivatives)?,
            solver: choice("solver", &o.solver)?,
            modes: match &o.modes {
                None => floquet_shared::stability::ModeMethod::Auto,
                Some(m) => crate::commands::parse_modes(m)
                    .map_err(|e| Failure::input(format!("modes: {e}")))?,
            },
        })
    }

    /// `case` with the integration and Newton options applied and checked.
    fn apply(&self, case: &mut Case, o: &Options) -> Result<(), Failure> {
        apply_integration(case, self.integrator, o.steps_per_rev, o.rtol, o.atol)?;
        case.newton = newton_with(case.newton, self.jacobian, self.derivatives, self.solver);
        Ok(())
    }
}

/// The case and the setup a run uses, checked as the command line checks them.
fn prepare(
    text: &str,
    label: &str,
    o: &Options,
) -> Result<(Case, ShootingSetup, floquet_shared::stability::ModeMethod), Failure> {
    let choices = Choices::of(o)?;
    let mut case = parse_case(text, label).map_err(|e| Failure::input(e.to_string()))?;
    choices.apply(&mut case, o)?;
    check_size(&case, o.allow_large)?;
    check_fixed_step(&case)?;
    crate::export::check_azimuths("linearization", o.linearization)?;
    let setup = ShootingSetup {
        theory: choices.theory.for_case(&case)?,
        integration: case.integration,
        newton: case.newton,
    };
    Ok((case, setup, choices.modes))
}

/// The in-process farm of `workers` threads (0: this thread), stopping before its next
/// chunk once `stop` is set.
fn in_process<'s, S: PeriodicSystem>(
    sys: &'s S,
    workers: usize,
    stop: &Arc<AtomicBool>,
) -> Box<dyn Farm + 's> {
    if workers == 0 {
        Box::new(SequentialFarm::new(sys).stopped_by(stop.clone()))
    } else {
        Box::new(ThreadFarm::new(sys, workers).stopped_by(stop.clone()))
    }
}

fn interrupted() -> Failure {
    Failure {
        code: INTERRUPTED,
        message: "interrupted".into(),
    }
}

/// One analysis: the report exactly as `floquet analyze --json` writes it, the matrices
/// of a converged run, and the trim's failure when it did not converge (its report is
/// still made).
pub struct Analyzed {
    pub json: String,
    pub matrices: Option<Matrices>,
    pub failure: Option<Failure>,
}

pub fn analyze(
    text: &str,
    label: &str,
    o: &Options,
    stop: &Arc<AtomicBool>,
) -> Result<Analyzed, Failure> {
    let wall = Instant::now();
    let (case, setup, modes) = prepare(text, label, o)?;
    with_system!(case, sys => {
        let mut farm = in_process(sys, o.workers, stop);
        let mut observer = |_: &IterationRecord| {
            if stop.load(Ordering::SeqCst) {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        };
        let outcome = analyze_reported(
            sys,
            farm.as_mut(),
            &case,
            &setup,
            None,
            &mut observer,
            wall,
            modes,
        );
        if stop.load(Ordering::SeqCst) {
            return Err(interrupted());
        }
        let outcome = outcome?;
        let matrices = match &outcome.analysis {
            Some(an) => Some(Matrices::of(sys, an, o.linearization)?),
            None => None,
        };
        Ok(Analyzed {
            json: report_text(&outcome.report),
            matrices,
            failure: outcome.failure,
        })
    })
}

/// The report as `--json` writes it.
fn report_text(r: &report::Report) -> String {
    serde_json::to_string_pretty(r).expect("serializes") + "\n"
}

/// Every point's farm in this process, stopped by the flag.
struct InProcess(usize, Arc<AtomicBool>);

impl FarmSource for InProcess {
    fn farm<'s, S: PeriodicSystem>(
        &mut self,
        _text: &str,
        sys: &'s S,
        _integration: &IntegrationConfig,
    ) -> Result<Box<dyn Farm + 's>, FarmError> {
        Ok(in_process(sys, self.0, &self.1))
    }
}

/// A sweep of `key` over `values`: the document `floquet sweep --json` writes, and the
/// sweep's failure (a stop, or points without modes) after it was made.
pub fn sweep(
    text: &str,
    label: &str,
    key: &str,
    values: &[KeyValue],
    o: &Options,
    stop: &Arc<AtomicBool>,
) -> Result<(String, Option<Failure>), Failure> {
    if values.is_empty() {
        return Err(Failure::input("values: expected at least one value"));
    }
    let choices = Choices::of(o)?;
    if o.linearization.is_some() {
        return Err(Failure::input(
            "linearization: a sweep has no matrices (analyze one point)",
        ));
    }
    // The integration and Newton options apply to every point as to one case.
    let mut points = sweep_cmd::points_of(label, text, key, values, None, o.allow_large)?;
    for p in &mut points {
        choices.apply(&mut p.case, o)?;
    }
    let theory = sweep_cmd::theory_of(&choices.theory, &points)?;
    let out = sweep_cmd::run_points(
        &points,
        key,
        theory,
        &mut InProcess(o.workers, stop.clone()),
        &|| stop.load(Ordering::SeqCst),
        &mut |_, _| {},
    );
    let doc = sweep_cmd::json(label, key, &out.results, &out.tracks);
    let text = serde_json::to_string_pretty(&doc).expect("serializes") + "\n";
    let end = sweep_cmd::end_of_sweep(out.stopped, &out.results, points.len()).err();
    Ok((text, end))
}
