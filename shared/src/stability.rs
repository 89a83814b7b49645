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

/// One Floquet mode from the EFTM: one eigenpair (a *member*; a complex mode has two,
/// conjugates of each other) with what it says about the physical mode.
///
/// Per member: `eigenvalue`, `multiplier`, `frequency`, `principal_frequency`,
/// `harmonic`, `frequency_estimate` and `vector`. Per physical mode (the same on both
/// members of a conjugate pair): `frame_frequency`, `phase_index`, `damping`,
/// `damping_ratio`, `damping_tolerance` and `verdict`. `primary` marks the member a table
/// shows (the one whose blades turn forward in their own frame, rotating frequency ≥ 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// z̄, eigenvalue of the EFTM (of the FTM for the classical theory).
    pub eigenvalue: c64,
    /// z = z̄^K, the multiplier over the common period (K = Q for one rotor's fast theory,
    /// 1 for the classical theory).
    pub multiplier: c64,
    /// σ̄ = (1/T) ln|z̄| per rev (T the shooting interval in radians, 2π/Q fast).
    pub damping: f64,
    /// ξ̄ = (1/T) arg z̄ ∈ (−π/T, π/T] per rev: (−Q/2, Q/2] for one rotor's fast theory.
    pub principal_frequency: f64,
    /// The member's own frequency in the theory's frame, ξ̄ + j·2π/T: nonrotating for the
    /// fast theory, rotating for the classical one (signed; its conjugate has the opposite).
    pub frequency: f64,
    /// j.
    pub harmonic: i64,
    /// Im ρ, the derivative-to-state ratio (A(0)v)_d / v_d at the dominant state: this
    /// member's own frequency estimate in the frame of state d (the blade frame for blade
    /// states), which resolves j.
    pub frequency_estimate: f64,
    /// The inter-blade phase index p ∈ (−Q/2, Q/2] of the physical mode (0 collective,
    /// +1 progressive, −1 regressive, Q/2 differential), read off the eigenvector in both
    /// theories and oriented with the rotating frequency ≥ 0. 0 without blade symmetry.
    pub phase_index: i64,
    /// The physical mode's frequency in both frames per rev: rotating ≥ 0, nonrotating =
    /// rotating + p (negative: a backward whirl).
    pub frame_frequency: FrameFrequency,
    /// The frame-independent frequency: arg z over the common period T_c, per rev, in
    /// [0, 1/(2 T_c)] (T_c in revolutions). Frames differ by whole multiples of 1/T_c, so
    /// this is what the multiplier alone says.
    pub period_frequency: f64,
    /// ζ = −σ/|σ + iω| with ω the rotating frequency (the period frequency when the frame
    /// split is nominal).
    pub damping_ratio: f64,
    /// The largest error the damping can carry here ([`damping_tolerance`]): the
    /// eigenvalue's condition times the eigenpair's backward error and the integration's
    /// error in the EFTM, plus the cluster spread.
    pub damping_tolerance: f64,
    /// Stable (σ < −tol), neutral (|σ| ≤ tol) or unstable (σ > tol).
    pub verdict: Verdict,
    /// The member a table shows: exactly one member of each conjugate pair, and every real
    /// eigenvalue.
    pub primary: bool,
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
    /// The right eigenvector (unit 2-norm): F x = z̄ x.
    pub vector: Vec<c64>,
    /// The left eigenvector, Fᵀ y = z̄ y (no conjugate), scaled so that yᵀx = 1: the
    /// modal coordinate of a state u is yᵀu.
    pub left_vector: Vec<c64>,
    /// The cluster of near-equal eigenvalues z̄ this one belongs to (None if isolated):
    /// within a cluster the eigenvectors are a basis of the invariant subspace, and the
    /// condition number describes that basis, not an individually determined vector.
    pub cluster: Option<Cluster>,
    /// Whether the pair met its residual bound: always for the dense path (it repairs
    /// until it does); a Krylov pair that did not is reported but flagged.
    pub converged: bool,
}

/// A physical mode's frequency in the blade (rotating) and the multiblade (nonrotating)
/// frame, per rev.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameFrequency {
    /// ≥ 0: the blade's own frequency.
    pub rotating: f64,
    /// rotating + p; negative for a backward whirl (a regressive mode below 1/rev).
    pub nonrotating: f64,
    /// p could not be read off the eigenvector: the blades are not turned copies of each
    /// other at the dominant state (stall modes, real multipliers of odd-Q rotors), its
    /// shared states reach half the dominant one (wake modes), or the rotors turn at
    /// different speeds. The split is then nominal; only `period_frequency` is meaningful.
    pub nominal: bool,
}

/// A mode's stability within the accuracy of its damping.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Verdict {
    Stable,
    /// |σ| within the damping tolerance: neither stable nor unstable by these numbers.
    Neutral,
    Unstable,
}

