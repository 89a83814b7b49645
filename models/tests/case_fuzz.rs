//! Property test of the case parser: random TOML documents of every case kind, built from
//! the real section and key names, wrong ones, and hostile values (huge, tiny, NaN, inf,
//! wrong types, ragged arrays). No input may panic, and every refusal must say where: the
//! file name first, then a key (`key \`...\``) or, for TOML syntax and type errors, a line.

use floquet_models::case::parse_case;
use proptest::prelude::*;

/// A key and the values it takes: `None` = a number, `Some(choices)` = one of the strings.
type Key = (&'static str, Option<&'static [&'static str]>);

const ROTOR: &[Key] = &[
    ("blades", None),
    ("elements", None),
    ("stations", Some(&["gauss", "midpoint", "x"])),
    ("blade_model", Some(&["flap", "flap-lag", "rigid"])),
    (
        "aerodynamics",
        Some(&[
            "onera",
            "qs-linear",
            "qs-linear-pi",
            "qs-static",
            "classical",
        ]),
    ),
    (
        "inflow",
        Some(&["peters-he", "pitt-peters", "dynamic-uniform", "frozen"]),
    ),
    ("wake_harmonics", None),
    ("mean_inflow", Some(&["sqrt3", "momentum"])),
    ("frozen_inflow", None),
    ("kinematics", Some(&["exact", "small-angle"])),
    ("hinge_offset", None),
];
const FLIGHT: &[Key] = &[
    ("advance_ratio", None),
    ("weight_coefficient", None),
    ("flat_plate_area", None),
];
const BLADE: &[Key] = &[
    ("lock_number", None),
    ("flap_frequency", None),
    ("lag_frequency", None),
    ("solidity", None),
    ("lift_slope", None),
    ("profile_drag", None),
    ("twist", None),
];
const TRIM: &[Key] = &[("form", Some(&["exact", "small-angle", "big"]))];
const INTEGRATION: &[Key] = &[
    ("method", Some(&["rk4", "dp45", "dop853", "euler"])),
    ("steps_per_rev", None),
    ("rtol", None),
    ("atol", None),
];
const NEWTON: &[Key] = &[
    ("max_iterations", None),
    ("tolerance", None),
    ("perturbation", None),
    (
        "stability_jacobian",
        Some(&["central", "forward", "backward"]),
    ),
    ("central_perturbation", None),
];
const DUFFING: &[Key] = &[
    ("blades", None),
    ("omega", None),
    ("damping", None),
    ("modulation", None),
    ("cubic", None),
    ("forcing", None),
    ("coupling", None),
    ("ring", None),
    ("lag", None),
];
const SYMMETRY: &[Key] = &[("blades", None), ("states_per_blade", None)];

/// Numbers: mostly plausible, sometimes hostile, sometimes of the wrong type.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (0i64..8).prop_map(|v| v.to_string()),
        6 => (0.0f64..1.5).prop_map(|v| format!("{v:?}")),
        2 => (-3.0f64..3.0).prop_map(|v| format!("{v:?}")),
        3 => prop::sample::select(vec![
            "1e300", "-1e300", "nan", "inf", "-inf", "-0.0", "5e-324", "1e-12", "360", "720",
            "1000000", "9223372036854775807", "-9223372036854775808", "65", "41", "201",
            "1e-300", "0.00375", "1.15", "6.28",
        ]).prop_map(String::from),
        1 => Just("\"3\"".to_string()),
        1 => Just("[1.0]".to_string()),
    ]
}

fn key_value(keys: &'static [Key]) -> impl Strategy<Value = String> {
    (
        0..keys.len(),
        number(),
        0usize..8,
        prop::bool::weighted(0.05),
    )
        .prop_map(move |(k, num, c, wrong)| {
            let (name, choices) = keys[k];
            let name = if wrong { "misspelt" } else { name };
            match choices {
                None => format!("{name} = {num}\n"),
                Some(ch) => format!("{name} = \"{}\"\n", ch[c % ch.len()]),
            }
        })
}

fn table(name: &'static str, keys: &'static [Key]) -> impl Strategy<Value = String> {
    prop::collection::vec(key_value(keys), 0..5)
        .prop_map(move |kv| format!("[{name}]\n{}", kv.concat()))
}

/// An n × n matrix literal, sometimes ragged or with hostile entries.
fn matrix(n: usize) -> impl Strategy<Value = String> {
    (
        prop::collection::vec(prop::collection::vec(number(), n..=n), n..=n),
        prop::bool::weighted(0.1),
    )
        .prop_map(|(rows, ragged)| {
            let mut r: Vec<String> = rows.iter().map(|r| format!("[{}]", r.join(", "))).collect();
            if ragged {
                r.push("[1.0]".into());
            }
            format!("[{}]", r.join(", "))
        })
}

