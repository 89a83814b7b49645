//! The mode table's numbers against closed forms and against the other theory: the
//! rotating-frame frequency is the blade's own (≥ 0), the nonrotating one is rotating + p,
//! every eigenvalue is represented exactly once, and the verdict follows from the damping
//! and its tolerance.
//!
//! References written here, independent of the code under test:
//! - a hinged flap-only blade in hover with quasi-steady lift and no inflow obeys
//!   β'' + (γ/8) β' + P² β = 0 (rotor-model spec §10 oracle 1), so every blade mode has
//!   s = −γ/16 ± i√(P² − (γ/16)²); uncoupled identical blades give every p = 0 … Q − 1 at
//!   the same rotating-frame exponent, and in the nonrotating frame ω_NR = ω_R + p;
//! - overdamped (γ/16 > P): s = −γ/16 ± √((γ/16)² − P²), real, ω_R = 0 and ω_NR = p;
//! - an undamped linear oscillator: |z| = 1 to rounding and RK4's (ωh)⁶/144 per step.

use floquet_models::case::{parse_case, CaseSystem};
use floquet_shared::integrate::Method;
use floquet_shared::shooting::Theory;
use floquet_shared::stability::{Mode, Verdict};
use floquet_shared::system::PeriodicSystem;
use floquet_tests::*;

/// A hover flap-only rotor: Q blades, Lock number γ, flap frequency P, classical
/// (quasi-steady, small-angle) aerodynamics, frozen zero inflow, no drag.
fn hover_flap(q: usize, lock: f64, flap: f64) -> String {
    format!(
        "kind = \"rotor\"\nname = \"hover-flap-{q}\"\n[rotor]\nblades = {q}\nelements = 8\n\
         stations = \"gauss\"\nblade_model = \"flap\"\naerodynamics = \"qs-linear\"\n\
         inflow = \"frozen\"\nfrozen_inflow = 0.0\nkinematics = \"small-angle\"\n\
         hinge_offset = 0.0\n[flight]\nadvance_ratio = 0.0\nweight_coefficient = 0.00375\n\
         flat_plate_area = 0.01\n[blade]\nlock_number = {lock:?}\nflap_frequency = {flap:?}\n\
         lag_frequency = 1.14\nsolidity = 0.05\nlift_slope = 6.28\nprofile_drag = 0.0\n\
         [trim]\nform = \"exact\"\n[integration]\nmethod = \"rk4\"\nsteps_per_rev = 720\n"
    )
}

fn analyzed<S: PeriodicSystem>(sys: &S, theory: Theory) -> Vec<Mode> {
    let sol = trim(sys, &setup(theory, Method::Rk4, 720));
    assert!(sol.converged);
    modes(sys, &sol)
}

fn rotor_modes(text: &str, theory: Theory) -> Vec<Mode> {
    let case = parse_case(text, "test").unwrap();
    let CaseSystem::Rotor(sys) = &case.system else {
        panic!("rotor case expected")
    };
    analyzed(sys, theory)
}

/// Exactly one primary member per conjugate pair, every real eigenvalue primary, and
/// both members of a pair describe the same physical mode.
fn check_pairs(modes: &[Mode]) {
    for (i, m) in modes.iter().enumerate() {
        let real_vector = {
            let v: floquet_shared::faer::c64 = m.vector.iter().map(|a| a * a).sum();
            (v.norm() - 1.0).abs() < 1e-6
        };
        if m.eigenvalue.im == 0.0 && real_vector {
            assert!(m.primary, "real eigenvalue {i} not shown");
            continue;
        }
        let partners: Vec<&Mode> = modes
            .iter()
            .filter(|o| {
                (o.eigenvalue - m.eigenvalue.conj()).norm() < 1e-9 && o.primary != m.primary
            })
            .collect();
        if m.frame_frequency.nominal {
            continue;
        }
        assert!(
            !partners.is_empty(),
            "mode {i} has no partner of the other kind"
        );
        assert!(
            partners
                .iter()
                .any(|o| o.frame_frequency == m.frame_frequency
                    && o.phase_index == m.phase_index
                    && o.damping == m.damping
                    && o.damping_tolerance == m.damping_tolerance
                    && o.verdict == m.verdict),
            "mode {i}: the members disagree on the physical mode"
        );
    }
    // Every eigenvalue is shown or is the partner of one shown.
    let primaries = modes.iter().filter(|m| m.primary).count();
    assert!(2 * primaries >= modes.len() && primaries <= modes.len());
}

