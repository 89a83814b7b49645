//! `floquet`: trim and stability of Q-bladed periodic systems by fast Floquet theory.
//!
//! Exit codes: 0 success; 2 bad input or usage; 3 Newton did not converge; 4 numerical
//! failure (non-finite integration, eigenvalue iteration failure); 1 I/O failure.

/// `writeln!` to stdout; a closed or full stdout is an I/O failure (exit 1), never a panic.
macro_rules! outln {
    ($($arg:tt)*) => {
        writeln!(std::io::stdout(), $($arg)*).map_err(stdout_failed)?
    };
}

/// `write!` to stdout, as [`outln`].
macro_rules! out {
    ($($arg:tt)*) => {
        write!(std::io::stdout(), $($arg)*).map_err(stdout_failed)?
    };
}

mod accuracy;
mod analysis;
mod bench;
mod builtin;
mod output;
mod report;
mod scaling;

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
    /// The state layout of a case, without running it.
    Info(InfoArgs),
    /// Processor scaling: t_p against worker count, speedup, efficiency, serial
    /// fraction (the paper's Eqs. 36-45).
    Scale(ScaleArgs),
    /// The paper's four analyses side by side (its Table 1): sequential and parallel,
    /// classical and fast.
    Compare(CompareArgs),
    /// Run time against model order M for rotor models of growing size.
    Orders(OrdersArgs),
    /// Integration accuracy: the case at two or more step densities (RK4) or tolerances
    /// (DP45, DOP853), the estimated error of every trim control and every mode's damping
    /// and frequency, and the setting a target accuracy needs.
    Accuracy(AccuracyArgs),
    /// Benchmark the farm's transport: round trips of one batch (M + 1 columns of M)
    /// against an in-process copy of the same bytes.
    BenchIpc(BenchIpcArgs),
    /// Run a worker process of a farm (what `analyze` spawns; start by hand to attach
    /// a coordinator with `--farm NAME`).
    Worker(floquet_worker::WorkerArgs),
}

#[derive(clap::Args)]
struct ScaleArgs {
    /// Run a case whose estimated memory exceeds the limit (8 GiB or 60 % of the
    /// available memory).
    #[arg(long)]
    allow_large: bool,
    /// A case file (TOML) or a built-in case name.
    case: Option<String>,
    /// Worker counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    workers: Vec<usize>,
    /// Runs per worker count (the median is used).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    #[arg(long, value_enum, default_value = "fast")]
    theory: TheoryArg,
    #[arg(long)]
    steps_per_rev: Option<usize>,
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// SVG plot: speedup and efficiency against p with the ideal line, 1/E_p against p.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    #[arg(long, short)]
    quiet: bool,
}

#[derive(clap::Args)]
struct CompareArgs {
    /// Run a case whose estimated memory exceeds the limit (8 GiB or 60 % of the
    /// available memory).
    #[arg(long)]
    allow_large: bool,
    /// A case file (TOML) or a built-in case name.
    case: Option<String>,
    /// Workers of the parallel analyses (default: the available cores).
    #[arg(long)]
    workers: Option<usize>,
    #[arg(long)]
    steps_per_rev: Option<usize>,
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    #[arg(long, short)]
    quiet: bool,
}

#[derive(clap::Args)]
struct OrdersArgs {
    #[arg(long, default_value_t = 4)]
    blades: usize,
    #[arg(long, value_delimiter = ',', default_value = "5,10")]
    elements: Vec<usize>,
    #[arg(long, value_delimiter = ',', default_value = "1,4")]
    harmonics: Vec<usize>,
    /// Workers of the parallel runs (default: the available cores).
    #[arg(long)]
    workers: Option<usize>,
    #[arg(long, default_value_t = 360)]
    steps_per_rev: usize,
    /// Skip the sequential (in-process) runs.
    #[arg(long)]
    parallel_only: bool,
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// SVG plot of t against M on log-log axes.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    #[arg(long, short)]
    quiet: bool,
}

#[derive(clap::Args)]
struct AccuracyArgs {
    /// Run a case whose estimated memory exceeds the limit (8 GiB or 60 % of the
    /// available memory).
    #[arg(long)]
    allow_large: bool,
    /// A case file (TOML) or a built-in case name.
    case: Option<String>,
    /// Worker processes (default: the available cores; 0 = in-process).
    #[arg(long)]
    workers: Option<usize>,
    #[arg(long, value_enum, default_value = "fast")]
    theory: TheoryArg,
    /// Integrator (overrides the case's [integration] method).
    #[arg(long, value_enum)]
    integrator: Option<MethodArg>,
    /// The coarsest level's step density (RK4; doubled per level).
    #[arg(long)]
    steps_per_rev: Option<usize>,
    /// The coarsest level's rtol (adaptive methods; divided by 10 per level).
    #[arg(long)]
    rtol: Option<f64>,
    #[arg(long)]
    atol: Option<f64>,
    /// Number of levels (at least 2; 3 gives an observed convergence rate).
    #[arg(long, default_value_t = 3)]
    levels: usize,
    /// Accuracy wanted on every control, damping and frequency: prints the setting.
    #[arg(long)]
    target: Option<f64>,
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    #[arg(long, short)]
    quiet: bool,
}

