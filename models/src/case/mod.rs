//! Case files (TOML) → systems and settings. The serde schema types here are the
//! file boundary and stay private; models are built from validated values.
//!
//! Every error names the origin (file), the key and what was expected.

use crate::check;
use crate::duffing::DuffingRing;
use crate::linear::LinearSystem;
use crate::rotor::{Rotor, RotorParams};
use crate::rotorcraft::Rotorcraft;
use faer::Mat;
use floquet_shared::integrate::{IntegrationConfig, Method};
use floquet_shared::permutation::BladeShift;
use floquet_shared::shooting::{
    Derivatives, JacobianUpdate, NewtonConfig, Solver, StabilityJacobian, Theory,
};
use floquet_shared::system::PeriodicSystem;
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
    /// Several rotors on one aircraft (`[[rotors]]`, docs/rotorcraft.md).
    Rotorcraft(Rotorcraft),
}

/// What a case file's `kind` names: which model it builds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaseKind {
    Linear,
    Duffing,
    Rotor,
}

impl CaseKind {
    pub const ALL: [CaseKind; 3] = [CaseKind::Linear, CaseKind::Duffing, CaseKind::Rotor];

    /// The name a case file writes (`kind = "rotor"`).
    pub fn name(self) -> &'static str {
        match self {
            CaseKind::Linear => "linear",
            CaseKind::Duffing => "duffing",
            CaseKind::Rotor => "rotor",
        }
    }

    pub fn from_name(s: &str) -> Option<CaseKind> {
        CaseKind::ALL.into_iter().find(|k| k.name() == s)
    }

    /// The integrator a case of this kind gets when `[integration] method` is absent,
    /// chosen from the measured cost of 1e-8 accuracy in the multipliers
    /// (docs/integrators.md, "Choosing one"): DOP853 for the smooth kinds (2-5x fewer
    /// right-hand sides than RK4 and DP45), DP45 for the rotor, whose stall kinks favour
    /// the lower order (RK4 does not reach 1e-8 there).
    pub fn default_method(self) -> Method {
        match self {
            CaseKind::Rotor => Method::Dp45,
            CaseKind::Linear | CaseKind::Duffing => Method::Dop853,
        }
    }

    /// Whether the controls are angles (radians, shown in degrees too) and the outputs
    /// the rotor's load coefficients.
    pub fn controls_are_angles(self) -> bool {
        self == CaseKind::Rotor
    }

    /// What to reduce when a case of this kind is too large.
    pub fn size_keys(self) -> &'static str {
        match self {
            CaseKind::Rotor => "rotor.blades, rotor.elements or rotor.wake_harmonics",
            CaseKind::Linear | CaseKind::Duffing => "the number of states",
        }
    }
}

impl std::fmt::Display for CaseKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A validated case.
#[derive(Clone, Debug)]
pub struct Case {
    pub name: String,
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
            $crate::case::CaseSystem::Rotorcraft($s) => $body,
        }
    };
}

impl Case {
    /// The kind of model the case builds (from the system itself: one home).
    pub fn kind(&self) -> CaseKind {
        match &self.system {
            CaseSystem::Linear(_) => CaseKind::Linear,
            CaseSystem::Duffing(_) => CaseKind::Duffing,
            CaseSystem::Rotor(_) | CaseSystem::Rotorcraft(_) => CaseKind::Rotor,
        }
    }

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

    /// The theory a run takes when none is asked for: fast, unless it does not apply
    /// (dissimilar blades), then classical.
    pub fn default_theory(&self) -> Theory {
        match self.fast_unsupported() {
            Some(_) => Theory::Classical,
            None => Theory::Fast,
        }
    }

    /// Why the fast theory does not apply to this case ([`PeriodicSystem::fast_unsupported`]).
    pub fn fast_unsupported(&self) -> Option<String> {
        with_system!(self, s => s.fast_unsupported())
    }

    /// The coordinator's memory for this case, estimated from its order before anything
    /// is allocated: the forward and central batches with their results (3 M² + 3 M(N+K)
    /// values), the Newton and stability matrices (about 6 M²), and the eigenvectors and
    /// their workspace (about 8 N² values, complex ones counted twice). In bytes.
    pub fn memory_estimate(&self) -> u64 {
        let n = self.states() as u64;
        let m = n + self.controls() as u64;
        let k = with_system!(self, s => s.trim_integrands()) as u64;
        if self.newton.solver.resolve(m as usize) == floquet_shared::shooting::Solver::Krylov {
            // Nothing of size M²: the Krylov-Schur basis and its images (2 × 704 vectors of
            // n for the default 40 modes, 2(16k + 64) for k, the basis grown to its limit),
            // the GMRES basis (≤ 400 of M), the deflation (≤ 100 of n), and a tangent
            // batch's columns and results (≤ 500 of M + K), twice over.
            return 8 * 2 * (1408 * n + 400 * m + 100 * n + 500 * (m + k));
        }
        8 * (3 * m * m + 3 * m * (n + k) + 6 * m * m + 8 * n * n)
    }
}

/// The largest estimated memory a run may take without `--allow-large`: 8 GiB.
pub const MEMORY_LIMIT: u64 = 8 << 30;

pub use crate::{compact, ParamError, MAX_COEFFICIENT, MAX_SCALAR};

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
    jacobian: Option<String>,
    derivatives: Option<String>,
    solver: Option<String>,
}

