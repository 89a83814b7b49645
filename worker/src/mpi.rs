//! The MPI worker ranks (cargo feature `mpi`): under `mpirun -n P` ranks 1 … P − 1 serve
//! the chunks rank 0's `floquet_farm::mpi::MpiFarm` hands out, with the same chunk step
//! as the shared-memory worker. The protocol is described in `floquet_farm::mpi`.

use crate::chunk::{ChunkStep, Task};
use floquet_farm::messages::{fnv1a, result_words, task_from_words, TaskKind};
use floquet_farm::mpi::{
    world, Backoff, ABORT_CODE, TAG_COLUMNS, TAG_GRID, TAG_HEARTBEAT, TAG_POINT, TAG_RESULT,
    TAG_RESULT_DATA, TAG_TASK,
};
use floquet_shared::system::PeriodicSystem;
use mpi::point_to_point::{Destination, Source};
use mpi::request::{Request, StaticScope};
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::Root;
use std::time::Duration;

/// On a worker rank (rank ≥ 1): serves the job's farms one after another (each starts
/// with the case's broadcast and ends with a shutdown task) until rank 0 says the job is
/// over (`floquet_farm::mpi::finalize` on rank 0), and returns `Ok(true)`; the caller then exits. On rank 0
/// returns `Ok(false)` at once. A worker that cannot go on (the case does not parse, its
/// hash does not match) aborts the job with a message.
pub fn serve_if_worker() -> Result<bool, String> {
    let w = world()?;
    if w.rank() == 0 {
        return Ok(false);
    }
    let root = w.process_at_rank(0);
    let fail = |m: String| -> ! {
        eprintln!("error: MPI rank {}: {m}", w.rank());
        w.abort(ABORT_CODE)
    };
    loop {
        // [byte length, FNV-1a hash, 1, heartbeat ns] before a case; zeros when the job is
        // over.
        let mut meta = [0u64; 4];
        root.broadcast_into(&mut meta[..]);
        if meta[2] == 0 {
            return Ok(true);
        }
        let mut bytes = vec![0u8; meta[0] as usize];
        root.broadcast_into(&mut bytes[..]);
        if fnv1a(&bytes) != meta[1] {
            fail("the case text arrived with another hash than it was sent with".into());
        }
        let text =
            String::from_utf8(bytes).unwrap_or_else(|_| fail("the case text is not UTF-8".into()));
        let case = floquet_models::case::parse_case(&text, "<case broadcast by rank 0>")
            .unwrap_or_else(|e| fail(format!("the case does not parse here: {e}")));
        let every = Duration::from_nanos(meta[3]);
        floquet_models::with_system!(case, sys => serve(&w, sys, every));
    }
}

/// The word a heartbeat carries (its arrival is the message).
static BEAT: [u64; 1] = [0];

/// This rank's heartbeats to rank 0: a send without blocking, at most one in flight (a
/// beat while the last is still pending is skipped); the last is completed on drop.
struct Heartbeats {
    world: SimpleCommunicator,
    pending: Option<Request<'static, [u64], StaticScope>>,
}

impl Heartbeats {
    fn beat(&mut self) {
        if let Some(r) = self.pending.take() {
            if let Err(r) = r.test() {
                self.pending = Some(r);
                return;
            }
        }
        let root = self.world.process_at_rank(0);
        self.pending = Some(root.immediate_send_with_tag(StaticScope, &BEAT[..], TAG_HEARTBEAT));
    }
}

impl Drop for Heartbeats {
    fn drop(&mut self) {
        if let Some(r) = self.pending.take() {
            r.wait();
        }
    }
}

/// The worker loop: one chunk at a time, results straight back; while it integrates, a
/// heartbeat every `every` (none when zero).
fn serve<S: PeriodicSystem>(w: &SimpleCommunicator, sys: &S, every: Duration) {
    let _beats = (!every.is_zero()).then(|| {
        let mut h = Heartbeats {
            world: SimpleCommunicator::world(),
            pending: None,
        };
        floquet_shared::progress::install(every, move || h.beat())
    });
    let root = w.process_at_rank(0);
    let mut step = ChunkStep::new(sys);
    let mut backoff = Backoff::new(20, 1000);
    let fail = |m: String| -> ! {
        eprintln!("error: MPI rank {}: {m}", w.rank());
        w.abort(ABORT_CODE)
    };
    loop {
        // Poll for the next task instead of a blocking receive: MPI implementations spin
        // inside blocking calls, which would take a core from the coordinator's serial work.
        if root.immediate_probe_with_tag(TAG_TASK).is_none() {
            backoff.idle();
            continue;
        }
        backoff.reset();
        let (words, _) = root.receive_vec_with_tag::<u64>(TAG_TASK);
        let Some(h) = task_from_words(&words) else {
            fail(format!("a task header of {} words", words.len()));
        };
        let kind = match TaskKind::try_from(h.kind) {
            Ok(k) => k,
            Err(e) => fail(format!("the unknown task kind {} (another build?)", e.0)),
        };
        if kind == TaskKind::Shutdown {
            return;
        }
        let (times, _) = root.receive_vec_with_tag::<f64>(TAG_GRID);
        let point = if kind == TaskKind::Tangent {
            Some(root.receive_vec_with_tag::<f64>(TAG_POINT).0)
        } else {
            None
        };
        let (columns, _) = root.receive_vec_with_tag::<f64>(TAG_COLUMNS);
        let task = Task {
            header: h,
            kind,
            times: &times,
            point: point.as_deref(),
            columns: &columns,
        };
        step.check(&task).unwrap_or_else(|m| fail(m));
        let mut out = vec![0.0; h.count as usize * step.result_rows()];
        let rh = step
            .run(&task, w.rank() as u64, &mut out)
            .unwrap_or_else(|m| fail(m));
        root.send_with_tag(&result_words(&rh)[..], TAG_RESULT);
        // The values follow even for a non-finite chunk: the coordinator has posted their
        // receive in dispatch order.
        root.send_with_tag(&out[..], TAG_RESULT_DATA);
    }
}
