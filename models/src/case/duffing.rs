//! `kind = "duffing"`: TOML → [`DuffingRing::try_new`].

use super::{Case, CaseError, CaseSystem, Ctx, IntegrationToml, NewtonToml};
use crate::duffing::{DuffingParams, DuffingRing};
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DuffingCaseToml {
    #[allow(dead_code)]
    kind: String,
    name: Option<String>,
    duffing: Option<DuffingToml>,
    integration: Option<IntegrationToml>,
    newton: Option<NewtonToml>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DuffingToml {
    blades: Option<i64>,
    omega: Option<f64>,
    damping: Option<f64>,
    modulation: Option<f64>,
    cubic: Option<f64>,
    forcing: Option<f64>,
    coupling: Option<f64>,
    ring: Option<f64>,
    lag: Option<f64>,
    targets: Option<Vec<f64>>,
}

pub(super) fn parse_duffing(cx: &Ctx, text: &str) -> Result<Case, CaseError> {
    let t: DuffingCaseToml = toml::from_str(text).map_err(|e| cx.toml_err(e))?;
    let mut p = DuffingParams::default();
    if let Some(d) = t.duffing {
        if let Some(b) = d.blades {
            if !(1..=1000).contains(&b) {
                return Err(cx.err("duffing.blades", format!("expected Q ≥ 1, found {b}")));
            }
            p.blades = b as usize;
        }
        let set = |slot: &mut f64, v: Option<f64>| *slot = v.unwrap_or(*slot);
        set(&mut p.omega, d.omega);
        set(&mut p.damping, d.damping);
        set(&mut p.modulation, d.modulation);
        set(&mut p.cubic, d.cubic);
        set(&mut p.forcing, d.forcing);
        set(&mut p.coupling, d.coupling);
        set(&mut p.ring, d.ring);
        set(&mut p.lag, d.lag);
        if let Some(v) = d.targets {
            if v.len() != 2 {
                return Err(cx.err(
                    "duffing.targets",
                    format!(
                        "expected 2 numbers (mean, sine harmonic), found {}",
                        v.len()
                    ),
                ));
            }
            p.targets = [v[0], v[1]];
        }
    }
    let q = p.blades;
    Ok(Case {
        name: cx.name(t.name, "duffing")?,
        integration: cx.integration(t.integration, q, super::CaseKind::Duffing)?,
        newton: cx.newton(t.newton)?,
        system: CaseSystem::Duffing(DuffingRing::try_new(p).map_err(|e| cx.param(e))?),
    })
}