impl Verdict {
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Stable => "stable",
            Verdict::Neutral => "neutral",
            Verdict::Unstable => "unstable",
        }
    }

    /// σ against its tolerance; a zero multiplier (σ = −∞, whose tolerance is infinite)
    /// is stable.
    pub fn of(damping: f64, tolerance: f64) -> Verdict {
        if damping == f64::NEG_INFINITY || damping < -tolerance {
            Verdict::Stable
        } else if damping > tolerance {
            Verdict::Unstable
        } else {
            Verdict::Neutral
        }
    }

    /// A system's verdict: unstable if any mode is, else neutral if any is, else stable.
    pub fn of_system(modes: &[Mode]) -> Verdict {
        let has = |v| modes.iter().any(|m| m.primary && m.verdict == v);
        if has(Verdict::Unstable) {
            Verdict::Unstable
        } else if has(Verdict::Neutral) {
            Verdict::Neutral
        } else {
            Verdict::Stable
        }
    }

    /// The system's verdict the modes support. Over a complete set (dense) or a Krylov
    /// set whose pairs all converged it is [`Verdict::of_system`]: every mode not listed
    /// then lies below the bound, so is no less damped than the least damped listed. With
    /// unconverged pairs a converged unstable mode still makes the system unstable;
    /// otherwise None (undetermined): an unconverged pair's σ is not a damping (its Ritz
    /// value may lie outside the spectrum) and nothing bounds the modes not listed. No
    /// modes at all (a failed Krylov iteration) support nothing either.
    pub fn supported(modes: &[Mode]) -> Option<Verdict> {
        if modes.is_empty() {
            return None;
        }
        if modes.iter().all(|m| m.converged) {
            return Some(Verdict::of_system(modes));
        }
        modes
            .iter()
            .any(|m| m.primary && m.converged && m.verdict == Verdict::Unstable)
            .then_some(Verdict::Unstable)
    }
}

/// What is known of the integration error in the transition matrix, for the damping
/// tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegrationError {
    /// Exact matrix entries (up to the rounding of forming them): a matrix given directly.
    Exact,
    /// `steps` fixed RK4 steps of length `step` (radians). RK4's amplification factor is
    /// R(λh) = e^{λh} − (λh)⁵/120 + O(h⁶), so a mode's exponent is in error by about
    /// |λ|⁵ h⁴/120.
    Rk4 { steps: usize, step: f64 },
    /// `steps` adaptive steps at tolerances (rtol, atol): each column of the EFTM carries
    /// at most `steps` local errors of rtol·|x| + atol.
    Adaptive { steps: usize, rtol: f64, atol: f64 },
}

impl IntegrationError {
    /// The error model of an integration with `config` over an interval of `steps` steps
    /// and length `interval` (radians).
    pub fn of(config: &crate::integrate::IntegrationConfig, steps: usize, interval: f64) -> Self {
        if config.method.is_adaptive() {
            IntegrationError::Adaptive {
                steps,
                rtol: config.rtol,
                atol: config.atol,
            }
        } else {
            IntegrationError::Rk4 {
                steps,
                step: interval / steps.max(1) as f64,
            }
        }
    }

    fn steps(self) -> usize {
        match self {
            IntegrationError::Exact => 1,
            IntegrationError::Rk4 { steps, .. } | IntegrationError::Adaptive { steps, .. } => steps,
        }
    }
}

/// The damping's tolerance (per rev) of an eigenvalue z̄ of F over the interval T
/// (radians), with condition κ, relative residual `residual` (Eq. 35) and its
/// backward-stable bound, in a cluster of spread `spread` (0 if isolated), and the
/// exponent λ = σ + iω (per rev) of the mode for the RK4 truncation term:
///
/// |δz̄| ≤ κ (max(residual, bound)·|z̄| + ‖δF‖) + spread, with ‖δF‖ = S ε ‖F‖ (the
/// rounding of S steps) plus the adaptive error S (rtol ‖F‖ + atol); then
/// tol = ln(1 + |δz̄|/|z̄|)/T, plus |λ|⁵h⁴/120 for RK4.
#[allow(clippy::too_many_arguments)]
pub fn damping_tolerance(
    z: c64,
    f_norm: f64,
    interval: f64,
    condition: f64,
    residual: f64,
    residual_bound: f64,
    spread: f64,
    exponent: c64,
    integration: IntegrationError,
) -> f64 {
    let steps = integration.steps() as f64;
    let mut df = steps * f64::EPSILON * f_norm;
    if let IntegrationError::Adaptive { rtol, atol, .. } = integration {
        df += steps * (rtol * f_norm + atol);
    }
    let zn = z.norm();
    let kappa = if condition.is_finite() {
        condition.max(1.0)
    } else {
        f64::INFINITY
    };
    let dz = kappa * (residual.max(residual_bound) * zn + df) + spread;
    let mut tol = if zn > 0.0 {
        (dz / zn).ln_1p() / interval
    } else {
        f64::INFINITY
    };
    if let IntegrationError::Rk4 { step, .. } = integration {
        tol += exponent.norm().powi(5) * step.powi(4) / 120.0;
    }
    tol
}

