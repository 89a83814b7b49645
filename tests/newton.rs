//! Damped Newton on the nonlinear test system: quadratic convergence, damping exactly
//! when the full step would increase the residual, and honest failure reports.

use floquet_models::duffing::{DuffingParams, DuffingRing};
use floquet_shared::columns::{ColumnBatch, IntegrationPlan};
use floquet_shared::faer::{linalg::solvers::Solve, Mat};
use floquet_shared::farm::{Farm, SequentialFarm};
use floquet_shared::integrate::{Grid, Method};
use floquet_shared::shooting::{
    solve_trim, IterationRecord, JacobianUpdate, NoObserver, SetupError, ShootingError, StopReason,
    Theory, TrimSolution,
};
use floquet_shared::system::PeriodicSystem;
use floquet_tests::*;
use std::ops::ControlFlow;

/// ‖E(s)‖ evaluated independently of the Newton loop: integrate s alone and form
/// x(ΔT) − P x(0) and δ by hand.
fn residual_norm(sys: &DuffingRing, s: &[f64]) -> f64 {
    let n = sys.states();
    let q = sys.symmetry().blades();
    let plan = IntegrationPlan {
        method: Method::Rk4,
        grid: Grid::uniform(0.0, 2.0 * std::f64::consts::PI / q as f64, 360 / q),
    };
    let mut farm = SequentialFarm::new(sys);
    let r = farm
        .integrate(&plan, &ColumnBatch::new(s.len(), 1, s.to_vec()))
        .unwrap();
    let y = r.column(0);
    let mut px = vec![0.0; n];
    sys.symmetry().apply(&s[..n], &mut px);
    let mut e2 = 0.0;
    for i in 0..n {
        e2 += (y[i] - px[i]).powi(2);
    }
    let mut d = [0.0; 2];
    sys.trim_error(&y[n..], &s[n..], &mut d);
    (e2 + d[0] * d[0] + d[1] * d[1]).sqrt()
}

fn poor_start(sys: &DuffingRing) -> (Vec<f64>, Vec<f64>) {
    let n = sys.states();
    let x: Vec<f64> = (0..n)
        .map(|i| if i % 2 == 0 { 1.5 } else { -1.0 })
        .collect();
    (x, vec![2.0, -1.5])
}

fn run(sys: &DuffingRing, max_iterations: usize) -> Result<TrimSolution, ShootingError> {
    let mut st = setup(Theory::Fast, Method::Rk4, 360);
    st.newton.max_iterations = max_iterations;
    st.newton.jacobian = JacobianUpdate::Full;
    let mut farm = SequentialFarm::new(sys);
    solve_trim(sys, &mut farm, &st, poor_start(sys), &mut NoObserver)
}

#[test]
fn quadratic_convergence_from_a_poor_start() {
    let sys = DuffingRing::new(DuffingParams::default());
    let sol = run(&sys, 40).unwrap();
    let r: Vec<f64> = sol.history.iter().map(|h| h.residual_norm).collect();
    assert!(r[0] > 1.0, "the start should be poor: ‖E₀‖ = {}", r[0]);
    assert!(sol.residual_norm <= 1e-11);
    // Residuals decrease monotonically (the line search guarantees it).
    for w in r.windows(2) {
        assert!(w[1] < w[0], "{r:?}");
    }
    // In the quadratic regime r_{k+1} ≤ C r_k², until the forward-difference floor.
    let mut checked = 0;
    for w in r.windows(2) {
        if w[0] < 1e-2 && w[1] > 1e-13 {
            assert!(
                w[1] <= 10.0 * w[0] * w[0],
                "not quadratic: {:e} → {:e}",
                w[0],
                w[1]
            );
            checked += 1;
        }
    }
    assert!(checked >= 1, "no iterations in the quadratic regime: {r:?}");
    // Full steps once close.
    let last_step = &sol.history[sol.history.len() - 2];
    assert_eq!(last_step.damping, Some(1.0));
}

