//! Adaptive step selection for a block: the grid is chosen by embedded error control on a
//! *base* column together with *probe* columns, and every column of the batches that
//! follow is then integrated on that grid.
//!
//! Why probes: the shooting Jacobian is built from differences of perturbed columns, so
//! what must be accurate is not only the base trajectory but its sensitivity. An unforced
//! linear system has the base column x ≡ 0, whose error estimate is zero whatever the
//! step; the old scheme (base column alone) took 5 steps per period there. The probe
//! columns are base + δ·w_j, and their error is controlled on the scaled difference
//! (y_j − y_0)/δ, which is the linearized response along w_j up to O(δ). The error norm of
//! a step is the largest over the base column and the probes.

use super::pair::combine;
use super::{dop853, dopri, eval, Grid, Method, NonFinite, Stages};
use crate::ode::BlockOde;

/// Why an adaptive integration failed.
#[derive(Clone, Debug, PartialEq)]
pub enum AdaptiveError {
    NonFinite(NonFinite),
    /// The step size fell below round-off relative to `t`.
    StepTooSmall {
        t: f64,
        h: f64,
    },
    /// More than the allowed number of steps.
    TooManySteps {
        t: f64,
        steps: usize,
    },
    /// The method has no error estimate (RK4).
    NotAdaptive(Method),
}

impl std::fmt::Display for AdaptiveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AdaptiveError::NonFinite(e) => write!(
                f,
                "the solution became non-finite in row {} at step {} (psi = {:.6}) of {}",
                e.row,
                e.step,
                e.t,
                if e.column == 0 {
                    "the unperturbed column".to_string()
                } else {
                    format!("probe column {} of the step selection", e.column)
                }
            ),
            AdaptiveError::StepTooSmall { t, h } => write!(
                f,
                "the step size fell to {h:.3e} at psi = {t:.6} (a singularity or a \
                 discontinuity the tolerance cannot resolve)"
            ),
            AdaptiveError::TooManySteps { t, steps } => {
                write!(f, "more than {steps} steps before psi = {t:.6}")
            }
            AdaptiveError::NotAdaptive(m) => {
                write!(f, "{} has no error estimate", m.name())
            }
        }
    }
}

impl std::error::Error for AdaptiveError {}

/// What the columns after the base column of an [`adaptive_grid`] block are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Probes {
    /// Perturbed solutions base + δ·w_j: their error is controlled on the scaled
    /// difference (y_j − y_0)/δ, the linearized response along w_j up to O(δ).
    Differences(f64),
    /// Tangent directions integrated by the variational equations beside the base
    /// column (a tangent chunk's layout): their error is controlled on themselves, the
    /// δ → 0 limit of the differences, at a tangent chunk's cost.
    Tangents,
}

/// Error-control settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
    /// First trial step.
    pub h0: f64,
    pub max_steps: usize,
}

/// A chosen grid and what choosing it cost.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveGrid {
    pub grid: Grid,
    /// Steps rejected by the error test.
    pub rejected: usize,
    /// Column right-hand-side evaluations spent (block evaluations × width).
    pub rhs_evaluations: usize,
}

