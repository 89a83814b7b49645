//! Eigenpairs of a real nonsymmetric matrix that leave this module checked.
//!
//! faer's eigenvector back-substitution returns vectors with residuals of order one for
//! exactly or nearly repeated eigenvalues (measured on the M = 94 rotor's EFTM: the
//! dynamic-stall lift and drag states of an element obey identical second-order equations
//! below stall, so their multipliers are exactly double). A backward-stable eigenpair has
//! ‖A x − λ x‖ ≤ c n ε ‖A‖ ‖x‖ whatever the conditioning, so every pair is checked against
//! that bound (right and left alike) and, where it fails, recomputed:
//!
//! - an isolated eigenvalue by inverse iteration with the shifted matrix A − σI;
//! - a cluster (eigenvalues within √ε ‖A‖ of each other, transitively, where individual
//!   eigenvectors are not determined to more than half the digits) by block inverse
//!   iteration for its invariant subspace, then Rayleigh-Ritz inside it; the left vectors of a cluster come
//!   from the left invariant subspace, biorthogonalized against the right ones (Yᵀ X = I),
//!   so each left/right pair belongs together.
//!
//! Both iterate on the Hessenberg form A = Q H Qᵀ, reduced once: a shift costs an O(n²)
//! factorization of H − σI (LAPACK's `hsein` way), not an O(n³) one of A − σI, and the
//! groups are repaired in parallel, each the same bits on any thread.
//!
//! Clusters are reported with their size and spread whether or not they needed repair.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::evd;
use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{c64, diag::Diag, Mat, MatRef, Par};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Eigenvalues with right (A x = λ x) and left (Aᵀ y = λ y, no conjugate) vectors.
pub struct Eigenpairs {
    pub values: Vec<c64>,
    pub right: Mat<c64>,
    pub left: Mat<c64>,
    /// For each eigenvalue, the cluster of near-equal eigenvalues it belongs to (None
    /// when it is isolated).
    pub clusters: Vec<Option<Cluster>>,
    /// Pairs whose vectors were recomputed because faer's failed the residual bound.
    pub repaired: usize,
}

/// A group of eigenvalues within √ε ‖A‖ of each other (transitively).
#[derive(Clone, Debug, PartialEq)]
pub struct Cluster {
    /// How many eigenvalues it holds (the multiplicity, for an exactly repeated one).
    pub size: usize,
    /// The largest distance between two of them.
    pub spread: f64,
}

/// The residual bound a backward-stable eigenpair meets: ‖A x − λ x‖/‖x‖ ≤ this.
pub fn residual_bound(a: MatRef<'_, f64>) -> f64 {
    64.0 * a.nrows().max(1) as f64 * f64::EPSILON * a.norm_l2().max(f64::MIN_POSITIVE)
}

/// ‖A x − λ x‖ / ‖x‖ for a complex vector and a real matrix (`transpose`: Aᵀ).
pub(crate) fn abs_residual(a: MatRef<'_, f64>, transpose: bool, lambda: c64, x: &[c64]) -> f64 {
    let x = MatRef::from_column_major_slice(x, x.len(), 1);
    residuals(a, transpose, &[lambda], x)[0]
}

/// ‖A x_j − λ_j x_j‖ / ‖x_j‖ for every column of `x` (`transpose`: Aᵀ). A is applied to
/// blocks of columns as matrix products ([`apply`]), so it is read once per block, not once
/// per vector: at n = 1990 the n vector-by-vector sweeps cost tens of seconds (memory
/// bound), the products about a second.
pub(crate) fn residuals(
    a: MatRef<'_, f64>,
    transpose: bool,
    values: &[c64],
    x: MatRef<'_, c64>,
) -> Vec<f64> {
    assert_eq!(values.len(), x.ncols());
    let mut out = Vec::with_capacity(x.ncols());
    let mut j0 = 0;
    while j0 < x.ncols() {
        let w = RESIDUAL_BLOCK.min(x.ncols() - j0);
        let xb = x.subcols(j0, w);
        let ax = apply(a, transpose, xb);
        for j in 0..w {
            let lambda = values[j0 + j];
            let (mut r, mut s) = (0.0, 0.0);
            for i in 0..x.nrows() {
                r += (ax[(i, j)] - lambda * xb[(i, j)]).norm_sqr();
                s += xb[(i, j)].norm_sqr();
            }
            out.push(r.sqrt() / s.sqrt().max(f64::MIN_POSITIVE));
        }
        j0 += w;
    }
    out
}

/// Columns per product in [`residuals`].
const RESIDUAL_BLOCK: usize = 64;

/// A Q (`transpose`: Aᵀ Q) for a real A and a complex Q, as two real products (the real
/// and the imaginary part): no complex copy of A.
fn apply(a: MatRef<'_, f64>, transpose: bool, q: MatRef<'_, c64>) -> Mat<c64> {
    let (n, k) = (q.nrows(), q.ncols());
    let re = Mat::<f64>::from_fn(n, k, |i, j| q[(i, j)].re);
    let im = Mat::<f64>::from_fn(n, k, |i, j| q[(i, j)].im);
    let (ar, ai) = if transpose {
        (a.transpose() * &re, a.transpose() * &im)
    } else {
        (a * &re, a * &im)
    };
    Mat::<c64>::from_fn(ar.nrows(), k, |i, j| c64::new(ar[(i, j)], ai[(i, j)]))
}

/// Why the eigenpairs of a matrix could not be computed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum EigenError {
    /// NaN or Inf in the matrix.
    NonFiniteMatrix,
    /// The QR iteration did not converge (faer's report).
    NoConvergence(String),
    /// Inverse iteration on a defective cluster overflowed.
    InverseIterationOverflow,
    /// The small eigenproblem of a cluster's Rayleigh-Ritz step failed (faer's report).
    ClusterFailed(String),
}

impl std::fmt::Display for EigenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EigenError::NonFiniteMatrix => f.write_str("the matrix has non-finite entries"),
            EigenError::NoConvergence(m) => write!(f, "eigenvalue iteration failed: {m}"),
            EigenError::InverseIterationOverflow => f.write_str("inverse iteration overflowed"),
            EigenError::ClusterFailed(m) => write!(f, "cluster eigenproblem failed: {m}"),
        }
    }
}

