//! Time integrators over a block of columns: fixed-step RK4, Dormand-Prince 5(4) and
//! DOP853 (Dormand-Prince 8(5,3)).
//!
//! Every integration runs on an explicit [`Grid`] of step boundaries, and every column of a
//! block takes exactly the same steps. That is what makes finite-difference Jacobian
//! columns consistent with an adaptive method: the step sequence is chosen once, by
//! [`adaptive_grid`] on the unperturbed column and a few probe columns, and all columns
//! are then integrated on that grid ("internal numerical differentiation"). A column's
//! arithmetic never depends on the other columns in its block.

mod adaptive;
mod dop853;
mod dopri;
mod pair;
mod rk4;

use crate::ode::BlockOde;
use faer::{MatMut, MatRef};

pub use adaptive::{adaptive_grid, AdaptiveError, AdaptiveGrid, Probes, Tolerances};

/// Which one-step method advances the block across each grid interval.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Classical fourth-order Runge-Kutta.
    Rk4,
    /// Fifth-order Dormand-Prince solution; with adaptive grids chosen by its embedded
    /// fourth-order error estimate.
    Dp45,
    /// Eighth-order Dormand-Prince solution (Hairer's DOP853); grids chosen by its
    /// combined fifth- and third-order error estimates.
    Dop853,
}

impl Method {
    /// The name used in case files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rk4 => "rk4",
            Method::Dp45 => "dp45",
            Method::Dop853 => "dop853",
        }
    }

    /// Every method, in the order the documentation lists them.
    pub const ALL: [Method; 3] = [Method::Rk4, Method::Dp45, Method::Dop853];

    /// The method a name in a case file or on the command line means.
    pub fn from_name(s: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == s)
    }

    /// Right-hand-side evaluations per step on a given grid.
    pub fn stages(self) -> usize {
        match self {
            Method::Rk4 => 4,
            Method::Dp45 => 6,
            Method::Dop853 => 12,
        }
    }

    /// The order of the solution the grid steps advance.
    pub fn order(self) -> usize {
        match self {
            Method::Rk4 => 4,
            Method::Dp45 => 5,
            Method::Dop853 => 8,
        }
    }

    /// Whether grids are chosen by error control (rtol, atol) rather than fixed.
    pub fn is_adaptive(self) -> bool {
        self != Method::Rk4
    }
}

/// Integration settings as a case (or the command line) gives them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegrationConfig {
    pub method: Method,
    /// Fixed-step density: steps per 2π of azimuth (RK4), and the initial step of DP45.
    /// The same density serves fast (ΔT) and classical (2π) runs so their costs compare.
    pub steps_per_rev: usize,
    /// Relative tolerance of the adaptive method.
    pub rtol: f64,
    /// Absolute tolerance of the adaptive method.
    pub atol: f64,
}

impl Default for IntegrationConfig {
    fn default() -> Self {
        IntegrationConfig {
            method: Method::Rk4,
            steps_per_rev: 360,
            rtol: 1e-10,
            atol: 1e-12,
        }
    }
}

impl IntegrationConfig {
    /// The fixed step density must be a positive multiple of `q` (the blade count Q; with
    /// several rotors the denominator of ΔT/2π), so the fast (ΔT) and classical (T_c) runs
    /// take the same step.
    pub fn check_steps(&self, q: usize) -> Result<(), String> {
        let spr = self.steps_per_rev;
        if spr == 0 || !spr.is_multiple_of(q) {
            return Err(format!(
                "expected a positive multiple of {q} (the blade count, or with several rotors \
                 the denominator of ΔT/2π: fast and classical runs share one step size), found \
                 {spr}"
            ));
        }
        Ok(())
    }
}

/// Step boundaries `t_0 < t_1 < … < t_n` shared by every column of a batch.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    times: Vec<f64>,
}

