//! Shooting with damped Newton iteration for the periodic trim (the paper's Eqs. 23-31).
//!
//! Unknown s = [x(0); c] (M = N + c). The error vector is
//! E(s) = [x(T) − P x(0); δ] with T = ΔT = 2π/Q and P the blade shift of Eq. (22) for the
//! fast theory (Eq. 27), or T = 2π and P = I for the classical theory (Eq. 11). Each
//! iteration forms the Jacobian Φ = ∂E/∂s through one farm call and steps
//! s ← s − χ Φ⁻¹ E (Eq. 28) with the damping χ halved until the residual norm decreases.
//! Φ is exact by default ([`Derivatives::Exact`]: tangent batches, the variational
//! equations integrated beside the point, docs/derivatives.md); the paper's forward
//! differences of the M + 1 columns of X (Eqs. 26, 30) and central differences remain
//! (`Derivatives`), and between full Jacobians a Broyden update may stand in
//! ([`JacobianUpdate`]).

use crate::columns::{ColumnBatch, ColumnError, ColumnResults, IntegrationPlan, ShootingOde};
use crate::farm::{check_stop, Farm, FarmError};
use crate::integrate::{adaptive_grid, AdaptiveError, Grid, IntegrationConfig, Probes, Tolerances};
use crate::permutation::BladeShift;
use crate::system::PeriodicSystem;
use faer::linalg::solvers::Solve;
use faer::Mat;
use std::f64::consts::PI;
use std::ops::ControlFlow;
use std::time::Instant;

/// Watches a trim solution: sees every Newton iteration as it is recorded, and may end the
/// run after a step (`ControlFlow::Break`), which then stops with
/// [`StopReason::Stopped`] and the iterate reached. A Break at a record that reports
/// convergence ends nothing: the pass is done. Closures
/// `FnMut(&IterationRecord) -> ControlFlow<()>` are observers.
pub trait Observer {
    fn iteration(&mut self, record: &IterationRecord) -> ControlFlow<()>;
}

impl<F: FnMut(&IterationRecord) -> ControlFlow<()>> Observer for F {
    fn iteration(&mut self, record: &IterationRecord) -> ControlFlow<()> {
        self(record)
    }
}

/// An observer that watches nothing and never stops the run.
pub struct NoObserver;

impl Observer for NoObserver {
    fn iteration(&mut self, _: &IterationRecord) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
}

/// Classical (integrate through 2π, P = I) or fast (through ΔT = 2π/Q, P of Eq. 22).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Theory {
    Fast,
    Classical,
}

impl Theory {
    pub fn name(self) -> &'static str {
        match self {
            Theory::Fast => "fast",
            Theory::Classical => "classical",
        }
    }
}

/// Newton settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonConfig {
    pub max_iterations: usize,
    /// Converged when ‖E‖₂ ≤ tolerance.
    pub tolerance: f64,
    /// Relative forward-difference step: εᵢ = perturbation · max(|sᵢ|, 1).
    pub perturbation: f64,
    /// The line search gives up below this damping χ.
    pub min_damping: f64,
    /// How the converged Jacobian (and so the EFTM) is built.
    pub stability_jacobian: StabilityJacobian,
    /// Relative step of the central differences: εᵢ = central_perturbation · max(|sᵢ|, 1).
    pub central_perturbation: f64,
    /// How the Newton Jacobian is kept up to date between iterations.
    pub jacobian: JacobianUpdate,
    /// Where Jacobians come from: the variational equations (exact) or differences.
    pub derivatives: Derivatives,
    /// How each Newton step is solved: the full Jacobian (dense LU) or GMRES on
    /// directional derivatives (matrix-free).
    pub solver: Solver,
}

/// How the Newton system J Δ = E is solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Solver {
    /// Dense below [`KRYLOV_SOLVER_THRESHOLD`] unknowns M, Krylov from it.
    Auto,
    /// The M × M Jacobian (M tangent directions or M + 1 difference columns), LU.
    Dense,
    /// Newton-Krylov: GMRES on diag(Pᵀ, I) J Δ = diag(Pᵀ, I) E, each application one
    /// directional derivative (one tangent direction); nothing of size M² is formed.
    Krylov,
}

impl Solver {
    pub fn name(self) -> &'static str {
        match self {
            Solver::Auto => "auto",
            Solver::Dense => "dense",
            Solver::Krylov => "krylov",
        }
    }

    pub const ALL: [Solver; 3] = [Solver::Auto, Solver::Dense, Solver::Krylov];

    /// The solver a run of M unknowns uses.
    pub fn resolve(self, m: usize) -> Solver {
        match self {
            Solver::Auto if m >= KRYLOV_SOLVER_THRESHOLD => Solver::Krylov,
            Solver::Auto => Solver::Dense,
            other => other,
        }
    }

    pub fn from_name(s: &str) -> Option<Solver> {
        Solver::ALL.into_iter().find(|m| m.name() == s)
    }
}

/// The order from which `ModeMethod::Auto` computes the least damped modes by Krylov-Schur:
/// below it the dense eigenanalysis is faster (docs/large-models.md has the measurements).
pub const KRYLOV_THRESHOLD: usize = 1000;

/// The order from which `Solver::Auto` solves the Newton steps matrix-free. At M = 1994
/// the dense solver (Broyden updates, eight directions per chunk) was still faster (70 s
/// against 81 s); at M = 9394 a dense Jacobian alone is about ten minutes of integration
/// and 0.7 GB: the crossover lies between, and this is a choice inside it.
pub const KRYLOV_SOLVER_THRESHOLD: usize = 4000;

/// Most GMRES applications per Newton step.
pub const MAX_GMRES_ITERATIONS: usize = 400;

/// How a Jacobian of the shooting map is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Derivatives {
    /// The variational equations integrated beside the point (`PeriodicSystem::tangent_block`):
    /// the exact derivative of the discrete shooting map, M directions per Jacobian and no
    /// difference step. Systems without a tangent model fall back to `FiniteDifference`
    /// (the solution says so).
    Exact,
    /// The paper's difference quotients: forward in Newton (Eq. 26), forward or central for
    /// stability (`stability_jacobian`).
    FiniteDifference,
}

impl Derivatives {
    pub fn name(self) -> &'static str {
        match self {
            Derivatives::Exact => "exact",
            Derivatives::FiniteDifference => "finite-difference",
        }
    }
}

/// The Jacobian of each Newton iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianUpdate {
    /// A fresh forward-difference Jacobian every iteration (M + 1 columns; the paper's).
    Full,
    /// Broyden's rank-one update after a full step that at least halved ‖E‖ (one column,
    /// the trial point, per iteration); a fresh Jacobian otherwise.
    Broyden,
}

impl JacobianUpdate {
    pub fn name(self) -> &'static str {
        match self {
            JacobianUpdate::Full => "full",
            JacobianUpdate::Broyden => "broyden",
        }
    }
}

/// The converged Jacobian, from which the EFTM and the reliability figures come.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StabilityJacobian {
    /// The forward-difference Jacobian of the converged cycle (the paper's procedure;
    /// error O(ε) ≈ 1e-7).
    Forward,
    /// Rebuilt by central differences at the converged point (2M more integrations;
    /// error O(ε²) ≈ 1e-10).
    Central,
}

impl StabilityJacobian {
    pub fn name(self) -> &'static str {
        match self {
            StabilityJacobian::Forward => "forward",
            StabilityJacobian::Central => "central",
        }
    }
}

impl Default for NewtonConfig {
    fn default() -> Self {
        NewtonConfig {
            max_iterations: 30,
            tolerance: 1e-11,
            perturbation: 1e-7,
            min_damping: 1.0 / 1024.0,
            stability_jacobian: StabilityJacobian::Central,
            central_perturbation: 1e-5,
            // 30-50 % fewer column integrations on every shipped case (docs/results.md, "What is computed").
            jacobian: JacobianUpdate::Broyden,
            derivatives: Derivatives::Exact,
            solver: Solver::Auto,
        }
    }
}

/// Everything the shooting method needs besides the system and the farm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShootingSetup {
    pub theory: Theory,
    pub integration: IntegrationConfig,
    pub newton: NewtonConfig,
}

impl Default for ShootingSetup {
    /// Fast theory, RK4 at 360 steps per rev, the default Newton settings.
    fn default() -> Self {
        ShootingSetup {
            theory: Theory::Fast,
            integration: IntegrationConfig::default(),
            newton: NewtonConfig::default(),
        }
    }
}

