//! The elastic flap-lag-torsion rotor (`blade_model = "elastic"`) end to end: the model
//! document's forward-flight trim and modes (E8), fast against classical Floquet theory,
//! ONERA dynamic stall with a Peters-He wake on the elastic blade, and the case keys.

use floquet_models::case::parse_case;
use floquet_shared::faer::c64;
use floquet_shared::integrate::Method;
use floquet_shared::shooting::Theory;
use floquet_shared::system::PeriodicSystem;
use floquet_tests::*;

/// E8: Q = 3, 2 + 2 + 1 modes, QS-linear, dynamic uniform inflow, μ = 0.3, RK4 at 120
/// steps per ΔT: the document's trim (printed to 1e-5 deg) and least-damped exponents
/// (torsion, then the lag pair it lists), and fast = classical theory.
#[test]
fn forward_flight_trim_and_modes_e8() {
    let sys = rotor(&case_file("elastic-q3-e5.toml"));
    assert_eq!(sys.states() + 4, 35);
    let (sol, _) = fast_against_classical(&sys, Method::Rk4, 360, 1e-9, 1e-8);
    let c: Vec<f64> = sol.controls().iter().map(|x| x.to_degrees()).collect();
    for (got, want, name) in [
        (c[0], 9.34892, "θ0"),
        (c[1], 1.16704, "θ1c"),
        (c[2], -5.18746, "θ1s"),
        (c[3], 6.30912, "αs"),
    ] {
        assert!((got - want).abs() < 1e-5, "{name}: {got:.6}° vs {want}°");
    }
    // λ0 of the dynamic-uniform wake, the last state.
    let lambda0 = sol.initial_state()[sys.states() - 1];
    assert!((lambda0 - 0.006221).abs() < 1e-6, "λ0 = {lambda0}");
    let m = modes(&sys, &sol);
    // Least damped first: the three torsion modes, each at ±(principal frequency).
    let torsion = [
        (-0.000682, 1.0357),
        (-0.000695, 0.9643),
        (-0.000699, 0.0357),
    ];
    for (md, (d, f)) in m.iter().step_by(2).zip(torsion) {
        assert!(
            (md.damping - d).abs() < 1e-6,
            "damping {} vs {d}",
            md.damping
        );
        let p = md.principal_frequency.abs();
        assert!(
            (p - f).abs() < 1e-4 || (1.0 - p - f).abs() < 1e-4,
            "frequency {p} vs {f}"
        );
    }
    for d in [-0.002214, -0.002220] {
        assert!(
            m.iter().any(|md| (md.damping - d).abs() < 1e-6),
            "no mode with damping {d}"
        );
    }
}

/// Every aerodynamics and inflow option runs on the elastic blade: ONERA dynamic stall
/// with a Peters-He wake (and a clamp offset, precone and structural coupling) trims, and
/// fast and classical theory agree on it.
#[test]
fn onera_and_peters_he_on_the_elastic_blade() {
    let text = case_file("elastic-q3-e5.toml")
        .replace("aerodynamics = \"qs-linear\"", "aerodynamics = \"onera\"")
        .replace(
            "inflow = \"dynamic-uniform\"",
            "inflow = \"peters-he\"\nwake_harmonics = 2",
        )
        .replace("hinge_offset = 0.0", "hinge_offset = 0.04")
        .replace("precone = 0.0", "precone = 0.03")
        .replace("structural_coupling = 0.0", "structural_coupling = 0.6");
    let sys = rotor(&text);
    assert_eq!(sys.states_per_blade(), 10 + 25);
    fast_against_classical(&sys, Method::Rk4, 360, 1e-9, 1e-8);
    for aero in ["qs-linear-pi", "qs-static", "classical"] {
        for inflow in ["pitt-peters", "frozen"] {
            let t = case_file("elastic-q3-e5.toml")
                .replace(
                    "aerodynamics = \"qs-linear\"",
                    &format!("aerodynamics = \"{aero}\""),
                )
                .replace(
                    "inflow = \"dynamic-uniform\"",
                    &format!("inflow = \"{inflow}\""),
                );
            let sys = rotor(&t);
            let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 360));
            assert!(sol.converged, "{aero} + {inflow} did not trim");
        }
    }
}

