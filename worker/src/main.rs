//! `floquet-worker --farm NAME`: a hand-started worker that serves the next coordinator
//! run with `--farm NAME`. (`floquet worker` is the same program inside the `floquet`
//! binary, which is what a coordinator spawns.)

use clap::Parser;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "floquet-worker",
    version,
    about = "Worker process of a floquet farm"
)]
struct Args {
    /// The farm to serve (letters, digits, '-').
    #[arg(long)]
    farm: String,
    /// Exit when standard input closes.
    #[arg(long)]
    watch_stdin: bool,
    /// Seconds to wait for a coordinator's case.
    #[arg(long, default_value_t = 3600.0)]
    case_timeout: f64,
    /// iceoryx2 log messages on stderr.
    #[arg(long, short)]
    verbose: bool,
}

fn main() -> ExitCode {
    let a = Args::parse();
    iceoryx2::prelude::set_log_level(if a.verbose {
        iceoryx2::prelude::LogLevel::Info
    } else {
        iceoryx2::prelude::LogLevel::Fatal
    });
    let opts = floquet_worker::WorkerOptions {
        farm: a.farm,
        watch_stdin: a.watch_stdin,
        case_timeout: Duration::from_secs_f64(a.case_timeout.max(0.0)),
    };
    match floquet_worker::run(&opts) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("floquet-worker: {e}");
            ExitCode::from(2)
        }
    }
}
