//! The bookkeeping of one batch across worker processes, the same for every
//! multi-process farm: which chunks wait, which worker holds which (at most
//! [`DEPTH`](crate::messages::DEPTH) each, handed out round-robin so every worker starts
//! at once), which are in, and when the batch may end (every chunk in, or every chunk
//! below the lowest failing one in, so the error every farm reports, that chunk's, is
//! known), and when each worker last showed progress (a result, a heartbeat, or being
//! handed work while it held none): a worker that holds chunks and has shown none for
//! longer than the timeout is hung, however long a chunk takes. The transports (`shm`,
//! `mpi`) only move the bytes.

use crate::messages::DEPTH;
use floquet_shared::columns::{ColumnBatch, ColumnError, ColumnResults};
use floquet_shared::farm::{batch_outcome, FarmError};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

pub(crate) struct ChunkLedger {
    pending: VecDeque<usize>,
    /// The chunks each worker slot holds, in the order they were sent.
    outstanding: Vec<Vec<usize>>,
    /// Per worker slot: its last sign of progress.
    seen: Vec<Instant>,
    completed: Vec<bool>,
    left: usize,
    failures: Vec<(usize, ColumnError)>,
}

impl ChunkLedger {
    /// A batch of `chunks` chunks, all waiting, for `workers` worker slots.
    pub fn new(chunks: usize, workers: usize) -> ChunkLedger {
        ChunkLedger {
            pending: (0..chunks).collect(),
            outstanding: vec![Vec::new(); workers],
            seen: vec![Instant::now(); workers],
            completed: vec![false; chunks],
            left: chunks,
            failures: Vec::new(),
        }
    }

    /// Chunks not yet in.
    pub fn unfinished(&self) -> usize {
        self.left
    }

    /// Room for workers that joined during the batch.
    pub fn ensure_workers(&mut self, workers: usize) {
        if self.outstanding.len() < workers {
            self.outstanding.resize(workers, Vec::new());
            self.seen.resize(workers, Instant::now());
        }
    }

    /// Whether the batch's outcome is known: every chunk in, or the lowest failure's.
    pub fn settled(&self) -> bool {
        self.left == 0
            || self
                .failures
                .iter()
                .map(|f| f.0)
                .min()
                .is_some_and(|low| self.completed[..low].iter().all(|&c| c))
    }

    /// Whether no worker holds a chunk of this batch any more.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub fn drained(&self) -> bool {
        self.outstanding.iter().all(|o| o.is_empty())
    }

    /// Hands waiting chunks to the workers `available` accepts, round-robin, one chunk
    /// per worker per pass, until each holds [`DEPTH`] or none waits (nothing once the
    /// batch is settled). `send(worker, chunk)` moves the chunk. A worker handed work while
    /// it held none starts its clock of progress now (it was idle, not silent).
    pub fn hand_out<E>(
        &mut self,
        available: impl Fn(usize) -> bool,
        mut send: impl FnMut(usize, usize) -> Result<(), E>,
    ) -> Result<(), E> {
        if self.settled() {
            return Ok(());
        }
        for _ in 0..DEPTH {
            for (w, held) in self.outstanding.iter_mut().enumerate() {
                if !available(w) || held.len() >= DEPTH {
                    continue;
                }
                let Some(chunk) = self.pending.pop_front() else {
                    break;
                };
                send(w, chunk)?;
                if held.is_empty() {
                    self.seen[w] = Instant::now();
                }
                held.push(chunk);
            }
        }
        Ok(())
    }

    /// Whether `chunk` is in (answered by some worker).
    pub fn is_in(&self, chunk: usize) -> bool {
        self.completed.get(chunk).copied().unwrap_or(false)
    }

    /// Whether `worker` was handed `chunk` and has not answered it.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub fn holds(&self, worker: usize, chunk: usize) -> bool {
        self.outstanding
            .get(worker)
            .is_some_and(|o| o.contains(&chunk))
    }

    /// A chunk's answer from `worker` (None: a worker the farm does not know): its
    /// integrated values (`Ok`) or its non-finite column. Returns whether it is the
    /// chunk's first answer (after a re-send a duplicate may come, with the same values).
    /// An answer is a sign of progress of its worker.
    pub fn answered(
        &mut self,
        worker: Option<usize>,
        chunk: usize,
        outcome: Result<(), ColumnError>,
    ) -> bool {
        if let Some(w) = worker.filter(|&w| w < self.outstanding.len()) {
            self.outstanding[w].retain(|&c| c != chunk);
            self.seen[w] = Instant::now();
        }
        if chunk >= self.completed.len() || self.completed[chunk] {
            return false;
        }
        if let Err(e) = outcome {
            self.failures.push((chunk, e));
        }
        self.completed[chunk] = true;
        self.left -= 1;
        true
    }

    /// A heartbeat from `worker` (None or out of range: a worker the farm does not know):
    /// it is integrating, however long its chunk takes.
    pub fn heard_from(&mut self, worker: Option<usize>) {
        if let Some(s) = worker.and_then(|w| self.seen.get_mut(w)) {
            *s = Instant::now();
        }
    }

    /// When `worker` holds chunks and has shown no progress for longer than `timeout`
    /// (it is hung): the chunk it has held longest and how long it has been silent.
    pub fn silent_past(&self, worker: usize, timeout: Duration) -> Option<(usize, Duration)> {
        let first = *self.outstanding[worker].first()?;
        let silent = self.seen[worker].elapsed();
        (silent > timeout).then_some((first, silent))
    }

    /// A lost worker's chunks back to the front of the queue (those not yet in); returns
    /// how many it held.
    pub fn requeue(&mut self, worker: usize) -> usize {
        let held = std::mem::take(&mut self.outstanding[worker]);
        for &c in &held {
            if !self.completed[c] {
                self.pending.push_front(c);
            }
        }
        held.len()
    }

    /// The batch's outcome ([`batch_outcome`]) with its `rows × count` values.
    pub fn finish(
        self,
        rows: usize,
        count: usize,
        data: Vec<f64>,
    ) -> Result<ColumnResults, FarmError> {
        batch_outcome(rows, count, data, self.failures)
    }
}

