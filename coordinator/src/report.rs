//! Reports: the `--json` document (a process boundary, so its types derive Serialize and
//! live here, away from the model types) and the human-readable summary.

use crate::exit::Failure;
use floquet_models::case::Case;
use floquet_shared::analysis::Analysis;
use floquet_shared::shooting::JacobianUpdate;
use floquet_shared::shooting::{IterationRecord, ShootingSetup, TrimSolution};
use serde::Serialize;
use std::fmt::Write as _;

#[derive(Serialize)]
pub struct Report {
    pub case: String,
    pub kind: String,
    /// The kind's controls are angles (shown in degrees too) and its outputs loads.
    #[serde(skip)]
    pub controls_are_angles: bool,
    pub theory: String,
    pub workers: usize,
    /// Every rotor's blades together (`symmetry.rotors` has each rotor's).
    pub blades: usize,
    pub states: usize,
    pub controls: usize,
    pub order: usize,
    /// Several rotors only: T_c, ΔT, K and the rotors ([`symmetry_json`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub symmetry: Option<serde_json::Value>,
    pub integration: IntegrationReport,
    pub newton: NewtonReport,
    pub trim: TrimReport,
    pub stability: Option<StabilityReport>,
    pub timing: TimingReport,
    pub machine: MachineReport,
}

#[derive(Serialize)]
pub struct IntegrationReport {
    pub method: String,
    pub steps_per_rev: usize,
    pub rtol: f64,
    pub atol: f64,
    /// Shooting interval T (2π/Q fast, 2π classical; ΔT and T_c with several rotors).
    pub interval: f64,
    /// Steps of the final grid across T (`steps` and `grid_steps` are the same number).
    pub steps: usize,
    pub grid_steps: usize,
    /// Grids used: 1 for fixed steps; adaptive methods re-choose the grid at the
    /// converged trim until it settles.
    pub grid_passes: usize,
    /// Relative trim change max|Δs_i|/max(|s_i|, 1) caused by the last re-choice of the
    /// adaptive grid (null when it was never re-chosen).
    pub grid_change: Option<f64>,
    /// Column right-hand-side evaluations of the whole solve, grid selection included.
    pub rhs_evaluations: usize,
}

#[derive(Serialize)]
pub struct NewtonReport {
    pub tolerance: f64,
    pub perturbation: f64,
    pub max_iterations: usize,
    /// "full" (a fresh Jacobian every iteration) or "broyden".
    pub jacobian: &'static str,
    /// Where the Jacobians came from: "exact" (variational equations) or
    /// "finite-difference"; `derivatives_note` says why exact ones were not available.
    pub derivatives: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub derivatives_note: Option<String>,
    /// How the Newton steps were solved: "dense" (the full Jacobian, LU) or "krylov"
    /// (GMRES on directional derivatives; no Jacobian is formed).
    pub solver: &'static str,
    /// Krylov: GMRES applications (tangent directions) over all steps.
    pub gmres_iterations: usize,
}

#[derive(Serialize)]
pub struct TrimReport {
    pub converged: bool,
    pub iterations: usize,
    pub residual_norm: f64,
    pub controls: Vec<f64>,
    pub control_names: Vec<String>,
    pub initial_state: Vec<f64>,
    pub state_names: Vec<String>,
    pub jacobian_condition: Option<f64>,
    pub scaled_jacobian_condition: Option<f64>,
    pub history: Vec<HistoryReport>,
    /// Interval means of the trim integrands at the solution (rotor: C_T, C_H, …).
    pub outputs: std::collections::BTreeMap<String, f64>,
    /// Why the trim failed (absent when it converged).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diagnosis: Option<floquet_shared::diagnosis::TrimDiagnosis>,
}

#[derive(Serialize)]
pub struct HistoryReport {
    pub iteration: usize,
    pub residual_norm: f64,
    pub damping: Option<f64>,
    pub step_norm: Option<f64>,
    pub trials: usize,
    /// Grid pass of the iteration (adaptive methods re-choose the grid at each pass's
    /// converged trim) and the steps of its grid.
    pub grid_pass: usize,
    pub grid_steps: usize,
    /// The Jacobian of the iteration's step: "full" or "broyden" (updated).
    pub jacobian: &'static str,
    /// Krylov solver: GMRES applications of this step (0 with the dense solver).
    pub gmres_iterations: usize,
}

#[derive(Serialize)]
pub struct StabilityReport {
    /// Q in Eq. (15): the blade count for the fast theory, 1 for the classical one.
    pub symmetry_order: usize,
    /// The system's verdict: "unstable" if any mode is, else "neutral" if any is, else
    /// "stable"; "undetermined" when Krylov pairs did not converge and no converged one
    /// is unstable (`Verdict::supported`).
    pub verdict: &'static str,
    /// Index in `modes` of the least-damped mode (a primary member that converged).
    pub least_damped: Option<usize>,
    /// 1/T_c per rev, the modulus of `period_frequency`, as text ("1", "1/2").
    #[serde(skip)]
    pub period_modulus: String,
    /// "dense" (every eigenpair of the formed (E)FTM) or "krylov" (the least damped few).
    pub method: &'static str,
    /// Krylov: every mode not in `modes` has |z̄| (fast; |z| classical) at most this
    /// (the smallest computed one), when every computed pair converged; null otherwise, and
    /// null for the dense method, which lists every mode.
    pub bound: Option<f64>,
    /// The damping that `bound` means, σ̄ = ln(bound)/T per rev: every mode not listed is
    /// damped at least this much.
    pub damping_bound: Option<f64>,
    /// Krylov: what the eigensolver did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub krylov: Option<KrylovReport>,
    pub modes: Vec<ModeReport>,
}