#[test]
fn hover_flap_frequencies_in_both_frames_and_theories() {
    let (lock, flap): (f64, f64) = (8.0, 1.0);
    let sigma = -lock / 16.0;
    let omega = (flap * flap - sigma * sigma).sqrt();
    for q in [3usize, 4, 5] {
        let text = hover_flap(q, lock, flap);
        for theory in [Theory::Fast, Theory::Classical] {
            let modes = rotor_modes(&text, theory);
            assert_eq!(modes.len(), 2 * q);
            check_pairs(&modes);
            let shown: Vec<&Mode> = modes.iter().filter(|m| m.primary).collect();
            assert_eq!(
                shown.len(),
                q,
                "Q = {q} {theory:?}: one row per blade-phase mode"
            );
            let mut ps: Vec<i64> = Vec::new();
            for m in &shown {
                let ff = m.frame_frequency;
                assert!(!ff.nominal, "Q = {q} {theory:?}: p unread");
                assert!(
                    (ff.rotating - omega).abs() < 1e-9,
                    "Q = {q} {theory:?} p = {}: rotating {} against {omega}",
                    m.phase_index,
                    ff.rotating
                );
                assert!((ff.nonrotating - (omega + m.phase_index as f64)).abs() < 1e-9);
                assert!((m.damping - sigma).abs() < 1e-9);
                assert!((m.damping_ratio - (-sigma / flap)).abs() < 1e-9);
                assert_eq!(m.verdict, Verdict::Stable);
                ps.push(m.phase_index);
            }
            ps.sort();
            let mut expect: Vec<i64> = (0..q as i64)
                .map(|p| if 2 * p > q as i64 { p - q as i64 } else { p })
                .collect();
            expect.sort();
            assert_eq!(ps, expect, "Q = {q} {theory:?}: every p once");
        }
    }
}

#[test]
fn overdamped_four_bladed_flap_shows_every_mode() {
    // γ/16 = 1.5 > P = 1: s = −1.5 ± √1.25, real.
    let (lock, flap): (f64, f64) = (24.0, 1.0);
    let s0 = lock / 16.0;
    let roots = [
        -s0 + (s0 * s0 - 1.0f64).sqrt(),
        -s0 - (s0 * s0 - 1.0f64).sqrt(),
    ];
    for theory in [Theory::Fast, Theory::Classical] {
        let modes = rotor_modes(&hover_flap(4, lock, flap), theory);
        assert_eq!(modes.len(), 8);
        check_pairs(&modes);
        let shown: Vec<&Mode> = modes.iter().filter(|m| m.primary).collect();
        // p = 0 and p = 2 are real (two each), p = ±1 one conjugate pair per root.
        assert_eq!(shown.len(), 6, "{theory:?}");
        for root in roots {
            let mut ps: Vec<i64> = shown
                .iter()
                .filter(|m| (m.damping - root).abs() < 1e-8)
                .map(|m| m.phase_index.abs())
                .collect();
            ps.sort();
            assert_eq!(ps, vec![0, 1, 2], "{theory:?} root {root}");
        }
        for m in &shown {
            assert!(!m.frame_frequency.nominal);
            assert!(m.frame_frequency.rotating.abs() < 1e-9);
            assert!((m.frame_frequency.nonrotating - m.phase_index as f64).abs() < 1e-9);
        }
        if theory == Theory::Fast {
            // The differential modes: real negative EFTM eigenvalues.
            let diff = shown.iter().filter(|m| m.phase_index == 2).count();
            let negative = shown
                .iter()
                .filter(|m| m.eigenvalue.im == 0.0 && m.eigenvalue.re < 0.0)
                .count();
            assert_eq!((diff, negative), (2, 2));
        }
    }
}

/// Fast and classical agree on both frames and p for every well-separated mode with its
/// frames resolved; the regressive lag mode whirls backward at ω_ζ − 1.
fn theories_agree(text: &str, lag_frequency_near: f64) {
    let fast = rotor_modes(text, Theory::Fast);
    let classical = rotor_modes(text, Theory::Classical);
    check_pairs(&fast);
    check_pairs(&classical);
    let mut compared = 0;
    let mut regressive_lag = None;
    for m in fast
        .iter()
        .filter(|m| m.primary && !m.frame_frequency.nominal)
    {
        // Well separated: no other multiplier (either member) within 1e-5.
        let z = m.multiplier;
        let close = fast
            .iter()
            .filter(|o| (o.multiplier - z).norm() < 1e-5)
            .count();
        if close > 1 {
            continue;
        }
        let c = classical
            .iter()
            .min_by(|a, b| {
                (a.multiplier - z)
                    .norm()
                    .total_cmp(&(b.multiplier - z).norm())
            })
            .unwrap();
        assert!((c.multiplier - z).norm() < 1e-6);
        if c.frame_frequency.nominal {
            continue;
        }
        let (f, g) = (m.frame_frequency, c.frame_frequency);
        assert!(
            (f.rotating - g.rotating).abs() < 1e-6 && (f.nonrotating - g.nonrotating).abs() < 1e-6,
            "fast {f:?} p {} against classical {g:?} p {}",
            m.phase_index,
            c.phase_index
        );
        assert_eq!(m.phase_index, c.phase_index);
        assert!(f.rotating >= 0.0);
        compared += 1;
        if m.phase_index == -1 && (f.rotating - lag_frequency_near).abs() < 0.1 {
            regressive_lag = Some(f);
        }
    }
    assert!(compared >= 4, "only {compared} modes compared");
    let f = regressive_lag.expect("a regressive lag mode");
    assert!(f.nonrotating < 0.0 && (f.nonrotating - (f.rotating - 1.0)).abs() < 1e-12);
}

