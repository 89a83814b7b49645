//! `floquet check-farm`: the farm conformance suite (`floquet_shared::testing::check_farm`,
//! the one every farm passes) on a real farm: the shared-memory farm with `--workers N`,
//! or the MPI farm with `--farm mpi` under mpirun. Bit-identical results to the sequential
//! farm for every batch shape (tangent batches included), the same report of non-finite
//! columns, on a fixed-step and a non-uniform (adaptive-like) grid.

use super::*;
use floquet_shared::columns::IntegrationPlan;
use floquet_shared::integrate::{Grid, Method};
use floquet_shared::testing::check_farm;

#[derive(clap::Args)]
pub struct CheckFarmArgs {
    #[arg(help = CASE_HELP)]
    pub case: Option<String>,
    /// Shared-memory worker processes (default 2).
    #[arg(long)]
    pub workers: Option<usize>,
    /// `mpi`: the MPI farm (run under mpirun).
    #[arg(long, value_name = "mpi")]
    pub farm: Option<String>,
}

pub fn run_check_farm(a: CheckFarmArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    let (case, text) = load_case(a.case.as_deref())?;
    let workers = match a.farm.as_deref() {
        None => a.workers.unwrap_or(2),
        f => farm_workers(f, a.workers)?,
    };
    if workers == 0 {
        return Err(Failure::input(
            "--workers 0: check-farm checks a farm of workers",
        ));
    }
    let mut opts = farm_opts_on(workers, a.farm.as_deref());
    opts.worker_timeout = std::time::Duration::from_secs(120);
    let name = case.name.clone();
    with_system!(case, sys => {
        let dt = sys.symmetry().fast_interval();
        let times: Vec<f64> = (0..=17).map(|i| dt * (i as f64 / 17.0).powf(1.3)).collect();
        let plans = [
            IntegrationPlan { method: Method::Rk4, grid: Grid::uniform(0.0, dt, 24) },
            IntegrationPlan {
                method: Method::Dop853,
                grid: Grid::from_times(times).expect("increasing times"),
            },
        ];
        let mut farm = floquet_farm::for_system(&opts, &text, sys, &case.integration)?;
        let mut batches = 0;
        for plan in &plans {
            batches += check_farm(sys, farm.as_mut(), plan).map_err(|v| Failure {
                code: crate::exit::IO,
                message: format!("{name}: the farm does not conform: {v}"),
            })?;
        }
        outln!(
            "{name}: {batches} batches bit-identical to the sequential farm on {} ({} workers)",
            a.farm.as_deref().unwrap_or("the shared-memory farm"),
            farm.workers()
        );
        Ok(())
    })
}
