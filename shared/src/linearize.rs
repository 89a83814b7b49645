//! A(ψ) = ∂F/∂x of a [`PeriodicSystem`] at one point, by forward differences: what
//! resolves a mode's frequency multiple (Eq. 15) and what the RK4 step check reads the
//! fastest time scale from.

use crate::columns::CHUNK_WIDTH as W;
use crate::system::PeriodicSystem;
use faer::{MatMut, MatRef};

/// A(t) = ∂F/∂x at (t, x, c) by forward differences, evaluated in blocks of
/// [`crate::columns::CHUNK_WIDTH`] columns (so the result does not depend on who calls).
pub fn state_jacobian<S: PeriodicSystem>(
    system: &S,
    t: f64,
    x: &[f64],
    c: &[f64],
) -> faer::Mat<f64> {
    let n = system.states();
    let nc = system.controls();
    let k = system.trim_integrands();
    let mut ws = system.workspace(W);
    let mut a = faer::Mat::<f64>::zeros(n, n);
    let cblock: Vec<f64> = (0..W).flat_map(|_| c.iter().copied()).collect();
    let cref = MatRef::from_column_major_slice(&cblock, nc, W);
    let mut xb = vec![0.0; n * W];
    let mut dx = vec![0.0; n * W];
    let mut h = vec![0.0; k * W];
    // Column 0 of every block is the unperturbed point, the rest perturb one state each.
    let mut j0 = 0;
    while j0 < n {
        let cnt = (n - j0).min(W - 1);
        let mut steps = [0.0; W];
        for col in 0..W {
            let dst = &mut xb[col * n..(col + 1) * n];
            dst.copy_from_slice(x);
            if col >= 1 && col <= cnt {
                let j = j0 + col - 1;
                let e = 1e-7 * x[j].abs().max(1.0);
                dst[j] = x[j] + e;
                steps[col] = dst[j] - x[j];
            }
        }
        system.rhs_block(
            t,
            MatRef::from_column_major_slice(&xb, n, W),
            cref,
            MatMut::from_column_major_slice_mut(&mut dx, n, W),
            MatMut::from_column_major_slice_mut(&mut h, k, W),
            &mut ws,
        );
        for col in 1..=cnt {
            let j = j0 + col - 1;
            for i in 0..n {
                a[(i, j)] = (dx[col * n + i] - dx[i]) / steps[col];
            }
        }
        j0 += cnt;
    }
    a
}

/// A(t) = ∂F/∂x at (t, x, c) from the system's variational right-hand side
/// ([`PeriodicSystem::tangent_block`], exact to round-off) where it has one, else by the
/// forward differences of [`state_jacobian`]. The flag says which.
pub fn exact_state_jacobian<S: PeriodicSystem>(
    system: &S,
    t: f64,
    x: &[f64],
    c: &[f64],
) -> (faer::Mat<f64>, bool) {
    if system.tangent_unsupported().is_some() {
        return (state_jacobian(system, t, x, c), false);
    }
    let n = system.states();
    let nc = system.controls();
    let k = system.trim_integrands();
    let width = 1 + W;
    let mut ws = system.workspace(width);
    let mut a = faer::Mat::<f64>::zeros(n, n);
    let cblock: Vec<f64> = (0..width)
        .flat_map(|col| c.iter().map(move |&v| if col == 0 { v } else { 0.0 }))
        .collect();
    let mut xb = vec![0.0; n * width];
    let mut dx = vec![0.0; n * width];
    let mut h = vec![0.0; k * width];
    let mut j0 = 0;
    while j0 < n {
        let cnt = (n - j0).min(W);
        xb.fill(0.0);
        xb[..n].copy_from_slice(x);
        for col in 1..=cnt {
            xb[col * n + j0 + col - 1] = 1.0;
        }
        system.tangent_block(
            t,
            MatRef::from_column_major_slice(&xb, n, width),
            MatRef::from_column_major_slice(&cblock, nc, width),
            MatMut::from_column_major_slice_mut(&mut dx, n, width),
            MatMut::from_column_major_slice_mut(&mut h, k, width),
            &mut ws,
        );
        for col in 1..=cnt {
            for i in 0..n {
                a[(i, j0 + col - 1)] = dx[col * n + i];
            }
        }
        j0 += cnt;
    }
    (a, true)
}

/// A(ψ) sampled on a periodic orbit ([`periodic_linearization`]).
#[derive(Clone, Debug)]
pub struct Linearization {
    /// The period T the azimuths divide (rad).
    pub period: f64,
    /// ψ_k = k T / N, rad.
    pub azimuths: Vec<f64>,
    /// A(ψ_k), N × N each.
    pub matrices: Vec<faer::Mat<f64>>,
    /// From the variational right-hand side (true) or by differences.
    pub exact: bool,
}