/// p from the eigenvector's blade-to-blade phase at its dominant state `d` (within blade
/// 1 and blade 2): this member's own p (blade 2 lags blade 1 by 2πp/Q in the member's
/// own sense of rotation, e^{iωψ} with ω of either sign), and whether that reading is
/// only nominal: blade 2's component must be blade 1's turned by a multiple of 2π/Q (size
/// within a factor 2, phase within a quarter of the spacing), as in a symmetric blade mode.
/// Checked against the fast theory's p on the M = 94 and Q = 4 rotors.
///
/// With several rotors p is read within the rotor whose blades hold `d`.
fn blade_phase_index(x: &[c64], d: usize, blades: &BladeShift) -> (i64, bool) {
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
    (phase_in_range(-(k as i64), q), nominal)
}

/// p mod Q in (−Q/2, Q/2].
fn phase_in_range(p: i64, q: i64) -> i64 {
    if q < 2 {
        return 0;
    }
    let k = p.rem_euclid(q);
    if 2 * k > q {
        k - q
    } else {
        k
    }
}

/// What one member's eigenpair says, before the pairs are oriented.
struct Member {
    principal: f64,
    harmonic: i64,
    frequency: f64,
    estimate: f64,
    /// The member's own p, rotating and nonrotating frequency (signed).
    p: i64,
    rotating: f64,
    nonrotating: f64,
    nominal: bool,
    dominant: usize,
    rotor: Option<usize>,
    /// The blade count of that rotor (1 for a shared state), p's modulus.
    blades: i64,
}

/// A rotating frequency this close to zero is zero (a real rotating-frame exponent, as
/// in an overdamped mode): its sign is rounding, and the nonrotating one decides.
const ZERO_FREQUENCY: f64 = 1e-9;

/// Whether the member turns forward in the blade frame (rotating > 0, or zero and
/// nonrotating ≥ 0): the orientation the physical mode is given in.
fn forward(m: &Member) -> bool {
    m.rotating > ZERO_FREQUENCY || (m.rotating.abs() <= ZERO_FREQUENCY && m.nonrotating >= 0.0)
}

/// The physical mode of a member: (p, rotating ≥ 0, nonrotating = rotating + p).
fn oriented(m: &Member) -> (i64, f64, f64) {
    // nonrotating is formed as rotating + p on both branches, so the two members of a pair
    // give the same bits.
    let zero = |w: f64| if w.abs() <= ZERO_FREQUENCY { 0.0 } else { w };
    if forward(m) {
        let w = zero(m.rotating);
        (m.p, w, w + m.p as f64)
    } else {
        let p = phase_in_range(-m.p, m.blades);
        let w = zero(-m.rotating);
        (p, w, w + p as f64)
    }
}

/// Modes of the EFTM `f` over the shooting interval T = 2π·`revs` (ΔT for the fast theory,
/// T_c for the classical one), whose multipliers over the common period are the
/// eigenvalues to the power `power` (K, or 1 for the classical FTM).
///
/// `a0` is A(0) = ∂F/∂x on the periodic orbit at ψ = 0, `candidates` the states allowed as
/// dominant components when resolving the frequency's integer multiple, each with the weight
/// its component carries in that choice, `blades` the system's blade layout (its own
/// symmetry, whatever the theory), from which the inter-blade phase index p is read off
/// the eigenvector, and `integration` what is known of the error in `f`. Sorted least
/// damped first.
///
/// Frequencies: the fast EFTM's eigenvalue fixes the nonrotating frequency modulo Q, the
/// classical FTM's the rotating one modulo 1; the member's own p (from its eigenvector)
/// and the derivative rule's estimate Im ρ of its rotating frequency fix the multiple:
/// fast ω_R = ξ̄ − p + jQ with j = round((Im ρ + p − ξ̄)/Q), ω_NR = ω_R + p; classical
/// ω_R = ξ̄ + j, j = round(Im ρ − ξ̄). The physical mode is the orientation with ω_R ≥ 0.
#[allow(clippy::too_many_arguments)]
pub fn floquet_modes(
    f: MatRef<'_, f64>,
    revs: crate::permutation::Ratio,
    power: usize,
    a0: MatRef<'_, f64>,
    candidates: &[(usize, f64)],
    blades: &BladeShift,
    integration: IntegrationError,
) -> Result<Vec<Mode>, StabilityError> {
    let n = f.nrows();
    let mut ep = eigenpairs(f).map_err(StabilityError::Eigen)?;
    // Exactly repeated eigenvalues (identical uncoupled blades in hover, classical FTM):
    // the blade shift picks the vectors, so p can be read off them.
    let adapted = crate::eigen::adapt_to_symmetry(f, &mut ep, &|x: &[c64]| {
        (0..x.len()).map(|r| x[blades.source(r)]).collect()
    });
    // Eq. (35) of every pair at once (A read once per block of vectors).
    let abs = crate::eigen::residuals(f, false, &ep.values, ep.right.as_ref());
    let pairs = Pairs {
        residuals: (0..abs.len())
            .map(|k| abs[k] / ep.values[k].norm())
            .collect(),
        bound: residual_bound(f),
        f_norm: f.norm_l2(),
        ep,
        adapted,
    };
    let a0_dot = |x: &[c64], d: usize| {
        let mut w = c64::new(0.0, 0.0);
        for (j, xj) in x.iter().enumerate() {
            w += xj * a0[(d, j)];
        }
        w
    };
    modes_of_pairs(
        pairs,
        n,
        revs,
        power,
        &a0_dot,
        candidates,
        blades,
        integration,
    )
}

