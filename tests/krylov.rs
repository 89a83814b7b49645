//! The Krylov paths against the dense ones (docs/large-models.md): Krylov-Schur modes of
//! the EFTM against every eigenpair of the formed matrix, Newton-Krylov trims against
//! dense Newton, a cluster of repeated multipliers reported as one, the guarantee (no mode
//! outside the computed set has a larger |z̄|) checked on every case, the verdict a set
//! with unconverged pairs supports, and the same bits for any number of threads.

use floquet_models::duffing::{DuffingParams, DuffingRing};
use floquet_models::linear::LinearSystem;
use floquet_shared::faer::{c64, Mat};
use floquet_shared::farm::{SequentialFarm, ThreadFarm};
use floquet_shared::integrate::Method;
use floquet_shared::permutation::BladeShift;
use floquet_shared::shooting::{solve_trim, NoObserver, Solver, Theory, TrimSolution};
use floquet_shared::stability::{krylov_trim_modes, Mode, Verdict};
use floquet_shared::system::PeriodicSystem;
use floquet_tests::*;

fn trim_with<S: PeriodicSystem>(sys: &S, theory: Theory, solver: Solver) -> TrimSolution {
    let mut st = setup(theory, Method::Rk4, 240);
    st.newton.solver = solver;
    let mut farm = SequentialFarm::new(sys);
    solve_trim(sys, &mut farm, &st, sys.initial_guess(), &mut NoObserver)
        .unwrap_or_else(|e| panic!("trim failed: {e}"))
}

fn krylov<S: PeriodicSystem>(
    sys: &S,
    t: &TrimSolution,
    k: usize,
) -> (Vec<Mode>, floquet_shared::stability::KrylovSummary) {
    let mut farm = SequentialFarm::new(sys);
    let (m, _, s) = krylov_trim_modes(sys, t, &mut farm, k).unwrap();
    (m, s)
}

/// The Krylov modes are dense eigenvalues (to `tol`), the set is the dominant one (every
/// dense eigenvalue outside it has |z̄| ≤ the stated bound), and each matched pair has
/// the same damping and frequency.
fn check_against_dense(dense: &[Mode], kr: &[Mode], bound: Option<f64>, tol: f64) {
    let dz: Vec<c64> = dense.iter().map(|m| m.eigenvalue).collect();
    let mut used = vec![false; dz.len()];
    for m in kr {
        assert!(m.converged, "unconverged Krylov pair {}", m.eigenvalue);
        let (j, d) = dz
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, w)| (j, (w - m.eigenvalue).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(
            d < tol,
            "Krylov eigenvalue {} off the dense one by {d:e}",
            m.eigenvalue
        );
        used[j] = true;
        assert!((dense[j].damping - m.damping).abs() < tol * 10.0);
        assert!((dense[j].frequency - m.frequency).abs() < tol * 10.0);
    }
    let bound = bound.expect("every pair converged, so the report states a bound");
    for (j, w) in dz.iter().enumerate() {
        if !used[j] {
            assert!(
                w.norm() <= bound * (1.0 + 1e-12),
                "the guarantee fails: |z̄| = {} outside the set, bound {bound}",
                w.norm()
            );
        }
    }
}

#[test]
fn krylov_modes_of_random_symmetric_systems_are_the_dense_dominant_ones() {
    for (seed, q, nb, ns) in [(1, 3, 8, 4), (2, 4, 10, 6), (3, 5, 6, 3), (4, 4, 14, 0)] {
        let sys = random_symmetric_linear(seed, q, nb, ns, 2);
        for theory in [Theory::Fast, Theory::Classical] {
            let t = trim_with(&sys, theory, Solver::Dense);
            let dense = modes(&sys, &t);
            for k in [4, 12] {
                let (kr, s) = krylov(&sys, &t, k);
                assert!(s.computed >= k && s.converged == s.computed, "{s:?}");
                check_against_dense(&dense, &kr, s.bound, 1e-10);
            }
        }
    }
}

