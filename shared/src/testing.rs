//! Contract checks for users' own models and farms, and the harness every shipped model
//! and farm is tested with.
//!
//! - [`check_system`]: what fast Floquet theory and the column farm rely on from a
//!   [`PeriodicSystem`] (names and lengths, finite right-hand side, the blade symmetry of F
//!   and the invariance of the trim integrands under the blade shift, columns of a block
//!   independent of each other, the same answer at block width 1 and `CHUNK_WIDTH`, and,
//!   where the system has one, a tangent right-hand side that is the derivative of the
//!   right-hand side).
//! - [`check_farm`]: a [`Farm`] returns, for the same batch, bit-for-bit what
//!   [`SequentialFarm`] returns, for every batch shape (one column, a padded last chunk,
//!   several chunks), and reports non-finite columns exactly as it does.

use crate::columns::{ColumnBatch, IntegrationPlan, CHUNK_WIDTH};
use crate::farm::{Farm, FarmError, SequentialFarm};
use crate::system::PeriodicSystem;
use faer::{MatMut, MatRef};

/// The part of a contract that failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Contract {
    /// Name lists, initial guess, symmetry size and frequency states agree with the sizes.
    Layout,
    /// F and h are finite at the initial guess.
    Finite,
    /// F(ψ + 2π/Q, P x, c) = P F(ψ, x, c).
    Symmetry,
    /// h(ψ + 2π/Q, P x, c) = h(ψ, x, c).
    TrimIntegrandInvariance,
    /// A column's result does not depend on the other columns of its block.
    ColumnIndependence,
    /// Width 1 and width `CHUNK_WIDTH` give the same column (to round-off).
    BlockWidth,
    /// A farm returned other results, or another error, than the sequential farm.
    FarmResults,
    /// `tangent_block`'s point column is the right-hand side, its directions the
    /// directional derivatives (against central differences of `rhs_block`), and
    /// `trim_error_tangent` the derivative of `trim_error`.
    Tangent,
}

/// A contract check that failed: which, and what was seen.
#[derive(Clone, Debug, PartialEq)]
pub struct ContractViolation {
    pub contract: Contract,
    pub detail: String,
}

impl std::fmt::Display for ContractViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}: {}", self.contract, self.detail)
    }
}

impl std::error::Error for ContractViolation {}

fn violation(contract: Contract, detail: String) -> ContractViolation {
    ContractViolation { contract, detail }
}

/// What [`check_system`] measured where it passed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SystemReport {
    /// Largest ‖F(ψ + ΔT, P x, c) − P F(ψ, x, c)‖∞ / max(‖F‖∞, 1) over the sample points.
    pub symmetry_defect: f64,
    /// The same for the trim integrands.
    pub integrand_defect: f64,
    /// Largest relative difference between width 1 and width `CHUNK_WIDTH`.
    pub width_defect: f64,
    /// Largest ‖tangent − difference quotient‖∞ / max(‖difference quotient‖∞, 1e-12) of a
    /// direction (F and h), and of the trim error's derivative; None without tangents.
    pub tangent_defect: Option<f64>,
}

/// Tolerance of the tangent check: Richardson-extrapolated central differences (relative
/// steps `DIFFERENCE_STEP` and twice it) are good to about 1e-9 on the shipped models;
/// a wrong or missing derivative term shows at O(1).
pub const TANGENT_TOLERANCE: f64 = 1e-6;

/// The tangent check's difference step along its directions (scaled by max(|v|, 1)).
/// Small, because the ONERA stall terms have kinks in α: a step that straddles one at a
/// station gives a quotient far from the one-sided derivatives. With 1800 stations (nine
/// blades of 200 elements) a step of 1e-6 always straddled one (defects 2e-3 to 5e-2 on
/// a different lift state at 199 and 200 elements); at 1e-7 the same checks agree to
/// 5e-11, at 1e-8 to 5e-10 (rounding): the derivatives were right, the step was not.
const DIFFERENCE_STEP: f64 = 1e-7;

/// Relative tolerance of the symmetry and block-width checks: far above the round-off of a
/// trigonometric model evaluated at ψ and ψ + ΔT, far below any modelling error.
pub const CONTRACT_TOLERANCE: f64 = 1e-9;

/// A fixed pseudo-random sequence in [-1, 1] (the same on every machine).
struct Pattern(u64);

impl Pattern {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        2.0 * r - 1.0
    }
}