#[derive(clap::Args)]
struct InfoArgs {
    /// A case file (TOML) or a built-in case name.
    case: Option<String>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct BenchIpcArgs {
    /// Orders M to measure (rounded up to odd: the echo system has M = 2B + 3).
    #[arg(long, value_delimiter = ',', default_value = "101,431,2001")]
    orders: Vec<usize>,
    /// Worker processes.
    #[arg(long, default_value_t = 2)]
    workers: usize,
    /// Timed round trips per order (the median is reported).
    #[arg(long, default_value_t = 30)]
    repeats: usize,
    /// Write the results as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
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
    /// Adaptive Dormand-Prince 8(5,3) (Hairer's DOP853).
    Dop853,
}

impl MethodArg {
    fn method(self) -> Method {
        match self {
            MethodArg::Rk4 => Method::Rk4,
            MethodArg::Dp45 => Method::Dp45,
            MethodArg::Dop853 => Method::Dop853,
        }
    }
}

#[derive(clap::Args)]
struct AnalyzeArgs {
    /// Run a case whose estimated memory exceeds the limit (8 GiB or 60 % of the
    /// available memory).
    #[arg(long)]
    allow_large: bool,
    /// A case file (TOML) or a built-in case name (see `floquet cases`);
    /// default: the built-in `duffing-ring`.
    case: Option<String>,
    /// Floquet theory.
    #[arg(long, value_enum, default_value = "fast")]
    theory: TheoryArg,
    /// Worker processes integrating the columns (default: the available cores);
    /// 0 = in-process sequential.
    #[arg(long)]
    workers: Option<usize>,
    /// Attach to hand-started workers of this farm (`floquet worker --farm NAME`)
    /// instead of spawning them.
    #[arg(long, value_name = "NAME")]
    farm: Option<String>,
    /// Seconds a worker may hold a chunk before it is treated as dead.
    #[arg(long, default_value_t = 60.0)]
    worker_timeout: f64,
    /// Seconds to wait for workers to report ready.
    #[arg(long, default_value_t = 30.0)]
    startup_timeout: f64,
    /// iceoryx2 log messages on stderr.
    #[arg(long, short)]
    verbose: bool,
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

fn stdout_failed(e: std::io::Error) -> Failure {
    Failure {
        code: 1,
        message: format!("cannot write to standard output: {e}"),
    }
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
    // Like any Unix filter: a closed pipe (`floquet … | head`) ends the process quietly
    // instead of a panic on the next print.
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Analyze(a) => run_analyze(a),
        Command::Cases => list_cases(),
        Command::Worker(w) => run_worker(w),
        Command::Info(i) => run_info(i),
        Command::Scale(a) => run_scale(a),
        Command::Compare(a) => run_compare(a),
        Command::Orders(a) => run_orders(a),
        Command::Accuracy(a) => run_accuracy(a),
        Command::BenchIpc(b) => run_bench_ipc(b),
    };
    // Buffered output reaches the stream here; a full or closed stdout fails like any write.
    let result = result.and_then(|()| std::io::stdout().flush().map_err(stdout_failed));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn list_cases() -> Result<(), Failure> {
    outln!(
        "{:<18} {:>3} {:>6} {:>3} {:>6}  description",
        "name",
        "Q",
        "N",
        "c",
        "M"
    );
    for b in builtin::BUILTINS {
        match parse_case(b.text, b.name) {
            Ok(c) => outln!(
                "{:<18} {:>3} {:>6} {:>3} {:>6}  {}",
                b.name,
                c.blades(),
                c.states(),
                c.controls(),
                c.states() + c.controls(),
                b.summary
            ),
            Err(e) => outln!("{:<18} (invalid: {e})", b.name),
        }
    }
    Ok(())
}

fn iceoryx_log(verbose: bool) {
    use iceoryx2::prelude::{set_log_level, LogLevel};
    set_log_level(if verbose {
        LogLevel::Info
    } else {
        LogLevel::Fatal
    });
}

/// What every benchmark output names: the machine and the case's size.
fn case_facts(case: &Case) -> serde_json::Value {
    let (e, mh) = match &case.system {
        floquet_shared::case::CaseSystem::Rotor(r) => {
            let p = r.params();
            let mh = (p.inflow == floquet_shared::models::rotor::Inflow::PetersHe)
                .then_some(p.wake_harmonics);
            (Some(p.elements), mh)
        }
        _ => (None, None),
    };
    serde_json::json!({
        "case": case.name,
        "order": case.states() + case.controls(),
        "blades": case.blades(),
        "states": case.states(),
        "elements": e,
        "wake_harmonics": mh,
        "method": case.integration.method.name(),
        "steps_per_rev": case.integration.steps_per_rev,
        "rtol": case.integration.rtol,
        "cores": report::cores(),
    })
}

fn facts_line(f: &serde_json::Value) -> String {
    let opt = |k: &str| f[k].as_u64().map_or("-".to_string(), |v| v.to_string());
    let method = f["method"].as_str().unwrap_or("?");
    let steps = if method == "rk4" {
        format!("{} steps/rev", f["steps_per_rev"])
    } else {
        format!("rtol {:e}", f["rtol"].as_f64().unwrap_or(f64::NAN))
    };
    format!(
        "{}: M = {}, Q = {}, E = {}, Mh = {}, {method} with {steps}; this machine has {} cores",
        f["case"].as_str().unwrap_or("?"),
        f["order"],
        f["blades"],
        opt("elements"),
        opt("wake_harmonics"),
        f["cores"]
    )
}

fn bench_setup(case: &Case, theory: Theory) -> ShootingSetup {
    ShootingSetup {
        theory,
        integration: case.integration,
        newton: case.newton,
    }
}

fn farm_opts(workers: usize) -> floquet_farm::FarmOptions {
    floquet_farm::FarmOptions {
        workers,
        attach: None,
        chunk_timeout: std::time::Duration::from_secs(3600),
        startup_timeout: std::time::Duration::from_secs(60),
    }
}

fn write_json(path: &Path, v: &impl serde::Serialize) -> Result<(), Failure> {
    let text = serde_json::to_string_pretty(v).expect("serializes");
    output::write(path, (text + "\n").as_bytes()).map_err(run_failure)
}

/// Every output flag checked before any work: writable, not a directory or device, not
/// the case file (`case` when it names a file).
fn check_outputs(case: Option<&str>, outs: &[(&str, Option<&PathBuf>)]) -> Result<(), Failure> {
    let input = case.map(Path::new).filter(|p| p.is_file());
    let inputs: Vec<&Path> = input.into_iter().collect();
    for (flag, p) in outs {
        if let Some(p) = p {
            output::check(flag, p, &inputs).map_err(Failure::input)?;
        }
    }
    Ok(())
}

/// `--rtol`/`--atol` mean nothing to a fixed-step method: refuse them rather than ignore.
fn refuse_ignored_tolerances(
    case: &Case,
    rtol: Option<f64>,
    atol: Option<f64>,
) -> Result<(), Failure> {
    if case.integration.method.is_adaptive() {
        return Ok(());
    }
    for (flag, v) in [("--rtol", rtol), ("--atol", atol)] {
        if v.is_some() {
            return Err(Failure::input(format!(
                "{flag}: the case integrates with {} (fixed steps), which has no tolerance; \
                 add --integrator dp45 or dop853, or set --steps-per-rev",
                case.integration.method.name()
            )));
        }
    }
    Ok(())
}

/// Refuses a case whose estimated memory exceeds 8 GiB or 60 % of the available memory,
/// before anything is allocated, unless `--allow-large`.
fn check_size(case: &Case, allow_large: bool) -> Result<(), Failure> {
    let need = case.memory_estimate();
    let available = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    let limit = available.map_or(floquet_shared::case::MEMORY_LIMIT, |a| {
        floquet_shared::case::MEMORY_LIMIT.min(a / 10 * 6)
    });
    if need > limit && !allow_large {
        let gb = |b: u64| b as f64 / (1u64 << 30) as f64;
        let keys = if case.kind == "rotor" {
            "rotor.blades, rotor.elements or rotor.wake_harmonics"
        } else {
            "the number of states"
        };
        return Err(Failure::input(format!(
            "{}: M = {} needs about {:.1} GiB, above the limit of {:.1} GiB (8 GiB or 60 % of \
             the available memory); reduce {keys}, or pass --allow-large",
            case.name,
            case.states() + case.controls(),
            gb(need),
            gb(limit)
        )));
    }
    Ok(())
}

/// RK4's step against the case's fastest time scale, estimated by the spectral radius of
/// A(0) = ∂F/∂x at the starting point: above RK4's stability bound (h|λ| > 2.78, the
/// real-axis limit) the run is refused; above 1 it would run, inaccurately, so a warning
/// goes to stderr. Adaptive methods choose their own steps.
fn check_fixed_step(case: &Case) -> Result<(), Failure> {
    if case.integration.method.is_adaptive() {
        return Ok(());
    }
    let (radius, n) = with_system!(case, sys => {
        let (x0, c0) = sys.initial_guess();
        let a = floquet_shared::system::linearize(sys, 0.0, &x0, &c0);
        let r = a
            .eigenvalues()
            .map(|v| v.iter().map(|z| z.norm()).fold(0.0, f64::max))
            .unwrap_or(0.0);
        (r, sys.states())
    });
    if !(radius.is_finite() && radius > 0.0) || n == 0 {
        return Ok(());
    }
    let spr = case.integration.steps_per_rev;
    let h = 2.0 * std::f64::consts::PI / spr as f64;
    let hl = h * radius;
    // The smallest multiple of Q with h|λ| ≤ 1.
    let q = case.blades();
    let need = ((2.0 * std::f64::consts::PI * radius).ceil() as usize).div_ceil(q) * q;
    if hl > 2.78 {
        return Err(Failure::input(format!(
            "--steps-per-rev {spr}: RK4 is unstable for this case: its fastest time scale at \
             the start has |λ| = {radius:.3e} per rad, so h|λ| = {hl:.2} exceeds RK4's bound \
             2.78; use at least {need} steps per rev (h|λ| ≤ 1) or --integrator dp45"
        )));
    }
    if hl > 1.0 {
        eprintln!(
            "warning: RK4 at {spr} steps/rev takes h|λ| = {hl:.2} on the fastest time scale \
             (|λ| = {radius:.3e} per rad): expect poor accuracy; {need} steps/rev give h|λ| ≤ 1 \
             (`floquet accuracy` measures it)"
        );
    }
    Ok(())
}

fn run_failure(m: String) -> Failure {
    Failure {
        code: 1,
        message: m,
    }
}

fn load_with_steps(case: Option<&str>, steps: Option<usize>) -> Result<(Case, String), Failure> {
    load_with_integration(case, None, steps, None, None)
}

/// The case with the command line's integration overrides applied and checked; tolerances
/// given to a fixed-step method are refused rather than ignored.
fn load_with_integration(
    case: Option<&str>,
    integrator: Option<MethodArg>,
    steps: Option<usize>,
    rtol: Option<f64>,
    atol: Option<f64>,
) -> Result<(Case, String), Failure> {
    let (mut case, text) = load_case(case)?;
    if let Some(m) = integrator {
        case.integration.method = m.method();
    }
    if let Some(s) = steps {
        case.integration.steps_per_rev = s;
    }
    if let Some(r) = rtol {
        case.integration.rtol = r;
    }
    if let Some(r) = atol {
        case.integration.atol = r;
    }
    check_integration(&case.integration, case.blades())
        .map_err(|(k, m)| Failure::input(format!("--{}: {m}", k.replace('_', "-"))))?;
    refuse_ignored_tolerances(&case, rtol, atol)?;
    Ok((case, text))
}

fn run_accuracy(a: AccuracyArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    check_outputs(a.case.as_deref(), &[("--json", a.json.as_ref())])?;
    let (case, text) = load_with_integration(
        a.case.as_deref(),
        a.integrator,
        a.steps_per_rev,
        a.rtol,
        a.atol,
    )?;
    check_size(&case, a.allow_large)?;
    check_fixed_step(&case)?;
    if !(2..=8).contains(&a.levels) {
        return Err(Failure::input(format!(
            "--levels {}: expected 2 to 8 levels",
            a.levels
        )));
    }
    if let Some(t) = a.target {
        if !(t > 0.0 && t.is_finite()) {
            return Err(Failure::input(format!(
                "--target {t}: expected a positive accuracy"
            )));
        }
    }
    let finest = accuracy::level_config(&case.integration, a.levels - 1);
    check_integration(&finest, case.blades()).map_err(|(k, m)| {
        Failure::input(format!(
            "--levels {}: the finest level's {k} is out of range: {m}",
            a.levels
        ))
    })?;
    let workers = a.workers.unwrap_or_else(report::cores);
    let setup = ShootingSetup {
        theory: match a.theory {
            TheoryArg::Fast => Theory::Fast,
            TheoryArg::Classical => Theory::Classical,
        },
        integration: case.integration,
        newton: case.newton,
    };
    let pb = scaling::progress(a.levels as u64, a.quiet);
    let rep = with_system!(case, sys => {
        let mut farm: Box<dyn Farm + '_> = if workers == 0 {
            Box::new(SequentialFarm::new(sys))
        } else {
            let opts = farm_opts(workers);
            Box::new(
                floquet_farm::ShmFarm::for_system(&opts, &text, sys, &finest)
                    .map_err(|m| Failure { code: if m == floquet_farm::INTERRUPTED { 130 } else { 1 }, message: format!("worker farm: {m}") })?,
            )
        };
        accuracy::run(sys, farm.as_mut(), &setup, a.levels, a.target, &mut |l| {
            pb.set_message(l.to_string());
            pb.inc(1);
        })
        .map_err(run_failure)?
    });
    pb.finish_and_clear();
    outln!(
        "integration accuracy — {}; {} theory, {}",
        facts_line(&case_facts(&case)),
        rep.theory,
        rep.method
    );
    out!("{}", accuracy::human(&rep, case.kind == "rotor"));
    if let Some(path) = &a.json {
        write_json(path, &rep)?;
    }
    Ok(())
}

fn run_scale(a: ScaleArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    check_outputs(
        a.case.as_deref(),
        &[
            ("--json", a.json.as_ref()),
            ("--csv", a.csv.as_ref()),
            ("--plot", a.plot.as_ref()),
        ],
    )?;
    if a.workers.is_empty()
        || a.workers
            .iter()
            .any(|&w| w == 0 || w > floquet_farm::messages::MAX_WORKERS)
    {
        return Err(Failure::input(
            "--workers: expected a list of worker counts from 1 to 64",
        ));
    }
    if a.repeats == 0 {
        return Err(Failure::input("--repeats: expected at least 1"));
    }
    let (case, text) = load_with_steps(a.case.as_deref(), a.steps_per_rev)?;
    check_size(&case, a.allow_large)?;
    let theory = match a.theory {
        TheoryArg::Fast => Theory::Fast,
        TheoryArg::Classical => Theory::Classical,
    };
    let setup = bench_setup(&case, theory);
    let facts = case_facts(&case);
    let cores = report::cores();
    let mut ws = a.workers.clone();
    if !ws.contains(&1) {
        ws.insert(0, 1); // S_p needs t_1
    }
    ws.sort_unstable();
    ws.dedup();
    let pb = scaling::progress(((ws.len() + 1) * a.repeats) as u64, a.quiet);
    let mut seq = Vec::new();
    for _ in 0..a.repeats {
        pb.set_message("in-process");
        seq.push(scaling::timed_run(&case, &text, &setup, None).map_err(run_failure)?);
        pb.inc(1);
    }
    let mut raw = Vec::new();
    for &p in &ws {
        let mut runs = Vec::new();
        for _ in 0..a.repeats {
            pb.set_message(format!("{p} workers"));
            runs.push(
                scaling::timed_run(&case, &text, &setup, Some(&farm_opts(p)))
                    .map_err(run_failure)?,
            );
            pb.inc(1);
        }
        raw.push((p, runs));
    }
    pb.finish_and_clear();
    let med = |v: &[scaling::Timed], f: fn(&scaling::Timed) -> f64| {
        scaling::median(&v.iter().map(f).collect::<Vec<_>>())
    };
    let t1 = med(&raw[0].1, |t| t.wall_s);
    let points: Vec<scaling::ScalePoint> = raw
        .iter()
        .map(|(p, runs)| {
            let tp = med(runs, |t| t.wall_s);
            let sp = t1 / tp;
            scaling::ScalePoint {
                workers: *p,
                t_p: tp,
                t_min: runs.iter().map(|t| t.wall_s).fold(f64::INFINITY, f64::min),
                t_max: runs.iter().map(|t| t.wall_s).fold(0.0, f64::max),
                speedup: sp,
                efficiency: sp / *p as f64,
                serial_fraction: scaling::serial_fraction(sp, *p),
                oversubscribed: *p > cores,
                integrate_s: med(runs, |t| t.integrate_s),
                serial_s: med(runs, |t| t.serial_s),
                ipc_s: med(runs, |t| t.ipc_s),
            }
        })
        .collect();
    let fit = scaling::fit(&points);
    let t_seq = med(&seq, |t| t.wall_s);
    outln!(
        "processor scaling, {} theory — {}",
        theory.name(),
        facts_line(&facts)
    );
    outln!(
        "in-process sequential: {t_seq:.3} s (median of {}; worker runs exclude the farm's start-up)",
        a.repeats
    );
    outln!(
        "{:>4} {:>10} {:>22} {:>8} {:>8} {:>8} {:>10} {:>10} {:>9}",
        "p",
        "t_p s",
        "[min, max]",
        "S_p",
        "E_p",
        "f",
        "integr. s",
        "serial s",
        "IPC s"
    );
    for p in &points {
        outln!(
            "{:>4} {:>10.4} {:>22} {:>8.3} {:>8.3} {:>8} {:>10.4} {:>10.4} {:>9.4}{}",
            p.workers,
            p.t_p,
            format!("[{:.4}, {:.4}]", p.t_min, p.t_max),
            p.speedup,
            p.efficiency,
            p.serial_fraction.map_or("-".into(), |f| format!("{f:.4}")),
            p.integrate_s,
            p.serial_s,
            p.ipc_s,
            if p.oversubscribed {
                "  (oversubscribed)"
            } else {
                ""
            }
        );
    }
    outln!(
        "fit t_p = t1s + t1p/p (Eq. 39): t1s = {:.4} s, t1p = {:.4} s, f = {:.4} (Eq. 40), slope of 1/E_p = {:.4} (Eq. 45), rms residual {:.2e} s",
        fit.t1s, fit.t1p, fit.serial_fraction, fit.inv_efficiency_slope, fit.residual_rms
    );
    outln!(
        "measured serial share at p = 1: {:.4}",
        fit.measured_serial_fraction
    );
    if let Some(path) = &a.json {
        write_json(
            path,
            &serde_json::json!({
                "facts": facts, "cores": cores, "theory": theory.name(), "repeats": a.repeats,
                "in_process": {"t": t_seq, "runs": seq},
                "points": points, "fit": fit,
                "runs": raw.iter().map(|(p, r)| serde_json::json!({"workers": p, "runs": r})).collect::<Vec<_>>(),
            }),
        )?;
    }
    if let Some(path) = &a.csv {
        let mut t = String::from(
            "workers,t_p,t_min,t_max,speedup,efficiency,serial_fraction,oversubscribed\n",
        );
        for p in &points {
            t += &format!(
                "{},{},{},{},{},{},{},{}\n",
                p.workers,
                p.t_p,
                p.t_min,
                p.t_max,
                p.speedup,
                p.efficiency,
                p.serial_fraction.map_or(String::new(), |f| f.to_string()),
                p.oversubscribed
            );
        }
        output::write(path, t.as_bytes()).map_err(run_failure)?;
    }
    if let Some(path) = &a.plot {
        let svg = scaling::plot_scaling(&points, &fit, &case.name)
            .map_err(|m| run_failure(format!("{}: {m}", path.display())))?;
        output::write(path, svg.as_bytes()).map_err(run_failure)?;
    }
    Ok(())
}

fn run_compare(a: CompareArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    check_outputs(a.case.as_deref(), &[("--json", a.json.as_ref())])?;
    let (case, text) = load_with_steps(a.case.as_deref(), a.steps_per_rev)?;
    check_size(&case, a.allow_large)?;
    if a.workers == Some(0) {
        return Err(Failure::input(
            "--workers 0: compare's parallel analyses need at least 1 worker (its sequential \
             ones already run in-process)",
        ));
    }
    let workers = a.workers.unwrap_or_else(report::cores);
    let facts = case_facts(&case);
    let pb = scaling::progress(4, a.quiet);
    let mut rows = Vec::new();
    for (name, theory, w) in [
        ("sequential classical", Theory::Classical, 0),
        ("sequential fast", Theory::Fast, 0),
        ("parallel classical", Theory::Classical, workers),
        ("parallel fast", Theory::Fast, workers),
    ] {
        pb.set_message(name);
        let setup = bench_setup(&case, theory);
        let farm = (w > 0).then(|| farm_opts(w));
        let t = scaling::timed_run(&case, &text, &setup, farm.as_ref()).map_err(run_failure)?;
        pb.inc(1);
        rows.push((name, theory, w, t));
    }
    pb.finish_and_clear();
    outln!(
        "four analyses (the paper's Table 1) — {}",
        facts_line(&facts)
    );
    outln!(
        "{:<22} {:>7} {:>9} {:>5} {:>8} {:>12} {:>11} {:>10} {:>11} {:>10}",
        "analysis",
        "workers",
        "wall s",
        "its",
        "integr.",
        "cond(Φ)",
        "mode cond",
        "residual",
        "lag-r cond",
        "residual"
    );
    let opt = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |x| format!("{x:.p$e}"));
    for (name, _, w, t) in &rows {
        outln!(
            "{:<22} {:>7} {:>9.4} {:>5} {:>8} {:>12.5e} {:>11.5} {:>10.2e} {:>11} {:>10}",
            name,
            w,
            t.wall_s,
            t.iterations,
            t.integrations,
            t.jacobian_condition,
            t.mode_condition,
            t.mode_residual,
            t.lag_regressive_condition
                .map_or("-".into(), |c| format!("{c:.5}")),
            opt(t.lag_regressive_residual, 2)
        );
    }
    let w = |i: usize| rows[i].3.wall_s;
    let ratios = serde_json::json!({
        "classical_over_fast_sequential": w(0) / w(1),
        "classical_over_fast_parallel": w(2) / w(3),
        "sequential_over_parallel_fast": w(1) / w(3),
    });
    outln!(
        "classical/fast: {:.2} sequential, {:.2} parallel (Q = {}); sequential/parallel (fast): {:.2}",
        w(0) / w(1),
        w(2) / w(3),
        case.blades(),
        w(1) / w(3)
    );
    if let Some(path) = &a.json {
        let analyses: Vec<serde_json::Value> = rows
            .iter()
            .map(|(name, th, w, t)| {
                serde_json::json!({
                    "name": name, "theory": th.name(), "workers": w, "wall_s": t.wall_s,
                    "iterations": t.iterations, "integrations": t.integrations,
                    "jacobian_condition": t.jacobian_condition, "mode_condition": t.mode_condition,
                    "mode_residual": t.mode_residual,
                    "lag_regressive_condition": t.lag_regressive_condition,
                    "lag_regressive_residual": t.lag_regressive_residual,
                })
            })
            .collect();
        write_json(
            path,
            &serde_json::json!({"facts": facts, "analyses": analyses, "ratios": ratios}),
        )?;
    }
    Ok(())
}

