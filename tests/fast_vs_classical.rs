//! Fast Floquet theory (ΔT = 2π/Q with the blade shift) against the classical theory
//! (2π) on every symmetric test system: same trim, and eig(EFTM)^Q = eig(FTM).

use floquet_models::case::{parse_case, CaseSystem};
use floquet_models::duffing::{DuffingParams, DuffingRing};
use floquet_shared::faer::{c64, Mat, MatMut, MatRef};
use floquet_shared::integrate::Method;
use floquet_shared::shooting::Theory;
use floquet_shared::system::PeriodicSystem;
use floquet_tests::*;

fn compare<S: PeriodicSystem>(sys: &S, method: Method, trim_tol: f64, mult_tol: f64) {
    fast_against_classical(sys, method, 360, trim_tol, mult_tol);
}

#[test]
fn duffing_ring_q3_and_q4() {
    for q in [2, 3, 4] {
        let sys = DuffingRing::new(DuffingParams {
            blades: q,
            ..DuffingParams::default()
        });
        compare(&sys, Method::Rk4, 1e-9, 1e-8);
    }
}

#[test]
fn duffing_ring_adaptive() {
    // Adaptive grids differ between ΔT and 2π, so agreement is to the tolerance.
    let sys = DuffingRing::new(DuffingParams::default());
    let mut fast_setup = setup(Theory::Fast, Method::Dp45, 360);
    fast_setup.integration.rtol = 1e-12;
    fast_setup.integration.atol = 1e-14;
    let mut cl_setup = fast_setup;
    cl_setup.theory = Theory::Classical;
    let f = trim(&sys, &fast_setup);
    let c = trim(&sys, &cl_setup);
    assert!(rel_diff(&f.s, &c.s) < 1e-8);
    let zf: Vec<c64> = modes(&sys, &f).iter().map(|m| m.multiplier).collect();
    let zc: Vec<c64> = modes(&sys, &c).iter().map(|m| m.eigenvalue).collect();
    assert!(match_sets(&zf, &zc) < 1e-7);
}

#[test]
fn random_symmetric_linear_systems() {
    for (seed, q, nb, ns) in [
        (1, 2, 2, 1),
        (2, 3, 2, 0),
        (3, 3, 3, 2),
        (4, 4, 2, 1),
        (5, 5, 1, 3),
    ] {
        let sys = random_symmetric_linear(seed, q, nb, ns, 3);
        assert!(
            sys.symmetry_defect() < 1e-14,
            "generator broke the symmetry"
        );
        compare(&sys, Method::Rk4, 1e-9, 1e-8);
    }
}

#[test]
fn shipped_symmetric_linear_case() {
    let text = include_str!("../cases/hill-ring-q3.toml");
    let case = parse_case(text, "hill-ring-q3.toml").unwrap();
    let CaseSystem::Linear(sys) = &case.system else {
        panic!("linear case expected")
    };
    compare(sys, Method::Rk4, 1e-9, 1e-8);
}

/// The literal product P φ(ΔT) (not Pᵀ φ(ΔT)) is wrong for Q ≥ 3: this guards the test
/// above against passing for the wrong reason.
#[test]
fn p_times_phi_is_not_the_eftm_for_three_blades() {
    let sys = random_symmetric_linear(7, 3, 2, 1, 2);
    let fast = trim(&sys, &setup(Theory::Fast, Method::Rk4, 360));
    let classical = trim(&sys, &setup(Theory::Classical, Method::Rk4, 360));
    let phi = fast.phi11();
    let n = phi.nrows();
    let shift = sys.symmetry();
    let mut wrong = Mat::<f64>::zeros(n, n);
    for r in 0..n {
        for j in 0..n {
            wrong[(r, j)] = phi[(shift.source(r), j)]; // (P φ)[r, :] = φ[source(r), :]
        }
    }
    let zw: Vec<c64> = floquet_shared::stability::eigenpairs(wrong.as_ref())
        .unwrap()
        .values
        .iter()
        .map(|z| z * z * z)
        .collect();
    let zc = floquet_shared::stability::eigenpairs(classical.phi11().as_ref())
        .unwrap()
        .values;
    assert!(match_sets(&zw, &zc) > 1e-3);
}

/// The property fast Floquet relies on: F(ψ+ΔT, P x, c) = P F(ψ, x, c), and the trim
/// integrands are invariant, for random states and controls.
#[test]
fn duffing_rhs_is_equivariant() {
    let sys = DuffingRing::new(DuffingParams {
        blades: 4,
        ..DuffingParams::default()
    });
    let n = sys.states();
    let shift = sys.symmetry();
    let dt = 2.0 * std::f64::consts::PI / 4.0;
    let mut rng = Rng::new(11);
    for _ in 0..20 {
        let t = 6.0 * rng.sym();
        let x: Vec<f64> = (0..n).map(|_| rng.sym()).collect();
        let c = [rng.sym(), rng.sym()];
        let mut px = vec![0.0; n];
        shift.apply(&x, &mut px);
        let eval = |t: f64, x: &[f64]| {
            let mut dx = vec![0.0; n];
            let mut h = vec![0.0; 2];
            sys.rhs_block(
                t,
                MatRef::from_column_major_slice(x, n, 1),
                MatRef::from_column_major_slice(&c, 2, 1),
                MatMut::from_column_major_slice_mut(&mut dx, n, 1),
                MatMut::from_column_major_slice_mut(&mut h, 2, 1),
                &mut (),
            );
            (dx, h)
        };
        let (f0, h0) = eval(t, &x);
        let (f1, h1) = eval(t + dt, &px);
        let mut pf0 = vec![0.0; n];
        shift.apply(&f0, &mut pf0);
        for i in 0..n {
            assert!((f1[i] - pf0[i]).abs() < 1e-13, "row {i}");
        }
        for k in 0..2 {
            assert!((h1[k] - h0[k]).abs() < 1e-13);
        }
    }
}