/// F and h of `w` columns (column-major) at `t`.
fn eval<S: PeriodicSystem>(
    system: &S,
    t: f64,
    x: &[f64],
    c: &[f64],
    w: usize,
) -> (Vec<f64>, Vec<f64>) {
    let (n, nc, k) = (system.states(), system.controls(), system.trim_integrands());
    let mut dx = vec![0.0; n * w];
    let mut h = vec![0.0; k * w];
    let mut ws = system.workspace(w);
    system.rhs_block(
        t,
        MatRef::from_column_major_slice(x, n, w),
        MatRef::from_column_major_slice(c, nc, w),
        MatMut::from_column_major_slice_mut(&mut dx, n, w),
        MatMut::from_column_major_slice_mut(&mut h, k, w),
        &mut ws,
    );
    (dx, h)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let d = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    d / max_abs(a).max(1.0)
}

/// Checks the [`PeriodicSystem`] contract at the initial guess and at points near it
/// (relative perturbations of 1e-3, a fixed pattern). Returns the defects measured, or the
/// first contract that fails.
pub fn check_system<S: PeriodicSystem>(system: &S) -> Result<SystemReport, ContractViolation> {
    use Contract::*;
    let (n, nc, k) = (system.states(), system.controls(), system.trim_integrands());
    let layout = |d: String| Err(violation(Layout, d));
    let sym = system.symmetry();
    if sym.states() != n {
        return layout(format!(
            "the symmetry has {} states, the system {n}",
            sym.states()
        ));
    }
    for (what, got, want) in [
        ("state_names", system.state_names().len(), n),
        ("control_names", system.control_names().len(), nc),
        (
            "trim_integrand_names",
            system.trim_integrand_names().len(),
            k,
        ),
    ] {
        if got != want {
            return layout(format!("{what} has {got} entries, expected {want}"));
        }
    }
    if let Some(&bad) = system.frequency_states().iter().find(|&&i| i >= n) {
        return layout(format!("frequency state {bad} is not a state (N = {n})"));
    }
    let (x0, c0) = system.initial_guess();
    if x0.len() != n || c0.len() != nc {
        return layout(format!(
            "the initial guess has {} states and {} controls, expected {n} and {nc}",
            x0.len(),
            c0.len()
        ));
    }
    let (f0, h0) = eval(system, 0.0, &x0, &c0, 1);
    if let Some(i) = f0.iter().chain(&h0).position(|v| !v.is_finite()) {
        return Err(violation(
            Finite,
            format!("row {i} of [F; h] is not finite at the initial guess, psi = 0"),
        ));
    }

    // Sample points: the guess and CHUNK_WIDTH - 1 perturbations of it, as one block.
    let w = CHUNK_WIDTH;
    let mut pat = Pattern(0x243F_6A88_85A3_08D3);
    let mut xs = Vec::with_capacity(n * w);
    let mut cs = Vec::with_capacity(nc * w);
    for j in 0..w {
        let amp = if j == 0 { 0.0 } else { 1e-3 };
        xs.extend(x0.iter().map(|v| v + amp * pat.next() * v.abs().max(1.0)));
        cs.extend(c0.iter().map(|v| v + amp * pat.next() * v.abs().max(1.0)));
    }
    let dt = sym.fast_interval();
    let mut report = SystemReport::default();
    for &t in &[0.0, 0.37, 1.9, 4.4] {
        let (f, h) = eval(system, t, &xs, &cs, w);
        // Column independence: column j again with every other column replaced.
        // The block rotated by one column: every column gets other neighbours.
        let mut others = xs[n..].to_vec();
        others.extend_from_slice(&xs[..n]);
        let mut other_c = cs[nc..].to_vec();
        other_c.extend_from_slice(&cs[..nc]);
        for (slot, src) in [(0usize, 0usize), (w - 1, 1)] {
            let mut xb = others.clone();
            let mut cb = other_c.clone();
            xb[slot * n..(slot + 1) * n].copy_from_slice(&xs[src * n..(src + 1) * n]);
            cb[slot * nc..(slot + 1) * nc].copy_from_slice(&cs[src * nc..(src + 1) * nc]);
            let (fb, hb) = eval(system, t, &xb, &cb, w);
            let (fa, ha) = (&f[src * n..(src + 1) * n], &h[src * k..(src + 1) * k]);
            let (fb, hb) = (&fb[slot * n..(slot + 1) * n], &hb[slot * k..(slot + 1) * k]);
            if rel_diff(fa, fb) > CONTRACT_TOLERANCE || rel_diff(ha, hb) > CONTRACT_TOLERANCE {
                return Err(violation(
                    ColumnIndependence,
                    format!(
                        "psi = {t}: column {src} changed by {:.3e} (relative) when the other \
                         columns of its block changed",
                        rel_diff(fa, fb).max(rel_diff(ha, hb))
                    ),
                ));
            }
        }
        for j in 0..w {
            let xj = &xs[j * n..(j + 1) * n];
            let cj = &cs[j * nc..(j + 1) * nc];
            let (fj, hj) = (&f[j * n..(j + 1) * n], &h[j * k..(j + 1) * k]);
            // Block width.
            let (f1, h1) = eval(system, t, xj, cj, 1);
            let wd = rel_diff(fj, &f1).max(rel_diff(hj, &h1));
            report.width_defect = report.width_defect.max(wd);
            if wd > CONTRACT_TOLERANCE {
                return Err(violation(
                    BlockWidth,
                    format!("psi = {t}, column {j}: width 1 and width {w} differ by {wd:.3e}"),
                ));
            }
            // Symmetry: F(t + ΔT, P x, c) = P F(t, x, c), h invariant (not claimed by a
            // system whose blades differ).
            if system.fast_unsupported().is_some() {
                continue;
            }
            let mut px = vec![0.0; n];
            sym.apply(xj, &mut px);
            let (fs, hs) = eval(system, t + dt, &px, cj, 1);
            let mut pf = vec![0.0; n];
            sym.apply(fj, &mut pf);
            let sd = rel_diff(&pf, &fs);
            report.symmetry_defect = report.symmetry_defect.max(sd);
            if sd > CONTRACT_TOLERANCE {
                let row = (0..n)
                    .max_by(|&a, &b| (pf[a] - fs[a]).abs().total_cmp(&(pf[b] - fs[b]).abs()))
                    .unwrap_or(0);
                return Err(violation(
                    Symmetry,
                    format!(
                        "psi = {t}, point {j}: F(psi + 2pi/Q, P x, c) differs from P F(psi, x, c) \
                         by {sd:.3e} (relative), most in row {row} ({})",
                        system.state_names().get(row).cloned().unwrap_or_default()
                    ),
                ));
            }
            let hd = rel_diff(hj, &hs);
            report.integrand_defect = report.integrand_defect.max(hd);
            if hd > CONTRACT_TOLERANCE {
                return Err(violation(
                    TrimIntegrandInvariance,
                    format!(
                        "psi = {t}, point {j}: h(psi + 2pi/Q, P x, c) differs from h(psi, x, c) \
                         by {hd:.3e} (relative)"
                    ),
                ));
            }
        }
    }
    if system.tangent_unsupported().is_none() {
        report.tangent_defect = Some(check_tangent(system, &xs[n..2 * n], &cs[nc..2 * nc])?);
    }
    Ok(report)
}

