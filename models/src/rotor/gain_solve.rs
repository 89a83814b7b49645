//! The Peters-He gain solve y = L(X)⁻¹ a of every column of a block with one LU
//! factorization (rotor-model doc, "wake solve").
//!
//! L(X) = Γ ∘ F(X) (Eq. 6.4): the closed-form Γ of Eq. (6.5) times a factor that is the
//! same for every entry of a harmonic block (r, m), f_rm(X) = X^|m−r| + σ_rm X^(m+r)
//! (σ = 0 in the cosine row r = 0). A column depends on the block only through its own skew
//! X_j, and the columns of a Jacobian chunk differ in X by the perturbation (|ΔX| ~ 1e-7
//! relative). So the block's first column is the reference: L(X_0) is filled and factored
//! once, and every other column solves L(X_j) y_j = a_j by the fixed-point iteration
//! y ← y₀ − L(X_0)⁻¹ ΔL_j y, y₀ = L(X_0)⁻¹ a_j, ΔL_j = Γ ∘ (F(X_j) − F(X_0)), which converges
//! at the rate ρ ≈ |ΔX| ‖L⁻¹ L′‖ and is stopped when the predicted remaining change is below
//! round-off (two iterations at ρ = 1e-7). A column whose iteration would not converge
//! quickly (ρ > 1/2, or 16 iterations) is factored on its own.
//!
//! Determinism: the reference is the block's column 0, fixed by the chunk composition (which
//! is fixed by column index); every solve has the block's shape (n × width), whatever the
//! values; a converged column is frozen. So a column's result is a function of its own
//! values and column 0's, the same in every process, and within round-off (measured in the
//! tests) of a factorization of its own L(X_j).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// One gain matrix (cosine or sine) in block form: Γ, the harmonic block of every state and
/// the (k1, k2, σ) of every block pair.
#[derive(Clone, Debug)]
pub struct GainStructure {
    /// Γ of Eq. (6.5), n × n (column-major).
    pub gamma: Mat<f64>,
    /// Contiguous state ranges of the harmonic blocks.
    pub blocks: Vec<std::ops::Range<usize>>,
    /// (k1, k2, σ) of block pair (row block a, column block b) at `a + blocks * b`.
    pub factor: Vec<(u16, u16, f64)>,
    /// Largest power of X any factor needs.
    pub max_power: usize,
}

impl GainStructure {
    pub fn len(&self) -> usize {
        self.gamma.nrows()
    }

    pub fn is_empty(&self) -> bool {
        self.gamma.nrows() == 0
    }

    /// X⁰ … X^max_power into `pw`.
    fn powers(&self, x: f64, pw: &mut [f64]) {
        pw[0] = 1.0;
        for k in 1..=self.max_power {
            pw[k] = pw[k - 1] * x;
        }
    }

    /// The block factors f_ab(X) into `f` (blocks² values).
    fn factors(&self, x: f64, pw: &mut [f64], f: &mut [f64]) {
        self.powers(x, pw);
        for (o, &(k1, k2, s)) in f.iter_mut().zip(&self.factor) {
            *o = pw[k1 as usize] + s * pw[k2 as usize];
        }
    }

    /// The block factors' derivatives f′_ab(X) = k1 X^(k1−1) + σ k2 X^(k2−1) into `f`.
    fn factor_slopes(&self, x: f64, pw: &mut [f64], f: &mut [f64]) {
        self.powers(x, pw);
        let slope = |k: u16| {
            if k == 0 {
                0.0
            } else {
                k as f64 * pw[k as usize - 1]
            }
        };
        for (o, &(k1, k2, s)) in f.iter_mut().zip(&self.factor) {
            *o = slope(k1) + s * slope(k2);
        }
    }

    /// L = Γ ∘ F for block factors `f`.
    fn fill(&self, f: &[f64], mut out: MatMut<'_, f64>) {
        let nb = self.blocks.len();
        for (b, cols) in self.blocks.iter().enumerate() {
            for l in cols.clone() {
                for (a, rows) in self.blocks.iter().enumerate() {
                    let s = f[a + nb * b];
                    for i in rows.clone() {
                        out[(i, l)] = s * self.gamma[(i, l)];
                    }
                }
            }
        }
    }

    /// L(X) itself (for the reference path and the tests).
    pub fn matrix(&self, x: f64) -> Mat<f64> {
        let nb = self.blocks.len();
        let mut pw = vec![0.0; self.max_power + 1];
        let mut f = vec![0.0; nb * nb];
        self.factors(x, &mut pw, &mut f);
        let mut m = Mat::zeros(self.len(), self.len());
        self.fill(&f, m.as_mut());
        m
    }
}

