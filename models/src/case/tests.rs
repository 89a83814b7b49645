//! Case loading: every error located, defaults, round trips.

use super::*;

const GOOD: &str = r#"
kind = "linear"
name = "t"
states = 2
[matrix]
a0 = [[0.0, 1.0], [-1.3, -0.02]]
"#;

fn err(text: &str) -> String {
    let e = parse_case(text, "case.toml").expect_err("must be refused");
    let s = e.to_string();
    assert!(s.starts_with("case.toml"), "origin missing: {s}");
    s
}

#[test]
fn good_case_parses() {
    let c = parse_case(GOOD, "case.toml").unwrap();
    assert_eq!(c.states(), 2);
    assert_eq!(c.blades(), 1);
}

#[test]
fn syntax_error_names_the_line() {
    let s = err("kind = \"linear\"\nstates = = 2\n");
    assert!(s.contains("line 2"), "{s}");
}

#[test]
fn unknown_key_is_named() {
    let s = err(&format!("{GOOD}\nstaets = 3\n"));
    assert!(s.contains("staets"), "{s}");
    let s = err(&GOOD.replace("[matrix]", "[matrix]\nb0 = 1"));
    assert!(s.contains("b0"), "{s}");
}

#[test]
fn wrong_type_is_named() {
    let s = err(&GOOD.replace("states = 2", "states = \"two\""));
    assert!(
        s.contains("states = \"two\"") && s.contains("expected a whole number"),
        "{s}"
    );
    let s = err("kind = 3\n");
    assert!(
        s.contains("`kind`") && s.contains("expected a string"),
        "{s}"
    );
}

#[test]
fn missing_or_unknown_kind() {
    let s = err("states = 2\n");
    assert!(s.contains("`kind`") && s.contains("missing"), "{s}");
    let s = err("kind = \"rotorcraft\"\n");
    assert!(s.contains("`kind`") && s.contains("\"linear\""), "{s}");
}

#[test]
fn inconsistent_sizes_are_named() {
    let s = err(&GOOD.replace("states = 2", "states = 3"));
    assert!(
        s.contains("`matrix.a0`") && s.contains("expected 3 rows"),
        "{s}"
    );
    let s = err(&GOOD.replace("[-1.3, -0.02]", "[-1.3]"));
    assert!(
        s.contains("`matrix.a0[1]`") && s.contains("expected 2 entries"),
        "{s}"
    );
    let s = err(&format!("{GOOD}\n[forcing]\ng0 = [1.0]\n"));
    assert!(s.contains("`forcing.g0`"), "{s}");
}

#[test]
fn non_finite_numbers_are_refused() {
    let s = err(&GOOD.replace("-1.3", "nan"));
    assert!(
        s.contains("`matrix.a0[1][0]`") && s.contains("finite"),
        "{s}"
    );
    let s = err(&format!("{GOOD}\n[integration]\nrtol = inf\n"));
    assert!(s.contains("`integration.rtol`"), "{s}");
}

#[test]
fn out_of_range_values_are_refused() {
    let s = err(&format!(
        "{GOOD}\n[symmetry]\nblades = 0\nstates_per_blade = 1\n"
    ));
    assert!(
        s.contains("`symmetry.blades`") && s.contains("Q ≥ 1"),
        "{s}"
    );
    let s = err(&format!(
        "{GOOD}\n[symmetry]\nblades = 2\nstates_per_blade = 2\n"
    ));
    assert!(s.contains("`symmetry.states_per_blade`"), "{s}");
    let s = err(&GOOD.replace("states = 2", "states = 0"));
    assert!(s.contains("`states`"), "{s}");
    let s = err(&format!("{GOOD}\n[[matrix.harmonic]]\nk = 0\n"));
    assert!(s.contains("`matrix.harmonic[0].k`"), "{s}");
    let s = err(&format!("{GOOD}\n[integration]\nmethod = \"euler\"\n"));
    assert!(
        s.contains("`integration.method`") && s.contains("rk4"),
        "{s}"
    );
    let s = err("kind = \"duffing\"\n[duffing]\nblades = 3\n[integration]\nsteps_per_rev = 100\n");
    assert!(
        s.contains("`integration.steps_per_rev`") && s.contains("multiple of 3"),
        "{s}"
    );
    let s = err("kind = \"duffing\"\n[duffing]\nlag = -1.0\n");
    assert!(s.contains("`duffing.lag`") && s.contains("positive"), "{s}");
    let s = err("kind = \"duffing\"\n[duffing]\ntargets = [1.0]\n");
    assert!(s.contains("`duffing.targets`"), "{s}");
    let s = err(&format!(
        "{GOOD}\n[newton]\nstability_jacobian = \"backward\"\n"
    ));
    assert!(s.contains("`newton.stability_jacobian`"), "{s}");
    let s = err(&format!("{GOOD}\n[newton]\njacobian = \"secant\"\n"));
    assert!(
        s.contains("`newton.jacobian`")
            && s.contains("expected \"full\" | \"broyden\", found \"secant\""),
        "{s}"
    );
    let s = err(&format!("{GOOD}\n[newton]\ncentral_perturbation = 0.5\n"));
    assert!(
        s.contains("`newton.central_perturbation`") && s.contains("< 0.1"),
        "{s}"
    );
}

#[test]
fn violated_symmetry_is_refused_with_its_size() {
    // Two blades of one state with different stiffness: no 2-fold symmetry.
    let text = r#"
kind = "linear"
states = 2
[symmetry]
blades = 2
states_per_blade = 1
[matrix]
a0 = [[-1.0, 0.0], [0.0, -1.5]]
"#;
    let s = err(text);
    assert!(s.contains("`symmetry`") && s.contains("3.333e-1"), "{s}");
    // The same with equal blades holds.
    assert!(parse_case(&text.replace("-1.5", "-1.0"), "ok.toml").is_ok());
}

#[test]
fn ambiguous_harmonics_and_huge_numbers_are_refused() {
    let h = "[[matrix.harmonic]]\nk = 2\ncos = [[0.0, 0.0], [0.4, 0.0]]\n";
    let s = err(&format!("{GOOD}{h}{h}"));
    assert!(
        s.contains("`matrix.harmonic[1].k`") && s.contains("twice"),
        "{s}"
    );
    let s = err(&format!("{GOOD}[[matrix.harmonic]]\nk = 1\n"));
    assert!(
        s.contains("`matrix.harmonic[0]`") && s.contains("neither"),
        "{s}"
    );
    let f = "[[forcing.harmonic]]\nk = 1\ncos = [0.0, 1.0]\n";
    let s = err(&format!("{GOOD}{f}{f}"));
    assert!(s.contains("`forcing.harmonic[1].k`"), "{s}");
    let s = err("kind = \"duffing\"\n[duffing]\nblades = 99999999999999999999999\n");
    assert!(
        s.contains("too large for a whole number") && !s.contains("i128"),
        "{s}"
    );
    let s = err("states = 1\n");
    assert!(s.contains("\"rotor\""), "{s}");
    let s = err(&format!(
        "{GOOD}[[matrix.harmonic]]\nk = 1\ncos = [[1e300, 0.0], [0.0, 0.0]]\n"
    ));
    assert!(s.contains("1e300") && s.contains("1e12"), "{s}");
}