/// One Newton iteration, as observers see it.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationRecord {
    /// 0-based iteration (one Jacobian batch each).
    pub iteration: usize,
    /// ‖E(sₖ)‖₂.
    pub residual_norm: f64,
    /// The damping χ of the step taken from this iterate (None at convergence).
    pub damping: Option<f64>,
    /// ‖χ Φ⁻¹ E‖₂ of that step.
    pub step_norm: Option<f64>,
    /// Residual evaluations of the line search (1 when the full step was accepted).
    pub trials: usize,
    /// The grid pass (0-based) this iteration belongs to; adaptive methods re-choose the
    /// grid at each pass's converged trim, fixed-step methods have one pass.
    pub grid_pass: usize,
    /// Steps of the grid the iteration was integrated on.
    pub grid_steps: usize,
    /// The Jacobian the iteration's step came from: `Full` (forward differences at this
    /// iterate) or `Broyden` (the previous one, updated).
    pub jacobian: JacobianUpdate,
    /// With the Krylov solver: the GMRES applications of this step (0 for dense).
    pub gmres_iterations: usize,
}

/// Timing split of a trim solution.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShootingTiming {
    /// Wall time inside `Farm::integrate`.
    pub integrate_s: f64,
    /// Everything else in the Newton loop: adaptive grid selection, Jacobian assembly,
    /// scaling, LU, line-search bookkeeping.
    pub serial_s: f64,
}

/// The result of the shooting method.
#[derive(Clone, Debug)]
pub struct TrimSolution {
    pub theory: Theory,
    pub converged: bool,
    /// N, states.
    pub states: usize,
    /// s = [x(0); c] of the last iterate.
    pub s: Vec<f64>,
    pub residual_norm: f64,
    /// E(s) itself: the periodicity error x(T) − P x(0) (N rows) then the trim error δ
    /// (c rows), what [`crate::diagnosis`] reads when the trim fails.
    pub residual: Vec<f64>,
    /// Interval means of the trim integrands at s (e.g. C_T, C_H, C_Y, C_l, C_m).
    pub trim_outputs: Vec<f64>,
    pub history: Vec<IterationRecord>,
    /// ∂[x(T); δ]/∂s at the last iterate (M × M): its leading N × N block Φ11 converges to
    /// the transition matrix φ(T). Empty (0 × 0) with the Krylov solver, which never
    /// forms it.
    pub phi: Mat<f64>,
    /// The solver of the Newton steps.
    pub solver: Solver,
    /// The grid of the last pass (the converged trim's columns were integrated on it).
    pub grid: Grid,
    /// The Newton Jacobian Φ − [P 0; 0 0] (Eq. 26).
    pub jacobian: Mat<f64>,
    /// Row and column scales (powers of two) of the Newton solve: `diag(r) J diag(c)`.
    pub row_scale: Vec<f64>,
    pub col_scale: Vec<f64>,
    /// Forward-difference steps εᵢ actually applied (zeros for an exact Φ).
    pub perturbations: Vec<f64>,
    /// Where `phi` and the Newton Jacobians came from, and, when exact derivatives were
    /// asked for but the system has none, why not.
    pub derivatives: Derivatives,
    pub derivatives_note: Option<String>,
    /// Real (unpadded) column integrations done, points and directions alike.
    pub integrations: usize,
    /// Of those, tangent directions (integrated through the variational equations, each
    /// chunk of them beside its point).
    pub tangent_integrations: usize,
    /// Shooting interval T.
    pub interval: f64,
    /// The integration settings the columns were integrated with.
    pub integration: crate::integrate::IntegrationConfig,
    /// Steps of the last grid.
    pub grid_steps: usize,
    /// Grids used (1 for fixed-step methods).
    pub grid_passes: usize,
    /// Adaptive methods: the relative trim change max |Δs_i|/max(|s_i|, 1) caused by the
    /// last re-choice of the grid (None when the grid was never re-chosen).
    pub grid_change: Option<f64>,
    /// Column right-hand-side evaluations, grid selection included.
    pub rhs_evaluations: usize,
    pub timing: ShootingTiming,
}

impl TrimSolution {
    pub fn initial_state(&self) -> &[f64] {
        &self.s[..self.states]
    }

    pub fn controls(&self) -> &[f64] {
        &self.s[self.states..]
    }

    /// Φ11, the converged estimate of φ(T) (0 × 0 when the Krylov solver formed no Φ).
    pub fn phi11(&self) -> Mat<f64> {
        if self.phi.nrows() == 0 {
            return Mat::zeros(0, 0);
        }
        let n = self.states;
        self.phi.subrows(0, n).subcols(0, n).to_owned()
    }

    /// The Newton system after row/column equilibration.
    pub fn scaled_jacobian(&self) -> Mat<f64> {
        let m = self.jacobian.nrows();
        Mat::from_fn(m, m, |i, j| {
            self.row_scale[i] * self.jacobian[(i, j)] * self.col_scale[j]
        })
    }
}

/// Why the shooting method stopped without a trim.
#[derive(Debug)]
#[non_exhaustive]
pub enum ShootingError {
    /// The farm failed, or the unperturbed column went non-finite.
    Farm(FarmError),
    /// The adaptive method could not choose a grid.
    Grid(AdaptiveError),
    /// The setup cannot be run (e.g. steps per rev not a multiple of Q).
    Setup(SetupError),
    /// Newton did not reach the tolerance; the solution holds the last iterate, its
    /// Jacobian and the history.
    NotConverged {
        reason: StopReason,
        solution: Box<TrimSolution>,
    },
}

/// Why Newton stopped short of the tolerance.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum StopReason {
    /// `max_iterations` Jacobians without reaching ‖E‖ ≤ tolerance.
    MaxIterations {
        iterations: usize,
        tolerance: f64,
        residual: f64,
    },
    /// Halving χ down to `min_damping` found no sufficient decrease of ‖E‖.
    LineSearchFailed { residual: f64, min_damping: f64 },
    /// The Newton direction is not finite: the Jacobian is singular.
    SingularJacobian,
    /// E(s) itself is not finite.
    NonFiniteResidual,
    /// Adaptive methods: re-choosing the grid at the converged trim still moved it by more
    /// than `settle` after `passes` grids.
    GridNotSettled {
        passes: usize,
        change: f64,
        settle: f64,
    },
    /// An observer asked to stop after this iteration.
    Stopped { iteration: usize },
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::MaxIterations {
                iterations,
                tolerance,
                residual,
            } => write!(
                f,
                "{iterations} iterations without reaching ‖E‖ ≤ {tolerance:e} (last ‖E‖ = {residual:.3e})"
            ),
            StopReason::LineSearchFailed {
                residual,
                min_damping,
            } => write!(
                f,
                "the line search found no decrease of ‖E‖ = {residual:.3e} down to damping {min_damping:e}"
            ),
            StopReason::SingularJacobian => f.write_str("the Newton Jacobian is singular"),
            StopReason::NonFiniteResidual => f.write_str("the residual is not finite"),
            StopReason::GridNotSettled {
                passes,
                change,
                settle,
            } => write!(
                f,
                "the adaptive grid did not settle in {passes} passes: re-choosing it at the \
                 converged trim still moved the trim by {change:.3e} (relative; settled means \
                 ≤ √rtol = {settle:.1e}); tighten --rtol"
            ),
            StopReason::Stopped { iteration } => {
                write!(f, "stopped by the observer after iteration {iteration}")
            }
        }
    }
}

/// A setup the shooting method cannot run.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SetupError {
    /// Fixed-step methods: steps per rev must be a positive multiple of Q (with several
    /// rotors, of the denominator of ΔT/2π).
    StepsPerRev { steps_per_rev: usize, blades: usize },
    /// The fast theory was asked of a system it does not apply to (the reason).
    FastUnsupported(String),
    /// The start point has the wrong length.
    StartLength {
        what: &'static str,
        expected: usize,
        found: usize,
    },
}

impl std::fmt::Display for SetupError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SetupError::StepsPerRev {
                steps_per_rev,
                blades,
            } => write!(
                f,
                "steps per rev: expected a positive multiple of {blades} (the blade count, or \
                 with several rotors the denominator of ΔT/2π: fast and classical runs share \
                 one step size), found {steps_per_rev}"
            ),
            SetupError::StartLength {
                what,
                expected,
                found,
            } => write!(f, "start point: {found} {what} for a system of {expected}"),
            SetupError::FastUnsupported(why) => write!(
                f,
                "--theory fast does not apply: {why}; use the classical theory (the default \
                 for this case)"
            ),
        }
    }
}

impl std::error::Error for SetupError {}

impl std::fmt::Display for ShootingError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ShootingError::Farm(e) => write!(f, "{e}"),
            ShootingError::Grid(e) => write!(f, "adaptive step selection failed: {e}"),
            ShootingError::Setup(e) => write!(f, "{e}"),
            ShootingError::NotConverged { reason, .. } => {
                write!(f, "Newton iteration did not converge: {reason}")
            }
        }
    }
}

impl std::error::Error for ShootingError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ShootingError::Farm(e) => Some(e),
            ShootingError::Grid(e) => Some(e),
            ShootingError::Setup(e) => Some(e),
            ShootingError::NotConverged { .. } => None,
        }
    }
}

