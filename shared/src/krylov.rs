//! Krylov methods on an operator known only by its action (docs/large-models.md): the
//! dominant eigenpairs of a real matrix by a block Krylov-Schur iteration with thick
//! restarts, GMRES for a linear solve, and a few Arnoldi steps for a spectral-radius
//! estimate. Nothing here forms the matrix: memory is O(n × basis), never O(n²).
//!
//! **Dominant eigenpairs.** The basis V (orthonormal, n × j) grows a block of `block`
//! vectors at a time; each block's image W = A V is what the operator is asked for, so a
//! block of directions is one batch of independent integrations (they parallelize). The
//! Rayleigh quotient H = Vᵀ W is formed from the stored images, not from a recurrence, so a
//! Ritz pair's residual ‖A x − θ x‖ = ‖W y − θ V y‖ is computed, not estimated. When the
//! basis is full it is cut back to the invariant subspace of H belonging to the largest
//! Ritz values (Krylov-Schur's restart: V ← V Q, W ← W Q with Q an orthonormal basis of
//! those Ritz vectors, no new applications), and the next block is the part of the last
//! images outside the old basis, which is what keeps A V inside span(V, next) — the Krylov
//! relation. The wanted pairs are converged when each residual meets the backward-stable
//! bound 64 n ε ‖A‖ the dense path's eigenpairs meet ([`crate::eigen::residual_bound`]),
//! with ‖A‖ estimated by ‖H‖ (a lower bound, so the test is the stricter).
//!
//! Every choice is a function of n, the options and the operator's values: the same
//! operator gives the same pairs bit for bit, whoever computes its applications.

use faer::{c64, Mat, MatRef};

/// An operator on blocks of column vectors (their images, or its error).
pub type BlockOperator<'a, E> = dyn FnMut(&[Vec<f64>]) -> Result<Vec<Vec<f64>>, E> + 'a;

/// An operator on one vector.
pub type VectorOperator<'a, E> = dyn FnMut(&[f64]) -> Result<Vec<f64>, E> + 'a;

/// What to compute and how hard to try.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EigenOptions {
    /// The count k of eigenvalues of largest modulus wanted (extended to close a
    /// conjugate pair or a cluster cut by the k-th).
    pub wanted: usize,
    /// Vectors per application (a batch of independent integrations).
    pub block: usize,
    /// The largest basis before a restart (0: 2k + 4·block, at least k + 3·block).
    pub max_basis: usize,
    /// How far the basis may grow when restarts stop making progress (0: 16k + 4·block;
    /// at most the first basis: it never grows). Restarting cannot separate a cluster of
    /// more eigenvalues of nearly equal modulus than the basis holds (nine blades' 180
    /// lightly damped multipliers within 0.003 of the unit circle never converged with
    /// 2k + 4·block): when the basis is full and no more wanted pairs have reached the aim
    /// than at the last full basis (none, at the first), it grows by half, up to this,
    /// instead of restarting.
    pub basis_limit: usize,
    /// Most operator applications (vectors) in all.
    pub max_applications: usize,
    /// The residual a converged pair meets, relative to ‖H‖; None: the backward-stable
    /// 64 n ε (what the modes need; a preconditioner can take far less).
    pub relative_tolerance: Option<f64>,
    /// The iteration goes on until every wanted residual is below `aim` × the tolerance
    /// (or the applications run out); a pair counts as converged at the tolerance itself.
    /// Below 1 it buys eigenvalues well inside the bound for a restart or two more.
    pub aim: f64,
}

impl EigenOptions {
    pub fn new(wanted: usize) -> EigenOptions {
        EigenOptions {
            wanted,
            block: 2 * crate::columns::CHUNK_WIDTH,
            max_basis: 0,
            basis_limit: 0,
            max_applications: 20_000,
            relative_tolerance: None,
            // At M = 1994 residuals just inside 64nε‖H‖ left the multipliers 1.3e-8 off
            // the dense ones; 1/16 of it brings them to 5e-10 (docs/large-models.md).
            aim: 1.0 / 16.0,
        }
    }
}