#[test]
fn newton_krylov_trims_equal_dense_newton_trims() {
    // Forced linear systems (one Newton step each) and the nonlinear Duffing rings.
    for (seed, q, nb, ns) in [(5, 3, 6, 2), (6, 4, 8, 4)] {
        let sys = random_symmetric_linear(seed, q, nb, ns, 2);
        for theory in [Theory::Fast, Theory::Classical] {
            let d = trim_with(&sys, theory, Solver::Dense);
            let k = trim_with(&sys, theory, Solver::Krylov);
            assert_eq!(k.solver, Solver::Krylov);
            assert_eq!(k.phi.nrows(), 0, "the Krylov solver forms no Jacobian");
            assert!(rel_diff(&d.s, &k.s) < 1e-10, "{}", rel_diff(&d.s, &k.s));
        }
    }
    for q in [3, 4] {
        let sys = DuffingRing::new(DuffingParams {
            blades: q,
            ..DuffingParams::default()
        });
        let d = trim_with(&sys, Theory::Fast, Solver::Dense);
        let k = trim_with(&sys, Theory::Fast, Solver::Krylov);
        assert!(k.converged);
        assert!(rel_diff(&d.s, &k.s) < 1e-9, "{}", rel_diff(&d.s, &k.s));
        // And the modes of the matrix-free trim (tangent directions at its point) are the
        // dense modes of the dense trim.
        let dense = modes(&sys, &d);
        let (kr, s) = krylov(&sys, &k, 3);
        check_against_dense(&dense, &kr, s.bound, 1e-8);
    }
}

#[test]
fn a_dominant_cluster_of_repeated_multipliers_is_reported_as_one() {
    // Four identical uncoupled blades, each x' = B x: the classical FTM is
    // blockdiag(e^{2πB}), so every multiplier of B is four-fold.
    let (q, nb) = (4, 3);
    let b = Mat::from_fn(nb, nb, |i, j| match (i, j) {
        (0, 1) => 1.3,
        (1, 0) => -1.3,
        (0, 0) | (1, 1) => -0.01,
        (2, 2) => -0.4,
        (2, 0) => 0.2,
        _ => 0.0,
    });
    let n = q * nb;
    let a0 = Mat::from_fn(n, n, |i, j| {
        if i / nb == j / nb {
            b[(i % nb, j % nb)]
        } else {
            0.0
        }
    });
    let sys = LinearSystem::new(
        "identical-uncoupled".into(),
        a0,
        Vec::new(),
        vec![0.0; n],
        Vec::new(),
        BladeShift::new(q, nb, n),
    );
    let t = trim_with(&sys, Theory::Classical, Solver::Dense);
    let dense = modes(&sys, &t);
    // Asking for 3 cuts the leading eight-member cluster (4 × a conjugate pair): the set is
    // closed over it.
    let (kr, s) = krylov(&sys, &t, 3);
    assert!(s.computed >= 8, "{s:?}");
    let lead: Vec<&Mode> = kr.iter().filter(|m| m.eigenvalue.norm() > 0.9).collect();
    assert_eq!(lead.len(), 8);
    for m in &lead {
        let c = m.cluster.as_ref().expect("cluster reported");
        assert_eq!(c.size, 4, "{c:?}");
    }
    let dense_lead: Vec<&Mode> = dense.iter().filter(|m| m.eigenvalue.norm() > 0.9).collect();
    assert_eq!(
        dense_lead[0].cluster.as_ref().map(|c| c.size),
        Some(4),
        "the dense report agrees"
    );
    check_against_dense(&dense, &kr, s.bound, 1e-10);
}