/// An LU factorization of L(X) with its row permutation, in preallocated storage.
struct Factored {
    lu: Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
}

impl Factored {
    fn new(n: usize) -> Factored {
        Factored {
            lu: Mat::zeros(n, n),
            perm: vec![0; n],
            perm_inv: vec![0; n],
        }
    }

    /// Fills L = Γ ∘ F for the block factors `f` and factors it in place.
    fn factor(&mut self, st: &GainStructure, f: &[f64], stack: &mut MemBuffer) {
        st.fill(f, self.lu.as_mut());
        factor::lu_in_place(
            self.lu.as_mut(),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            MemStack::new(stack),
            Default::default(),
        );
    }

    /// rhs ← L⁻¹ rhs.
    fn solve(&self, rhs: MatMut<'_, f64>, stack: &mut MemBuffer) {
        let n = self.perm.len();
        let perm = faer::perm::PermRef::new_checked(&self.perm, &self.perm_inv, n);
        solve::solve_in_place(
            self.lu.as_ref(),
            self.lu.as_ref(),
            perm,
            rhs,
            Par::Seq,
            MemStack::new(stack),
        );
    }
}

/// Factorizations of L(X) by the bits of X, for the tangent batches: every chunk of one
/// batch integrates the same point, so a worker meets the same sequence of skews chunk
/// after chunk, and a factorization is computed once per stage per worker instead of once
/// per stage per chunk. A cached factorization is the one recomputation would give, bit for
/// bit, so the cache changes the speed only. First in, first out beyond `capacity`.
struct FactorCache {
    index: std::collections::HashMap<u64, usize>,
    store: Vec<(u64, Factored)>,
    next: usize,
    capacity: usize,
}

/// Memory the factorization cache of one gain matrix may hold.
const CACHE_BYTES: usize = 64 << 20;

impl FactorCache {
    fn new(n: usize) -> FactorCache {
        FactorCache {
            index: Default::default(),
            store: Vec::new(),
            next: 0,
            capacity: (CACHE_BYTES / (8 * n * n).max(1)).max(4),
        }
    }

    /// The factorization of L(x), computed (with `f`, `pw` and `stack` as scratch) when it
    /// is not held.
    fn get(
        &mut self,
        st: &GainStructure,
        x: f64,
        pw: &mut [f64],
        f: &mut [f64],
        stack: &mut MemBuffer,
    ) -> &Factored {
        let key = x.to_bits();
        if let Some(&i) = self.index.get(&key) {
            return &self.store[i].1;
        }
        let i = if self.store.len() < self.capacity {
            self.store.push((key, Factored::new(st.len())));
            self.store.len() - 1
        } else {
            let i = self.next;
            self.next = (self.next + 1) % self.capacity;
            self.index.remove(&self.store[i].0);
            self.store[i].0 = key;
            i
        };
        st.factors(x, pw, f);
        self.store[i].1.factor(st, f, stack);
        self.index.insert(key, i);
        &self.store[i].1
    }
}

/// Most fixed-point iterations before a column is factored on its own.
const MAX_ITERATIONS: usize = 16;

/// Scratch of the gain solve for blocks of one width.
pub struct GainSolver {
    /// L(X_0) of the block's reference column, and a column's own L(X_j).
    reference: Factored,
    own: Factored,
    stack: MemBuffer,
    y0: Mat<f64>,
    d: Mat<f64>,
    f_ref: Vec<f64>,
    f_col: Vec<f64>,
    pw: Vec<f64>,
    /// F(X_j) − F(X_0) of every column (blocks² each) and the block products Γ[:, b] Y_b.
    e: Vec<f64>,
    t: Mat<f64>,
    done: Vec<bool>,
    last_change: Vec<f64>,
    x_ref: f64,
    /// Columns factored on their own so far.
    pub own_factorizations: u64,
    cache: Option<FactorCache>,
}

