//! One chunk, the same for every transport: check the task against the case, read its
//! plan off the wire, integrate it (values, or tangent directions at a point), and make
//! the result header. The loops in `shm` and `mpi` only receive and send.

use floquet_farm::messages::{self as msg, ResultHeader, ResultKind, TaskHeader, TaskKind};
use floquet_shared::columns::{
    integrate_chunk, integrate_tangent_chunk, ChunkWorkspace, IntegrationPlan, CHUNK_WIDTH,
};
use floquet_shared::system::PeriodicSystem;
use std::time::Instant;

/// A task as it arrived: its header and its payload's parts (the grid's times, the point
/// of a tangent chunk, the columns).
pub(crate) struct Task<'a> {
    pub header: TaskHeader,
    pub kind: TaskKind,
    pub times: &'a [f64],
    pub point: Option<&'a [f64]>,
    pub columns: &'a [f64],
}

/// A worker's integration state for one case: its buffers and the last plan (a batch's
/// chunks, and a Newton solve's batches, share one grid).
pub(crate) struct ChunkStep<'s, S: PeriodicSystem> {
    system: &'s S,
    rows: usize,
    result_rows: usize,
    workspace: ChunkWorkspace<S>,
    last_plan: Option<IntegrationPlan>,
}

impl<'s, S: PeriodicSystem> ChunkStep<'s, S> {
    pub fn new(system: &'s S) -> Self {
        ChunkStep {
            system,
            rows: system.states() + system.controls(),
            result_rows: system.states() + system.trim_integrands(),
            workspace: ChunkWorkspace::new(system),
            last_plan: None,
        }
    }

    /// Rows per column, N + c.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Rows per result column, N + K.
    pub fn result_rows(&self) -> usize {
        self.result_rows
    }

    /// Whether the task fits the case: its rows, its grid, its column count and block
    /// width, the point of a tangent chunk (and a system with tangents), its method.
    pub fn check(&self, t: &Task) -> Result<(), String> {
        let (h, rows) = (&t.header, self.rows);
        let count = h.count as usize;
        let tangent = t.kind == TaskKind::Tangent;
        let fits = h.rows as usize == rows
            && t.times.len() >= 2
            && t.times.len() == h.grid_len as usize
            && (1..=CHUNK_WIDTH).contains(&count)
            && t.columns.len() == count * rows
            && t.point.is_some() == tangent
            && t.point.is_none_or(|p| p.len() == rows)
            && (!tangent || self.system.tangent_unsupported().is_none())
            && msg::method_from_code(h.method).is_some()
            && (h.width == 1 || h.width as usize == CHUNK_WIDTH)
            && count <= h.width as usize;
        if fits {
            Ok(())
        } else {
            Err(format!(
                "batch {} chunk {} has a layout that does not match the case ({} rows per \
                 column for {rows}, {} values for grid {} + {count} columns)",
                h.batch,
                h.chunk,
                h.rows,
                t.times.len() + t.point.map_or(0, <[f64]>::len) + t.columns.len(),
                h.grid_len
            ))
        }
    }

    /// Integrates a checked task into `out` (`result_rows × count`) and returns its
    /// result header (`worker` is the worker's id on the transport: pid or rank).
    pub fn run(&mut self, t: &Task, worker: u64, out: &mut [f64]) -> Result<ResultHeader, String> {
        let h = &t.header;
        let plan = msg::plan_from_wire(h.method, t.times, &self.last_plan)
            .ok_or_else(|| format!("batch {} has an invalid grid", h.batch))?;
        let t0 = Instant::now();
        let first = h.first_column as usize;
        let (sys, cw) = (self.system, &mut self.workspace);
        let r = match t.point {
            Some(point) => integrate_tangent_chunk(sys, &plan, point, t.columns, first, cw, out),
            None => integrate_chunk(sys, &plan, t.columns, first, h.width as usize, cw, out),
        };
        self.last_plan = Some(plan);
        let mut rh = ResultHeader {
            session: h.session,
            worker,
            batch: h.batch,
            busy_ns: t0.elapsed().as_nanos() as u64,
            kind: ResultKind::Ok as u32,
            chunk: h.chunk,
            count: h.count,
            rows: self.result_rows as u32,
            ..Default::default()
        };
        if let Err(ce) = r {
            rh.kind = ResultKind::NonFinite as u32;
            rh.column = ce.column as u32;
            rh.row = ce.row as u32;
            rh.step = ce.step as u32;
            rh.t = ce.t;
        }
        Ok(rh)
    }
}