/// The dominant eigenpairs found, largest |θ| first (conjugates adjacent, +Im first).
#[derive(Clone, Debug)]
pub struct DominantPairs {
    pub values: Vec<c64>,
    /// Unit 2-norm right vectors, one column per value.
    pub vectors: Mat<c64>,
    /// Left vectors of the Rayleigh quotient lifted into the basis (V g with Hᵀ g = θ g):
    /// approximations of the operator's left vectors within the Krylov space (exact when
    /// the space is invariant under the transpose too).
    pub left: Mat<c64>,
    /// ‖A x − θ x‖ for each (x unit), computed from the stored images.
    pub residuals: Vec<f64>,
    /// Whether each met `tolerance`.
    pub converged: Vec<bool>,
    /// The absolute residual a converged pair meets: 64 n ε ‖H‖.
    pub tolerance: f64,
    /// ‖H‖_F of the final Rayleigh quotient: a lower estimate of ‖A‖_F.
    pub norm_estimate: f64,
    /// The largest |θ| of the final basis's Ritz values outside the returned set: an
    /// estimate of the next eigenvalue's modulus (not a bound).
    pub next_estimate: f64,
    /// Operator applications (vectors).
    pub applications: usize,
    pub restarts: usize,
    /// The largest basis the iteration held (the first one grown on stagnation).
    pub basis: usize,
}

