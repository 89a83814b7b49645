//! Embedded explicit Runge-Kutta pairs as data (Butcher tableaux), and the one kernel that
//! advances a block across a step with any of them. Dormand-Prince 5(4) and DOP853 are two
//! tableaux of this kernel; their error norms differ and live with their tableaux.

use super::{eval, Stages};
use crate::ode::BlockOde;

/// An embedded pair: `stages` rows of `a` (row i holds the coefficients of stages 0..i),
/// nodes `c`, solution weights `b` (over the first `stages` stages).
pub(super) struct Pair {
    pub stages: usize,
    pub c: &'static [f64],
    pub a: &'static [&'static [f64]],
    pub b: &'static [f64],
}

impl Pair {
    /// With `k[0] = f(t, y)` in place, computes stages 1..stages into `k` and the
    /// high-order solution into `s.ynew`. Coefficients that are zero are skipped, so the
    /// arithmetic is the same whatever the block width.
    #[allow(clippy::too_many_arguments)]
    pub fn step<O: BlockOde>(
        &self,
        ode: &O,
        t: f64,
        h: f64,
        y: &[f64],
        width: usize,
        ws: &mut O::Workspace,
        s: &mut Stages,
    ) {
        let Stages { k, tmp, ynew, .. } = s;
        for st in 1..self.stages {
            let a = self.a[st];
            tmp.copy_from_slice(y);
            for (j, kj) in k.iter().enumerate().take(st) {
                let c = h * a[j];
                if c != 0.0 {
                    for (o, v) in tmp.iter_mut().zip(kj.iter()) {
                        *o += c * v;
                    }
                }
            }
            let (_, todo) = k.split_at_mut(st);
            eval(ode, t + self.c[st] * h, tmp, &mut todo[0], width, ws);
        }
        ynew.copy_from_slice(y);
        for (j, kj) in k.iter().enumerate().take(self.stages) {
            let c = h * self.b[j];
            if c != 0.0 {
                for (o, v) in ynew.iter_mut().zip(kj.iter()) {
                    *o += c * v;
                }
            }
        }
    }
}

/// `out[i] = Σ_j w[j] k[j][i]` over the stages with nonzero weight.
pub(super) fn combine(k: &[Vec<f64>], w: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for (kj, &c) in k.iter().zip(w) {
        if c != 0.0 {
            for (o, v) in out.iter_mut().zip(kj.iter()) {
                *o += c * v;
            }
        }
    }
}
