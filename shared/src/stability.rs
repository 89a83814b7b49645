//! Stability from the equivalent Floquet transition matrix (EFTM) and the reliability
//! figures of the paper.
//!
//! - EFTM F = Pᵀ Φ11 (rotor-model spec §8; the paper's "[P φ(ΔT)]"), a row permutation
//!   of Φ11; for the classical theory F = Φ11 = φ(2π), the FTM itself.
//! - Eq. (15): damping σ̄ = (Q/2π) ln|z̄|, frequency ξ̄ = (Q/2π) arg z̄ + jQ, full-period
//!   multiplier z = z̄^Q (Eq. 14).
//! - The integer j by the derivative-to-state ratio of the eigenvector's dominant
//!   component (the paper's adaptation of its Ref. 4): ρ = (A(0) v)_d / v_d,
//!   j = round((Im ρ − ξ̄)/Q).
//! - Eq. (32) Jacobian condition number from the SVD; Eq. (34) eigenvalue condition
//!   ‖x‖‖y‖/|yᵀx| with Fᵀy = λy; Eq. (35) residual ‖Fx − λx‖/‖λx‖.

use crate::permutation::BladeShift;
use faer::{c64, Mat, MatRef};
use std::f64::consts::PI;

/// F = Pᵀ Φ11: row r of Φ11 becomes row `source(r)`… inverted: (Pᵀ x)[source(r)] = x[r].
pub fn eftm(phi11: MatRef<'_, f64>, shift: &BladeShift) -> Mat<f64> {
    let n = phi11.nrows();
    assert_eq!(shift.states(), n);
    let mut f = Mat::<f64>::zeros(n, n);
    for r in 0..n {
        let dst = shift.source(r);
        for j in 0..n {
            f[(dst, j)] = phi11[(r, j)];
        }
    }
    f
}

/// Eq. (32): σ_max / σ_min.
pub fn condition_number(a: MatRef<'_, f64>) -> f64 {
    match a.singular_values() {
        Ok(sv) if !sv.is_empty() => {
            let max = sv.iter().cloned().fold(0.0, f64::max);
            let min = sv.iter().cloned().fold(f64::INFINITY, f64::min);
            if min > 0.0 {
                max / min
            } else {
                f64::INFINITY
            }
        }
        _ => f64::NAN,
    }
}

pub use crate::eigen::{eigenpairs, residual_bound, Cluster, Eigenpairs};

fn cnorm(v: impl Iterator<Item = c64>) -> f64 {
    v.map(|z| z.norm_sqr()).sum::<f64>().sqrt()
}

/// Eq. (34): ‖x‖‖y‖ / |yᵀx| (1 for a normal matrix, large near a defective one).
pub fn eigenvalue_condition(x: &[c64], y: &[c64]) -> f64 {
    let dot: c64 = x.iter().zip(y).map(|(a, b)| a * b).sum();
    cnorm(x.iter().copied()) * cnorm(y.iter().copied()) / dot.norm()
}

/// Eq. (35): ‖A x − λ x‖ / ‖λ x‖.
pub fn eigenpair_residual(a: MatRef<'_, f64>, lambda: c64, x: &[c64]) -> f64 {
    crate::eigen::abs_residual(a, false, lambda, x) / lambda.norm()
}

/// One Floquet mode from the EFTM.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// z̄, eigenvalue of the EFTM (of the FTM for the classical theory).
    pub eigenvalue: c64,
    /// z = z̄^Q, the full-period Floquet multiplier.
    pub multiplier: c64,
    /// σ̄ = (Q/2π) ln|z̄|, per rev.
    pub damping: f64,
    /// ξ̄ = (Q/2π) arg z̄ ∈ (−Q/2, Q/2], per rev.
    pub principal_frequency: f64,
    /// ξ̄ + jQ with j from the eigenvector-derivative rule, per rev.
    pub frequency: f64,
    /// j.
    pub harmonic: i64,
    /// Im ρ, the derivative-to-state ratio's estimate of the rotating-frame frequency.
    pub rotating_frequency: f64,
    /// The inter-blade phase index p ∈ (−Q/2, Q/2] (0 collective, +1 progressive, −1
    /// regressive), read off the eigenvector in both theories: blade 2 lags blade 1 by
    /// 2πp/Q on the member with Im ρ > 0. 0 without blade symmetry.
    pub phase_index: i64,
    /// The frequency in both frames (per rev), whichever frame the theory's own
    /// `frequency` is in: nonrotating = rotating + p on the member with positive frequency.
    pub frame_frequency: FrameFrequency,
    /// Eq. (34).
    pub condition: f64,
    /// Eq. (35).
    pub residual: f64,
    /// The largest Eq. (35) residual a backward-stable eigenpair may have here,
    /// 64 n ε ‖F‖ / |z̄|: a residual above it marks the vector as unreliable.
    pub residual_bound: f64,
    /// State index of the dominant component used to resolve j.
    pub dominant_state: usize,
    /// With several rotors: the rotor whose blades hold the dominant component (None for a
    /// shared state, and always None for one rotor).
    pub rotor: Option<usize>,
    /// The right eigenvector (unit 2-norm).
    pub vector: Vec<c64>,
    /// The cluster of near-equal eigenvalues z̄ this one belongs to (None if isolated):
    /// within a cluster the eigenvectors are a basis of the invariant subspace, and the
    /// condition number describes that basis, not an individually determined vector.
    pub cluster: Option<Cluster>,
}