#[test]
fn the_krylov_paths_give_the_same_bits_for_any_thread_count() {
    let sys = random_symmetric_linear(9, 4, 10, 4, 2);
    let run = |threads: usize| {
        let mut st = setup(Theory::Fast, Method::Rk4, 240);
        st.newton.solver = Solver::Krylov;
        let mut seq;
        let mut thr;
        let farm: &mut dyn floquet_shared::farm::Farm = if threads == 0 {
            seq = SequentialFarm::new(&sys);
            &mut seq
        } else {
            thr = ThreadFarm::new(&sys, threads);
            &mut thr
        };
        let t = solve_trim(&sys, farm, &st, sys.initial_guess(), &mut NoObserver).unwrap();
        let (m, _, _) = krylov_trim_modes(&sys, &t, farm, 10).unwrap();
        (t.s, m.iter().map(|m| m.eigenvalue).collect::<Vec<_>>())
    };
    let base = run(0);
    for threads in [1, 2, 3] {
        let r = run(threads);
        assert!(
            r.0.iter()
                .zip(&base.0)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "trim differs at {threads} threads"
        );
        assert_eq!(r.1, base.1, "modes differ at {threads} threads");
    }
}

#[test]
fn the_radius_estimate_of_the_step_check_is_the_dense_spectral_radius() {
    // The RK4 step check reads the fastest time scale off 40 Arnoldi steps on A(0); on the
    // shipped rotors it agrees with the dense spectrum's radius.
    for name in [
        "paper-q3-e5-h1.toml",
        "elastic-q3-e5.toml",
        "paper-q4-e11-h15.toml",
        "hover-flap.toml",
    ] {
        let rotor = floquet_tests::rotor(&case_file(name));
        let (x0, c0) = rotor.initial_guess();
        let a = floquet_shared::linearize::state_jacobian(&rotor, 0.0, &x0, &c0);
        let dense = a
            .eigenvalues()
            .unwrap()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        let n = rotor.states();
        let est = floquet_shared::krylov::spectral_radius_estimate(n, 40, &mut |v| {
            floquet_shared::linearize::state_jacobian_times(&rotor, 0.0, &x0, &c0, &[v.to_vec()])
                .remove(0)
        });
        assert!(
            (est - dense).abs() <= 0.02 * dense,
            "{name}: estimate {est} against the dense radius {dense}"
        );
    }
}

#[test]
fn a_dense_trim_followed_by_krylov_modes_integrates_no_jacobian_at_the_trim() {
    use floquet_shared::analysis::{analyze, AnalysisOptions};
    use floquet_shared::shooting::JacobianUpdate;
    use floquet_shared::stability::ModeMethod;
    // The nonlinear ring: Broyden steps, so Newton's last Jacobian is not at the trim.
    let sys = DuffingRing::new(DuffingParams {
        blades: 4,
        ..DuffingParams::default()
    });
    let mut st = setup(Theory::Fast, Method::Rk4, 240);
    st.newton.solver = Solver::Dense;
    let run = |modes| {
        let mut farm = SequentialFarm::new(&sys);
        let options = AnalysisOptions {
            setup: st,
            start: None,
            modes,
        };
        analyze(&sys, &mut farm, &options, &mut NoObserver).unwrap()
    };
    let dense = run(ModeMethod::Dense);
    let kr = run(ModeMethod::Krylov { wanted: 3 });
    let last = kr.trim.history.last().unwrap().jacobian;
    assert_eq!(
        last,
        JacobianUpdate::Broyden,
        "the case must end on a Broyden step"
    );
    assert_eq!(kr.trim.phi.nrows(), 0, "no Φ integrated at the trim");
    assert!(
        kr.jacobian_condition.is_nan(),
        "no condition number without Φ"
    );
    // The same Newton iterates, bit for bit; Φ at the trim costs M directions the
    // Krylov modes do without.
    assert_eq!(dense.trim.s, kr.trim.s);
    let m = sys.states() + sys.controls();
    assert_eq!(
        dense.trim.tangent_integrations,
        kr.trim.tangent_integrations + m
    );
    let s = kr.krylov.as_ref().unwrap();
    assert_eq!(s.tangent_integrations, s.applications);
    assert!(s.integrate_s > 0.0);
    check_against_dense(&dense.modes, &kr.modes, s.bound, 1e-8);
}