#[test]
fn damping_is_used_exactly_when_the_full_step_increases_the_residual() {
    let sys = DuffingRing::new(DuffingParams::default());
    let sol = run(&sys, 40).unwrap();
    let k = sol
        .history
        .iter()
        .position(|h| h.damping.is_some_and(|c| c < 1.0))
        .expect("the poor start must need a damped step");
    for h in &sol.history[..k] {
        assert_eq!(h.damping, Some(1.0));
    }
    // Reconstruct iterate k and its Newton step outside the solver.
    let at_k = match run(&sys, k + 1) {
        Err(ShootingError::NotConverged { solution, .. }) => solution,
        other => panic!(
            "expected a stop at iteration {k}, got {:?}",
            other.map(|_| ())
        ),
    };
    let s = at_k.s.clone();
    let m = s.len();
    let rk = residual_norm(&sys, &s);
    assert!((rk - sol.history[k].residual_norm).abs() <= 1e-12 * rk);
    // E(s_k) and Δ = J⁻¹ E with an unscaled LU (independent of the solver's scaling).
    let n = sys.states();
    let plan = IntegrationPlan {
        method: Method::Rk4,
        grid: Grid::uniform(0.0, 2.0 * std::f64::consts::PI / 3.0, 120),
    };
    let mut farm = SequentialFarm::new(&sys);
    let y = farm
        .integrate(&plan, &ColumnBatch::new(m, 1, s.clone()))
        .unwrap();
    let y = y.column(0);
    let mut e = Mat::<f64>::zeros(m, 1);
    let mut px = vec![0.0; n];
    sys.symmetry().apply(&s[..n], &mut px);
    for i in 0..n {
        e[(i, 0)] = y[i] - px[i];
    }
    let mut d = [0.0; 2];
    sys.trim_error(&y[n..], &s[n..], &mut d);
    e[(n, 0)] = d[0];
    e[(n + 1, 0)] = d[1];
    let delta = at_k.jacobian.partial_piv_lu().solve(&e);
    let full: Vec<f64> = (0..m).map(|i| s[i] - delta[(i, 0)]).collect();
    let r_full = residual_norm(&sys, &full);
    assert!(
        !r_full.is_finite() || r_full > (1.0 - 1e-4) * rk,
        "the full step would have decreased ‖E‖ ({rk:e} → {r_full:e}) yet χ = {:?}",
        sol.history[k].damping
    );
}

#[test]
fn linear_system_converges_in_one_newton_step() {
    let sys = random_symmetric_linear(9, 3, 2, 1, 2);
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 360));
    // The first step is exact but for the forward-difference Jacobian's round-off
    // (relative ~1e-9 at ε = 1e-7); a second one reaches the tolerance.
    let r: Vec<f64> = sol.history.iter().map(|h| h.residual_norm).collect();
    assert!(r.len() <= 3, "{r:?}");
    assert!(r[1] <= 1e-7 * r[0], "{r:?}");
}

#[test]
fn iteration_limit_reports_history() {
    let sys = DuffingRing::new(DuffingParams::default());
    let mut seen: Vec<IterationRecord> = Vec::new();
    let mut st = setup(Theory::Fast, Method::Rk4, 360);
    st.newton.max_iterations = 2;
    let mut farm = SequentialFarm::new(&sys);
    let err = solve_trim(
        &sys,
        &mut farm,
        &st,
        poor_start(&sys),
        &mut |r: &IterationRecord| {
            seen.push(r.clone());
            ControlFlow::Continue(())
        },
    )
    .unwrap_err();
    match err {
        ShootingError::NotConverged { reason, solution } => {
            assert!(
                matches!(reason, StopReason::MaxIterations { iterations: 2, .. }),
                "{reason}"
            );
            assert!(reason.to_string().contains("2 iterations"), "{reason}");
            assert!(!solution.converged);
            assert_eq!(solution.history.len(), 2);
            assert_eq!(seen, solution.history);
        }
        other => panic!("unexpected {other}"),
    }
}

