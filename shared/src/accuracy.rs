//! How accurate the integration makes a system's answers, and what step density (RK4) or
//! tolerance (DP45, DOP853) a requested accuracy needs (`floquet accuracy` prints it).
//!
//! The case is analysed at L ≥ 2 levels: RK4 at n, 2n, 4n, … steps per rev, the adaptive
//! methods at rtol r, r/10, r/100, … (atol scaled alike). Every quantity q (each trim
//! control, each mode's damping and frequency, matched across levels by nearest EFTM
//! eigenvalue) gets differences d_k = |q_k − q_{k+1}| between neighbouring levels. The
//! finest level's error is estimated by the last difference d_{L−2} (an upper estimate
//! while the differences shrink: on the non-smooth rotor they shrink erratically, and a
//! Richardson-style reduction by the observed ratio ρ = d_{L−2}/d_{L−3} underestimated a
//! quarter of the mode errors against a DOP853 reference); a coarser level's error as its
//! distance to the finest plus the finest's error. A quantity whose differences do not
//! shrink (ρ ≥ 0.9), or whose differences sit within 10x of the Jacobian's noise floor
//! (1e-11 for finite differences, 1e-14 for exact derivatives, × the eigenvalue condition /
//! |z̄|: heavily damped modes with |z̄| ~ 1e-6),
//! is flagged and left out of the level errors and the target advice. A target is met by the coarsest level whose
//! estimate is below it, or else by extrapolating the slowest observed ρ beyond the
//! finest level (reported as such).

use crate::analysis::{analyze, AnalysisError, AnalysisOptions};
use crate::farm::Farm;
use crate::integrate::IntegrationConfig;
use crate::shooting::ShootingSetup;
use crate::shooting::{Derivatives, NoObserver};
use crate::system::PeriodicSystem;
use faer::c64;
use serde::Serialize;
use std::f64::consts::PI;
use std::time::Instant;

/// The integration settings of level k (0 = the coarsest, the case's own setting).
pub fn level_config(base: &IntegrationConfig, k: usize) -> IntegrationConfig {
    let mut c = *base;
    if base.method.is_adaptive() {
        let f = 10f64.powi(-(k as i32));
        c.rtol = base.rtol * f;
        c.atol = base.atol * f;
    } else {
        c.steps_per_rev = base.steps_per_rev << k;
    }
    c
}

/// What the level's setting is called in the output.
pub fn level_label(c: &IntegrationConfig) -> String {
    if c.method.is_adaptive() {
        format!("rtol {:.0e}", c.rtol)
    } else {
        format!("{} steps/rev", c.steps_per_rev)
    }
}

#[derive(Serialize, Clone)]
pub struct LevelResult {
    pub label: String,
    pub steps_per_rev: usize,
    pub rtol: f64,
    pub atol: f64,
    /// Steps of the final grid across the shooting interval.
    pub steps: usize,
    pub rhs_evaluations: usize,
    pub wall_s: f64,
    pub controls: Vec<f64>,
    /// Estimated error of the level: the largest over controls, dampings and frequencies.
    pub error: f64,
    #[serde(skip)]
    pub eigenvalues: Vec<c64>,
}

#[derive(Serialize)]
pub struct QuantityError {
    pub name: String,
    pub value: f64,
    /// Estimated error of the finest level's value.
    pub error: f64,
    /// Observed reduction of the difference per level (None with two levels).
    pub reduction: Option<f64>,
    /// False when the differences do not shrink between levels (ρ ≥ 0.9): the error is
    /// then only the size of the scatter, and the quantity is left out of the advice.
    pub converging: bool,
}

#[derive(Serialize)]
pub struct ModeError {
    pub label: Option<String>,
    pub damping: QuantityError,
    /// The member's own frequency in the theory's frame (nonrotating fast, rotating
    /// classical); its error holds in every frame (they differ by whole multiples).
    pub frequency: QuantityError,
    /// The physical mode's frequencies (rotating ≥ 0, nonrotating = rotating + p), null
    /// when the frames are not resolved (see the mode table).
    pub rotating_frequency: Option<f64>,
    pub nonrotating_frequency: Option<f64>,
    /// The frame-independent frequency arg z/2π of the period multiplier.
    pub period_frequency: f64,
    /// The member the table shows (one per conjugate pair).
    pub primary: bool,
}

#[derive(Serialize)]
pub struct TargetAdvice {
    pub target: f64,
    /// The setting that meets the target: steps per rev (RK4) or rtol (adaptive).
    pub steps_per_rev: Option<usize>,
    pub rtol: Option<f64>,
    /// "measured" (a level run here meets it), "extrapolated" (at most 3 levels beyond the
    /// finest, from the observed reduction per level), "not converging" or "out of reach".
    pub basis: String,
}

#[derive(Serialize)]
pub struct AccuracyReport {
    pub method: String,
    pub theory: String,
    pub levels: Vec<LevelResult>,
    pub controls: Vec<QuantityError>,
    pub modes: Vec<ModeError>,
    pub target: Option<TargetAdvice>,
}

