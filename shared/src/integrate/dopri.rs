//! Dormand-Prince 5(4) (Dormand & Prince 1980; Hairer, Nørsett & Wanner, Solving ODEs I,
//! Table II.5.2): the fifth-order step on a given grid, and the adaptive choice of a grid
//! for one column by the embedded fourth-order error estimate.

use super::{eval, Grid, NonFinite, Stages};
use crate::ode::BlockOde;

const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Fifth-order weights (the last row of `A`; the seventh stage has weight zero).
const B: [f64; 6] = A[6];
/// Fifth minus fourth order weights, for the error estimate (seven stages).
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// With `k[0] = f(t, y)` already in place, computes stages 2-6 and the fifth-order
/// solution into `stages.ynew`.
pub(super) fn fifth_order<O: BlockOde>(
    ode: &O,
    t: f64,
    h: f64,
    y: &[f64],
    width: usize,
    ws: &mut O::Workspace,
    s: &mut Stages,
) {
    let Stages { k, tmp, ynew, .. } = s;
    for st in 1..6 {
        let a = &A[st];
        tmp.copy_from_slice(y);
        for (j, kj) in k.iter().enumerate().take(st) {
            let c = h * a[j];
            if c != 0.0 {
                for (o, v) in tmp.iter_mut().zip(kj.iter()) {
                    *o += c * v;
                }
            }
        }
        let (done, todo) = k.split_at_mut(st);
        let _ = done;
        eval(ode, t + C[st] * h, tmp, &mut todo[0], width, ws);
    }
    ynew.copy_from_slice(y);
    for (j, kj) in k.iter().enumerate().take(6) {
        let c = h * B[j];
        if c != 0.0 {
            for (o, v) in ynew.iter_mut().zip(kj.iter()) {
                *o += c * v;
            }
        }
    }
}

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
}

/// Chooses a grid from `t0` to `t1` for the single column `y0` by DP5(4) error control:
/// a step is accepted when the RMS of `err_i / (atol + rtol·max(|y_i|, |ŷ_i|))` is at
/// most 1 (Hairer-Nørsett-Wanner II.4). `h0` is the first trial step.
#[allow(clippy::too_many_arguments)]
pub fn adaptive_grid<O: BlockOde>(
    ode: &O,
    y0: &[f64],
    t0: f64,
    t1: f64,
    rtol: f64,
    atol: f64,
    h0: f64,
    max_steps: usize,
) -> Result<Grid, AdaptiveError> {
    let dim = ode.dim();
    assert_eq!(y0.len(), dim);
    let mut ws = ode.workspace(1);
    let mut s = Stages::new(dim, 1);
    let mut y = y0.to_vec();
    let mut t = t0;
    let mut h = h0.min(t1 - t0);
    let mut times = vec![t0];
    eval(ode, t, &y, &mut s.k[0], 1, &mut ws);
    let mut rejected_last = false;
    while t < t1 {
        if times.len() > max_steps {
            return Err(AdaptiveError::TooManySteps {
                t,
                steps: max_steps,
            });
        }
        // Land exactly on t1; avoid a sliver of a last step.
        let last = t + h >= t1 || t + 1.01 * h >= t1;
        if last {
            h = t1 - t;
        }
        if h <= 8.0 * f64::EPSILON * t.abs().max(1.0) {
            return Err(AdaptiveError::StepTooSmall { t, h });
        }
        fifth_order(ode, t, h, &y, 1, &mut ws, &mut s);
        let tn = if last { t1 } else { t + h };
        {
            let Stages { k, ynew, .. } = &mut s;
            let (head, tail) = k.split_at_mut(6);
            let _ = head;
            eval(ode, tn, ynew, &mut tail[0], 1, &mut ws);
        }
        let mut acc = 0.0;
        for (i, (yi, yn)) in y.iter().zip(&s.ynew).enumerate() {
            let mut e = 0.0;
            for (j, ej) in E.iter().enumerate() {
                e += ej * s.k[j][i];
            }
            let sc = atol + rtol * yi.abs().max(yn.abs());
            let r = h * e / sc;
            acc += r * r;
        }
        let err = (acc / dim as f64).sqrt();
        if !err.is_finite() {
            if s.ynew.iter().any(|v| !v.is_finite()) {
                let row = s.ynew.iter().position(|v| !v.is_finite()).unwrap_or(0);
                return Err(AdaptiveError::NonFinite(NonFinite {
                    column: 0,
                    row,
                    step: times.len(),
                    t: tn,
                }));
            }
            h *= 0.2;
            rejected_last = true;
            continue;
        }
        let fac = 0.9 * err.max(1e-10).powf(-0.2);
        if err <= 1.0 {
            t = tn;
            times.push(t);
            y.copy_from_slice(&s.ynew);
            s.k.swap(0, 6); // first same as last
            let grow = if rejected_last { 1.0 } else { 5.0 };
            h *= fac.clamp(0.2, grow);
            rejected_last = false;
        } else {
            h *= fac.clamp(0.2, 1.0);
            rejected_last = true;
        }
    }
    Ok(Grid::from_times(times).expect("accepted times increase strictly"))
}
