//! The MPI farm (cargo feature `mpi`): the same `Farm` behind the system's MPI (Open MPI or
//! MPICH, through rsmpi), for runs across machines. Under `mpirun -n P` every rank runs the
//! same command line; rank 0 is the coordinator and ranks 1 … P − 1 are the workers
//! (`floquet_worker::mpi::serve_if_worker` turns a worker rank into one before the
//! command does anything else). This module is rank 0's side and the protocol's constants.
//!
//! Protocol (point-to-point on `MPI_COMM_WORLD`; the header layouts are the shared-memory
//! farm's [`TaskHeader`] and [`ResultHeader`], carried as words by
//! [`crate::messages::task_words`] and friends):
//! - a farm's start: rank 0 broadcasts the case's byte length, FNV-1a hash, a 1 and the
//!   heartbeat interval in ns ([`heartbeat_interval`](crate::messages::heartbeat_interval)
//!   of the timeout), then its TOML text; each worker checks the hash, builds the system and waits for tasks. A job
//!   may run several farms (a sweep's points, compare's analyses); at its end rank 0
//!   broadcasts an end marker instead ([`finalize`]).
//! - a chunk: header (tag [`TAG_TASK`], u64 words), then the grid times ([`TAG_GRID`]),
//!   for a tangent chunk the point ([`TAG_POINT`]), and the chunk's columns
//!   ([`TAG_COLUMNS`]), all sent without blocking straight from the batch (no copy).
//!   Chunks are handed out on demand, at most [`DEPTH`](crate::messages::DEPTH) per worker, the same fixed-width
//!   chunks by column index as every farm, so the results are bit-identical to the
//!   in-process run.
//! - a result: header ([`TAG_RESULT`]), then for an integrated chunk its values
//!   ([`TAG_RESULT_DATA`]), received straight into the batch's result.
//! - a heartbeat: while a worker integrates, one word ([`TAG_HEARTBEAT`], sent without
//!   blocking from inside its integration loop, `floquet_shared::progress`) every
//!   heartbeat interval; rank 0 receives and counts it as the rank's progress.
//! - shutdown: a header of kind `Shutdown` to every worker when the farm is dropped.
//!
//! Faults: a rank that dies makes MPI end the whole job (the standard's default error
//! handler; `mpirun` reports which rank). A rank that holds chunks and shows no progress
//! (no result, no heartbeat) for longer than the timeout is hung, however long a chunk
//! takes: the coordinator prints which rank, which chunk and for how long it was silent,
//! and calls `MPI_Abort`, since MPI cannot release a hung rank's pending messages. Nobody
//! spins inside MPI: the coordinator probes every 20 µs during a batch, an idle worker
//! backs off from 20 µs to 1 ms (see `Backoff`).

use crate::ledger::{check_batch_rows, ChunkLedger};
use crate::messages::{
    fnv1a, method_code, result_from_words, task_words, ResultKind, TaskHeader, TaskKind,
    RESULT_WORDS, TASK_WORDS,
};
use floquet_shared::columns::{
    chunk_width, ColumnBatch, ColumnError, ColumnResults, IntegrationPlan,
};
use floquet_shared::farm::{Farm, FarmError, FarmStats};
use floquet_shared::system::PeriodicSystem;
use mpi::point_to_point::{Destination, Source};
use mpi::topology::{Communicator, Rank, SimpleCommunicator};
use mpi::traits::Root;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The `--farm` name that selects this farm.
pub const FARM_NAME: &str = crate::MPI_FARM_NAME;

pub const TAG_TASK: i32 = 1;
pub const TAG_GRID: i32 = 2;
pub const TAG_POINT: i32 = 3;
pub const TAG_COLUMNS: i32 = 4;
pub const TAG_RESULT: i32 = 5;
pub const TAG_RESULT_DATA: i32 = 6;
pub const TAG_HEARTBEAT: i32 = 7;

/// The exit code `MPI_Abort` ends a hung job with (the coordinator's farm-failure code).
pub const ABORT_CODE: i32 = 1;

/// MPI is initialized once per process and finalized by [`finalize`].
static UNIVERSE: Mutex<Option<mpi::environment::Universe>> = Mutex::new(None);