/// A level whose analysis failed: its label ("rtol 1e-8", "720 steps/rev") and why.
#[derive(Debug)]
pub struct LevelError {
    pub level: String,
    pub error: AnalysisError,
}

impl std::fmt::Display for LevelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.level, self.error)
    }
}

impl std::error::Error for LevelError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

/// Runs the levels on one farm and estimates the errors. `progress` sees each level.
pub fn run<S: PeriodicSystem>(
    sys: &S,
    farm: &mut dyn Farm,
    setup: &ShootingSetup,
    levels: usize,
    target: Option<f64>,
    progress: &mut dyn FnMut(&str),
) -> Result<AccuracyReport, LevelError> {
    let mut runs = Vec::new();
    let mut finest_modes = Vec::new();
    let mut order = 1;
    let mut exact = false;
    for k in 0..levels {
        let ic = level_config(&setup.integration, k);
        let label = level_label(&ic);
        progress(&label);
        let st = ShootingSetup {
            integration: ic,
            ..*setup
        };
        let t0 = Instant::now();
        let options = AnalysisOptions {
            setup: st,
            start: None,
            ..Default::default()
        };
        let an = analyze(sys, farm, &options, &mut NoObserver).map_err(|error| LevelError {
            level: label.clone(),
            error,
        })?;
        order = an.order;
        exact = an.trim.derivatives == Derivatives::Exact;
        runs.push(LevelResult {
            label,
            steps_per_rev: ic.steps_per_rev,
            rtol: ic.rtol,
            atol: ic.atol,
            steps: an.trim.grid_steps,
            rhs_evaluations: an.trim.rhs_evaluations,
            wall_s: t0.elapsed().as_secs_f64(),
            controls: an.trim.controls().to_vec(),
            error: f64::NAN,
            eigenvalues: an.modes.iter().map(|m| m.eigenvalue).collect(),
        });
        finest_modes = an
            .modes
            .iter()
            .zip(&an.labels)
            .map(|(m, l)| {
                (
                    m.eigenvalue,
                    m.damping,
                    m.frequency,
                    l.clone(),
                    m.condition,
                    (m.frame_frequency, m.period_frequency, m.primary),
                )
            })
            .collect();
    }
    let q = order as f64;
    let l = runs.len();
    let names = sys.control_names();
    let nc_all = names.len();
    let series = level_series(&runs, nc_all, q);
    let mut estimates: Vec<(f64, Option<f64>)> = series.iter().map(|s| finest_error(s)).collect();
    // The noise floor of a mode: the central-difference Jacobian carries round-off of about
    // 1e-16/1e-5 = 1e-11, the exact one (variational equations) the integration's own
    // round-off, about 1e-14 (fast and classical multipliers agree to 2e-15-4e-15 on
    // hill-ring-q3 at rtol ≤ 1e-12); the eigenvalue condition number amplifies it, and
    // damping and frequency see it relative to |z̄|. Differences within 10x of it are not
    // integration error and cannot shrink.
    let jacobian_noise = if exact { 1e-14 } else { 1e-11 };
    for (m, (z, _, _, _, cond, _)) in finest_modes.iter().enumerate() {
        let floor = q / (2.0 * PI) * jacobian_noise * cond.max(1.0) / z.norm().max(1e-300);
        for e in &mut estimates[nc_all + 2 * m..nc_all + 2 * m + 2] {
            if e.0 <= 10.0 * floor {
                e.1 = Some(f64::INFINITY);
            }
        }
    }
    let converging = |e: &(f64, Option<f64>)| e.1.is_none_or(|r| r < 0.9);
    for (k, run) in runs.iter_mut().enumerate() {
        run.error = series
            .iter()
            .zip(&estimates)
            .filter(|(_, e)| converging(e))
            .map(|(s, (e, _))| (s[k] - s[l - 1]).abs() + e)
            .fold(0.0, f64::max);
    }
    let quantity = |i: usize, name: String, value: f64| QuantityError {
        name,
        value,
        error: estimates[i].0,
        reduction: estimates[i].1,
        converging: converging(&estimates[i]),
    };
    let nc = names.len();
    let controls = names
        .iter()
        .enumerate()
        .map(|(i, n)| quantity(i, n.clone(), runs[l - 1].controls[i]))
        .collect();
    let modes = finest_modes
        .iter()
        .enumerate()
        .map(|(m, (_, d, f, label, _, (ff, pf, primary)))| ModeError {
            label: label.clone(),
            damping: quantity(nc + 2 * m, "damping".into(), *d),
            frequency: quantity(nc + 2 * m + 1, "frequency".into(), *f),
            rotating_frequency: (!ff.nominal).then_some(ff.rotating),
            nonrotating_frequency: (!ff.nominal).then_some(ff.nonrotating),
            period_frequency: *pf,
            primary: *primary,
        })
        .collect();
    let target = target.map(|t| advise(&setup.integration, &runs, &estimates, t));
    Ok(AccuracyReport {
        method: setup.integration.method.name().to_string(),
        theory: setup.theory.name().to_string(),
        levels: runs,
        controls,
        modes,
        target,
    })
}

