//! Several rotors on one aircraft (docs/rotorcraft.md) against independent references:
//!
//! - vacuum rotorcraft on a support (coaxial, main + tail at 9/2, tandem with a tilted
//!   shaft, a K = 6 pair) against the multipliers over T_c of a separate Lagrangian
//!   derivation (`reference/rotorcraft_reference.py`: exact kinematics of every blade
//!   element in body axes, sympy's second-order expansion, RK4 and DOP853 monodromy);
//! - rotors without a body or interference: each rotor's trim and multipliers are its
//!   isolated case's (run in its own units), mapped to the common period;
//! - fast = classical, and the exact Jacobian's tangent contract.

use floquet_models::case::{parse_case, CaseSystem};
use floquet_models::rotorcraft::Rotorcraft;
use floquet_shared::faer::c64;
use floquet_shared::integrate::Method;
use floquet_shared::shooting::{ShootingSetup, Theory};
use floquet_shared::system::PeriodicSystem;
use floquet_shared::testing::check_system;
use floquet_tests::*;

fn craft(text: &str) -> Rotorcraft {
    match parse_case(text, "test")
        .unwrap_or_else(|e| panic!("{e}"))
        .system
    {
        CaseSystem::Rotorcraft(r) => r,
        _ => panic!("a rotorcraft case expected"),
    }
}

/// The reference's multipliers of case `name` (its printed output, 12 digits).
fn reference(name: &str) -> Vec<c64> {
    let text = include_str!("reference/rotorcraft_reference.txt");
    let start = text
        .find(&format!("CASE {name}\n"))
        .unwrap_or_else(|| panic!("case {name} in the reference"));
    let block = &text[start..];
    let list = &block[block.find("Floquet multipliers over T_c").expect("list")..];
    let mut z = Vec::new();
    for line in list.lines().skip(1) {
        let l = line.trim();
        if !l.starts_with('(') {
            break;
        }
        let inner = l
            .trim_start_matches('(')
            .trim_end_matches(',')
            .trim_end_matches(')');
        let (re, im) = inner.split_once(',').expect("(re, im)");
        z.push(c64::new(
            re.trim().parse().unwrap(),
            im.trim().parse().unwrap(),
        ));
    }
    assert!(!z.is_empty(), "no multipliers for {name}");
    z
}

/// A blade set of the reference: (e, flap frequency, lag frequency, η_β, η_ζ).
type Blades = (f64, f64, f64, f64, f64);
const A: Blades = (0.05, 1.05, 0.30, 0.02, 0.03);
const B: Blades = (0.04, 1.10, 0.35, 0.00, 0.05);
const C: Blades = (0.06, 1.08, 0.45, 0.01, 0.04);

/// One vacuum `[[rotors]]` entry (γ = 0, fixed controls).
#[allow(clippy::too_many_arguments)]
fn vacuum_rotor(
    q: usize,
    speed: &str,
    position: [f64; 3],
    shaft: [f64; 3],
    radius: f64,
    mass: f64,
    (e, p, w, eb, ez): Blades,
) -> String {
    format!(
        r#"[[rotors]]
speed = {speed}
position = {position:?}
shaft = {shaft:?}
radius = {radius:?}
mass = {mass:?}
trim = "none"
[rotors.rotor]
blades = {q}
elements = 1
blade_model = "flap-lag"
aerodynamics = "qs-linear"
inflow = "frozen"
frozen_inflow = 0.0
hinge_offset = {e:?}
[rotors.blade]
lock_number = 0.0
flap_frequency = {p:?}
lag_frequency = {w:?}
flap_damping = {eb:?}
lag_damping = {ez:?}
"#
    )
}