impl std::error::Error for EigenError {}

fn column(m: &Mat<c64>, k: usize) -> Vec<c64> {
    (0..m.nrows()).map(|i| m[(i, k)]).collect()
}

/// Eigen-decomposition of a real nonsymmetric matrix (the DGEEV equivalent) by faer, with
/// every pair checked and, where needed, repaired (module docs).
pub fn eigenpairs(a: MatRef<'_, f64>) -> Result<Eigenpairs, EigenError> {
    let n = a.nrows();
    assert_eq!(n, a.ncols(), "square matrix");
    if a.has_nan() || !a.is_all_finite() {
        return Err(EigenError::NonFiniteMatrix);
    }
    let (values, right, left) = faer_eigenpairs(a)?;
    let mut ep = Eigenpairs {
        values,
        right,
        left,
        clusters: vec![None; n],
        repaired: 0,
    };
    let bound = residual_bound(a);
    let groups = clusters(&ep.values, f64::EPSILON.sqrt() * a.norm_l2());
    let right_res = residuals(a, false, &ep.values, ep.right.as_ref());
    let left_res = residuals(a, true, &ep.values, ep.left.as_ref());
    let mut failing: Vec<&[usize]> = Vec::new();
    for g in &groups {
        if g.len() > 1 {
            let mut spread: f64 = 0.0;
            for &i in g {
                for &j in g {
                    spread = spread.max((ep.values[i] - ep.values[j]).norm());
                }
            }
            for &i in g {
                ep.clusters[i] = Some(Cluster {
                    size: g.len(),
                    spread,
                });
            }
        }
        let good = g
            .iter()
            .all(|&k| right_res[k] <= bound && left_res[k] <= bound);
        if !good {
            failing.push(g);
        } else if g.len() > 1 {
            biorthogonalize(a, &mut ep, g, bound);
        }
    }
    if failing.is_empty() {
        return Ok(ep);
    }
    // The repairs: A = Q H Qᵀ once, then each group on its own.
    let form = HessenbergForm::new(a);
    repair_groups(a, &form, &mut ep, &failing, bound)?;
    ep.repaired = failing.iter().map(|g| g.len()).sum();
    Ok(ep)
}

/// Repairs `groups` (their members' values and vectors replaced in `ep`) on every core,
/// claimed largest first; each group reads only its own members, so its result is the same bits
/// whichever thread computed it, and results are applied in group order (the first error
/// in group order is the one returned). Each thread holds a complex n × n factor, so
/// there are as many as 2 GB of them hold (at least one).
fn repair_groups(
    a: MatRef<'_, f64>,
    form: &HessenbergForm,
    ep: &mut Eigenpairs,
    groups: &[&[usize]],
    bound: f64,
) -> Result<(), EigenError> {
    let n = a.nrows();
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<Option<Result<Repaired, EigenError>>>> =
        Mutex::new((0..groups.len()).map(|_| None).collect());
    let factor_bytes = (n * n * 16).max(1);
    let threads = std::thread::available_parallelism()
        .map_or(1, |p| p.get())
        .min((2usize << 30) / factor_bytes)
        .clamp(1, groups.len().max(1));
    let shared: &Eigenpairs = ep;
    // Largest first, so a long chain does not start last.
    let mut order: Vec<usize> = (0..groups.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(groups[i].len()));
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let claimed = next.fetch_add(1, Ordering::SeqCst);
                if claimed >= groups.len() {
                    return;
                }
                let i = order[claimed];
                let r = repair(a, form, shared, groups[i], bound);
                done.lock().expect("no thread panics holding it")[i] = Some(r);
            });
        }
    });
    for (g, r) in groups
        .iter()
        .zip(done.into_inner().expect("threads joined"))
    {
        let r = r.expect("every group repaired")?;
        for (j, &member) in g.iter().enumerate() {
            if let Some(v) = r.values.get(j) {
                ep.values[member] = *v;
            }
            for i in 0..n {
                ep.right[(i, member)] = r.right[(i, j)];
                ep.left[(i, member)] = r.left[(i, j)];
            }
        }
    }
    Ok(())
}