fn run_orders(a: OrdersArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    check_outputs(
        None,
        &[("--json", a.json.as_ref()), ("--plot", a.plot.as_ref())],
    )?;
    if a.blades == 0 || a.elements.contains(&0) || a.elements.is_empty() || a.harmonics.is_empty() {
        return Err(Failure::input(
            "orders: --blades and --elements must be positive, with at least one --harmonics",
        ));
    }
    let workers = a.workers.unwrap_or_else(report::cores).max(1);
    let mut combos = Vec::new();
    for &e in &a.elements {
        for &h in &a.harmonics {
            combos.push((e, h));
        }
    }
    let runs_per = if a.parallel_only { 1 } else { 2 };
    let pb = scaling::progress((combos.len() * runs_per) as u64, a.quiet);
    let mut rows = Vec::new();
    for (e, h) in combos {
        let text = format!(
            "kind = \"rotor\"\nname = \"orders-q{q}-e{e}-h{h}\"\ndefaults = \"paper-baseline\"\n[rotor]\nblades = {q}\nelements = {e}\nwake_harmonics = {h}\n[integration]\nmethod = \"rk4\"\nsteps_per_rev = {s}\n",
            q = a.blades,
            s = a.steps_per_rev
        );
        let case = parse_case(&text, "orders").map_err(|x| Failure::input(x.to_string()))?;
        let setup = bench_setup(&case, Theory::Fast);
        let m = case.states() + case.controls();
        pb.set_message(format!("M = {m}"));
        let seq = if a.parallel_only {
            None
        } else {
            let t = scaling::timed_run(&case, &text, &setup, None).map_err(run_failure)?;
            pb.inc(1);
            Some(t)
        };
        let par = scaling::timed_run(&case, &text, &setup, Some(&farm_opts(workers)))
            .map_err(run_failure)?;
        pb.inc(1);
        rows.push((m, e, h, seq, par));
    }
    pb.finish_and_clear();
    rows.sort_by_key(|r| r.0);
    outln!(
        "run time against order (Q = {}, fast theory, rk4 {} steps/rev, {} workers; {} cores)",
        a.blades,
        a.steps_per_rev,
        workers,
        report::cores()
    );
    outln!(
        "{:>6} {:>4} {:>4} {:>14} {:>14}",
        "M",
        "E",
        "Mh",
        "sequential s",
        "parallel s"
    );
    for (m, e, h, s, p) in &rows {
        outln!(
            "{:>6} {:>4} {:>4} {:>14} {:>14.4}",
            m,
            e,
            h,
            s.as_ref()
                .map_or("-".into(), |t| format!("{:.4}", t.wall_s)),
            p.wall_s
        );
    }
    let exponent = |pts: &[(f64, f64)]| {
        (pts.len() >= 2).then(|| {
            let x: Vec<f64> = pts.iter().map(|p| p.0.ln()).collect();
            let y: Vec<f64> = pts.iter().map(|p| p.1.ln()).collect();
            scaling::linear_fit(&x, &y).1
        })
    };
    let seq_pts: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| r.3.as_ref().map(|t| (r.0 as f64, t.wall_s)))
        .collect();
    let par_pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.0 as f64, r.4.wall_s)).collect();
    let (es, ep) = (exponent(&seq_pts), exponent(&par_pts));
    outln!(
        "fitted growth t ∝ M^b: sequential b = {}, parallel b = {} (the paper: ≈ 2.4 for its sequential code)",
        es.map_or("-".into(), |b| format!("{b:.2}")),
        ep.map_or("-".into(), |b| format!("{b:.2}"))
    );
    if let Some(path) = &a.json {
        let pts: Vec<serde_json::Value> = rows
            .iter()
            .map(|(m, e, h, s, p)| {
                serde_json::json!({"order": m, "elements": e, "wake_harmonics": h,
                    "sequential_s": s.as_ref().map(|t| t.wall_s), "parallel_s": p.wall_s,
                    "iterations": p.iterations})
            })
            .collect();
        write_json(
            path,
            &serde_json::json!({"blades": a.blades, "workers": workers, "cores": report::cores(),
                "steps_per_rev": a.steps_per_rev, "points": pts,
                "exponent": {"sequential": es, "parallel": ep}}),
        )?;
    }
    if let Some(path) = &a.plot {
        let svg = scaling::plot_orders(
            &seq_pts,
            &par_pts,
            &format!("run time against order (Q = {})", a.blades),
        )
        .map_err(|m| run_failure(format!("{}: {m}", path.display())))?;
        output::write(path, svg.as_bytes()).map_err(run_failure)?;
    }
    Ok(())
}