/// The shooting interval T, its permutation, and how grids are made.
struct Interval<'a, S: PeriodicSystem> {
    system: &'a S,
    shift: BladeShift,
    t_end: f64,
    setup: ShootingSetup,
    fixed: Option<Grid>,
    /// The derivatives in use: the setup's, unless the system has no tangents.
    exact: bool,
}

impl<'a, S: PeriodicSystem> Interval<'a, S> {
    fn new(system: &'a S, setup: ShootingSetup) -> Result<Self, ShootingError> {
        let n = system.states();
        let sym = system.symmetry();
        if let (Theory::Fast, Some(why)) = (setup.theory, system.fast_unsupported()) {
            return Err(ShootingError::Setup(SetupError::FastUnsupported(why)));
        }
        // The shooting interval, ΔT (fast) or T_c (classical), as a fraction of 2π.
        let (shift, revs) = match setup.theory {
            Theory::Fast => (sym.clone(), sym.interval_revs()),
            Theory::Classical => (BladeShift::identity(n), sym.period_revs()),
        };
        let spr = setup.integration.steps_per_rev;
        let q = sym.step_multiple();
        if spr == 0 || !spr.is_multiple_of(q) {
            return Err(ShootingError::Setup(SetupError::StepsPerRev {
                steps_per_rev: spr,
                blades: q,
            }));
        }
        // 2π·p/q in this order: 2π/Q exactly as for one rotor.
        let t_end = 2.0 * PI * revs.num as f64 / revs.den as f64;
        let steps = spr / revs.den as usize * revs.num as usize;
        let fixed =
            (!setup.integration.method.is_adaptive()).then(|| Grid::uniform(0.0, t_end, steps));
        let exact = setup.newton.derivatives == Derivatives::Exact
            && system.tangent_unsupported().is_none();
        Ok(Interval {
            system,
            shift,
            t_end,
            setup,
            fixed,
            exact,
        })
    }

    /// The grid on which batches near `s` are integrated, and the column right-hand sides
    /// choosing it cost: uniform for RK4; for the adaptive methods the grid error control
    /// picks for s with probes along directions w_1 … w_p ([`probe_directions`]), so it
    /// resolves the base trajectory and its sensitivity alike. With exact derivatives the
    /// probes are tangent directions (a tangent chunk: s and CHUNK_WIDTH directions through
    /// the variational equations, the same cost as any chunk of a Jacobian); otherwise the
    /// block [s, s + δ w_1, …, s + δ w_p] ([`probe_block`]) of solutions, whose right-hand
    /// sides cost the rotor 2.3 times its tangent lanes (measured at M = 534). A function of
    /// s alone.
    fn grid(&self, s: &[f64]) -> Result<(Grid, usize), ShootingError> {
        if let Some(g) = &self.fixed {
            return Ok((g.clone(), 0));
        }
        let n = self.system.states();
        let k = self.system.trim_integrands();
        let (block, width, probes) = if self.exact {
            // Padded with zero directions to a whole tangent chunk, the width every
            // system's variational right-hand side is integrated at.
            let lanes = crate::columns::CHUNK_WIDTH;
            let mut block = s.to_vec();
            block.extend_from_slice(&probe_directions(s, lanes));
            block.resize(s.len() * (1 + lanes), 0.0);
            (block, 1 + lanes, Probes::Tangents)
        } else {
            let (block, width) = probe_block(s, PROBES, PROBE_STEP);
            (block, width, Probes::Differences(PROBE_STEP))
        };
        let rows = s.len();
        let nc = rows - n;
        let mut controls = Vec::with_capacity(nc * width);
        let mut y0 = Vec::with_capacity((n + k) * width);
        for col in block.chunks(rows) {
            y0.extend_from_slice(&col[..n]);
            y0.extend(std::iter::repeat_n(0.0, k));
            controls.extend_from_slice(&col[n..]);
        }
        let ode = ShootingOde {
            system: self.system,
            controls: &controls,
            tangent: probes == Probes::Tangents,
        };
        let ic = self.setup.integration;
        let tol = Tolerances {
            rtol: ic.rtol,
            atol: ic.atol,
            h0: 2.0 * PI / ic.steps_per_rev as f64,
            max_steps: MAX_ADAPTIVE_STEPS,
        };
        let g = adaptive_grid(&ode, ic.method, &y0, width, probes, 0.0, self.t_end, tol)
            .map_err(ShootingError::Grid)?;
        Ok((g.grid, g.rhs_evaluations))
    }

    /// E(s) from the result column `y = [x(T); means]`.
    fn residual(&self, s: &[f64], y: &[f64]) -> Vec<f64> {
        let n = self.system.states();
        let nc = self.system.controls();
        let mut e = vec![0.0; n + nc];
        let mut px = vec![0.0; n];
        self.shift.apply(&s[..n], &mut px);
        for i in 0..n {
            e[i] = y[i] - px[i];
        }
        self.system.trim_error(&y[n..], &s[n..], &mut e[n..]);
        e
    }

    /// [x(T); δ] (the solution vector y of Eq. 25).
    fn solution_vector(&self, s: &[f64], y: &[f64]) -> Vec<f64> {
        let n = self.system.states();
        let nc = self.system.controls();
        let mut v = vec![0.0; n + nc];
        v[..n].copy_from_slice(&y[..n]);
        self.system.trim_error(&y[n..], &s[n..], &mut v[n..]);
        v
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Power-of-two scale that brings `m` near 1 (exact in floating point).
fn pow2_scale(m: f64) -> f64 {
    if m > 0.0 && m.is_finite() {
        (-(m.log2().round())).exp2()
    } else {
        1.0
    }
}

/// Counts wall time spent inside the farm, and the work it did.
struct TimedFarm<'f> {
    farm: &'f mut dyn Farm,
    seconds: f64,
    integrations: usize,
    tangent_integrations: usize,
    /// Column right-hand sides (real columns, padding not counted; a tangent direction
    /// counts as one).
    rhs_evaluations: usize,
}

impl TimedFarm<'_> {
    fn run(&mut self, plan: &IntegrationPlan, b: &ColumnBatch) -> Result<ColumnResults, FarmError> {
        let t = Instant::now();
        let r = self.farm.integrate(plan, b);
        self.seconds += t.elapsed().as_secs_f64();
        self.integrations += b.count;
        if b.base.is_some() {
            self.tangent_integrations += b.count;
        }
        self.rhs_evaluations += b.count * plan.grid.steps() * plan.method.stages();
        r
    }
}

/// Most steps an adaptive grid may take across one shooting interval.
pub const MAX_ADAPTIVE_STEPS: usize = 200_000;

/// The block [s, s + δ w_1, …, s + δ w_p] of the adaptive step selection, column-major
/// with s.len() rows, and its width. With M ≤ p the probes are the Jacobian's own
/// directions w_j = max(|s_j|, 1) e_j; otherwise p fixed pseudo-random directions with
/// entries ±[0.5, 1]·max(|s_i|, 1), which excite every state and control (a function of
/// s and the constants only, so every run and every farm sees the same grid).
pub fn probe_block(s: &[f64], probes: usize, delta: f64) -> (Vec<f64>, usize) {
    let m = s.len();
    let p = probes.min(m);
    let mut block = s.to_vec();
    let mut draw = ProbeDraw::new();
    for j in 0..p {
        let start = block.len();
        block.extend_from_slice(s);
        let col = &mut block[start..];
        if m <= probes {
            col[j] += delta * s[j].abs().max(1.0);
        } else {
            for (i, v) in col.iter_mut().enumerate() {
                let (sign, mag) = draw.next();
                *v += delta * sign * mag * s[i].abs().max(1.0);
            }
        }
    }
    (block, p + 1)
}

/// The directions w_1 … w_p of [`probe_block`] themselves, column-major (the tangent
/// probes of the step selection). `probe_block` keeps its own product order
/// (δ·sign·mag·max rather than δ·w) so the difference probes' grids keep their bits.
pub fn probe_directions(s: &[f64], probes: usize) -> Vec<f64> {
    let m = s.len();
    let p = probes.min(m);
    let mut dirs = vec![0.0; m * p];
    let mut draw = ProbeDraw::new();
    for (j, col) in dirs.chunks_mut(m).enumerate() {
        if m <= probes {
            col[j] = s[j].abs().max(1.0);
        } else {
            for (i, v) in col.iter_mut().enumerate() {
                let (sign, mag) = draw.next();
                *v = sign * mag * s[i].abs().max(1.0);
            }
        }
    }
    dirs
}

/// The probes' fixed pseudo-random sequence (xorshift64*: no dependence on anything but
/// its seed): a sign and a magnitude in [0.5, 1) per entry.
struct ProbeDraw(u64);