/// A mode's frequency in the blade (rotating) and the multiblade (nonrotating) frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameFrequency {
    pub rotating: f64,
    pub nonrotating: f64,
    /// The eigenvector's blades are not turned copies of each other at the dominant state
    /// (stall modes, real multipliers of odd-Q rotors), or its shared states reach half the
    /// dominant one (wake modes): p and the frame split are then nominal.
    pub nominal: bool,
}

/// p from the eigenvector's blade-to-blade phase at its dominant state `d` (within blade
/// 1 and blade 2), on the member with Im ρ ≥ 0 (`rot` is Im ρ), and whether that reading is
/// only nominal: blade 2's component must be blade 1's turned by a multiple of 2π/Q (size
/// within a factor 2, phase within a quarter of the spacing), as in a symmetric blade mode.
/// Moved here from the rotor's labels, where it was checked against the fast theory's p on
/// the M = 94 and Q = 4 rotors.
///
/// With several rotors p is read within the rotor whose blades hold `d`.
fn blade_phase_index(x: &[c64], d: usize, blades: &BladeShift, rot: f64) -> (i64, bool) {
    let Some(rotor) = blades.rotor_of(d) else {
        let q = blades
            .rotor_blocks()
            .iter()
            .map(|b| b.blades)
            .max()
            .unwrap_or(1);
        return (0, q >= 2);
    };
    let b = &blades.rotor_blocks()[rotor];
    let q = b.blades as i64;
    let nb = b.states_per_blade;
    if q < 2 || nb == 0 {
        return (0, q >= 2);
    }
    let loc = b.offset + (d - b.offset) % nb;
    if x[loc].norm() == 0.0 {
        return (0, true);
    }
    let r = x[nb + loc] / x[loc];
    let turns = r.arg() * q as f64 / (2.0 * PI);
    let k = turns.round();
    // Forward flight makes the blades' amplitudes at ψ = 0 differ (flap modes of the M = 94
    // rotor: up to a factor 1.4), so the test asks for a turned copy only roughly.
    let nominal = !(0.5..=2.0).contains(&r.norm()) || (turns - k).abs() > 0.25;
    let k = k as i64;
    let k = if rot >= 0.0 || !rot.is_finite() {
        -k
    } else {
        k
    };
    let k = k.rem_euclid(q);
    (if 2 * k > q { k - q } else { k }, nominal)
}

