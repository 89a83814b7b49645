//! `floquet worker`: a worker process of a farm.

use super::*;

pub fn run_worker(w: floquet_worker::WorkerArgs) -> Result<(), Failure> {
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