fn run_info(i: InfoArgs) -> Result<(), Failure> {
    let (case, _) = load_case(i.case.as_deref())?;
    let (names, outputs, controls) = with_system!(case, sys => (sys.state_names(), sys.trim_integrand_names(), sys.control_names()));
    let sym = case.symmetry();
    let nb = sym.states_per_blade();
    let info = serde_json::json!({
        "case": case.name,
        "kind": case.kind,
        "states": case.states(),
        "controls": case.controls(),
        "order": case.states() + case.controls(),
        "blades": sym.blades(),
        "blade_states": nb,
        "wake_states": sym.shared_states(),
        "first_blade_state_names": names[..nb].to_vec(),
        "shared_state_names": names[sym.blades() * nb..].to_vec(),
        "control_names": controls,
        "trim_outputs": outputs,
        "integration": {
            "method": case.integration.method.name(),
            "steps_per_rev": case.integration.steps_per_rev,
        },
    });
    if i.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&info).expect("serializes")
        );
    } else {
        outln!("case          {} ({})", case.name, case.kind);
        outln!(
            "order         M = N + c = {} + {} = {}",
            case.states(),
            case.controls(),
            case.states() + case.controls()
        );
        outln!(
            "layout        {} blades × {} states, then {} shared (wake) states",
            sym.blades(),
            nb,
            sym.shared_states()
        );
        outln!("blade 1       {}", names[..nb].join(", "));
        if sym.shared_states() > 0 {
            let shared = &names[sym.blades() * nb..];
            let shown: Vec<&str> = shared.iter().take(12).map(|s| s.as_str()).collect();
            let more = if shared.len() > 12 {
                format!(", … ({} in all)", shared.len())
            } else {
                String::new()
            };
            outln!("shared        {}{more}", shown.join(", "));
        }
        if !controls.is_empty() {
            outln!("controls      {}", controls.join(", "));
        }
    }
    Ok(())
}

