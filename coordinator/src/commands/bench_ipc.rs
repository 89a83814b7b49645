//! `floquet bench-ipc`: the transport benchmark.

use super::*;
use crate::bench;

#[derive(clap::Args)]
pub struct BenchIpcArgs {
    /// Orders M to measure (rounded up to odd: the echo system has M = 2B + 3).
    #[arg(long, value_delimiter = ',', default_value = "101,431,2001")]
    pub orders: Vec<usize>,
    /// Worker processes.
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
    /// Timed round trips per order (the median is reported).
    #[arg(long, default_value_t = 30)]
    pub repeats: usize,
    /// Write the results as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

pub fn run_bench_ipc(b: BenchIpcArgs) -> Result<(), Failure> {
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
