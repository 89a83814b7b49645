//! Linear periodic systems against independent references: the Mathieu equation's FTM
//! integrated directly (adaptive DP45 at tight tolerance, no shooting, no finite
//! differences), Liouville's det φ(2π) = exp(∫ trace A), and constant-coefficient
//! systems whose exponents are known in closed form.

use floquet_models::case::{parse_case, CaseSystem};
use floquet_models::linear::LinearSystem;
use floquet_shared::columns::CHUNK_WIDTH;
use floquet_shared::faer::{c64, Mat, MatMut, MatRef};
use floquet_shared::integrate::Method;
use floquet_shared::shooting::Theory;
use floquet_shared::stability::eigenpairs;
use floquet_shared::system::PeriodicSystem;
use floquet_tests::*;
use std::f64::consts::PI;

fn linear_case(text: &str) -> LinearSystem {
    match parse_case(text, "test case").unwrap().system {
        CaseSystem::Linear(s) => s,
        _ => panic!("linear case expected"),
    }
}

fn det2(m: &Mat<f64>) -> f64 {
    m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)]
}

const MATHIEU: &str = include_str!("../cases/mathieu.toml");

#[test]
fn mathieu_multipliers_against_direct_integration() {
    let sys = linear_case(MATHIEU);
    let reference = reference_ftm(&sys);
    let liouville = sys.trace_integral().exp();
    // The reference itself satisfies Liouville's formula.
    assert!((det2(&reference) - liouville).abs() < 1e-12);
    let zr = eigenpairs(reference.as_ref()).unwrap().values;
    for (method, spr) in [(Method::Rk4, 3600), (Method::Dp45, 360)] {
        let mut st = setup(Theory::Classical, method, spr);
        st.integration.rtol = 1e-12;
        st.integration.atol = 1e-14;
        let sol = trim(&sys, &st);
        let ftm = sol.phi11();
        assert!(
            (det2(&ftm) - liouville).abs() < 1e-9,
            "{method:?}: det {} vs exp(∫tr A) {liouville}",
            det2(&ftm)
        );
        let z: Vec<c64> = modes(&sys, &sol).iter().map(|m| m.multiplier).collect();
        let e = match_sets(&z, &zr);
        assert!(e < 1e-9, "{method:?}: multipliers differ by {e:e}");
        // Damping of a complex pair: (1/2π) ln|z| = (1/4π) ∫ tr A = −0.01 exactly.
        for m in modes(&sys, &sol) {
            assert!((m.damping + 0.01).abs() < 1e-9, "damping {}", m.damping);
        }
    }
}

#[test]
fn forced_response_is_periodic() {
    let sys = linear_case(MATHIEU);
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 3600));
    let x0 = sol.initial_state().to_vec();
    let ode = Direct {
        sys: &sys,
        forced: true,
    };
    let mut y = x0.clone();
    reference_solve(&ode, &mut y, 2.0 * PI);
    for i in 0..2 {
        assert!(
            (y[i] - x0[i]).abs() < 1e-9,
            "x(2π) − x(0) = {}",
            y[i] - x0[i]
        );
    }
    // And it is not the trivial answer.
    assert!(x0.iter().map(|v| v.abs()).sum::<f64>() > 1e-3);
}