#[derive(Serialize)]
pub struct KrylovReport {
    /// Modes asked for, and computed (closed over conjugate pairs and clusters).
    pub wanted: usize,
    pub computed: usize,
    /// Pairs whose residual ‖F x − z̄ x‖ met `tolerance` (the others are flagged).
    pub converged: usize,
    /// Operator applications (tangent directions integrated) and restarts.
    pub applications: usize,
    pub restarts: usize,
    /// The largest basis held (vectors of N): 2k + 64, grown by half whenever a full basis
    /// had converged no more wanted pairs than the last.
    pub basis: usize,
    /// The absolute residual a converged pair meets: 64 n ε ‖F‖ (‖F‖ estimated).
    pub tolerance: f64,
    pub norm_estimate: f64,
    /// The next Ritz value's modulus: an estimate of the largest |z̄| not listed (not a
    /// bound).
    pub next_estimate: f64,
    /// Condition numbers come from left vectors within the Krylov space: estimates.
    pub condition: &'static str,
}

#[derive(Serialize)]
pub struct ModeReport {
    pub eigenvalue: [f64; 2],
    pub multiplier: [f64; 2],
    pub damping: f64,
    /// ζ = −σ/|σ + iω|, ω the rotating frequency (the period frequency when nominal).
    pub damping_ratio: f64,
    /// The damping's error bound from the eigenpair and the integration.
    pub damping_tolerance: f64,
    /// "stable" (σ < −tol), "neutral" (|σ| ≤ tol) or "unstable" (σ > tol).
    pub verdict: &'static str,
    /// The member's own frequency in the theory's frame (nonrotating fast, rotating
    /// classical), ξ̄ + j·2π/T, signed.
    pub frequency: f64,
    pub principal_frequency: f64,
    pub harmonic: i64,
    /// Im ρ: the member's own frequency estimate from the derivative-to-state ratio at the
    /// dominant state, which resolves j.
    pub frequency_estimate: f64,
    /// The frame-independent frequency from the multiplier, in [0, 1/(2 T_c)] per rev.
    pub period_frequency: f64,
    pub condition: f64,
    pub residual: f64,
    /// The residual a backward-stable eigenpair may have (64 n ε ‖F‖/|z̄|).
    pub residual_bound: f64,
    pub dominant_state: String,
    /// p of the physical mode (oriented with rotating frequency ≥ 0).
    pub phase_index: i64,
    /// With several rotors: the rotor (1-based) whose blades hold the dominant component.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotor: Option<usize>,
    pub label: Option<String>,
    /// The cluster of near-equal EFTM eigenvalues the mode belongs to, if any.
    pub cluster: Option<ClusterReport>,
    /// The physical mode's frequency per rev in the blade (rotating, ≥ 0) and multiblade
    /// (nonrotating = rotating + p) frames, the same on both members of a pair.
    pub frame_frequency: FrameReport,
    /// The member the human table shows: one of each conjugate pair, every real one.
    pub primary: bool,
    /// Whether the eigenpair met its residual bound (always, on the dense path).
    pub converged: bool,
    /// The displacement state the shape is scaled by (amplitude 1, phase 0), None when no
    /// displacement moves.
    pub shape_reference: Option<String>,
    /// The right eigenvector over the displacement states, scaled so that its largest
    /// entry has amplitude 1 and phase 0 (`floquet_shared::shape`).
    pub shape: Vec<ShapeReport>,
    /// The multiblade components of every blade displacement of every rotor with Q ≥ 3.
    pub multiblade: Vec<MultibladeReport>,
}

#[derive(Serialize)]
pub struct ShapeReport {
    pub state: String,
    pub amplitude: f64,
    /// Degrees, in (−180, 180].
    pub phase: f64,
}

#[derive(Serialize)]
pub struct MultibladeReport {
    /// The blade coordinate, named as blade 1's state without `blade1.` (`beta`,
    /// `rotor2.zeta`).
    pub dof: String,
    /// "collective", "cosine", "sine", "cosine 2", …, "differential".
    pub component: String,
    pub amplitude: f64,
    pub phase: f64,
}

#[derive(Serialize)]
pub struct FrameReport {
    pub rotating: f64,
    pub nonrotating: f64,
    /// True when p cannot be read off the eigenvector (wake and stall modes, real
    /// multipliers of odd-Q rotors, rotors at different speeds): the frame split is then
    /// nominal and only `period_frequency` is meaningful.
    pub nominal: bool,
}

#[derive(Serialize)]
pub struct ClusterReport {
    pub size: usize,
    pub spread: f64,
}