impl ProbeDraw {
    fn new() -> ProbeDraw {
        ProbeDraw(0x9E37_79B9_7F4A_7C15)
    }

    fn next(&mut self) -> (f64, f64) {
        let state = &mut self.0;
        *state ^= *state >> 12;
        *state ^= *state << 25;
        *state ^= *state >> 27;
        let r = (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        let sign = if r < 0.5 { -1.0 } else { 1.0 };
        (sign, 0.5 + (2.0 * r).fract() * 0.5)
    }
}

/// The Jacobian at the converged iterate.
struct Linearization {
    phi: Mat<f64>,
    eps: Vec<f64>,
}

impl<S: PeriodicSystem> Interval<'_, S> {
    /// Eqs. (29)-(31), (26): the M perturbed columns and s itself; returns E(s) and Φ
    /// by forward differences.
    fn forward(
        &self,
        farm: &mut TimedFarm,
        s: &[f64],
        plan: &IntegrationPlan,
    ) -> Result<(Vec<f64>, Linearization, Vec<f64>), ShootingError> {
        let m = s.len();
        let rel = self.setup.newton.perturbation;
        let mut data = Vec::with_capacity(m * (m + 1));
        let mut eps = Vec::with_capacity(m);
        for i in 0..m {
            let mut col = s.to_vec();
            col[i] = s[i] + rel * s[i].abs().max(1.0);
            eps.push(col[i] - s[i]); // the step actually representable
            data.extend_from_slice(&col);
        }
        data.extend_from_slice(s);
        let batch = ColumnBatch::new(m, m + 1, data);
        let res = farm.run(plan, &batch).map_err(ShootingError::Farm)?;
        let y_nom = res.column(m);
        let e = self.residual(s, y_nom);
        let base = self.solution_vector(s, y_nom);
        let mut phi = Mat::<f64>::zeros(m, m);
        for (i, &ei) in eps.iter().enumerate() {
            let yi = self.solution_vector(batch.column(i), res.column(i));
            for r in 0..m {
                phi[(r, i)] = (yi[r] - base[r]) / ei;
            }
        }
        let means = y_nom[self.system.states()..].to_vec();
        Ok((e, Linearization { phi, eps }, means))
    }

    /// Φ by central differences: 2M columns s ± εᵢ eᵢ, truncation error O(ε²) instead of
    /// the forward difference's O(ε), for the converged Jacobian the EFTM comes from.
    fn central(
        &self,
        farm: &mut TimedFarm,
        s: &[f64],
        plan: &IntegrationPlan,
    ) -> Result<Linearization, ShootingError> {
        let m = s.len();
        let rel = self.setup.newton.central_perturbation;
        let mut data = Vec::with_capacity(m * 2 * m);
        let mut eps = Vec::with_capacity(m);
        for i in 0..m {
            let h = rel * s[i].abs().max(1.0);
            let mut plus = s.to_vec();
            let mut minus = s.to_vec();
            plus[i] = s[i] + h;
            minus[i] = s[i] - h;
            eps.push(plus[i] - minus[i]);
            data.extend_from_slice(&plus);
            data.extend_from_slice(&minus);
        }
        let batch = ColumnBatch::new(m, 2 * m, data);
        let res = farm.run(plan, &batch).map_err(ShootingError::Farm)?;
        let mut phi = Mat::<f64>::zeros(m, m);
        for (i, &d) in eps.iter().enumerate() {
            let yp = self.solution_vector(batch.column(2 * i), res.column(2 * i));
            let ym = self.solution_vector(batch.column(2 * i + 1), res.column(2 * i + 1));
            for r in 0..m {
                phi[(r, i)] = (yp[r] - ym[r]) / d;
            }
        }
        Ok(Linearization {
            phi,
            eps: eps.iter().map(|d| 0.5 * d).collect(),
        })
    }

    /// Φ exactly, from the variational equations: the M unit directions eᵢ at s in one
    /// tangent batch. Column i is [∂x(T)/∂sᵢ; ∂δ/∂sᵢ], the trim rows by the chain rule
    /// through the system's `trim_error_tangent` at the point's mean integrands `means`.
    fn tangent(
        &self,
        farm: &mut TimedFarm,
        s: &[f64],
        means: &[f64],
        plan: &IntegrationPlan,
    ) -> Result<Linearization, ShootingError> {
        let m = s.len();
        let n = self.system.states();
        let mut data = vec![0.0; m * m];
        for i in 0..m {
            data[i * m + i] = 1.0;
        }
        let batch = ColumnBatch::tangents(s.to_vec(), m, data);
        let res = farm.run(plan, &batch).map_err(ShootingError::Farm)?;
        let mut phi = Mat::<f64>::zeros(m, m);
        let mut dc = vec![0.0; m - n];
        let mut dd = vec![0.0; m - n];
        for i in 0..m {
            let y = res.column(i);
            for r in 0..n {
                phi[(r, i)] = y[r];
            }
            dc.fill(0.0);
            if i >= n {
                dc[i - n] = 1.0;
            }
            self.system
                .trim_error_tangent(means, &s[n..], &y[n..], &dc, &mut dd);
            for (r, v) in dd.iter().enumerate() {
                phi[(n + r, i)] = *v;
            }
        }
        Ok(Linearization {
            phi,
            eps: vec![0.0; m],
        })
    }

    /// E(s), Φ and the mean integrands at s for a Newton step: exact (one column for E
    /// unless `known` has it, then the tangent batch) or by forward differences.
    fn linearize(
        &self,
        farm: &mut TimedFarm,
        s: &[f64],
        plan: &IntegrationPlan,
        known: Option<(Vec<f64>, Vec<f64>)>,
    ) -> Result<(Vec<f64>, Linearization, Vec<f64>), ShootingError> {
        if !self.exact {
            return self.forward(farm, s, plan);
        }
        let (e, means) = match known {
            Some(k) => k,
            None => trial_residual(self, farm, plan, s)?,
        };
        if !norm(&e).is_finite() {
            let m = s.len();
            let lin = Linearization {
                phi: Mat::zeros(m, m),
                eps: vec![0.0; m],
            };
            return Ok((e, lin, means));
        }
        let lin = self.tangent(farm, s, &means, plan)?;
        Ok((e, lin, means))
    }

    /// J = Φ − [P 0; 0 0] (Eq. 26) and its power-of-two equilibration.
    fn jacobian(&self, phi: &Mat<f64>) -> (Mat<f64>, Vec<f64>, Vec<f64>) {
        let n = self.system.states();
        let m = phi.nrows();
        if m == 0 {
            return (Mat::zeros(0, 0), Vec::new(), Vec::new());
        }
        let mut jac = phi.clone();
        for r in 0..n {
            jac[(r, self.shift.source(r))] -= 1.0;
        }
        let col_scale: Vec<f64> = (0..m)
            .map(|j| pow2_scale((0..m).map(|i| jac[(i, j)].abs()).fold(0.0, f64::max)))
            .collect();
        let row_scale: Vec<f64> = (0..m)
            .map(|i| {
                pow2_scale(
                    (0..m)
                        .map(|j| (jac[(i, j)] * col_scale[j]).abs())
                        .fold(0.0, f64::max),
                )
            })
            .collect();
        (jac, row_scale, col_scale)
    }
}

/// Most grid passes of an adaptive solve (see [`solve_trim`]).
pub const MAX_GRID_PASSES: usize = 5;

/// Probe columns of the adaptive step selection (the base column makes the block
/// CHUNK_WIDTH wide).
const PROBES: usize = crate::columns::CHUNK_WIDTH - 1;

/// Probe step δ: the probes are s + δ·w_j. Large enough that round-off in the scaled
/// differences (≈ 1e-16/δ) stays far below the tightest useful rtol, small enough that
/// their nonlinear part (O(δ)) cannot matter for step-size control.
const PROBE_STEP: f64 = 1e-4;

/// Where a Newton pass on one grid ended.
struct Converged {
    s: Vec<f64>,
    e: Vec<f64>,
    rnorm: f64,
    means: Vec<f64>,
    /// The forward-difference Jacobian at s, when one was integrated there.
    lin: Option<Linearization>,
}

/// The state of one trim solution: the interval, the farm, the history so far.
struct Run<'a, 'f, S: PeriodicSystem> {
    iv: Interval<'a, S>,
    farm: TimedFarm<'f>,
    history: Vec<IterationRecord>,
    t_total: Instant,
    /// Current grid pass and its step count (reported with every iteration).
    pass: usize,
    grid_steps: usize,
    grid_rhs: usize,
    grid_change: Option<f64>,
    /// The current pass's grid.
    grid: Grid,
    /// GMRES applications of the step being recorded (Krylov solver).
    pending_gmres: usize,
}

