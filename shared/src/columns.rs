//! Columns of the shooting batch (the paper's Eqs. 29-31): each column is an augmented
//! starting vector s = [x(0); c], integrated across the shooting interval together with
//! the trim integrands, giving y = [x(T); mean of h].
//!
//! Columns are integrated in chunks of exactly [`CHUNK_WIDTH`] (padded), and column `g`
//! of a batch always sits at position `g % CHUNK_WIDTH` of chunk `g / CHUNK_WIDTH`; a
//! batch of a single column (a line-search trial) is integrated unpadded, at width 1
//! (8 times less work for the one step only one worker can do). The dense products
//! inside a right-hand side therefore see the same shapes whoever integrates the chunk,
//! so results are bit-for-bit independent of the worker count.

use crate::integrate::{integrate_on_grid, Grid, Method, Stages};
use crate::ode::BlockOde;
use crate::system::PeriodicSystem;
use faer::{MatMut, MatRef};

/// Columns per right-hand-side block. Fixed: changing it changes the last bits.
pub const CHUNK_WIDTH: usize = 8;

/// The block width a batch of `count` columns is integrated at: a batch of one column
/// (a line-search trial) unpadded, every other batch in padded chunks of CHUNK_WIDTH.
/// A function of the batch alone, so results never depend on who integrates.
pub fn chunk_width(count: usize) -> usize {
    if count == 1 {
        1
    } else {
        CHUNK_WIDTH
    }
}

/// How every column of a batch is integrated: one method on one grid.
#[derive(Clone, Debug, PartialEq)]
pub struct IntegrationPlan {
    pub method: Method,
    pub grid: Grid,
}

/// A batch of columns, column-major `rows × count` with `rows = N + c`.
///
/// With `base` set the columns are **directions** (ṡ) at the point `base`, and each result
/// is the derivative of the column's result along its direction (the variational
/// equations integrated beside the point: [`integrate_tangent_chunk`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnBatch {
    pub rows: usize,
    pub count: usize,
    pub data: Vec<f64>,
    pub base: Option<Vec<f64>>,
}

impl ColumnBatch {
    pub fn new(rows: usize, count: usize, data: Vec<f64>) -> ColumnBatch {
        assert_eq!(
            data.len(),
            rows * count,
            "batch data does not match its shape"
        );
        ColumnBatch {
            rows,
            count,
            data,
            base: None,
        }
    }

    /// A batch of directions at the point `base` (its results are derivatives).
    pub fn tangents(base: Vec<f64>, count: usize, data: Vec<f64>) -> ColumnBatch {
        let rows = base.len();
        let mut b = ColumnBatch::new(rows, count, data);
        b.base = Some(base);
        b
    }

    pub fn column(&self, j: usize) -> &[f64] {
        &self.data[j * self.rows..(j + 1) * self.rows]
    }

    /// Number of chunks of [`CHUNK_WIDTH`] the batch splits into.
    pub fn chunks(&self) -> usize {
        self.count.div_ceil(CHUNK_WIDTH)
    }

    /// Global column range of chunk `k`.
    pub fn chunk_range(&self, k: usize) -> std::ops::Range<usize> {
        let a = k * CHUNK_WIDTH;
        a..(a + CHUNK_WIDTH).min(self.count)
    }
}

/// Results in batch order, column-major `rows × count` with `rows = N + K`:
/// the end state x(T) followed by the interval means of the K trim integrands.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnResults {
    pub rows: usize,
    pub count: usize,
    pub data: Vec<f64>,
}

impl ColumnResults {
    pub fn column(&self, j: usize) -> &[f64] {
        &self.data[j * self.rows..(j + 1) * self.rows]
    }
}

/// A column's integration produced NaN or Inf.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnError {
    /// Column index in the batch (0-based; the last column of a Newton batch is s itself).
    pub column: usize,
    /// State (or trim-integrand row `N + k`) that went non-finite first.
    pub row: usize,
    /// 1-based integration step.
    pub step: usize,
    pub t: f64,
}

impl std::fmt::Display for ColumnError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "integration of column {} became non-finite in row {} at step {} (psi = {:.6})",
            self.column, self.row, self.step, self.t
        )
    }
}

impl std::error::Error for ColumnError {}

/// The shooting ODE for one chunk: `[x; q]' = [F(t, x, c); h(t, x, c)]`, the controls held
/// constant per column. The quadrature rows `q` feed nothing back.
///
/// With `tangent` the block is a tangent chunk and the ODE its variational equations:
/// column 0 the point, columns 1..=L its directional derivatives,
/// `[ẋ; q̇]' = [∂F ẋ + ∂F/∂c ċ; ∂h ẋ + ∂h/∂c ċ]` (`PeriodicSystem::tangent_block`). They are
/// integrated by the same Runge-Kutta steps as the point, so the result is the exact
/// derivative of the discrete shooting map (no difference quotient, no ε).
pub struct ShootingOde<'a, S: PeriodicSystem> {
    pub system: &'a S,
    /// `controls × width`, column-major (a tangent chunk: the point's, then each ċ).
    pub controls: &'a [f64],
    pub tangent: bool,
}