#[test]
fn steps_per_rev_must_be_a_multiple_of_the_blades() {
    let sys = DuffingRing::new(DuffingParams::default());
    let mut farm = SequentialFarm::new(&sys);
    let err = solve_trim(
        &sys,
        &mut farm,
        &setup(Theory::Fast, Method::Rk4, 100),
        sys.initial_guess(),
        &mut NoObserver,
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "steps per rev: expected a positive multiple of 3 (the blade count, or with several \
         rotors the denominator of ΔT/2π: fast and classical runs share one step size), found \
         100"
    );
    assert!(matches!(
        err,
        ShootingError::Setup(SetupError::StepsPerRev {
            steps_per_rev: 100,
            blades: 3
        })
    ));
}

/// An observer that breaks after the first step ends the run there, with the iterate it
/// reached and the history up to it (the same iterate a 2-iteration limit reaches).
#[test]
fn an_observer_can_stop_the_run() {
    let sys = DuffingRing::new(DuffingParams::default());
    let st = setup(Theory::Fast, Method::Rk4, 360);
    let mut farm = SequentialFarm::new(&sys);
    let mut calls = 0;
    let err = solve_trim(
        &sys,
        &mut farm,
        &st,
        poor_start(&sys),
        &mut |_: &IterationRecord| {
            calls += 1;
            ControlFlow::Break(())
        },
    )
    .unwrap_err();
    let ShootingError::NotConverged { reason, solution } = err else {
        panic!("expected NotConverged, got {err}");
    };
    assert_eq!(reason, StopReason::Stopped { iteration: 0 });
    assert_eq!(calls, 1);
    assert_eq!(solution.history.len(), 1);
    assert!(!solution.converged);
    // The stop happened before the accepted step was taken: s is still the start.
    let (x0, c0) = poor_start(&sys);
    assert_eq!(solution.initial_state(), &x0[..]);
    assert_eq!(solution.controls(), &c0[..]);
}

#[test]
fn a_start_of_the_wrong_length_is_a_setup_error() {
    let sys = DuffingRing::new(DuffingParams::default());
    let st = setup(Theory::Fast, Method::Rk4, 360);
    let mut farm = SequentialFarm::new(&sys);
    let (mut x0, c0) = sys.initial_guess();
    x0.pop();
    let err = solve_trim(&sys, &mut farm, &st, (x0, c0), &mut NoObserver).unwrap_err();
    assert!(matches!(
        err,
        ShootingError::Setup(SetupError::StartLength { what: "states", .. })
    ));
}

/// Broyden updates against a full Jacobian every iteration, from the poor start: the same
/// trim to what the Newton tolerance allows, in fewer column integrations; every
/// iteration after a step that did not halve ‖E‖ (or was damped) has a fresh Jacobian.
#[test]
fn broyden_reaches_the_same_trim_with_fewer_integrations() {
    let sys = DuffingRing::new(DuffingParams::default());
    let full = run(&sys, 40).unwrap();
    let mut st = setup(Theory::Fast, Method::Rk4, 360);
    st.newton.jacobian = JacobianUpdate::Broyden;
    let mut farm = SequentialFarm::new(&sys);
    let b = solve_trim(&sys, &mut farm, &st, poor_start(&sys), &mut NoObserver).unwrap();
    let d = full
        .s
        .iter()
        .zip(&b.s)
        .map(|(x, y)| (x - y).abs() / x.abs().max(1.0))
        .fold(0.0, f64::max);
    assert!(d < 1e-9, "trims differ by {d:e}");
    assert!(b.residual_norm <= st.newton.tolerance);
    assert!(
        b.integrations < full.integrations,
        "{} against {}",
        b.integrations,
        full.integrations
    );
    let h = &b.history;
    assert!(
        h.iter().any(|r| r.jacobian == JacobianUpdate::Broyden),
        "{h:?}"
    );
    assert_eq!(h[0].jacobian, JacobianUpdate::Full);
    for w in h.windows(2) {
        let halved = w[1].residual_norm <= 0.5 * w[0].residual_norm;
        if w[1].jacobian == JacobianUpdate::Broyden && w[1].damping.is_some() {
            assert!(halved && w[0].damping == Some(1.0), "{w:?}");
        }
    }
}