fn common() -> impl Strategy<Value = String> {
    (
        prop::option::weighted(0.3, table("integration", INTEGRATION)),
        prop::option::weighted(0.2, table("newton", NEWTON)),
        prop::option::weighted(
            0.1,
            (0usize..4).prop_map(|k| {
                [
                    "name = \"ok\"\n",
                    "name = \"\"\n",
                    "name = 5\n",
                    "nonsense = 1\n",
                ][k]
                    .to_string()
            }),
        ),
    )
        .prop_map(|(i, n, top)| {
            (
                top.unwrap_or_default(),
                i.unwrap_or_default() + &n.unwrap_or_default(),
            )
        })
        .prop_map(|(top, tail)| format!("{top}\u{0}{tail}"))
}

fn rotor_doc() -> impl Strategy<Value = String> {
    (
        prop::option::weighted(0.9, table("rotor", ROTOR)),
        prop::option::weighted(0.9, table("flight", FLIGHT)),
        prop::option::weighted(0.9, table("blade", BLADE)),
        prop::option::weighted(0.2, table("trim", TRIM)),
        prop::bool::weighted(0.2),
        common(),
    )
        .prop_map(|(r, f, b, t, baseline, c)| {
            let (top, tail) = c.split_once('\u{0}').unwrap();
            let defaults = if baseline {
                "defaults = \"paper-baseline\"\n"
            } else {
                ""
            };
            let body = [r, f, b, t].into_iter().flatten().collect::<String>();
            format!("kind = \"rotor\"\n{defaults}{top}{body}{tail}")
        })
}

fn duffing_doc() -> impl Strategy<Value = String> {
    (
        prop::option::weighted(0.9, table("duffing", DUFFING)),
        common(),
    )
        .prop_map(|(d, c)| {
            let (top, tail) = c.split_once('\u{0}').unwrap();
            format!("kind = \"duffing\"\n{top}{}{tail}", d.unwrap_or_default())
        })
}

fn linear_doc() -> impl Strategy<Value = String> {
    (1usize..4)
        .prop_flat_map(|n| {
            (
                Just(n),
                matrix(n),
                prop::option::weighted(0.3, matrix(n)),
                prop::option::weighted(0.3, table("symmetry", SYMMETRY)),
                prop::option::weighted(0.3, prop::collection::vec(number(), n..=n)),
                prop::bool::weighted(0.1),
                common(),
            )
        })
        .prop_map(|(n, a0, h, sym, g0, wrong_n, c)| {
            let (top, tail) = c.split_once('\u{0}').unwrap();
            let states = if wrong_n { n + 1 } else { n };
            let mut d = format!("kind = \"linear\"\nstates = {states}\n{top}");
            if let Some(s) = sym {
                d += &s;
            }
            d += &format!("[matrix]\na0 = {a0}\n");
            if let Some(h) = h {
                d += &format!("[[matrix.harmonic]]\nk = 1\ncos = {h}\n");
            }
            if let Some(g) = g0 {
                d += &format!("[forcing]\ng0 = [{}]\n", g.join(", "));
            }
            d + tail
        })
}

fn document() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => rotor_doc(),
        2 => duffing_doc(),
        3 => linear_doc(),
        1 => prop::sample::select(vec!["", "kind = 3\n", "kind = \"rotorcraft\"\n", "[rotor]\n"])
            .prop_map(String::from),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn no_case_text_panics_and_every_error_is_located(doc in document()) {
        let r = std::panic::catch_unwind(|| parse_case(&doc, "fuzz.toml"));
        prop_assert!(r.is_ok(), "parse_case panicked on:\n{doc}");
        if let Err(e) = r.unwrap() {
            let m = e.to_string();
            prop_assert!(m.starts_with("fuzz.toml: "), "{m}");
            prop_assert!(m.contains("key `") || m.contains("line "), "unlocated: {m}\n{doc}");
            prop_assert!(!m.contains("i128") && !m.contains("StepTooSmall"), "Rust words: {m}");
        }
    }
}

/// The generator reaches deep into the parser: some documents are valid cases, and the
/// refusals come from many different keys (not just a missing `kind`).
#[test]
fn the_generator_covers_valid_cases_and_many_keys() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = document();
    let (mut ok, mut keys) = (0, std::collections::BTreeSet::new());
    for _ in 0..3000 {
        let doc = strategy.new_tree(&mut runner).unwrap().current();
        match parse_case(&doc, "fuzz.toml") {
            Ok(_) => ok += 1,
            Err(e) => {
                let m = e.to_string();
                if let Some(k) = m.split("key `").nth(1).and_then(|r| r.split('`').next()) {
                    keys.insert(k.to_string());
                }
            }
        }
    }
    eprintln!(
        "{ok} valid of 3000; refusals named {} keys: {keys:?}",
        keys.len()
    );
    assert!(ok >= 30, "only {ok} valid documents");
    assert!(keys.len() >= 25, "refusals named only {} keys", keys.len());
}