impl<S: PeriodicSystem> BlockOde for ShootingOde<'_, S> {
    type Workspace = S::Workspace;

    fn dim(&self) -> usize {
        self.system.states() + self.system.trim_integrands()
    }

    fn workspace(&self, width: usize) -> S::Workspace {
        self.system.workspace(width)
    }

    fn rhs(&self, t: f64, y: MatRef<'_, f64>, dy: MatMut<'_, f64>, ws: &mut S::Workspace) {
        let n = self.system.states();
        let c = MatRef::from_column_major_slice(self.controls, self.system.controls(), y.ncols());
        let (dx, h) = dy.split_at_row_mut(n);
        if self.tangent {
            self.system.tangent_block(t, y.subrows(0, n), c, dx, h, ws);
        } else {
            self.system.rhs_block(t, y.subrows(0, n), c, dx, h, ws);
        }
    }
}

/// Reusable buffers for integrating chunks of one system.
pub struct ChunkWorkspace<S: PeriodicSystem> {
    wide: Buffers<S>,
    narrow: Option<Buffers<S>>,
    /// Width 1 + CHUNK_WIDTH: a point and its chunk of directions.
    tangent: Option<Buffers<S>>,
}

struct Buffers<S: PeriodicSystem> {
    ws: S::Workspace,
    stages: Stages,
    y: Vec<f64>,
    controls: Vec<f64>,
}

impl<S: PeriodicSystem> Buffers<S> {
    fn new(system: &S, width: usize) -> Buffers<S> {
        let dim = system.states() + system.trim_integrands();
        Buffers {
            ws: system.workspace(width),
            stages: Stages::new(dim, width),
            y: vec![0.0; dim * width],
            controls: vec![0.0; system.controls() * width],
        }
    }
}

impl<S: PeriodicSystem> ChunkWorkspace<S> {
    pub fn new(system: &S) -> ChunkWorkspace<S> {
        ChunkWorkspace {
            wide: Buffers::new(system, CHUNK_WIDTH),
            narrow: None,
            tangent: None,
        }
    }
}

/// Integrates the `count ≤ width` columns `s` (column-major `(N + c) × count`) whose
/// first column has batch index `first` in a block of `width` (1 or CHUNK_WIDTH, see
/// [`chunk_width`]), writing the `(N + K) × count` results to `out` (exactly that long).
/// The block is padded with copies of its last column.
pub fn integrate_chunk<S: PeriodicSystem>(
    system: &S,
    plan: &IntegrationPlan,
    s: &[f64],
    first: usize,
    width: usize,
    cw: &mut ChunkWorkspace<S>,
    out: &mut [f64],
) -> Result<(), ColumnError> {
    assert!(width == 1 || width == CHUNK_WIDTH, "block width {width}");
    let cw = if width == 1 {
        cw.narrow.get_or_insert_with(|| Buffers::new(system, 1))
    } else {
        &mut cw.wide
    };
    let n = system.states();
    let nc = system.controls();
    let k = system.trim_integrands();
    let rows = n + nc;
    let dim = n + k;
    assert_eq!(s.len() % rows, 0, "chunk rows do not match the system");
    let count = s.len() / rows;
    assert!((1..=width).contains(&count), "chunk of {count} columns");
    for j in 0..width {
        let src = &s[j.min(count - 1) * rows..][..rows];
        let y = &mut cw.y[j * dim..(j + 1) * dim];
        y[..n].copy_from_slice(&src[..n]);
        y[n..].fill(0.0);
        cw.controls[j * nc..(j + 1) * nc].copy_from_slice(&src[n..]);
    }
    run_block(system, plan, cw, width, false, first, count, out)
}