impl<S: PeriodicSystem> Run<'_, '_, S> {
    /// Adds an iteration to the history and shows it to the observer, whose answer says
    /// whether the run may go on.
    fn record(
        &mut self,
        observer: &mut dyn Observer,
        rnorm: f64,
        step: Option<(f64, f64)>,
        trials: usize,
        jacobian: JacobianUpdate,
    ) -> ControlFlow<()> {
        let rec = IterationRecord {
            iteration: self.history.len(),
            residual_norm: rnorm,
            damping: step.map(|p| p.0),
            step_norm: step.map(|p| p.1),
            trials,
            grid_pass: self.pass,
            grid_steps: self.grid_steps,
            jacobian,
            gmres_iterations: std::mem::take(&mut self.pending_gmres),
        };
        let flow = observer.iteration(&rec);
        self.history.push(rec);
        flow
    }

    fn finish(
        &mut self,
        s: Vec<f64>,
        e: Vec<f64>,
        rnorm: f64,
        means: Vec<f64>,
        converged: bool,
        lin: Linearization,
    ) -> TrimSolution {
        let (jacobian, row_scale, col_scale) = self.iv.jacobian(&lin.phi);
        let wall = self.t_total.elapsed().as_secs_f64();
        TrimSolution {
            theory: self.iv.setup.theory,
            converged,
            states: self.iv.system.states(),
            s,
            residual_norm: rnorm,
            residual: e,
            trim_outputs: means,
            history: std::mem::take(&mut self.history),
            phi: lin.phi,
            solver: self.iv.setup.newton.solver,
            grid: self.grid.clone(),
            jacobian,
            row_scale,
            col_scale,
            perturbations: lin.eps,
            derivatives: if self.iv.exact {
                Derivatives::Exact
            } else {
                Derivatives::FiniteDifference
            },
            derivatives_note: match self.iv.setup.newton.derivatives {
                Derivatives::Exact => self.iv.system.tangent_unsupported(),
                Derivatives::FiniteDifference => None,
            },
            integrations: self.farm.integrations,
            tangent_integrations: self.farm.tangent_integrations,
            interval: self.iv.t_end,
            integration: self.iv.setup.integration,
            grid_steps: self.grid_steps,
            grid_passes: self.pass + 1,
            grid_change: self.grid_change,
            rhs_evaluations: self.farm.rhs_evaluations + self.grid_rhs,
            timing: ShootingTiming {
                integrate_s: self.farm.seconds,
                serial_s: (wall - self.farm.seconds).max(0.0),
            },
        }
    }

    fn fail(
        &mut self,
        s: Vec<f64>,
        e: Vec<f64>,
        rnorm: f64,
        means: Vec<f64>,
        lin: Linearization,
        reason: StopReason,
    ) -> ShootingError {
        let sol = self.finish(s, e, rnorm, means, false, lin);
        ShootingError::NotConverged {
            reason,
            solution: Box::new(sol),
        }
    }

    /// The plan for the next grid pass, chosen at `anchor`.
    fn plan_at(&mut self, anchor: &[f64]) -> Result<IntegrationPlan, ShootingError> {
        // A grid selection is serial work no batch would interrupt.
        check_stop(self.farm.farm).map_err(ShootingError::Farm)?;
        let (grid, evals) = self.iv.grid(anchor)?;
        check_stop(self.farm.farm).map_err(ShootingError::Farm)?;
        self.grid_rhs += evals;
        self.grid_steps = grid.steps();
        self.grid = grid.clone();
        Ok(IntegrationPlan {
            method: self.iv.setup.integration.method,
            grid,
        })
    }

    /// Damped Newton on one frozen grid, from `s` to ‖E‖ ≤ tolerance. With Broyden updates
    /// the Jacobian of a step that was taken in full and at least halved ‖E‖ is updated
    /// instead of integrated again; a Broyden step that does not decrease ‖E‖ at χ = 1 is
    /// dropped and a fresh Jacobian integrated at the same iterate.
    fn newton(
        &mut self,
        plan: &IntegrationPlan,
        mut s: Vec<f64>,
        observer: &mut dyn Observer,
    ) -> Result<Converged, ShootingError> {
        let cfg = self.iv.setup.newton;
        // E(s) when the line search already computed it on this grid.
        let mut known: Option<(Vec<f64>, Vec<f64>)> = None;
        // The Jacobian to update, with E and s where it was used for the step to s.
        let mut carried: Option<(Linearization, Vec<f64>, Vec<f64>)> = None;
        loop {
            let now = known.take();
            if let Some((e, means)) = &now {
                if norm(e) <= cfg.tolerance {
                    let rnorm = norm(e);
                    // The Jacobian this iterate would have stepped with.
                    let kind = if carried.is_some() {
                        JacobianUpdate::Broyden
                    } else {
                        JacobianUpdate::Full
                    };
                    let _ = self.record(observer, rnorm, None, 0, kind);
                    return Ok(Converged {
                        s,
                        e: e.clone(),
                        rnorm,
                        means: means.clone(),
                        lin: None,
                    });
                }
            }
            let (e, lin, means, kind) = match (carried.take(), now) {
                (Some((mut lin, e_old, s_old)), Some((e, means))) => {
                    self.iv.broyden_update(&mut lin.phi, &s_old, &s, &e_old, &e);
                    (e, lin, means, JacobianUpdate::Broyden)
                }
                (_, now) => {
                    let (e, lin, means) = self.iv.linearize(&mut self.farm, &s, plan, now)?;
                    (e, lin, means, JacobianUpdate::Full)
                }
            };
            let rnorm = norm(&e);
            if !rnorm.is_finite() {
                let _ = self.record(observer, rnorm, None, 0, kind);
                return Err(self.fail(s, e, rnorm, means, lin, StopReason::NonFiniteResidual));
            }
            if rnorm <= cfg.tolerance {
                let _ = self.record(observer, rnorm, None, 0, kind);
                return Ok(Converged {
                    s,
                    e,
                    rnorm,
                    means,
                    lin: (kind == JacobianUpdate::Full).then_some(lin),
                });
            }
            if self.history.len() + 1 >= cfg.max_iterations {
                let _ = self.record(observer, rnorm, None, 0, kind);
                let reason = StopReason::MaxIterations {
                    iterations: cfg.max_iterations,
                    tolerance: cfg.tolerance,
                    residual: rnorm,
                };
                return Err(self.fail(s, e, rnorm, means, lin, reason));
            }

            // Newton direction Δ = J⁻¹ E via diag(r) J diag(c) z = diag(r) E, Δ = diag(c) z.
            let m = s.len();
            let (jac, row_scale, col_scale) = self.iv.jacobian(&lin.phi);
            let scaled = Mat::from_fn(m, m, |i, j| row_scale[i] * jac[(i, j)] * col_scale[j]);
            let rhs = Mat::from_fn(m, 1, |i, _| row_scale[i] * e[i]);
            let z = scaled.partial_piv_lu().solve(&rhs);
            let delta: Vec<f64> = (0..m).map(|i| col_scale[i] * z[(i, 0)]).collect();
            if delta.iter().any(|d| !d.is_finite()) {
                let _ = self.record(observer, rnorm, None, 0, kind);
                if kind == JacobianUpdate::Broyden {
                    known = None; // a fresh Jacobian at the same iterate
                    continue;
                }
                return Err(self.fail(s, e, rnorm, means, lin, StopReason::SingularJacobian));
            }

            // A Broyden step gets one trial.
            let (accepted, chi, trials, tnorm) =
                self.line_search(plan, &s, &delta, rnorm, kind == JacobianUpdate::Broyden)?;
            let step = accepted.as_ref().map(|_| (chi, chi * norm(&delta)));
            let flow = self.record(observer, rnorm, step, trials, kind);
            match accepted {
                Some((t, te)) => {
                    if flow.is_break() {
                        let iteration = self.history.len() - 1;
                        return Err(self.fail(
                            s,
                            e,
                            rnorm,
                            means,
                            lin,
                            StopReason::Stopped { iteration },
                        ));
                    }
                    if cfg.jacobian == JacobianUpdate::Broyden && chi == 1.0 && tnorm <= 0.5 * rnorm
                    {
                        carried = Some((lin, e, s));
                    }
                    s = t;
                    known = te;
                }
                None if kind == JacobianUpdate::Broyden => {
                    known = None; // a fresh Jacobian at the same iterate
                }
                None => {
                    let reason = StopReason::LineSearchFailed {
                        residual: rnorm,
                        min_damping: cfg.min_damping,
                    };
                    return Err(self.fail(s, e, rnorm, means, lin, reason));
                }
            }
        }
    }
}

/// A line search's accepted point and E there (None when E went non-finite), if any.
type Accepted = Option<(Vec<f64>, Option<(Vec<f64>, Vec<f64>)>)>;