const BODY_X: &str = "[body]\nx = { mass = 40.0, frequency = 0.55, damping = 0.02 }\ny = { mass = 30.0, frequency = 0.7, damping = 0.03 }\n";
const BODY_XRP: &str = "[body]\nx = { mass = 40.0, frequency = 0.55, damping = 0.02 }\ny = { mass = 30.0, frequency = 0.7, damping = 0.03 }\nroll = { inertia = 150.0, frequency = 0.45, damping = 0.02 }\npitch = { inertia = 400.0, frequency = 0.35, damping = 0.01 }\n";

fn case(rotors: &[String], body: &str) -> String {
    format!(
        "kind = \"rotor\"\nname = \"vacuum rotorcraft\"\n[flight]\nadvance_ratio = 0.0\n{body}{}",
        rotors.concat()
    )
}

/// The reference's six cases as case texts.
fn lagrangian_cases() -> Vec<(&'static str, String)> {
    let z = [0.0, 0.0, 1.0];
    let coaxial = [
        vacuum_rotor(3, "1", [0.0, 0.0, 0.1], z, 1.0, 1.0, A),
        vacuum_rotor(3, "-1", [0.0, 0.0, -0.1], z, 0.9, 0.8, B),
    ];
    let main = vacuum_rotor(4, "1", [0.0, 0.0, 0.2], z, 1.0, 1.0, A);
    let tilt = [0.1f64.sin(), 0.0, 0.1f64.cos()];
    vec![
        ("coaxial_xy", case(&coaxial, BODY_X)),
        ("coaxial_xrp", case(&coaxial, BODY_XRP)),
        (
            "main_tail_xy",
            case(
                &[
                    main.clone(),
                    vacuum_rotor(2, "\"9/2\"", [1.2, 0.0, 0.1], [0.0, 1.0, 0.0], 0.2, 0.05, C),
                ],
                BODY_X,
            ),
        ),
        (
            "main_tail_xrp",
            case(
                &[
                    main,
                    vacuum_rotor(
                        2,
                        "\"-9/2\"",
                        [1.2, 0.0, 0.1],
                        [0.0, -1.0, 0.0],
                        0.2,
                        0.05,
                        C,
                    ),
                ],
                BODY_XRP,
            ),
        ),
        (
            "tandem_xrp",
            case(
                &[
                    vacuum_rotor(3, "1", [-0.9, 0.0, 0.1], z, 1.0, 1.0, A),
                    vacuum_rotor(3, "-1", [0.9, 0.0, 0.25], tilt, 1.0, 1.0, B),
                ],
                BODY_XRP,
            ),
        ),
        (
            "k6_xrp",
            case(
                &[
                    vacuum_rotor(3, "1", [0.0, 0.0, 0.15], z, 1.0, 1.0, A),
                    vacuum_rotor(2, "\"3/2\"", [0.3, 0.2, -0.1], z, 0.6, 0.4, C),
                ],
                BODY_XRP,
            ),
        ),
    ]
}

/// Tight adaptive integration (the references are good to about 1e-11).
fn tight(theory: Theory) -> ShootingSetup {
    let mut s = setup(theory, Method::Dop853, 96);
    s.integration.rtol = 1e-12;
    s.integration.atol = 1e-14;
    s
}

/// The multipliers over T_c: the FTM's (classical) or the EFTM's to the K-th power (fast).
fn multipliers<S: PeriodicSystem>(sys: &S, theory: Theory) -> Vec<c64> {
    let sol = trim(sys, &tight(theory));
    modes(sys, &sol).iter().map(|m| m.multiplier).collect()
}

/// Counter-rotating coaxial rotors, a main rotor with a tail rotor at 9/2 (either shaft
/// sense), a tandem with a tilted shaft, a K = 6 pair: on x-y and x-y-roll-pitch supports the
/// classical multipliers over T_c equal the Lagrangian derivation's, and so do the fast
/// theory's.
#[test]
fn vacuum_rotorcraft_equal_a_lagrangian_derivation() {
    for (name, text) in lagrangian_cases() {
        let sys = craft(&text);
        let want = reference(name);
        for theory in [Theory::Classical, Theory::Fast] {
            let z = multipliers(&sys, theory);
            assert_eq!(z.len(), want.len(), "{name}");
            let d = match_sets(&z, &want);
            eprintln!("{name} {theory:?}: {d:.2e}");
            assert!(
                d < 1e-9,
                "{name} ({theory:?}): multipliers differ by {d:.2e}"
            );
        }
    }
}

