//! `floquet`: trim and stability of Q-bladed periodic systems by fast Floquet theory.
//!
//! The library behind the `floquet` binary (`main.rs` only calls [`run`]) and the Python
//! package (`python/`, through [`api`]). The engine (`floquet-shared`) does the numerics, the farm crate the
//! transport, each subcommand lives in `commands/`, and `exit` holds the one exit-code
//! table (0 success; 1 I/O; 2 bad input; 3 not converged; 4 numerical failure; 130
//! interrupted).

/// `writeln!` to stdout; a closed or full stdout is an I/O failure (exit 1), never a panic.
macro_rules! outln {
    ($($arg:tt)*) => {
        writeln!(std::io::stdout(), $($arg)*).map_err($crate::exit::stdout_failed)?
    };
}

/// `write!` to stdout, as [`outln`].
macro_rules! out {
    ($($arg:tt)*) => {
        write!(std::io::stdout(), $($arg)*).map_err($crate::exit::stdout_failed)?
    };
}

mod accuracy;
pub mod api;
mod bench;
mod builtin;
mod commands;
mod exit;
mod export;
mod output;
mod report;
mod scaling;

use clap::{Parser, Subcommand};
use std::io::Write;
use std::process::ExitCode;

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
    Analyze(commands::analyze::AnalyzeArgs),
    /// List the built-in cases (every shipped case file) with their sizes and models.
    Cases(commands::info::CasesArgs),
    /// The state layout of a case, without running it.
    Info(commands::info::InfoArgs),
    /// Processor scaling: t_p against worker count, speedup, efficiency, serial
    /// fraction (the paper's Eqs. 36-45).
    Scale(commands::scale::ScaleArgs),
    /// The paper's four analyses side by side (its Table 1): sequential and parallel,
    /// classical and fast.
    Compare(commands::compare::CompareArgs),
    /// Run time against model order M for rotor models of growing size.
    Orders(commands::orders::OrdersArgs),
    /// Trim and stability over a range of one case key, with modes tracked from point to
    /// point and damping crossings reported.
    Sweep(commands::sweep::SweepArgs),
    /// A Campbell diagram: trim and stability over the rotor speed with the case's
    /// dimensional springs, dampers, support, flight speed and weight held, modes tracked.
    Campbell(commands::campbell::CampbellArgs),
    /// Integration accuracy: the case at two or more step densities (RK4) or tolerances
    /// (DP45, DOP853), the estimated error of every trim control and every mode's damping
    /// and frequency, and the setting a target accuracy needs.
    Accuracy(commands::accuracy::AccuracyArgs),
    /// Benchmark the farm's transport: round trips of one batch (M + 1 columns of M)
    /// against an in-process copy of the same bytes.
    BenchIpc(commands::bench_ipc::BenchIpcArgs),
    /// The farm conformance suite on a real farm (`--workers N`, or `--farm mpi` under
    /// mpirun): bit-identical results to the sequential farm for every batch shape.
    #[command(hide = true)]
    CheckFarm(commands::check_farm::CheckFarmArgs),
    /// Run a worker process of a farm (what `analyze` spawns; start by hand to attach
    /// a coordinator with `--farm NAME`).
    Worker(floquet_worker::WorkerArgs),
}

/// The `floquet` command line: parse, dispatch, and map the outcome to the exit-code table.
pub fn run() -> ExitCode {
    // A closed pipe (`floquet … | head -1`) is a write error like any other: SIGPIPE stays
    // ignored (Rust's default), every print goes through `out!`, and the run ends with
    // exit 1 and "cannot write to standard output" (the exit-code table's I/O failure),
    // not a kill by signal 141.
    let cli = Cli::parse();
    // Under `mpirun … --farm mpi` every rank runs this command line: ranks ≥ 1 serve as
    // the farm's workers (and exit when rank 0 is done); rank 0 goes on as the coordinator.
    let mpi_farm = match &cli.command {
        Command::Analyze(a) => a.farm.clone(),
        Command::Compare(a) => a.farm.clone(),
        Command::Sweep(a) => a.farm.clone(),
        Command::CheckFarm(a) => a.farm.clone(),
        _ => None,
    };
    match floquet_worker::serve_if_mpi_worker(mpi_farm.as_deref()) {
        Ok(true) => {
            floquet_farm::finalize();
            return ExitCode::SUCCESS;
        }
        Ok(false) => {}
        Err(m) => {
            eprintln!("error: {m}");
            return ExitCode::from(exit::INPUT);
        }
    }
    let result = match cli.command {
        Command::Analyze(a) => commands::analyze::run_analyze(a),
        Command::Cases(a) => commands::info::list_cases(a),
        Command::Worker(w) => commands::worker::run_worker(w),
        Command::Info(i) => commands::info::run_info(i),
        Command::Scale(a) => commands::scale::run_scale(a),
        Command::Compare(a) => commands::compare::run_compare(a),
        Command::Orders(a) => commands::orders::run_orders(a),
        Command::Sweep(a) => commands::sweep::run_sweep(a),
        Command::Campbell(a) => commands::campbell::run_campbell(a),
        Command::Accuracy(a) => commands::accuracy::run_accuracy(a),
        Command::BenchIpc(b) => commands::bench_ipc::run_bench_ipc(b),
        Command::CheckFarm(a) => commands::check_farm::run_check_farm(a),
    };
    // Buffered output reaches the stream here; a full or closed stdout fails like any write.
    let result = result.and_then(|()| std::io::stdout().flush().map_err(exit::stdout_failed));
    // On rank 0 of an MPI job this releases the workers, on every path.
    floquet_farm::finalize();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}