impl<S: PeriodicSystem> Run<'_, '_, S> {
    /// The damped step of Eq. (28), dense and Krylov steps alike: halve χ until ‖E‖
    /// decreases enough (Armijo, 1e-4), or after one trial when `single`. Trials are
    /// integrated on the same frozen grid, so E is smooth in s. Returns the accepted point,
    /// the last χ, the trials and the last trial's ‖E‖.
    fn line_search(
        &mut self,
        plan: &IntegrationPlan,
        s: &[f64],
        delta: &[f64],
        rnorm: f64,
        single: bool,
    ) -> Result<(Accepted, f64, usize, f64), ShootingError> {
        let min_damping = self.iv.setup.newton.min_damping;
        let mut chi = 1.0;
        let mut trials = 0;
        loop {
            let trial: Vec<f64> = s.iter().zip(delta).map(|(a, d)| a - chi * d).collect();
            trials += 1;
            let te = match trial_residual(&self.iv, &mut self.farm, plan, &trial) {
                Ok(v) => Some(v),
                Err(ShootingError::Farm(FarmError::NonFinite(_))) => None,
                Err(other) => return Err(other),
            };
            let tnorm = te.as_ref().map_or(f64::INFINITY, |(v, _)| norm(v));
            if tnorm.is_finite() && tnorm <= (1.0 - 1e-4 * chi) * rnorm {
                return Ok((Some((trial, te)), chi, trials, tnorm));
            }
            chi *= 0.5;
            if chi < min_damping || single {
                return Ok((None, chi, trials, tnorm));
            }
        }
    }

    /// Newton-Krylov on one frozen grid: each step Δ solves diag(Pᵀ, I) J Δ =
    /// diag(Pᵀ, I) E by GMRES from Δ = 0 (J v = Φ v − [P v_x; 0], one directional
    /// derivative per application), to the relative residual η = min(10⁻³, ‖E‖) (an
    /// inexact Newton method whose forcing term shrinks with ‖E‖, so the convergence stays
    /// quadratic), then the same damped line search as the dense steps.
    fn newton_krylov(
        &mut self,
        plan: &IntegrationPlan,
        mut s: Vec<f64>,
        observer: &mut dyn Observer,
    ) -> Result<Converged, ShootingError> {
        let cfg = self.iv.setup.newton;
        let n = self.iv.system.states();
        let empty = || Linearization {
            phi: Mat::zeros(0, 0),
            eps: Vec::new(),
        };
        let mut known: Option<(Vec<f64>, Vec<f64>)> = None;
        // The dominant subspace of F at the pass's first iterate, deflated in every step.
        let mut deflation: Option<Deflation> = None;
        loop {
            let (e, means) = match known.take() {
                Some(k) => k,
                None => trial_residual(&self.iv, &mut self.farm, plan, &s)?,
            };
            let rnorm = norm(&e);
            let full = JacobianUpdate::Full;
            if !rnorm.is_finite() {
                let _ = self.record(observer, rnorm, None, 0, full);
                return Err(self.fail(s, e, rnorm, means, empty(), StopReason::NonFiniteResidual));
            }
            if rnorm <= cfg.tolerance {
                let _ = self.record(observer, rnorm, None, 0, full);
                return Ok(Converged {
                    s,
                    e,
                    rnorm,
                    means,
                    lin: None,
                });
            }
            if self.history.len() + 1 >= cfg.max_iterations {
                let _ = self.record(observer, rnorm, None, 0, full);
                let reason = StopReason::MaxIterations {
                    iterations: cfg.max_iterations,
                    tolerance: cfg.tolerance,
                    residual: rnorm,
                };
                return Err(self.fail(s, e, rnorm, means, empty(), reason));
            }
            let m = s.len();
            // The base of the difference quotients (unused with exact derivatives).
            let base = if self.iv.exact {
                Vec::new()
            } else {
                let batch = ColumnBatch::new(m, 1, s.clone());
                let res = self.farm.run(plan, &batch).map_err(ShootingError::Farm)?;
                self.iv.solution_vector(&s, res.column(0))
            };
            let precondition = |v: &[f64]| -> Vec<f64> {
                let mut out = v.to_vec();
                self.iv.shift.apply_transpose(&v[..n], &mut out[..n]);
                out
            };
            let rhs = precondition(&e);
            let eta = rnorm.min(1e-3);
            // Re-found at every iterate (F moves with the orbit), warm-started from the last.
            let previous = deflation.take().map(|d| d.u).unwrap_or_default();
            deflation =
                Some(
                    self.iv
                        .deflation(&mut self.farm, &s, &means, &base, plan, &previous)?,
                );
            let defl = deflation.as_ref().expect("built above");
            let (iv, farm) = (&self.iv, &mut self.farm);
            let mut op = |z: &[f64]| -> Result<Vec<f64>, ShootingError> {
                let v = defl.apply_inverse(z);
                let phiv = iv
                    .directional(farm, &s, &means, &base, plan, std::slice::from_ref(&v))?
                    .remove(0);
                let mut jv = phiv;
                let mut top = vec![0.0; n];
                iv.shift.apply_transpose(&jv[..n], &mut top);
                jv[..n].copy_from_slice(&top);
                for i in 0..n {
                    jv[i] -= v[i];
                }
                Ok(jv)
            };
            let sol = crate::krylov::gmres(&rhs, eta, MAX_GMRES_ITERATIONS.min(m), &mut op)?;
            self.pending_gmres = sol.iterations;
            let delta = defl.apply_inverse(&sol.x);
            if delta.iter().any(|d| !d.is_finite()) {
                let _ = self.record(observer, rnorm, None, 0, full);
                return Err(self.fail(s, e, rnorm, means, empty(), StopReason::SingularJacobian));
            }
            let (accepted, chi, trials, _) = self.line_search(plan, &s, &delta, rnorm, false)?;
            let step = accepted.as_ref().map(|_| (chi, chi * norm(&delta)));
            let flow = self.record(observer, rnorm, step, trials, full);
            match accepted {
                Some((t, te)) => {
                    if flow.is_break() {
                        let iteration = self.history.len() - 1;
                        return Err(self.fail(
                            s,
                            e,
                            rnorm,
                            means,
                            empty(),
                            StopReason::Stopped { iteration },
                        ));
                    }
                    s = t;
                    known = te;
                }
                None => {
                    let reason = StopReason::LineSearchFailed {
                        residual: rnorm,
                        min_damping: cfg.min_damping,
                    };
                    return Err(self.fail(s, e, rnorm, means, empty(), reason));
                }
            }
        }
    }
}

/// The right preconditioner of the Newton-Krylov steps (docs/large-models.md): U, an
/// orthonormal basis (n × p) of F's dominant invariant subspace (F = Pᵀ Φ11) at the
/// pass's first iterate, and (T − I)⁻¹ with T = Uᵀ F U. M = U (T − I) Uᵀ − (I − U Uᵀ)
/// on the state rows, the identity on the control rows: (F − I) M⁻¹ is the identity on
/// span U and I − F on its complement, where F is small, so GMRES needs few steps however
/// many lightly damped modes the rotor has.
struct Deflation {
    n: usize,
    u: Vec<Vec<f64>>,
    t_minus_i_inv: Mat<f64>,
}

/// Modes deflated in the Newton-Krylov steps, and the applications allowed for finding
/// them.
/// A block application costs about a sixteenth of a lone GMRES one per direction (a
/// tangent chunk carries eight, two chunks run at once), so the first subspace may take a
/// few hundred and each refresh, warm-started, half that.
const DEFLATED: usize = 60;
const DEFLATION_APPLICATIONS: usize = 480;
/// A deflated pair is good enough at ‖F x − θ x‖ ≤ 10⁻⁶ ‖F‖.
const DEFLATION_TOLERANCE: f64 = 1e-6;

impl Deflation {
    /// M⁻¹ z = −(z − U c) + U (T − I)⁻¹ c on the state rows (c = Uᵀ z), z on the control
    /// rows.
    fn apply_inverse(&self, z: &[f64]) -> Vec<f64> {
        let n = self.n;
        let p = self.u.len();
        let mut out: Vec<f64> = z.iter().map(|v| -v).collect();
        out[n..].copy_from_slice(&z[n..]);
        if p == 0 {
            return out;
        }
        let c: Vec<f64> = self
            .u
            .iter()
            .map(|u| u.iter().zip(&z[..n]).map(|(a, b)| a * b).sum())
            .collect();
        let mut d = vec![0.0; p];
        for (i, di) in d.iter_mut().enumerate() {
            *di = c[i]
                + (0..p)
                    .map(|j| self.t_minus_i_inv[(i, j)] * c[j])
                    .sum::<f64>();
        }
        for (u, di) in self.u.iter().zip(&d) {
            for (o, uv) in out[..n].iter_mut().zip(u) {
                *o += di * uv;
            }
        }
        out
    }
}