fn oscillator_toml(q: usize, omega: f64, zeta: f64) -> String {
    let n = 2 * q;
    let mut rows = vec![vec![0.0; n]; n];
    for b in 0..q {
        rows[2 * b][2 * b + 1] = 1.0;
        rows[2 * b + 1][2 * b] = -omega * omega;
        rows[2 * b + 1][2 * b + 1] = -2.0 * zeta * omega;
    }
    let a0: Vec<String> = rows
        .iter()
        .map(|r| {
            format!(
                "[{}]",
                r.iter()
                    .map(|v| format!("{v:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    format!(
        "kind = \"linear\"\nstates = {n}\n[symmetry]\nblades = {q}\nstates_per_blade = 2\n\
         [matrix]\na0 = [{}]\n",
        a0.join(", ")
    )
}

/// Constant coefficients: exponents −ζω ± iω√(1−ζ²) exactly, and the frequency above
/// the principal range (ω = 3.3 > 1/2) must be resolved by the eigenvector-derivative
/// rule, j = 3.
#[test]
fn constant_coefficient_exponents_and_frequency_resolution() {
    let (omega, zeta) = (3.3, 0.05);
    let sys = linear_case(&oscillator_toml(1, omega, zeta));
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    for theory in [Theory::Fast, Theory::Classical] {
        let sol = trim(&sys, &setup(theory, Method::Rk4, 3600));
        let ms = modes(&sys, &sol);
        assert_eq!(ms.len(), 2);
        for m in &ms {
            assert!(
                (m.damping + zeta * omega).abs() < 1e-8,
                "damping {}",
                m.damping
            );
            assert!(
                (m.frequency.abs() - wd).abs() < 1e-8,
                "frequency {}",
                m.frequency
            );
            assert_eq!(m.harmonic.abs(), 3);
        }
    }
}

/// Q identical uncoupled blades: the EFTM exponents are s + i p (p = 0, ±1 for Q = 3),
/// the inter-blade phase index of the rotor-model spec §9 (collective, progressive,
/// regressive), so the resolved frequencies are ω_d, ω_d + 1, ω_d − 1.
#[test]
fn uncoupled_blades_give_phase_shifted_frequencies() {
    let (omega, zeta) = (1.15, 0.1);
    let sys = linear_case(&oscillator_toml(3, omega, zeta));
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 3600));
    let ms = modes(&sys, &sol);
    assert_eq!(ms.len(), 6);
    let mut pos: Vec<f64> = ms
        .iter()
        .map(|m| m.frequency)
        .filter(|f| *f > 0.0)
        .collect();
    pos.sort_by(f64::total_cmp);
    let expect = [wd - 1.0, wd, wd + 1.0];
    assert_eq!(pos.len(), 3, "{pos:?}");
    for (a, b) in pos.iter().zip(expect) {
        assert!((a - b).abs() < 1e-8, "{pos:?} vs {expect:?}");
    }
    for m in &ms {
        assert!((m.damping + zeta * omega).abs() < 1e-8);
        assert!(m.condition < 1.5 && m.residual < 1e-12);
    }
}

/// The chunked right-hand side sees blocks of exactly CHUNK_WIDTH columns; a linear
/// system's block product must equal A(t)·x column by column.
#[test]
fn linear_block_rhs_matches_matrix_vector_product() {
    let sys = random_symmetric_linear(3, 3, 3, 2, 3);
    let n = sys.states();
    let mut rng = Rng::new(5);
    let x: Vec<f64> = (0..n * CHUNK_WIDTH).map(|_| rng.sym()).collect();
    let mut dx = vec![0.0; n * CHUNK_WIDTH];
    let mut ws = sys.workspace(CHUNK_WIDTH);
    let t = 0.77;
    sys.rhs_block(
        t,
        MatRef::from_column_major_slice(&x, n, CHUNK_WIDTH),
        MatRef::from_column_major_slice(&[], 0, CHUNK_WIDTH),
        MatMut::from_column_major_slice_mut(&mut dx, n, CHUNK_WIDTH),
        MatMut::from_column_major_slice_mut(&mut [], 0, CHUNK_WIDTH),
        &mut ws,
    );
    let a = sys.a_at(t);
    let g = sys.g_at(t);
    for j in 0..CHUNK_WIDTH {
        for i in 0..n {
            let mut v = g[i];
            for k in 0..n {
                v += a[(i, k)] * x[j * n + k];
            }
            assert!((v - dx[j * n + i]).abs() < 1e-14);
        }
    }
}