/// The system verdict of a Krylov set: the verdict of the modes when every pair
/// converged; with one unconverged pair none (undetermined) unless a converged mode is
/// unstable; an unconverged "unstable" pair decides nothing.
#[test]
fn unconverged_krylov_pairs_support_no_verdict_but_a_converged_unstable_mode_does() {
    let sys = random_symmetric_linear(2, 4, 10, 6, 2);
    let t = trim_with(&sys, Theory::Fast, Solver::Dense);
    let (kr, s) = krylov(&sys, &t, 12);
    assert_eq!(s.converged, s.computed);
    let all = Verdict::of_system(&kr);
    assert_eq!(Verdict::supported(&kr), Some(all));

    // Every mode stable, then one pair unconverged.
    let mut one_off = kr.clone();
    for m in &mut one_off {
        m.verdict = Verdict::Stable;
    }
    let first = one_off.iter().position(|m| m.primary).unwrap();
    one_off[first].converged = false;
    assert_eq!(Verdict::supported(&one_off), None);
    // Flagged unstable but unconverged: still nothing.
    one_off[first].verdict = Verdict::Unstable;
    assert_eq!(Verdict::supported(&one_off), None);
    // A converged unstable mode decides, whatever the unconverged ones.
    let other = one_off
        .iter()
        .rposition(|m| m.primary && m.converged)
        .unwrap();
    one_off[other].verdict = Verdict::Unstable;
    assert_eq!(Verdict::supported(&one_off), Some(Verdict::Unstable));
    assert_eq!(Verdict::supported(&[]), None);
}

/// A stop (Ctrl-C, SIGTERM) raised while no batch runs ends the analysis at the next
/// serial phase's boundary as interrupted, instead of running on and reporting success:
/// raised during the trim's last batch it is seen before the eigenanalysis; raised before
/// the run, before the first grid selection, with nothing integrated (adaptive and fixed
/// steps alike).
#[test]
fn a_stop_between_batches_ends_the_analysis_as_interrupted() {
    use floquet_shared::analysis::{analyze, AnalysisError, AnalysisOptions};
    use floquet_shared::columns::{ColumnBatch, ColumnResults, IntegrationPlan};
    use floquet_shared::farm::{Farm, FarmError};
    use floquet_shared::shooting::ShootingError;
    use floquet_shared::stability::ModeMethod;
    /// Integrates normally; reports a stop after `after` batches.
    struct StopAfter<'a> {
        inner: SequentialFarm<'a, DuffingRing>,
        batches: usize,
        after: usize,
    }
    impl Farm for StopAfter<'_> {
        fn integrate(
            &mut self,
            plan: &IntegrationPlan,
            batch: &ColumnBatch,
        ) -> Result<ColumnResults, FarmError> {
            self.batches += 1;
            self.inner.integrate(plan, batch)
        }
        fn workers(&self) -> usize {
            0
        }
        fn interrupted(&mut self) -> bool {
            self.batches >= self.after
        }
    }
    let sys = DuffingRing::new(DuffingParams {
        blades: 4,
        ..DuffingParams::default()
    });
    for method in [Method::Rk4, Method::Dp45] {
        let mut st = setup(Theory::Fast, method, 240);
        st.newton.solver = Solver::Dense;
        let options = AnalysisOptions {
            setup: st,
            start: None,
            modes: ModeMethod::Dense,
        };
        let run = |after| {
            let mut farm = StopAfter {
                inner: SequentialFarm::new(&sys),
                batches: 0,
                after,
            };
            let r = analyze(&sys, &mut farm, &options, &mut NoObserver);
            (r, farm.batches)
        };
        // The batches a whole analysis takes.
        let (whole, batches) = run(usize::MAX);
        assert!(whole.is_ok(), "{method:?}");
        let interrupted = |r: &Result<_, AnalysisError>| {
            matches!(
                r,
                Err(AnalysisError::Shooting(ShootingError::Farm(
                    FarmError::Interrupted
                )))
            )
        };
        let (r, n) = run(0);
        assert!(interrupted(&r), "{method:?}: stopped before the run");
        assert_eq!(n, 0, "{method:?}: nothing integrated after the stop");
        let (r, n) = run(batches);
        assert!(interrupted(&r), "{method:?}: stopped in the last batch");
        assert_eq!(n, batches, "{method:?}");
    }
}
