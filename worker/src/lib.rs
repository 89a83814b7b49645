//! The worker side of every farm: a process that receives the case once, rebuilds its
//! system (any kind `floquet-models` reads), then integrates the column chunks the
//! coordinator assigns it and sends their results back.
//!
//! One chunk step ([`chunk`]: the layout check, the plan off the wire, the integration,
//! the result header) serves both loops: [`shm`] over iceoryx2 shared memory (a task
//! sample is a zero-copy view of the coordinator's columns, held only while integrating
//! it, and the results are written straight into a loaned result sample) and `mpi`
//! (cargo feature `mpi`) on an MPI job's worker ranks.

use floquet_farm::messages as msg;
use std::time::Duration;

mod chunk;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod shm;

pub use shm::run;

/// How a worker is run.
#[derive(Clone, Debug)]
pub struct WorkerOptions {
    pub farm: String,
    /// Exit when standard input closes (set by a coordinator that spawns its workers, so
    /// they never outlive it, even when it is killed).
    pub watch_stdin: bool,
    /// Give up when no case arrives within this time.
    pub case_timeout: Duration,
}

/// The worker's command line, shared by `floquet-worker` and `floquet worker`.
#[derive(clap::Args, Clone, Debug)]
pub struct WorkerArgs {
    /// The farm to serve (letters, digits, '-').
    #[arg(long)]
    pub farm: String,
    /// Exit when standard input closes (used by a coordinator that spawns workers).
    #[arg(long)]
    pub watch_stdin: bool,
    /// Seconds to wait for a coordinator's case.
    #[arg(long, default_value_t = 3600.0)]
    pub case_timeout: f64,
    /// iceoryx2 log messages on stderr.
    #[arg(long, short)]
    pub verbose: bool,
}

pub use floquet_models::case::compact;

/// The longest timeout any flag accepts: 30 days.
pub const MAX_TIMEOUT_S: f64 = 30.0 * 24.0 * 3600.0;

/// A timeout flag's seconds as a duration: `flag` names it in the message. Zero is allowed
/// only where `allow_zero` (give up at once).
pub fn timeout(flag: &str, seconds: f64, allow_zero: bool) -> Result<Duration, String> {
    let low_ok = if allow_zero {
        seconds >= 0.0
    } else {
        seconds > 0.0
    };
    if !(low_ok && seconds <= MAX_TIMEOUT_S) {
        let low = if allow_zero {
            "at least 0"
        } else {
            "more than 0"
        };
        return Err(format!(
            "{flag} {}: expected {low} and at most {MAX_TIMEOUT_S} seconds (30 days)",
            compact(seconds)
        ));
    }
    Ok(Duration::from_secs_f64(seconds))
}

impl WorkerArgs {
    /// The options, or a message naming the flag that is out of range.
    pub fn options(&self) -> Result<WorkerOptions, String> {
        if !msg::valid_farm_name(&self.farm) {
            return Err(format!(
                "--farm {}: expected letters, digits and '-' (at most 64)",
                self.farm
            ));
        }
        Ok(WorkerOptions {
            farm: self.farm.clone(),
            watch_stdin: self.watch_stdin,
            case_timeout: timeout("--case-timeout", self.case_timeout, true)?,
        })
    }

    /// The transport's own log level from the verbosity.
    pub fn set_log_level(&self) {
        msg::set_transport_logging(self.verbose);
    }
}

/// Why a worker stopped early.
#[derive(Debug)]
pub struct WorkerError(pub String);

impl std::fmt::Display for WorkerError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// How a worker's session ended without an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    /// The coordinator finished (or went away, or closed the worker's stdin).
    Finished,
    /// SIGINT or SIGTERM (iceoryx2's signal handling): exit 130.
    Interrupted,
}

/// Under `--farm mpi`, on a worker rank: serve the job and return true (the command then
/// exits); false on rank 0 and for every other farm.
pub fn serve_if_mpi_worker(farm: Option<&str>) -> Result<bool, String> {
    if farm != Some(floquet_farm::MPI_FARM_NAME) {
        return Ok(false);
    }
    #[cfg(feature = "mpi")]
    return mpi::serve_if_worker();
    #[cfg(not(feature = "mpi"))]
    Err(floquet_farm::no_mpi())
}
