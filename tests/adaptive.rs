//! Adaptive integration against independent references (issue: "adaptive integration you
//! can trust"). Unforced linear systems, whose trim x = 0 gives the unperturbed column no
//! error to control, through DP45 and DOP853 in both theories, against FTMs integrated
//! column by column without shooting; the nonlinear rotor trimmed on frozen grids.

use floquet_models::case::{parse_case, CaseSystem};
use floquet_models::linear::{Harmonic, LinearSystem};
use floquet_shared::faer::{c64, Mat};
use floquet_shared::integrate::Method;
use floquet_shared::permutation::{BladeShift, Ratio};
use floquet_shared::shooting::Theory;
use floquet_shared::stability::eigenpairs;
use floquet_tests::*;

fn linear_case(text: &str) -> LinearSystem {
    match parse_case(text, "test case").unwrap().system {
        CaseSystem::Linear(s) => s,
        _ => panic!("linear case expected"),
    }
}

/// The textbook flapping blade (classical aerodynamics, frozen inflow, as in the rotor
/// oracle): β'' + (γ/8)(1 + (4/3)μ sin ψ) β' + (P² + (γ/8)((4/3)μ cos ψ + μ² sin 2ψ)) β = 0.
fn flapping(gamma: f64, p: f64, mu: f64) -> LinearSystem {
    let g = gamma / 8.0;
    let m = |v: [[f64; 2]; 2]| Mat::from_fn(2, 2, |i, j| v[i][j]);
    LinearSystem::new(
        "flapping".into(),
        m([[0.0, 1.0], [-p * p, -g]]),
        vec![
            Harmonic {
                k: Ratio::int(1),
                cos: m([[0.0, 0.0], [-g * 4.0 / 3.0 * mu, 0.0]]),
                sin: m([[0.0, 0.0], [0.0, -g * 4.0 / 3.0 * mu]]),
            },
            Harmonic {
                k: Ratio::int(2),
                cos: m([[0.0; 2]; 2]),
                sin: m([[0.0, 0.0], [-g * mu * mu, 0.0]]),
            },
        ],
        vec![0.0; 2],
        Vec::new(),
        BladeShift::new(1, 2, 2),
    )
}

/// The systems of the issue: damped Mathieu without its forcing, the flapping blade, and
/// random Q = 3 rings (with and without shared states), all unforced; the last ring has
/// N = 11 > 7, so its grid comes from the pseudo-random probe directions rather than the
/// Jacobian's own.
fn unforced_systems() -> Vec<LinearSystem> {
    vec![
        linear_case(include_str!("../cases/mathieu.toml")).unforced(),
        flapping(5.0, 1.15, 0.3),
        random_symmetric_linear(11, 3, 2, 1, 3).unforced(),
        random_symmetric_linear(12, 3, 2, 0, 2).unforced(),
        random_symmetric_linear(13, 3, 3, 2, 2).unforced(),
    ]
}

#[test]
fn unforced_linear_multipliers_and_liouville_with_adaptive_methods() {
    for sys in unforced_systems() {
        let reference = eigenpairs(reference_ftm(&sys).as_ref()).unwrap().values;
        let liouville = sys.trace_integral().exp();
        for method in [Method::Dp45, Method::Dop853] {
            for theory in [Theory::Fast, Theory::Classical] {
                let mut st = setup(theory, method, 360);
                st.integration.rtol = 1e-11;
                st.integration.atol = 1e-13;
                let sol = trim(&sys, &st);
                let z: Vec<c64> = modes(&sys, &sol).iter().map(|m| m.multiplier).collect();
                let e = match_sets(&z, &reference);
                let what = format!("{} {method:?} {theory:?}", sys.name());
                assert!(e < 1e-9, "{what}: multipliers differ by {e:e}");
                // Liouville: the product of the full-period multipliers is det φ(2π).
                let det = z.iter().fold(c64::new(1.0, 0.0), |a, b| a * b);
                assert!(
                    (det - liouville).norm() < 1e-9 * liouville.max(1.0),
                    "{what}: Π z = {det} vs exp(∫ tr A) = {liouville}"
                );
                // The grid resolves the dynamics (the blind grid had 5 steps per period).
                let per_rev = sol.grid_steps as f64 * 2.0 * std::f64::consts::PI / sol.interval;
                assert!(per_rev >= 30.0, "{what}: {per_rev} steps per rev");
            }
        }
    }
}