/// A fixed pseudo-random sequence in [−1, 1) (xorshift64*): start blocks and the
/// replacements of broken-down directions depend on nothing but their seed.
pub(crate) struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        let s = &mut self.0;
        *s ^= *s >> 12;
        *s ^= *s << 25;
        *s ^= *s >> 27;
        let r = (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        2.0 * r - 1.0
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn nrm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Orthonormalizes `block` (n × b, column-major) against the columns of `basis` and
/// itself (classical Gram-Schmidt, twice: orthogonal to working precision). A column that
/// loses all but 1e-10 of its norm is replaced by noise orthogonalized the same way (a
/// breakdown: the basis holds an invariant subspace) when `noise` is given, else dropped,
/// as is one that cannot be replaced (the basis spans everything). Returns the surviving
/// columns.
pub(crate) fn orthonormalize(
    basis: &[Vec<f64>],
    block: Vec<Vec<f64>>,
    mut noise: Option<&mut Noise>,
) -> Vec<Vec<f64>> {
    let n = block.first().map_or(0, Vec::len);
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(block.len());
    for mut v in block {
        let mut tries = 0;
        loop {
            let before = nrm(&v);
            for _ in 0..2 {
                for q in basis.iter().chain(out.iter()) {
                    let c = dot(q, &v);
                    for (vi, qi) in v.iter_mut().zip(q) {
                        *vi -= c * qi;
                    }
                }
            }
            let after = nrm(&v);
            if after > 1e-10 * before && after > 0.0 && after.is_finite() {
                for vi in &mut v {
                    *vi /= after;
                }
                out.push(v);
                break;
            }
            tries += 1;
            let Some(noise) = noise.as_deref_mut() else {
                break;
            };
            if tries > 3 || basis.len() + out.len() >= n {
                break;
            }
            v = (0..n).map(|_| noise.next()).collect();
        }
    }
    out
}

/// Ritz pairs of H sorted by |θ| (largest first; ties by Im θ, then index), with a
/// conjugate pair's +Im member first.
fn ritz(h: &Mat<f64>) -> Option<(Vec<c64>, Mat<c64>, Mat<c64>)> {
    let ep = crate::eigen::eigenpairs(h.as_ref()).ok()?;
    let j = h.nrows();
    let mut order: Vec<usize> = (0..j).collect();
    order.sort_by(|&a, &b| {
        let (za, zb) = (ep.values[a], ep.values[b]);
        zb.norm()
            .total_cmp(&za.norm())
            .then(zb.im.total_cmp(&za.im))
            .then(a.cmp(&b))
    });
    let values = order.iter().map(|&k| ep.values[k]).collect();
    let vectors = Mat::from_fn(j, j, |i, c| ep.right[(i, order[c])]);
    let left = Mat::from_fn(j, j, |i, c| ep.left[(i, order[c])]);
    Some((values, vectors, left))
}

/// How many of the sorted Ritz values to take so that the first `k` are included and
/// neither a conjugate pair nor a cluster (within `tol`) is cut.
fn closed_count(values: &[c64], k: usize, tol: f64) -> usize {
    let mut c = k.min(values.len());
    while c < values.len() && c > 0 {
        let last = values[c - 1];
        let next = values[c];
        let pair = last.im > 0.0 && (next - last.conj()).norm() <= tol.max(1e-14 * last.norm());
        let cluster = (next - last).norm() <= tol || (next.norm() - last.norm()).abs() <= tol;
        if pair || cluster {
            c += 1;
        } else {
            break;
        }
    }
    c
}

/// A x for complex coefficients y of the basis columns `v` (n each): V y.
fn combine(v: &[Vec<f64>], y: impl Fn(usize) -> c64) -> Vec<c64> {
    let n = v.first().map_or(0, Vec::len);
    let mut out = vec![c64::new(0.0, 0.0); n];
    for (c, col) in v.iter().enumerate() {
        let w = y(c);
        if w == c64::new(0.0, 0.0) {
            continue;
        }
        for (o, x) in out.iter_mut().zip(col) {
            *o += w * *x;
        }
    }
    out
}

/// The `wanted` eigenvalues of largest modulus of the n × n operator `apply` (which maps a
/// block of column vectors, n × b column-major, to their images) with their right vectors
/// (module docs). An error of the operator is returned as it came.
pub fn dominant_eigenpairs<E>(
    n: usize,
    options: &EigenOptions,
    apply: &mut BlockOperator<'_, E>,
) -> Result<DominantPairs, E> {
    dominant_eigenpairs_from(n, options, &[], apply)
}

/// [`dominant_eigenpairs`] with the first vectors of the basis taken from `start` (a
/// previous subspace, for a warm start), the rest of the first blocks from the fixed noise.
pub fn dominant_eigenpairs_from<E>(
    n: usize,
    options: &EigenOptions,
    start: &[Vec<f64>],
    apply: &mut BlockOperator<'_, E>,
) -> Result<DominantPairs, E> {
    let k = options.wanted.clamp(1, n.max(1));
    let b = options.block.clamp(1, n.max(1));
    let mut max_basis = if options.max_basis > 0 {
        options.max_basis
    } else {
        (2 * k + 4 * b).max(k + 3 * b)
    }
    .min(n)
    .max(k.min(n));
    let basis_limit = if options.basis_limit > 0 {
        options.basis_limit
    } else {
        16 * k + 4 * b
    }
    .min(n)
    .max(max_basis);
    // The most wanted pairs converged (at the aim) at a full basis so far; the largest
    // basis held; whether a restart could not make room for a block.
    let mut most_converged = 0usize;
    let mut largest = 0usize;
    let mut stuck = false;
    let mut noise = Noise(0x9E37_79B9_7F4A_7C15 ^ n as u64);
    let mut v: Vec<Vec<f64>> = Vec::new();
    let mut w: Vec<Vec<f64>> = Vec::new();
    let kept = start.len().min(max_basis.saturating_sub(b));
    let fill = b - kept % b.max(1);
    let start: Vec<Vec<f64>> = start[..kept]
        .iter()
        .cloned()
        .chain((0..fill).map(|_| (0..n).map(|_| noise.next()).collect()))
        .collect();
    let mut next = orthonormalize(&v, start, Some(&mut noise));
    // H = Vᵀ W, kept up to date block by block (a restart turns it into Qᵀ H Q).
    let mut h = Mat::<f64>::zeros(0, 0);
    let (mut applications, mut restarts) = (0usize, 0usize);
    loop {
        // One more block.
        if !next.is_empty() && v.len() < max_basis {
            let take = next.len().min(max_basis - v.len());
            let block: Vec<Vec<f64>> = next.drain(..take).collect();
            let images = apply(&block)?;
            applications += block.len();
            let j0 = v.len();
            v.extend(block);
            w.extend(images.iter().cloned());
            let j = v.len();
            let mut grown = Mat::<f64>::zeros(j, j);
            for c in 0..j {
                for r in 0..j {
                    grown[(r, c)] = if r < j0 && c < j0 {
                        h[(r, c)]
                    } else {
                        dot(&v[r], &w[c])
                    };
                }
            }
            h = grown;
            // The directions not taken stay pending (they hold part of earlier images'
            // residual: dropping them would break W = V H + N Nᵀ W); the new images'
            // residual joins them.
            let mut against = v.clone();
            against.extend(next.iter().cloned());
            let fresh = orthonormalize(&against, images, Some(&mut noise));
            next.extend(fresh);
        }
        let j = v.len();
        largest = largest.max(j);
        let full = next.is_empty() || j >= max_basis;
        if j < (k + b).min(max_basis) && !full {
            continue;
        }
        // Rayleigh-Ritz on H.
        let norm_estimate = h.norm_l2();
        let tolerance = options
            .relative_tolerance
            .unwrap_or(64.0 * n.max(1) as f64 * f64::EPSILON)
            * norm_estimate.max(f64::MIN_POSITIVE);
        let Some((theta, y, g)) = ritz(&h) else {
            // The small eigenproblem failed (non-finite images): nothing converged.
            return Ok(DominantPairs {
                values: Vec::new(),
                vectors: Mat::zeros(n, 0),
                left: Mat::zeros(n, 0),
                residuals: Vec::new(),
                converged: Vec::new(),
                tolerance,
                norm_estimate,
                next_estimate: f64::NAN,
                applications,
                restarts,
                basis: largest,
            });
        };
        let cluster_tol = f64::EPSILON.sqrt() * norm_estimate;
        let kc = closed_count(&theta, k, cluster_tol);
        // W y − θ V y = (W − V H) y, and W − V H = N Nᵀ W with N the pending block (the
        // part of the images outside the basis): ‖A x − θ x‖ = ‖(Nᵀ W) y‖ for unit V y.
        let c_mat = Mat::from_fn(next.len(), j, |r, c| dot(&next[r], &w[c]));
        let estimate = |c: usize| -> f64 {
            let yn = (0..j).map(|r| y[(r, c)].norm_sqr()).sum::<f64>().sqrt();
            let mut acc = 0.0;
            for r in 0..c_mat.nrows() {
                let mut z = c64::new(0.0, 0.0);
                for q in 0..j {
                    z += y[(q, c)] * c_mat[(r, q)];
                }
                acc += z.norm_sqr();
            }
            acc.sqrt() / yn.max(f64::MIN_POSITIVE)
        };
        let estimates: Vec<f64> = (0..kc).map(estimate).collect();
        let all_converged = estimates.iter().all(|r| *r <= options.aim * tolerance);
        let exhausted = next.is_empty() || applications >= options.max_applications || stuck;
        if all_converged || exhausted || kc >= j {
            // The reported residuals are the true ‖W y − θ V y‖, formed once.
            let pairs: Vec<(Vec<c64>, f64)> = (0..kc)
                .map(|c| {
                    let x = combine(&v, |r| y[(r, c)]);
                    let ax = combine(&w, |r| y[(r, c)]);
                    let xn = x.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
                    let res = x
                        .iter()
                        .zip(&ax)
                        .map(|(xi, ai)| (ai - theta[c] * xi).norm_sqr())
                        .sum::<f64>()
                        .sqrt()
                        / xn.max(f64::MIN_POSITIVE);
                    (x.into_iter().map(|z| z / xn).collect(), res)
                })
                .collect();
            let vectors = Mat::from_fn(n, kc, |i, c| pairs[c].0[i]);
            let lefts: Vec<Vec<c64>> = (0..kc).map(|c| combine(&v, |r| g[(r, c)])).collect();
            let left = Mat::from_fn(n, kc, |i, c| lefts[c][i]);
            return Ok(DominantPairs {
                values: theta[..kc].to_vec(),
                vectors,
                left,
                residuals: pairs.iter().map(|p| p.1).collect(),
                converged: pairs.iter().map(|p| p.1 <= tolerance).collect(),
                tolerance,
                norm_estimate,
                next_estimate: theta.get(kc).map_or(0.0, |z| z.norm()),
                applications,
                restarts,
                basis: largest,
            });
        }
        if j < max_basis {
            continue;
        }
        // No more wanted pairs converged than at the last full basis (none, at the first):
        // grow instead of restarting (the pending block goes on extending the basis).
        let converged_now = estimates
            .iter()
            .filter(|r| **r <= options.aim * tolerance)
            .count();
        let stalled = converged_now <= most_converged;
        most_converged = most_converged.max(converged_now);
        if stalled && max_basis < basis_limit {
            max_basis = (max_basis + max_basis / 2).min(basis_limit);
            continue;
        }
        // Thick restart: keep the invariant subspace of H of the largest Ritz values, half
        // the unwanted ones beside the wanted, room for a block.
        let keep = closed_count(
            &theta,
            (kc + (j - kc) / 2).min(j.saturating_sub(b)).max(kc),
            cluster_tol,
        )
        .min(j - 1);
        // Real basis of the kept Ritz vectors: Re of each, Im of each complex one (a
        // conjugate's Re and Im span the same plane; the dependent copies drop out).
        let mut cols: Vec<Vec<f64>> = Vec::with_capacity(2 * keep);
        for c in 0..keep {
            cols.push((0..j).map(|r| y[(r, c)].re).collect());
            if theta[c].im != 0.0 {
                cols.push((0..j).map(|r| y[(r, c)].im).collect());
            }
        }
        let q = orthonormalize(&[], cols, None);
        if q.len() >= j {
            // The kept Ritz vectors span the whole basis (a cut conjugate pair or cluster
            // at the basis's end): no room for a block, so no restart can make progress.
            stuck = true;
            continue;
        }
        let mix = |basis: &[Vec<f64>]| -> Vec<Vec<f64>> {
            q.iter()
                .map(|qc| {
                    let mut out = vec![0.0; n];
                    for (r, col) in basis.iter().enumerate() {
                        let f = qc[r];
                        if f != 0.0 {
                            for (o, x) in out.iter_mut().zip(col) {
                                *o += f * x;
                            }
                        }
                    }
                    out
                })
                .collect()
        };
        let (nv, nw) = (mix(&v), mix(&w));
        v = nv;
        w = nw;
        // H ← Qᵀ H Q.
        let p = q.len();
        let hq = Mat::from_fn(j, p, |r, c| {
            (0..j).map(|t| h[(r, t)] * q[c][t]).sum::<f64>()
        });
        h = Mat::from_fn(p, p, |r, c| {
            (0..j).map(|t| q[r][t] * hq[(t, c)]).sum::<f64>()
        });
        // `next` is orthogonal to the old basis, so to the kept one; orthogonalized again
        // against the mixed basis for rounding.
        next = orthonormalize(&v, next, Some(&mut noise));
        restarts += 1;
    }
}

/// The outcome of a GMRES solve.
#[derive(Clone, Debug, PartialEq)]
pub struct GmresOutcome {
    pub x: Vec<f64>,
    /// Operator applications.
    pub iterations: usize,
    /// ‖b − A x‖ / ‖b‖ as the recurrence gives it.
    pub relative_residual: f64,
    pub converged: bool,
}

/// GMRES (no restart, modified Gram-Schmidt twice, Givens rotations) for A x = b from
/// x = 0, until ‖b − A x‖ ≤ `rtol` ‖b‖ or `max_iterations` applications.
pub fn gmres<E>(
    b: &[f64],
    rtol: f64,
    max_iterations: usize,
    apply: &mut VectorOperator<'_, E>,
) -> Result<GmresOutcome, E> {
    let n = b.len();
    let beta = nrm(b);
    if beta == 0.0 || !beta.is_finite() {
        return Ok(GmresOutcome {
            x: vec![0.0; n],
            iterations: 0,
            relative_residual: if beta == 0.0 { 0.0 } else { f64::NAN },
            converged: beta == 0.0,
        });
    }
    let mut q: Vec<Vec<f64>> = vec![b.iter().map(|v| v / beta).collect()];
    let mut hcols: Vec<Vec<f64>> = Vec::new(); // column j has j + 2 entries (rotated)
    let (mut cs, mut sn): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    let mut g = vec![beta];
    let mut rel = 1.0;
    let mut iterations = 0;
    while iterations < max_iterations.min(n) {
        let j = iterations;
        let mut u = apply(&q[j])?;
        iterations += 1;
        let mut hj = vec![0.0; j + 2];
        for _ in 0..2 {
            for (i, qi) in q.iter().enumerate() {
                let c = dot(qi, &u);
                hj[i] += c;
                for (ui, qv) in u.iter_mut().zip(qi) {
                    *ui -= c * qv;
                }
            }
        }
        let un = nrm(&u);
        hj[j + 1] = un;
        for i in 0..j {
            let t = cs[i] * hj[i] + sn[i] * hj[i + 1];
            hj[i + 1] = -sn[i] * hj[i] + cs[i] * hj[i + 1];
            hj[i] = t;
        }
        let r = hj[j].hypot(hj[j + 1]);
        let (c, s) = if r == 0.0 {
            (1.0, 0.0)
        } else {
            (hj[j] / r, hj[j + 1] / r)
        };
        cs.push(c);
        sn.push(s);
        hj[j] = r;
        hj[j + 1] = 0.0;
        g.push(-s * g[j]);
        g[j] *= c;
        hcols.push(hj);
        rel = g[j + 1].abs() / beta;
        if !rel.is_finite() {
            break;
        }
        if rel <= rtol || un <= 1e-300 {
            break;
        }
        q.push(u.iter().map(|v| v / un).collect());
    }
    // Back substitution on the rotated Hessenberg (upper triangular) system.
    let m = hcols.len();
    let mut yv = vec![0.0; m];
    for i in (0..m).rev() {
        let mut t = g[i];
        for (k, yk) in yv.iter().enumerate().skip(i + 1) {
            t -= hcols[k][i] * yk;
        }
        yv[i] = t / hcols[i][i];
    }
    let mut x = vec![0.0; n];
    for (i, yi) in yv.iter().enumerate() {
        for (xv, qv) in x.iter_mut().zip(&q[i]) {
            *xv += yi * qv;
        }
    }
    Ok(GmresOutcome {
        x,
        iterations,
        relative_residual: rel,
        converged: rel <= rtol,
    })
}

/// An estimate of the spectral radius of the n × n operator `apply` (one vector at a time)
/// from `steps` Arnoldi steps: the largest |θ| of the Ritz values. Extreme eigenvalues
/// converge first, so a few dozen steps find the fastest time scale of a stiff system. A
/// Ritz value lies in the field of values: below the radius when the steps have not
/// resolved it, and for a strongly non-normal operator possibly above it.
pub fn spectral_radius_estimate(
    n: usize,
    steps: usize,
    apply: &mut dyn FnMut(&[f64]) -> Vec<f64>,
) -> f64 {
    let mut noise = Noise(0xD1B5_4A32_D192_ED03);
    let mut q: Vec<Vec<f64>> = orthonormalize(
        &[],
        vec![(0..n).map(|_| noise.next()).collect()],
        Some(&mut noise),
    );
    let mut w: Vec<Vec<f64>> = Vec::new();
    for _ in 0..steps.min(n) {
        let Some(last) = q.last() else { break };
        let img = apply(last);
        w.push(img.clone());
        if q.len() == steps.min(n) {
            break;
        }
        let nq = orthonormalize(&q, vec![img], Some(&mut noise));
        if nq.is_empty() {
            break;
        }
        q.extend(nq);
    }
    let j = w.len();
    let h = Mat::from_fn(j, j, |r, c| dot(&q[r], &w[c]));
    if !h.is_all_finite() {
        return f64::NAN;
    }
    ritz(&h).map_or(f64::NAN, |(t, _, _)| t.first().map_or(0.0, |z| z.norm()))
}

/// A dense matrix as a block operator (for tests and for a transition matrix that is
/// already formed).
pub fn dense_operator(
    a: MatRef<'_, f64>,
) -> impl FnMut(&[Vec<f64>]) -> Result<Vec<Vec<f64>>, std::convert::Infallible> + '_ {
    move |block: &[Vec<f64>]| {
        Ok(block
            .iter()
            .map(|x| {
                let mut y = vec![0.0; a.nrows()];
                for (j, xj) in x.iter().enumerate() {
                    let col = a.col(j);
                    for (i, yi) in y.iter_mut().enumerate() {
                        *yi += col[i] * xj;
                    }
                }
                y
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::solvers::DenseSolveCore;

    /// A random real matrix with planted eigenvalues: S diag-blocks S⁻¹ with S well
    /// conditioned (I + small noise).
    fn planted(values: &[c64], n: usize, seed: u64) -> Mat<f64> {
        let mut noise = Noise(seed);
        let mut d = Mat::<f64>::zeros(n, n);
        let mut i = 0;
        for z in values {
            if z.im > 0.0 {
                d[(i, i)] = z.re;
                d[(i + 1, i + 1)] = z.re;
                d[(i, i + 1)] = z.im;
                d[(i + 1, i)] = -z.im;
                i += 2;
            } else if z.im == 0.0 {
                d[(i, i)] = z.re;
                i += 1;
            }
        }
        while i < n {
            d[(i, i)] = 0.05 * noise.next();
            i += 1;
        }
        let s = Mat::from_fn(n, n, |r, c| (r == c) as u8 as f64 + 0.1 * noise.next());
        let si = s.partial_piv_lu().inverse();
        &s * &d * &si
    }

    #[test]
    fn dominant_pairs_match_the_dense_eigenvalues() {
        let planted_values = [
            c64::new(0.97, 0.12),
            c64::new(-0.9, 0.0),
            c64::new(0.3, 0.8),
            c64::new(0.6, 0.0),
            c64::new(0.0, 0.55),
        ];
        let n = 150;
        let a = planted(&planted_values, n, 7);
        let mut op = dense_operator(a.as_ref());
        let mut o = EigenOptions::new(8);
        o.block = 4;
        let r = dominant_eigenpairs(n, &o, &mut op).unwrap();
        let dense = crate::eigen::eigenpairs(a.as_ref()).unwrap();
        let mut d: Vec<c64> = dense.values.clone();
        d.sort_by(|x, y| y.norm().total_cmp(&x.norm()).then(y.im.total_cmp(&x.im)));
        assert!(r.converged.iter().all(|&c| c), "{:?}", r.residuals);
        assert!(r.values.len() >= 8);
        for (k, z) in r.values.iter().enumerate() {
            let nearest = d
                .iter()
                .map(|w| (w - z).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 1e-10,
                "Ritz value {k} {z} off the spectrum by {nearest}"
            );
            assert!(
                (z.norm() - d[k].norm()).abs() < 1e-10,
                "{k}: {z} vs {}",
                d[k]
            );
            // The guarantee: nothing outside the set is larger.
        }
        let smallest = r
            .values
            .iter()
            .map(|z| z.norm())
            .fold(f64::INFINITY, f64::min);
        assert!(d[r.values.len()..]
            .iter()
            .all(|w| w.norm() <= smallest + 1e-12));
    }

    #[test]
    fn gmres_solves_a_shifted_system() {
        let n = 60;
        let a = planted(&[c64::new(0.95, 0.2), c64::new(0.5, 0.0)], n, 3);
        let m = Mat::from_fn(n, n, |i, j| a[(i, j)] - (i == j) as u8 as f64);
        let xs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| m[(i, j)] * xs[j]).sum())
            .collect();
        let mut op = |x: &[f64]| -> Result<Vec<f64>, ()> {
            Ok((0..n)
                .map(|i| (0..n).map(|j| m[(i, j)] * x[j]).sum())
                .collect())
        };
        let out = gmres(&b, 1e-13, 200, &mut op).unwrap();
        assert!(out.converged);
        let err = xs
            .iter()
            .zip(&out.x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-11, "{err}");
    }

    #[test]
    fn the_radius_estimate_finds_the_fastest_scale() {
        let n = 300;
        // Stiff: a cluster at −400, a spread down to −1.
        let a = Mat::from_fn(n, n, |i, j| {
            if i == j {
                if i < 20 {
                    -400.0
                } else {
                    -1.0 - (i as f64) * 0.3
                }
            } else if j == i + 1 && i >= 20 {
                0.5
            } else {
                0.0
            }
        });
        let r = spectral_radius_estimate(n, 30, &mut |x: &[f64]| {
            (0..n)
                .map(|i| (0..n).map(|j| a[(i, j)] * x[j]).sum())
                .collect()
        });
        assert!((r - 400.0).abs() < 1e-6 * 400.0, "{r}");
    }
}
#[cfg(test)]
mod restarts {
    use super::*;

    /// The n × n matrix of 2 × 2 blocks r (cos θ, sin θ; −sin θ, cos θ), (r, θ) =
    /// `pair(i, noise)` for the block at row i, in the non-orthogonal basis S = I +
    /// `skew`·noise (S A S⁻¹), with its dense eigenvalues, largest |z| first.
    fn rotations_in_skew_basis(
        n: usize,
        noise: &mut Noise,
        skew: f64,
        mut pair: impl FnMut(usize, &mut Noise) -> (f64, f64),
    ) -> (Mat<f64>, Vec<c64>) {
        use faer::linalg::solvers::DenseSolveCore;
        let mut a = Mat::<f64>::zeros(n, n);
        let mut i = 0;
        while i + 1 < n {
            let (r, th) = pair(i, noise);
            a[(i, i)] = r * th.cos();
            a[(i + 1, i + 1)] = r * th.cos();
            a[(i, i + 1)] = r * th.sin();
            a[(i + 1, i)] = -r * th.sin();
            i += 2;
        }
        let s = Mat::from_fn(n, n, |r, c| (r == c) as u8 as f64 + skew * noise.next());
        let si = s.partial_piv_lu().inverse();
        let a = &s * &a * &si;
        let mut d = crate::eigen::eigenpairs(a.as_ref()).unwrap().values;
        d.sort_by(|x, y| y.norm().total_cmp(&x.norm()).then(y.im.total_cmp(&x.im)));
        (a, d)
    }

    /// A crowded spectrum like a rotor's: 100 conjugate pairs with moduli from 0.99 down,
    /// the rest small, in a non-orthogonal basis. The basis (2k + 4b = 144) is far below
    /// n = 400, so the 40 wanted converge only through thick restarts.
    #[test]
    fn restarted_iterations_converge_on_a_crowded_spectrum() {
        let n = 400;
        let (a, d) = rotations_in_skew_basis(n, &mut Noise(5), 0.05, |i, noise| {
            let r = if i < 200 {
                0.99 - 0.002 * i as f64
            } else {
                0.05 * noise.next()
            };
            (r, 0.1 + 0.013 * i as f64)
        });
        let mut op = dense_operator(a.as_ref());
        let r = dominant_eigenpairs(n, &EigenOptions::new(40), &mut op).unwrap();
        assert!(r.restarts > 0);
        assert!(r.converged.iter().all(|&c| c), "{:?}", r.residuals);
        for (k, z) in r.values.iter().enumerate() {
            let nearest = d
                .iter()
                .map(|w| (w - z).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < 1e-10, "{k}: {z} off by {nearest:e}");
            assert!(
                (z.norm() - d[k].norm()).abs() < 1e-10,
                "{k}: {z} vs {}",
                d[k]
            );
        }
    }
    /// Nine blades' spectrum in miniature: 90 conjugate pairs within 0.003 of the unit
    /// circle at angles all round it, the rest below 0.9, in a non-orthogonal basis. The
    /// cluster is larger than the first basis (2k + 4b = 144 for k = 40): restarting
    /// alone never separates it, growing the basis does, to the dense eigenvalues.
    #[test]
    fn a_cluster_larger_than_the_basis_converges_by_growing_it() {
        let n = 600;
        let (a, d) = rotations_in_skew_basis(n, &mut Noise(11), 0.2, |i, noise| {
            let p = i / 2;
            let r = if p < 90 {
                0.99999 - 0.003 * (p as f64 / 90.0) + 1e-5 * noise.next()
            } else {
                0.9 * (1.0 - (p - 90) as f64 / 210.0) + 0.01 * noise.next()
            };
            (r, 0.05 + 2.39996 * p as f64 % std::f64::consts::PI)
        });

        let o = EigenOptions::new(40);
        let r = dominant_eigenpairs(n, &o, &mut dense_operator(a.as_ref())).unwrap();
        assert!(r.basis > 144, "{}", r.basis);
        assert!(r.converged.iter().all(|&c| c), "{:?}", r.residuals);
        for (k, z) in r.values.iter().enumerate() {
            assert!(
                (z.norm() - d[k].norm()).abs() < 1e-10,
                "{k}: {z} vs {}",
                d[k]
            );
        }
        let bound = r
            .values
            .iter()
            .map(|z| z.norm())
            .fold(f64::INFINITY, f64::min);
        assert!(d[r.values.len()].norm() <= bound);

        // The same budget without growth: the 40 do not converge.
        let mut fixed = o;
        fixed.basis_limit = 1;
        fixed.max_applications = 4 * r.applications;
        let f = dominant_eigenpairs(n, &fixed, &mut dense_operator(a.as_ref())).unwrap();
        assert_eq!(f.basis, 144);
        assert!(
            f.converged.iter().any(|&c| !c),
            "{} applications",
            f.applications
        );
    }
}