#[derive(Serialize)]
pub struct TimingReport {
    pub wall_s: f64,
    /// Wall time inside the farm (integration, plus IPC for worker farms).
    pub integrate_s: f64,
    /// Everything else: Jacobian assembly, LU, line search, eigenanalysis, start-up.
    pub serial_s: f64,
    /// The stability analysis's wall time (with the Krylov modes' integrations).
    pub stability_s: f64,
    /// Coordinator time touching shared memory: publishing columns + gathering results.
    pub ipc_s: f64,
    pub publish_s: f64,
    pub gather_s: f64,
    /// Coordinator time blocked waiting for workers.
    pub wait_s: f64,
    /// Busy integration time of each worker.
    pub worker_busy_s: Vec<f64>,
    pub chunks_sent: usize,
    pub workers_lost: usize,
    /// Spawning the workers until all were ready.
    pub farm_startup_s: f64,
    /// Columns integrated by the trim and by the Krylov modes' applications.
    pub integrations: usize,
    /// Of those, tangent directions (exact derivatives).
    pub tangent_integrations: usize,
}

#[derive(Serialize)]
pub struct MachineReport {
    pub cores: usize,
}

fn history(h: &[IterationRecord]) -> Vec<HistoryReport> {
    h.iter()
        .map(|r| HistoryReport {
            iteration: r.iteration,
            residual_norm: r.residual_norm,
            damping: r.damping,
            step_norm: r.step_norm,
            trials: r.trials,
            grid_pass: r.grid_pass,
            grid_steps: r.grid_steps,
            jacobian: r.jacobian.name(),
            gmres_iterations: r.gmres_iterations,
        })
        .collect()
}

pub struct Names {
    pub states: Vec<String>,
    pub controls: Vec<String>,
    pub outputs: Vec<String>,
    /// The states mode shapes are reported over (`PeriodicSystem::displacement_states`).
    pub displacement: Vec<usize>,
}

impl Names {
    pub fn of<S: floquet_shared::system::PeriodicSystem>(sys: &S) -> Names {
        Names {
            states: sys.state_names(),
            controls: sys.control_names(),
            outputs: sys.trim_integrand_names(),
            displacement: sys.displacement_states(),
        }
    }
}

/// A mode's shape and multiblade components, named.
fn shape_reports(
    m: &floquet_shared::stability::Mode,
    names: &Names,
    sym: &floquet_shared::permutation::BladeShift,
) -> (Option<String>, Vec<ShapeReport>, Vec<MultibladeReport>) {
    let s = floquet_shared::shape::mode_shape(&m.vector, &names.displacement, sym);
    let reference = s.reference.map(|r| names.states[r].clone());
    let states = s
        .states
        .iter()
        .map(|e| ShapeReport {
            state: names.states[e.state].clone(),
            amplitude: e.amplitude,
            phase: e.phase,
        })
        .collect();
    let multiblade = s
        .multiblade
        .iter()
        .map(|e| MultibladeReport {
            dof: names.states[e.dof].replacen("blade1.", "", 1),
            component: e.component.name(),
            amplitude: e.amplitude,
            phase: e.phase,
        })
        .collect();
    (reference, states, multiblade)
}

pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The report of a run: `analysis` when it got through stability, else just the trim.
#[allow(clippy::too_many_arguments)]
pub fn build(
    case: &Case,
    setup: &ShootingSetup,
    workers: usize,
    names: &Names,
    trim: &TrimSolution,
    analysis: Option<&Analysis>,
    stats: &floquet_shared::farm::FarmStats,
    wall_s: f64,
) -> Report {
    let n = case.states();
    let c = case.controls();
    let stability = analysis.map(|a| StabilityReport {
        symmetry_order: a.order,
        verdict: floquet_shared::stability::Verdict::supported(&a.modes)
            .map_or("undetermined", |v| v.name()),
        // The first converged primary member: an unconverged Krylov pair's σ is not a
        // damping (with every pair converged, the first primary).
        least_damped: a.modes.iter().position(|m| m.primary && m.converged),
        period_modulus: period_modulus(case.symmetry()),
        method: a.mode_method.name(),
        bound: a.krylov.as_ref().and_then(|k| k.bound),
        damping_bound: a.krylov.as_ref().and_then(|k| k.bound).map(|b| {
            let per_rev = 2.0 * std::f64::consts::PI / trim.interval;
            per_rev / (2.0 * std::f64::consts::PI) * b.ln()
        }),
        krylov: a.krylov.as_ref().map(|k| KrylovReport {
            wanted: k.wanted,
            computed: k.computed,
            converged: k.converged,
            applications: k.applications,
            restarts: k.restarts,
            basis: k.basis,
            tolerance: k.tolerance,
            norm_estimate: k.norm_estimate,
            next_estimate: k.next_estimate,
            condition: "estimated from the Krylov space's left vectors",
        }),
        modes: a
            .modes
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let (shape_reference, shape, multiblade) = shape_reports(m, names, case.symmetry());
                ModeReport {
                    eigenvalue: [m.eigenvalue.re, m.eigenvalue.im],
                    multiplier: [m.multiplier.re, m.multiplier.im],
                    damping: m.damping,
                    damping_ratio: m.damping_ratio,
                    damping_tolerance: m.damping_tolerance,
                    verdict: m.verdict.name(),
                    frequency: m.frequency,
                    principal_frequency: m.principal_frequency,
                    harmonic: m.harmonic,
                    frequency_estimate: m.frequency_estimate,
                    period_frequency: m.period_frequency,
                    condition: m.condition,
                    residual: m.residual,
                    residual_bound: m.residual_bound,
                    dominant_state: names.states[m.dominant_state].clone(),
                    phase_index: m.phase_index,
                    rotor: m.rotor.map(|r| r + 1),
                    label: a.labels.get(i).cloned().flatten(),
                    frame_frequency: FrameReport {
                        rotating: m.frame_frequency.rotating,
                        nonrotating: m.frame_frequency.nonrotating,
                        nominal: m.frame_frequency.nominal,
                    },
                    primary: m.primary,
                    converged: m.converged,
                    cluster: m.cluster.as_ref().map(|c| ClusterReport {
                        size: c.size,
                        spread: c.spread,
                    }),
                    shape_reference,
                    shape,
                    multiblade,
                }
            })
            .collect(),
    });
    let stability_s = analysis.map_or(0.0, |a| a.timing.stability_s);
    // The Krylov modes' integrations count with the trim's (the analysis's timing sums
    // their seconds).
    let krylov = analysis.and_then(|a| a.krylov.as_ref());
    let integrate_s = analysis.map_or(trim.timing.integrate_s, |a| a.timing.integrate_s);
    Report {
        case: case.name.clone(),
        kind: case.kind().name().to_string(),
        controls_are_angles: case.kind().controls_are_angles(),
        theory: setup.theory.name().to_string(),
        workers,
        blades: blade_counts(case.symmetry()).0,
        states: n,
        controls: c,
        order: n + c,
        symmetry: (!case.symmetry().is_single()).then(|| symmetry_json(case.symmetry())),
        integration: IntegrationReport {
            method: setup.integration.method.name().to_string(),
            steps_per_rev: setup.integration.steps_per_rev,
            rtol: setup.integration.rtol,
            atol: setup.integration.atol,
            interval: trim.interval,
            steps: trim.grid_steps,
            grid_steps: trim.grid_steps,
            grid_passes: trim.grid_passes,
            grid_change: trim.grid_change,
            rhs_evaluations: trim.rhs_evaluations,
        },
        newton: NewtonReport {
            tolerance: setup.newton.tolerance,
            perturbation: setup.newton.perturbation,
            max_iterations: setup.newton.max_iterations,
            jacobian: setup.newton.jacobian.name(),
            derivatives: trim.derivatives.name(),
            derivatives_note: trim.derivatives_note.clone(),
            solver: trim.solver.name(),
            gmres_iterations: trim.history.iter().map(|h| h.gmres_iterations).sum(),
        },
        trim: TrimReport {
            converged: trim.converged,
            iterations: trim.history.len(),
            residual_norm: trim.residual_norm,
            controls: trim.controls().to_vec(),
            control_names: names.controls.clone(),
            initial_state: trim.initial_state().to_vec(),
            state_names: names.states.clone(),
            jacobian_condition: analysis.map(|a| a.jacobian_condition),
            scaled_jacobian_condition: analysis.map(|a| a.scaled_jacobian_condition),
            history: history(&trim.history),
            outputs: names
                .outputs
                .iter()
                .cloned()
                .zip(trim.trim_outputs.iter().copied())
                .collect(),
            diagnosis: None,
        },
        stability,
        timing: TimingReport {
            wall_s,
            integrate_s,
            serial_s: (wall_s - integrate_s - stats.startup_s).max(0.0),
            stability_s,
            ipc_s: stats.publish_s + stats.gather_s,
            publish_s: stats.publish_s,
            gather_s: stats.gather_s,
            wait_s: stats.wait_s,
            worker_busy_s: stats.worker_busy_s.clone(),
            chunks_sent: stats.chunks_sent,
            workers_lost: stats.workers_lost,
            farm_startup_s: stats.startup_s,
            integrations: trim.integrations + krylov.map_or(0, |k| k.integrations),
            tangent_integrations: trim.tangent_integrations
                + krylov.map_or(0, |k| k.tangent_integrations),
        },
        machine: MachineReport { cores: cores() },
    }
}

/// The modulus of the frame-independent period frequency: 1/T_c per rev (T_c the common
/// period in revolutions, 1 for one rotor), as text.
pub fn period_modulus(sym: &floquet_shared::permutation::BladeShift) -> String {
    let t = sym.period_revs();
    floquet_shared::permutation::Ratio::new(t.den, t.num).map_or_else(|| "1".into(), |r| r.text())
}

/// Every rotor's blades: the total, and as text ("4" for one rotor, "4 + 2" for two).
pub fn blade_counts(sym: &floquet_shared::permutation::BladeShift) -> (usize, String) {
    let counts: Vec<usize> = sym.rotor_blocks().iter().map(|b| b.blades).collect();
    let text: Vec<String> = counts.iter().map(|c| c.to_string()).collect();
    (counts.iter().sum(), text.join(" + "))
}

