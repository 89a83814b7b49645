//! Where the columns of a batch are integrated. The Newton loop only ever sees [`Farm`];
//! this module provides the in-process implementations, [`SequentialFarm`] (the calling
//! thread) and [`ThreadFarm`] (scoped threads), and multi-process farms plug in behind
//! the same trait (the `floquet-farm` crate). Every farm integrates the same fixed-width
//! chunks (`columns::chunk_width`), so all of them return bit-identical results, and a
//! batch with non-finite columns reports the lowest-numbered failing chunk's error.

use crate::columns::{
    integrate_batch, integrate_batch_chunk, ChunkWorkspace, ColumnBatch, ColumnError,
    ColumnResults, IntegrationPlan,
};
use crate::system::PeriodicSystem;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Why a farm could not return a batch's results.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum FarmError {
    /// A column's integration went NaN/Inf: the first failing column of the
    /// lowest-numbered failing chunk, whatever farm computed it.
    NonFinite(ColumnError),
    /// The run was interrupted (Ctrl-C, SIGTERM).
    Interrupted,
    /// Every worker was lost with chunks of the batch still unfinished.
    NoWorkers {
        /// The farm's name (its shared-memory prefix), where it has one.
        farm: String,
        unfinished: usize,
        chunks: usize,
    },
    /// No worker came up in time.
    Startup(String),
    /// A worker reported an error it could not recover from (its own message).
    Worker(String),
    /// The transport failed: the operation and the transport's own error.
    Transport(String),
    /// The batch does not fit the farm (rows, result lengths).
    Mismatch(String),
}

impl std::fmt::Display for FarmError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FarmError::NonFinite(e) => e.fmt(f),
            FarmError::Interrupted => f.write_str("interrupted"),
            FarmError::NoWorkers {
                farm,
                unfinished,
                chunks,
            } => write!(
                f,
                "no worker is left (of farm {farm}) with {unfinished} of {chunks} chunks unfinished"
            ),
            FarmError::Startup(m)
            | FarmError::Worker(m)
            | FarmError::Transport(m)
            | FarmError::Mismatch(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for FarmError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            FarmError::NonFinite(e) => Some(e),
            _ => None,
        }
    }
}

/// Integrates batches of columns; results come back in column order and must not depend
/// on how the farm splits the work.
pub trait Farm {
    fn integrate(
        &mut self,
        plan: &IntegrationPlan,
        batch: &ColumnBatch,
    ) -> Result<ColumnResults, FarmError>;

    /// Worker processes behind this farm (0 = in-process).
    fn workers(&self) -> usize;

    /// Where the farm's time went so far (zeros for in-process farms).
    fn stats(&self) -> FarmStats {
        FarmStats::default()
    }

    /// Whether the run was asked to stop (Ctrl-C, SIGTERM) while no batch was running.
    /// A batch reports a stop itself ([`FarmError::Interrupted`]); the engine asks this
    /// between its serial phases (before and after a grid selection, after the trim and
    /// after the eigenanalysis), which would otherwise run to the end and report success.
    /// Once true it stays true.
    fn interrupted(&mut self) -> bool {
        false
    }
}

/// `Err(Interrupted)` when `farm` was asked to stop between batches
/// ([`Farm::interrupted`]): the check the engine makes around its serial phases.
pub fn check_stop(farm: &mut dyn Farm) -> Result<(), FarmError> {
    if farm.interrupted() {
        Err(FarmError::Interrupted)
    } else {
        Ok(())
    }
}

/// A farm's own instrumentation, accumulated over all batches.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FarmStats {
    /// Seconds from starting the workers until they were ready (not part of any batch).
    pub startup_s: f64,
    /// Coordinator time writing columns into shared memory and notifying workers.
    pub publish_s: f64,
    /// Coordinator time reading results out of shared memory into the batch result.
    pub gather_s: f64,
    /// Coordinator time blocked waiting for workers.
    pub wait_s: f64,
    /// Busy integration time of each worker slot (in the order workers joined).
    pub worker_busy_s: Vec<f64>,
    /// Chunks handed out (including ones re-sent after a worker was lost).
    pub chunks_sent: usize,
    /// Workers that died or hung and were dropped.
    pub workers_lost: usize,
}

/// Integrates every chunk in the calling thread.
pub struct SequentialFarm<'a, S: PeriodicSystem> {
    system: &'a S,
    cw: ChunkWorkspace<S>,
    stop: Option<Arc<AtomicBool>>,
}

impl<'a, S: PeriodicSystem> SequentialFarm<'a, S> {
    pub fn new(system: &'a S) -> SequentialFarm<'a, S> {
        SequentialFarm {
            system,
            cw: ChunkWorkspace::new(system),
            stop: None,
        }
    }

    /// The same farm, ending a batch with [`FarmError::Interrupted`] before its next chunk
    /// once `stop` is set (another thread's Ctrl-C). Results are unchanged otherwise.
    pub fn stopped_by(mut self, stop: Arc<AtomicBool>) -> Self {
        self.stop = Some(stop);
        self
    }
}

impl<S: PeriodicSystem> Farm for SequentialFarm<'_, S> {
    fn interrupted(&mut self) -> bool {
        self.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst))
    }

    fn integrate(
        &mut self,
        plan: &IntegrationPlan,
        batch: &ColumnBatch,
    ) -> Result<ColumnResults, FarmError> {
        check_rows(self.system, batch)?;
        let Some(stop) = self.stop.clone() else {
            return integrate_batch(self.system, plan, batch, &mut self.cw)
                .map_err(FarmError::NonFinite);
        };
        let dim = self.system.states() + self.system.trim_integrands();
        let mut data = vec![0.0; dim * batch.count];
        for ch in 0..batch.chunks() {
            if stop.load(Ordering::SeqCst) {
                return Err(FarmError::Interrupted);
            }
            let r = batch.chunk_range(ch);
            let out = &mut data[r.start * dim..r.end * dim];
            integrate_batch_chunk(self.system, plan, batch, ch, &mut self.cw, out)
                .map_err(FarmError::NonFinite)?;
        }
        Ok(ColumnResults {
            rows: dim,
            count: batch.count,
            data,
        })
    }

    fn workers(&self) -> usize {
        0
    }
}

