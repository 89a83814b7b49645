//! One trim-and-stability analysis, the engine's front door: shooting through a farm
//! (Eqs. 23-31), then the EFTM eigenanalysis of the converged cycle (Eqs. 15, 32-35), with
//! the system's mode labels and the reliability figures of what is reported.
//!
//! ```no_run
//! use floquet_shared::analysis::{analyze, AnalysisOptions};
//! use floquet_shared::farm::SequentialFarm;
//! # fn run<S: floquet_shared::system::PeriodicSystem>(system: &S) {
//! let mut farm = SequentialFarm::new(system);
//! let result = analyze(system, &mut farm, &AnalysisOptions::default(), &mut |_: &_| {
//!     std::ops::ControlFlow::Continue(())
//! });
//! # }
//! ```

use crate::farm::{check_stop, Farm};
use crate::shooting::{solve_trim_keeping, Observer, ShootingError, ShootingSetup, TrimSolution};
use crate::stability::{
    condition_number, krylov_trim_modes, trim_modes, KrylovSummary, Mode, ModeMethod,
    StabilityError,
};
use crate::system::PeriodicSystem;
use std::time::Instant;

/// What to analyze: the shooting setup and, optionally, a start other than the system's
/// own initial guess (a sweep's previous trim, say).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AnalysisOptions {
    pub setup: ShootingSetup,
    /// (x(0), c) to start Newton from; None = `PeriodicSystem::initial_guess`.
    pub start: Option<(Vec<f64>, Vec<f64>)>,
    /// Every mode (dense) or the least damped few (Krylov).
    pub modes: ModeMethod,
}

/// Where an analysis's time went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AnalysisTiming {
    /// Inside `Farm::integrate`: the trim's columns and the Krylov modes' directions.
    pub integrate_s: f64,
    /// The rest of the Newton loop (grid selection, Jacobian assembly, LU).
    pub serial_s: f64,
    /// EFTM, eigenpairs, labels and condition numbers.
    pub stability_s: f64,
    /// The whole call.
    pub total_s: f64,
}

/// A converged trim and its modes.
#[derive(Clone, Debug)]
pub struct Analysis {
    pub trim: TrimSolution,
    /// Least damped first.
    pub modes: Vec<Mode>,
    /// The system's name for each mode, where it can tell (`PeriodicSystem::mode_label`).
    pub labels: Vec<Option<String>>,
    /// Eq. (32) on the Newton Jacobian as integrated, and after the equilibration the
    /// Newton solve uses.
    pub jacobian_condition: f64,
    pub scaled_jacobian_condition: f64,
    /// Symmetry order used in Eq. (15): Q for fast, 1 for classical.
    pub order: usize,
    /// How the modes were computed, and with Krylov what it did and supports.
    pub mode_method: ModeMethod,
    pub krylov: Option<KrylovSummary>,
    pub timing: AnalysisTiming,
}

/// Why an analysis produced no modes.
#[derive(Debug)]
#[non_exhaustive]
pub enum AnalysisError {
    /// The trim failed; a `NotConverged` error carries the last iterate and its history.
    Shooting(ShootingError),
    /// The trim converged but its modes could not be computed.
    Stability {
        error: StabilityError,
        trim: Box<TrimSolution>,
    },
}

impl std::fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AnalysisError::Shooting(e) => e.fmt(f),
            AnalysisError::Stability { error, .. } => error.fmt(f),
        }
    }
}

impl std::error::Error for AnalysisError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            AnalysisError::Shooting(e) => Some(e),
            AnalysisError::Stability { error, .. } => Some(error),
        }
    }
}

/// Trim, then stability: the whole analysis of `system` with its columns integrated by
/// `farm`. `observer` sees every Newton iteration and may stop the run
/// ([`crate::shooting::Observer`]).
pub fn analyze<S: PeriodicSystem>(
    system: &S,
    farm: &mut dyn Farm,
    options: &AnalysisOptions,
    observer: &mut dyn Observer,
) -> Result<Analysis, AnalysisError> {
    let t0 = Instant::now();
    let start = options
        .start
        .clone()
        .unwrap_or_else(|| system.initial_guess());
    let method = options.modes.resolve(system.states() + system.controls());
    // Krylov modes apply Φ11 by tangent directions, so the trim need not form Φ again.
    let form_phi = !matches!(method, ModeMethod::Krylov { .. });
    let mut trim = solve_trim_keeping(system, farm, &options.setup, start, observer, form_phi)
        .map_err(AnalysisError::Shooting)?;
    let stopped = |e| AnalysisError::Shooting(ShootingError::Farm(e));
    check_stop(farm).map_err(stopped)?;
    let ts = Instant::now();
    if method == ModeMethod::Dense && trim.phi.nrows() == 0 {
        crate::shooting::form_jacobian(system, farm, &mut trim).map_err(AnalysisError::Shooting)?;
    }
    let outcome = match method {
        ModeMethod::Dense | ModeMethod::Auto => {
            trim_modes(system, &trim).map(|(m, o)| (m, o, None))
        }
        ModeMethod::Krylov { wanted } => {
            krylov_trim_modes(system, &trim, farm, wanted).map(|(m, o, k)| (m, o, Some(k)))
        }
    };
    let (modes, order, krylov) = match outcome {
        Ok(v) => v,
        Err(error) => {
            return Err(AnalysisError::Stability {
                error,
                trim: Box::new(trim),
            })
        }
    };
    check_stop(farm).map_err(stopped)?;
    let labels = modes
        .iter()
        .map(|m| system.mode_label(&m.vector, Some(m.phase_index), m.frame_frequency.rotating))
        .collect();
    // Without a formed Jacobian (the Krylov solver) there is no condition number to give.
    let (jacobian_condition, scaled_jacobian_condition) = if trim.jacobian.nrows() > 0 {
        (
            condition_number(trim.jacobian.as_ref()),
            condition_number(trim.scaled_jacobian().as_ref()),
        )
    } else {
        (f64::NAN, f64::NAN)
    };
    let timing = AnalysisTiming {
        integrate_s: trim.timing.integrate_s + krylov.as_ref().map_or(0.0, |k| k.integrate_s),
        serial_s: trim.timing.serial_s,
        stability_s: ts.elapsed().as_secs_f64(),
        total_s: t0.elapsed().as_secs_f64(),
    };
    Ok(Analysis {
        trim,
        modes,
        labels,
        jacobian_condition,
        scaled_jacobian_condition,
        order,
        mode_method: method,
        krylov,
        timing,
    })
}
