//! The `floquet` subcommands, one module each, over the helpers every command shares:
//! loading a case (file or built-in name), the command line's integration overrides, the
//! checks made before anything runs, and the farm each command starts.

pub mod accuracy;
pub mod analyze;
pub mod args;
pub mod bench_ipc;
pub mod campbell;
pub mod check_farm;
pub mod compare;
pub mod info;
pub mod orders;
pub mod scale;
pub mod sweep;
pub mod worker;

pub(crate) use crate::exit::Failure;
pub(crate) use crate::{builtin, output, report, scaling};
pub(crate) use args::*;
pub(crate) use clap::ValueEnum;
pub(crate) use floquet_models::case::{check_integration, parse_case, Case};
pub(crate) use floquet_models::with_system;
pub(crate) use floquet_shared::farm::{Farm, SequentialFarm};
pub(crate) use floquet_shared::integrate::Method;
pub(crate) use floquet_shared::shooting::{ShootingSetup, Theory};
pub(crate) use floquet_shared::system::PeriodicSystem;
pub(crate) use std::io::Write;
pub(crate) use std::path::{Path, PathBuf};

#[derive(Clone, Copy, ValueEnum)]
pub enum TheoryArg {
    /// Integrate through ΔT = 2π/Q and apply the blade permutation.
    Fast,
    /// Integrate through the full period 2π.
    Classical,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum JacobianArg {
    /// A forward-difference Jacobian every Newton iteration (M + 1 columns).
    Full,
    /// Broyden rank-one updates between full Jacobians (one column per iteration).
    Broyden,
}

impl JacobianArg {
    pub fn update(self) -> floquet_shared::shooting::JacobianUpdate {
        match self {
            JacobianArg::Full => floquet_shared::shooting::JacobianUpdate::Full,
            JacobianArg::Broyden => floquet_shared::shooting::JacobianUpdate::Broyden,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SolverArg {
    /// Dense below M = 4000, Krylov from it.
    Auto,
    /// The full Jacobian, LU (M directions per Jacobian).
    Dense,
    /// Newton-Krylov: GMRES on directional derivatives, no Jacobian formed.
    Krylov,
}

impl SolverArg {
    pub fn solver(self) -> floquet_shared::shooting::Solver {
        use floquet_shared::shooting::Solver;
        match self {
            SolverArg::Auto => Solver::Auto,
            SolverArg::Dense => Solver::Dense,
            SolverArg::Krylov => Solver::Krylov,
        }
    }
}

/// `--modes K|all|auto`.
pub fn parse_modes(s: &str) -> Result<floquet_shared::stability::ModeMethod, String> {
    use floquet_shared::stability::ModeMethod;
    match s {
        "all" => Ok(ModeMethod::Dense),
        "auto" => Ok(ModeMethod::Auto),
        _ => match s.parse::<usize>() {
            Ok(k) if k >= 1 => Ok(ModeMethod::Krylov { wanted: k }),
            _ => Err(format!(
                "expected a count of modes from 1, `all` or `auto`, found `{s}`"
            )),
        },
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub enum DerivativesArg {
    /// The variational equations: exact Jacobians, M directions each.
    Exact,
    /// The paper's difference quotients (forward in Newton, central for stability).
    FiniteDifference,
}

impl DerivativesArg {
    pub fn derivatives(self) -> floquet_shared::shooting::Derivatives {
        match self {
            DerivativesArg::Exact => floquet_shared::shooting::Derivatives::Exact,
            DerivativesArg::FiniteDifference => {
                floquet_shared::shooting::Derivatives::FiniteDifference
            }
        }
    }
}

impl TheoryArg {
    pub fn theory(self) -> Theory {
        match self {
            TheoryArg::Fast => Theory::Fast,
            TheoryArg::Classical => Theory::Classical,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub enum MethodArg {
    /// Fixed-step fourth-order Runge-Kutta.
    Rk4,
    /// Adaptive Dormand-Prince 5(4).
    Dp45,
    /// Adaptive Dormand-Prince 8(5,3) (Hairer's DOP853).
    Dop853,
}

impl MethodArg {
    pub fn method(self) -> Method {
        match self {
            MethodArg::Rk4 => Method::Rk4,
            MethodArg::Dp45 => Method::Dp45,
            MethodArg::Dop853 => Method::Dop853,
        }
    }
}

pub fn iceoryx_log(verbose: bool) {
    floquet_farm::messages::set_transport_logging(verbose);
}

/// What every benchmark output names: the machine and the case's size.
pub fn case_facts(case: &Case) -> serde_json::Value {
    let (e, mh) = match &case.system {
        floquet_models::case::CaseSystem::Rotor(r) => {
            let p = r.params();
            let mh =
                (p.inflow == floquet_models::rotor::Inflow::PetersHe).then_some(p.wake_harmonics);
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

pub fn facts_line(f: &serde_json::Value) -> String {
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

/// The case's Newton settings with `--jacobian` and `--derivatives` (or their Python
/// keywords) applied.
pub fn newton_with(
    mut newton: floquet_shared::shooting::NewtonConfig,
    jacobian: Option<JacobianArg>,
    derivatives: Option<DerivativesArg>,
    solver: Option<SolverArg>,
) -> floquet_shared::shooting::NewtonConfig {
    if let Some(j) = jacobian {
        newton.jacobian = j.update();
    }
    if let Some(s) = solver {
        newton.solver = s.solver();
    }
    if let Some(d) = derivatives {
        newton.derivatives = d.derivatives();
    }
    newton
}

/// The setup of the paper's benchmark commands (`scale`, `compare`, `orders`): the case's,
/// with a full forward-difference Jacobian every Newton iteration (the paper's procedure,
/// whose M + 1 columns per iteration are what the processor scaling measures).
pub fn bench_setup(case: &Case, theory: Theory) -> ShootingSetup {
    let mut newton = case.newton;
    newton.jacobian = floquet_shared::shooting::JacobianUpdate::Full;
    newton.derivatives = floquet_shared::shooting::Derivatives::FiniteDifference;
    ShootingSetup {
        theory,
        integration: case.integration,
        newton,
    }
}

/// `--farm` of the commands that farm out whole analyses (compare, sweep): only the MPI
/// farm (hand-started shared-memory workers attach to `analyze`). Returns the worker count
/// the farm will have: the job's ranks but rank 0 under MPI, else `workers` or the cores.
pub fn farm_workers(farm: Option<&str>, workers: Option<usize>) -> Result<usize, Failure> {
    match farm {
        None => check_workers(workers.unwrap_or_else(report::cores)),
        Some(f) if f == floquet_farm::MPI_FARM_NAME => {
            if workers.is_some() {
                return Err(Failure::input(
                    "--workers with --farm mpi: the MPI farm's workers are the job's ranks but rank 0 (mpirun -n P gives P - 1); give one of the two",
                ));
            }
            let w = floquet_farm::mpi_workers().map_err(Failure::input)?;
            if w == 0 {
                return Err(Failure::input(
                    "--farm mpi needs at least 2 MPI ranks, one coordinator and a worker (mpirun -n P with P >= 2)",
                ));
            }
            Ok(w)
        }
        Some(f) => Err(Failure::input(format!(
            "--farm {f}: this command takes only `--farm mpi` (hand-started shared-memory workers attach to `floquet analyze --farm NAME`)"
        ))),
    }
}

/// A worker count the shared-memory farm can serve (iceoryx2's subscriber limit).
pub fn check_workers(workers: usize) -> Result<usize, Failure> {
    if workers > floquet_farm::messages::MAX_WORKERS {
        return Err(Failure::input(format!(
            "--workers {workers}: at most {} workers",
            floquet_farm::messages::MAX_WORKERS
        )));
    }
    Ok(workers)
}

/// The farm options of `workers` workers, on the named farm (`mpi`) when given.
pub fn farm_opts_on(workers: usize, farm: Option<&str>) -> floquet_farm::FarmOptions {
    let mut o = farm_opts(workers);
    o.attach = farm.map(String::from);
    o
}

pub fn farm_opts(workers: usize) -> floquet_farm::FarmOptions {
    floquet_farm::FarmOptions {
        workers,
        attach: None,
        worker_timeout: std::time::Duration::from_secs(3600),
        startup_timeout: std::time::Duration::from_secs(60),
        worker_exe: None,
    }
}

pub fn write_json(path: &Path, v: &impl serde::Serialize) -> Result<(), Failure> {
    let text = serde_json::to_string_pretty(v).expect("serializes");
    output::write(path, (text + "\n").as_bytes()).map_err(Failure::io)
}

/// Every output flag checked before any work: writable, not a directory or device, not
/// the case file (`case` when it names a file).
pub fn check_outputs(case: Option<&str>, outs: &[(&str, Option<&PathBuf>)]) -> Result<(), Failure> {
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
pub fn refuse_ignored_tolerances(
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
pub fn check_size(case: &Case, allow_large: bool) -> Result<(), Failure> {
    let need = case.memory_estimate();
    let available = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    let limit = available.map_or(floquet_models::case::MEMORY_LIMIT, |a| {
        floquet_models::case::MEMORY_LIMIT.min(a / 10 * 6)
    });
    if need > limit && !allow_large {
        let gb = |b: u64| b as f64 / (1u64 << 30) as f64;
        let keys = case.kind().size_keys();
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
/// A(0) = ∂F/∂x at the starting point (40 Arnoldi steps, `krylov::spectral_radius_estimate`): above RK4's stability bound (h|λ| > 2.78, the
/// real-axis limit) the run is refused; above 1 it would run, inaccurately, so a warning
/// goes to stderr. Adaptive methods choose their own steps.
pub fn check_fixed_step(case: &Case) -> Result<(), Failure> {
    /// Arnoldi steps of the spectral-radius estimate.
    const RADIUS_STEPS: usize = 40;
    if case.integration.method.is_adaptive() {
        return Ok(());
    }
    let (radius, n) = with_system!(case, sys => {
        let (x0, c0) = sys.initial_guess();
        let n = sys.states();
        // A few Arnoldi steps on A(0) applied matrix-free: the extreme eigenvalues converge
        // first, and nothing of size n² is formed (the dense spectrum took minutes at
        // n ≈ 2000).
        let r = floquet_shared::krylov::spectral_radius_estimate(n, RADIUS_STEPS, &mut |v| {
            floquet_shared::linearize::state_jacobian_times(sys, 0.0, &x0, &c0, &[v.to_vec()])
                .remove(0)
        });
        (r, n)
    });
    if !(radius.is_finite() && radius > 0.0) || n == 0 {
        return Ok(());
    }
    let spr = case.integration.steps_per_rev;
    let h = 2.0 * std::f64::consts::PI / spr as f64;
    let hl = h * radius;
    // The smallest multiple of Q with h|λ| ≤ 1.
    let q = case.symmetry().step_multiple();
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

pub fn load_with_steps(
    case: Option<&str>,
    steps: Option<usize>,
) -> Result<(Case, String), Failure> {
    load_with_integration(case, None, steps, None, None)
}

/// What `analyze` and `accuracy` do first: refuse unwritable outputs, load the case with
/// the command line's integration overrides, and check its size.
pub fn load_for_run(
    input: &CaseArgs,
    integration: &IntegrationArgs,
    outputs: &[(&str, Option<&PathBuf>)],
) -> Result<(Case, String), Failure> {
    check_outputs(input.case.as_deref(), outputs)?;
    let (case, text) = load_with_integration(
        input.case.as_deref(),
        integration.integrator,
        integration.steps_per_rev,
        integration.rtol,
        integration.atol,
    )?;
    check_size(&case, input.allow_large)?;
    Ok((case, text))
}

/// The case with the command line's integration overrides applied and checked; tolerances
/// given to a fixed-step method are refused rather than ignored.
pub fn load_with_integration(
    case: Option<&str>,
    integrator: Option<MethodArg>,
    steps: Option<usize>,
    rtol: Option<f64>,
    atol: Option<f64>,
) -> Result<(Case, String), Failure> {
    let (mut case, text) = load_case(case)?;
    apply_integration(&mut case, integrator, steps, rtol, atol)?;
    Ok((case, text))
}

/// The command line's integration overrides applied to `case` and checked; tolerances
/// given to a fixed-step method are refused rather than ignored.
pub fn apply_integration(
    case: &mut Case,
    integrator: Option<MethodArg>,
    steps: Option<usize>,
    rtol: Option<f64>,
    atol: Option<f64>,
) -> Result<(), Failure> {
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
    check_integration(&case.integration, case.symmetry().step_multiple())
        .map_err(|(k, m)| Failure::input(format!("--{}: {m}", k.replace('_', "-"))))?;
    refuse_ignored_tolerances(case, rtol, atol)
}

/// Reads CASE as a file if one exists there, else as a built-in name; returns the case
/// and its text (which workers receive).
pub fn load_case(arg: Option<&str>) -> Result<(Case, String), Failure> {
    let name = arg.unwrap_or(builtin::DEFAULT_CASE);
    let path = Path::new(name);
    if path.is_file() {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Failure::input(format!("{}: cannot read: {e}", path.display())))?;
        let case = parse_case(&text, &path.display().to_string())
            .map_err(|e| Failure::input(e.to_string()))?;
        return Ok((case, text));
    }
    // A path that exists but cannot be followed (a symlink loop, a dangling link, no
    // permission on a directory): say why, not "no such file".
    if std::fs::symlink_metadata(path).is_ok() {
        if let Err(e) = std::fs::metadata(path) {
            return Err(Failure::input(format!(
                "{}: cannot read: {e}",
                path.display()
            )));
        }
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