/// Chooses a grid from `t0` to `t1` for the block `y0` (column-major `dim × width`):
/// column 0 is the base column, columns 1.. are probes ([`Probes`]: perturbed solutions
/// or tangent directions). A step is accepted when the error norm (Hairer-Nørsett-Wanner
/// II.4: the RMS of `err_i / (atol + rtol·max(|y_i|, |ŷ_i|))`, for DOP853 its 5(3)
/// combination) of the base column and of every probe (its scaled difference, or the
/// tangent itself) is at most 1.
#[allow(clippy::too_many_arguments)]
pub fn adaptive_grid<O: BlockOde>(
    ode: &O,
    method: Method,
    y0: &[f64],
    width: usize,
    probes: Probes,
    t0: f64,
    t1: f64,
    tol: Tolerances,
) -> Result<AdaptiveGrid, AdaptiveError> {
    let (pair, fsal, exponent, shrink, grow) = match method {
        Method::Rk4 => return Err(AdaptiveError::NotAdaptive(method)),
        // Hairer's DOPRI5 and DOP853 step-size factor limits.
        Method::Dp45 => (&dopri::PAIR, 6, 1.0 / 5.0, 0.2, 10.0),
        Method::Dop853 => (&dop853::PAIR, 12, 1.0 / 8.0, 1.0 / 3.0, 6.0),
    };
    let dim = ode.dim();
    assert_eq!(y0.len(), dim * width, "probe block shape");
    assert!(width >= 1 && (width == 1 || probes != Probes::Differences(0.0)));
    let mut ws = ode.workspace(width);
    let mut s = Stages::new(dim, width);
    let mut y = y0.to_vec();
    let mut t = t0;
    let mut h = tol.h0.min(t1 - t0);
    let mut times = vec![t0];
    let mut rejected = 0;
    let mut evals = width;
    eval(ode, t, &y, &mut s.k[0], width, &mut ws);
    let mut rejected_last = false;
    // Where a stage first overflowed: if the step then shrinks to nothing, the solution
    // is leaving the floating-point range, and that is what gets reported.
    let mut overflow: Option<NonFinite> = None;
    let mut e_a = vec![0.0; dim * width];
    let mut e_b = vec![0.0; dim * width];
    while t < t1 {
        if times.len() > tol.max_steps {
            return Err(AdaptiveError::TooManySteps {
                t,
                steps: tol.max_steps,
            });
        }
        // Land exactly on t1; avoid a sliver of a last step.
        let last = t + 1.01 * h >= t1;
        if last {
            h = t1 - t;
        }
        if h <= 8.0 * f64::EPSILON * t.abs().max(1.0) {
            return Err(match overflow {
                Some(nf) => AdaptiveError::NonFinite(nf),
                None => AdaptiveError::StepTooSmall { t, h },
            });
        }
        pair.step(ode, t, h, &y, width, &mut ws, &mut s);
        evals += (pair.stages - 1) * width;
        let tn = if last { t1 } else { t + h };
        if method == Method::Dp45 {
            // The error estimate needs f at the new point (first same as last).
            let Stages { k, ynew, .. } = &mut s;
            eval(ode, tn, ynew, &mut k[fsal], width, &mut ws);
            evals += width;
        }
        let err = match method {
            Method::Dp45 => {
                combine(&s.k[..7], &dopri::ERR, &mut e_a);
                block_norm(dim, width, probes, &y, &s.ynew, h, tol, &e_a, None)
            }
            _ => {
                combine(&s.k[..12], &dop853::ERR5, &mut e_a);
                combine(&s.k[..12], &dop853::ERR3, &mut e_b);
                block_norm(dim, width, probes, &y, &s.ynew, h, tol, &e_a, Some(&e_b))
            }
        };
        if !err.is_finite() {
            if let Some(i) = s.ynew.iter().position(|v| !v.is_finite()) {
                return Err(AdaptiveError::NonFinite(NonFinite {
                    column: i / dim,
                    row: i % dim,
                    step: times.len(),
                    t: tn,
                }));
            }
            if overflow.is_none() {
                // A stage or an error combination of stages overflowed (values near
                // f64::MAX): no step, however small, gets past that.
                let stages = s.k.iter().take(pair.stages).flat_map(|k| k.iter());
                let mut all = stages.chain(e_a.iter()).chain(e_b.iter());
                if let Some(i) = all.position(|v| !v.is_finite()) {
                    let i = i % (dim * width);
                    overflow = Some(NonFinite {
                        column: i / dim,
                        row: i % dim,
                        step: times.len(),
                        t: tn,
                    });
                }
            }
            h *= shrink;
            rejected += 1;
            rejected_last = true;
            continue;
        }
        let fac = 0.9 * err.max(1e-12).powf(-exponent);
        if err <= 1.0 {
            t = tn;
            times.push(t);
            y.copy_from_slice(&s.ynew);
            if method == Method::Dp45 {
                s.k.swap(0, fsal);
            } else if t < t1 {
                let Stages { k, .. } = &mut s;
                eval(ode, t, &y, &mut k[0], width, &mut ws);
                evals += width;
            }
            let g = if rejected_last { 1.0 } else { grow };
            h *= fac.clamp(shrink, g);
            rejected_last = false;
        } else {
            h *= fac.clamp(shrink, 1.0);
            rejected += 1;
            rejected_last = true;
        }
    }
    Ok(AdaptiveGrid {
        grid: Grid::from_times(times).expect("accepted times increase strictly"),
        rejected,
        rhs_evaluations: evals,
    })
}

/// The step's error norm: the largest over the base column and the probes (their scaled
/// differences, or the tangents themselves). `e5` (and for DOP853 `e3`) are the unscaled error combinations of the
/// stages (multiplied by h here); without `e3` (DP45) the norm is the RMS, with it
/// (DOP853) Hairer's `T5 / sqrt(n (T5 + 0.01 T3))` of the sums of squares T5, T3.
#[allow(clippy::too_many_arguments)]
fn block_norm(
    dim: usize,
    width: usize,
    probes: Probes,
    y: &[f64],
    ynew: &[f64],
    h: f64,
    tol: Tolerances,
    e5: &[f64],
    e3: Option<&[f64]>,
) -> f64 {
    let mut worst = 0.0f64;
    let mut ea = vec![0.0; dim];
    let mut eb = vec![0.0; dim];
    let mut sc = vec![0.0; dim];
    for j in 0..width {
        for i in 0..dim {
            let (y_old, y_new, a, b) = match probes {
                _ if j == 0 => (y[i], ynew[i], e5[i], e3.map_or(0.0, |e| e[i])),
                Probes::Differences(delta) => {
                    // Scaled differences from the base column.
                    let d = |v: &[f64]| (v[j * dim + i] - v[i]) / delta;
                    (d(y), d(ynew), d(e5), e3.map_or(0.0, d))
                }
                Probes::Tangents => {
                    let at = |v: &[f64]| v[j * dim + i];
                    (at(y), at(ynew), at(e5), e3.map_or(0.0, at))
                }
            };
            sc[i] = tol.atol + tol.rtol * y_old.abs().max(y_new.abs());
            ea[i] = h * a;
            eb[i] = h * b;
        }
        let n = if e3.is_some() {
            let t5: f64 = ea.iter().zip(&sc).map(|(e, c)| (e / c).powi(2)).sum();
            let t3: f64 = eb.iter().zip(&sc).map(|(e, c)| (e / c).powi(2)).sum();
            let deno = t5 + 0.01 * t3;
            if deno > 0.0 {
                t5 / (dim as f64 * deno).sqrt()
            } else if deno.is_nan() {
                f64::NAN
            } else {
                0.0
            }
        } else {
            let t5: f64 = ea.iter().zip(&sc).map(|(e, c)| (e / c).powi(2)).sum();
            (t5 / dim as f64).sqrt()
        };
        if !n.is_finite() {
            return f64::NAN;
        }
        worst = worst.max(n);
    }
    worst
}
