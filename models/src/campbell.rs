//! A rotor case at another rotor speed with its dimensional quantities held fixed: what a
//! Campbell diagram sweeps (`floquet campbell`, docs/campbell.md).
//!
//! A case's numbers are nondimensional in its own rotor speed Ω (per rev, per ΩR, per
//! I_b Ω², …). At Ω' = f Ω with the rotor's springs, dampers, stiffnesses, support, flight
//! speed and weight unchanged, each key becomes:
//!
//! | key | law | why |
//! |---|---|---|
//! | `blade.flap_frequency` P_β | P'² = 1 + ε_S + k_β/f² | k_β = K_β/(I_b Ω²) = P² − 1 − ε_S (rotor-model §3) |
//! | `blade.lag_frequency` ω_ζ | ω'² = ε_S + k_ζ/f² | k_ζ = K_ζ/(I_b Ω²) = ω² − ε_S |
//! | `blade.flap_damping`, `blade.lag_damping` | η/f | η = C/(I_b Ω) |
//! | the same four in `[[blade_override]]` | as above | |
//! | `elastic.flap_stiffness`, `lag_stiffness`, `torsion_stiffness` | EI/f² | EI/(m Ω² R⁴) |
//! | `flight.advance_ratio` | μ/f | V/(ΩR) at a fixed flight speed V |
//! | `flight.weight_coefficient` (and a thrust trim's `flight.thrust_coefficient`) | C/f² | W/(ρπR²(ΩR)²) at a fixed weight (thrust) |
//! | `rotor.frozen_inflow` | λ/f | v_i/(ΩR) at a fixed induced velocity |
//! | `body.*.frequency` | ω/f | √(K/M)/Ω |
//!
//! Held as they are: the Lock number, solidity, lift slope, profile drag, twist and
//! every other geometric or aerodynamic ratio (none depends on Ω), `flight.flat_plate_area`
//! (f/(πR²)), `body.*.damping` (a ratio C/(2√(KM)), fixed with C, K, M), `elastic.modal_damping`
//! (a ratio on a stiffness with a centrifugal part: an approximation, docs/campbell.md), the body's
//! masses and inertias, fixed controls (angles), and the inflow and stall models (their
//! time constants are in the rotor's own nondimensional time per semichord or per
//! revolution, which the model forms itself).

use crate::case::{Case, CaseSystem};
use crate::rotor::{BladeModel, TrimMode};
use crate::sweep::{with_key, KeyValue};

/// How a key changes with the speed ratio f: what [`at_speed`] writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// x' = x / f^k.
    Inverse(i32),
    /// A rotating root-spring frequency: x'² = c + (x² − c)/f², c the centrifugal part.
    Spring { centrifugal: f64 },
}

impl Law {
    pub fn apply(self, x: f64, f: f64) -> f64 {
        match self {
            Law::Inverse(k) => x / f.powi(k),
            Law::Spring { centrifugal } => (centrifugal + (x * x - centrifugal) / (f * f)).sqrt(),
        }
    }
}

/// Every key of `case` that changes with the rotor speed, its value in the case (defaults
/// included) and its law. A rotorcraft and the test systems are refused with the reason.
pub fn speed_keys(case: &Case) -> Result<Vec<(String, f64, Law)>, String> {
    let r = match &case.system {
        CaseSystem::Rotor(r) => r,
        CaseSystem::Rotorcraft(_) => {
            return Err(
                "a rotorcraft case: its rotors' speeds are fixed ratios of one another, \
                        and the per-rotor scaling is not implemented yet; sweep one rotor's \
                        key instead (`floquet sweep --set 'rotors[N].KEY=…'`)"
                    .into(),
            )
        }
        _ => {
            return Err(format!(
                "a {} case has no rotor speed: its keys are not scaled by one (sweep a key \
                 instead)",
                case.kind().name()
            ))
        }
    };
    let p = r.params();
    let eps = 1.5 * p.hinge_offset / (1.0 - p.hinge_offset);
    let mut v: Vec<(String, f64, Law)> = Vec::new();
    let mut push = |k: &str, x: f64, law: Law| v.push((k.to_string(), x, law));
    let flap = Law::Spring {
        centrifugal: 1.0 + eps,
    };
    let lag = Law::Spring { centrifugal: eps };
    match p.blade_model {
        BladeModel::Flap | BladeModel::FlapLag => {
            push("blade.flap_frequency", p.flap_frequency, flap);
            push("blade.flap_damping", p.flap_damping, Law::Inverse(1));
            if p.blade_model == BladeModel::FlapLag {
                push("blade.lag_frequency", p.lag_frequency, lag);
                push("blade.lag_damping", p.lag_damping, Law::Inverse(1));
            }
            for (i, o) in p.blade_overrides.iter().enumerate() {
                let at = |k: &str| format!("blade_override[{}].{k}", i + 1);
                let entries = [
                    ("flap_frequency", o.flap_frequency, flap),
                    ("lag_frequency", o.lag_frequency, lag),
                    ("flap_damping", o.flap_damping, Law::Inverse(1)),
                    ("lag_damping", o.lag_damping, Law::Inverse(1)),
                ];
                for (k, x, law) in entries {
                    if let Some(x) = x {
                        push(&at(k), x, law);
                    }
                }
            }
        }
        BladeModel::Elastic => {
            let e = &p.elastic;
            push("elastic.flap_stiffness", e.flap_stiffness, Law::Inverse(2));
            push("elastic.lag_stiffness", e.lag_stiffness, Law::Inverse(2));
            push(
                "elastic.torsion_stiffness",
                e.torsion_stiffness,
                Law::Inverse(2),
            );
        }
    }
    push("flight.advance_ratio", p.advance_ratio, Law::Inverse(1));
    push(
        "flight.weight_coefficient",
        p.weight_coefficient,
        Law::Inverse(2),
    );
    if let TrimMode::Thrust { target, .. } = p.trim_mode {
        push("flight.thrust_coefficient", target, Law::Inverse(2));
    }
    if let Some(l) = p.frozen_inflow {
        push("rotor.frozen_inflow", l, Law::Inverse(1));
    }
    if let Some(b) = &p.body {
        for d in &b.dofs {
            push(
                &format!("body.{}.frequency", d.axis.name()),
                d.frequency,
                Law::Inverse(1),
            );
        }
    }
    Ok(v)
}

