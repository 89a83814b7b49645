//! Why a trim failed: which components of the shooting residual E = [x(T) − P x(0); δ]
//! (Eqs. 9, 26) carry the remaining ‖E‖, how nearly singular the scaled Newton Jacobian is
//! and along which unknowns, whether ‖E‖ had stopped decreasing, and what to try.

use crate::shooting::{StopReason, TrimSolution};
use crate::system::PeriodicSystem;
use serde::Serialize;

/// What the residual history and the Jacobian say about a failed trim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailureKind {
    /// ‖E‖ stopped decreasing away from zero (no step of any damping reduces it): there is
    /// probably no trim near this start.
    Stagnated,
    /// The scaled Jacobian is singular to working precision: some unknowns cannot be told
    /// apart (controls without authority, a neutral periodic orbit).
    Singular,
    /// ‖E‖ was still falling when the iteration budget ran out.
    SlowConvergence,
    /// The residual became non-finite.
    Diverged,
    /// The run was stopped, or the adaptive grid did not settle.
    Other,
}

/// One residual component.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Component {
    pub name: String,
    /// The component itself (residual: unscaled; singular vector: its entry).
    pub value: f64,
    /// Its share of ‖E‖² in the Newton solve's row equilibration (residual), or of the
    /// unit singular vector.
    pub share: f64,
}

/// The diagnosis of a failed trim (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrimDiagnosis {
    pub kind: FailureKind,
    /// The largest residual components, largest first, up to 90 % of ‖E‖² (at most 6).
    pub components: Vec<Component>,
    /// σ_min of the equilibrated Newton Jacobian diag(r) J diag(c), and σ_min/σ_max.
    pub smallest_singular_value: f64,
    pub reciprocal_condition: f64,
    /// The unknowns (states x(0) and controls) that dominate σ_min's right singular
    /// vector, largest first, with their weight (component², summing to ≤ 1).
    pub weak_direction: Vec<Component>,
    pub suggestions: Vec<String>,
}

impl TrimDiagnosis {
    /// One paragraph for people.
    pub fn summary(&self) -> String {
        let comps: Vec<String> = self
            .components
            .iter()
            .map(|c| format!("{} = {:.3e} ({:.0} %)", c.name, c.value, 100.0 * c.share))
            .collect();
        let weak: Vec<String> = self
            .weak_direction
            .iter()
            .map(|c| format!("{} ({:.0} %)", c.name, 100.0 * c.share))
            .collect();
        let kind = match self.kind {
            FailureKind::Stagnated => {
                "the residual stagnated: there is probably no trim near this start"
            }
            FailureKind::Singular => {
                "the Newton Jacobian is singular: some unknowns cannot be told apart"
            }
            FailureKind::SlowConvergence => {
                "the residual was still decreasing when the iterations ran out"
            }
            FailureKind::Diverged => "the iteration diverged",
            FailureKind::Other => "the iteration was stopped",
        };
        let mut s = format!(
            "{kind}.\n  remaining residual in: {}\n  smallest singular value of the scaled Jacobian {:.3e} (σ_min/σ_max = {:.1e}), along {}",
            comps.join(", "),
            self.smallest_singular_value,
            self.reciprocal_condition,
            weak.join(", ")
        );
        for t in &self.suggestions {
            s.push_str("\n  try: ");
            s.push_str(t);
        }
        s
    }
}

/// The largest entries of `v` (by v²) with names, until `cover` of Σv² (at most `most`).
fn dominant(names: &[String], v: &[f64], cover: f64, most: usize) -> Vec<Component> {
    let total: f64 = v.iter().map(|x| x * x).sum();
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| (v[b] * v[b]).total_cmp(&(v[a] * v[a])));
    let mut out = Vec::new();
    let mut acc = 0.0;
    for i in idx.into_iter().take(most) {
        let share = if total > 0.0 {
            v[i] * v[i] / total
        } else {
            0.0
        };
        out.push(Component {
            name: names[i].clone(),
            value: v[i],
            share,
        });
        acc += share;
        if acc >= cover {
            break;
        }
    }
    out
}

