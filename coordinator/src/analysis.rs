//! One trim-and-stability analysis: shooting through a farm, then the EFTM eigenanalysis.
//! Generic over the system; knows nothing about where columns are integrated.

use floquet_shared::farm::Farm;
use floquet_shared::shooting::{
    solve_trim, IterationRecord, ShootingError, ShootingSetup, TrimSolution,
};
use floquet_shared::stability::{condition_number, trim_modes, Mode};
use floquet_shared::system::PeriodicSystem;
use std::time::Instant;

/// What an analysis produced.
pub struct Analysis {
    pub trim: TrimSolution,
    pub modes: Vec<Mode>,
    /// The system's name for each mode, where it can tell.
    pub labels: Vec<Option<String>>,
    /// Eq. (32) on the Newton Jacobian as integrated, and after the equilibration the
    /// Newton solve uses.
    pub jacobian_condition: f64,
    pub scaled_jacobian_condition: f64,
    /// Symmetry order used in Eq. (15): Q for fast, 1 for classical.
    pub order: usize,
    pub stability_s: f64,
}

pub enum AnalysisError {
    Shooting(ShootingError),
    Eigen(String),
}

pub fn analyze<S: PeriodicSystem>(
    system: &S,
    farm: &mut dyn Farm,
    setup: &ShootingSetup,
    observer: &mut dyn FnMut(&IterationRecord),
) -> Result<Analysis, AnalysisError> {
    let trim = solve_trim(system, farm, setup, system.initial_guess(), observer)
        .map_err(AnalysisError::Shooting)?;
    let ts = Instant::now();
    let (modes, order) = trim_modes(system, &trim).map_err(AnalysisError::Eigen)?;
    let labels = modes
        .iter()
        .map(|m| system.mode_label(&m.vector, Some(m.phase_index), m.rotating_frequency))
        .collect();
    let jacobian_condition = condition_number(trim.jacobian.as_ref());
    let scaled_jacobian_condition = condition_number(trim.scaled_jacobian().as_ref());
    let stability_s = ts.elapsed().as_secs_f64();
    Ok(Analysis {
        trim,
        modes,
        labels,
        jacobian_condition,
        scaled_jacobian_condition,
        order,
        stability_s,
    })
}