/// Eigenpairs of an (E)FTM as [`modes_of_pairs`] reads them, whoever computed them.
pub(crate) struct Pairs {
    pub ep: Eigenpairs,
    /// Eq. (35) of each pair (its relative residual).
    pub residuals: Vec<f64>,
    /// The absolute residual a backward-stable pair meets.
    pub bound: f64,
    /// ‖F‖ (or its estimate).
    pub f_norm: f64,
    /// Per pair: its cluster's vectors were turned into the blade shift's eigenvectors.
    pub adapted: Vec<bool>,
}

/// The modes of the eigenpairs `pairs` of an n × n (E)FTM (see [`floquet_modes`]); the
/// pairs may be all of them (dense) or the dominant few (Krylov), `a0_dot(x, d)` gives
/// (A(0) x)_d.
#[allow(clippy::too_many_arguments)]
pub(crate) fn modes_of_pairs(
    pairs: Pairs,
    n: usize,
    revs: crate::permutation::Ratio,
    power: usize,
    a0_dot: &dyn Fn(&[c64], usize) -> c64,
    candidates: &[(usize, f64)],
    blades: &BladeShift,
    integration: IntegrationError,
) -> Result<Vec<Mode>, StabilityError> {
    let Pairs {
        ep,
        residuals,
        bound,
        f_norm,
        adapted,
    } = pairs;
    let count = ep.values.len();
    // 2π/T per rev (Q for one rotor's ΔT = 2π/Q), formed exactly from the fraction; the
    // common period T_c in revolutions is `power` intervals.
    let qf = revs.den as f64 / revs.num as f64;
    let ctx = Interval {
        qf,
        interval: 2.0 * PI / qf,
        period_revs: power as f64 / qf,
        power,
        fast: power > 1,
    };
    let multirotor = blades.rotor_blocks().len() > 1;
    // Frames split by ω_NR = ω_R + p only for one rotor at the reference speed (at speed s
    // the relation is ω_R + s·p in reference units).
    let reference_frames = blades.is_single();
    let vectors: Vec<Vec<c64>> = (0..count)
        .map(|k| {
            let mut x: Vec<c64> = (0..n).map(|i| ep.right[(i, k)]).collect();
            let xn = cnorm(x.iter().copied());
            if xn > 0.0 {
                for v in &mut x {
                    *v /= xn;
                }
            }
            x
        })
        .collect();
    let member = |k: usize| {
        let unsorted = ep.clusters[k].is_some() && !adapted[k];
        let (z, x) = (ep.values[k], &vectors[k]);
        describe_member(
            z,
            x,
            unsorted,
            &ctx,
            a0_dot,
            candidates,
            blades,
            reference_frames,
        )
    };
    let partner = conjugate_partners(&ep, &vectors, f_norm);
    // Each pair is described once: the partner's description is the mirror of the first
    // member's, so the two cannot disagree (their vectors need not be exact conjugates
    // after a cluster repair).
    let mut described: Vec<Option<(Member, bool)>> = (0..count).map(|_| None).collect();
    for k in 0..count {
        if described[k].is_some() {
            continue;
        }
        let m = member(k);
        match partner[k] {
            Some(l) => {
                let forward = forward(&m);
                described[l] = Some((mirror(&m, &ctx), !forward));
                described[k] = Some((m, forward));
            }
            None => described[k] = Some((m, true)),
        }
    }
    let mut modes: Vec<Mode> = described
        .into_iter()
        .enumerate()
        .map(|(k, slot)| {
            let (m, primary) = slot.expect("every member described");
            let x = vectors[k].clone();
            mode_of(
                k,
                m,
                primary,
                residuals[k],
                &ep,
                x,
                &ctx,
                bound,
                f_norm,
                multirotor,
                integration,
            )
        })
        .collect();
    // Damping, its tolerance, ζ and the verdict belong to the physical mode: the pair's
    // first member's (described above) for both, so a repaired cluster's members, whose
    // vectors are not exact conjugates, cannot disagree.
    for k in 0..count {
        if let Some(l) = partner[k] {
            if k < l {
                modes[l].damping = modes[k].damping;
                modes[l].damping_ratio = modes[k].damping_ratio;
                modes[l].damping_tolerance = modes[k].damping_tolerance;
                modes[l].verdict = modes[k].verdict;
            }
        }
    }
    modes.sort_by(|a, b| {
        b.damping
            .total_cmp(&a.damping)
            .then(b.frequency.total_cmp(&a.frequency))
    });
    Ok(modes)
}