/// The case summary printed before the run.
pub fn header(case: &Case, setup: &ShootingSetup, workers: usize) -> String {
    let n = case.states();
    let c = case.controls();
    let ic = &setup.integration;
    let mut s = String::new();
    let _ = writeln!(s, "case        {} ({})", case.name, case.kind());
    let sym = case.symmetry();
    let (_, counts) = blade_counts(sym);
    let rotors = if sym.rotor_blocks().len() == 1 {
        String::new()
    } else {
        format!(
            " on {} rotors (K = {})",
            sym.rotor_blocks().len(),
            sym.order()
        )
    };
    let _ = writeln!(
        s,
        "model       Q = {counts} blades{rotors}, N = {n} states, c = {c} controls, M = N + c = {}",
        n + c
    );
    let farm = if workers == 0 {
        "in-process (sequential)".to_string()
    } else {
        format!("{workers} worker processes")
    };
    let integ = if ic.method.is_adaptive() {
        format!(
            "{}, rtol {:e}, atol {:e}",
            ic.method.name(),
            ic.rtol,
            ic.atol
        )
    } else {
        format!("{}, {} steps/rev", ic.method.name(), ic.steps_per_rev)
    };
    let _ = writeln!(
        s,
        "theory      {}; {integ}; farm: {farm}; {} cores",
        setup.theory.name(),
        cores()
    );
    s
}

/// What the output can say about the integration error: fixed steps carry no estimate of
/// their own (say so, and where to get one); adaptive grids report how far the last
/// re-choice of the grid moved the trim.
fn integration_note(i: &IntegrationReport) -> String {
    let cost = format!("{} right-hand-side evaluations", i.rhs_evaluations);
    if i.method == "rk4" {
        format!(
            "integration: rk4, {} fixed steps per interval, {cost}; its error is not \
             estimated here (`floquet accuracy CASE` estimates it)",
            i.steps
        )
    } else {
        let moved = match i.grid_change {
            Some(c) if i.grid_passes > 1 => {
                format!("; re-choosing the grid at the trim moved it by {c:.1e} (relative)")
            }
            _ => String::new(),
        };
        format!(
            "integration: {} at rtol {:e}, {} grid pass(es), final grid {} steps, {cost}{moved}",
            i.method, i.rtol, i.grid_passes, i.steps
        )
    }
}

pub fn iteration_line(r: &IterationRecord) -> String {
    let opt = |v: Option<f64>, w: usize, p: usize| match v {
        Some(x) => format!("{x:>w$.p$e}"),
        None => format!("{:>w$}", "-"),
    };
    let jacobian = if r.gmres_iterations > 0 {
        format!("gmres {}", r.gmres_iterations)
    } else {
        r.jacobian.name().to_string()
    };
    format!(
        "{:>5}  {:>12.4e}  {}  {}  {:>6}  {:>4}  {:>7}  {}",
        r.iteration,
        r.residual_norm,
        opt(r.damping, 10, 3),
        opt(r.step_norm, 12, 4),
        r.trials,
        r.grid_pass,
        r.grid_steps,
        jacobian
    )
}

pub const ITERATION_HEADER: &str =
    " iter  residual ‖E‖   damping χ   step ‖χΔs‖  trials  grid    steps  jacobian";

/// Which modes the human table lists.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TableRows {
    /// Every row, not just the first [`MAX_ROWS`].
    pub all: bool,
    /// Only the modes whose frames are resolved (p read off the eigenvector): the blade
    /// modes, without the stall and wake modes.
    pub blade_only: bool,
}

/// Rows of the mode table unless `--all`.
pub const MAX_ROWS: usize = 40;