fn check_rows<S: PeriodicSystem>(system: &S, batch: &ColumnBatch) -> Result<(), FarmError> {
    let rows = system.states() + system.controls();
    if batch.rows != rows {
        return Err(FarmError::Mismatch(format!(
            "batch of {} rows for a system of {rows} (states + controls)",
            batch.rows
        )));
    }
    if batch.base.is_some() {
        if let Some(why) = system.tangent_unsupported() {
            return Err(FarmError::Mismatch(format!(
                "a batch of tangent directions for a system without tangents ({why})"
            )));
        }
    }
    Ok(())
}

/// Integrates the chunks of a batch on `threads` scoped threads in this process, for
/// library users who want parallelism without worker processes. Chunks are handed out in
/// index order from a shared counter; each is integrated exactly as [`SequentialFarm`]
/// integrates it, so results are bit-identical for any thread count.
pub struct ThreadFarm<'a, S: PeriodicSystem> {
    system: &'a S,
    workspaces: Vec<ChunkWorkspace<S>>,
    stop: Option<Arc<AtomicBool>>,
}

impl<'a, S: PeriodicSystem> ThreadFarm<'a, S> {
    /// A farm of `threads` threads (at least 1).
    pub fn new(system: &'a S, threads: usize) -> ThreadFarm<'a, S> {
        ThreadFarm {
            system,
            workspaces: (0..threads.max(1))
                .map(|_| ChunkWorkspace::new(system))
                .collect(),
            stop: None,
        }
    }

    /// As [`SequentialFarm::stopped_by`]: no chunk starts once `stop` is set, and the
    /// batch ends with [`FarmError::Interrupted`].
    pub fn stopped_by(mut self, stop: Arc<AtomicBool>) -> Self {
        self.stop = Some(stop);
        self
    }

    pub fn threads(&self) -> usize {
        self.workspaces.len()
    }
}

impl<S: PeriodicSystem> Farm for ThreadFarm<'_, S> {
    fn interrupted(&mut self) -> bool {
        self.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst))
    }

    fn integrate(
        &mut self,
        plan: &IntegrationPlan,
        batch: &ColumnBatch,
    ) -> Result<ColumnResults, FarmError> {
        check_rows(self.system, batch)?;
        let system = self.system;
        let dim = system.states() + system.trim_integrands();
        let nchunks = batch.chunks();
        let mut data = vec![0.0; dim * batch.count];
        // Output slices of each chunk, taken by whichever thread claims the chunk.
        let mut outs: Vec<Option<&mut [f64]>> = Vec::with_capacity(nchunks);
        let mut rest = data.as_mut_slice();
        for ch in 0..nchunks {
            let len = batch.chunk_range(ch).len() * dim;
            let (head, tail) = rest.split_at_mut(len);
            outs.push(Some(head));
            rest = tail;
        }
        let outs = Mutex::new(outs);
        let next = AtomicUsize::new(0);
        // Lowest failing chunk so far: chunks above it are not started any more. Chunks
        // below it were all claimed before it (the counter only grows), so they finish and
        // the reported error is the lowest failing chunk's, as in the sequential farm.
        let failed_at = AtomicUsize::new(usize::MAX);
        let failures = Mutex::new(Vec::<(usize, ColumnError)>::new());
        let stop = self.stop.as_deref();
        let interrupted = AtomicBool::new(false);
        std::thread::scope(|scope| {
            for cw in self.workspaces.iter_mut() {
                let (outs, next, failed_at, failures) = (&outs, &next, &failed_at, &failures);
                let interrupted = &interrupted;
                scope.spawn(move || loop {
                    if stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                        interrupted.store(true, Ordering::SeqCst);
                        return;
                    }
                    let ch = next.fetch_add(1, Ordering::SeqCst);
                    if ch >= nchunks || ch > failed_at.load(Ordering::SeqCst) {
                        return;
                    }
                    let out = outs.lock().expect("no thread panics holding it")[ch]
                        .take()
                        .expect("each chunk is claimed once");
                    if let Err(e) = integrate_batch_chunk(system, plan, batch, ch, cw, out) {
                        failed_at.fetch_min(ch, Ordering::SeqCst);
                        failures
                            .lock()
                            .expect("no thread panics holding it")
                            .push((ch, e));
                    }
                });
            }
        });
        if interrupted.into_inner() {
            return Err(FarmError::Interrupted);
        }
        let failures = failures.into_inner().expect("threads joined");
        batch_outcome(dim, batch.count, data, failures)
    }

    fn workers(&self) -> usize {
        0
    }
}

/// The end of a batch, the same in every farm: the lowest-numbered failing chunk's error
/// (whoever computed it and in whatever order the failures came), else the results,
/// `rows × count` column-major.
pub fn batch_outcome(
    rows: usize,
    count: usize,
    data: Vec<f64>,
    failures: Vec<(usize, ColumnError)>,
) -> Result<ColumnResults, FarmError> {
    match failures.into_iter().min_by_key(|(chunk, _)| *chunk) {
        Some((_, e)) => Err(FarmError::NonFinite(e)),
        None => Ok(ColumnResults { rows, count, data }),
    }
}