impl GainSolver {
    pub fn new(st: &GainStructure, width: usize) -> GainSolver {
        let n = st.len();
        let nb = st.blocks.len();
        let req = factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default()).or(
            solve::solve_in_place_scratch::<usize, f64>(n, width, Par::Seq),
        );
        GainSolver {
            reference: Factored::new(n),
            own: Factored::new(n),
            stack: MemBuffer::new(req),
            y0: Mat::zeros(n, width),
            d: Mat::zeros(n, width),
            f_ref: vec![0.0; nb * nb],
            f_col: vec![0.0; nb * nb],
            pw: vec![0.0; st.max_power + 1],
            e: vec![0.0; nb * nb * width],
            t: Mat::zeros(n, width),
            done: vec![false; width],
            last_change: vec![0.0; width],
            x_ref: f64::NAN,
            own_factorizations: 0,
            cache: None,
        }
    }

    /// Solves L(xs[j]) y_j = a[:, j] for every column j of `a` (n × w, w = the width this
    /// solver was made for), the reference being column 0; `y` receives the solutions.
    pub fn solve(
        &mut self,
        st: &GainStructure,
        xs: &[f64],
        a: MatRef<'_, f64>,
        y: MatMut<'_, f64>,
    ) {
        self.factor(st, xs[0]);
        self.solve_factored(st, xs, a, y);
    }

    /// Factors L(x_ref), the reference of the following [`GainSolver::solve_factored`].
    pub fn factor(&mut self, st: &GainStructure, x_ref: f64) {
        if st.is_empty() {
            return;
        }
        self.x_ref = x_ref;
        st.factors(x_ref, &mut self.pw, &mut self.f_ref);
        self.reference.factor(st, &self.f_ref, &mut self.stack);
    }

    /// The tangent of the gain solve for a point and its directions (column 0 of `a` and
    /// `y` the point, columns 1.. the directions ȧ_k, with skew derivatives `x_dot[k]`):
    /// y₀ = L(X)⁻¹ a₀ and ẏ_k = L(X)⁻¹ (ȧ_k − Ẋ_k L′(X) y₀), all with one factorization at
    /// the point's X (L′ = Γ ∘ F′, the same block structure). The solver must have been
    /// made for the block's width.
    pub fn solve_tangent(
        &mut self,
        st: &GainStructure,
        x: f64,
        x_dot: &[f64],
        a: MatRef<'_, f64>,
        mut y: MatMut<'_, f64>,
    ) {
        let n = st.len();
        let w = a.ncols();
        debug_assert_eq!(w, self.y0.ncols());
        debug_assert_eq!(x_dot.len() + 1, w);
        if n == 0 {
            return;
        }
        let cache = self.cache.get_or_insert_with(|| FactorCache::new(n));
        let lu = cache.get(st, x, &mut self.pw, &mut self.f_col, &mut self.stack);
        y.copy_from(a);
        lu.solve(y.as_mut(), &mut self.stack);
        // g = L′(X) y₀ by blocks: T = Γ[:, b] y₀_b, g_rows(a) += f′_ab T_rows(a).
        let nb = st.blocks.len();
        st.factor_slopes(x, &mut self.pw, &mut self.f_col);
        self.d.fill(0.0);
        for (b, cols) in st.blocks.iter().enumerate() {
            matmul(
                self.t.as_mut().subcols_mut(0, 1),
                Accum::Replace,
                st.gamma.subcols(cols.start, cols.len()),
                y.as_ref().subrows(cols.start, cols.len()).subcols(0, 1),
                1.0,
                Par::Seq,
            );
            for (ra, rows) in st.blocks.iter().enumerate() {
                let sc = self.f_col[ra + nb * b];
                for i in rows.clone() {
                    self.d[(i, 0)] += sc * self.t[(i, 0)];
                }
            }
        }
        lu.solve(self.d.as_mut().subcols_mut(0, 1), &mut self.stack);
        for (k, &xd) in x_dot.iter().enumerate() {
            for i in 0..n {
                y[(i, k + 1)] -= xd * self.d[(i, 0)];
            }
        }
    }

    /// As [`GainSolver::solve`] against the reference last factored.
    pub fn solve_factored(
        &mut self,
        st: &GainStructure,
        xs: &[f64],
        a: MatRef<'_, f64>,
        mut y: MatMut<'_, f64>,
    ) {
        let n = st.len();
        let w = a.ncols();
        debug_assert_eq!(w, self.y0.ncols());
        if n == 0 {
            return;
        }
        let x_ref = self.x_ref;
        // y₀ = L(X_0)⁻¹ a for every column, in the block's shape.
        self.y0.copy_from(a);
        self.reference.solve(self.y0.as_mut(), &mut self.stack);
        y.copy_from(&self.y0);
        for (j, x) in xs.iter().enumerate().take(w) {
            self.done[j] = x.to_bits() == x_ref.to_bits();
            self.last_change[j] = f64::INFINITY;
        }
        let nb = st.blocks.len();
        for _ in 0..MAX_ITERATIONS {
            if self.done[..w].iter().all(|&d| d) {
                break;
            }
            // ΔL_j y_j for every column at once: per column block b, T = Γ[:, b] Y_b (one
            // faer product over the block's width), then D += E_j[a(i), b] T row block by
            // row block (E_j = F(X_j) − F(X_0); zero for converged columns).
            for (j, &x) in xs.iter().enumerate().take(w) {
                let e = &mut self.e[j * nb * nb..(j + 1) * nb * nb];
                if self.done[j] {
                    e.fill(0.0);
                    continue;
                }
                st.factors(x, &mut self.pw, e);
                for (v, r) in e.iter_mut().zip(&self.f_ref) {
                    *v -= r;
                }
            }
            self.d.fill(0.0);
            for (b, cols) in st.blocks.iter().enumerate() {
                matmul(
                    self.t.as_mut(),
                    Accum::Replace,
                    st.gamma.subcols(cols.start, cols.len()),
                    y.as_ref().subrows(cols.start, cols.len()),
                    1.0,
                    Par::Seq,
                );
                for j in 0..w {
                    if self.done[j] {
                        continue;
                    }
                    let e = &self.e[j * nb * nb..(j + 1) * nb * nb];
                    let t = self
                        .t
                        .col(j)
                        .try_as_col_major()
                        .expect("contiguous")
                        .as_slice();
                    let dcol = self
                        .d
                        .as_mut()
                        .col_mut(j)
                        .try_as_col_major_mut()
                        .expect("contiguous")
                        .as_slice_mut();
                    for (a, rows) in st.blocks.iter().enumerate() {
                        let sc = e[a + nb * b];
                        for (o, ti) in dcol[rows.clone()].iter_mut().zip(&t[rows.clone()]) {
                            *o += sc * ti;
                        }
                    }
                }
            }
            self.reference.solve(self.d.as_mut(), &mut self.stack);
            for j in 0..w {
                if self.done[j] {
                    continue;
                }
                let (mut change, mut size) = (0.0f64, 0.0f64);
                for i in 0..n {
                    let next = self.y0[(i, j)] - self.d[(i, j)];
                    change = change.max((next - y[(i, j)]).abs());
                    size = size.max(next.abs());
                    y[(i, j)] = next;
                }
                // Linear convergence at the rate ρ ≈ change / last change: the changes
                // still to come sum to change·ρ/(1 − ρ).
                // The first change is ρ‖y‖ itself.
                let rho_est = if self.last_change[j].is_finite() {
                    change / self.last_change[j]
                } else {
                    change / size.max(f64::MIN_POSITIVE)
                };
                self.last_change[j] = change;
                if rho_est > 0.5 || !change.is_finite() {
                    self.factor_own(st, xs[j], a, y.as_mut(), j);
                    self.done[j] = true;
                } else if change * rho_est / (1.0 - rho_est) <= f64::EPSILON * size || change == 0.0
                {
                    self.done[j] = true;
                }
            }
        }
        for (j, &x) in xs.iter().enumerate().take(w) {
            if !self.done[j] {
                self.factor_own(st, x, a, y.as_mut(), j);
            }
        }
    }

    /// The column's own factorization: y_j = L(X_j)⁻¹ a_j (shape n × 1).
    fn factor_own(
        &mut self,
        st: &GainStructure,
        x: f64,
        a: MatRef<'_, f64>,
        mut y: MatMut<'_, f64>,
        j: usize,
    ) {
        self.own_factorizations += 1;
        st.factors(x, &mut self.pw, &mut self.f_col);
        self.own.factor(st, &self.f_col, &mut self.stack);
        let mut col = y.as_mut().subcols_mut(j, 1);
        col.copy_from(a.subcols(j, 1));
        self.own.solve(col, &mut self.stack);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotor::wake::PetersHe;
    use faer::linalg::solvers::Solve;

    /// The entries of Eq. (6.4) written out state pair by state pair:
    /// L = Γ X^|m−r| + σ Γ X^(m+r), σ = ±(−1)^min(r,m) (+ cosine, − sine), and Γ X^m in the
    /// cosine row r = 0.
    fn entry(ph: &PetersHe, i: usize, l: usize, x: f64) -> f64 {
        use crate::rotor::wake::gamma;
        let (a, b) = (ph.states[i], ph.states[l]);
        let (r, m) = (a.m, b.m);
        let g = gamma(a.m, a.n, b.m, b.n);
        let s = if r.min(m) % 2 == 0 { 1.0 } else { -1.0 };
        let pw = |k: usize| x.powi(k as i32);
        if a.sine {
            g * pw(m.abs_diff(r)) - s * g * pw(m + r)
        } else if r == 0 {
            g * pw(m)
        } else {
            g * pw(m.abs_diff(r)) + s * g * pw(m + r)
        }
    }

    #[test]
    fn the_block_form_is_the_gain_matrix() {
        for mh in [0, 1, 2, 5, 19] {
            let ph = PetersHe::new(mh);
            let nc = ph.cos_count;
            for x in [0.0, 0.3, 0.97] {
                for (st, first) in [(&ph.gain_c, 0), (&ph.gain_s, nc)] {
                    let block = st.matrix(x);
                    for i in 0..st.len() {
                        for j in 0..st.len() {
                            let (u, v) = (block[(i, j)], entry(&ph, first + i, first + j, x));
                            // |Γ|(X^a + X^b) ≤ 2|Γ| bounds the terms that round.
                            assert!(
                                (u - v).abs() <= 8.0 * f64::EPSILON * st.gamma[(i, j)].abs(),
                                "Mh = {mh}, X = {x}, ({i}, {j}): {u} against {v}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// Against a factorization of each column's own L(X_j): Jacobian-size perturbations,
    /// probe-size ones, and one far away (factored on its own), at Mh = 19.
    #[test]
    fn the_block_solve_matches_each_columns_own_factorization() {
        let ph = PetersHe::new(19);
        for st in [&ph.gain_c, &ph.gain_s] {
            let n = st.len();
            let x0 = 0.62;
            let xs = [
                x0,
                x0 * (1.0 + 1e-7),
                x0 * (1.0 - 3e-8),
                x0 + 1e-4,
                0.1,
                x0,
                0.9,
                x0 - 2e-5,
            ];
            let w = xs.len();
            let a = Mat::from_fn(n, w, |i, j| ((i * 7 + j * 3) as f64 * 0.37).sin());
            let mut y = Mat::zeros(n, w);
            let mut solver = GainSolver::new(st, w);
            solver.solve(st, &xs, a.as_ref(), y.as_mut());
            for j in 0..w {
                let direct = st.matrix(xs[j]).partial_piv_lu().solve(a.subcols(j, 1));
                let scale = (0..n).map(|i| direct[(i, 0)].abs()).fold(0.0, f64::max);
                let err = (0..n)
                    .map(|i| (y[(i, j)] - direct[(i, 0)]).abs())
                    .fold(0.0, f64::max);
                assert!(
                    err <= 1e-13 * scale,
                    "column {j} (X = {}): {err:e} of {scale:e}",
                    xs[j]
                );
            }
            assert!(
                solver.own_factorizations >= 1,
                "the far columns are factored on their own"
            );
            // Residuals of the block solve itself.
            for (j, &x) in xs.iter().enumerate() {
                let l = st.matrix(x);
                let r = &l * y.subcols(j, 1) - a.subcols(j, 1);
                let rn = (0..n).map(|i| r[(i, 0)].abs()).fold(0.0, f64::max);
                assert!(rn < 1e-13, "column {j}: residual {rn:e}");
            }
        }
    }

    /// A column's result does not depend on the other columns of its block beyond column 0
    /// (the reference), bit for bit.
    #[test]
    fn a_column_depends_only_on_itself_and_the_reference() {
        let ph = PetersHe::new(6);
        let st = &ph.gain_c;
        let n = st.len();
        let xs1 = [0.5, 0.5 + 1e-8, 0.5 - 1e-7, 0.5 + 1e-6];
        let xs2 = [0.5, 0.7, 0.5 - 1e-7, 0.2];
        let a1 = Mat::from_fn(n, 4, |i, j| (i as f64 + 1.0) * (j as f64 + 0.5));
        let mut a2 = a1.clone();
        for i in 0..n {
            a2[(i, 1)] = -3.0 * i as f64;
            a2[(i, 3)] = 1.0;
        }
        let (mut y1, mut y2) = (Mat::zeros(n, 4), Mat::zeros(n, 4));
        GainSolver::new(st, 4).solve(st, &xs1, a1.as_ref(), y1.as_mut());
        GainSolver::new(st, 4).solve(st, &xs2, a2.as_ref(), y2.as_mut());
        for i in 0..n {
            assert_eq!(y1[(i, 2)].to_bits(), y2[(i, 2)].to_bits());
            assert_eq!(y1[(i, 0)].to_bits(), y2[(i, 0)].to_bits());
        }
    }
}