/// The shooting interval in the units the modes are reported in.
struct Interval {
    /// 2π/T per rev (Q for one rotor's ΔT = 2π/Q).
    qf: f64,
    /// T in radians of the reference azimuth.
    interval: f64,
    /// The common period T_c in revolutions (`power` intervals).
    period_revs: f64,
    power: usize,
    /// The fast theory (an interval shorter than the period).
    fast: bool,
}

/// One eigenpair's own description (a member of a physical mode): its principal and
/// resolved frequencies in the theory's frame, the harmonic j, the derivative rule's
/// estimate, the blade phase index p, both frames, and whether the frame split is nominal.
#[allow(clippy::too_many_arguments)]
fn describe_member(
    z: c64,
    x: &[c64],
    unsorted_cluster: bool,
    ctx: &Interval,
    a0_dot: &dyn Fn(&[c64], usize) -> c64,
    candidates: &[(usize, f64)],
    blades: &BladeShift,
    reference_frames: bool,
) -> Member {
    let (qf, fast, n) = (ctx.qf, ctx.fast, x.len());
    let principal = qf / (2.0 * PI) * z.arg();
    let d = candidates
        .iter()
        .copied()
        .max_by(|&(a, wa), &(b, wb)| (wa * x[a].norm()).total_cmp(&(wb * x[b].norm())))
        .map_or(0, |(i, _)| i);
    let mut estimate = f64::NAN;
    if x[d].norm() > 0.0 {
        estimate = (a0_dot(x, d) / x[d]).im;
    }
    let (p, nominal) = blade_phase_index(x, d, blades);
    let pf = p as f64;
    // The theory's frame: the estimate is of the rotating frequency ω_R, the eigenvalue
    // gives ω_NR = ω_R + p (fast) or ω_R (classical) modulo qf.
    let offset = if fast { pf } else { 0.0 };
    let j = ((estimate + offset - principal) / qf).round();
    let harmonic = if j.is_finite() { j as i64 } else { 0 };
    let frequency = principal + harmonic as f64 * qf;
    let (rotating, nonrotating) = if fast {
        (frequency - pf, frequency)
    } else {
        (frequency, frequency + pf)
    };
    // Shared (nonrotating) states as large as half the largest frequency state (the
    // wake of a rotor): the blades only follow, and p says little about the mode.
    let shared_max = x[blades.blade_states().min(n)..]
        .iter()
        .map(|v| v.norm())
        .fold(0.0, f64::max);
    let rotor = blades.rotor_of(d);
    let q_here = rotor.map_or(1, |r| blades.rotor_blocks()[r].blades);
    // The split is nominal in a cluster the symmetry did not sort out (a vector is any
    // member of a basis of the invariant subspace, its blade phase means nothing), with
    // rotors at other speeds than the reference (one rotor's frames are not another's),
    // without the derivative estimate (j is not resolved), and in the fast theory when
    // the rotating frequency p implies is not the one the derivative rule estimates,
    // within half a harmonic.
    let nominal = nominal
        || (unsorted_cluster)
        || !reference_frames
        || (q_here > 1 && !estimate.is_finite())
        || (q_here > 1 && shared_max >= 0.5 * x[d].norm())
        || (fast && estimate.is_finite() && (rotating - estimate).abs() > 0.5);
    Member {
        principal,
        harmonic,
        frequency,
        estimate,
        p,
        rotating,
        nonrotating,
        nominal,
        dominant: d,
        rotor,
        blades: q_here as i64,
    }
}