impl<S: PeriodicSystem> Interval<'_, S> {
    /// F v for each state vector v at s, F = Pᵀ Φ11 (fast) or Φ11 (classical, P = I) the
    /// matrix of Eq. (15): v with zero control rows through one directional batch, then
    /// Pᵀ on the state rows. The operator the deflation and the Krylov modes apply.
    fn eftm_times(
        &self,
        farm: &mut TimedFarm,
        s: &[f64],
        means: &[f64],
        base: &[f64],
        plan: &IntegrationPlan,
        block: &[Vec<f64>],
    ) -> Result<Vec<Vec<f64>>, ShootingError> {
        let n = self.system.states();
        let dirs: Vec<Vec<f64>> = block
            .iter()
            .map(|v| {
                let mut d = v.clone();
                d.resize(s.len(), 0.0);
                d
            })
            .collect();
        let img = self.directional(farm, s, means, base, plan, &dirs)?;
        Ok(img
            .into_iter()
            .map(|y| {
                let mut out = vec![0.0; n];
                self.shift.apply_transpose(&y[..n], &mut out);
                out
            })
            .collect())
    }

    /// The deflation at s: the dominant eigenvectors of F by block Krylov-Schur (blocks of
    /// directions through the farm), loosely converged (a preconditioner need not be
    /// exact), their real span U, F U and (T − I)⁻¹.
    fn deflation(
        &self,
        farm: &mut TimedFarm,
        s: &[f64],
        means: &[f64],
        base: &[f64],
        plan: &IntegrationPlan,
        previous: &[Vec<f64>],
    ) -> Result<Deflation, ShootingError> {
        let n = self.system.states();
        let mut apply = |block: &[Vec<f64>]| self.eftm_times(farm, s, means, base, plan, block);
        let mut options = crate::krylov::EigenOptions::new(DEFLATED.min(n / 2).max(1));
        options.max_applications = if previous.is_empty() {
            DEFLATION_APPLICATIONS
        } else {
            DEFLATION_APPLICATIONS / 2
        };
        options.relative_tolerance = Some(DEFLATION_TOLERANCE);
        options.aim = 1.0;
        // A preconditioner's subspace at a fixed cost per Newton step: no growth.
        options.basis_limit = 1;
        let found = crate::krylov::dominant_eigenpairs_from(n, &options, previous, &mut apply)?;
        let mut cols = Vec::new();
        for (c, z) in found.values.iter().enumerate() {
            cols.push((0..n).map(|i| found.vectors[(i, c)].re).collect());
            if z.im != 0.0 {
                cols.push((0..n).map(|i| found.vectors[(i, c)].im).collect());
            }
        }
        let u = crate::krylov::orthonormalize(&[], cols, None);
        let p = u.len();
        let fu = apply(&u)?;
        let t = Mat::from_fn(p, p, |i, j| {
            u[i].iter().zip(&fu[j]).map(|(a, b)| a * b).sum::<f64>()
                - if i == j { 1.0 } else { 0.0 }
        });
        let t_minus_i_inv = if p > 0 {
            use faer::linalg::solvers::DenseSolveCore;
            t.partial_piv_lu().inverse()
        } else {
            Mat::zeros(0, 0)
        };
        if !t_minus_i_inv.is_all_finite() {
            return Ok(Deflation {
                n,
                u: Vec::new(),
                t_minus_i_inv: Mat::zeros(0, 0),
            });
        }
        Ok(Deflation {
            n,
            u,
            t_minus_i_inv,
        })
    }
}

/// F v for state vectors v at a converged trim, F = Pᵀ Φ11 (fast) or Φ11 (classical), on
/// its grid: what the Krylov eigensolver applies. Exact derivatives (tangent batch) where
/// the system has them, else forward differences.
pub fn trim_eftm_times<S: PeriodicSystem>(
    system: &S,
    farm: &mut dyn Farm,
    trim: &TrimSolution,
    block: &[Vec<f64>],
) -> Result<Vec<Vec<f64>>, ShootingError> {
    at_trim(system, farm, trim, |iv, tf, base, plan| {
        iv.eftm_times(tf, &trim.s, &trim.trim_outputs, base, plan, block)
    })
}

/// Runs `f` on the trim's interval, farm and grid, with the solution vector at the trim
/// when derivatives are differences (empty with exact ones).
fn at_trim<S: PeriodicSystem, T>(
    system: &S,
    farm: &mut dyn Farm,
    trim: &TrimSolution,
    f: impl FnOnce(
        &Interval<'_, S>,
        &mut TimedFarm,
        &[f64],
        &IntegrationPlan,
    ) -> Result<T, ShootingError>,
) -> Result<T, ShootingError> {
    let mut setup = ShootingSetup {
        theory: trim.theory,
        integration: trim.integration,
        newton: NewtonConfig::default(),
    };
    setup.newton.derivatives = trim.derivatives;
    let iv = Interval::new(system, setup)?;
    let plan = IntegrationPlan {
        method: trim.integration.method,
        grid: trim.grid.clone(),
    };
    let mut tf = TimedFarm {
        farm,
        seconds: 0.0,
        integrations: 0,
        tangent_integrations: 0,
        rhs_evaluations: 0,
    };
    let base = if iv.exact {
        Vec::new()
    } else {
        let batch = ColumnBatch::new(trim.s.len(), 1, trim.s.clone());
        let res = tf.run(&plan, &batch).map_err(ShootingError::Farm)?;
        iv.solution_vector(&trim.s, res.column(0))
    };
    f(&iv, &mut tf, &base, &plan)
}

/// Forms Φ (and the Newton Jacobian with its scales) at a converged Krylov trim that
/// did not: M tangent directions (or differences), as the dense solver's last iteration
/// would have integrated. What the dense eigenanalysis of a Krylov trim needs.
pub fn form_jacobian<S: PeriodicSystem>(
    system: &S,
    farm: &mut dyn Farm,
    trim: &mut TrimSolution,
) -> Result<(), ShootingError> {
    let m = trim.s.len();
    let dirs: Vec<Vec<f64>> = (0..m)
        .map(|i| {
            let mut d = vec![0.0; m];
            d[i] = 1.0;
            d
        })
        .collect();
    let (phi, (jacobian, row_scale, col_scale), exact) =
        at_trim(system, farm, trim, |iv, tf, base, plan| {
            let cols = iv.directional(tf, &trim.s, &trim.trim_outputs, base, plan, &dirs)?;
            let phi = Mat::from_fn(m, m, |r, c| cols[c][r]);
            let scaled = iv.jacobian(&phi);
            Ok((phi, scaled, iv.exact))
        })?;
    trim.integrations += m;
    if exact {
        trim.tangent_integrations += m;
    }
    trim.phi = phi;
    trim.jacobian = jacobian;
    trim.row_scale = row_scale;
    trim.col_scale = col_scale;
    Ok(())
}