#[test]
fn soft_inplane_rigid_rotor_in_forward_flight() {
    // The paper's baseline (ONERA stall, Peters-He wake, μ = 0.3) made soft in-plane.
    let text = case_file("paper-q3-e5-h1.toml");
    assert!(text.contains("lag_frequency = 1.14"));
    theories_agree(
        &text.replace("lag_frequency = 1.14", "lag_frequency = 0.7"),
        0.7,
    );
}

#[test]
fn soft_inplane_elastic_rotor_in_forward_flight() {
    theories_agree(&case_file("elastic-q3-e5.toml"), 0.706);
}

/// Undamped identical blades (ζ'' + ν² ζ = 0, ν = 0.28, Q = 3): every mode neutral within
/// its tolerance, whatever the theory, and the tolerance is far below any real damping.
#[test]
fn an_undamped_mode_is_neutral() {
    let text = "kind = \"linear\"\nname = \"undamped-lag\"\nstates = 6\n[symmetry]\nblades = 3\n\
                states_per_blade = 2\n[matrix]\na0 = [[0.0, 1.0, 0.0, 0.0, 0.0, 0.0], \
                [-0.0784, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 0.0, 0.0], \
                [0.0, 0.0, -0.0784, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 1.0], \
                [0.0, 0.0, 0.0, 0.0, -0.0784, 0.0]]\n";
    let case = parse_case(text, "undamped").unwrap();
    let CaseSystem::Linear(sys) = &case.system else {
        panic!("linear case expected")
    };
    for theory in [Theory::Fast, Theory::Classical] {
        let modes = analyzed(sys, theory);
        for m in &modes {
            assert_eq!(
                m.verdict,
                Verdict::Neutral,
                "{theory:?} σ = {:e}",
                m.damping
            );
            assert!(m.damping.abs() <= m.damping_tolerance);
            assert!(
                m.damping_tolerance < 1e-9,
                "tolerance {:e}",
                m.damping_tolerance
            );
            assert!((m.frame_frequency.rotating - 0.28).abs() < 1e-9);
        }
        assert_eq!(Verdict::of_system(&modes), Verdict::Neutral);
    }
}

/// A damping just outside the tolerance is decided, and a tolerance grows with the
/// condition number and the integration error: a damped oscillator is stable, its
/// negative-damped mirror unstable.
#[test]
fn verdicts_of_damped_and_growing_modes() {
    for (c, expect) in [(0.01, Verdict::Stable), (-0.01, Verdict::Unstable)] {
        let text = format!(
            "kind = \"linear\"\nname = \"osc\"\nstates = 2\n[symmetry]\nblades = 1\n\
             states_per_blade = 2\n[matrix]\na0 = [[0.0, 1.0], [-1.0, {:?}]]\n",
            -c
        );
        let case = parse_case(&text, "osc").unwrap();
        let CaseSystem::Linear(sys) = &case.system else {
            panic!()
        };
        let modes = analyzed(sys, Theory::Classical);
        for m in &modes {
            assert_eq!(m.verdict, expect);
            // σ = −c/2 exactly, ω = √(1 − c²/4).
            assert!((m.damping + c / 2.0).abs() < 1e-9);
            assert!(
                (m.damping_ratio - c / 2.0).abs() < 1e-9,
                "ζ {} against {}",
                m.damping_ratio,
                c / 2.0
            );
        }
    }
}

/// One rotor turning at another speed than the reference (here −1, clockwise): ω_NR =
/// ω_R + s·p in reference units, so the frame split is not claimed (nominal), while the
/// damping and the frame-independent frequency stay right: undamped identical blades at
/// ν = 0.5 have |z| = 1 and arg z/2π = 0.5 (mod 1).
#[test]
fn a_rotor_at_another_speed_claims_no_frames() {
    let text = "kind = \"linear\"\nname = \"reverse\"\nstates = 4\n[[symmetry.rotor]]\n\
                blades = 2\nstates_per_blade = 2\nspeed = -1\n[matrix]\n\
                a0 = [[0.0, 1.0, 0.0, 0.0], [-0.25, -0.02, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], \
                [0.0, 0.0, -0.25, -0.02]]\n";
    let case = parse_case(text, "reverse").unwrap();
    let CaseSystem::Linear(sys) = &case.system else {
        panic!("linear case expected")
    };
    for theory in [Theory::Fast, Theory::Classical] {
        let modes = analyzed(sys, theory);
        let omega = (0.25f64 - 0.0001).sqrt();
        for m in &modes {
            assert!(m.frame_frequency.nominal, "{theory:?}: frames claimed");
            assert!((m.damping + 0.01).abs() < 1e-9);
            let expect = (omega - omega.round()).abs();
            assert!(
                (m.period_frequency - expect).abs() < 1e-9,
                "{theory:?}: {} against {expect}",
                m.period_frequency
            );
        }
    }
}