/// The human-readable body after the run.
pub fn human(report: &Report, rows: TableRows) -> String {
    let mut s = String::new();
    let t = &report.trim;
    let _ = writeln!(
        s,
        "\nNewton iteration ({} integration over T = {:.6}, {} steps)",
        report.integration.method, report.integration.interval, report.integration.grid_steps
    );
    let _ = writeln!(s, "{ITERATION_HEADER}");
    for h in &t.history {
        let rec = IterationRecord {
            iteration: h.iteration,
            residual_norm: h.residual_norm,
            damping: h.damping,
            step_norm: h.step_norm,
            trials: h.trials,
            grid_pass: h.grid_pass,
            grid_steps: h.grid_steps,
            jacobian: if h.jacobian == "broyden" {
                JacobianUpdate::Broyden
            } else {
                JacobianUpdate::Full
            },
            gmres_iterations: h.gmres_iterations,
        };
        let _ = writeln!(s, "{}", iteration_line(&rec));
    }
    if t.converged {
        let _ = writeln!(
            s,
            "converged after {} iterations: ‖E‖ = {:.3e} (tolerance {:e})",
            t.iterations, t.residual_norm, report.newton.tolerance
        );
    } else {
        let _ = writeln!(s, "NOT converged: ‖E‖ = {:.3e}", t.residual_norm);
    }
    let _ = writeln!(s, "{}", integration_note(&report.integration));
    if !t.controls.is_empty() {
        if t.converged {
            let _ = writeln!(s, "\nTrim controls");
        } else {
            let _ = writeln!(
                s,
                "\nNOT CONVERGED - controls of the last iterate (not a trim; do not use them as one)"
            );
        }
        let angles = report.controls_are_angles;
        for (name, v) in t.control_names.iter().zip(&t.controls) {
            if angles {
                let _ = writeln!(s, "  {name:<24} {v:>+.12e} rad  ({:>+.6}°)", v.to_degrees());
            } else {
                let _ = writeln!(s, "  {name:<24} {v:>+.12e}");
            }
        }
        if !t.outputs.is_empty() && angles {
            let _ = writeln!(s, "Rotor loads at the trim (interval means)");
            for (name, v) in &t.outputs {
                let _ = writeln!(s, "  {name:<24} {v:>+.9e}");
            }
        }
    }
    if let Some(st) = &report.stability {
        mode_table(&mut s, report, st, rows);
        match t.jacobian_condition.filter(|c| !c.is_nan()) {
            Some(c) => {
                let _ = writeln!(
                    s,
                    "\nReliability: cond(Φ) = {:.4e} (Eq. 32); after the Newton solve's scaling {:.4e}",
                    c,
                    t.scaled_jacobian_condition.unwrap_or(f64::NAN)
                );
            }
            None => {
                let why = if report.newton.solver == "krylov" {
                    "the Krylov solver forms no Jacobian"
                } else {
                    "the Krylov modes need no Jacobian at the trim, so none was formed there"
                };
                let _ = writeln!(s, "\nReliability: cond(Φ) not computed ({why})");
            }
        }
    }
    let nw = &report.newton;
    match (&nw.derivatives_note, nw.derivatives) {
        (Some(why), _) => {
            let _ = writeln!(
                s,
                "Derivatives: finite differences (exact ones are not available: {why})"
            );
        }
        (None, "exact") => {
            let _ = writeln!(
                s,
                "Derivatives: exact (variational equations beside each point, no difference step)"
            );
        }
        (None, _) => {
            let _ = writeln!(s, "Derivatives: finite differences (as asked)");
        }
    }
    let tm = &report.timing;
    let tangents = if tm.tangent_integrations > 0 {
        format!(" ({} of them tangent directions)", tm.tangent_integrations)
    } else {
        String::new()
    };
    let _ = writeln!(
        s,
        "Timing: wall {:.3} s = integration {:.3} s + serial {:.3} s (the stability analysis: {:.3} s of the wall); {} column integrations{tangents}",
        tm.wall_s, tm.integrate_s, tm.serial_s, tm.stability_s, tm.integrations
    );
    if report.workers > 0 {
        let busy: Vec<String> = tm.worker_busy_s.iter().map(|b| format!("{b:.3}")).collect();
        let _ = writeln!(
            s,
            "Farm: {} workers (ready in {:.3} s); IPC {:.4} s (publish {:.4} + gather {:.4}), waiting {:.3} s; worker busy [{}] s; {} chunks sent, {} workers lost",
            report.workers, tm.farm_startup_s, tm.ipc_s, tm.publish_s, tm.gather_s, tm.wait_s, busy.join(", "), tm.chunks_sent, tm.workers_lost
        );
    }
    s
}

/// The modes the table lists, in its order (row k is entry k − 1).
fn listed_modes(st: &StabilityReport, rows: TableRows) -> Vec<&ModeReport> {
    st.modes
        .iter()
        .filter(|m| m.primary)
        .filter(|m| !rows.blade_only || !m.frame_frequency.nominal)
        .collect()
}

/// A phase in degrees, or "-" where the amplitude is round-off (its phase is noise).
fn phase_text(amplitude: f64, phase: f64) -> String {
    if amplitude < 1e-9 {
        "-".into()
    } else {
        // Below the printed precision a phase is zero, not "-0.00".
        let p = if phase.abs() < 5e-3 { 0.0 } else { phase };
        format!("{p:+.2}")
    }
}