/// The case keys: [elastic] needs the elastic blade, rigid-blade keys are refused with it,
/// and each elastic key's range is checked with the key named.
#[test]
fn elastic_case_keys_are_checked() {
    let base = case_file("elastic-q3-e5.toml");
    let err = |t: &str| match parse_case(t, "case.toml") {
        Ok(_) => panic!("accepted:\n{t}"),
        Err(e) => e.to_string(),
    };
    let e = err(&base.replace("blade_model = \"elastic\"", "blade_model = \"flap-lag\""));
    assert!(e.contains("[elastic]"), "{e}");
    let e = err(&base.replace(
        "lock_number = 5.0",
        "lock_number = 5.0\nflap_frequency = 1.1",
    ));
    assert!(e.contains("blade.flap_frequency"), "{e}");
    let e = err(&base.replace(
        "hinge_offset = 0.0",
        "hinge_offset = 0.0\nkinematics = \"exact\"",
    ));
    assert!(e.contains("rotor.kinematics"), "{e}");
    for (from, to, key) in [
        ("flap_modes = 2", "flap_modes = 0", "elastic.flap_modes"),
        ("lag_modes = 2", "lag_modes = 99", "elastic.lag_modes"),
        (
            "flap_stiffness = 0.0145",
            "flap_stiffness = -1.0",
            "elastic.flap_stiffness",
        ),
        (
            "torsion_stiffness = 0.006",
            "torsion_stiffness = 0.0",
            "elastic.torsion_stiffness",
        ),
        (
            "structural_coupling = 0.0",
            "structural_coupling = 1.5",
            "elastic.structural_coupling",
        ),
        ("precone = 0.0", "precone = 1.0", "elastic.precone"),
        (
            "mass_radius_of_gyration = 0.025",
            "mass_radius_of_gyration = nan",
            "elastic.mass_radius_of_gyration",
        ),
        ("precone = 0.0", "precone = 0.0\nfoo = 1", "foo"),
    ] {
        let t = base.replace(from, to);
        assert_ne!(t, base, "{from}");
        let e = err(&t);
        assert!(e.contains(key), "{key}: {e}");
    }
}

/// Hover, flap only, classical loads, a negligible thrust (so the trim is the undeformed
/// blade at zero pitch and inflow to 1e-6): the Floquet multipliers of the trimmed rotor
/// (fast theory, Q = 3: z̄^Q) equal exp(2πs) for the exponents s of the constant-coefficient
/// system built here from the textbook beam function: mass 1, damping (γ/6) Σ w_k x_k W²,
/// stiffness ∫ T W′² + S_f β⁴.
#[test]
fn hover_flap_multipliers_are_the_constant_coefficient_exponents() {
    let text = case_file("elastic-q3-e5.toml")
        .replace(
            "aerodynamics = \"qs-linear\"",
            "aerodynamics = \"classical\"",
        )
        .replace("inflow = \"dynamic-uniform\"", "inflow = \"frozen\"")
        .replace("lag_modes = 2", "lag_modes = 0")
        .replace("torsion_modes = 1", "torsion_modes = 0")
        .replace("advance_ratio = 0.3", "advance_ratio = 0.0")
        .replace("weight_coefficient = 0.00375", "weight_coefficient = 1e-12")
        .replace("profile_drag = 0.0079", "profile_drag = 0.0")
        .replace("flap_modes = 2", "flap_modes = 1")
        .replace("steps_per_rev = 360", "steps_per_rev = 3600");
    let sys = rotor(&text);
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 3600));
    assert!(sol.controls()[0].abs() < 1e-5, "θ0 = {}", sol.controls()[0]);
    let beta = 1.8751040687119611f64;
    let alpha = (beta.cosh() + beta.cos()) / (beta.sinh() + beta.sin());
    let phi = |x: f64| {
        (beta * x).cosh() - (beta * x).cos() - alpha * ((beta * x).sinh() - (beta * x).sin())
    };
    let dphi = |x: f64| {
        beta * ((beta * x).sinh() + (beta * x).sin()
            - alpha * ((beta * x).cosh() - (beta * x).cos()))
    };
    // ∫₀¹ T φ′² by the composite Simpson rule (2000 panels).
    let kt = simpson(|x| 0.5 * (1.0 - x * x) * dphi(x).powi(2), 2000);
    let k = kt + 0.0145 * beta.powi(4);
    let (r, w) = sys.stations();
    let c: f64 = r
        .iter()
        .zip(w)
        .map(|(x, w)| 5.0 / 6.0 * w * x * phi(*x).powi(2))
        .sum();
    let s = c64::new(-c / 2.0, (k - c * c / 4.0).sqrt());
    let z = (s * 2.0 * std::f64::consts::PI).exp();
    let m = modes(&sys, &sol);
    assert_eq!(m.len(), 6);
    for md in &m {
        let zz = md.multiplier;
        let e = (zz - z).norm().min((zz - z.conj()).norm());
        assert!(e < 2e-6, "multiplier {zz} vs exp(2πs) = {z}");
        // The exponent itself, from the EFTM eigenvalue and the resolved frequency.
        assert!(
            (md.damping - s.re).abs() < 1e-6,
            "damping {} vs {}",
            md.damping,
            s.re
        );
    }
}
