//! Built-in cases: the TOML files under `cases/`, compiled in so that `floquet analyze
//! NAME` works from any directory.

pub struct Builtin {
    pub name: &'static str,
    pub summary: &'static str,
    pub text: &'static str,
}

pub const DEFAULT_CASE: &str = "duffing-ring";

pub const BUILTINS: &[Builtin] = &[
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