/// The tangent contract at the point (x, c): `CHUNK_WIDTH` pseudo-random directions scaled
/// by max(|v|, 1), at four azimuths, against central differences of `rhs_block` at width 1,
/// and the trim error's derivative against central differences of `trim_error`.
fn check_tangent<S: PeriodicSystem>(
    system: &S,
    x: &[f64],
    c: &[f64],
) -> Result<f64, ContractViolation> {
    let (n, nc, k) = (system.states(), system.controls(), system.trim_integrands());
    let l = CHUNK_WIDTH;
    let w = 1 + l;
    let mut pat = Pattern(0xA409_3822_299F_31D0);
    let mut xb = x.to_vec();
    let mut cb = c.to_vec();
    for _ in 0..l {
        xb.extend(x.iter().map(|v| pat.next() * v.abs().max(1.0)));
        cb.extend(c.iter().map(|v| pat.next() * v.abs().max(1.0)));
    }
    let mut ws = system.workspace(w);
    let mut worst = 0.0f64;
    let fail = |d: String| Err(violation(Contract::Tangent, d));
    for &t in &[0.0, 0.37, 1.9, 4.4] {
        let mut dx = vec![0.0; n * w];
        let mut h = vec![0.0; k * w];
        system.tangent_block(
            t,
            MatRef::from_column_major_slice(&xb, n, w),
            MatRef::from_column_major_slice(&cb, nc, w),
            MatMut::from_column_major_slice_mut(&mut dx, n, w),
            MatMut::from_column_major_slice_mut(&mut h, k, w),
            &mut ws,
        );
        let (f0, h0) = eval(system, t, x, c, 1);
        let d0 = rel_diff(&f0, &dx[..n]).max(rel_diff(&h0, &h[..k]));
        if d0 > CONTRACT_TOLERANCE {
            return fail(format!(
                "psi = {t}: the point column of tangent_block differs from rhs_block by {d0:.3e}"
            ));
        }
        for j in 1..w {
            // Central differences at steps 2δ and δ, Richardson-extrapolated: error
            // O(δ⁴) (the ONERA states' third derivatives are large enough that a plain
            // central difference at δ = 1e-6 is off by 1e-6 on the largest model).
            let central = |step: f64| -> Vec<f64> {
                let at = |sign: f64| {
                    let xp: Vec<f64> = (0..n).map(|i| x[i] + sign * step * xb[j * n + i]).collect();
                    let cp: Vec<f64> = (0..nc)
                        .map(|i| c[i] + sign * step * cb[j * nc + i])
                        .collect();
                    eval(system, t, &xp, &cp, 1)
                };
                let ((fp, hp), (fm, hm)) = (at(1.0), at(-1.0));
                fp.iter()
                    .zip(&fm)
                    .chain(hp.iter().zip(&hm))
                    .map(|(a, b)| (a - b) / (2.0 * step))
                    .collect()
            };
            let (coarse, fine) = (central(2.0 * DIFFERENCE_STEP), central(DIFFERENCE_STEP));
            let fd: Vec<f64> = coarse
                .iter()
                .zip(&fine)
                .map(|(a, b)| (4.0 * b - a) / 3.0)
                .collect();
            let tan: Vec<f64> = dx[j * n..(j + 1) * n]
                .iter()
                .chain(&h[j * k..(j + 1) * k])
                .copied()
                .collect();
            let scale = max_abs(&fd).max(1e-12);
            let (row, err) = tan
                .iter()
                .zip(&fd)
                .map(|(a, b)| (a - b).abs())
                .enumerate()
                .fold((0, 0.0), |m, (i, e)| if e > m.1 { (i, e) } else { m });
            let d = err / scale;
            worst = worst.max(d);
            if d > TANGENT_TOLERANCE {
                let name = if row < n {
                    system.state_names().get(row).cloned().unwrap_or_default()
                } else {
                    format!("trim integrand {}", row - n + 1)
                };
                return fail(format!(
                    "psi = {t}, direction {j}: the tangent differs from central differences by {d:.3e} (relative), most in row {row} ({name}): {} against {}",
                    tan[row], fd[row]
                ));
            }
        }
    }
    // The trim error's derivative, at the point's integrands.
    let (_, means) = eval(system, 0.37, x, c, 1);
    for j in 1..w {
        let dm: Vec<f64> = means
            .iter()
            .map(|m| pat.next() * m.abs().max(1.0))
            .collect();
        let dc = &cb[j * nc..(j + 1) * nc];
        let mut dd = vec![0.0; nc];
        system.trim_error_tangent(&means, c, &dm, dc, &mut dd);
        let step = 1e-6;
        let at = |sign: f64| {
            let m: Vec<f64> = means
                .iter()
                .zip(&dm)
                .map(|(a, b)| a + sign * step * b)
                .collect();
            let cc: Vec<f64> = c.iter().zip(dc).map(|(a, b)| a + sign * step * b).collect();
            let mut e = vec![0.0; nc];
            system.trim_error(&m, &cc, &mut e);
            e
        };
        let (ep, em) = (at(1.0), at(-1.0));
        let fd: Vec<f64> = ep
            .iter()
            .zip(&em)
            .map(|(a, b)| (a - b) / (2.0 * step))
            .collect();
        let d = rel_diff(&fd, &dd) * max_abs(&fd).max(1.0) / max_abs(&fd).max(1e-12);
        worst = worst.max(d);
        if d > TANGENT_TOLERANCE {
            return fail(format!(
                "direction {j}: trim_error_tangent differs from central differences by {d:.3e}"
            ));
        }
    }
    Ok(worst)
}

