//! Exact Jacobians (the variational equations, `Derivatives::Exact`) against the paper's
//! finite differences: the exact Φ is the limit of central differences (their error falls
//! as ε²), and both give the same trim and multipliers on every kind of system; a system
//! without a tangent model falls back to differences and says so.

use floquet_models::case::parse_case;
use floquet_models::duffing::{DuffingParams, DuffingRing};
use floquet_models::with_system;
use floquet_shared::faer::{c64, Mat};
use floquet_shared::farm::SequentialFarm;
use floquet_shared::integrate::Method;
use floquet_shared::shooting::{
    solve_trim, Derivatives, JacobianUpdate, NoObserver, ShootingSetup, Theory, TrimSolution,
};
use floquet_shared::system::PeriodicSystem;
use floquet_tests::*;

fn run<S: PeriodicSystem>(
    sys: &S,
    st: &ShootingSetup,
    start: (Vec<f64>, Vec<f64>),
) -> TrimSolution {
    let mut farm = SequentialFarm::new(sys);
    solve_trim(sys, &mut farm, st, start, &mut NoObserver).unwrap_or_else(|e| panic!("{e}"))
}

fn with(mut st: ShootingSetup, d: Derivatives) -> ShootingSetup {
    st.newton.derivatives = d;
    st
}

fn frob(a: &Mat<f64>) -> f64 {
    a.norm_l2()
}

fn multipliers<S: PeriodicSystem>(sys: &S, sol: &TrimSolution) -> Vec<c64> {
    modes(sys, sol).iter().map(|m| m.multiplier).collect()
}

/// Φ by central differences at the converged point of `exact`, with relative step ε.
fn central_at<S: PeriodicSystem>(
    sys: &S,
    st: &ShootingSetup,
    exact: &TrimSolution,
    eps: f64,
) -> Mat<f64> {
    let mut st = with(*st, Derivatives::FiniteDifference);
    st.newton.central_perturbation = eps;
    let n = sys.states();
    let start = (exact.s[..n].to_vec(), exact.s[n..].to_vec());
    let sol = run(sys, &st, start);
    assert_eq!(
        sol.s, exact.s,
        "the converged point is converged for differences too"
    );
    sol.phi
}

/// ‖Φ_c(ε) − Φ_exact‖ / ‖Φ_exact‖ falls by 4 when ε halves (a second-order difference
/// converging to the exact derivative, not to something near it), on the Duffing ring and
/// on a quasi-steady rotor with Pitt-Peters inflow (smooth: no stall kink for the larger
/// steps to cross).
#[test]
fn the_exact_jacobian_is_the_limit_of_central_differences() {
    let duffing = DuffingRing::new(DuffingParams::default());
    let rotor_text = case_file("flap-classical-mu03.toml").replace(
        "inflow = \"frozen\"\nfrozen_inflow = 0.05",
        "inflow = \"pitt-peters\"",
    );
    assert!(rotor_text.contains("pitt-peters"));
    let rotor = rotor(&rotor_text);
    fn study<S: PeriodicSystem>(name: &str, sys: &S) {
        let st = setup(Theory::Fast, Method::Rk4, 240);
        let exact = run(sys, &st, sys.initial_guess());
        assert_eq!(exact.derivatives, Derivatives::Exact, "{name}");
        let base = frob(&exact.phi);
        let err = |eps: f64| frob(&(central_at(sys, &st, &exact, eps) - &exact.phi)) / base;
        let (e1, e2, e3) = (err(4e-3), err(2e-3), err(1e-3));
        for (a, b) in [(e1, e2), (e2, e3)] {
            let ratio = a / b;
            assert!((3.5..4.5).contains(&ratio), "{name}: {e1:e} {e2:e} {e3:e}");
        }
        // At the default step the difference is at its noise floor.
        assert!(err(1e-5) < 1e-9, "{name}: {:e}", err(1e-5));
    }
    study("duffing", &duffing);
    study("qs rotor, pitt-peters", &rotor);
}