/// A(ψ_k) on the periodic orbit through (x0, c) at the `count` azimuths ψ_k = k·T/count,
/// k = 0 … count − 1 (T = `period`): the orbit is integrated from ψ = 0 with `method` at
/// `steps_per_period` uniform steps over T (rounded up per segment), and each A is
/// [`exact_state_jacobian`]'s.
pub fn periodic_linearization<S: PeriodicSystem>(
    system: &S,
    x0: &[f64],
    c: &[f64],
    period: f64,
    count: usize,
    method: crate::integrate::Method,
    steps_per_period: usize,
) -> Result<Linearization, crate::columns::ColumnError> {
    use crate::columns::{integrate_chunk, ChunkWorkspace, IntegrationPlan};
    let n = system.states();
    let k = system.trim_integrands();
    let mut cw = ChunkWorkspace::new(system);
    let mut s: Vec<f64> = x0.iter().chain(c).copied().collect();
    let mut out = vec![0.0; n + k];
    let steps = steps_per_period.div_ceil(count.max(1)).max(1);
    let (mut azimuths, mut matrices, mut exact) = (Vec::new(), Vec::new(), true);
    for i in 0..count {
        let t0 = period * i as f64 / count as f64;
        if i > 0 {
            let plan = IntegrationPlan {
                method,
                grid: crate::integrate::Grid::uniform(
                    period * (i - 1) as f64 / count as f64,
                    t0,
                    steps,
                ),
            };
            integrate_chunk(system, &plan, &s, 0, 1, &mut cw, &mut out)?;
            s[..n].copy_from_slice(&out[..n]);
        }
        let (a, e) = exact_state_jacobian(system, t0, &s[..n], c);
        exact &= e;
        azimuths.push(t0);
        matrices.push(a);
    }
    Ok(Linearization {
        period,
        azimuths,
        matrices,
        exact,
    })
}

/// A(t)·v for each direction v without forming A: the system's variational right-hand
/// side where it has one (exact to round-off), else forward differences of the step
/// 1e-7·max(‖x‖∞, 1)/‖v‖∞ along v. Directions go through in blocks of
/// [`crate::columns::CHUNK_WIDTH`]; memory is O(n × block).
pub fn state_jacobian_times<S: PeriodicSystem>(
    system: &S,
    t: f64,
    x: &[f64],
    c: &[f64],
    directions: &[Vec<f64>],
) -> Vec<Vec<f64>> {
    let n = system.states();
    let nc = system.controls();
    let k = system.trim_integrands();
    let exact = system.tangent_unsupported().is_none();
    let width = 1 + W;
    let mut ws = system.workspace(width);
    let cblock: Vec<f64> = (0..width)
        .flat_map(|col| {
            c.iter()
                .map(move |&v| if col == 0 || !exact { v } else { 0.0 })
        })
        .collect();
    let mut xb = vec![0.0; n * width];
    let mut dx = vec![0.0; n * width];
    let mut h = vec![0.0; k * width];
    let xscale = x.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let mut out = Vec::with_capacity(directions.len());
    for group in directions.chunks(W) {
        let mut steps = [0.0; W];
        xb.fill(0.0);
        xb[..n].copy_from_slice(x);
        for (col, v) in group.iter().enumerate() {
            let dst = &mut xb[(col + 1) * n..(col + 2) * n];
            if exact {
                dst.copy_from_slice(v);
            } else {
                let vmax = v.iter().fold(0.0f64, |m, a| m.max(a.abs()));
                let e = if vmax > 0.0 {
                    1e-7 * xscale / vmax
                } else {
                    0.0
                };
                steps[col] = e;
                for i in 0..n {
                    dst[i] = x[i] + e * v[i];
                }
            }
        }
        if !exact {
            for col in group.len() + 1..width {
                xb.copy_within(0..n, col * n);
            }
        }
        let (xr, cr) = (
            MatRef::from_column_major_slice(&xb, n, width),
            MatRef::from_column_major_slice(&cblock, nc, width),
        );
        let (dr, hr) = (
            MatMut::from_column_major_slice_mut(&mut dx, n, width),
            MatMut::from_column_major_slice_mut(&mut h, k, width),
        );
        if exact {
            system.tangent_block(t, xr, cr, dr, hr, &mut ws);
        } else {
            system.rhs_block(t, xr, cr, dr, hr, &mut ws);
        }
        for col in 0..group.len() {
            let d = &dx[(col + 1) * n..(col + 2) * n];
            out.push(if exact {
                d.to_vec()
            } else if steps[col] > 0.0 {
                (0..n).map(|i| (d[i] - dx[i]) / steps[col]).collect()
            } else {
                vec![0.0; n]
            });
        }
    }
    out
}