/// Modes of the EFTM `f` over the shooting interval T = 2π·`revs` (ΔT for the fast theory,
/// T_c for the classical one), whose multipliers over the common period are the
/// eigenvalues to the power `power` (K, or 1 for the classical FTM).
///
/// `a0` is A(0) = ∂F/∂x on the periodic orbit at ψ = 0, `candidates` the states allowed as
/// dominant components when resolving the frequency's integer multiple, each with the weight
/// its component carries in that choice, and `blades` the
/// system's blade layout (its own symmetry, whatever the theory), from which the
/// inter-blade phase index p is read off the eigenvector. Sorted least damped first.
pub fn floquet_modes(
    f: MatRef<'_, f64>,
    revs: crate::permutation::Ratio,
    power: usize,
    a0: MatRef<'_, f64>,
    candidates: &[(usize, f64)],
    blades: &BladeShift,
) -> Result<Vec<Mode>, StabilityError> {
    let n = f.nrows();
    let ep = eigenpairs(f).map_err(StabilityError::Eigen)?;
    let bound = residual_bound(f);
    // 2π/T per rev (Q for one rotor's ΔT = 2π/Q), formed exactly from the fraction.
    let qf = revs.den as f64 / revs.num as f64;
    let fast = power > 1;
    let multirotor = blades.rotor_blocks().len() > 1;
    let mut modes = Vec::with_capacity(n);
    for k in 0..n {
        let z = ep.values[k];
        let mut x: Vec<c64> = (0..n).map(|i| ep.right[(i, k)]).collect();
        let y: Vec<c64> = (0..n).map(|i| ep.left[(i, k)]).collect();
        let xn = cnorm(x.iter().copied());
        if xn > 0.0 {
            for v in &mut x {
                *v /= xn;
            }
        }
        let condition = eigenvalue_condition(&x, &y);
        let residual = eigenpair_residual(f, z, &x);
        let damping = qf / (2.0 * PI) * z.norm().ln();
        let principal = qf / (2.0 * PI) * z.arg();
        let d = candidates
            .iter()
            .copied()
            .max_by(|&(a, wa), &(b, wb)| (wa * x[a].norm()).total_cmp(&(wb * x[b].norm())))
            .map_or(0, |(i, _)| i);
        let mut harmonic = 0;
        let mut rot = f64::NAN;
        if x[d].norm() > 0.0 {
            let mut w = c64::new(0.0, 0.0);
            for (j, xj) in x.iter().enumerate() {
                w += xj * a0[(d, j)];
            }
            let rho = w / x[d];
            rot = rho.im;
            let j = ((rho.im - principal) / qf).round();
            if j.is_finite() {
                harmonic = j as i64;
            }
        }
        let mut multiplier = c64::new(1.0, 0.0);
        for _ in 0..power {
            multiplier *= z;
        }
        let frequency = principal + harmonic as f64 * qf;
        let (phase_index, nominal) = blade_phase_index(&x, d, blades, rot);
        // Shared (nonrotating) states as large as half the largest frequency state (the
        // wake of a rotor): the blades only follow, and p says little about the mode.
        let in_blades = blades.blade_states();
        let shared_max = x[in_blades.min(n)..]
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        let rotor = blades.rotor_of(d);
        let q_here = rotor.map_or(1, |r| blades.rotor_blocks()[r].blades);
        // With rotors at different speeds the frames of one rotor are not the other's: the
        // split is nominal.
        let nominal = nominal || multirotor || (q_here > 1 && shared_max >= 0.5 * x[d].norm());
        // The theory's frequency is in the nonrotating (multiblade) frame for the fast
        // EFTM and in the rotating (blade) frame for the classical FTM; the other frame
        // differs by p, on the member with positive frequency (the conjugate mirrors it).
        let sign = if frequency < 0.0 { -1.0 } else { 1.0 };
        let p = sign * phase_index as f64;
        let (rotating, nonrotating) = if fast {
            (frequency - p, frequency)
        } else {
            (frequency, frequency + p)
        };
        // The fast theory can check p: the rotating frequency it implies must be the one the
        // derivative rule estimates (Im ρ), within half a harmonic.
        let nominal =
            nominal || (fast && rot.is_finite() && (rotating - sign * rot.abs()).abs() > 0.5);
        modes.push(Mode {
            eigenvalue: z,
            multiplier,
            damping,
            principal_frequency: principal,
            frequency,
            harmonic,
            rotating_frequency: rot,
            phase_index,
            frame_frequency: FrameFrequency {
                rotating,
                nonrotating,
                nominal,
            },
            condition,
            residual,
            residual_bound: bound / z.norm().max(f64::MIN_POSITIVE),
            dominant_state: d,
            rotor: if multirotor { rotor } else { None },
            vector: x,
            cluster: ep.clusters[k].clone(),
        });
    }
    modes.sort_by(|a, b| {
        b.damping
            .total_cmp(&a.damping)
            .then(b.frequency.total_cmp(&a.frequency))
    });
    Ok(modes)
}

/// Why the modes of a trim could not be computed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum StabilityError {
    /// The eigenpairs of the (E)FTM failed.
    Eigen(crate::eigen::EigenError),
    /// The trim handed in did not converge: its Φ11 is not the transition matrix.
    NotConverged,
}

impl std::fmt::Display for StabilityError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StabilityError::Eigen(e) => write!(f, "EFTM eigenanalysis failed: {e}"),
            StabilityError::NotConverged => {
                f.write_str("the trim did not converge, so it has no transition matrix")
            }
        }
    }
}

impl std::error::Error for StabilityError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            StabilityError::Eigen(e) => Some(e),
            StabilityError::NotConverged => None,
        }
    }
}