/// Columns near the system's initial guess: column j perturbed by 1e-3 (relative) in a
/// fixed pattern, column 0 unperturbed.
pub fn sample_batch<S: PeriodicSystem>(system: &S, count: usize) -> ColumnBatch {
    let (x0, c0) = system.initial_guess();
    let rows = x0.len() + c0.len();
    let mut pat = Pattern(0x1319_8A2E_0370_7344);
    let mut data = Vec::with_capacity(rows * count);
    for j in 0..count {
        let amp = if j == 0 { 0.0 } else { 1e-3 };
        data.extend(
            x0.iter()
                .chain(&c0)
                .map(|v| v + amp * pat.next() * v.abs().max(1.0)),
        );
    }
    ColumnBatch::new(rows, count, data)
}

/// The farm conformance suite: `farm` must return for each batch bit-for-bit what
/// [`SequentialFarm`] returns (batches of 1, `CHUNK_WIDTH` - 1, `CHUNK_WIDTH`,
/// `CHUNK_WIDTH` + 1 and 3 `CHUNK_WIDTH` + 5 columns, one of them twice, and tangent
/// batches of 1, `CHUNK_WIDTH` + 3 and 3 `CHUNK_WIDTH` directions where the system has a
/// tangent model), the same
/// `FarmError::NonFinite` for batches with non-finite columns (in one chunk; in two chunks,
/// where the lower one is reported; a one-column batch), and keep working afterwards.
/// Returns the number of batches compared.
pub fn check_farm<S: PeriodicSystem>(
    system: &S,
    farm: &mut dyn Farm,
    plan: &IntegrationPlan,
) -> Result<usize, ContractViolation> {
    let mut reference = SequentialFarm::new(system);
    let w = CHUNK_WIDTH;
    let mut batches: Vec<ColumnBatch> = [1, w - 1, w, w + 1, 3 * w + 5, w + 1]
        .iter()
        .map(|&c| sample_batch(system, c))
        .collect();
    let rows = batches[0].rows;
    let poison = |count: usize, bad: &[(usize, f64)]| {
        let mut b = sample_batch(system, count);
        for &(col, v) in bad {
            b.data[col * rows] = v;
        }
        b
    };
    // Non-finite: two chunks fail (the lower one is reported), one column alone, and a
    // huge value that may overflow only after some steps.
    batches.push(poison(
        3 * w + 2,
        &[(2 * w + 1, f64::NAN), (w + 2, f64::NAN)],
    ));
    batches.push(poison(1, &[(0, f64::NAN)]));
    batches.push(poison(2 * w, &[(w + 3, 1e300), (2 * w - 1, f64::NAN)]));
    batches.push(sample_batch(system, 2 * w + 3));
    let poisoned = 6..9;
    // Tangent batches (the variational equations at a point), where the system has them:
    // one direction, a padded last chunk, several chunks.
    if system.tangent_unsupported().is_none() {
        for count in [1, w + 3, 3 * w] {
            let point = sample_batch(system, 2).column(1).to_vec();
            let dirs = sample_batch(system, count + 1);
            let data: Vec<f64> = dirs.data[rows..]
                .iter()
                .zip(point.iter().cycle())
                .map(|(d, p)| d - p)
                .collect();
            batches.push(ColumnBatch::tangents(point, count, data));
        }
    }
    for (i, b) in batches.iter().enumerate() {
        let want = reference.integrate(plan, b);
        if poisoned.contains(&i) && want.is_ok() {
            return Err(violation(
                Contract::FarmResults,
                format!("batch {i}: the sequential farm integrated a non-finite column"),
            ));
        }
        let got = farm.integrate(plan, b);
        match (&want, &got) {
            (Ok(a), Ok(g)) => {
                let same = a.rows == g.rows
                    && a.count == g.count
                    && a.data.len() == g.data.len()
                    && a.data
                        .iter()
                        .zip(&g.data)
                        .all(|(x, y)| x.to_bits() == y.to_bits());
                if !same {
                    let first = a
                        .data
                        .iter()
                        .zip(&g.data)
                        .position(|(x, y)| x.to_bits() != y.to_bits());
                    return Err(violation(
                        Contract::FarmResults,
                        format!(
                            "batch {i} ({} columns): results differ from the sequential farm \
                             (first at value {first:?}; {}x{} against {}x{})",
                            b.count, g.rows, g.count, a.rows, a.count
                        ),
                    ));
                }
            }
            (Err(FarmError::NonFinite(a)), Err(FarmError::NonFinite(g))) if a == g => {}
            _ => {
                let show = |r: &Result<_, FarmError>| match r {
                    Ok(_) => "results".to_string(),
                    Err(e) => format!("error `{e}`"),
                };
                return Err(violation(
                    Contract::FarmResults,
                    format!(
                        "batch {i} ({} columns): the sequential farm gives {}, this farm {}",
                        b.count,
                        show(&want),
                        show(&got)
                    ),
                ));
            }
        }
    }
    Ok(batches.len())
}