impl<S: PeriodicSystem> Interval<'_, S> {
    /// Φ d for each direction d (M rows: states then controls) at s: [∂x(T)/∂s·d; ∂δ/∂s·d],
    /// one tangent batch (the trim rows by the chain rule through `trim_error_tangent` at
    /// the mean integrands `means`), or, without exact derivatives, forward differences of
    /// the solution vector with the step 1e-7·max(‖s‖∞, 1)/‖d‖∞ (`base` = its value at s).
    fn directional(
        &self,
        farm: &mut TimedFarm,
        s: &[f64],
        means: &[f64],
        base: &[f64],
        plan: &IntegrationPlan,
        dirs: &[Vec<f64>],
    ) -> Result<Vec<Vec<f64>>, ShootingError> {
        let m = s.len();
        let n = self.system.states();
        if self.exact {
            let data: Vec<f64> = dirs.iter().flatten().copied().collect();
            let batch = ColumnBatch::tangents(s.to_vec(), dirs.len(), data);
            let res = farm.run(plan, &batch).map_err(ShootingError::Farm)?;
            let mut dd = vec![0.0; m - n];
            return Ok(dirs
                .iter()
                .enumerate()
                .map(|(i, d)| {
                    let y = res.column(i);
                    let mut out = y[..n].to_vec();
                    self.system
                        .trim_error_tangent(means, &s[n..], &y[n..], &d[n..], &mut dd);
                    out.extend_from_slice(&dd);
                    out
                })
                .collect());
        }
        let scale = s.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        let mut data = Vec::with_capacity(m * dirs.len());
        let mut steps = Vec::with_capacity(dirs.len());
        for d in dirs {
            let dmax = d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let e = if dmax > 0.0 {
                self.setup.newton.perturbation * scale / dmax
            } else {
                0.0
            };
            steps.push(e);
            data.extend(s.iter().zip(d).map(|(a, b)| a + e * b));
        }
        let batch = ColumnBatch::new(m, dirs.len(), data);
        let res = farm.run(plan, &batch).map_err(ShootingError::Farm)?;
        Ok((0..dirs.len())
            .map(|i| {
                let y = self.solution_vector(batch.column(i), res.column(i));
                if steps[i] > 0.0 {
                    y.iter()
                        .zip(base)
                        .map(|(a, b)| (a - b) / steps[i])
                        .collect()
                } else {
                    vec![0.0; m]
                }
            })
            .collect())
    }

    /// Broyden's ("good") rank-one update of Φ after the step s_old → s with residuals
    /// e_old → e, in the variables scaled by max(|s_i|, 1) (the perturbations' scale):
    /// J₊ = J + (y − J Δs) (W²Δs)ᵀ / (Δsᵀ W² Δs), y = e − e_old, J = Φ − [P 0; 0 0], so that
    /// J₊ Δs = y (the secant condition). Φ and J differ by a constant, so Φ takes the same
    /// update.
    fn broyden_update(
        &self,
        phi: &mut Mat<f64>,
        s_old: &[f64],
        s: &[f64],
        e_old: &[f64],
        e: &[f64],
    ) {
        let n = self.system.states();
        let m = s.len();
        let ds: Vec<f64> = s.iter().zip(s_old).map(|(a, b)| a - b).collect();
        let w: Vec<f64> = ds
            .iter()
            .zip(s_old)
            .map(|(d, v)| d / v.abs().max(1.0).powi(2))
            .collect();
        let denom: f64 = ds.iter().zip(&w).map(|(d, x)| d * x).sum();
        if !(denom > 0.0 && denom.is_finite()) {
            return;
        }
        // u = y − J Δs = y − Φ Δs + P̂ Δs.
        let mut u: Vec<f64> = (0..m).map(|r| e[r] - e_old[r]).collect();
        for (r, ur) in u.iter_mut().enumerate() {
            let mut jd = 0.0;
            for (c, d) in ds.iter().enumerate() {
                jd += phi[(r, c)] * d;
            }
            if r < n {
                jd -= ds[self.shift.source(r)];
            }
            *ur -= jd;
        }
        for c in 0..m {
            let f = w[c] / denom;
            for (r, ur) in u.iter().enumerate() {
                phi[(r, c)] += ur * f;
            }
        }
    }
}

/// max_i |a_i − b_i| / max(|a_i|, 1): a change measured on the scale of the perturbations.
fn relative_change(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / x.abs().max(1.0))
        .fold(0.0, f64::max)
}

/// Finds the periodic trim from `start = (x(0), c)`. `observer` sees each iteration.
///
/// Every Newton iteration integrates the paper's M + 1 columns. At convergence the
/// Jacobian for stability is, by default, rebuilt by central differences (2M columns;
/// `NewtonConfig::stability_jacobian`), because the forward difference's O(ε) error would
/// limit the multipliers to about 1e-7.
///
/// With an adaptive method the grid is frozen within a Newton solve (so E(s) is smooth in s
/// and Newton converges quadratically), chosen at the start point for the first pass; the
/// grid is then re-chosen at the converged trim and Newton re-converged, until the point a
/// grid was chosen at agrees with the trim it gives to within √rtol (relative, at most
/// [`MAX_GRID_PASSES`] passes). Grid step sizes depend on the orbit through error
/// estimates only, so a √rtol change of the orbit leaves the step control unchanged.
pub fn solve_trim<S: PeriodicSystem>(
    system: &S,
    farm: &mut dyn Farm,
    setup: &ShootingSetup,
    start: (Vec<f64>, Vec<f64>),
    observer: &mut dyn Observer,
) -> Result<TrimSolution, ShootingError> {
    solve_trim_keeping(system, farm, setup, start, observer, true)
}

/// [`solve_trim`], and with `form_phi` false the converged Φ is not integrated once more
/// when Newton's last Jacobian was not taken at the trim (a Broyden step): `phi` and
/// `jacobian` are then 0×0 unless that last Jacobian was full. What the Krylov modes
/// need, since they apply Φ11 by tangent directions (`trim_eftm_times`): at M ≈ 2000
/// this saves M directions, a third of the run.
pub(crate) fn solve_trim_keeping<S: PeriodicSystem>(
    system: &S,
    farm: &mut dyn Farm,
    setup: &ShootingSetup,
    start: (Vec<f64>, Vec<f64>),
    observer: &mut dyn Observer,
    form_phi: bool,
) -> Result<TrimSolution, ShootingError> {
    let n = system.states();
    let nc = system.controls();
    for (what, expected, found) in [
        ("states", n, start.0.len()),
        ("controls", nc, start.1.len()),
    ] {
        if expected != found {
            return Err(ShootingError::Setup(SetupError::StartLength {
                what,
                expected,
                found,
            }));
        }
    }
    let mut setup = *setup;
    setup.newton.solver = setup.newton.solver.resolve(n + nc);
    let setup = &setup;
    let mut run = Run {
        iv: Interval::new(system, *setup)?,
        farm: TimedFarm {
            farm,
            seconds: 0.0,
            integrations: 0,
            tangent_integrations: 0,
            rhs_evaluations: 0,
        },
        history: Vec::new(),
        t_total: Instant::now(),
        pass: 0,
        grid_steps: 0,
        grid_rhs: 0,
        grid_change: None,
        grid: Grid::uniform(0.0, 1.0, 1),
        pending_gmres: 0,
    };
    let ic = setup.integration;
    let settle = ic.rtol.sqrt().clamp(1e-8, 1e-3);
    let mut s: Vec<f64> = start.0.into_iter().chain(start.1).collect();
    let mut anchor = s.clone();
    let mut plan = run.plan_at(&anchor)?;
    let conv = loop {
        let conv = match setup.newton.solver {
            Solver::Krylov => run.newton_krylov(&plan, s, observer)?,
            _ => run.newton(&plan, s, observer)?,
        };
        if !ic.method.is_adaptive() {
            break conv;
        }
        let change = relative_change(&conv.s, &anchor);
        if run.pass > 0 || change <= settle {
            run.grid_change = Some(change);
        }
        if change <= settle {
            break conv;
        }
        if run.pass + 1 >= MAX_GRID_PASSES {
            let lin = match conv.lin {
                Some(l) => l,
                None if setup.newton.solver == Solver::Krylov => Linearization {
                    phi: Mat::zeros(0, 0),
                    eps: Vec::new(),
                },
                None => {
                    let known = Some((conv.e.clone(), conv.means.clone()));
                    run.iv.linearize(&mut run.farm, &conv.s, &plan, known)?.1
                }
            };
            let reason = StopReason::GridNotSettled {
                passes: MAX_GRID_PASSES,
                change,
                settle,
            };
            return Err(run.fail(conv.s, conv.e, conv.rnorm, conv.means, lin, reason));
        }
        run.pass += 1;
        anchor = conv.s.clone();
        s = conv.s;
        plan = run.plan_at(&anchor)?;
    };
    let unformed = || Linearization {
        phi: Mat::zeros(0, 0),
        eps: Vec::new(),
    };
    if setup.newton.solver == Solver::Krylov {
        return Ok(run.finish(conv.s, conv.e, conv.rnorm, conv.means, true, unformed()));
    }
    let lin = match (run.iv.exact, setup.newton.stability_jacobian, conv.lin) {
        // Exact derivatives: the Jacobian at the converged point itself.
        (true, _, Some(l)) => l,
        (_, _, None) if !form_phi => unformed(),
        (false, StabilityJacobian::Central, Some(_)) if !form_phi => unformed(),
        (true, _, None) => run.iv.tangent(&mut run.farm, &conv.s, &conv.means, &plan)?,
        (false, StabilityJacobian::Central, _) => run.iv.central(&mut run.farm, &conv.s, &plan)?,
        (false, StabilityJacobian::Forward, Some(l)) => l,
        (false, StabilityJacobian::Forward, None) => {
            run.iv.forward(&mut run.farm, &conv.s, &plan)?.1
        }
    };
    Ok(run.finish(conv.s, conv.e, conv.rnorm, conv.means, true, lin))
}

/// E at a trial point (and the trim outputs there): the unperturbed column alone.
fn trial_residual<S: PeriodicSystem>(
    iv: &Interval<'_, S>,
    farm: &mut TimedFarm,
    plan: &IntegrationPlan,
    s: &[f64],
) -> Result<(Vec<f64>, Vec<f64>), ShootingError> {
    let batch = ColumnBatch::new(s.len(), 1, s.to_vec());
    let res = farm.run(plan, &batch).map_err(ShootingError::Farm)?;
    let y = res.column(0);
    Ok((iv.residual(s, y), y[iv.system.states()..].to_vec()))
}

/// The column error of a farm failure, if it was one.
pub fn column_error(e: &ShootingError) -> Option<&ColumnError> {
    match e {
        ShootingError::Farm(FarmError::NonFinite(c)) => Some(c),
        _ => None,
    }
}
