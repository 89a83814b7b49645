//! Built-in cases: every TOML file under `cases/`, compiled in so that `floquet analyze
//! NAME` works from any directory, each with one line of what it is (`floquet cases`).
//! A test (`every_shipped_case_is_built_in`) keeps this list and `cases/` the same.

pub struct Builtin {
    pub name: &'static str,
    pub summary: &'static str,
    pub text: &'static str,
}

/// What `floquet analyze` runs without a case: the paper's smallest rotor model (M = 94).
pub const DEFAULT_CASE: &str = "paper-q3-e5-h1";

/// In the order `floquet cases` lists them: the paper's rotors, the validation cases, the
/// elastic blades, the body, several rotors, then the test systems.
pub const BUILTINS: &[Builtin] = &[
    Builtin {
        name: "paper-q3-e5-h1",
        summary: "the paper's smallest rotor model (M = 94): rigid flap-lag, ONERA stall, Peters-He wake, propulsive trim (the default)",
        text: include_str!("../../cases/paper-q3-e5-h1.toml"),
    },
    Builtin {
        name: "paper-q3-e6-h0",
        summary: "the paper's Table 1 order 107 with ONERA elements and one wake state",
        text: include_str!("../../cases/paper-q3-e6-h0.toml"),
    },
    Builtin {
        name: "paper-q3-qs-h12",
        summary: "the paper's Table 1 order 107 read as quasi-steady blades with Mh = 12",
        text: include_str!("../../cases/paper-q3-qs-h12.toml"),
    },
    Builtin {
        name: "paper-q3-qs-h14",
        summary: "the paper's Table 1 order 136: quasi-steady blades, Mh = 14",
        text: include_str!("../../cases/paper-q3-qs-h14.toml"),
    },
    Builtin {
        name: "paper-q3-e10-h1",
        summary: "the paper's rotor with 10 ONERA elements",
        text: include_str!("../../cases/paper-q3-e10-h1.toml"),
    },
    Builtin {
        name: "paper-q3-e16-h2",
        summary: "the paper's rotor with 16 ONERA elements, Mh = 2",
        text: include_str!("../../cases/paper-q3-e16-h2.toml"),
    },
    Builtin {
        name: "paper-q4-e11-h15",
        summary: "four blades, 11 ONERA elements, Mh = 15",
        text: include_str!("../../cases/paper-q4-e11-h15.toml"),
    },
    Builtin {
        name: "paper-q4-e10-h19",
        summary: "the paper's largest rigid-blade model (M = 430)",
        text: include_str!("../../cases/paper-q4-e10-h19.toml"),
    },
    Builtin {
        name: "hover-flap",
        summary: "validation: hover flapping, closed-form exponents -0.3125 ± 1.106727i",
        text: include_str!("../../cases/hover-flap.toml"),
    },
    Builtin {
        name: "flap-classical-mu03",
        summary: "validation: the textbook forward-flight flapping equation at mu = 0.3",
        text: include_str!("../../cases/flap-classical-mu03.toml"),
    },
    Builtin {
        name: "elastic-q3-e5",
        summary: "elastic flap-lag-torsion blades, quasi-steady, soft-inplane, mu = 0.3",
        text: include_str!("../../cases/elastic-q3-e5.toml"),
    },
    Builtin {
        name: "elastic-soft-hover",
        summary: "elastic soft-inplane rotor in hover, ONERA stall, Peters-He",
        text: include_str!("../../cases/elastic-soft-hover.toml"),
    },
    Builtin {
        name: "elastic-q3-e8-h2",
        summary: "elastic soft-inplane rotor at mu = 0.3, ONERA, Peters-He Mh = 2",
        text: include_str!("../../cases/elastic-q3-e8-h2.toml"),
    },
    Builtin {
        name: "elastic-stiff-q4-e10-h4",
        summary: "elastic stiff-inplane rotor at mu = 0.3, ONERA, Peters-He Mh = 4",
        text: include_str!("../../cases/elastic-stiff-q4-e10-h4.toml"),
    },
    Builtin {
        name: "elastic-q4-e12-h19",
        summary: "the largest shipped model: elastic blades, ONERA, Mh = 19 (M = 534)",
        text: include_str!("../../cases/elastic-q4-e12-h19.toml"),
    },
    Builtin {
        name: "elastic-q4-e85-h19",
        summary: "M = 1994: elastic blades with 85 ONERA elements, Mh = 19 (the Krylov paths)",
        text: include_str!("../../cases/elastic-q4-e85-h19.toml"),
    },
    Builtin {
        name: "elastic-q9-e30-h19",
        summary: "M = 1744: nine elastic blades, 180 multipliers near the unit circle (Krylov-Schur)",
        text: include_str!("../../cases/elastic-q9-e30-h19.toml"),
    },
    Builtin {
        name: "elastic-q9-e200-h19",
        summary: "M = 9394: nine elastic blades of 200 ONERA elements (Newton-Krylov and Krylov-Schur)",
        text: include_str!("../../cases/elastic-q9-e200-h19.toml"),
    },
    Builtin {
        name: "ground-resonance-q4",
        summary: "ground resonance: articulated rotor with lag dampers on a soft support, vacuum",
        text: include_str!("../../cases/ground-resonance-q4.toml"),
    },
    Builtin {
        name: "ground-resonance-one-damper",
        summary: "ground resonance with one lag damper off (dissimilar blades, classical theory)",
        text: include_str!("../../cases/ground-resonance-one-damper.toml"),
    },
    Builtin {
        name: "air-resonance-hover",
        summary: "air resonance: soft-inplane elastic rotor on a body free in roll and pitch",
        text: include_str!("../../cases/air-resonance-hover.toml"),
    },
    Builtin {
        name: "main-and-tail-rotor",
        summary: "a helicopter: main rotor and tail rotor at 9/2 its speed on a free body",
        text: include_str!("../../cases/main-and-tail-rotor.toml"),
    },
    Builtin {
        name: "tandem",
        summary: "a tandem rotorcraft: two counter-rotating rotors on a free body",
        text: include_str!("../../cases/tandem.toml"),
    },
    Builtin {
        name: "coaxial",
        summary: "a coaxial rotorcraft: two counter-rotating ONERA + Peters-He rotors with interference",
        text: include_str!("../../cases/coaxial.toml"),
    },
    Builtin {
        name: "rotor-pair-k6",
        summary: "two rotors at speeds 1 and -3/2: K = 6, more than either blade count",
        text: include_str!("../../cases/rotor-pair-k6.toml"),
    },
    Builtin {
        name: "main-and-tail",
        summary: "linear: a main rotor (Q = 4) and a tail rotor (Q = 2) at 5 times its speed",
        text: include_str!("../../cases/main-and-tail.toml"),
    },
    Builtin {
        name: "duffing-ring",
        summary: "nonlinear: 3 Duffing oscillators ring-coupled through a shared state, 2 controls",
        text: include_str!("../../cases/duffing-ring.toml"),
    },
    Builtin {
        name: "duffing-ring-q4",
        summary: "nonlinear: the same with 4 blades",
        text: include_str!("../../cases/duffing-ring-q4.toml"),
    },
    Builtin {
        name: "hill-ring-q3",
        summary: "linear: 3 Hill oscillators with a shared lag state (symmetric, forced)",
        text: include_str!("../../cases/hill-ring-q3.toml"),
    },
    Builtin {
        name: "mathieu",
        summary: "linear: damped, forced Mathieu equation (no symmetry)",
        text: include_str!("../../cases/mathieu.toml"),
    },
];

pub fn find(name: &str) -> Option<&'static Builtin> {
    BUILTINS.iter().find(|b| b.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_case_is_built_in() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases");
        let mut files: Vec<String> = std::fs::read_dir(dir)
            .expect("cases/")
            .filter_map(|e| {
                let name = e.ok()?.file_name().into_string().ok()?;
                name.strip_suffix(".toml").map(String::from)
            })
            .collect();
        files.sort();
        let mut names: Vec<String> = BUILTINS.iter().map(|b| b.name.to_string()).collect();
        names.sort();
        assert_eq!(files, names, "cases/*.toml and the built-in list differ");
        for b in BUILTINS {
            let declared = b
                .text
                .lines()
                .find_map(|l| l.strip_prefix("name = "))
                .map(|n| n.trim().trim_matches('"'));
            assert_eq!(declared, Some(b.name), "{}: its `name` key", b.name);
        }
        assert!(find(DEFAULT_CASE).is_some());
    }
}