/// The job's communicator (starting MPI in this process if needed).
pub fn world() -> Result<SimpleCommunicator, String> {
    let mut u = UNIVERSE
        .lock()
        .map_err(|_| "MPI state poisoned".to_string())?;
    if u.is_none() {
        // Funneled: a worker rank has a second thread (its heartbeat timer,
        // `floquet_shared::progress`), which never calls MPI.
        let (universe, _) = mpi::initialize_with_threading(mpi::environment::Threading::Funneled)
            .ok_or_else(|| {
            "MPI was initialized twice (or finalized) in this process".to_string()
        })?;
        *u = Some(universe);
    }
    Ok(u.as_ref().expect("set above").world())
}

/// Ends MPI in this process, if it was started: on rank 0 it first tells the worker ranks
/// that the job is over (they are waiting for the next case), then `MPI_Finalize`. Call
/// once at exit, on every path (an error exit too, or the workers would wait).
pub fn finalize() {
    let Ok(mut u) = UNIVERSE.lock() else {
        return;
    };
    if let Some(universe) = u.as_ref() {
        let w = universe.world();
        if w.rank() == 0 && w.size() > 1 {
            let mut end = [0u64; 4];
            w.process_at_rank(0).broadcast_into(&mut end[..]);
        }
    }
    u.take();
}

/// This process's rank and the number of ranks (starting MPI if needed).
pub fn rank_and_size() -> Result<(Rank, Rank), String> {
    let w = world()?;
    Ok((w.rank(), w.size()))
}

/// Polling backoff while nothing arrives: from `min`, doubling to `max`. A transfer above
/// MPI's eager limit moves only while both sides call into MPI, so the poll interval is
/// the farm's latency per chunk: the coordinator, which has nothing else to do during a
/// batch, polls every 20 µs; a worker waiting for work backs off to 1 ms.
pub struct Backoff {
    now: Duration,
    min: Duration,
    max: Duration,
}

impl Backoff {
    pub fn new(min_us: u64, max_us: u64) -> Backoff {
        let min = Duration::from_micros(min_us);
        Backoff {
            now: min,
            min,
            max: Duration::from_micros(max_us),
        }
    }
    pub fn idle(&mut self) {
        std::thread::sleep(self.now);
        self.now = (self.now * 2).min(self.max);
    }
    pub fn reset(&mut self) {
        self.now = self.min;
    }
}

/// A message that breaks the protocol (another build, a garbled message): MPI cannot
/// cancel the receives posted for it, so the job ends with the message.
fn protocol_error(world: &SimpleCommunicator, m: String) -> ! {
    eprintln!("error: {m}; ending the job (MPI_Abort, exit code {ABORT_CODE})");
    world.abort(ABORT_CODE)
}

/// The coordinator's side (rank 0): every other rank is a worker.
pub struct MpiFarm {
    world: SimpleCommunicator,
    rows: usize,
    result_rows: usize,
    batch: u64,
    worker_timeout: Duration,
    stats: FarmStats,
}

impl MpiFarm {
    /// Broadcasts the case to the worker ranks. Must be called on rank 0 of a job of at
    /// least 2 ranks, whose other ranks serve (`floquet_worker::mpi::serve_if_worker`).
    pub fn for_system<S: PeriodicSystem>(
        case_text: &str,
        sys: &S,
        worker_timeout: Duration,
    ) -> Result<MpiFarm, FarmError> {
        let t0 = Instant::now();
        let world = world().map_err(FarmError::Startup)?;
        if world.rank() != 0 {
            return Err(FarmError::Startup(format!(
                "the MPI farm's coordinator must be rank 0, not {}",
                world.rank()
            )));
        }
        if world.size() < 2 {
            return Err(FarmError::Startup(
                "--farm mpi needs at least 2 MPI ranks, one coordinator and a worker \
                 (mpirun -n P with P >= 2)"
                    .into(),
            ));
        }
        let root = world.process_at_rank(0);
        let beat = crate::messages::heartbeat_interval(worker_timeout).as_nanos() as u64;
        let mut meta = [case_text.len() as u64, fnv1a(case_text.as_bytes()), 1, beat];
        root.broadcast_into(&mut meta[..]);
        let mut bytes = case_text.as_bytes().to_vec();
        root.broadcast_into(&mut bytes[..]);
        let workers = (world.size() - 1) as usize;
        Ok(MpiFarm {
            world,
            rows: sys.states() + sys.controls(),
            result_rows: sys.states() + sys.trim_integrands(),
            batch: 0,
            worker_timeout,
            stats: FarmStats {
                startup_s: t0.elapsed().as_secs_f64(),
                worker_busy_s: vec![0.0; workers],
                ..FarmStats::default()
            },
        })
    }
}