/// Exact and finite-difference Jacobians give the same trim (to the Newton tolerance's
/// effect) and the same multipliers (to the central difference's error, about 1e-10 of the
/// spectral radius), on a linear multirotor, the Duffing ring, the hover rotor, the
/// paper's M = 94 rotor with ONERA stall and Peters-He inflow and the elastic blade's
/// forward-flight example; the exact run integrates
/// fewer columns (M directions for the stability Jacobian instead of 2M).
#[test]
fn exact_and_finite_difference_runs_agree() {
    for name in [
        "main-and-tail.toml",
        "duffing-ring.toml",
        "hover-flap.toml",
        "paper-q3-e5-h1.toml",
        "elastic-q3-e5.toml",
    ] {
        let text = case_file(name);
        let case = parse_case(&text, name).unwrap();
        let st = ShootingSetup {
            theory: Theory::Fast,
            integration: case.integration,
            newton: case.newton,
        };
        with_system!(case, sys => {
            let a = run(sys, &with(st, Derivatives::Exact), sys.initial_guess());
            let b = run(sys, &with(st, Derivatives::FiniteDifference), sys.initial_guess());
            assert_eq!(a.derivatives, Derivatives::Exact, "{name}");
            assert_eq!(b.derivatives, Derivatives::FiniteDifference, "{name}");
            assert!(a.tangent_integrations > 0 && b.tangent_integrations == 0, "{name}");
            assert!(a.integrations < b.integrations, "{name}: {} vs {}", a.integrations, b.integrations);
            let trim = rel_diff(&b.s, &a.s);
            assert!(trim < 1e-9, "{name}: trims differ by {trim:e}");
            let (ma, mb) = (multipliers(sys, &a), multipliers(sys, &b));
            // Relative to max(1, |z|): every multiplier here is within the unit circle.
            let d = match_sets(&ma, &mb);
            assert!(d < 2e-9, "{name}: multipliers differ by {d:e}");
        });
    }
}

/// Broyden updates and exact Jacobians together converge to the trim of full exact
/// Jacobians (Newton's tolerance apart) with the same multipliers: the stability Jacobian
/// is always a fresh exact one at the converged point.
#[test]
fn broyden_with_exact_jacobians_gives_the_same_modes() {
    let sys = rotor(&case_file("paper-q3-e5-h1.toml"));
    let mut st = setup(Theory::Fast, Method::Rk4, 360);
    st.newton.jacobian = JacobianUpdate::Full;
    let full = run(&sys, &st, sys.initial_guess());
    st.newton.jacobian = JacobianUpdate::Broyden;
    let broyden = run(&sys, &st, sys.initial_guess());
    assert!(broyden.integrations < full.integrations);
    assert!(rel_diff(&full.s, &broyden.s) < 1e-9);
    let d = match_sets(&multipliers(&sys, &full), &multipliers(&sys, &broyden));
    assert!(d < 1e-8, "{d:e}");
}

/// The Peters-He momentum mean inflow has no tangent model (its fixed point would need
/// the implicit derivative): exact derivatives fall back to finite differences, and the
/// solution says so.
#[test]
fn a_system_without_tangents_falls_back_and_says_why() {
    let text = case_file("paper-q3-e5-h1.toml")
        .replace("mean_inflow = \"sqrt3\"", "mean_inflow = \"momentum\"");
    assert!(text.contains("mean_inflow = \"momentum\""));
    let sys = rotor(&text);
    assert!(sys.tangent_unsupported().is_some());
    let st = setup(Theory::Fast, Method::Rk4, 120);
    let sol = run(&sys, &st, sys.initial_guess());
    assert_eq!(sol.derivatives, Derivatives::FiniteDifference);
    assert!(
        sol.derivatives_note
            .as_deref()
            .unwrap()
            .contains("momentum"),
        "{:?}",
        sol.derivatives_note
    );
    assert_eq!(sol.tangent_integrations, 0);
}

/// `exact_state_jacobian` (the variational right-hand side, unit directions) against the
/// forward differences of `state_jacobian`, away from ψ = 0 and off the initial guess's
/// symmetric state: the two are independent formulations of A(ψ) = ∂F/∂x.
#[test]
fn the_exact_state_jacobian_is_the_difference_quotient() {
    use floquet_shared::linearize::{exact_state_jacobian, state_jacobian};
    for name in [
        "paper-q3-e5-h1.toml",
        "elastic-q3-e5.toml",
        "ground-resonance-q4.toml",
        "tandem.toml",
        "mathieu.toml",
    ] {
        let text = case_file(name);
        let case = parse_case(&text, name).unwrap();
        with_system!(case, sys => {
            let (mut x, c) = sys.initial_guess();
            for (i, v) in x.iter_mut().enumerate() {
                *v += 0.01 * ((i as f64) * 0.37).sin();
            }
            let (a, exact) = exact_state_jacobian(sys, 0.7, &x, &c);
            let d = state_jacobian(sys, 0.7, &x, &c);
            assert_eq!(exact, sys.tangent_unsupported().is_none(), "{name}");
            let scale = frob(&d);
            let err = frob(&(&a - &d));
            if exact {
                // Forward differences at a 1e-7 relative step: their error, not A's.
                assert!(err < 1e-5 * scale, "{name}: ‖A − D‖ = {err:e} of {scale:e}");
                assert!(err > 0.0, "{name}: two formulations, not one");
            } else {
                assert_eq!(err, 0.0, "{name}: without tangents both are the differences");
            }
        });
    }
}
