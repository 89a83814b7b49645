//! The farm conformance suite (`floquet_shared::testing::check_farm`, the same one the
//! in-process farms pass in `tests/contracts.rs`) run on the shared-memory farm with 1, 2
//! and 3 worker processes: bit-identical results to the sequential farm for every batch
//! shape, the same report of non-finite columns.

use floquet_farm::{FarmOptions, ShmFarm};
use floquet_models::case::parse_case;
use floquet_models::with_system;
use floquet_shared::columns::IntegrationPlan;
use floquet_shared::integrate::{Grid, Method};
use floquet_shared::system::PeriodicSystem;
use floquet_shared::testing::check_farm;
use std::time::Duration;

fn options(workers: usize) -> FarmOptions {
    FarmOptions {
        workers,
        attach: None,
        worker_timeout: Duration::from_secs(120),
        startup_timeout: Duration::from_secs(60),
        worker_exe: Some(env!("CARGO_BIN_EXE_floquet").into()),
    }
}

#[test]
fn the_shared_memory_farm_conforms() {
    for name in ["hill-ring-q3.toml", "paper-q3-e5-h1.toml"] {
        let path = format!("{}/../cases/{name}", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        let case = parse_case(&text, &path).unwrap();
        with_system!(case, sys => {
            let dt = 2.0 * std::f64::consts::PI / sys.symmetry().blades() as f64;
            let times: Vec<f64> = (0..=17).map(|i| dt * (i as f64 / 17.0).powf(1.3)).collect();
            let plans = [
                IntegrationPlan { method: Method::Rk4, grid: Grid::uniform(0.0, dt, 24) },
                IntegrationPlan { method: Method::Dop853, grid: Grid::from_times(times).unwrap() },
            ];
            for workers in [1, 2, 3] {
                let mut farm = ShmFarm::for_system(&options(workers), &text, sys, &case.integration)
                    .unwrap_or_else(|e| panic!("{name}: {e}"));
                for plan in &plans {
                    check_farm(sys, &mut farm, plan)
                        .unwrap_or_else(|v| panic!("{name}, {workers} workers: {v}"));
                }
            }
        });
    }
}