fn run_bench_ipc(b: BenchIpcArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    check_outputs(None, &[("--json", b.json.as_ref())])?;
    if b.workers == 0 || b.workers > floquet_farm::messages::MAX_WORKERS || b.repeats == 0 {
        return Err(Failure::input(
            "bench-ipc: --workers must be 1..=64 and --repeats at least 1",
        ));
    }
    if b.orders.iter().any(|&m| !(4..=20_000).contains(&m)) {
        return Err(Failure::input("bench-ipc: --orders must lie in 4..=20000"));
    }
    let r = bench::bench_ipc(&b.orders, b.workers, b.repeats).map_err(|m| Failure {
        code: 1,
        message: format!("bench-ipc: {m}"),
    })?;
    out!("{}", bench::render(&r));
    if let Some(p) = b.json {
        write_json(&p, &r)?;
    }
    Ok(())
}

fn run_worker(w: floquet_worker::WorkerArgs) -> Result<(), Failure> {
    w.set_log_level();
    let opts = w.options().map_err(Failure::input)?;
    match floquet_worker::run(&opts) {
        Ok(floquet_worker::Ending::Finished) => Ok(()),
        Ok(floquet_worker::Ending::Interrupted) => Err(Failure {
            code: 130,
            message: "worker: interrupted".into(),
        }),
        Err(e) => Err(Failure {
            code: 1,
            message: format!("worker: {e}"),
        }),
    }
}

