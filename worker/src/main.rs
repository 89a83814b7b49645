//! `floquet-worker --farm NAME`: a hand-started worker that serves the next coordinator
//! run with `--farm NAME`. (`floquet worker` is the same program inside the `floquet`
//! binary, which is what a coordinator spawns.)

use clap::Parser;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "floquet-worker",
    version,
    about = "Worker process of a floquet farm"
)]
struct Cli {
    #[command(flatten)]
    args: floquet_worker::WorkerArgs,
}

fn main() -> ExitCode {
    let a = Cli::parse().args;
    a.set_log_level();
    let opts = match a.options() {
        Ok(o) => o,
        Err(m) => {
            eprintln!("floquet-worker: {m}");
            return ExitCode::from(2);
        }
    };
    match floquet_worker::run(&opts) {
        Ok(floquet_worker::Ending::Finished) => ExitCode::SUCCESS,
        Ok(floquet_worker::Ending::Interrupted) => ExitCode::from(130),
        Err(e) => {
            eprintln!("floquet-worker: {e}");
            ExitCode::from(1)
        }
    }
}
