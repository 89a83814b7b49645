//! The elastic blade against the model document's oracles (E1-E9) and against second
//! methods written here.

use super::*;
use crate::rotor::tests::eval as rhs;
use crate::rotor::{Aerodynamics, BladeModel, Inflow, Rotor, RotorParams, Stations};
use floquet_shared::system::PeriodicSystem;

fn e9_params() -> RotorParams {
    RotorParams {
        blades: 3,
        elements: 5,
        stations: Stations::Gauss,
        blade_model: BladeModel::Elastic,
        aerodynamics: Aerodynamics::QsLinear,
        inflow: Inflow::DynamicUniform,
        hinge_offset: 0.05,
        advance_ratio: 0.3,
        lock_number: 5.0,
        solidity: 0.05,
        lift_slope: 6.28,
        profile_drag: 0.0079,
        elastic: ElasticParams {
            precone: 0.02,
            structural_coupling: 0.5,
            ..ElasticParams::default()
        },
        ..RotorParams::default()
    }
}

/// E9, the golden right-hand side: precone, half structural coupling, a clamp offset,
/// forward flight, three blades at different deflections.
#[test]
fn golden_right_hand_side_e9() {
    let rotor = Rotor::new(e9_params());
    let nb = rotor.states_per_blade();
    assert_eq!(nb, 10);
    assert_eq!(rotor.states(), 31);
    let mut x = vec![0.0; rotor.states()];
    for q in 0..3 {
        let d = [0.02 + 0.005 * q as f64, -0.001, 0.003, 0.0005, -0.004];
        let r = [0.002, 0.0003, -0.001, 0.0002, 0.01];
        x[q * nb..q * nb + 5].copy_from_slice(&d);
        x[q * nb + 5..q * nb + 10].copy_from_slice(&r);
    }
    x[30] = 0.012;
    let (dx, h) = rhs(&rotor, 0.3, &x, &[0.16, 0.02, -0.09, 0.11]);
    // The document numbers blades from 1: its blade 1 is q = 0.
    let expect = [
        (
            0,
            [
                -0.0104942243,
                0.0204584375,
                -0.0048106481,
                -0.0079529606,
                -0.0985389663,
            ],
        ),
        (
            1,
            [
                -0.0174523845,
                0.0279081481,
                -0.0031845923,
                -0.008629014,
                -0.0997545146,
            ],
        ),
    ];
    for (q, acc) in expect {
        for (i, a) in acc.iter().enumerate() {
            let got = dx[q * nb + 5 + i];
            assert!(
                (got - a).abs() < 2e-10,
                "blade {q} acceleration {i}: {got} vs {a}"
            );
            assert_eq!(dx[q * nb + i], x[q * nb + 5 + i]);
        }
    }
    assert!((dx[30] - -0.0045080321).abs() < 2e-10, "λ0′ {}", dx[30]);
    let loads = [
        3.4544898e-3,
        -2.5066304e-5,
        -5.9327328e-5,
        -2.8385106e-4,
        -2.8848961e-5,
    ];
    for (i, l) in loads.iter().enumerate() {
        assert!(
            (h[i] - l).abs() < 1e-7 * l.abs(),
            "load {i}: {} vs {l}",
            h[i]
        );
    }
}

fn blade(p: &ElasticParams, clamp: f64) -> ElasticBlade {
    let most = p.flap_modes.max(p.lag_modes).max(p.torsion_modes);
    ElasticBlade::new(p, clamp, &[0.5], quadrature_points(most))
}

/// The cantilever roots and α_i of §2.1, and the tensor values the document prints for
/// e = 0 (2 + 2 + 1 modes).
#[test]
fn cantilever_modes_and_tensors_match_the_document() {
    let roots = [1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349];
    for (i, r) in roots.iter().enumerate() {
        let m = CantileverMode::new(i + 1);
        assert!((m.beta - r).abs() < 1e-9, "β_{} = {}", i + 1, m.beta);
        // The clamped root and the free tip: φ(0) = φ'(0) = 0, φ''(1) = φ'''(1) = 0.
        let [f0, d0, _, i0] = m.eval(0.0);
        assert!(f0.abs() < 1e-13 && d0.abs() < 1e-12 && i0.abs() < 1e-13);
        assert!(m.eval(1.0)[2].abs() < 1e-10 * m.beta.powi(2));
    }
    // α_i as tabulated in the beam literature (0.734095514, 1.018467319, 0.999224497); the
    // model document prints α₂, α₃ about 2e-9 lower.
    for (i, a) in [0.734095514, 1.018467319, 0.999224497].iter().enumerate() {
        let got = CantileverMode::new(i + 1).alpha;
        assert!((got - a).abs() < 1e-9, "α_{} = {got}", i + 1);
    }
    let b = blade(&ElasticParams::default(), 0.0);
    let close = |got: f64, want: f64, tol: f64, what: &str| {
        assert!((got - want).abs() <= tol, "{what}: {got} vs {want}");
    };
    close(b.ktw[0], 1.193336, 1e-6, "K^Tw_11");
    close(b.ktw[1], -0.685855, 1e-6, "K^Tw_12");
    close(b.ktw[3], 6.478225, 1e-6, "K^Tw_22");
    close(b.bw[0], 12.3624, 1e-4, "B^w_11");
    close(b.bw[3], 485.5188, 1e-4, "B^w_22");
    close(b.bw[1], 0.0, 1e-10, "B^w_12");
    close(b.bt[0], 0.63661977, 1e-8, "b_1");
    close(b.fw[0], 0.56882574, 1e-8, "f_1");
    close(b.fw[1], 0.09076679, 1e-8, "f_2");
    close(b.gw[0], 2.133333, 1e-6, "G^w_1,11");
    close(b.gw[1], -1.49601, 1e-5, "G^w_1,12");
    close(b.gw[3], 11.613957, 1e-6, "G^w_1,22");
    close(b.gw[4], -0.212169, 1e-6, "G^w_2,11");
    close(b.gw[5], 1.944164, 1e-6, "G^w_2,12");
    close(b.gw[7], -2.133333, 1e-6, "G^w_2,22");
    close(b.hww[0], 3.56319, 1e-5, "H^ww_1,11");
    close(b.hww[1], -16.35332, 1e-5, "H^ww_1,12");
    close(b.hww[3], 269.26255, 1e-5, "H^ww_1,22");
    // Flap and lag use the same functions, so their tables are equal.
    assert_eq!(b.ktw, b.ktv);
    assert_eq!(b.gw, b.gv);
}