/// Every quantity's values over the levels: the controls, then damping and frequency per
/// mode of the finest level (Eq. 15 with 2π/T = `q` per rev), matched by nearest
/// eigenvalue.
fn level_series(runs: &[LevelResult], controls: usize, q: f64) -> Vec<Vec<f64>> {
    // Quantity histories over levels: controls, then damping and frequency per mode of
    // the finest level, matched by nearest eigenvalue.
    let mut series: Vec<Vec<f64>> = (0..controls)
        .map(|i| runs.iter().map(|r| r.controls[i]).collect())
        .collect();
    let finest = &runs[runs.len() - 1].eigenvalues;
    let matched: Vec<Vec<c64>> = runs
        .iter()
        .map(|r| match_to(finest, &r.eigenvalues))
        .collect();
    for (m, _) in finest.iter().enumerate() {
        // Damping (Q/2π) ln|z̄|; frequency (Q/2π) arg z̄, unwrapped relative to the finest.
        let zf = finest[m];
        series.push(
            matched
                .iter()
                .map(|z| q / (2.0 * PI) * z[m].norm().ln())
                .collect(),
        );
        series.push(
            matched
                .iter()
                .map(|z| q / (2.0 * PI) * (zf.arg() + (z[m] / zf).arg()))
                .collect(),
        );
    }
    series
}

/// For each of `targets`, the member of `pool` nearest to it (greedy, closest pairs first,
/// each member used once).
fn match_to(targets: &[c64], pool: &[c64]) -> Vec<c64> {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, a) in targets.iter().enumerate() {
        for (j, b) in pool.iter().enumerate() {
            pairs.push(((a - b).norm(), i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = targets.to_vec();
    let (mut ut, mut up) = (vec![false; targets.len()], vec![false; pool.len()]);
    for (_, i, j) in pairs {
        if !ut[i] && !up[j] {
            ut[i] = true;
            up[j] = true;
            out[i] = pool[j];
        }
    }
    out
}

/// The finest value's error estimate (the last difference) and the observed reduction
/// per level. Differences at round-off (below 1e-14 of the value) count as converged.
fn finest_error(s: &[f64]) -> (f64, Option<f64>) {
    let l = s.len();
    let last = (s[l - 1] - s[l - 2]).abs();
    if l < 3 {
        return (last, None);
    }
    let prev = (s[l - 2] - s[l - 3]).abs();
    let floor = 1e-14 * s[l - 1].abs().max(1e-300);
    let rho = if last <= floor {
        0.0
    } else if prev > 0.0 {
        last / prev
    } else {
        1.0
    };
    (last, Some(rho))
}

fn advise(
    base: &IntegrationConfig,
    runs: &[LevelResult],
    estimates: &[(f64, Option<f64>)],
    target: f64,
) -> TargetAdvice {
    let setting = |k: f64| -> (Option<usize>, Option<f64>) {
        if base.method.is_adaptive() {
            (None, Some(base.rtol * 10f64.powf(-k)))
        } else {
            let n = (base.steps_per_rev as f64 * 2f64.powf(k)).ceil() as usize;
            (Some(n), None)
        }
    };
    if let Some(k) = runs.iter().position(|r| r.error <= target) {
        let (steps_per_rev, rtol) = setting(k as f64);
        return TargetAdvice {
            target,
            steps_per_rev: steps_per_rev.map(|_| runs[k].steps_per_rev),
            rtol: rtol.map(|_| runs[k].rtol),
            basis: "measured".into(),
        };
    }
    // Beyond the finest level: the slowest observed reduction of any quantity.
    let finest_err = runs.last().map_or(f64::NAN, |r| r.error);
    let rho = estimates
        .iter()
        .filter(|(e, r)| *e > target && r.is_none_or(|r| r < 0.9))
        .filter_map(|(_, r)| *r)
        .fold(0.0, f64::max);
    if !(rho > 0.0 && rho < 0.9 && finest_err.is_finite()) {
        return TargetAdvice {
            target,
            steps_per_rev: None,
            rtol: None,
            basis: "not converging".into(),
        };
    }
    let extra = ((target / finest_err).ln() / rho.ln()).ceil().max(1.0);
    if extra > 3.0 {
        return TargetAdvice {
            target,
            steps_per_rev: None,
            rtol: None,
            basis: format!(
                "out of reach: {extra} more levels at the observed reduction {rho:.2} per level"
            ),
        };
    }
    let (steps_per_rev, rtol) = setting((runs.len() - 1) as f64 + extra);
    TargetAdvice {
        target,
        steps_per_rev,
        rtol,
        basis: "extrapolated".into(),
    }
}
