//! `kind = "linear"`: TOML → [`LinearSystem::try_new`].

use super::{Case, CaseError, CaseSystem, Ctx, IntegrationToml, NewtonToml};
use crate::models::linear::{Harmonic, LinearSystem};
use crate::permutation::BladeShift;
use faer::Mat;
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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SymmetryToml {
    blades: i64,
    states_per_blade: i64,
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
    k: i64,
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
    k: i64,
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
        Some(s) => {
            if !(1..=1000).contains(&s.blades) {
                return Err(cx.err(
                    "symmetry.blades",
                    format!("expected Q ≥ 1, found {}", s.blades),
                ));
            }
            if s.states_per_blade < 0 || (s.blades * s.states_per_blade) as usize > n {
                return Err(cx.err(
                    "symmetry.states_per_blade",
                    format!(
                        "expected blades × states_per_blade ≤ states ({n}), found {} × {}",
                        s.blades, s.states_per_blade
                    ),
                ));
            }
            BladeShift::new(s.blades as usize, s.states_per_blade as usize, n)
        }
    };
    let a0 = cx.matrix("matrix.a0", &t.matrix.a0, n)?;
    let mut harmonics = Vec::new();
    for (i, h) in t.matrix.harmonic.iter().enumerate() {
        let key = format!("matrix.harmonic[{i}]");
        let k = cx.harmonic_k(&format!("{key}.k"), h.k)?;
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
            let k = cx.harmonic_k(&format!("{key}.k"), h.k)?;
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
    let q = shift.blades();
    let sys = LinearSystem::try_new(name.clone(), a0, harmonics, g0, forcing, shift)
        .map_err(|e| cx.param(e))?;
    Ok(Case {
        name,
        kind: "linear",
        integration: cx.integration(t.integration, q, "linear")?,
        newton: cx.newton(t.newton)?,
        system: CaseSystem::Linear(sys),
    })
}