/// Integrates the block in `cw` (its `y` and `controls` filled) across the plan's grid and
/// writes the `count` result columns from lane `first_lane` on (0, or 1 for a tangent
/// block whose lane 0 is the point): x(T) and the interval means ∫h / T. A failure names
/// the batch column `first` + its lane among the results.
#[allow(clippy::too_many_arguments)]
fn run_block<S: PeriodicSystem>(
    system: &S,
    plan: &IntegrationPlan,
    cw: &mut Buffers<S>,
    width: usize,
    tangent: bool,
    first: usize,
    count: usize,
    out: &mut [f64],
) -> Result<(), ColumnError> {
    let n = system.states();
    let dim = n + system.trim_integrands();
    let first_lane = usize::from(tangent);
    let ode = ShootingOde {
        system,
        controls: &cw.controls,
        tangent,
    };
    integrate_on_grid(
        &ode,
        plan.method,
        &plan.grid,
        &mut cw.y,
        width,
        &mut cw.ws,
        &mut cw.stages,
    )
    .map_err(|e| ColumnError {
        // A tangent block's point (lane 0) failing is reported as its first direction.
        column: first + e.column.saturating_sub(first_lane).min(count - 1),
        row: e.row,
        step: e.step,
        t: e.t,
    })?;
    let span = plan.grid.end() - plan.grid.start();
    for j in 0..count {
        let lane = j + first_lane;
        let y = &cw.y[lane * dim..(lane + 1) * dim];
        let o = &mut out[j * dim..(j + 1) * dim];
        o[..n].copy_from_slice(&y[..n]);
        for (oq, q) in o[n..].iter_mut().zip(&y[n..]) {
            *oq = q / span;
        }
    }
    Ok(())
}

/// Integrates the `count ≤ CHUNK_WIDTH` directions `dirs` (column-major `(N + c) × count`,
/// the first with batch index `first`) at the point `base` through their variational
/// equations, writing the derivatives of the results, `(N + K) × count`, to `out`. The point
/// is integrated with them as column 0 of a block of 1 + CHUNK_WIDTH (unused lanes are
/// zero directions), so the arithmetic is the same whoever integrates the chunk.
#[allow(clippy::too_many_arguments)]
pub fn integrate_tangent_chunk<S: PeriodicSystem>(
    system: &S,
    plan: &IntegrationPlan,
    base: &[f64],
    dirs: &[f64],
    first: usize,
    cw: &mut ChunkWorkspace<S>,
    out: &mut [f64],
) -> Result<(), ColumnError> {
    let width = 1 + CHUNK_WIDTH;
    let cw = cw
        .tangent
        .get_or_insert_with(|| Buffers::new(system, width));
    let n = system.states();
    let nc = system.controls();
    let k = system.trim_integrands();
    let rows = n + nc;
    let dim = n + k;
    assert_eq!(
        base.len(),
        rows,
        "tangent point rows do not match the system"
    );
    assert_eq!(dirs.len() % rows, 0, "chunk rows do not match the system");
    let count = dirs.len() / rows;
    assert!(
        (1..=CHUNK_WIDTH).contains(&count),
        "chunk of {count} directions"
    );
    for j in 0..width {
        let y = &mut cw.y[j * dim..(j + 1) * dim];
        let ctl = &mut cw.controls[j * nc..(j + 1) * nc];
        y[n..].fill(0.0);
        if j == 0 {
            y[..n].copy_from_slice(&base[..n]);
            ctl.copy_from_slice(&base[n..]);
        } else if j <= count {
            let src = &dirs[(j - 1) * rows..j * rows];
            y[..n].copy_from_slice(&src[..n]);
            ctl.copy_from_slice(&src[n..]);
        } else {
            y[..n].fill(0.0);
            ctl.fill(0.0);
        }
    }
    run_block(system, plan, cw, width, true, first, count, out)
}

/// One chunk of a batch, values or tangents as the batch says.
pub fn integrate_batch_chunk<S: PeriodicSystem>(
    system: &S,
    plan: &IntegrationPlan,
    batch: &ColumnBatch,
    chunk: usize,
    cw: &mut ChunkWorkspace<S>,
    out: &mut [f64],
) -> Result<(), ColumnError> {
    let r = batch.chunk_range(chunk);
    let s = &batch.data[r.start * batch.rows..r.end * batch.rows];
    match &batch.base {
        Some(base) => integrate_tangent_chunk(system, plan, base, s, r.start, cw, out),
        None => integrate_chunk(system, plan, s, r.start, chunk_width(batch.count), cw, out),
    }
}

/// Integrates a whole batch in-process, chunk by chunk (the sequential reference).
pub fn integrate_batch<S: PeriodicSystem>(
    system: &S,
    plan: &IntegrationPlan,
    batch: &ColumnBatch,
    cw: &mut ChunkWorkspace<S>,
) -> Result<ColumnResults, ColumnError> {
    let dim = system.states() + system.trim_integrands();
    let mut data = vec![0.0; dim * batch.count];
    for ch in 0..batch.chunks() {
        let r = batch.chunk_range(ch);
        let out = &mut data[r.start * dim..r.end * dim];
        integrate_batch_chunk(system, plan, batch, ch, cw, out)?;
    }
    Ok(ColumnResults {
        rows: dim,
        count: batch.count,
        data,
    })
}