/// `floquet analyze --mode K`: the shape of the table's row K.
pub fn mode_shape_text(report: &Report, rows: TableRows, k: usize) -> Result<String, Failure> {
    let Some(st) = &report.stability else {
        return Ok(String::new());
    };
    let listed = listed_modes(st, rows);
    let Some(m) = k.checked_sub(1).and_then(|i| listed.get(i)) else {
        return Err(Failure::input(format!(
            "--mode {k}: the table has {} rows",
            listed.len()
        )));
    };
    let mut s = String::new();
    let ff = &m.frame_frequency;
    let freq = if ff.nominal {
        format!(
            "{:.5} per rev mod {}",
            m.period_frequency, st.period_modulus
        )
    } else {
        format!(
            "{:+.5} per rev rotating, {:+.5} nonrotating, p = {:+}",
            ff.rotating, ff.nonrotating, m.phase_index
        )
    };
    let _ = writeln!(
        s,
        "\nMode {k}{}: damping σ = {:+.5e} per rev, {freq}",
        m.label
            .as_ref()
            .map_or(String::new(), |l| format!(" ({l})")),
        m.damping
    );
    let Some(reference) = &m.shape_reference else {
        let _ = writeln!(s, "  no displacement state moves in this mode");
        return Ok(s);
    };
    let _ = writeln!(
        s,
        "Shape at ψ = 0 (the right eigenvector over the displacement states, scaled by {}: \
         amplitude 1, phase 0; phases in degrees)",
        reference
    );
    let _ = writeln!(s, "  {:<28} {:>10} {:>9}", "state", "amplitude", "phase");
    for e in &m.shape {
        let _ = writeln!(
            s,
            "  {:<28} {:>10.5} {:>9}",
            e.state,
            e.amplitude,
            phase_text(e.amplitude, e.phase)
        );
    }
    if !m.multiblade.is_empty() {
        let _ = writeln!(
            s,
            "Multiblade components (collective (1/Q)Σu_q, cosine and sine (2/Q)Σu_q cos/sin nψ_q, \
             differential (1/Q)Σu_q(−1)^(q−1); ψ_q = 2π(q−1)/Q)"
        );
        let _ = writeln!(
            s,
            "  {:<20} {:<14} {:>10} {:>9}",
            "coordinate", "component", "amplitude", "phase"
        );
        for e in &m.multiblade {
            let _ = writeln!(
                s,
                "  {:<20} {:<14} {:>10.5} {:>9}",
                e.dof,
                e.component,
                e.amplitude,
                phase_text(e.amplitude, e.phase)
            );
        }
    }
    Ok(s)
}