/// The stability of a converged trim: the EFTM Pᵀ Φ11 for the fast theory (order Q), the
/// FTM Φ11 for the classical one (order 1), its modes with frequencies resolved through
/// A(0) on the orbit. Returns (modes, order).
pub fn trim_modes<S: crate::system::PeriodicSystem>(
    system: &S,
    trim: &crate::shooting::TrimSolution,
) -> Result<(Vec<Mode>, usize), StabilityError> {
    use crate::shooting::Theory;
    if !trim.converged {
        return Err(StabilityError::NotConverged);
    }
    let sym = system.symmetry();
    let (f, revs, power) = match trim.theory {
        Theory::Fast => (
            eftm(trim.phi11().as_ref(), sym),
            sym.interval_revs(),
            sym.order(),
        ),
        Theory::Classical => (trim.phi11(), sym.period_revs(), 1),
    };
    // The order reported: Q (fast) or 1 (classical) for one rotor, K = T_c/ΔT with several.
    let order = power;
    let a0 = crate::linearize::state_jacobian(system, 0.0, trim.initial_state(), trim.controls());
    let modes = floquet_modes(
        f.as_ref(),
        revs,
        power,
        a0.as_ref(),
        &system
            .frequency_states()
            .into_iter()
            .map(|i| (i, system.frequency_state_weight(i)))
            .collect::<Vec<_>>(),
        system.symmetry(),
    )?;
    Ok((modes, order))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rebuild_checks(a: &Mat<f64>) {
        let n = a.nrows();
        let ep = eigenpairs(a.as_ref()).unwrap();
        for k in 0..n {
            let lam = ep.values[k];
            let x: Vec<c64> = (0..n).map(|i| ep.right[(i, k)]).collect();
            let y: Vec<c64> = (0..n).map(|i| ep.left[(i, k)]).collect();
            // A x = λ x.
            assert!(
                eigenpair_residual(a.as_ref(), lam, &x) < 1e-13,
                "right pair {k}"
            );
            // Aᵀ y = λ y.
            let at = a.transpose().to_owned();
            assert!(
                eigenpair_residual(at.as_ref(), lam, &y) < 1e-13,
                "left pair {k}"
            );
        }
    }

    #[test]
    fn eigenpairs_rebuild_their_matrix() {
        let a = faer::mat![
            [0.1, 2.0, 0.3, -0.4],
            [-1.5, 0.2, 0.7, 0.1],
            [0.4, -0.3, 0.9, 2.2],
            [0.0, 0.5, -1.7, 0.3]
        ];
        rebuild_checks(&a);
        let b = Mat::from_fn(9, 9, |i, j| {
            ((i * 7 + j * 3) % 11) as f64 - 5.0 + (i == j) as u8 as f64
        });
        rebuild_checks(&b);
    }

    #[test]
    fn condition_number_of_a_known_matrix() {
        // Q diag(10, 2, 0.5) Qᵀ with an orthogonal Q (a Givens rotation and a reflection):
        // condition 20 exactly.
        let (c, s) = (0.6, 0.8);
        let q = faer::mat![[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, -1.0]];
        let d = faer::mat![[10.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 0.5]];
        let a = &q * &d * q.transpose();
        assert!((condition_number(a.as_ref()) - 20.0).abs() < 1e-12);
        // Singular: infinite.
        let z = faer::mat![[1.0, 2.0], [2.0, 4.0]];
        assert!(condition_number(z.as_ref()) > 1e15);
    }

    #[test]
    fn eigenvalue_condition_of_a_triangular_matrix() {
        // [[a, b], [0, d]]: κ(a) = sqrt(1 + (b/(a-d))²) (Wilkinson).
        let (a, b, d) = (0.9, 3.0, 0.4);
        let m = faer::mat![[a, b], [0.0, d]];
        let modes = floquet_modes(
            m.as_ref(),
            crate::permutation::Ratio::int(1),
            1,
            Mat::<f64>::zeros(2, 2).as_ref(),
            &[(0, 1.0), (1, 1.0)],
            &BladeShift::identity(2),
        )
        .unwrap();
        let expect = (1.0 + (b / (a - d)).powi(2)).sqrt();
        for md in &modes {
            assert!(
                (md.condition - expect).abs() < 1e-12,
                "{} vs {expect}",
                md.condition
            );
            assert!(md.residual < 1e-15);
        }
        // A normal (symmetric) matrix: condition 1.
        let s = faer::mat![[2.0, 1.0], [1.0, 3.0]];
        let modes = floquet_modes(
            s.as_ref(),
            crate::permutation::Ratio::int(1),
            1,
            Mat::<f64>::zeros(2, 2).as_ref(),
            &[(0, 1.0), (1, 1.0)],
            &BladeShift::identity(2),
        )
        .unwrap();
        for md in &modes {
            assert!((md.condition - 1.0).abs() < 1e-13);
        }
    }

    #[test]
    fn eftm_is_p_transpose_times_phi() {
        let p = BladeShift::new(3, 1, 4);
        let phi = Mat::from_fn(4, 4, |i, j| (10 * i + j) as f64);
        // Dense P with (P x)[r] = x[source(r)].
        let pm = Mat::from_fn(4, 4, |r, j| (p.source(r) == j) as u8 as f64);
        let expect = pm.transpose() * &phi;
        assert_eq!(eftm(phi.as_ref(), &p), expect);
    }
}