/// A batch whose rows are not the farm's (N + c).
pub(crate) fn check_batch_rows(batch: &ColumnBatch, rows: usize) -> Result<(), FarmError> {
    if batch.rows != rows {
        return Err(FarmError::Mismatch(format!(
            "batch of {} rows for a farm of {rows}",
            batch.rows
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nonfinite(column: usize) -> ColumnError {
        ColumnError {
            column,
            row: 0,
            step: 1,
            t: 0.5,
        }
    }

    /// Round-robin hand-out, at most DEPTH per worker; answers free the worker; a
    /// duplicate answer counts once; a lost worker's chunks go back to the front.
    #[test]
    fn hands_out_round_robin_to_depth_and_requeues_a_lost_workers_chunks() {
        let mut l = ChunkLedger::new(7, 2);
        let mut sent = Vec::new();
        l.hand_out(
            |_| true,
            |w, c| -> Result<(), ()> {
                sent.push((w, c));
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(sent, [(0, 0), (1, 1), (0, 2), (1, 3)]);
        assert_eq!(DEPTH, 2);
        assert!(l.holds(1, 3) && !l.holds(0, 3));
        assert!(l.answered(Some(0), 0, Ok(())));
        assert!(!l.answered(Some(1), 0, Ok(())), "a duplicate counts once");
        assert_eq!(l.unfinished(), 6);
        // Worker 1 is lost holding 1 and 3: they are handed out again first.
        assert_eq!(l.requeue(1), 2);
        sent.clear();
        l.hand_out(
            |w| w == 0,
            |w, c| -> Result<(), ()> {
                sent.push((w, c));
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(
            sent,
            [(0, 3)],
            "worker 0 holds chunk 2 and has room for one"
        );
        assert!(
            l.silent_past(0, Duration::ZERO).is_some()
                && l.silent_past(1, Duration::ZERO).is_none(),
            "only a worker that holds chunks can be silent"
        );
        assert!(l.silent_past(0, Duration::from_secs(3600)).is_none());
        assert!(!l.settled() && !l.drained());
    }

    /// A worker is hung when it holds chunks and shows no progress for longer than the
    /// timeout, not when it merely holds a chunk that long: heartbeats and answers keep it
    /// alive; an idle worker handed work starts afresh.
    #[test]
    fn a_worker_is_hung_when_silent_not_when_slow() {
        let timeout = Duration::from_millis(60);
        let mut l = ChunkLedger::new(3, 1);
        l.hand_out(|_| true, |_, _| -> Result<(), ()> { Ok(()) })
            .unwrap();
        assert!(l.holds(0, 0) && l.holds(0, 1));
        for _ in 0..6 {
            std::thread::sleep(Duration::from_millis(20));
            l.heard_from(Some(0));
            assert!(l.silent_past(0, timeout).is_none(), "it beats: not hung");
        }
        // 120 ms holding chunk 0, never silent for 60 ms.
        std::thread::sleep(Duration::from_millis(80));
        let (chunk, silent) = l.silent_past(0, timeout).expect("silent for 80 ms");
        assert_eq!(chunk, 0);
        assert!(silent >= Duration::from_millis(80) && silent < Duration::from_millis(1000));
        // An answer is progress too.
        l.answered(Some(0), 0, Ok(()));
        assert!(l.silent_past(0, timeout).is_none());
        l.heard_from(None);
        l.heard_from(Some(7));
        // Idle, then handed work: its silence starts at the hand-out.
        l.answered(Some(0), 1, Ok(()));
        std::thread::sleep(Duration::from_millis(80));
        assert!(l.silent_past(0, timeout).is_none(), "idle is not silent");
        l.hand_out(|_| true, |_, _| -> Result<(), ()> { Ok(()) })
            .unwrap();
        assert!(l.holds(0, 2) && l.silent_past(0, timeout).is_none());
    }

    /// The batch is settled once every chunk below the lowest failure is in, and ends with
    /// that failure whatever order the failures came in; with none, with the values.
    #[test]
    fn ends_with_the_lowest_failing_chunk_once_every_chunk_below_it_is_in() {
        let mut l = ChunkLedger::new(4, 1);
        assert!(l.answered(None, 3, Err(nonfinite(30))));
        assert!(l.answered(None, 2, Err(nonfinite(20))));
        assert!(!l.settled(), "chunks 0 and 1 are not in");
        l.answered(None, 0, Ok(()));
        l.answered(None, 1, Ok(()));
        assert!(l.settled());
        match l.finish(1, 4, vec![0.0; 4]) {
            Err(FarmError::NonFinite(e)) => assert_eq!(e.column, 20),
            other => panic!("{other:?}"),
        }
        let mut l = ChunkLedger::new(2, 1);
        l.answered(None, 1, Ok(()));
        l.answered(None, 0, Ok(()));
        assert!(l.settled() && l.drained());
        let r = l.finish(1, 2, vec![1.0, 2.0]).unwrap();
        assert_eq!((r.rows, r.count, r.data), (1, 2, vec![1.0, 2.0]));
        assert!(
            !ChunkLedger::new(1, 1).answered(None, 5, Ok(())),
            "no such chunk"
        );
    }
}