/// The quadrature is converged: every tensor with twice the points agrees to round-off,
/// for the largest mode count and a clamp offset; the mass matrices are ℓδ and ℓδ/2.
#[test]
fn galerkin_integrals_are_exact_to_round_off() {
    let p = ElasticParams {
        flap_modes: MAX_MODES,
        lag_modes: MAX_MODES,
        torsion_modes: MAX_MODES,
        ..ElasticParams::default()
    };
    let x = [0.3, 0.77, 0.98];
    let n = quadrature_points(MAX_MODES);
    let (a, b) = (
        ElasticBlade::new(&p, 0.1, &x, n),
        ElasticBlade::new(&p, 0.1, &x, 2 * n),
    );
    let pairs = [
        (&a.ktw, &b.ktw),
        (&a.bw, &b.bw),
        (&a.bwv, &b.bwv),
        (&a.kt, &b.kt),
        (&a.c, &b.c),
        (&a.gw, &b.gw),
        (&a.gv, &b.gv),
        (&a.hww, &b.hww),
        (&a.hwv, &b.hwv),
        (&a.hvv, &b.hvv),
        (&a.mw, &b.mw),
        (&a.mt, &b.mt),
    ];
    for (k, (u, v)) in pairs.iter().enumerate() {
        let scale = v.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        for (s, t) in u.iter().zip(v.iter()) {
            assert!((s - t).abs() <= 1e-12 * scale, "tensor {k}: {s} vs {t}");
        }
    }
    for (sa, sb) in a.stations.iter().zip(&b.stations) {
        for (u, v) in [(&sa.iw, &sb.iw), (&sa.iv, &sb.iv), (&sa.j, &sb.j)] {
            let scale = v.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            for (s, t) in u.iter().zip(v.iter()) {
                assert!((s - t).abs() <= 1e-12 * scale, "{s} vs {t}");
            }
        }
    }
    let nm = MAX_MODES;
    for i in 0..nm {
        for j in 0..nm {
            let d = if i == j { 0.9 } else { 0.0 };
            assert!((a.mw[i * nm + j] - d).abs() < 1e-12, "M^w {i}{j}");
            assert!((a.mt[i * nm + j] - d / 2.0).abs() < 1e-12, "M^t {i}{j}");
        }
    }
}

/// E1: rotating vacuum frequencies at θ = 0, e = 0, 3 + 3 + 2 modes, against the
/// document's Galerkin values; torsion against its closed form √(S_t ((2k−1)π/2)²/k_m² + 1);
/// and against a Hermite finite-element model of the rotating beam written here: at three
/// modes the Galerkin values are above it by their truncation error (≤ 0.2 %).
#[test]
fn vacuum_frequencies_e1() {
    let p = ElasticParams {
        flap_modes: 3,
        lag_modes: 3,
        torsion_modes: 2,
        ..ElasticParams::default()
    };
    let b = blade(&p, 0.0);
    let f = b.vacuum_frequencies(0.0);
    let pick = |kind: &str| -> Vec<f64> { f.iter().filter(|x| x.1 == kind).map(|x| x.0).collect() };
    let (flap, lag, tor) = (pick("flap"), pick("lag"), pick("torsion"));
    for (got, want) in flap.iter().zip([1.151289, 3.681859, 8.547732]) {
        assert!((got - want).abs() < 1e-6, "flap {got} vs {want}");
    }
    for (got, want) in lag.iter().zip([0.701406, 4.297371, 10.885767]) {
        assert!((got - want).abs() < 1e-6, "lag {got} vs {want}");
    }
    for (k, got) in tor.iter().enumerate() {
        let h = (2 * k + 1) as f64 * std::f64::consts::FRAC_PI_2;
        let want = (0.006 * h * h / 0.025f64.powi(2) + 1.0).sqrt();
        assert!((got - want).abs() < 1e-10, "torsion {got} vs {want}");
    }
    let (ff, fl) = (fem(0.0145, 0.0, 60), fem(0.0267, 1.0, 60));
    for (g, r) in flap.iter().zip(&ff).chain(lag.iter().zip(&fl)) {
        // The 3-mode truncation error dominates the 60-element one (~1e-7).
        assert!(
            *g >= r - 1e-6 && (g - r) / r < 2e-3,
            "Galerkin {g} vs FEM {r}"
        );
    }
    assert!((ff[0] - 1.150078).abs() < 2e-5, "FEM flap {}", ff[0]);
}