/// Diagnoses the last iterate of a failed trim of `system`.
pub fn diagnose<S: PeriodicSystem>(
    system: &S,
    sol: &TrimSolution,
    reason: &StopReason,
) -> TrimDiagnosis {
    let n = sol.states;
    let states = system.state_names();
    let mut rows: Vec<String> = states
        .iter()
        .map(|s| format!("periodicity of {s}"))
        .collect();
    rows.extend(system.trim_equation_names());
    let mut unknowns: Vec<String> = states.iter().map(|s| format!("initial {s}")).collect();
    unknowns.extend(system.control_names());
    // Components in the solve's own row scaling: the Newton step equilibrates rows, so
    // that is the measure in which "carries the residual" is meaningful across units.
    let scaled_e: Vec<f64> = sol
        .residual
        .iter()
        .zip(&sol.row_scale)
        .map(|(e, r)| e * r)
        .collect();
    let mut components = dominant(&rows, &scaled_e, 0.9, 6);
    for c in &mut components {
        if let Some(i) = rows.iter().position(|r| *r == c.name) {
            c.value = sol.residual[i];
        }
    }
    let (sigma_min, rcond, weak) = match sol.scaled_jacobian().svd() {
        Ok(svd) => {
            let s = svd.S().column_vector();
            let m = s.nrows();
            let (smax, smin) = (s[0], s[m - 1]);
            let v: Vec<f64> = (0..m).map(|i| svd.V()[(i, m - 1)]).collect();
            (smin, smin / smax, dominant(&unknowns, &v, 0.8, 4))
        }
        Err(_) => (f64::NAN, f64::NAN, Vec::new()),
    };
    let hist: Vec<f64> = sol.history.iter().map(|h| h.residual_norm).collect();
    let falling = hist.len() >= 3 && {
        let k = hist.len();
        hist[k - 1] < 0.5 * hist[k - 3]
    };
    let kind = match reason {
        StopReason::SingularJacobian => FailureKind::Singular,
        StopReason::NonFiniteResidual => FailureKind::Diverged,
        _ if rcond < 1e-13 => FailureKind::Singular,
        StopReason::LineSearchFailed { .. } => FailureKind::Stagnated,
        StopReason::MaxIterations { .. } if falling => FailureKind::SlowConvergence,
        StopReason::MaxIterations { .. } => FailureKind::Stagnated,
        _ => FailureKind::Other,
    };
    let mut suggestions = Vec::new();
    match kind {
        FailureKind::SlowConvergence => suggestions.push(
            "more iterations ([newton] max_iterations) or a start nearer the trim (--start)".into(),
        ),
        FailureKind::Diverged => suggestions
            .push("a smaller step (--steps-per-rev) or a start nearer the trim (--start)".into()),
        FailureKind::Singular => {
            let names: Vec<&str> = weak.iter().map(|c| c.name.as_str()).collect();
            suggestions.push(format!(
                "these unknowns have (almost) no effect on the residual here: {}",
                names.join(", ")
            ));
        }
        _ => {}
    }
    if matches!(kind, FailureKind::Stagnated | FailureKind::Singular) {
        if let Some(top) = components.first() {
            let trim_row = rows
                .iter()
                .position(|r| *r == top.name)
                .is_some_and(|i| i >= n);
            match system.trim_advice(&top.name) {
                Some(a) => suggestions.push(a),
                None if !trim_row => suggestions.push(
                    "no periodic response near this start: try a start from a nearby trim (--start) or a finer step".into(),
                ),
                None => {}
            }
        }
    }
    TrimDiagnosis {
        kind,
        components,
        smallest_singular_value: sigma_min,
        reciprocal_condition: rcond,
        weak_direction: weak,
        suggestions,
    }
}
