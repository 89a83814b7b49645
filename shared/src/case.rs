//! Case files (TOML) → systems and settings. The serde schema types here are the
//! file boundary and stay private; models are built from validated values.
//!
//! Every error names the origin (file), the key and what was expected.

use crate::integrate::{IntegrationConfig, Method};
use crate::models::check;
use crate::models::duffing::{DuffingParams, DuffingRing};
use crate::models::linear::{Harmonic, LinearSystem};
use crate::models::rotor::{
    Aerodynamics, BladeModel, Inflow, Kinematics, MeanInflow, Rotor, RotorParams, Stations,
    TrimForm,
};
use crate::permutation::BladeShift;
use crate::shooting::{NewtonConfig, StabilityJacobian};
use crate::system::PeriodicSystem;
use faer::Mat;
use serde::Deserialize;

/// A bad case: where, which key, what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseError {
    pub origin: String,
    pub key: Option<String>,
    pub message: String,
}

impl std::fmt::Display for CaseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.key {
            Some(k) => write!(f, "{}: key `{}`: {}", self.origin, k, self.message),
            None => write!(f, "{}: {}", self.origin, self.message),
        }
    }
}

impl std::error::Error for CaseError {}

/// The system a case describes (one per run: the size difference does not matter).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum CaseSystem {
    Linear(LinearSystem),
    Duffing(DuffingRing),
    Rotor(Rotor),
}

/// A validated case.
#[derive(Clone, Debug)]
pub struct Case {
    pub name: String,
    pub kind: &'static str,
    pub system: CaseSystem,
    pub integration: IntegrationConfig,
    pub newton: NewtonConfig,
}

/// Runs `$body` with `$s` bound to the case's concrete system (generic code is
/// monomorphized per system type).
#[macro_export]
macro_rules! with_system {
    ($case:expr, $s:ident => $body:expr) => {
        match &$case.system {
            $crate::case::CaseSystem::Linear($s) => $body,
            $crate::case::CaseSystem::Duffing($s) => $body,
            $crate::case::CaseSystem::Rotor($s) => $body,
        }
    };
}

impl Case {
    pub fn symmetry(&self) -> &BladeShift {
        with_system!(self, s => s.symmetry())
    }

    pub fn blades(&self) -> usize {
        self.symmetry().blades()
    }

    pub fn states(&self) -> usize {
        with_system!(self, s => s.states())
    }

    pub fn controls(&self) -> usize {
        with_system!(self, s => s.controls())
    }

    /// The coordinator's memory for this case, estimated from its order before anything
    /// is allocated: the forward and central batches with their results (3 M² + 3 M(N+K)
    /// values), the Newton and stability matrices (about 6 M²), and the eigenvectors and
    /// their workspace (about 8 N² values, complex ones counted twice). In bytes.
    pub fn memory_estimate(&self) -> u64 {
        let n = self.states() as u64;
        let m = n + self.controls() as u64;
        let k = with_system!(self, s => s.trim_integrands()) as u64;
        8 * (3 * m * m + 3 * m * (n + k) + 6 * m * m + 8 * n * n)
    }
}

/// The largest estimated memory a run may take without `--allow-large`: 8 GiB.
pub const MEMORY_LIMIT: u64 = 8 << 30;

pub use crate::models::{compact, ParamError, MAX_COEFFICIENT, MAX_SCALAR};

