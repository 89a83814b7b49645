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
