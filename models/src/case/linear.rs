//! `kind = "linear"`: TOML → [`LinearSystem::try_new`].

use super::{Case, CaseError, CaseSystem, Ctx, IntegrationToml, NewtonToml};
use crate::linear::{Harmonic, LinearSystem};
use faer::Mat;
use floquet_shared::permutation::{BladeShift, Ratio};
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LinearToml {
    #[allow(dead_code)]
    kind: String,
    name: Option<String>,
    states: i64,
    symmetry: Option<SymmetryToml>,
    matrix: MatrixToml,
    forcing: Option<ForcingToml>,
    integration: Option<IntegrationToml>,
    newton: Option<NewtonToml>,
}

/// `[symmetry]`: one rotor (`blades`, `states_per_blade`) or several (`[[symmetry.rotor]]`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SymmetryToml {
    blades: Option<i64>,
    states_per_blade: Option<i64>,
    rotor: Option<Vec<RotorToml>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotorToml {
    blades: i64,
    states_per_blade: i64,
    speed: Option<RatioToml>,
}

/// A whole number, or a fraction written "p/q".
#[derive(Deserialize)]
#[serde(untagged)]
enum RatioToml {
    Int(i64),
    Text(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MatrixToml {
    a0: Vec<Vec<f64>>,
    #[serde(default)]
    harmonic: Vec<MatrixHarmonicToml>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MatrixHarmonicToml {
    k: RatioToml,
    cos: Option<Vec<Vec<f64>>>,
    sin: Option<Vec<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ForcingToml {
    g0: Option<Vec<f64>>,
    #[serde(default)]
    harmonic: Vec<ForcingHarmonicToml>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ForcingHarmonicToml {
    k: RatioToml,
    cos: Option<Vec<f64>>,
    sin: Option<Vec<f64>>,
}

pub(super) fn parse_linear(cx: &Ctx, text: &str) -> Result<Case, CaseError> {
    let t: LinearToml = toml::from_str(text).map_err(|e| cx.toml_err(e))?;
    if !(1..=100_000).contains(&t.states) {
        return Err(cx.err(
            "states",
            format!("expected a whole number ≥ 1, found {}", t.states),
        ));
    }
    let n = t.states as usize;
    let shift = match &t.symmetry {
        None => BladeShift::identity(n),
        Some(s) => symmetry(cx, s, n)?,
    };
    let a0 = cx.matrix("matrix.a0", &t.matrix.a0, n)?;
    let mut harmonics = Vec::new();
    for (i, h) in t.matrix.harmonic.iter().enumerate() {
        let key = format!("matrix.harmonic[{i}]");
        let k = ratio(cx, &format!("{key}.k"), &h.k)?;
        if h.cos.is_none() && h.sin.is_none() {
            return Err(cx.err(
                key,
                "has neither `cos` nor `sin`; expected at least one (a missing one is zero)",
            ));
        }
        let zero = || Mat::<f64>::zeros(n, n);
        let cos = match &h.cos {
            Some(m) => cx.matrix(&format!("{key}.cos"), m, n)?,
            None => zero(),
        };
        let sin = match &h.sin {
            Some(m) => cx.matrix(&format!("{key}.sin"), m, n)?,
            None => zero(),
        };
        harmonics.push(Harmonic { k, cos, sin });
    }
    let mut g0 = vec![0.0; n];
    let mut forcing = Vec::new();
    if let Some(f) = &t.forcing {
        if let Some(g) = &f.g0 {
            g0 = g.clone();
        }
        for (i, h) in f.harmonic.iter().enumerate() {
            let key = format!("forcing.harmonic[{i}]");
            let k = ratio(cx, &format!("{key}.k"), &h.k)?;
            if h.cos.is_none() && h.sin.is_none() {
                return Err(cx.err(
                    key,
                    "has neither `cos` nor `sin`; expected at least one (a missing one is zero)",
                ));
            }
            let cos = match &h.cos {
                Some(v) => v.clone(),
                None => vec![0.0; n],
            };
            let sin = match &h.sin {
                Some(v) => v.clone(),
                None => vec![0.0; n],
            };
            forcing.push((k, cos, sin));
        }
    }
    let name = cx.name(t.name.clone(), "linear")?;
    let q = shift.step_multiple();
    let sys = LinearSystem::try_new(name.clone(), a0, harmonics, g0, forcing, shift)
        .map_err(|e| cx.param(e))?;
    Ok(Case {
        name,
        integration: cx.integration(t.integration, q, super::CaseKind::Linear)?,
        newton: cx.newton(t.newton)?,
        system: CaseSystem::Linear(sys),
    })
}

/// A harmonic number or a speed: a whole number, or "p/q" (0 < |value| ≤ 10000, q ≤ 1000).
fn ratio(cx: &Ctx, key: &str, v: &RatioToml) -> Result<Ratio, CaseError> {
    let r = match v {
        RatioToml::Int(i) => Some(Ratio::int(*i)),
        RatioToml::Text(s) => Ratio::parse(s),
    };
    let shown = match v {
        RatioToml::Int(i) => i.to_string(),
        RatioToml::Text(s) => format!("\"{s}\""),
    };
    match r {
        Some(r) if r.num != 0 && r.value().abs() <= 10_000.0 && r.den <= 1000 => Ok(r),
        _ => Err(cx.err(
            key,
            format!("expected a nonzero whole number or a fraction \"p/q\" (|p/q| ≤ 10000, q ≤ 1000), found {shown}"),
        )),
    }
}

/// The `[symmetry]` section: the one-rotor form or `[[symmetry.rotor]]` tables.
fn symmetry(cx: &Ctx, s: &SymmetryToml, n: usize) -> Result<BladeShift, CaseError> {
    let mut rotors = Vec::new();
    match (&s.rotor, s.blades, s.states_per_blade) {
        (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
            return Err(cx.err(
                "symmetry",
                "give either `blades` and `states_per_blade` (one rotor) or `[[symmetry.rotor]]` tables, not both",
            ))
        }
        (Some(list), None, None) => {
            if list.is_empty() || list.len() > 16 {
                return Err(cx.err("symmetry.rotor", "expected 1 to 16 rotors"));
            }
            for (i, r) in list.iter().enumerate() {
                let key = format!("symmetry.rotor[{i}]");
                if !(1..=1000).contains(&r.blades) {
                    return Err(cx.err(
                        format!("{key}.blades"),
                        format!("expected Q ≥ 1, found {}", r.blades),
                    ));
                }
                if !(1..=100_000).contains(&r.states_per_blade) {
                    return Err(cx.err(
                        format!("{key}.states_per_blade"),
                        format!(
                            "expected a whole number ≥ 1 (a blade has states), found {}",
                            r.states_per_blade
                        ),
                    ));
                }
                let speed = match &r.speed {
                    None => Ratio::int(1),
                    Some(v) => ratio(cx, &format!("{key}.speed"), v)?,
                };
                rotors.push((r.blades as usize, r.states_per_blade as usize, speed));
            }
        }
        (None, Some(b), Some(nb)) => {
            if !(1..=1000).contains(&b) {
                return Err(cx.err("symmetry.blades", format!("expected Q ≥ 1, found {b}")));
            }
            if nb < 1 || (b * nb) as usize > n {
                return Err(cx.err(
                    "symmetry.states_per_blade",
                    format!(
                        "expected 1 ≤ states_per_blade and blades × states_per_blade ≤ states \
                         ({n}), found {b} × {nb}"
                    ),
                ));
            }
            rotors.push((b as usize, nb as usize, Ratio::int(1)));
        }
        (None, None, _) => {
            return Err(cx.err(
                "symmetry.blades",
                "missing; give `blades` and `states_per_blade`, or `[[symmetry.rotor]]` tables",
            ))
        }
        (None, Some(_), None) => {
            return Err(cx.err("symmetry.states_per_blade", "missing (with `blades`)"))
        }
    }
    BladeShift::rotors(&rotors, n).map_err(|e| cx.err("symmetry", e.to_string()))
}