impl Grid {
    /// `n` equal steps from `t0` to `t1` (the last boundary is `t1` exactly).
    pub fn uniform(t0: f64, t1: f64, n: usize) -> Grid {
        assert!(n >= 1, "a grid needs at least one step");
        let h = (t1 - t0) / n as f64;
        let mut times: Vec<f64> = (0..n).map(|i| t0 + i as f64 * h).collect();
        times.push(t1);
        Grid { times }
    }

    /// A grid from explicit boundaries; they must increase strictly.
    pub fn from_times(times: Vec<f64>) -> Option<Grid> {
        let ok = times.len() >= 2
            && times.iter().all(|t| t.is_finite())
            && times.windows(2).all(|w| w[1] > w[0]);
        ok.then_some(Grid { times })
    }

    pub fn times(&self) -> &[f64] {
        &self.times
    }

    pub fn steps(&self) -> usize {
        self.times.len() - 1
    }

    pub fn start(&self) -> f64 {
        self.times[0]
    }

    pub fn end(&self) -> f64 {
        *self.times.last().expect("grid is never empty")
    }
}

/// A column became NaN or infinite.
#[derive(Clone, Debug, PartialEq)]
pub struct NonFinite {
    /// Column index within the block.
    pub column: usize,
    /// Row (state) index of the first non-finite entry.
    pub row: usize,
    /// 1-based step number at whose end it was seen.
    pub step: usize,
    /// Time at the end of that step.
    pub t: f64,
}

/// Reusable stage storage for one block width.
pub struct Stages {
    dim: usize,
    width: usize,
    k: Vec<Vec<f64>>,
    tmp: Vec<f64>,
    ynew: Vec<f64>,
}

impl Stages {
    pub fn new(dim: usize, width: usize) -> Stages {
        Stages {
            dim,
            width,
            // DOP853: twelve stages plus f at the new point.
            k: (0..13).map(|_| vec![0.0; dim * width]).collect(),
            tmp: vec![0.0; dim * width],
            ynew: vec![0.0; dim * width],
        }
    }
}

/// Integrates every column of `y` (column-major `dim × width`, overwritten with the end
/// state) across every interval of `grid` with `method`.
pub fn integrate_on_grid<O: BlockOde>(
    ode: &O,
    method: Method,
    grid: &Grid,
    y: &mut [f64],
    width: usize,
    ws: &mut O::Workspace,
    stages: &mut Stages,
) -> Result<(), NonFinite> {
    let dim = ode.dim();
    assert_eq!(y.len(), dim * width, "block shape mismatch");
    assert!(
        stages.dim == dim && stages.width == width,
        "stage buffers of another shape"
    );
    let times = grid.times();
    for (step, w) in times.windows(2).enumerate() {
        let (t, h) = (w[0], w[1] - w[0]);
        match method {
            Method::Rk4 => rk4::step(ode, t, h, y, width, ws, stages),
            Method::Dp45 | Method::Dop853 => {
                // On a given grid the solution needs only the stages with weight (DP45:
                // k1..k6, DOP853: k1..k12), not f at the new point.
                let pair = if method == Method::Dp45 {
                    &dopri::PAIR
                } else {
                    &dop853::PAIR
                };
                eval(ode, t, y, &mut stages.k[0], width, ws);
                pair.step(ode, t, h, y, width, ws, stages);
                y.copy_from_slice(&stages.ynew);
            }
        }
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(NonFinite {
                column: i / dim,
                row: i % dim,
                step: step + 1,
                t: w[1],
            });
        }
        crate::progress::step();
    }
    Ok(())
}

/// `dy = f(t, y)` on flat column-major storage.
fn eval<O: BlockOde>(
    ode: &O,
    t: f64,
    y: &[f64],
    dy: &mut [f64],
    width: usize,
    ws: &mut O::Workspace,
) {
    let dim = ode.dim();
    let yv = MatRef::from_column_major_slice(y, dim, width);
    let dyv = MatMut::from_column_major_slice_mut(dy, dim, width);
    ode.rhs(t, yv, dyv, ws);
}

#[cfg(test)]
mod tests;
