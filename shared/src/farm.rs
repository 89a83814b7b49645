//! Where the columns of a batch are integrated. The Newton loop only ever sees [`Farm`];
//! this module provides the in-process sequential implementation, and multi-process
//! farms plug in behind the same trait.

use crate::columns::{
    integrate_batch, ChunkWorkspace, ColumnBatch, ColumnError, ColumnResults, IntegrationPlan,
};
use crate::system::PeriodicSystem;

/// Why a farm could not return a batch's results.
#[derive(Debug, Clone, PartialEq)]
pub enum FarmError {
    /// A column's integration went NaN/Inf.
    NonFinite(ColumnError),
    /// The farm itself failed (a worker died with no replacement, a timeout, ...).
    Failed(String),
}

impl std::fmt::Display for FarmError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FarmError::NonFinite(e) => e.fmt(f),
            FarmError::Failed(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for FarmError {}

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
}

impl<'a, S: PeriodicSystem> SequentialFarm<'a, S> {
    pub fn new(system: &'a S) -> SequentialFarm<'a, S> {
        SequentialFarm {
            system,
            cw: ChunkWorkspace::new(system),
        }
    }
}

impl<S: PeriodicSystem> Farm for SequentialFarm<'_, S> {
    fn integrate(
        &mut self,
        plan: &IntegrationPlan,
        batch: &ColumnBatch,
    ) -> Result<ColumnResults, FarmError> {
        integrate_batch(self.system, plan, batch, &mut self.cw).map_err(FarmError::NonFinite)
    }

    fn workers(&self) -> usize {
        0
    }
}