// ---- file schema (private) -------------------------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct IntegrationToml {
    method: Option<String>,
    steps_per_rev: Option<i64>,
    rtol: Option<f64>,
    atol: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NewtonToml {
    max_iterations: Option<i64>,
    tolerance: Option<f64>,
    perturbation: Option<f64>,
    stability_jacobian: Option<String>,
    central_perturbation: Option<f64>,
}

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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotorCaseToml {
    #[allow(dead_code)]
    kind: String,
    name: Option<String>,
    /// "paper-baseline": missing [rotor], [flight] or [blade] sections take the paper's
    /// baseline values (without it a missing section is an error).
    defaults: Option<String>,
    rotor: Option<RotorToml>,
    flight: Option<FlightToml>,
    blade: Option<BladeToml>,
    trim: Option<TrimToml>,
    integration: Option<IntegrationToml>,
    newton: Option<NewtonToml>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotorToml {
    blades: Option<i64>,
    elements: Option<i64>,
    stations: Option<String>,
    blade_model: Option<String>,
    aerodynamics: Option<String>,
    inflow: Option<String>,
    wake_harmonics: Option<i64>,
    mean_inflow: Option<String>,
    frozen_inflow: Option<f64>,
    kinematics: Option<String>,
    hinge_offset: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FlightToml {
    advance_ratio: Option<f64>,
    weight_coefficient: Option<f64>,
    flat_plate_area: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BladeToml {
    lock_number: Option<f64>,
    flap_frequency: Option<f64>,
    lag_frequency: Option<f64>,
    solidity: Option<f64>,
    lift_slope: Option<f64>,
    profile_drag: Option<f64>,
    twist: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TrimToml {
    form: Option<String>,
}

// ---- parsing ---------------------------------------------------------------------------

struct Ctx<'a> {
    origin: &'a str,
}

impl Ctx<'_> {
    fn err(&self, key: impl Into<String>, message: impl Into<String>) -> CaseError {
        CaseError {
            origin: self.origin.to_string(),
            key: Some(key.into()),
            message: message.into(),
        }
    }

    fn toml_err(&self, e: toml::de::Error) -> CaseError {
        CaseError {
            origin: self.origin.to_string(),
            key: None,
            // serde speaks Rust types; say what a case author writes.
            message: format!("{}", e)
                .trim_end()
                .replace("expected i64", "expected a whole number")
                .replace("expected f64", "expected a number")
                .replace("expected a sequence", "expected an array")
                .replace("expected a string", "expected a quoted string")
                .replace(
                    "as i128, expected any valid TOML value",
                    "too large for a whole number (at most 9223372036854775807)",
                ),
        }
    }

    /// A model's refusal, located in this file.
    fn param(&self, e: ParamError) -> CaseError {
        self.err(e.key, e.message)
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64, CaseError> {
        check::positive(key, v).map_err(|e| self.param(e))
    }

    /// Rows of a matrix key as a matrix (ragged rows refused here; entries and the
    /// overall shape are the model's to check).
    fn matrix(&self, key: &str, rows: &[Vec<f64>], n: usize) -> Result<Mat<f64>, CaseError> {
        if rows.len() != n {
            return Err(self.err(
                key,
                format!("expected {n} rows (states = {n}), found {}", rows.len()),
            ));
        }
        for (i, r) in rows.iter().enumerate() {
            if r.len() != n {
                return Err(self.err(
                    format!("{key}[{i}]"),
                    format!("expected {n} entries (states = {n}), found {}", r.len()),
                ));
            }
        }
        Ok(Mat::from_fn(n, n, |i, j| rows[i][j]))
    }

    fn harmonic_k(&self, key: &str, k: i64) -> Result<u32, CaseError> {
        if (1..=10_000).contains(&k) {
            Ok(k as u32)
        } else {
            Err(self.err(key, format!("expected a harmonic number k ≥ 1, found {k}")))
        }
    }

    /// The case's `name` (printed in every report): printable text, at most 120 characters.
    fn name(&self, name: Option<String>, default: &str) -> Result<String, CaseError> {
        let Some(n) = name else {
            return Ok(default.into());
        };
        if n.chars().any(char::is_control) || n.chars().count() > 120 || n.trim().is_empty() {
            return Err(self.err(
                "name",
                "expected printable text of 1 to 120 characters (no control characters such as \
                 newlines or terminal escapes)",
            ));
        }
        Ok(n)
    }

    /// `[integration]`; without `method`, the kind's default ([`default_method`]).
    fn integration(
        &self,
        t: Option<IntegrationToml>,
        blades: usize,
        kind: &str,
    ) -> Result<IntegrationConfig, CaseError> {
        let mut c = IntegrationConfig {
            method: default_method(kind),
            ..IntegrationConfig::default()
        };
        if let Some(t) = t {
            if let Some(m) = t.method {
                c.method = parse_method(&m).ok_or_else(|| {
                    self.err(
                        "integration.method",
                        format!("expected \"rk4\", \"dp45\" or \"dop853\", found \"{m}\""),
                    )
                })?;
            }
            if let Some(s) = t.steps_per_rev {
                if !(1..=100_000_000).contains(&s) {
                    return Err(self.err(
                        "integration.steps_per_rev",
                        format!("expected a positive whole number, found {s}"),
                    ));
                }
                c.steps_per_rev = s as usize;
            }
            if let Some(r) = t.rtol {
                c.rtol = self.positive("integration.rtol", r)?;
            }
            if let Some(a) = t.atol {
                c.atol = self.positive("integration.atol", a)?;
            }
        }
        check_integration(&c, blades).map_err(|(k, m)| self.err(format!("integration.{k}"), m))?;
        Ok(c)
    }

    fn newton(&self, t: Option<NewtonToml>) -> Result<NewtonConfig, CaseError> {
        let mut c = NewtonConfig::default();
        if let Some(t) = t {
            if let Some(m) = t.max_iterations {
                if !(1..=10_000).contains(&m) {
                    return Err(self.err(
                        "newton.max_iterations",
                        format!("expected a whole number from 1 to 10000, found {m}"),
                    ));
                }
                c.max_iterations = m as usize;
            }
            if let Some(v) = t.tolerance {
                c.tolerance = self.positive("newton.tolerance", v)?;
            }
            if let Some(v) = t.perturbation {
                self.positive("newton.perturbation", v)?;
                if v >= 1e-1 {
                    return Err(self.err(
                        "newton.perturbation",
                        format!("expected a small relative step (< 0.1), found {v}"),
                    ));
                }
                c.perturbation = v;
            }
            if let Some(v) = t.central_perturbation {
                self.positive("newton.central_perturbation", v)?;
                if v >= 1e-1 {
                    return Err(self.err(
                        "newton.central_perturbation",
                        format!("expected a small relative step (< 0.1), found {v}"),
                    ));
                }
                c.central_perturbation = v;
            }
            if let Some(v) = t.stability_jacobian {
                c.stability_jacobian = match v.as_str() {
                    "central" => StabilityJacobian::Central,
                    "forward" => StabilityJacobian::Forward,
                    _ => {
                        return Err(self.err(
                            "newton.stability_jacobian",
                            format!("expected \"central\" or \"forward\", found \"{v}\""),
                        ))
                    }
                };
            }
        }
        Ok(c)
    }
}

/// The integrator a case of this kind gets when `[integration] method` is absent, chosen
/// from the measured cost of 1e-8 accuracy in the multipliers (README, "Integrators"):
/// DOP853 for the smooth kinds (2-5x fewer right-hand sides than RK4 and DP45), DP45 for
/// the rotor, whose stall kinks favour the lower order (RK4 does not reach 1e-8 there).
pub fn default_method(kind: &str) -> Method {
    match kind {
        "rotor" => Method::Dp45,
        _ => Method::Dop853,
    }
}

/// "rk4" / "dp45" / "dop853".
pub fn parse_method(s: &str) -> Option<Method> {
    Method::from_name(s)
}

/// Integration settings that every theory can run with Q blades: `Err((key, message))`.
pub fn check_integration(
    c: &IntegrationConfig,
    blades: usize,
) -> Result<(), (&'static str, String)> {
    c.check_steps(blades).map_err(|m| ("steps_per_rev", m))?;
    if !(c.rtol > 0.0 && c.rtol < 1.0) {
        return Err(("rtol", format!("expected 0 < rtol < 1, found {}", c.rtol)));
    }
    if !(c.atol > 0.0 && c.atol.is_finite()) {
        return Err(("atol", format!("expected atol > 0, found {}", c.atol)));
    }
    Ok(())
}

/// The most Peters-He harmonics a rotor case may ask for: the shape functions' normalizing
/// factorials stay finite well beyond, and at Mh = 40 one column's right-hand side already
/// factorizes two gain matrices of order ~440 (tens of milliseconds).
pub const MAX_WAKE_HARMONICS: usize = RotorParams::MAX_WAKE_HARMONICS;

/// The tolerance on the relative symmetry defect of a linear case.
pub use crate::models::linear::SYMMETRY_TOLERANCE;

/// Parses and validates a case. `origin` names the file (or built-in) in messages.
pub fn parse_case(text: &str, origin: &str) -> Result<Case, CaseError> {
    let cx = Ctx { origin };
    let table: toml::Table = toml::from_str(text).map_err(|e| cx.toml_err(e))?;
    let kind = match table.get("kind") {
        None => {
            return Err(cx.err(
                "kind",
                "missing; expected \"linear\", \"duffing\" or \"rotor\"",
            ))
        }
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => {
            return Err(cx.err(
                "kind",
                format!(
                    "expected a string (\"linear\", \"duffing\" or \"rotor\"), found {}",
                    v.type_str()
                ),
            ))
        }
    };
    match kind.as_str() {
        "linear" => parse_linear(&cx, text),
        "duffing" => parse_duffing(&cx, text),
        "rotor" => parse_rotor(&cx, text),
        other => Err(cx.err(
            "kind",
            format!("expected \"linear\", \"duffing\" or \"rotor\", found \"{other}\""),
        )),
    }
}

fn parse_linear(cx: &Ctx, text: &str) -> Result<Case, CaseError> {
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

fn choice<T: Copy>(
    cx: &Ctx,
    key: &str,
    v: &Option<String>,
    options: &[(&str, T)],
    default: T,
) -> Result<T, CaseError> {
    match v {
        None => Ok(default),
        Some(s) => options
            .iter()
            .find(|(n, _)| n == s)
            .map(|(_, t)| *t)
            .ok_or_else(|| {
                let names: Vec<String> = options.iter().map(|(n, _)| format!("\"{n}\"")).collect();
                cx.err(
                    key,
                    format!("expected {}, found \"{s}\"", names.join(" | ")),
                )
            }),
    }
}

fn whole(
    cx: &Ctx,
    key: &str,
    v: Option<i64>,
    lo: i64,
    hi: i64,
    default: usize,
) -> Result<usize, CaseError> {
    match v {
        None => Ok(default),
        Some(x) if (lo..=hi).contains(&x) => Ok(x as usize),
        Some(x) => Err(cx.err(
            key,
            format!("expected a whole number from {lo} to {hi}, found {x}"),
        )),
    }
}

fn parse_rotor(cx: &Ctx, text: &str) -> Result<Case, CaseError> {
    let t: RotorCaseToml = toml::from_str(text).map_err(|e| cx.toml_err(e))?;
    let baseline = match t.defaults.as_deref() {
        None => false,
        Some("paper-baseline") => true,
        Some(other) => {
            return Err(cx.err(
                "defaults",
                format!("expected \"paper-baseline\", found \"{other}\""),
            ))
        }
    };
    if !baseline {
        for (section, present) in [
            ("rotor", t.rotor.is_some()),
            ("flight", t.flight.is_some()),
            ("blade", t.blade.is_some()),
        ] {
            if !present {
                return Err(cx.err(
                    section,
                    format!(
                        "section [{section}] is missing; give it, or write defaults = \
                         \"paper-baseline\" at the top to take the paper's baseline for every \
                         missing section (M = 430, minutes of run time)"
                    ),
                ));
            }
        }
    }
    let mut p = RotorParams::default();
    let r = t.rotor.unwrap_or(RotorToml {
        blades: None,
        elements: None,
        stations: None,
        blade_model: None,
        aerodynamics: None,
        inflow: None,
        wake_harmonics: None,
        mean_inflow: None,
        frozen_inflow: None,
        kinematics: None,
        hinge_offset: None,
    });
    p.blades = whole(cx, "rotor.blades", r.blades, 1, 64, p.blades)?;
    p.elements = whole(cx, "rotor.elements", r.elements, 1, 200, p.elements)?;
    p.stations = choice(
        cx,
        "rotor.stations",
        &r.stations,
        &[("gauss", Stations::Gauss), ("midpoint", Stations::Midpoint)],
        p.stations,
    )?;
    p.blade_model = choice(
        cx,
        "rotor.blade_model",
        &r.blade_model,
        &[
            ("flap", BladeModel::Flap),
            ("flap-lag", BladeModel::FlapLag),
        ],
        p.blade_model,
    )?;
    p.aerodynamics = choice(
        cx,
        "rotor.aerodynamics",
        &r.aerodynamics,
        &[
            ("onera", Aerodynamics::Onera),
            ("qs-linear", Aerodynamics::QsLinear),
            ("qs-linear-pi", Aerodynamics::QsLinearPi),
            ("qs-static", Aerodynamics::QsStatic),
            ("classical", Aerodynamics::Classical),
        ],
        p.aerodynamics,
    )?;
    p.inflow = choice(
        cx,
        "rotor.inflow",
        &r.inflow,
        &[
            ("peters-he", Inflow::PetersHe),
            ("pitt-peters", Inflow::PittPeters),
            ("dynamic-uniform", Inflow::DynamicUniform),
            ("frozen", Inflow::Frozen),
        ],
        p.inflow,
    )?;
    if r.wake_harmonics.is_some() && p.inflow != Inflow::PetersHe {
        return Err(cx.err(
            "rotor.wake_harmonics",
            "only goes with inflow = \"peters-he\"",
        ));
    }
    p.wake_harmonics = whole(
        cx,
        "rotor.wake_harmonics",
        r.wake_harmonics,
        0,
        MAX_WAKE_HARMONICS as i64,
        p.wake_harmonics,
    )?;
    if r.mean_inflow.is_some() && p.inflow != Inflow::PetersHe {
        return Err(cx.err("rotor.mean_inflow", "only goes with inflow = \"peters-he\""));
    }
    p.mean_inflow = choice(
        cx,
        "rotor.mean_inflow",
        &r.mean_inflow,
        &[
            ("sqrt3", MeanInflow::Sqrt3),
            ("momentum", MeanInflow::Momentum),
        ],
        p.mean_inflow,
    )?;
    if let Some(v) = r.frozen_inflow {
        if p.inflow != Inflow::Frozen {
            return Err(cx.err("rotor.frozen_inflow", "only goes with inflow = \"frozen\""));
        }
        p.frozen_inflow = Some(v);
    }
    let classical = p.aerodynamics == Aerodynamics::Classical;
    p.kinematics = choice(
        cx,
        "rotor.kinematics",
        &r.kinematics,
        &[
            ("exact", Kinematics::Exact),
            ("small-angle", Kinematics::SmallAngle),
        ],
        if classical {
            Kinematics::SmallAngle
        } else {
            Kinematics::Exact
        },
    )?;
    if let Some(v) = r.hinge_offset {
        p.hinge_offset = v;
    }
    if let Some(f) = t.flight {
        let set = |slot: &mut f64, v: Option<f64>| *slot = v.unwrap_or(*slot);
        set(&mut p.advance_ratio, f.advance_ratio);
        set(&mut p.weight_coefficient, f.weight_coefficient);
        set(&mut p.flat_plate_area, f.flat_plate_area);
    }
    if let Some(b) = t.blade {
        let set = |slot: &mut f64, v: Option<f64>| *slot = v.unwrap_or(*slot);
        set(&mut p.lock_number, b.lock_number);
        set(&mut p.flap_frequency, b.flap_frequency);
        set(&mut p.lag_frequency, b.lag_frequency);
        set(&mut p.solidity, b.solidity);
        set(&mut p.lift_slope, b.lift_slope);
        set(&mut p.profile_drag, b.profile_drag);
        set(&mut p.twist, b.twist);
    }
    if let Some(tr) = t.trim {
        p.trim_form = choice(
            cx,
            "trim.form",
            &tr.form,
            &[
                ("exact", TrimForm::Exact),
                ("small-angle", TrimForm::SmallAngle),
            ],
            p.trim_form,
        )?;
    }
    let q = p.blades;
    Ok(Case {
        name: cx.name(t.name, "rotor")?,
        kind: "rotor",
        integration: cx.integration(t.integration, q, "rotor")?,
        newton: cx.newton(t.newton)?,
        system: CaseSystem::Rotor(Rotor::try_new(p).map_err(|e| cx.param(e))?),
    })
}

fn parse_duffing(cx: &Ctx, text: &str) -> Result<Case, CaseError> {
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
        kind: "duffing",
        integration: cx.integration(t.integration, q, "duffing")?,
        newton: cx.newton(t.newton)?,
        system: CaseSystem::Duffing(DuffingRing::try_new(p).map_err(|e| cx.param(e))?),
    })
}

#[cfg(test)]
mod tests {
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
        let s =
            err("kind = \"duffing\"\n[duffing]\nblades = 3\n[integration]\nsteps_per_rev = 100\n");
        assert!(
            s.contains("`integration.steps_per_rev`") && s.contains("multiple of the 3"),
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
}