/// E3/E4 in exact form: in vacuum at fixed pitch the structural forces split into a
/// gradient (∂F_i/∂q_j symmetric at every q, so a potential V exists) and gyroscopic rate
/// terms that do no work (q̇ · [F(q, q̇) − F(q, 0)] = 0), which together conserve the Jacobi
/// integral ½ q̇ᵀ M q̇ + V(q). Central differences are exact for these quadratic forces.
#[test]
fn structural_forces_are_a_potential_plus_gyroscopic_terms() {
    let p = ElasticParams {
        flap_modes: 3,
        lag_modes: 2,
        torsion_modes: 2,
        structural_coupling: 0.5,
        precone: 0.05,
        ..ElasticParams::default()
    };
    let b = blade(&p, 0.07);
    let nq = b.coordinates();
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rand = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for theta in [0.0, 0.3, -0.2] {
        let q: Vec<f64> = (0..nq).map(|_| 0.1 * rand()).collect();
        let r: Vec<f64> = (0..nq).map(|_| 0.1 * rand()).collect();
        let zero = vec![0.0; nq];
        let (mut f1, mut f0) = (vec![0.0; nq], vec![0.0; nq]);
        b.structural_forces(theta, 0.0, &q, &r, &mut f1);
        b.structural_forces(theta, 0.0, &q, &zero, &mut f0);
        let work: f64 = r
            .iter()
            .zip(f1.iter().zip(&f0))
            .map(|(v, (a, c))| v * (a - c))
            .sum();
        let scale: f64 = f1.iter().map(|x| x.abs()).sum::<f64>() * 0.1;
        assert!(
            work.abs() < 1e-14 * scale.max(1.0),
            "gyroscopic work {work}"
        );
        let h = 1e-3;
        let mut k = vec![0.0; nq * nq];
        for j in 0..nq {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[j] += h;
            qm[j] -= h;
            let (mut fp, mut fm) = (vec![0.0; nq], vec![0.0; nq]);
            b.structural_forces(theta, 0.0, &qp, &zero, &mut fp);
            b.structural_forces(theta, 0.0, &qm, &zero, &mut fm);
            for i in 0..nq {
                k[i * nq + j] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        let big = k.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for i in 0..nq {
            for j in 0..i {
                let (a, c) = (k[i * nq + j], k[j * nq + i]);
                assert!(
                    (a - c).abs() < 1e-9 * big,
                    "θ = {theta}: K[{i}{j}] {a} vs {c}"
                );
            }
        }
    }
}

/// A static equilibrium of a one-bladed hover rotor at fixed controls (Newton on the
/// full state with the model's own Jacobian) and the eigenvalues there.
fn hover_equilibrium(rotor: &Rotor, c: &[f64]) -> (Vec<f64>, Vec<faer::c64>) {
    let n = rotor.states();
    let mut x = vec![0.0; n];
    for _ in 0..30 {
        let (f, _) = rhs(rotor, 0.0, &x, c);
        let norm = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if norm < 1e-14 {
            break;
        }
        let a = floquet_shared::linearize::state_jacobian(rotor, 0.0, &x, c);
        let rhs_col = faer::Mat::<f64>::from_fn(n, 1, |i, _| -f[i]);
        let dx = faer::linalg::solvers::Solve::solve(&a.partial_piv_lu(), &rhs_col);
        for i in 0..n {
            x[i] += dx[(i, 0)];
        }
    }
    let (f, _) = rhs(rotor, 0.0, &x, c);
    assert!(f.iter().all(|v| v.abs() < 1e-13), "no equilibrium: {f:?}");
    let a = floquet_shared::linearize::state_jacobian(rotor, 0.0, &x, c);
    (x, a.eigenvalues().expect("eigenvalues"))
}

fn hover_params(flap: usize, lag: usize, torsion: usize, elements: usize) -> RotorParams {
    RotorParams {
        blades: 1,
        elements,
        blade_model: BladeModel::Elastic,
        aerodynamics: Aerodynamics::Classical,
        inflow: Inflow::Frozen,
        frozen_inflow: Some(0.0),
        kinematics: crate::rotor::Kinematics::SmallAngle,
        advance_ratio: 0.0,
        lock_number: 5.0,
        profile_drag: 0.0,
        elastic: ElasticParams {
            flap_modes: flap,
            lag_modes: lag,
            torsion_modes: torsion,
            ..ElasticParams::default()
        },
        ..RotorParams::default()
    }
}

/// E2, hover flap-only with classical loads, λ = θ = c_d0 = 0: the document's eigenvalues
/// for one and two modes, and for one mode the constant-coefficient system built here
/// from the textbook beam function (mass ℓ, stiffness ∫T W'² + S_f β⁴, damping
/// (γ/6) Σ w_k x_k W(x_k)² at the Gauss stations).
#[test]
fn hover_flap_eigenvalues_e2() {
    let nearest = |ev: &[faer::c64], im: f64| -> faer::c64 {
        *ev.iter()
            .min_by(|a, b| (a.im - im).abs().total_cmp(&(b.im - im).abs()))
            .unwrap()
    };
    let one = Rotor::new(hover_params(1, 0, 0, 5));
    let (_, ev) = hover_equilibrium(&one, &[0.0; 4]);
    let s = nearest(&ev, 1.12);
    assert!(
        (s.re - -0.33605746).abs() < 1e-6 && (s.im - 1.12234399).abs() < 1e-6,
        "{s}"
    );
    // The same system assembled independently.
    let beta = 1.8751040687119611f64;
    let alpha = (beta.cosh() + beta.cos()) / (beta.sinh() + beta.sin());
    let phi = |x: f64| {
        (beta * x).cosh() - (beta * x).cos() - alpha * ((beta * x).sinh() - (beta * x).sin())
    };
    let dphi = |x: f64| {
        beta * ((beta * x).sinh() + (beta * x).sin()
            - alpha * ((beta * x).cosh() - (beta * x).cos()))
    };
    let (g, gw) = crate::rotor::gauss_legendre(40);
    let kt: f64 = g
        .iter()
        .zip(&gw)
        .map(|(z, w)| {
            let x = 0.5 * (z + 1.0);
            0.5 * w * 0.5 * (1.0 - x * x) * dphi(x).powi(2)
        })
        .sum();
    let k = kt + 0.0145 * beta.powi(4);
    let (r, w) = one.stations();
    let c: f64 = r
        .iter()
        .zip(w)
        .map(|(x, w)| 5.0 / 6.0 * w * x * phi(*x).powi(2))
        .sum();
    let (re, im) = (-c / 2.0, (k - c * c / 4.0).sqrt());
    assert!(
        (s.re - re).abs() < 1e-7 && (s.im - im).abs() < 1e-7,
        "{s} vs {re} {im}"
    );
    let two = Rotor::new(hover_params(2, 0, 0, 5));
    let (_, ev) = hover_equilibrium(&two, &[0.0; 4]);
    for (re, im) in [(-0.32911192, 1.10801911), (-0.25478666, 3.67032223)] {
        let s = nearest(&ev, im);
        assert!(
            (s.re - re).abs() < 1e-6 && (s.im - im).abs() < 1e-6,
            "{s} vs {re} {im}"
        );
    }
}

/// E7, hover coupled flap-lag-torsion stability at fixed collective (one blade, classical
/// loads with c_d0 = 0.01, σ = 0.1, a = 2π, momentum inflow frozen, E = 12): the lag mode
/// of the document's table - including the stiff in-plane blade that torsion flexibility
/// destabilizes at R_s = 0 and full structural coupling stabilizes - the flap mode and the
/// tip twist.
#[test]
fn hover_flap_lag_torsion_stability_e7() {
    let case = |lag_stiffness: f64, rs: f64, theta: f64| {
        let mut p = hover_params(2, 2, 1, 12);
        p.profile_drag = 0.01;
        p.solidity = 0.1;
        p.lift_slope = 2.0 * std::f64::consts::PI;
        let sa = p.solidity * p.lift_slope;
        p.frozen_inflow = Some(sa / 16.0 * ((1.0 + 24.0 * theta / sa).sqrt() - 1.0));
        p.elastic.lag_stiffness = lag_stiffness;
        p.elastic.structural_coupling = rs;
        let rotor = Rotor::new(p);
        hover_equilibrium(&rotor, &[theta, 0.0, 0.0, 0.0])
    };
    let mode = |ev: &[faer::c64], im: f64| -> faer::c64 {
        *ev.iter()
            .filter(|z| z.im > 0.0)
            .min_by(|a, b| (a.im - im).abs().total_cmp(&(b.im - im).abs()))
            .unwrap()
    };
    for (sl, rs, theta, re, im) in [
        (0.167, 0.0, 0.1, 0.00155, 1.4972),
        (0.167, 0.0, 0.3, 0.03323, 1.4727),
        (0.167, 1.0, 0.3, -0.06193, 1.6156),
        (0.0267, 0.0, 0.3, -0.01682, 0.7053),
        (0.0267, 1.0, 0.2, -0.01202, 0.7003),
    ] {
        let (_, ev) = case(sl, rs, theta);
        let s = mode(&ev, im);
        assert!(
            (s.re - re).abs() < 6e-6 && (s.im - im).abs() < 6e-5,
            "S_l = {sl}, R_s = {rs}, θ = {theta}: lag {s} vs {re} @ {im}"
        );
    }
    let (x, ev) = case(0.0267, 0.0, 0.3);
    let s = mode(&ev, 1.0786);
    assert!(
        (s.re - -0.3266).abs() < 6e-5 && (s.im - 1.0786).abs() < 6e-5,
        "flap {s}"
    );
    // Tip twist φ(1) = Σ q_t,k sin((2k−1)π/2) = q_t,1.
    assert!((x[4] - -0.0115).abs() < 6e-5, "tip twist {}", x[4]);
}

/// Hermite cubic finite elements of the rotating clamped-free beam, `ne` elements:
/// S w⁗ − (T w′)′ − soft·w = ω² w (flap: soft = 0; lag: soft = 1), T = (1 − x²)/2.
/// Natural frequencies ascending.
fn fem(stiff: f64, soft: f64, ne: usize) -> Vec<f64> {
    let h = 1.0 / ne as f64;
    let nd = 2 * (ne + 1);
    let mut k = faer::Mat::<f64>::zeros(nd, nd);
    let mut m = faer::Mat::<f64>::zeros(nd, nd);
    let (g, gw) = crate::rotor::gauss_legendre(6);
    for el in 0..ne {
        let x0 = el as f64 * h;
        for (z, wz) in g.iter().zip(&gw) {
            let s = 0.5 * (z + 1.0);
            let (x, w) = (x0 + s * h, 0.5 * h * wz);
            let n = [
                1.0 - 3.0 * s * s + 2.0 * s.powi(3),
                h * (s - 2.0 * s * s + s.powi(3)),
                3.0 * s * s - 2.0 * s.powi(3),
                h * (-s * s + s.powi(3)),
            ];
            let d1 = [
                (-6.0 * s + 6.0 * s * s) / h,
                1.0 - 4.0 * s + 3.0 * s * s,
                (6.0 * s - 6.0 * s * s) / h,
                -2.0 * s + 3.0 * s * s,
            ];
            let d2 = [
                (-6.0 + 12.0 * s) / (h * h),
                (-4.0 + 6.0 * s) / h,
                (6.0 - 12.0 * s) / (h * h),
                (-2.0 + 6.0 * s) / h,
            ];
            let t = 0.5 * (1.0 - x * x);
            for a in 0..4 {
                for c in 0..4 {
                    let (ia, ic) = (2 * el + a, 2 * el + c);
                    k[(ia, ic)] +=
                        w * (stiff * d2[a] * d2[c] + t * d1[a] * d1[c] - soft * n[a] * n[c]);
                    m[(ia, ic)] += w * n[a] * n[c];
                }
            }
        }
    }
    // Clamp w = w' = 0 at the root: drop the first two degrees of freedom.
    let r = nd - 2;
    let kk = faer::Mat::<f64>::from_fn(r, r, |i, j| k[(i + 2, j + 2)]);
    let mm = faer::Mat::<f64>::from_fn(r, r, |i, j| m[(i + 2, j + 2)]);
    let l = mm.llt(faer::Side::Lower).expect("mass positive definite");
    let a = faer::linalg::solvers::Solve::solve(&l, &kk);
    let ev = a.eigenvalues().expect("eigenvalues");
    let mut w: Vec<f64> = ev.iter().map(|z| z.re.sqrt()).collect();
    w.sort_by(f64::total_cmp);
    // The dense solver's eigenvalues carry an absolute error ~ε‖M⁻¹K‖ (1e-7 of the lowest
    // at 120 elements): refine the lowest ones by shifted inverse iteration (relative
    // accuracy) with Rayleigh quotients.
    for wi in w.iter_mut().take(4) {
        let sigma = *wi * *wi * (1.0 - 1e-6);
        let shifted = faer::Mat::<f64>::from_fn(r, r, |i, j| kk[(i, j)] - sigma * mm[(i, j)]);
        let lu = shifted.partial_piv_lu();
        let mut x = faer::Mat::<f64>::from_fn(r, 1, |i, _| 1.0 + (i as f64).sin());
        let mut lambda = sigma;
        for _ in 0..20 {
            let y = faer::linalg::solvers::Solve::solve(&lu, &(&mm * &x));
            let n = y.norm_l2();
            x = y * faer::Scale(1.0 / n);
            let (kx, mx) = (&kk * &x, &mm * &x);
            let num: f64 = (0..r).map(|i| x[(i, 0)] * kx[(i, 0)]).sum();
            let den: f64 = (0..r).map(|i| x[(i, 0)] * mx[(i, 0)]).sum();
            lambda = num / den;
        }
        *wi = lambda.sqrt();
    }
    w
}

/// The Galerkin frequencies converge to the finite-element ones (120 elements) as modes
/// are added, within 1e-6 for the first three at 24 modes. The convergence is algebraic,
/// about n⁻⁴·⁵ for the first flap mode (relative error 4.3e-3, 3.6e-4, 1.8e-5, 6.9e-7,
/// 9.7e-8 at 2, 4, 8, 16, 24 modes), because the rotating mode is not a finite sum of the
/// nonrotating ones; the shipped cases use 2-4 modes per kind (E1's 3-mode values are
/// 1e-3 high).
#[test]
fn galerkin_converges_to_finite_elements_with_the_mode_count() {
    let reference = fem(0.0145, 0.0, 120);
    let mut last = f64::INFINITY;
    for n in [2, 4, 8, 16, 24] {
        let p = ElasticParams {
            flap_modes: n,
            lag_modes: 0,
            torsion_modes: 0,
            ..ElasticParams::default()
        };
        let f = blade(&p, 0.0).vacuum_frequencies(0.0);
        let err = (f[0].0 - reference[0]) / reference[0];
        assert!(
            err.abs() < last,
            "n = {n}: relative error {err:e} after {last:e}"
        );
        last = err.abs();
        if n == 24 {
            for (g, r) in f.iter().zip(&reference).take(3) {
                assert!(((g.0 - r) / r).abs() < 1e-6, "24 modes: {} vs FEM {r}", g.0);
            }
        }
    }
}

/// The limits of the rotating beam: nonrotating frequencies β_i²√S and (2i−1)(π/2)√S_t/k_m
/// when the stiffness dwarfs the centrifugal terms; Southwell's ω² − ω_nr² → K^T_11 =
/// 1.193336 for a stiff blade; lag ω² = flap ω² − 1 at equal stiffness (the in-plane
/// centrifugal softening); and the rotating string √(n(2n − 1)) approached from above as
/// S → 0 (slowly: the clamped beam functions impose w′(0) = 0, which a string does not
/// have).
#[test]
fn rotating_beam_limits() {
    let stiff = ElasticParams {
        flap_modes: 3,
        lag_modes: 3,
        torsion_modes: 2,
        flap_stiffness: 1e6,
        lag_stiffness: 1e6,
        torsion_stiffness: 1e6,
        ..ElasticParams::default()
    };
    let f = blade(&stiff, 0.0).vacuum_frequencies(0.0);
    let kind = |f: &[(f64, &str)], k: &str| -> Vec<f64> {
        f.iter().filter(|x| x.1 == k).map(|x| x.0).collect()
    };
    let roots: Vec<f64> = (1..=3).map(|i| CantileverMode::new(i).beta).collect();
    for k in ["flap", "lag"] {
        for (w, b) in kind(&f, k).iter().zip(&roots) {
            let nr = b * b * 1e3;
            assert!(((w - nr) / nr).abs() < 1e-6, "{k}: {w} vs {nr}");
        }
    }
    for (i, w) in kind(&f, "torsion").iter().enumerate() {
        let nr = (2 * i + 1) as f64 * std::f64::consts::FRAC_PI_2 * 1e3 / 0.025;
        assert!(((w - nr) / nr).abs() < 1e-6, "torsion: {w} vs {nr}");
    }
    // Southwell: ω² − β⁴S → K^T_11 for a stiff blade.
    let one = ElasticParams {
        flap_modes: 3,
        lag_modes: 3,
        torsion_modes: 0,
        flap_stiffness: 1e4,
        lag_stiffness: 1e4,
        ..ElasticParams::default()
    };
    let f = blade(&one, 0.0).vacuum_frequencies(0.0);
    let (flap, lag) = (kind(&f, "flap"), kind(&f, "lag"));
    let nr = roots[0].powi(4) * 1e4;
    assert!(
        (flap[0].powi(2) - nr - 1.193336).abs() < 2e-4,
        "{}",
        flap[0].powi(2) - nr
    );
    for (wf, wl) in flap.iter().zip(&lag) {
        assert!(
            (wf * wf - 1.0 - wl * wl).abs() < 1e-9 * wf * wf,
            "{wf} {wl}"
        );
    }
    let mut last = [f64::INFINITY; 2];
    for n in [2, 4, 8, 16] {
        let string = ElasticParams {
            flap_modes: n,
            lag_modes: 0,
            torsion_modes: 0,
            flap_stiffness: 1e-10,
            ..ElasticParams::default()
        };
        let f = blade(&string, 0.0).vacuum_frequencies(0.0);
        for k in 0..2 {
            let exact = (((k + 1) * (2 * k + 1)) as f64).sqrt();
            let w = f[k].0;
            assert!(w > exact && w < last[k], "n = {n}, mode {k}: {w} ({exact})");
            last[k] = w;
        }
    }
    assert!(last[0] - 1.0 < 0.01, "16 modes: {}", last[0]);
}

/// The rigid-limit rotor of E6: `blades` blades of `blade`, QS-linear loads at μ = 0.3 with
/// frozen inflow λ, exact kinematics, no root springs (P_β = 1, ω_ζ ≈ 0); the elastic blade
/// with one linear function per kind (a rigid rotation about the root) and no torsion.
/// Differences per equation at ε and ε/2 that fall eightfold (to within 7-9): the two
/// models agree up to the third order.
pub(crate) fn assert_third_order(a: &[f64], b: &[f64]) {
    for k in 0..a.len() {
        let ratio = a[k] / b[k];
        assert!(
            (7.0..9.0).contains(&ratio),
            "equation {k}: differences {} and {}, ratio {ratio}",
            a[k],
            b[k]
        );
    }
}

/// The rigid-limit tests' light support: every degree of freedom, 5 % damping (light, so
/// that the blades move it at O(1)).
pub(crate) fn rigid_limit_support() -> Vec<crate::rotor::body::BodyDof> {
    use crate::rotor::body::{BodyAxis, BodyDof};
    [(BodyAxis::X, 6.0, 0.6), (BodyAxis::Y, 4.0, 0.8)]
        .into_iter()
        .chain([(BodyAxis::Roll, 3.0, 0.5), (BodyAxis::Pitch, 5.0, 0.4)])
        .map(|(axis, mass, frequency)| BodyDof {
            axis,
            mass,
            frequency,
            damping: 0.05,
        })
        .collect()
}

pub(crate) fn rigid_limit_params(blades: usize, blade: BladeModel, lambda: f64) -> RotorParams {
    RotorParams {
        blades,
        elements: 6,
        blade_model: blade,
        aerodynamics: Aerodynamics::QsLinear,
        inflow: Inflow::Frozen,
        frozen_inflow: Some(lambda),
        kinematics: crate::rotor::Kinematics::Exact,
        advance_ratio: 0.3,
        flap_frequency: 1.0,
        lag_frequency: 1e-9,
        profile_drag: 0.0,
        elastic: ElasticParams {
            flap_modes: 1,
            lag_modes: 1,
            torsion_modes: 0,
            basis: GalerkinBasis::Linear,
            ..ElasticParams::default()
        },
        ..RotorParams::default()
    }
}

/// E6, the rigid limit: with one linear function per kind (W = V = x, a rigid rotation
/// about the root, no bending stiffness, no torsion), quasi-steady loads in forward flight,
/// the elastic right-hand side equals the rigid flap-lag blade's (exact kinematics, P_β = 1,
/// ω_ζ = 0; q_w = β, q_v = −ζ) up to the third order the second-order ordering drops: the
/// difference falls eightfold when the amplitudes, pitch and inflow are halved.
#[test]
fn rigid_limit_e6() {
    let base = |blade: BladeModel, lambda: f64| rigid_limit_params(1, blade, lambda);
    let diff = |eps: f64| -> [f64; 2] {
        let rigid = Rotor::new(base(BladeModel::FlapLag, eps));
        let elastic = Rotor::new(base(BladeModel::Elastic, eps));
        let (beta, beta_d, zeta, zeta_d) = (1.5 * eps, 0.4 * eps, -0.8 * eps, 0.3 * eps);
        let c = [2.0 * eps, 0.7 * eps, -0.9 * eps, 0.0];
        let mut worst = [0.0f64; 2];
        for t in [0.0, 0.9, 2.3, 4.1] {
            let (r, _) = rhs(&rigid, t, &[beta, beta_d, zeta, zeta_d], &c);
            let (e, _) = rhs(&elastic, t, &[beta, -zeta, beta_d, -zeta_d], &c);
            worst[0] = worst[0].max((e[2] - r[1]).abs());
            worst[1] = worst[1].max((-e[3] - r[3]).abs());
        }
        worst
    };
    assert_third_order(&diff(0.02), &diff(0.01));
}

/// The reference's span rule (`inertia_points`) against the tensors' far finer one: the
/// mass, first moment, the mode masses and first moments and the foreshortening kernel
/// (∫ x I^w(x) dx is the tension tensor K^T_w of §4) agree to 1e-13 for every mode count.
#[test]
fn the_support_span_rule_matches_the_tensor_rule() {
    for n in [1, 2, 3, 4, 6, 8, 12, 16, 24] {
        let p = ElasticParams {
            flap_modes: n,
            lag_modes: n,
            torsion_modes: 1,
            ..ElasticParams::default()
        };
        let b = blade(&p, 0.05);
        assert!(
            b.support.is_none(),
            "the fixed hub builds no support tensors"
        );
        let rule = span_rule(&b);
        assert_eq!(rule.len(), inertia_points(n));
        let mut worst: f64 = 0.0;
        let sum = |f: &dyn Fn(f64, &Station) -> f64| -> f64 {
            rule.iter().map(|(w, st)| w * f(st.x, st)).sum()
        };
        worst = worst.max((sum(&|_, _| 1.0) - b.length).abs());
        worst = worst.max((sum(&|x, _| x * x) - (1.0 - 0.05f64.powi(3)) / 3.0).abs());
        for i in 0..n {
            worst = worst.max((sum(&|x, st| x * st.w[i]) - b.fw[i]).abs());
            for l in 0..n {
                let mm = sum(&|_, st| st.w[i] * st.w[l]);
                worst = worst.max((mm - b.mw[i * n + l]).abs());
                let kt = sum(&|x, st| x * st.iw[i * n + l]);
                worst = worst.max((kt - b.ktw[i * n + l]).abs() / b.ktw[i * n + i].abs().max(1.0));
                let c = sum(&|_, st| st.w[i] * st.v[l]);
                worst = worst.max((c - b.c[i * n + l]).abs());
            }
        }
        // Products of three functions (a mode, a foreshortening kernel, a mode, as in
        // ∫ r × ∂r/∂q) against the tensors' rule itself.
        let basis = ModeBasis {
            bending: (1..=n).map(CantileverMode::new).collect(),
            linear: false,
            clamp: 0.05,
            len: b.length,
            nf: n,
            nl: n,
            nt: 1,
        };
        let (g, gw) = gauss_legendre(quadrature_points(n));
        let fine: Vec<(f64, Station)> = g
            .iter()
            .zip(&gw)
            .map(|(z, wz)| {
                let xr = 0.05 + 0.5 * b.length * (z + 1.0);
                (0.5 * b.length * wz, station(&basis, xr, &g, &gw))
            })
            .collect();
        let m = n.min(4);
        for i in 0..m {
            for l in 0..m {
                for k in 0..m {
                    let f = |st: &Station| st.w[k] * st.iw[i * n + l] + st.v[k] * st.iv[i * n + l];
                    let coarse: f64 = rule.iter().map(|(w, st)| w * f(st)).sum();
                    let exact: f64 = fine.iter().map(|(w, st)| w * f(st)).sum();
                    worst = worst.max((coarse - exact).abs() / exact.abs().max(1.0));
                }
            }
        }
        assert!(worst < 1e-13, "{n} modes: {worst:.2e}");
    }
}

/// Gauss points of the span rule of [`exact_span_terms`]: products of up to three mode
/// functions (a shape, a foreshortening kernel and a displacement) and the foreshortening
/// squared; within 1e-13 of the tensors' rule for the mode counts allowed (tested below;
/// 3n + 4 points are not).
fn inertia_points(max_modes: usize) -> usize {
    4 * max_modes.max(1) + 8
}

/// Gauss nodes on the beam with their weights and each node's mode and foreshortening
/// table (the foreshortening I(x) by its own integral from the clamp).
fn span_rule(b: &ElasticBlade) -> Vec<(f64, Station)> {
    let points = quadrature_points(b.nf.max(b.nl).max(b.nt));
    let basis = ModeBasis::new(&b.params, b.clamp);
    let (g, gw) = gauss_legendre(points);
    let (gi, wi) = gauss_legendre(inertia_points(b.nf.max(b.nl)));
    gi.iter()
        .zip(&wi)
        .map(|(z, wz)| {
            let xr = b.clamp + 0.5 * b.length * (z + 1.0);
            (0.5 * b.length * wz, station(&basis, xr, &g, &gw))
        })
        .collect()
}

/// The span integrals of [`SpanTerms`] and the [`CoordinateTerms`] with nothing dropped:
/// node by node on the span rule with the exact position
/// r(q) = e x̂ + (x − e + u) e_a + w e_w + v ŷ, its rate, the relative velocity
/// v = ṙ + ẑ × r and A₀ = ü₀ e_a + 2ẑ × ṙ + ẑ × (ẑ × r) + 2ω × v.
fn exact_span_terms(
    b: &ElasticBlade,
    x: &[f64],
    rate: [f64; 3],
) -> (SpanTerms<f64>, Vec<CoordinateTerms<f64>>) {
    let (nf, nl) = (b.nf, b.nl);
    let (nb, nq) = (nf + nl, b.coordinates());
    let (qw, qv) = (&x[..nf], &x[nf..nb]);
    let (rw, rv) = (&x[nq..nq + nf], &x[nq + nf..nq + nb]);
    let (cb, sb, e0) = (b.cos_precone, b.sin_precone, b.clamp);
    let dot = |a: &[f64], c: &[f64]| a.iter().zip(c).map(|(x, y)| x * y).sum::<f64>();
    let cr = |a: [f64; 3], c: [f64; 3]| {
        [
            a[1] * c[2] - a[2] * c[1],
            a[2] * c[0] - a[0] * c[2],
            a[0] * c[1] - a[1] * c[0],
        ]
    };
    let (e_a, e_w, e_v) = ([cb, 0.0, sb], [-sb, 0.0, cb], [0.0, 1.0, 0.0]);
    let mut c: Vec<CoordinateTerms<f64>> = (0..nb)
        .map(|_| CoordinateTerms {
            g: [0.0; 3],
            h: [0.0; 3],
            coriolis: 0.0,
        })
        .collect();
    let mut t = SpanTerms {
        r: [0.0; 3],
        rrt: [0.0; 6],
        force: [0.0; 3],
        moment: [0.0; 3],
    };
    for (wn, nd) in span_rule(b) {
        let (w, wd) = (dot(qw, &nd.w), dot(rw, &nd.w));
        let (v, vd) = (dot(qv, &nd.v), dot(rv, &nd.v));
        // a_i = (I q)_i and (I q̇)_i.
        let mut a = vec![0.0; nb];
        let mut ad = vec![0.0; nb];
        for i in 0..nf {
            a[i] = dot(qw, &nd.iw[i * nf..(i + 1) * nf]);
            ad[i] = dot(rw, &nd.iw[i * nf..(i + 1) * nf]);
        }
        for j in 0..nl {
            a[nf + j] = dot(qv, &nd.iv[j * nl..(j + 1) * nl]);
            ad[nf + j] = dot(rv, &nd.iv[j * nl..(j + 1) * nl]);
        }
        let q: Vec<f64> = qw.iter().chain(qv).copied().collect();
        let qd: Vec<f64> = rw.iter().chain(rv).copied().collect();
        let u = -0.5 * dot(&q, &a);
        let u_d = -dot(&qd, &a);
        let u_dd = -dot(&qd, &ad);
        let s = nd.x - e0 + u;
        let r = [e0 + s * cb - w * sb, v, s * sb + w * cb];
        let rd = [u_d * cb - wd * sb, vd, u_d * sb + wd * cb];
        let vrel = [rd[0] - r[1], rd[1] + r[0], rd[2]];
        let cor = cr(rate, vrel).map(|c| 2.0 * c);
        let base = [
            u_dd * cb - 2.0 * rd[1] - r[0] + cor[0],
            2.0 * rd[0] - r[1] + cor[1],
            u_dd * sb + cor[2],
        ];
        let rb = cr(r, base);
        for k in 0..3 {
            t.force[k] += wn * base[k];
            t.moment[k] += wn * rb[k];
            t.r[k] += wn * r[k];
        }
        for (n, (k, l)) in [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
            .into_iter()
            .enumerate()
        {
            t.rrt[n] += wn * r[k] * r[l];
        }
        for i in 0..nb {
            // ∂r/∂q_i = −a_i e_a + φ_i e_i.
            let (phi, dir) = if i < nf {
                (nd.w[i], e_w)
            } else {
                (nd.v[i - nf], e_v)
            };
            let g = [0, 1, 2].map(|k| phi * dir[k] - a[i] * e_a[k]);
            let h = cr(r, g);
            for k in 0..3 {
                c[i].g[k] += wn * g[k];
                c[i].h[k] += wn * h[k];
                c[i].coriolis += wn * g[k] * cor[k];
            }
        }
    }
    (t, c)
}

/// The support's span terms contracted from the tensors against the exact node-by-node
/// integrals: with every blade deflection, rate and the body's rate scaled by ε, each
/// component of a first-order term (G_i, H_i, ∫r, ∫rrᵀ) differs by O(ε²) or less and each
/// component of a second-order one (the Coriolis generalized forces, ∫A₀, ∫r × A₀) by
/// O(ε³) or less: halving ε divides every component's difference by at least 4 and 8 (a
/// wrong term of the kept orders leaves a ratio of 2 or 4 in its component; at ε = 10⁻³ it
/// shows unless its coefficient is below 10⁻³ of the dropped ones'). A large precone and
/// clamp offset (so the e sin β_p terms are not small), flap and lag modes of both kinds,
/// the linear basis too, and a body rate with every component.
#[test]
fn the_support_terms_equal_the_exact_integrals_to_the_blades_order() {
    for (nf, nl, basis) in [
        (3, 2, GalerkinBasis::Cantilever),
        (1, 3, GalerkinBasis::Cantilever),
        (1, 1, GalerkinBasis::Linear),
    ] {
        let p = ElasticParams {
            flap_modes: nf,
            lag_modes: nl,
            torsion_modes: 1,
            precone: 0.3,
            basis,
            ..ElasticParams::default()
        };
        let mut b = blade(&p, 0.3);
        b.add_support_tensors(quadrature_points(nf.max(nl)));
        let nq = b.coordinates();
        let state = |eps: f64| -> (Vec<f64>, [f64; 3]) {
            let mut x = vec![0.0; 2 * nq];
            for (i, v) in x.iter_mut().enumerate() {
                *v = eps * (0.9 - 0.37 * i as f64 + 0.05 * (i * i) as f64).sin();
            }
            (x, [0.8 * eps, -0.5 * eps, 0.3 * eps])
        };
        // Every component's difference, first-order group and second-order group.
        let diff = |eps: f64| -> (Vec<f64>, Vec<f64>) {
            let (x, rate) = state(eps);
            let mut oc = Vec::new();
            let o = b.span_terms(&x, rate, |i, c| oc.push((i, c)));
            let (r, rc) = exact_span_terms(&b, &x, rate);
            assert_eq!(oc.len(), nf + nl);
            let d = |a: &[f64], c: &[f64]| a.iter().zip(c).map(|(x, y)| (x - y).abs()).collect();
            let mut first: Vec<f64> = d(&o.r, &r.r);
            first.extend(d(&o.rrt, &r.rrt));
            let mut second: Vec<f64> = d(&o.force, &r.force);
            second.extend(d(&o.moment, &r.moment));
            for (i, c) in &oc {
                first.extend(d(&c.g, &rc[*i].g));
                first.extend(d(&c.h, &rc[*i].h));
                second.push((c.coriolis - rc[*i].coriolis).abs());
            }
            (first, second)
        };
        let (a1, a2) = diff(1e-3);
        let (b1, b2) = diff(5e-4);
        for (group, a, c, least, floor) in [
            ("first", &a1, &b1, 3.5, 1e-13),
            ("second", &a2, &b2, 7.0, 1e-13),
        ] {
            let mut seen = 0;
            for (k, (x, y)) in a.iter().zip(c.iter()).enumerate() {
                // Components the contraction gets to round-off (nothing of the dropped
                // orders in them) have nothing to halve.
                if *x < floor {
                    continue;
                }
                seen += 1;
                assert!(
                    x / y > least,
                    "{nf}/{nl}: {group}-order component {k}: {x:.3e} / {y:.3e}"
                );
            }
            assert!(seen > 0, "{nf}/{nl}: no {group}-order term was truncated");
        }
        // At ε = 0 they are the same integrals (the undeflected blade at rest).
        let (z1, z2) = diff(0.0);
        let worst = z1.iter().chain(&z2).fold(0.0f64, |m, v| m.max(*v));
        assert!(worst < 1e-13, "{worst:.2e}");
    }
}

/// E6 on a moving support: with one linear function per kind (a rigid rotation about the
/// root) the elastic blade on a support with every degree of freedom equals the rigid
/// flap-lag blade on it (docs/rotor-body.md §3.1-3.3, a separate derivation with closed-form
/// span integrals), blade and body accelerations alike, up to the third order the elastic
/// blade's second-order kinematics drop: the difference falls eightfold when the blade's
/// and the body's states, the pitch and the inflow are halved. Two blades at different
/// deflections: with one, the undeformed blade's centrifugal pull accelerates the body at
/// O(1) and the second-order ∂r/∂q of the elastic kinematics shows at O(ε²).
#[test]
fn rigid_limit_on_a_support() {
    use crate::rotor::body::BodyParams;
    let base = |blade: BladeModel, lambda: f64| RotorParams {
        body: Some(BodyParams {
            height: 0.3,
            dofs: rigid_limit_support(),
        }),
        ..rigid_limit_params(2, blade, lambda)
    };
    let diff = |eps: f64| -> [f64; 6] {
        let rigid = Rotor::new(base(BladeModel::FlapLag, eps));
        let elastic = Rotor::new(base(BladeModel::Elastic, eps));
        let (beta, beta_d, zeta, zeta_d) = (1.5 * eps, 0.4 * eps, -0.8 * eps, 0.3 * eps);
        let body = [0.7, -0.5, 0.4, 0.9, -0.6, 0.3, 0.5, -0.8].map(|v| v * eps);
        let c = [2.0 * eps, 0.7 * eps, -0.9 * eps, 0.0];
        let mut worst = [0.0f64; 6];
        for t in [0.0, 0.9, 2.3, 4.1] {
            // The second blade at other deflections and rates.
            let mut xr = vec![beta, beta_d, zeta, zeta_d];
            xr.extend([-0.6 * eps, 0.9 * eps, 1.1 * eps, -0.7 * eps]);
            let mut xe = vec![beta, -zeta, beta_d, -zeta_d];
            xe.extend([-0.6 * eps, -1.1 * eps, 0.9 * eps, 0.7 * eps]);
            xr.extend(body);
            xe.extend(body);
            let (r, _) = rhs(&rigid, t, &xr, &c);
            let (e, _) = rhs(&elastic, t, &xe, &c);
            for q in 0..2 {
                worst[0] = worst[0].max((e[4 * q + 2] - r[4 * q + 1]).abs());
                worst[1] = worst[1].max((-e[4 * q + 3] - r[4 * q + 3]).abs());
            }
            for k in 0..4 {
                worst[2 + k] = worst[2 + k].max((e[8 + 2 * k + 1] - r[8 + 2 * k + 1]).abs());
            }
        }
        worst
    };
    assert_third_order(&diff(0.02), &diff(0.01));
}