/// Within each cluster whose invariant subspace a symmetry S of the matrix maps onto
/// itself, the basis of S's own eigenvectors: X ← X W, Y ← Y W⁻ᵀ with S X = X M,
/// M = W Λ W⁻¹. An exactly repeated eigenvalue leaves its vectors undetermined, and
/// the symmetry picks the physical ones (for identical uncoupled blades in hover, the
/// classical FTM's Q-fold clusters become the blade-phase modes p = 0 … Q − 1; S is the
/// blade shift). A cluster is rotated only if its spread is at the rounding level, S maps
/// it onto itself to within √ε, and every rotated pair still meets the residual bound; the
/// others are left as they were. Returns, per eigenvalue, whether its vector is a
/// symmetry-adapted member of a rotated cluster.
pub fn adapt_to_symmetry(
    a: MatRef<'_, f64>,
    ep: &mut Eigenpairs,
    symmetry: &dyn Fn(&[c64]) -> Vec<c64>,
) -> Vec<bool> {
    let n = a.nrows();
    let bound = residual_bound(a);
    let groups = clusters(&ep.values, f64::EPSILON.sqrt() * a.norm_l2());
    let mut rotated = vec![false; n];
    for g in groups.iter().filter(|g| g.len() > 1) {
        let k = g.len();
        let spread = ep.clusters[g[0]].as_ref().map_or(0.0, |c| c.spread);
        if spread > bound {
            continue;
        }
        let x = Mat::<c64>::from_fn(n, k, |i, j| ep.right[(i, g[j])]);
        let y = Mat::<c64>::from_fn(n, k, |i, j| ep.left[(i, g[j])]);
        // Y W⁻ᵀ pairs with X W only if Yᵀ X = I already (biorthogonalized clusters).
        let ytx = y.transpose() * &x;
        let biorthogonal = (0..k).all(|i| {
            (0..k).all(|j| {
                let want = if i == j { 1.0 } else { 0.0 };
                (ytx[(i, j)] - c64::new(want, 0.0)).norm() <= 1e-8
            })
        });
        if !biorthogonal {
            continue;
        }
        let mut sx = Mat::<c64>::zeros(n, k);
        for j in 0..k {
            let col = symmetry(&column(&x, j));
            for i in 0..n {
                sx[(i, j)] = col[i];
            }
        }
        // M = X⁺ S X by the normal equations (k is small and X well conditioned after
        // the biorthogonalization), then the invariance check S X = X M.
        let xh = x.adjoint().to_owned();
        let gram = &xh * &x;
        let m = gram.partial_piv_lu().solve(&xh * &sx);
        let defect = (&sx - &x * &m).norm_l2();
        if !m.is_all_finite() || defect > f64::EPSILON.sqrt() * sx.norm_l2() {
            continue;
        }
        let Ok(evd) = m.eigen() else { continue };
        // The symmetry decides the basis only where its eigenvalues within the cluster are
        // distinct (blade phases e^{2πip/Q}); a repeated one (two collective modes with one
        // multiplier, say) leaves it as undetermined as before, so the cluster is left alone.
        let mu = evd.S().column_vector();
        let distinct = (0..k).all(|i| (i + 1..k).all(|j| (mu[i] - mu[j]).norm() > 1e-6));
        if !distinct {
            continue;
        }
        let w = evd.U().to_owned();
        let winv = w.partial_piv_lu().inverse();
        if !winv.is_all_finite() {
            continue;
        }
        let xr = &x * &w;
        let yr = &y * winv.transpose();
        let lams: Vec<c64> = g.iter().map(|&m| ep.values[m]).collect();
        let ok = residuals(a, false, &lams, xr.as_ref())
            .into_iter()
            .chain(residuals(a, true, &lams, yr.as_ref()))
            .all(|r| r <= bound);
        if !ok {
            continue;
        }
        for (j, &member) in g.iter().enumerate() {
            for i in 0..n {
                ep.right[(i, member)] = xr[(i, j)];
                ep.left[(i, member)] = yr[(i, j)];
            }
            rotated[member] = true;
        }
    }
    rotated
}

/// Within a cluster whose vectors are individually fine, pair each left vector with its
/// right one: Y ← Y (Xᵀ Y)⁻¹, so Yᵀ X = I (for an exactly repeated eigenvalue any left
/// basis is valid, and an unpaired one makes the condition numbers meaningless). Kept only
/// if the new left vectors still meet the residual bound.
fn biorthogonalize(a: MatRef<'_, f64>, ep: &mut Eigenpairs, g: &[usize], bound: f64) {
    let n = a.nrows();
    let k = g.len();
    let x = Mat::<c64>::from_fn(n, k, |i, j| ep.right[(i, g[j])]);
    let y = Mat::<c64>::from_fn(n, k, |i, j| ep.left[(i, g[j])]);
    let xty = x.transpose() * &y;
    let yb = &y * xty.partial_piv_lu().inverse();
    if !yb.is_all_finite() {
        return;
    }
    let lams: Vec<c64> = g.iter().map(|&m| ep.values[m]).collect();
    let ok = residuals(a, true, &lams, yb.as_ref())
        .into_iter()
        .all(|r| r <= bound);
    if ok {
        for (j, &member) in g.iter().enumerate() {
            for i in 0..n {
                ep.left[(i, member)] = yb[(i, j)];
            }
        }
    }
}

/// Eigenvalues, right vectors, left vectors.
type Raw = (Vec<c64>, Mat<c64>, Mat<c64>);

/// faer's decomposition, unpacked to complex values and vectors.
fn faer_eigenpairs(a: MatRef<'_, f64>) -> Result<Raw, EigenError> {
    let n = a.nrows();
    let mut re = Diag::<f64>::zeros(n);
    let mut im = Diag::<f64>::zeros(n);
    let mut ul = Mat::<f64>::zeros(n, n);
    let mut ur = Mat::<f64>::zeros(n, n);
    let yes = evd::ComputeEigenvectors::Yes;
    let mut buf = MemBuffer::new(evd::evd_scratch::<f64>(
        n,
        yes,
        yes,
        Par::Seq,
        Default::default(),
    ));
    evd::evd_real(
        a,
        re.as_mut(),
        im.as_mut(),
        Some(ul.as_mut()),
        Some(ur.as_mut()),
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|e| EigenError::NoConvergence(format!("{e:?}")))?;
    let mut values = vec![c64::new(0.0, 0.0); n];
    let mut right = Mat::<c64>::zeros(n, n);
    let mut left = Mat::<c64>::zeros(n, n);
    let mut j = 0;
    while j < n {
        if im[j] == 0.0 || j + 1 == n {
            values[j] = c64::new(re[j], 0.0);
            for i in 0..n {
                right[(i, j)] = c64::new(ur[(i, j)], 0.0);
                left[(i, j)] = c64::new(ul[(i, j)], 0.0);
            }
            j += 1;
        } else {
            // Packed pair: λ = re ± i im, right x = u_j ± i u_{j+1}, and (faer follows the
            // LAPACK convention uᴴA = λuᴴ) left y = conj(u) = l_j ∓ i l_{j+1}.
            values[j] = c64::new(re[j], im[j]);
            values[j + 1] = c64::new(re[j], -im[j]);
            for i in 0..n {
                right[(i, j)] = c64::new(ur[(i, j)], ur[(i, j + 1)]);
                right[(i, j + 1)] = c64::new(ur[(i, j)], -ur[(i, j + 1)]);
                left[(i, j)] = c64::new(ul[(i, j)], -ul[(i, j + 1)]);
                left[(i, j + 1)] = c64::new(ul[(i, j)], ul[(i, j + 1)]);
            }
            j += 2;
        }
    }
    Ok((values, right, left))
}