/// Reads CASE as a file if one exists there, else as a built-in name; returns the case
/// and its text (which workers receive).
fn load_case(arg: Option<&str>) -> Result<(Case, String), Failure> {
    let name = arg.unwrap_or(builtin::DEFAULT_CASE);
    let path = Path::new(name);
    if path.is_file() {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Failure::input(format!("{}: cannot read: {e}", path.display())))?;
        let case = parse_case(&text, &path.display().to_string())
            .map_err(|e| Failure::input(e.to_string()))?;
        return Ok((case, text));
    }
    if let Some(b) = builtin::find(name) {
        let case = parse_case(b.text, &format!("built-in case `{}`", b.name))
            .map_err(|e| Failure::input(e.to_string()))?;
        return Ok((case, b.text.to_string()));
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
    check_outputs(a.case.as_deref(), &[("--json", a.json.as_ref())])?;
    let (case, text) = load_with_integration(
        a.case.as_deref(),
        a.integrator,
        a.steps_per_rev,
        a.rtol,
        a.atol,
    )?;
    check_size(&case, a.allow_large)?;
    if let Some(f) = &a.farm {
        if !floquet_farm::messages::valid_farm_name(f) {
            return Err(Failure::input(format!(
                "--farm {f}: expected letters, digits and '-' (at most 64)"
            )));
        }
    }
    if a.farm.is_some() && a.workers.is_some() {
        return Err(Failure::input(
            "--workers with --farm: an attached farm has the workers that were started by hand; \
             give one of the two",
        ));
    }
    check_fixed_step(&case)?;
    iceoryx_log(a.verbose);
    let workers = a.workers.unwrap_or_else(report::cores);
    if workers > floquet_farm::messages::MAX_WORKERS {
        return Err(Failure::input(format!(
            "--workers {workers}: at most {} workers",
            floquet_farm::messages::MAX_WORKERS
        )));
    }
    let chunk_timeout = floquet_worker::timeout("--worker-timeout", a.worker_timeout, false)
        .map_err(Failure::input)?;
    let startup_timeout = floquet_worker::timeout("--startup-timeout", a.startup_timeout, false)
        .map_err(Failure::input)?;
    let farm = if workers == 0 && a.farm.is_none() {
        None
    } else {
        Some(floquet_farm::FarmOptions {
            workers,
            attach: a.farm.clone(),
            chunk_timeout,
            startup_timeout,
        })
    };
    let setup = ShootingSetup {
        theory: match a.theory {
            TheoryArg::Fast => Theory::Fast,
            TheoryArg::Classical => Theory::Classical,
        },
        integration: case.integration,
        newton: case.newton,
    };
    let progress = !a.quiet && std::io::stderr().is_terminal();
    let run = Run {
        case: &case,
        text: &text,
        setup: &setup,
        farm,
        progress,
        json: a.json.as_deref(),
        wall,
    };
    with_system!(case, sys => run.go(sys))
}