/// Conjugate pairs: each eigenvalue with Im z̄ > 0 (or a near-real one with a complex
/// vector) and its partner, the nearest conjugate eigenvalue whose vector is at least half
/// the conjugate vector (within a cluster, the most nearly conjugate vector).
fn conjugate_partners(ep: &Eigenpairs, vectors: &[Vec<c64>], f_norm: f64) -> Vec<Option<usize>> {
    let n = vectors.len();
    // Conjugate pairs: each eigenvalue with Im z̄ > 0 and its conjugate partner, the nearest
    // conjugate eigenvalue (within a cluster, the one whose vector is most nearly the
    // conjugate vector). The partner's description is the mirror of the first member's,
    // so the two cannot disagree (their vectors need not be exact conjugates after a
    // cluster repair).
    let cluster_tol = f64::EPSILON.sqrt() * f_norm;
    // A real eigenvalue whose vector is not real (up to a phase) has a conjugate partner
    // too: in a real cluster adapted to the blade shift, the p = ±1 members are complex
    // conjugate vectors of one physical mode.
    let real_vectors: Vec<bool> = vectors
        .iter()
        .map(|x| {
            let v: c64 = x.iter().map(|a| a * a).sum();
            (v.norm() - 1.0).abs() < 1e-6
        })
        .collect();
    let real_vector = |k: usize| real_vectors[k];
    let mut partner: Vec<Option<usize>> = vec![None; n];
    // Within the cluster tolerance of the real axis an eigenvalue counts as real (a
    // repaired cluster's Ritz values carry rounding-level imaginary parts).
    let near_real = |k: usize| ep.values[k].im.abs() <= cluster_tol;
    let overlap = |k: usize, l: usize| -> f64 {
        let v: c64 = vectors[k].iter().zip(&vectors[l]).map(|(a, b)| a * b).sum();
        v.norm()
    };
    for k in 0..n {
        let zk = ep.values[k];
        let first = (zk.im > 0.0 && !near_real(k)) || (near_real(k) && !real_vector(k));
        if first && partner[k].is_none() {
            let zc = zk.conj();
            let free: Vec<usize> = (0..n)
                .filter(|&l| {
                    l != k
                        && partner[l].is_none()
                        && ((ep.values[l].im < 0.0 && !near_real(l))
                            || (near_real(l) && !real_vector(l)))
                })
                .collect();
            // The nearest conjugate eigenvalue whose vector is at least half the conjugate
            // vector (x_kᵀ x_l = x_kᵀ x̄_k = 1 for an exact pair), then among those within
            // the cluster tolerance of it the most nearly conjugate vector. Overlaps are
            // formed only for the nearest candidates.
            let mut by_distance: Vec<(f64, usize)> = free
                .iter()
                .map(|&l| ((ep.values[l] - zc).norm(), l))
                .collect();
            by_distance.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut best: Option<(usize, f64)> = None;
            let mut d0 = f64::INFINITY;
            for &(d, l) in &by_distance {
                if d > d0 + cluster_tol {
                    break;
                }
                let o = overlap(k, l);
                if o > 0.5 {
                    d0 = d0.min(d);
                    if best.is_none_or(|(_, bo)| o > bo) {
                        best = Some((l, o));
                    }
                }
            }
            if let Some((l, _)) = best {
                partner[k] = Some(l);
                partner[l] = Some(k);
            }
        }
    }
    partner
}

/// The conjugate member of a pair, described as the mirror of the first: its own p and ξ̄
/// back in their ranges (−Q/2, Q/2] and (−π/T, π/T], nonrotating = rotating + p, its own
/// frequency in the theory's frame and the j that goes with it (at p = Q/2 the plain
/// negations of the frequency and of j would land Q away).
fn mirror(m: &Member, ctx: &Interval) -> Member {
    let (qf, fast) = (ctx.qf, ctx.fast);
    let p = phase_in_range(-m.p, m.blades);
    let principal = if -m.principal <= -qf / 2.0 {
        qf / 2.0
    } else {
        -m.principal
    };
    let rotating = -m.rotating;
    let nonrotating = rotating + p as f64;
    let frequency = if fast { nonrotating } else { rotating };
    Member {
        principal,
        harmonic: ((frequency - principal) / qf).round() as i64,
        frequency,
        estimate: -m.estimate,
        p,
        rotating,
        nonrotating,
        nominal: m.nominal,
        dominant: m.dominant,
        rotor: m.rotor,
        blades: m.blades,
    }
}

/// A member's mode: its multiplier, damping (Eq. 15), condition and residual, the physical
/// mode's frames and ζ, the damping's tolerance and the verdict.
#[allow(clippy::too_many_arguments)]
fn mode_of(
    k: usize,
    m: Member,
    primary: bool,
    residual: f64,
    ep: &Eigenpairs,
    x: Vec<c64>,
    ctx: &Interval,
    bound: f64,
    f_norm: f64,
    multirotor: bool,
    integration: IntegrationError,
) -> Mode {
    let (qf, power, period_revs, interval) = (ctx.qf, ctx.power, ctx.period_revs, ctx.interval);
    let n = x.len();
    let z = ep.values[k];
    let mut y: Vec<c64> = (0..n).map(|i| ep.left[(i, k)]).collect();
    let condition = eigenvalue_condition(&x, &y);
    let dot: c64 = x.iter().zip(&y).map(|(a, b)| a * b).sum();
    if dot.norm() > 0.0 {
        for v in &mut y {
            *v /= dot;
        }
    }
    let residual_bound = bound / z.norm().max(f64::MIN_POSITIVE);
    let damping = qf / (2.0 * PI) * z.norm().ln();
    // The physical mode: the same on both members (p and frequencies from the pair's
    // first member).
    let (phase_index, rotating, nonrotating) = oriented(&m);
    let mut multiplier = c64::new(1.0, 0.0);
    for _ in 0..power {
        multiplier *= z;
    }
    let period_frequency = (multiplier.arg() / (2.0 * PI * period_revs)).abs();
    let omega = if m.nominal {
        period_frequency
    } else {
        rotating
    };
    let damping_ratio = if damping == f64::NEG_INFINITY {
        1.0
    } else if damping.hypot(omega) == 0.0 {
        0.0
    } else {
        -damping / damping.hypot(omega)
    };
    let omega_max = rotating.abs().max(nonrotating.abs()).max(m.frequency.abs());
    let spread = ep.clusters[k].as_ref().map_or(0.0, |c| c.spread);
    let damping_tolerance = damping_tolerance(
        z,
        f_norm,
        interval,
        condition,
        residual,
        residual_bound,
        spread,
        c64::new(damping.max(-1e300), omega_max),
        integration,
    );
    let verdict = Verdict::of(damping, damping_tolerance);
    Mode {
        eigenvalue: z,
        multiplier,
        damping,
        principal_frequency: m.principal,
        frequency: m.frequency,
        harmonic: m.harmonic,
        frequency_estimate: m.estimate,
        phase_index,
        frame_frequency: FrameFrequency {
            rotating,
            nonrotating,
            nominal: m.nominal,
        },
        period_frequency,
        damping_ratio,
        damping_tolerance,
        verdict,
        primary,
        condition,
        residual,
        residual_bound,
        dominant_state: m.dominant,
        rotor: if multirotor { m.rotor } else { None },
        vector: x,
        left_vector: y,
        cluster: ep.clusters[k].clone(),
        converged: true,
    }
}