/// The issue's worked periods: T_c, ΔT, K and each rotor's shift.
#[test]
fn the_common_period_and_the_fast_interval_are_the_worked_ones() {
    let cases = lagrangian_cases();
    let want = [
        // (T_c/2π, ΔT/2π, K)
        ("coaxial_xy", "1", "1/3", 3),
        ("main_tail_xy", "2", "1", 2),
        ("tandem_xrp", "1", "1/3", 3),
        ("k6_xrp", "2", "1/3", 6),
    ];
    for (name, tc, dt, k) in want {
        let text = &cases.iter().find(|(n, _)| *n == name).unwrap().1;
        let s = craft(text);
        let sym = s.symmetry();
        assert_eq!(sym.period_revs().text(), tc, "{name}");
        assert_eq!(sym.interval_revs().text(), dt, "{name}");
        assert_eq!(sym.order(), k, "{name}");
    }
}

/// An aerodynamic rotor case's `[rotor]`, `[blade]` lines and its trim.
const AERO_ROTOR: &str = r#"[rotors.rotor]
blades = BLADES
elements = 3
blade_model = "flap-lag"
aerodynamics = "qs-linear"
inflow = "dynamic-uniform"
hinge_offset = 0.05
[rotors.blade]
lock_number = 5.0
flap_frequency = 1.1
lag_frequency = 0.7
lag_damping = 0.05
flap_damping = 0.01
[rotors.flight]
weight_coefficient = 0.004
flat_plate_area = 0.01
"#;

/// Rotors without a body or interference are independent: each rotor's trim is its
/// isolated case's (in its own units: μ_r = μ/(σ_r ρ_r)), and the multipliers over T_c are
/// the union of each isolated rotor's multipliers over its own revolution to the power of
/// its revolutions in T_c.
#[test]
fn independent_rotors_are_the_union_of_their_isolated_cases() {
    let mu = 0.2;
    // (blades, speed as written, its value, radius)
    let rotors = [(3, "1", 1.0, 1.0), (2, "\"-3/2\"", -1.5, 0.6)];
    let mut text = format!("kind = \"rotor\"\nname = \"pair\"\n[flight]\nadvance_ratio = {mu:?}\n");
    for &(q, speed, _, radius) in &rotors {
        text.push_str(&format!(
            "[[rotors]]\nspeed = {speed}\nradius = {radius:?}\nmass = {}\n{}",
            if radius == 1.0 { "1.0" } else { "0.4" },
            AERO_ROTOR.replace("BLADES", &q.to_string())
        ));
    }
    let sys = craft(&text);
    assert_eq!(
        sys.symmetry().order(),
        6,
        "K = 6 for 3 blades at 1 and 2 at 3/2"
    );
    let sol = trim(&sys, &tight(Theory::Classical));
    let zc: Vec<c64> = modes(&sys, &sol).iter().map(|m| m.multiplier).collect();
    let tc = sys.symmetry().period_revs().value();
    let mut union = Vec::new();
    let mut c0 = 0;
    for &(q, _, s, radius) in &rotors {
        let sigma: f64 = f64::abs(s);
        let own_mu = mu / (sigma * radius);
        let single = format!(
            "kind = \"rotor\"\nname = \"alone\"\n[flight]\nadvance_ratio = {own_mu:?}\nweight_coefficient = 0.004\nflat_plate_area = 0.01\n{}",
            AERO_ROTOR
                .replace("BLADES", &q.to_string())
                .replace("[rotors.rotor]", "[rotor]")
                .replace("[rotors.blade]", "[blade]")
                .split("[rotors.flight]")
                .next()
                .unwrap()
        );
        let alone = rotor(&single);
        let s1 = trim(&alone, &tight(Theory::Classical));
        let dc = s1
            .controls()
            .iter()
            .zip(&sol.controls()[c0..c0 + 4])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!("rotor with {q} blades: controls differ by {dc:.2e}");
        assert!(dc < 1e-9, "controls differ by {dc:.2e}");
        c0 += 4;
        // Its revolutions in T_c.
        let n = (tc * sigma).round() as i32;
        union.extend(modes(&alone, &s1).iter().map(|m| m.multiplier.powi(n)));
    }
    assert_eq!(union.len(), zc.len());
    let d = match_sets(&zc, &union);
    eprintln!("union of isolated multipliers: {d:.2e}");
    assert!(
        d < 1e-8,
        "multipliers differ from the isolated rotors' by {d:.2e}"
    );
}