impl Farm for MpiFarm {
    fn integrate(
        &mut self,
        plan: &IntegrationPlan,
        batch: &ColumnBatch,
    ) -> Result<ColumnResults, FarmError> {
        check_batch_rows(batch, self.rows)?;
        self.batch += 1;
        let (rows, dim) = (self.rows, self.result_rows);
        let nchunks = batch.chunks();
        let times = plan.grid.times();
        let kind = TaskKind::for_batch(batch);
        // Every chunk's header, made before any send (the sends borrow them).
        let headers: Vec<[u64; TASK_WORDS]> = (0..nchunks)
            .map(|k| {
                let r = batch.chunk_range(k);
                task_words(&TaskHeader {
                    session: 0,
                    batch: self.batch,
                    kind: kind as u32,
                    chunk: k as u32,
                    first_column: r.start as u32,
                    count: r.len() as u32,
                    rows: rows as u32,
                    grid_len: times.len() as u32,
                    method: method_code(plan.method),
                    width: chunk_width(batch.count) as u32,
                })
            })
            .collect();
        let workers = (self.world.size() - 1) as usize;
        let mut ledger = ChunkLedger::new(nchunks, workers);
        let mut data = vec![0.0; dim * batch.count];
        // Each chunk's part of the result, received into directly.
        let mut targets: Vec<Option<&mut [f64]>> = data
            .chunks_mut(floquet_shared::columns::CHUNK_WIDTH * dim)
            .map(Some)
            .collect();
        let world = &self.world;
        let stats = &mut self.stats;
        let timeout = self.worker_timeout;
        let mut hung = None;
        mpi::request::scope(|scope| {
            // Headers and values are separate sends (the requests carry their types).
            let mut requests = Vec::new();
            let mut value_requests = Vec::new();
            // The posted receive of each dispatched chunk's values (MPI matches a rank's
            // messages of one tag in order, and a worker answers its chunks in order).
            let mut receives: Vec<Option<_>> = (0..nchunks).map(|_| None).collect();
            let mut backoff = Backoff::new(20, 20);
            loop {
                // Settled: every chunk is in, or the lowest failure is known. Chunks still
                // in flight are received (and dropped) before the batch returns, so no
                // result of this batch reaches the next one.
                if ledger.settled() && ledger.drained() {
                    break;
                }
                let tp = Instant::now();
                let _ = ledger.hand_out(
                    |_| true,
                    |k, chunk| -> Result<(), ()> {
                        let dest = world.process_at_rank(k as Rank + 1);
                        let r = batch.chunk_range(chunk);
                        let cols = &batch.data[r.start * rows..r.end * rows];
                        requests.push(dest.immediate_send_with_tag(
                            scope,
                            &headers[chunk][..],
                            TAG_TASK,
                        ));
                        value_requests.push(dest.immediate_send_with_tag(scope, times, TAG_GRID));
                        if let Some(point) = &batch.base {
                            value_requests.push(dest.immediate_send_with_tag(
                                scope,
                                &point[..],
                                TAG_POINT,
                            ));
                        }
                        value_requests.push(dest.immediate_send_with_tag(scope, cols, TAG_COLUMNS));
                        let target = targets[chunk].take().expect("each chunk is sent once");
                        receives[chunk] = Some(dest.immediate_receive_into_with_tag(
                            scope,
                            target,
                            TAG_RESULT_DATA,
                        ));
                        stats.chunks_sent += 1;
                        Ok(())
                    },
                );
                stats.publish_s += tp.elapsed().as_secs_f64();
                let tg = Instant::now();
                let mut arrived = false;
                while let Some((msg, status)) = world
                    .any_process()
                    .immediate_matched_probe_with_tag(TAG_RESULT)
                {
                    arrived = true;
                    let mut words = [0u64; RESULT_WORDS];
                    msg.matched_receive_into(&mut words[..]);
                    let src = status.source_rank();
                    let Some(h) = result_from_words(&words) else {
                        protocol_error(world, format!("MPI rank {src}: a malformed result header"));
                    };
                    let chunk = h.chunk as usize;
                    let slot = (src - 1) as usize;
                    if h.batch != self.batch {
                        // Cannot happen (every batch drains its chunks); refuse rather
                        // than mix batches.
                        protocol_error(
                            world,
                            format!(
                                "MPI rank {src}: a result of batch {} during batch {}",
                                h.batch, self.batch
                            ),
                        );
                    }
                    stats.worker_busy_s[slot] += h.busy_ns as f64 * 1e-9;
                    if chunk >= nchunks || !ledger.holds(slot, chunk) || receives[chunk].is_none() {
                        protocol_error(
                            world,
                            format!(
                                "MPI rank {src}: a result for chunk {chunk}, which it was not sent"
                            ),
                        );
                    }
                    // Its values follow the header at once.
                    receives[chunk].take().expect("checked above").wait();
                    let outcome = if h.kind == ResultKind::NonFinite as u32 {
                        Err(ColumnError {
                            column: h.column as usize,
                            row: h.row as usize,
                            step: h.step as usize,
                            t: h.t,
                        })
                    } else if h.count as usize != batch.chunk_range(chunk).len()
                        || h.rows as usize != dim
                    {
                        protocol_error(
                            world,
                            format!(
                                "MPI rank {src}: chunk {chunk} came as {} columns of {} for {} of \
                             {dim}",
                                h.count,
                                h.rows,
                                batch.chunk_range(chunk).len()
                            ),
                        );
                    } else {
                        Ok(())
                    };
                    ledger.answered(Some(slot), chunk, outcome);
                }
                arrived |=
                    receive_heartbeats(world, |rank| ledger.heard_from(Some((rank - 1) as usize)));
                stats.gather_s += tg.elapsed().as_secs_f64();
                requests = requests
                    .into_iter()
                    .filter_map(|r| r.test().err())
                    .collect();
                value_requests = value_requests
                    .into_iter()
                    .filter_map(|r| r.test().err())
                    .collect();
                for k in 0..workers {
                    if let Some((chunk, silent)) = ledger.silent_past(k, timeout) {
                        hung = Some((k + 1, chunk, silent));
                    }
                }
                if hung.is_some() {
                    // MPI_Abort below, inside the scope: the pending sends are never
                    // completed and never dropped.
                    break;
                }
                if !arrived {
                    let tw = Instant::now();
                    backoff.idle();
                    stats.wait_s += tw.elapsed().as_secs_f64();
                } else {
                    backoff.reset();
                }
            }
            if let Some((rank, chunk, silent)) = hung {
                eprintln!(
                    "error: MPI rank {rank} has shown no progress for {:.1} s (holding chunk \
                     {chunk} of batch {}), longer than --worker-timeout {:.1} s: it is hung; \
                     ending the job (MPI_Abort, exit code {ABORT_CODE})",
                    silent.as_secs_f64(),
                    self.batch,
                    timeout.as_secs_f64()
                );
                world.abort(ABORT_CODE);
            }
            // Sends still in flight finish before their buffers go (the scope's rule).
            for r in requests {
                r.wait();
            }
            for r in value_requests {
                r.wait();
            }
        });
        ledger.finish(dim, batch.count, data)
    }

    fn workers(&self) -> usize {
        (self.world.size() - 1) as usize
    }

    fn stats(&self) -> FarmStats {
        self.stats.clone()
    }
}

impl Drop for MpiFarm {
    fn drop(&mut self) {
        let bye = task_words(&TaskHeader {
            kind: TaskKind::Shutdown as u32,
            ..Default::default()
        });
        for r in 1..self.world.size() {
            self.world
                .process_at_rank(r)
                .send_with_tag(&bye[..], TAG_TASK);
        }
        // Beats of the last chunks (a later farm of the job would receive them too).
        receive_heartbeats(&self.world, |_| {});
    }
}

/// Receives every heartbeat that has arrived, calling `from(rank)` for each; returns
/// whether there was one.
fn receive_heartbeats(world: &SimpleCommunicator, mut from: impl FnMut(Rank)) -> bool {
    let mut any = false;
    while let Some((msg, status)) = world
        .any_process()
        .immediate_matched_probe_with_tag(TAG_HEARTBEAT)
    {
        let mut word = [0u64; 1];
        msg.matched_receive_into(&mut word[..]);
        from(status.source_rank());
        any = true;
    }
    any
}