/// A forced ring (the trim moves off the start, so the grid is re-chosen): fast and
/// classical multipliers both match the directly integrated FTM. At rtol 1e-12 (at 1e-11
/// DP45's global error on this ring is 1.2e-9; at 1e-12 it is 5e-10, DOP853 1e-10).
#[test]
fn adaptive_fast_and_classical_agree_on_a_forced_ring() {
    let sys = random_symmetric_linear(5, 3, 2, 1, 2);
    for method in [Method::Dp45, Method::Dop853] {
        let mut f = setup(Theory::Fast, method, 360);
        f.integration.rtol = 1e-12;
        f.integration.atol = 1e-13;
        let mut c = f;
        c.theory = Theory::Classical;
        let fast = trim(&sys, &f);
        let classical = trim(&sys, &c);
        let d = rel_diff(fast.initial_state(), classical.initial_state());
        assert!(d < 1e-9, "{method:?}: forced response differs by {d:e}");
        let zf: Vec<c64> = modes(&sys, &fast).iter().map(|m| m.multiplier).collect();
        let zc: Vec<c64> = modes(&sys, &classical)
            .iter()
            .map(|m| m.multiplier)
            .collect();
        let zr = eigenpairs(reference_ftm(&sys).as_ref()).unwrap().values;
        for (z, theory) in [(&zf, "fast"), (&zc, "classical")] {
            let e = match_sets(z, &zr);
            eprintln!("{method:?} {theory}: {e:e}");
            assert!(e < 1e-9, "{method:?} {theory}: multipliers off by {e:e}");
        }
        let e = match_sets(&zf, &zc);
        assert!(e < 2e-9, "{method:?}: multipliers differ by {e:e}");
        // The forced response moves the trim off the start: the grid was re-chosen there.
        assert!(
            fast.grid_passes >= 2,
            "{method:?}: {} passes",
            fast.grid_passes
        );
    }
}

/// The M = 94 ONERA + Peters-He rotor converges with both adaptive methods at rtol 1e-8
/// and 1e-10 (before: exit 3, ‖E‖ stalled at 1.4e-7); the four trims agree with each
/// other and with RK4 at 1440 steps/rev to within the error RK4 shows between 1440 and
/// 2880 steps/rev (RK4 is the less accurate side on this non-smooth model).
#[test]
fn rotor_trims_on_frozen_adaptive_grids() {
    let text = std::fs::read_to_string(format!(
        "{}/../cases/paper-q3-e5-h1.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let sys = match parse_case(&text, "paper-q3-e5-h1.toml").unwrap().system {
        CaseSystem::Rotor(r) => r,
        _ => panic!("rotor case expected"),
    };
    let rk = |spr| trim(&sys, &setup(Theory::Fast, Method::Rk4, spr));
    let (r1440, r2880) = (rk(1440), rk(2880));
    let rk_err = rel_diff(r1440.controls(), r2880.controls());
    let zr: Vec<c64> = modes(&sys, &r2880).iter().map(|m| m.multiplier).collect();
    let mut trims = Vec::new();
    for method in [Method::Dp45, Method::Dop853] {
        for rtol in [1e-8, 1e-10] {
            let mut st = setup(Theory::Fast, method, 360);
            st.integration.rtol = rtol;
            st.integration.atol = 1e-12;
            let sol = trim(&sys, &st);
            assert!(sol.converged && sol.residual_norm <= 1e-11);
            // Newton converged on each frozen grid: no line-search damping was needed.
            assert!(
                sol.history
                    .iter()
                    .all(|h| h.damping.is_none_or(|d| d == 1.0)),
                "{method:?} {rtol:e}: damped steps in {:?}",
                sol.history
            );
            let d = rel_diff(sol.controls(), r2880.controls());
            assert!(
                d < rk_err,
                "{method:?} {rtol:e}: controls off by {d:e} (RK4 {rk_err:e})"
            );
            let z: Vec<c64> = modes(&sys, &sol).iter().map(|m| m.multiplier).collect();
            let e = match_sets(&z, &zr);
            assert!(e < 1e-6, "{method:?} {rtol:e}: multipliers off by {e:e}");
            trims.push(sol);
        }
    }
    // The adaptive trims agree among themselves far better than RK4 does with itself.
    for t in &trims[1..] {
        let d = rel_diff(t.controls(), trims[3].controls());
        assert!(d < 1e-9, "adaptive trims differ by {d:e}");
    }
}