/// The mode table: one row per conjugate pair (its primary member) and per real
/// eigenvalue, least damped first, then the legend of its flags and the verdict.
fn mode_table(s: &mut String, report: &Report, st: &StabilityReport, rows: TableRows) {
    let classical = report.theory == "classical";
    let matrix = if classical {
        "FTM eigenvalue z"
    } else {
        "EFTM eigenvalue z̄"
    };
    let _ = writeln!(
        s,
        "\nModes, least damped first ({matrix}; damping σ and frequencies per rev, Eq. 15 with \
         Q = {}; ζ = −σ/|σ + iω_rot|; the rotating (blade) frame frequency ≥ 0 and the \
         nonrotating (multiblade) one = rotating + p, negative for a backward whirl)",
        st.symmetry_order
    );
    let (re, im) = if classical {
        ("Re z", "Im z")
    } else {
        ("Re z̄", "Im z̄")
    };
    let _ = writeln!(
        s,
        "{:>4}  {:>13} {:>13}  {:>12}  {:>9}  {:>8}  {:<8}  {:>10}  {:>10}  {:>3}  {:>4}  {:>10}  {:>9}  mode",
        "#", re, im, "damping σ", "ζ", "± tol", "verdict", "f rotating", "f nonrot.", "p", "j",
        "condition", "residual"
    );
    let primary: Vec<&ModeReport> = st.modes.iter().filter(|m| m.primary).collect();
    let listed = listed_modes(st, rows);
    let cap = if rows.all { usize::MAX } else { MAX_ROWS };
    let modulus = &st.period_modulus;
    for (i, m) in listed.iter().take(cap).enumerate() {
        let ff = &m.frame_frequency;
        let frames = if ff.nominal {
            format!("{:>22}", format!("{:.5} mod {modulus}", m.period_frequency))
        } else {
            format!("{:>+10.5}  {:>+10.5}", ff.rotating, ff.nonrotating)
        };
        let verdict = match m.verdict {
            "unstable" => "UNSTABLE",
            v => v,
        };
        let _ = writeln!(
            s,
            "{:>4}  {:>+13.6e} {:>+13.6e}  {:>+12.5e}  {:>+9.2e}  {:>8.1e}  {:<8}  {frames}  {:>3}  {:>4}  {:>10.4}  {:>9.2e}{}{:<3} {}",
            i + 1,
            m.eigenvalue[0],
            m.eigenvalue[1],
            m.damping,
            m.damping_ratio,
            m.damping_tolerance,
            verdict,
            if ff.nominal {
                "~".to_string()
            } else {
                format!("{:+}", m.phase_index)
            },
            m.harmonic,
            m.condition,
            m.residual,
            if m.residual > m.residual_bound { '!' } else { ' ' },
            m.cluster
                .as_ref()
                .map_or(String::new(), |c| format!("c{}", c.size)),
            m.label.clone().unwrap_or_else(|| m.dominant_state.clone())
        );
    }
    // Each pair has one member that is not primary; the other primaries stand alone.
    let pairs = st.modes.len() - primary.len();
    let _ = writeln!(
        s,
        "   {} eigenvalues: {pairs} conjugate pairs (one row each) and {} real",
        st.modes.len(),
        primary.len() - pairs
    );
    if listed.len() > cap {
        let _ = writeln!(
            s,
            "   … {} more rows not shown (--all lists them; every eigenvalue is in --json)",
            listed.len() - cap
        );
    }
    if let Some(k) = &st.krylov {
        let z = if classical { "|z|" } else { "|z̄|" };
        let _ = writeln!(
            s,
            "   Krylov-Schur: the {} eigenvalues of largest {z} ({} asked for; {} tangent \
             directions, basis {}, {} restarts), {} of them converged to ‖F x − z x‖ ≤ {:.1e}",
            k.computed, k.wanted, k.applications, k.basis, k.restarts, k.converged, k.tolerance
        );
        match (st.bound, st.damping_bound) {
            (Some(b), Some(d)) => {
                let _ = writeln!(
                    s,
                    "   every mode not listed has {z} ≤ {b:.6e}, i.e. damping σ ≤ {d:+.5e} per \
                     rev (the next Ritz value: {z} ≈ {:.4e}); condition numbers are estimates \
                     (left vectors from the Krylov space)",
                    k.next_estimate
                );
            }
            _ => {
                let _ = writeln!(
                    s,
                    "   NOT every computed pair converged (!): no statement about the modes not \
                     listed; raise --modes or check the integration"
                );
            }
        }
    }
    if rows.blade_only && listed.len() < primary.len() {
        let _ = writeln!(
            s,
            "   {} modes whose frames are not resolved (stall, wake) left out by --blade-modes",
            primary.len() - listed.len()
        );
    }
    if listed.iter().take(cap).any(|m| m.frame_frequency.nominal) {
        let _ = writeln!(
            s,
            "   ~: p cannot be read off the eigenvector (wake, stall, real multipliers of odd-Q \
             rotors, rotors at different speeds): only the frame-independent frequency \
             arg z/(2π T_c) of the period multiplier is printed, modulo {modulus} per rev, and ζ \
             uses it"
        );
    }
    let clustered = st.modes.iter().filter(|m| m.cluster.is_some()).count();
    if clustered > 0 {
        let _ = writeln!(
            s,
            "   c<k>: {clustered} modes in clusters of k near-equal eigenvalues (within √ε‖F‖); \
             their vectors are a checked basis of the cluster's invariant subspace"
        );
    }
    let unreliable = st
        .modes
        .iter()
        .filter(|m| m.residual > m.residual_bound)
        .count();
    if unreliable > 0 {
        let _ = writeln!(
            s,
            "   !: {unreliable} eigenpairs above the backward-stable residual bound 64nε‖F‖/|z̄|: \
             their vectors (j, frequency, label, condition, dominant state) are unreliable"
        );
    }
    let _ = writeln!(
        s,
        "   ± tol: the damping's error bound, κ·(backward error + integration error of the \
         matrix)/|z̄| over the interval (+ the RK4 truncation |λ|⁵h⁴/120); neutral: |σ| ≤ tol"
    );
    let name = |m: &ModeReport| m.label.clone().unwrap_or_else(|| m.dominant_state.clone());
    // Verdicts of converged modes: an unconverged Krylov pair's decides nothing.
    let count = |v: &str| {
        primary
            .iter()
            .filter(|m| m.converged && m.verdict == v)
            .count()
    };
    if st.verdict == "undetermined" {
        let _ = writeln!(
            s,
            "\nStability: UNDETERMINED - {} of the {} computed eigenvalues did not converge, \
             so their σ is not a damping and nothing is known of the modes not listed \
             (--modes all computes every mode densely)",
            st.modes.iter().filter(|m| !m.converged).count(),
            st.modes.len()
        );
        return;
    }
    if let Some(m) = st.least_damped.map(|i| &st.modes[i]) {
        let least = format!(
            "least damped: {} (σ = {:+.5e} ± {:.1e}, ζ = {:+.3e})",
            name(m),
            m.damping,
            m.damping_tolerance,
            m.damping_ratio
        );
        let _ = match st.verdict {
            "unstable" => writeln!(
                s,
                "\nStability: UNSTABLE - {} mode(s) with σ above their tolerance; {least}",
                count("unstable")
            ),
            "neutral" => writeln!(
                s,
                "\nStability: NEUTRAL within tolerance - {} mode(s) with |σ| ≤ their tolerance, \
                 none above it; {least}",
                count("neutral")
            ),
            _ => writeln!(
                s,
                "\nStability: stable - every mode's σ is below −tol; {least}"
            ),
        };
    }
}

/// The symmetry as JSON: T_c and ΔT (as fractions of 2π and in radians), K = T_c/ΔT, and
/// each rotor's blades, states per blade, speed, blade shift k_r over ΔT and state range.
pub fn symmetry_json(sym: &floquet_shared::permutation::BladeShift) -> serde_json::Value {
    let rotors: Vec<serde_json::Value> = sym
        .rotor_blocks()
        .iter()
        .enumerate()
        .map(|(i, b)| {
            serde_json::json!({"rotor": i + 1, "blades": b.blades,
                "states_per_blade": b.states_per_blade, "speed": b.speed.text(),
                "shift": b.shift, "states": [b.range().start, b.range().end]})
        })
        .collect();
    serde_json::json!({
        "period_revs": sym.period_revs().text(),
        "period": sym.period(),
        "fast_interval_revs": sym.interval_revs().text(),
        "fast_interval": sym.fast_interval(),
        "order": sym.order(),
        "rotors": rotors,
    })
}