/// Why the modes of a trim could not be computed.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum StabilityError {
    /// The eigenpairs of the (E)FTM failed.
    Eigen(crate::eigen::EigenError),
    /// The trim handed in did not converge: its Φ11 is not the transition matrix.
    NotConverged,
    /// An application of the transition matrix (a tangent integration) failed.
    Integration(String),
}

impl std::fmt::Display for StabilityError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StabilityError::Eigen(e) => write!(f, "EFTM eigenanalysis failed: {e}"),
            StabilityError::NotConverged => {
                f.write_str("the trim did not converge, so it has no transition matrix")
            }
            StabilityError::Integration(e) => {
                write!(f, "applying the transition matrix failed: {e}")
            }
        }
    }
}

impl std::error::Error for StabilityError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            StabilityError::Eigen(e) => Some(e),
            StabilityError::NotConverged | StabilityError::Integration(_) => None,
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
        IntegrationError::of(&trim.integration, trim.grid_steps, trim.interval),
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
            IntegrationError::Exact,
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
            IntegrationError::Exact,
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

/// How the modes of a trim are computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ModeMethod {
    /// Dense below [`crate::shooting::KRYLOV_THRESHOLD`] states plus controls, else Krylov
    /// for [`DEFAULT_WANTED`] modes.
    #[default]
    Auto,
    /// Every eigenpair of the formed (E)FTM (faer's dense decomposition, checked).
    Dense,
    /// The `wanted` eigenvalues of largest |z̄| by block Krylov-Schur
    /// ([`crate::krylov::dominant_eigenpairs`]); each application is a batch of tangent
    /// directions through the farm (or a product with Φ11 when the trim formed it).
    Krylov { wanted: usize },
}

/// The modes `Auto` computes on the Krylov path.
pub const DEFAULT_WANTED: usize = 40;

impl ModeMethod {
    /// The method a system of M unknowns (states plus controls) uses.
    pub fn resolve(self, m: usize) -> ModeMethod {
        match self {
            ModeMethod::Auto if m >= crate::shooting::KRYLOV_THRESHOLD => ModeMethod::Krylov {
                wanted: DEFAULT_WANTED,
            },
            ModeMethod::Auto => ModeMethod::Dense,
            other => other,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ModeMethod::Auto => "auto",
            ModeMethod::Dense => "dense",
            ModeMethod::Krylov { .. } => "krylov",
        }
    }
}

/// What a Krylov mode computation did and what it supports.
#[derive(Clone, Debug, PartialEq)]
pub struct KrylovSummary {
    /// Eigenvalues asked for and computed (the count closed over conjugate pairs and
    /// clusters).
    pub wanted: usize,
    pub computed: usize,
    /// Of those, how many met the residual bound.
    pub converged: usize,
    /// Operator applications (tangent directions) and restarts.
    pub applications: usize,
    pub restarts: usize,
    /// The largest Krylov basis (vectors of N), grown from 2k + 64 when restarts stalled.
    pub basis: usize,
    /// The absolute residual a converged pair meets (64 n ε ‖F‖, ‖F‖ estimated).
    pub tolerance: f64,
    /// ‖F‖_F estimated from the final Rayleigh quotient (a lower estimate).
    pub norm_estimate: f64,
    /// When every computed pair converged: the smallest computed |z̄|; every mode not
    /// listed has |z̄| at most this (the Krylov iteration delivers the dominant
    /// eigenvalues in order of modulus). None when some did not converge.
    pub bound: Option<f64>,
    /// The largest |z̄| among the final basis's other Ritz values (an estimate of the next
    /// eigenvalue, not a bound).
    pub next_estimate: f64,
    /// Columns the applications integrated through the farm (0 when they were products
    /// with a formed Φ11; with difference derivatives one base column per batch more),
    /// of them tangent directions, and the seconds spent in the farm.
    pub integrations: usize,
    pub tangent_integrations: usize,
    pub integrate_s: f64,
}