/// Two counter-rotating rotors with ONERA stall and Peters-He wakes, a tail rotor trimmed
/// to its thrust, on a body with x, y, roll and pitch, with inflow interference: trimmed,
/// fast = classical, and the exact Jacobian's contract.
fn coupled_case() -> String {
    let rotor =
        |name: &str, speed: &str, pos: &str, shaft: &str, trim: &str, q: usize, share: &str| {
            format!(
                r#"[[rotors]]
name = "{name}"
speed = {speed}
position = {pos}
shaft = {shaft}
trim = "{trim}"
radius = 1.0
mass = 1.0
[rotors.rotor]
blades = {q}
elements = 2
blade_model = "flap-lag"
aerodynamics = "onera"
inflow = "peters-he"
wake_harmonics = 2
hinge_offset = 0.05
[rotors.blade]
lock_number = 5.0
flap_frequency = 1.1
lag_frequency = 0.7
lag_damping = 0.05
flap_damping = 0.01
[rotors.flight]
{share}
"#
            )
        };
    format!(
        "kind = \"rotor\"\nname = \"coupled\"\ninterference = [[0.0, 0.0, 0.0], [0.8, 0.0, 0.0], [0.0, 0.0, 0.0]]\n[flight]\nadvance_ratio = 0.15\n{BODY_XRP}{}{}{}",
        rotor("upper", "1", "[0.0, 0.0, 0.1]", "[0.0, 0.0, 1.0]", "propulsive", 3, "weight_coefficient = 0.0025\nflat_plate_area = 0.005"),
        rotor("lower", "-1", "[0.0, 0.0, -0.1]", "[0.0, 0.0, 1.0]", "propulsive", 3, "weight_coefficient = 0.0025\nflat_plate_area = 0.005"),
        rotor("tail", "\"3\"", "[1.1, 0.0, 0.1]", "[0.0, 1.0, 0.0]", "thrust", 2, "thrust_coefficient = 0.001"),
    )
}

#[test]
fn the_contracts_hold_for_a_coupled_rotorcraft() {
    let sys = craft(&coupled_case());
    let r = check_system(&sys).unwrap_or_else(|e| panic!("{e}"));
    let d = r.tangent_defect.expect("the rotorcraft has a tangent");
    assert!(d < 1e-8, "tangent defect {d:.2e}");
    let names = sys.control_names();
    assert_eq!(names[0], "upper.collective");
    assert_eq!(names[8], "tail.collective");
    assert_eq!(names.len(), 9);
    let states = sys.state_names();
    assert_eq!(states[0], "rotor1.blade1.beta");
    assert!(states.contains(&"rotor3.blade2.zeta".to_string()));
    assert_eq!(states[states.len() - 2], "body.pitch");
}

#[test]
fn fast_equals_classical_for_a_coupled_rotorcraft() {
    let sys = craft(&coupled_case());
    fast_against_classical(&sys, Method::Rk4, 360, 1e-8, 1e-8);
}