mod duffing;
mod linear;
mod rotor;
#[cfg(test)]
mod tests;

use duffing::parse_duffing;
use linear::parse_linear;
use rotor::parse_rotor;

// ---- parsing ---------------------------------------------------------------------------

struct Ctx<'a> {
    origin: &'a str,
    /// Prepended to every key (`rotors[2].`: one rotor of a rotorcraft).
    prefix: String,
}

impl Ctx<'_> {
    fn err(&self, key: impl Into<String>, message: impl Into<String>) -> CaseError {
        CaseError {
            origin: self.origin.to_string(),
            key: Some(format!("{}{}", self.prefix, key.into())),
            message: message.into(),
        }
    }

    /// The same file, keys under `prefix`.
    fn within(&self, prefix: String) -> Ctx<'_> {
        Ctx {
            origin: self.origin,
            prefix,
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

    /// `[integration]`; without `method`, the kind's default ([`CaseKind::default_method`]).
    fn integration(
        &self,
        t: Option<IntegrationToml>,
        blades: usize,
        kind: CaseKind,
    ) -> Result<IntegrationConfig, CaseError> {
        let mut c = IntegrationConfig {
            method: kind.default_method(),
            steps_per_rev: default_steps_per_rev(blades),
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
                if !(1..=MAX_STEPS_PER_REV as i64).contains(&s) {
                    return Err(self.err(
                        "integration.steps_per_rev",
                        format!(
                            "expected a positive whole number up to {MAX_STEPS_PER_REV}, found {s}"
                        ),
                    ));
                }
                c.steps_per_rev = s as usize;
            }
            if c.method == Method::Rk4 {
                let given = [("rtol", t.rtol.is_some()), ("atol", t.atol.is_some())];
                if let Some((k, _)) = given.iter().find(|(_, g)| *g) {
                    return Err(self.err(
                        format!("integration.{k}"),
                        format!(
                            "rk4 takes fixed steps and has no tolerance: give {k} with \
                             method = \"dp45\" or \"dop853\", or leave it out"
                        ),
                    ));
                }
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

    /// A relative finite-difference step: positive and below 0.1.
    fn small_step(&self, key: &str, v: f64) -> Result<f64, CaseError> {
        self.positive(key, v)?;
        if v >= 1e-1 {
            return Err(self.err(
                key,
                format!("expected a small relative step (< 0.1), found {v}"),
            ));
        }
        Ok(v)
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
                c.perturbation = self.small_step("newton.perturbation", v)?;
            }
            if let Some(v) = t.central_perturbation {
                c.central_perturbation = self.small_step("newton.central_perturbation", v)?;
            }
            c.jacobian = choice(
                self,
                "newton.jacobian",
                &t.jacobian,
                &[
                    ("full", JacobianUpdate::Full),
                    ("broyden", JacobianUpdate::Broyden),
                ],
                c.jacobian,
            )?;
            c.derivatives = choice(
                self,
                "newton.derivatives",
                &t.derivatives,
                &[
                    ("exact", Derivatives::Exact),
                    ("finite-difference", Derivatives::FiniteDifference),
                ],
                c.derivatives,
            )?;
            c.solver = choice(
                self,
                "newton.solver",
                &t.solver,
                &Solver::ALL.map(|s| (s.name(), s)),
                c.solver,
            )?;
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

/// A string key that names one of `options`; `default` when absent.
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

/// "rk4" / "dp45" / "dop853".
pub fn parse_method(s: &str) -> Option<Method> {
    Method::from_name(s)
}

/// The most steps per 2π a case or `--steps-per-rev` may ask for (10⁸: hours per column
/// on any model).
pub const MAX_STEPS_PER_REV: usize = 100_000_000;

/// The step density when a case gives none: 360 per 2π, rounded up to a multiple of `q`
/// (the blade count, or with several rotors the denominator of ΔT/2π), so a case with 7
/// blades runs without choosing one.
pub fn default_steps_per_rev(q: usize) -> usize {
    360usize.div_ceil(q.max(1)) * q.max(1)
}

/// Integration settings that every theory can run with Q blades: `Err((key, message))`.
pub fn check_integration(
    c: &IntegrationConfig,
    blades: usize,
) -> Result<(), (&'static str, String)> {
    if c.steps_per_rev > MAX_STEPS_PER_REV {
        return Err((
            "steps_per_rev",
            format!(
                "expected at most {MAX_STEPS_PER_REV} steps per rev, found {}",
                c.steps_per_rev
            ),
        ));
    }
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
pub use crate::linear::SYMMETRY_TOLERANCE;

/// Parses and validates a case. `origin` names the file (or built-in) in messages.
pub fn parse_case(text: &str, origin: &str) -> Result<Case, CaseError> {
    let cx = Ctx {
        origin,
        prefix: String::new(),
    };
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
    match CaseKind::from_name(&kind) {
        Some(CaseKind::Linear) => parse_linear(&cx, text),
        Some(CaseKind::Duffing) => parse_duffing(&cx, text),
        Some(CaseKind::Rotor) => parse_rotor(&cx, text, &table),
        None => Err(cx.err(
            "kind",
            format!("expected \"linear\", \"duffing\" or \"rotor\", found \"{kind}\""),
        )),
    }
}