/// One `analyze` run, generic over the case's system.
struct Run<'a> {
    case: &'a Case,
    text: &'a str,
    setup: &'a ShootingSetup,
    farm: Option<floquet_farm::FarmOptions>,
    progress: bool,
    json: Option<&'a Path>,
    wall: Instant,
}

impl Run<'_> {
    fn go<S: PeriodicSystem>(&self, sys: &S) -> Result<(), Failure> {
        let mut farm: Box<dyn Farm + '_> = match &self.farm {
            None => Box::new(SequentialFarm::new(sys)),
            Some(opts) => {
                let f = floquet_farm::ShmFarm::for_system(
                    opts,
                    self.text,
                    sys,
                    &self.setup.integration,
                )
                .map_err(|m| Failure {
                    code: if m == floquet_farm::INTERRUPTED {
                        130
                    } else {
                        1
                    },
                    message: format!("worker farm: {m}"),
                })?;
                Box::new(f)
            }
        };
        let workers = farm.workers();
        out!("{}", report::header(self.case, self.setup, workers));
        let _ = std::io::stdout().flush();
        run_system(
            sys,
            self.case,
            self.setup,
            farm.as_mut(),
            self.progress,
            self.json,
            self.wall,
        )
    }
}

fn run_system<S: PeriodicSystem>(
    sys: &S,
    case: &Case,
    setup: &ShootingSetup,
    farm: &mut dyn Farm,
    progress: bool,
    json: Option<&Path>,
    wall: Instant,
) -> Result<(), Failure> {
    let workers = farm.workers();
    let names = report::Names {
        states: sys.state_names(),
        controls: sys.control_names(),
        outputs: sys.trim_integrand_names(),
    };
    if progress {
        eprintln!("{}", report::ITERATION_HEADER);
    }
    let mut observer = |r: &floquet_shared::shooting::IterationRecord| {
        if progress {
            eprintln!("{}", report::iteration_line(r));
        }
    };
    let outcome = analyze(sys, farm, setup, &mut observer);
    let stats = farm.stats();
    let (rep, failure) = match outcome {
        Ok(an) => (
            report::build(
                case,
                setup,
                workers,
                &names,
                &an.trim,
                Some(&an),
                &stats,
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
                &stats,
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
            use floquet_shared::farm::FarmError;
            let code = match &e {
                ShootingError::Setup(_) => 2,
                ShootingError::Farm(FarmError::Failed(m)) if m == floquet_farm::INTERRUPTED => 130,
                ShootingError::Farm(FarmError::Failed(_)) => 1,
                _ => 4,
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
    out!("{}", report::human(&rep));
    if let Some(path) = json {
        write_json(path, &rep)?;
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