/// The `wanted` least-damped modes (largest |z̄|) of a converged trim by block
/// Krylov-Schur. Applications of F = Pᵀ Φ11 (fast) or Φ11 (classical) are tangent
/// directions integrated by `farm` at the trim's point on its grid, or products with Φ11
/// when the trim formed it. Frequencies are resolved through A(0)x, applied matrix-free.
/// Left vectors are the Ritz approximations from the Krylov basis (no adjoint is
/// integrated), so condition numbers are estimates ([`KrylovSummary`],
/// docs/large-models.md). Returns (modes, order, summary).
pub fn krylov_trim_modes<S: crate::system::PeriodicSystem>(
    system: &S,
    trim: &crate::shooting::TrimSolution,
    farm: &mut dyn crate::farm::Farm,
    wanted: usize,
) -> Result<(Vec<Mode>, usize, KrylovSummary), StabilityError> {
    use crate::shooting::Theory;
    if !trim.converged {
        return Err(StabilityError::NotConverged);
    }
    let n = system.states();
    let m = trim.s.len();
    let sym = system.symmetry();
    let fast = trim.theory == Theory::Fast;
    let (revs, power) = if fast {
        (sym.interval_revs(), sym.order())
    } else {
        (sym.period_revs(), 1)
    };
    let formed = (trim.phi.nrows() == m && m > 0).then(|| match trim.theory {
        Theory::Fast => eftm(trim.phi11().as_ref(), sym),
        Theory::Classical => trim.phi11(),
    });
    let exact = trim.derivatives == crate::shooting::Derivatives::Exact;
    // (columns, tangent directions, seconds) integrated by the applications.
    let mut integrated = (0usize, 0usize, 0.0f64);
    let mut apply = |block: &[Vec<f64>]| -> Result<Vec<Vec<f64>>, StabilityError> {
        if let Some(f) = &formed {
            let mut op = crate::krylov::dense_operator(f.as_ref());
            return Ok(op(block).unwrap_or_default());
        }
        let t0 = std::time::Instant::now();
        let images = crate::shooting::trim_eftm_times(system, farm, trim, block)
            .map_err(|e| StabilityError::Integration(e.to_string()))?;
        integrated.2 += t0.elapsed().as_secs_f64();
        if exact {
            integrated.0 += block.len();
            integrated.1 += block.len();
        } else {
            integrated.0 += block.len() + 1;
        }
        Ok(images)
    };
    let options = crate::krylov::EigenOptions::new(wanted);
    let found = crate::krylov::dominant_eigenpairs(n, &options, &mut apply)?;
    let count = found.values.len();
    let cluster_tol = f64::EPSILON.sqrt() * found.norm_estimate;
    let mut clusters = vec![None; count];
    for g in crate::eigen::clusters(&found.values, cluster_tol) {
        if g.len() > 1 {
            let mut spread: f64 = 0.0;
            for &i in &g {
                for &j in &g {
                    spread = spread.max((found.values[i] - found.values[j]).norm());
                }
            }
            for &i in &g {
                clusters[i] = Some(Cluster {
                    size: g.len(),
                    spread,
                });
            }
        }
    }
    let residuals: Vec<f64> = (0..count)
        .map(|k| found.residuals[k] / found.values[k].norm().max(f64::MIN_POSITIVE))
        .collect();
    let summary = KrylovSummary {
        wanted,
        computed: count,
        converged: found.converged.iter().filter(|&&c| c).count(),
        applications: found.applications,
        restarts: found.restarts,
        basis: found.basis,
        tolerance: found.tolerance,
        norm_estimate: found.norm_estimate,
        bound: found.converged.iter().all(|&c| c).then(|| {
            found
                .values
                .iter()
                .map(|z| z.norm())
                .fold(f64::INFINITY, f64::min)
        }),
        next_estimate: found.next_estimate,
        integrations: integrated.0,
        tangent_integrations: integrated.1,
        integrate_s: integrated.2,
    };
    let converged = found.converged.clone();
    let values = found.values.clone();
    let pairs = Pairs {
        ep: Eigenpairs {
            values: found.values,
            right: found.vectors,
            left: found.left,
            clusters,
            repaired: 0,
        },
        residuals,
        bound: found.tolerance,
        f_norm: found.norm_estimate,
        adapted: vec![false; count],
    };
    let (x0, c0) = (trim.initial_state(), trim.controls());
    let a0_dot = |x: &[c64], d: usize| {
        let re: Vec<f64> = x.iter().map(|z| z.re).collect();
        let im: Vec<f64> = x.iter().map(|z| z.im).collect();
        let ax = crate::linearize::state_jacobian_times(system, 0.0, x0, c0, &[re, im]);
        c64::new(ax[0][d], ax[1][d])
    };
    let candidates: Vec<(usize, f64)> = system
        .frequency_states()
        .into_iter()
        .map(|i| (i, system.frequency_state_weight(i)))
        .collect();
    let mut modes = modes_of_pairs(
        pairs,
        n,
        revs,
        power,
        &a0_dot,
        &candidates,
        sym,
        IntegrationError::of(&trim.integration, trim.grid_steps, trim.interval),
    )?;
    for md in &mut modes {
        if let Some(k) = values.iter().position(|z| *z == md.eigenvalue) {
            md.converged = converged[k];
        }
    }
    Ok((modes, power, summary))
}