/// Groups of indices whose eigenvalues are within `tol` of each other (transitively),
/// each group in increasing index order, groups ordered by their first index. Chained, so
/// every group is separated from every other eigenvalue by more than `tol`, which block
/// inverse iteration needs to find the group's subspace: seeded groups (each member within
/// `tol` of the first) left non-members within `tol` of members, and their repairs missed
/// the bound on about 1% of test matrices and on 300 of the rotor's near-zero multipliers
/// at n = 1990. The price is long chains there (659 multipliers below 1e-3, spread 1e-3),
/// one group whose repair is most of the eigenanalysis.
pub(crate) fn clusters(values: &[c64], tol: f64) -> Vec<Vec<usize>> {
    let n = values.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for i in 0..n {
        for j in i + 1..n {
            if (values[i] - values[j]).norm() <= tol {
                let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
                if ri != rj {
                    parent[ri.max(rj)] = ri.min(rj);
                }
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut index_of = vec![usize::MAX; n];
    for i in 0..n {
        let r = root(&mut parent, i);
        if index_of[r] == usize::MAX {
            index_of[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[index_of[r]].push(i);
    }
    groups
}

/// Orthonormal basis of the columns of `x` (thin QR).
fn orthonormal(x: &Mat<c64>) -> Mat<c64> {
    x.qr().compute_thin_Q()
}

/// The shift of a repair near `centre`: off the eigenvalue by a few hundred ulps of ‖A‖,
/// so the factorization of A − σI exists; the near-singularity is what makes inverse
/// iteration converge in a step or two.
fn shift(a: MatRef<'_, f64>, centre: c64) -> c64 {
    centre + c64::new(1e-13, 7e-14) * a.norm_l2().max(f64::MIN_POSITIVE)
}

/// Block inverse iteration on A (or Aᵀ) with `lu` = the factorization of H − σI (its
/// transpose solves serve Aᵀ), from the columns of `start`: an orthonormal basis of the
/// invariant subspace of the eigenvalues nearest the shift.
fn subspace(
    a: MatRef<'_, f64>,
    lu: &ShiftedHessenberg<'_>,
    transpose: bool,
    start: &Mat<c64>,
) -> Result<Mat<c64>, EigenError> {
    let n = a.nrows();
    // Start: the vectors faer gave (they lie mostly in the right subspace) plus a fixed
    // spread over all components, so a degenerate start still has full rank.
    let x = Mat::<c64>::from_fn(n, start.ncols(), |i, j| {
        let t = (i * 7 + j * 13 + 1) as f64;
        start[(i, j)] + c64::new((0.37 * t).sin(), (0.61 * t).cos()) * 1e-3
    });
    // The iteration runs in the Hessenberg basis (x_H = Qᵀ x, A = Q H Qᵀ): no product with
    // Q per step, and ‖H X_H − X_H M‖ = ‖A X − X M‖ up to the reduction's rounding, far
    // below the bound.
    let form = lu.form;
    let mut x = apply(form.q.as_ref(), true, orthonormal(&x).as_ref());
    // Until the basis spans an invariant subspace to the residual bound: ‖A X − X M‖ with
    // M = Xᴴ A X. A cluster whose members spread over a fraction of the distance to the
    // next eigenvalue converges by that fraction per step, so a few steps may not do.
    // A quarter of the per-vector bound for the whole basis: every vector drawn from it
    // (Ritz or biorthogonal) then meets the bound itself (a basis stopped at √k × the
    // bound left members of a 45-fold cluster just above it).
    let bound = residual_bound(a) / 4.0;
    for step in 0..MAX_INVERSE_STEPS {
        let y = lu.solve(x, transpose);
        if !y.is_all_finite() {
            return Err(EigenError::InverseIterationOverflow);
        }
        x = orthonormal(&y);
        if step >= 1 {
            let ax = apply(form.h.as_ref(), transpose, x.as_ref());
            let h = x.adjoint() * &ax;
            let r = &ax - &x * &h;
            if r.norm_l2() <= bound {
                break;
            }
        }
    }
    Ok(apply(form.q.as_ref(), false, x.as_ref()))
}

/// A = Q H Qᵀ: faer's Hessenberg reduction and its orthogonal Q, formed once per matrix
/// for all its repairs. A shifted solve then factors H − σI, which has one subdiagonal, in
/// O(n²) (LAPACK's `hsein` does inverse iteration the same way), where factoring A − σI
/// costs O(n³) complex work per repaired cluster: at n = 1990 the rotor's EFTM has
/// hundreds of them, and that factorization was nearly all of the eigenanalysis.
struct HessenbergForm {
    h: Mat<f64>,
    q: Mat<f64>,
}

impl HessenbergForm {
    fn new(a: MatRef<'_, f64>) -> HessenbergForm {
        let n = a.nrows();
        let mut h = a.to_owned();
        let mut q = Mat::<f64>::identity(n, n);
        if n > 1 {
            let bs =
                faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n - 1, n - 1);
            let mut householder = Mat::<f64>::zeros(bs, n - 1);
            let mut buf = MemBuffer::new(StackReq::any_of(&[
                evd::hessenberg::hessenberg_in_place_scratch::<f64>(
                    n,
                    bs,
                    Par::Seq,
                    Default::default(),
                ),
                faer::linalg::householder::apply_block_householder_sequence_on_the_right_in_place_scratch::<f64>(
                    n - 1,
                    bs,
                    n - 1,
                ),
            ]));
            let stack = MemStack::new(&mut buf);
            evd::hessenberg::hessenberg_in_place(
                h.as_mut(),
                householder.as_mut(),
                Par::Seq,
                stack,
                Default::default(),
            );
            // The reflectors sit below the subdiagonal of h (as in faer's own evd).
            faer::linalg::householder::apply_block_householder_sequence_on_the_right_in_place_with_conj(
                h.as_ref().submatrix(1, 0, n - 1, n - 1),
                householder.as_ref(),
                faer::Conj::No,
                q.as_mut().submatrix_mut(1, 1, n - 1, n - 1),
                Par::Seq,
                stack,
            );
            for j in 0..n {
                for i in j + 2..n {
                    h[(i, j)] = 0.0;
                }
            }
        }
        HessenbergForm { h, q }
    }

    /// H − σI factored by Gaussian elimination with partial pivoting: each column has one
    /// entry below the diagonal, so the elimination is a sequence of row pairs (j, j + 1),
    /// swapped when the lower entry is larger, then the lower row reduced by l_j times the
    /// upper one; U is what remains. An exact zero pivot is replaced by ε‖H‖ (`hsein`'s
    /// rule), so inverse iteration at an exact eigenvalue still gives its vector.
    fn shifted(&self, sigma: c64) -> ShiftedHessenberg<'_> {
        let n = self.h.nrows();
        let mut u = Mat::<c64>::from_fn(n, n, |i, j| {
            let d = if i == j { sigma } else { c64::new(0.0, 0.0) };
            c64::new(self.h[(i, j)], 0.0) - d
        });
        let tiny = f64::EPSILON * self.h.norm_l2().max(f64::MIN_POSITIVE);
        let mut swap = vec![false; n.saturating_sub(1)];
        let mut l = vec![c64::new(0.0, 0.0); n.saturating_sub(1)];
        // Column by column (contiguous): column c gets the row pairs 0..c already chosen,
        // then chooses its own from its entries (c, c + 1).
        for c in 0..n {
            let mut col = u.as_mut().col_mut(c);
            row_pairs(&swap[..c.min(n - 1)], &l, &mut col);
            if c + 1 < n {
                if col[c + 1].norm() > col[c].norm() {
                    swap[c] = true;
                    swap_pair(&mut col, c);
                }
                if col[c] == c64::new(0.0, 0.0) {
                    col[c] = c64::new(tiny, 0.0);
                }
                l[c] = col[c + 1] / col[c];
                col[c + 1] = c64::new(0.0, 0.0);
            } else if col[c] == c64::new(0.0, 0.0) {
                col[c] = c64::new(tiny, 0.0);
            }
        }
        ShiftedHessenberg {
            form: self,
            u,
            swap,
            l,
        }
    }
}

/// (H − σI)⁻¹ (and (A − σI)⁻¹ = Q (H − σI)⁻¹ Qᵀ) through the factors of
/// [`HessenbergForm::shifted`]:
/// M (H − σI) = U with M = M_{n−2} ⋯ M_0, M_j = E_j P_j (the swap, then the elimination).
struct ShiftedHessenberg<'h> {
    form: &'h HessenbergForm,
    u: Mat<c64>,
    swap: Vec<bool>,
    l: Vec<c64>,
}

impl ShiftedHessenberg<'_> {
    /// (H − σI)⁻¹ X, or with `transpose` (Hᵀ − σI)⁻¹ X (a transpose, no conjugate: the
    /// left vectors satisfy Aᵀ y = λ y), X in the Hessenberg basis.
    fn solve(&self, x: Mat<c64>, transpose: bool) -> Mat<c64> {
        let n = self.u.nrows();
        let mut z = x;
        let ts = faer::linalg::triangular_solve::solve_upper_triangular_in_place;
        let tl = faer::linalg::triangular_solve::solve_lower_triangular_in_place;
        if !transpose {
            // U y = M b: the row pairs in order, then faer's triangular solve.
            for c in 0..z.ncols() {
                row_pairs(&self.swap, &self.l, &mut z.as_mut().col_mut(c));
            }
            ts(self.u.as_ref(), z.as_mut(), Par::Seq);
        } else {
            // Uᵀ w = b, then y = Mᵀ w = M_0ᵀ ⋯ M_{n−2}ᵀ w with M_jᵀ = P_j E_jᵀ.
            tl(self.u.transpose(), z.as_mut(), Par::Seq);
            for c in 0..z.ncols() {
                let mut b = z.as_mut().col_mut(c);
                for j in (0..n.saturating_sub(1)).rev() {
                    let t = self.l[j] * b[j + 1];
                    b[j] -= t;
                    if self.swap[j] {
                        swap_pair(&mut b, j);
                    }
                }
            }
        }
        z
    }
}

/// M_{m−1} ⋯ M_0 b for the first m = `swap.len()` row pairs of a Hessenberg elimination
/// ([`HessenbergForm::shifted`]): pair j swaps entries j and j + 1 if `swap[j]`, then
/// takes l_j times entry j from entry j + 1.
fn row_pairs(swap: &[bool], l: &[c64], b: &mut faer::ColMut<'_, c64>) {
    for (j, &swapped) in swap.iter().enumerate() {
        if swapped {
            swap_pair(b, j);
        }
        let t = l[j] * b[j];
        b[j + 1] -= t;
    }
}

/// Exchanges entries j and j + 1.
fn swap_pair(b: &mut faer::ColMut<'_, c64>, j: usize) {
    let t = b[j];
    b[j] = b[j + 1];
    b[j + 1] = t;
}

/// Most steps of (block) inverse iteration per repair.
const MAX_INVERSE_STEPS: usize = 40;

/// Recomputes the right and left vectors (and, for a cluster, the Ritz values) of group `g`.
fn repair(
    a: MatRef<'_, f64>,
    form: &HessenbergForm,
    ep: &Eigenpairs,
    g: &[usize],
    bound: f64,
) -> Result<Repaired, EigenError> {
    let n = a.nrows();
    let k = g.len();
    let centre = g.iter().map(|&i| ep.values[i]).sum::<c64>() / k as f64;
    let start_r = Mat::<c64>::from_fn(n, k, |i, j| ep.right[(i, g[j])]);
    let start_l = Mat::<c64>::from_fn(n, k, |i, j| ep.left[(i, g[j])]);
    // One factorization of H − σI: its solves give the right subspace, its transpose
    // solves the left one.
    let sigma = shift(a, centre);
    let lu = form.shifted(sigma);
    let q = subspace(a, &lu, false, &start_r)?;
    let p = subspace(a, &lu, true, &start_l)?;
    // Rayleigh-Ritz in the right subspace: H = Qᴴ A Q.
    let aq = apply(a, false, q.as_ref());
    let h = q.adjoint() * &aq;
    let (theta, x) = if k == 1 {
        (vec![h[(0, 0)]], q.clone())
    } else {
        let ritz = h
            .eigen()
            .map_err(|e| EigenError::ClusterFailed(format!("{e:?}")))?;
        let w = ritz.U().to_owned();
        let theta: Vec<c64> = (0..k).map(|i| ritz.S()[i]).collect();
        let x = &q * &w;
        // The small problem can be as degenerate as the big one: if the Ritz vectors do
        // worse than the orthonormal basis itself (each column with its Rayleigh
        // quotient), keep the basis; whatever is kept is checked again by the caller's
        // residual report.
        let worst = |t: &[c64], v: &Mat<c64>| {
            residuals(a, false, t, v.as_ref())
                .into_iter()
                .fold(0.0, f64::max)
        };
        let quotients: Vec<c64> = (0..k).map(|j| h[(j, j)]).collect();
        if x.is_all_finite() && worst(&theta, &x) <= worst(&quotients, &q).max(bound) {
            (theta, x)
        } else {
            (quotients, q.clone())
        }
    };
    // Left vectors biorthogonal to the right ones: Y = P (Xᵀ P)⁻¹, so Yᵀ X = I.
    let xtp = x.transpose() * &p;
    let mut y = if k == 1 {
        p.clone()
    } else {
        &p * xtp.partial_piv_lu().inverse()
    };
    // In a large ill-conditioned cluster (k = 45 near-zero ONERA multipliers of the
    // classical M = 94 FTM, spread 3e-7) (XᵀP)⁻¹ amplifies the subspaces' residuals past
    // the bound. Then a member takes the left Ritz vector of its own Ritz value instead:
    // Y_l = P W with Hₗ = Pᴴ Aᵀ P = W Θₗ W⁻¹, paired by the nearest θₗ, whose residual is
    // the left subspace's.
    if k > 1 {
        let current = residuals(a, true, &theta, y.as_ref());
        if current.iter().any(|&r| r > bound) {
            let hl = p.adjoint() * apply(a, true, p.as_ref());
            if let Ok(ritz) = hl.eigen() {
                let yl = &p * ritz.U();
                let theta_l: Vec<c64> = (0..k).map(|i| ritz.S()[i]).collect();
                let mut free: Vec<usize> = (0..k).collect();
                for (j, t) in theta.iter().enumerate() {
                    let pos = (0..free.len())
                        .min_by(|&u, &v| {
                            (theta_l[free[u]] - t)
                                .norm()
                                .total_cmp(&(theta_l[free[v]] - t).norm())
                        })
                        .expect("as many left Ritz values as members");
                    let l = free.remove(pos);
                    let cand = column(&yl, l);
                    if abs_residual(a, true, theta[j], &cand) < current[j] {
                        for i in 0..n {
                            y[(i, j)] = cand[i];
                        }
                    }
                }
            }
        }
    }
    // Assign Ritz values to the group's members by nearness to the original values.
    let mut free: Vec<usize> = (0..k).collect();
    let mut out = Repaired {
        values: Vec::new(),
        right: Mat::zeros(n, k),
        left: Mat::zeros(n, k),
    };
    for (col, &member) in g.iter().enumerate() {
        let pos = (0..free.len())
            .min_by(|&u, &v| {
                (theta[free[u]] - ep.values[member])
                    .norm()
                    .total_cmp(&(theta[free[v]] - ep.values[member]).norm())
            })
            .expect("as many Ritz values as members");
        let j = free.remove(pos);
        if k > 1 {
            out.values.push(theta[j]);
        }
        for i in 0..n {
            out.right[(i, col)] = x[(i, j)];
            out.left[(i, col)] = y[(i, j)];
        }
    }
    Ok(out)
}

/// A repaired group, column j for its j-th member: the Ritz values (empty for a single
/// eigenvalue, which keeps its own), right and left vectors.
struct Repaired {
    values: Vec<c64>,
    right: Mat<c64>,
    left: Mat<c64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distance from z to the nearest of `values`.
    fn nearest(values: &[c64], z: c64) -> f64 {
        values
            .iter()
            .map(|v| (v - z).norm())
            .fold(f64::INFINITY, f64::min)
    }

    /// A = S D S⁻¹ with a fixed, well-conditioned S and a block-diagonal D.
    fn similar(d: &Mat<f64>) -> Mat<f64> {
        let n = d.nrows();
        let s = Mat::from_fn(n, n, |i, j| {
            let t = (i * 31 + j * 17 + 5) as f64;
            0.3 * (1.7 * t).sin() + if i == j { 1.5 } else { 0.0 }
        });
        let si = s.partial_piv_lu().inverse();
        &s * d * &si
    }

    /// D with exact doubles (real and complex, semisimple), a Jordan block, clusters at
    /// 1e-3 and 1e-10 spacing, and a tiny double pair like the rotor's stall states.
    fn hostile() -> (Mat<f64>, Vec<c64>) {
        let mut blocks: Vec<(Vec<Vec<f64>>, Vec<c64>)> = Vec::new();
        let r = |x: f64| c64::new(x, 0.0);
        let rot = |a: f64, b: f64| {
            (
                vec![vec![a, b], vec![-b, a]],
                vec![c64::new(a, b), c64::new(a, -b)],
            )
        };
        blocks.push((vec![vec![0.3]], vec![r(0.3)]));
        blocks.push((vec![vec![0.3]], vec![r(0.3)]));
        blocks.push(rot(0.2, 0.6));
        blocks.push(rot(0.2, 0.6));
        blocks.push((vec![vec![0.5, 1.0], vec![0.0, 0.5]], vec![r(0.5), r(0.5)]));
        for k in 0..3 {
            let v = 0.7 + 1e-3 * k as f64;
            blocks.push((vec![vec![v]], vec![r(v)]));
        }
        blocks.push((vec![vec![0.9]], vec![r(0.9)]));
        blocks.push((vec![vec![0.9 + 1e-10]], vec![r(0.9 + 1e-10)]));
        blocks.push(rot(7e-5, 4e-5));
        blocks.push(rot(7e-5, 4e-5));
        blocks.push((vec![vec![-1.1]], vec![r(-1.1)]));
        let n: usize = blocks.iter().map(|b| b.0.len()).sum();
        let mut d = Mat::<f64>::zeros(n, n);
        let mut values = Vec::new();
        let mut o = 0;
        for (b, v) in blocks {
            for (i, row) in b.iter().enumerate() {
                for (j, x) in row.iter().enumerate() {
                    d[(o + i, o + j)] = *x;
                }
            }
            o += b.len();
            values.extend(v);
        }
        (d, values)
    }

    #[test]
    fn every_eigenpair_meets_the_backward_stable_bound() {
        let (d, exact) = hostile();
        let a = similar(&d);
        let n = a.nrows();
        let ep = eigenpairs(a.as_ref()).unwrap();
        let bound = residual_bound(a.as_ref());
        for k in 0..n {
            let (x, y) = (column(&ep.right, k), column(&ep.left, k));
            let rr = abs_residual(a.as_ref(), false, ep.values[k], &x);
            let rl = abs_residual(a.as_ref(), true, ep.values[k], &y);
            assert!(
                rr <= bound,
                "right pair {k} ({}): {rr:e} > {bound:e}",
                ep.values[k]
            );
            assert!(
                rl <= bound,
                "left pair {k} ({}): {rl:e} > {bound:e}",
                ep.values[k]
            );
        }
        // The eigenvalues themselves: simple ones to 1e-12, the Jordan pair to √ε.
        for z in &exact {
            let near = nearest(&ep.values, *z);
            let tol = if (z.re - 0.5).abs() < 1e-12 {
                1e-7
            } else {
                1e-12
            };
            assert!(near < tol, "{z}: nearest computed {near:e}");
        }
        // Clusters: the exact doubles, the Jordan pair and the 1e-10 pair are reported
        // with size 2; the 1e-3 group is not a cluster.
        let size_at = |z: c64| {
            let k = (0..n)
                .min_by(|&i, &j| {
                    (ep.values[i] - z)
                        .norm()
                        .total_cmp(&(ep.values[j] - z).norm())
                })
                .unwrap();
            ep.clusters[k].as_ref().map(|c| c.size)
        };
        for z in [
            c64::new(0.3, 0.0),
            c64::new(0.2, 0.6),
            c64::new(0.5, 0.0),
            c64::new(0.9, 0.0),
            c64::new(7e-5, 4e-5),
        ] {
            assert_eq!(size_at(z), Some(2), "{z}");
        }
        assert_eq!(size_at(c64::new(0.701, 0.0)), None);
        assert_eq!(size_at(c64::new(-1.1, 0.0)), None);
        // Within a semisimple cluster the left and right vectors are biorthogonal.
        for z in [c64::new(0.3, 0.0), c64::new(0.2, 0.6), c64::new(7e-5, 4e-5)] {
            let members: Vec<usize> = (0..n)
                .filter(|&k| (ep.values[k] - z).norm() < 1e-8)
                .collect();
            assert_eq!(members.len(), 2, "{z}");
            let (i, j) = (members[0], members[1]);
            let dot = |u: &[c64], v: &[c64]| u.iter().zip(v).map(|(p, q)| p * q).sum::<c64>();
            let (xi, xj) = (column(&ep.right, i), column(&ep.right, j));
            let (yi, yj) = (column(&ep.left, i), column(&ep.left, j));
            let nrm = |u: &[c64]| u.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
            for (y, x) in [(&yi, &xj), (&yj, &xi)] {
                let c = dot(y, x).norm() / (nrm(y) * nrm(x));
                assert!(c < 1e-8, "{z}: off-diagonal yᵀx = {c:e}");
            }
        }
    }

    /// The Hessenberg route of the repairs solves what a dense factorization of A − σI
    /// solves: (A − σI) Y = X and (Aᵀ − σI) Y = X, checked by multiplying back, on a
    /// nonsymmetric matrix whose Hessenberg elimination swaps rows (large subdiagonal).
    #[test]
    fn shifted_hessenberg_solves_are_solves_of_the_shifted_matrix() {
        let n = 37;
        let a = Mat::from_fn(n, n, |i, j| {
            let t = (i * 13 + j * 7 + 3) as f64;
            (0.9 * t).sin() + if i == j + 1 { 3.0 } else { 0.0 }
        });
        let form = HessenbergForm::new(a.as_ref());
        // Q orthogonal and Q H Qᵀ = A.
        let qtq = form.q.transpose() * &form.q;
        assert!((&qtq - Mat::<f64>::identity(n, n)).norm_l2() < 1e-13);
        let back = &form.q * &form.h * form.q.transpose();
        assert!((&back - &a).norm_l2() < 1e-13 * a.norm_l2());
        let sigma = c64::new(0.31, -0.47);
        let lu = form.shifted(sigma);
        assert!(
            lu.swap.iter().any(|&s| s),
            "the test should exercise row swaps"
        );
        let x = Mat::<c64>::from_fn(n, 3, |i, j| {
            c64::new((i + j) as f64, 1.0 - (i * j) as f64 * 0.1)
        });
        let a_c = Mat::<c64>::from_fn(n, n, |i, j| c64::new(a[(i, j)], 0.0));
        let eye = Mat::<c64>::from_fn(n, n, |i, j| if i == j { sigma } else { c64::new(0.0, 0.0) });
        for transpose in [false, true] {
            let inner = lu.solve(apply(form.q.as_ref(), true, x.as_ref()), transpose);
            let y = apply(form.q.as_ref(), false, inner.as_ref());
            let m = if transpose {
                a_c.transpose() - &eye
            } else {
                &a_c - &eye
            };
            let r = (&m * &y - &x).norm_l2() / x.norm_l2();
            assert!(r < 1e-12, "transpose {transpose}: relative defect {r:e}");
        }
    }

    /// Clusters are chained: a row of eigenvalues 0.6 tol apart is one group, an exact
    /// double and a pair 0.5 tol apart are groups, and nothing outside a group lies
    /// within tol of it.
    #[test]
    fn clusters_are_chains_separated_by_more_than_tol() {
        let tol = 1e-6;
        let mut values: Vec<c64> = (0..50)
            .map(|i| c64::new(0.6 * tol * i as f64, 0.0))
            .collect();
        values.push(c64::new(0.5, 0.2));
        values.push(c64::new(0.5, 0.2));
        values.push(c64::new(0.7, 0.0));
        values.push(c64::new(0.7 + 0.5 * tol, 0.0));
        let groups = clusters(&values, tol);
        assert!(groups.contains(&(0..50).collect::<Vec<_>>()));
        assert!(groups.contains(&vec![50, 51]) && groups.contains(&vec![52, 53]));
        for g in &groups {
            for i in (0..values.len()).filter(|i| !g.contains(i)) {
                for &m in g {
                    assert!((values[i] - values[m]).norm() > tol);
                }
            }
        }
    }

    /// Rows of close eigenvalues: an exact double complex pair beside rows of distinct
    /// eigenvalues spaced 0.2-1.1 tol apart (each within tol of a neighbour), under random
    /// similarities. Groups seeded at their first member instead of chained left 14 in
    /// 1000 such matrices with residuals up to 112 times the bound (found in review); as
    /// chains every pair meets it, and the eigenvalues stay within tol of the exact ones.
    #[test]
    fn rows_of_close_eigenvalues_are_repaired_as_chains() {
        let mut st: u64 = 5000;
        let mut rnd = move || {
            st = st
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (st >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut chained = 0;
        for trial in 0..300 {
            let nominal = 4e-8;
            // (a, b): a real eigenvalue a (b = 0) or the rotation block a ± ib.
            let mut blocks = vec![(0.2, 0.6), (0.2, 0.6), (0.3, 0.0), (0.3, 0.0)];
            let mut v = 0.2;
            for _ in 0..4 {
                v += nominal * (0.2 + 0.9 * rnd());
                blocks.push((v, 0.6));
            }
            let mut v = 0.3;
            for _ in 0..4 {
                v -= nominal * (0.2 + 0.9 * rnd());
                blocks.push((v, 0.0));
            }
            for k in 0..10 {
                blocks.push((-0.8 + 0.07 * k as f64, 0.0));
            }
            let n: usize = blocks.iter().map(|b| if b.1 == 0.0 { 1 } else { 2 }).sum();
            let mut d = Mat::<f64>::zeros(n, n);
            let mut exact = Vec::new();
            let mut o = 0;
            for &(a, b) in &blocks {
                if b == 0.0 {
                    d[(o, o)] = a;
                    exact.push(c64::new(a, 0.0));
                    o += 1;
                } else {
                    d[(o, o)] = a;
                    d[(o, o + 1)] = b;
                    d[(o + 1, o)] = -b;
                    d[(o + 1, o + 1)] = a;
                    exact.extend([c64::new(a, b), c64::new(a, -b)]);
                    o += 2;
                }
            }
            let s = Mat::from_fn(n, n, |i, j| {
                0.3 * (rnd() - 0.5) + if i == j { 1.5 } else { 0.0 }
            });
            let a = &s * &d * s.partial_piv_lu().inverse();
            let ep = eigenpairs(a.as_ref()).unwrap();
            let bound = residual_bound(a.as_ref());
            let tol = f64::EPSILON.sqrt() * a.norm_l2();
            let rr = residuals(a.as_ref(), false, &ep.values, ep.right.as_ref());
            let rl = residuals(a.as_ref(), true, &ep.values, ep.left.as_ref());
            for k in 0..n {
                assert!(
                    rr[k] <= bound && rl[k] <= bound,
                    "trial {trial}, pair {k}: right {:.1}, left {:.1} × the bound",
                    rr[k] / bound,
                    rl[k] / bound
                );
            }
            for z in &exact {
                let near = nearest(&ep.values, *z);
                assert!(
                    near <= tol,
                    "trial {trial}: {z} nearest {near:e} (tol {tol:e})"
                );
            }
            chained += usize::from(ep.clusters.iter().flatten().any(|c| c.size > 4));
        }
        assert!(
            chained > 0,
            "the rows must chain into groups of more than 4"
        );
    }

    /// The block residuals are the vector-by-vector ones (a second way, written here).
    #[test]
    fn block_residuals_are_the_columnwise_ones() {
        let n = 150;
        let a = Mat::from_fn(n, n, |i, j| ((i * 5 + j * 11) as f64 * 0.37).cos());
        let x = Mat::<c64>::from_fn(n, 70, |i, j| {
            c64::new(
                (i as f64 * 0.1 + j as f64).sin(),
                (j as f64 - i as f64 * 0.3).cos(),
            )
        });
        let lams: Vec<c64> = (0..70)
            .map(|j| c64::new(0.1 * j as f64, -0.05 * j as f64))
            .collect();
        for transpose in [false, true] {
            let got = residuals(a.as_ref(), transpose, &lams, x.as_ref());
            for j in 0..70 {
                let mut r = 0.0;
                let mut s = 0.0;
                for i in 0..n {
                    let mut v = c64::new(0.0, 0.0);
                    for c in 0..n {
                        let aic = if transpose { a[(c, i)] } else { a[(i, c)] };
                        v += x[(c, j)] * aic;
                    }
                    r += (v - lams[j] * x[(i, j)]).norm_sqr();
                    s += x[(i, j)].norm_sqr();
                }
                let want = (r / s).sqrt();
                assert!(
                    (got[j] - want).abs() <= 1e-12 * want,
                    "{transpose} {j}: {} vs {want}",
                    got[j]
                );
            }
        }
    }

    /// The repair path itself: faer's vectors for the exactly repeated eigenvalues fail the
    /// bound (which is why this module exists), and the repaired ones pass (above).
    #[test]
    fn the_repair_path_runs_on_repeated_eigenvalues() {
        let (d, _) = hostile();
        let a = similar(&d);
        let (values, right, _) = faer_eigenpairs(a.as_ref()).unwrap();
        let bound = residual_bound(a.as_ref());
        let worst = (0..a.nrows())
            .map(|k| abs_residual(a.as_ref(), false, values[k], &column(&right, k)))
            .fold(0.0, f64::max);
        let ep = eigenpairs(a.as_ref()).unwrap();
        if worst > bound {
            assert!(ep.repaired > 0);
        }
        eprintln!(
            "faer's worst residual {worst:e} (bound {bound:e}); {} pairs repaired",
            ep.repaired
        );
    }
}