/// The case text at the speed ratio `f` = Ω'/Ω: every key of [`speed_keys`] rewritten.
pub fn at_speed(text: &str, keys: &[(String, f64, Law)], f: f64) -> Result<String, String> {
    if !(f.is_finite() && f > 0.0) {
        return Err(format!("speed ratio {f}: expected a positive number"));
    }
    let mut t = text.to_string();
    for (k, x, law) in keys {
        let y = law.apply(*x, f);
        if !y.is_finite() {
            return Err(format!("{k} = {x} has no value at {f} times the speed"));
        }
        t = with_key(&t, k, KeyValue::Float(y)).map_err(|m| format!("{k}: {m}"))?;
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::parse_case;

    /// The spring law against the dimensional springs it holds: K/(I_b Ω'²) at Ω' = fΩ.
    #[test]
    fn the_root_springs_and_dampers_stay_dimensional() {
        let text = "kind = \"rotor\"\nname = \"t\"\n[rotor]\nblades = 3\nhinge_offset = 0.05\n\
                    blade_model = \"flap-lag\"\n[blade]\nflap_frequency = 1.12\n\
                    lag_frequency = 0.7\nlag_damping = 0.02\n[flight]\nadvance_ratio = 0.3\n";
        let case = parse_case(text, "t").unwrap();
        let keys = speed_keys(&case).unwrap();
        let eps = 1.5 * 0.05 / 0.95;
        let f = 0.8;
        let t = at_speed(text, &keys, f).unwrap();
        let p = match parse_case(&t, "t").unwrap().system {
            CaseSystem::Rotor(r) => r.params().clone(),
            _ => unreachable!(),
        };
        // K_β/(I_b Ω_ref²) = 1.12² − 1 − ε; at fΩ_ref it is that / f².
        let kb = (1.12f64 * 1.12 - 1.0 - eps) / (f * f);
        assert!((p.flap_frequency.powi(2) - (1.0 + eps + kb)).abs() < 1e-14);
        let kz = (0.7f64 * 0.7 - eps) / (f * f);
        assert!((p.lag_frequency.powi(2) - (eps + kz)).abs() < 1e-14);
        assert!((p.lag_damping - 0.02 / f).abs() < 1e-16);
        assert!((p.advance_ratio - 0.3 / f).abs() < 1e-16);
        assert!((p.weight_coefficient - 0.00375 / (f * f)).abs() < 1e-16);
        // Speed 1 is the case itself.
        let same = at_speed(text, &keys, 1.0).unwrap();
        let q = match parse_case(&same, "t").unwrap().system {
            CaseSystem::Rotor(r) => r.params().clone(),
            _ => unreachable!(),
        };
        assert!((q.flap_frequency - 1.12).abs() < 1e-15);
        assert!(at_speed(text, &keys, 0.0).is_err());
    }

    #[test]
    fn rotorcraft_and_test_systems_are_refused() {
        let lin = parse_case(include_str!("../../cases/mathieu.toml"), "m").unwrap();
        assert!(speed_keys(&lin).unwrap_err().contains("no rotor speed"));
        let craft = parse_case(include_str!("../../cases/tandem.toml"), "t").unwrap();
        assert!(speed_keys(&craft).unwrap_err().contains("rotorcraft"));
    }
}
