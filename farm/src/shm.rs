//! The zero-copy multi-process farm: the coordinator side. Chunks of columns are written
//! once into shared memory (one task sample per chunk) and handed to workers on demand:
//! each worker holds at most `DEPTH` chunks, so a slow or oversubscribed worker simply
//! takes fewer. Results are the same whoever integrates a chunk (see `columns`).
//!
//! Faults: a worker that exits (spawned: `try_wait`; attached: its pid disappears) or
//! holds chunks and shows no progress (no result, no heartbeat) for longer than the
//! timeout is dropped and its chunks go back to the queue. An integrating worker beats
//! every [`msg::heartbeat_interval`] of the timeout, so a chunk may take far longer than
//! the timeout.
//! On drop the farm shuts its workers down, reaps them, and removes every file of its
//! iceoryx2 prefix.

use crate::ledger::{check_batch_rows, ChunkLedger};
use crate::messages::{self as msg, CaseHeader, TaskHeader};
use crate::pid_alive;
use floquet_shared::columns::{
    ColumnBatch, ColumnError, ColumnResults, IntegrationPlan, CHUNK_WIDTH,
};
use floquet_shared::farm::{Farm, FarmError, FarmStats};
use floquet_shared::integrate::Method;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2::waitset::WaitSetRunResult;
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// How the farm gets its workers.
#[derive(Clone, Debug)]
pub struct FarmOptions {
    /// Spawn this many workers (ignored when attaching).
    pub workers: usize,
    /// Attach to hand-started workers of this farm name instead of spawning.
    pub attach: Option<String>,
    /// A worker that holds chunks and shows no progress (no result, no heartbeat) for
    /// longer than this is hung and treated as dead (`--worker-timeout`).
    pub worker_timeout: Duration,
    /// How long to wait for workers to report ready.
    pub startup_timeout: Duration,
    /// The executable started as `EXE worker --farm NAME …` (None: this executable, which
    /// must then be the `floquet` binary).
    pub worker_exe: Option<std::path::PathBuf>,
}

struct WorkerSlot {
    pid: u64,
    child: Option<Child>,
    tasks: msg::TaskPublisher,
    _task_svc: PubSubFactory<msg::Ipc, [f64], TaskHeader>,
    notifier: Notifier<msg::Ipc>,
    _wake_svc: EventFactory<msg::Ipc>,
    alive: bool,
    busy_s: f64,
}

/// The iceoryx2 side, dropped before the farm's files are removed.
struct Ports {
    node: Node<msg::Ipc>,
    _case_svc: PubSubFactory<msg::Ipc, [u8], CaseHeader>,
    case_pub: msg::CasePublisher,
    _results_svc: PubSubFactory<msg::Ipc, [f64], msg::ResultHeader>,
    results: msg::ResultSubscriber,
    _wake_svc: EventFactory<msg::Ipc>,
    listener: Listener<msg::Ipc>,
    workers: Vec<WorkerSlot>,
}

pub struct ShmFarm {
    name: String,
    own: bool,
    ports: Option<Ports>,
    /// Spawned processes that died before they could report ready.
    pending_children: Vec<Child>,
    session: u64,
    batch: u64,
    rows: usize,
    result_rows: usize,
    max_task_len: usize,
    timeout: Duration,
    stats: FarmStats,
    /// A Ctrl-C or SIGTERM seen between batches (iceoryx2's flag is consumed when read).
    stopped: bool,
}

/// What a worker sent about a chunk.
enum Arrival<'a> {
    /// Its results, straight from shared memory.
    Values(&'a [f64]),
    /// Its non-finite column.
    NonFinite(ColumnError),
    /// A heartbeat: the worker is integrating (which chunk it does not say).
    Beat,
}

/// What a worker sent, with the worker slot that sent it (None: a worker not joined) and
/// the chunk.
type ResultSink<'a> = dyn FnMut(Option<usize>, usize, Arrival<'_>) -> Result<(), FarmError> + 'a;

/// Removes what coordinators killed earlier left behind: farms named `r<pid>-…` whose
/// pid no longer runs (iceoryx2's dead-node cleanup covers named farms).
fn remove_stale_farms() {
    let root = msg::config("x").global.root_path().to_string();
    let dirs = [
        "/dev/shm".to_string(),
        root.clone(),
        format!("{root}/services"),
        format!("{root}/nodes"),
    ];
    let mut stale = std::collections::BTreeSet::new();
    for e in dirs
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flat_map(|rd| rd.flatten())
    {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix("fq_r") else {
            continue;
        };
        let Some((pid, tail)) = rest.split_once('-') else {
            continue;
        };
        let Some((stamp, _)) = tail.split_once('_') else {
            continue;
        };
        if let Ok(p) = pid.parse::<u64>() {
            if !pid_alive(p) {
                stale.insert(format!("r{pid}-{stamp}"));
            }
        }
    }
    for farm in stale {
        msg::remove_farm_files(&farm);
    }
}

impl ShmFarm {
    /// Starts the farm for `sys`: batch rows N + c, result rows N + K, and the first task
    /// slices sized for the integration's grid (DP45 grids may grow past it).
    pub fn for_system<S: floquet_shared::system::PeriodicSystem>(
        opts: &FarmOptions,
        case_text: &str,
        sys: &S,
        integration: &floquet_shared::integrate::IntegrationConfig,
    ) -> Result<ShmFarm, FarmError> {
        let max_grid = if integration.method.is_adaptive() {
            4 * integration.steps_per_rev + 1
        } else {
            integration.steps_per_rev + 1
        };
        ShmFarm::start(
            opts,
            case_text,
            sys.states() + sys.controls(),
            sys.states() + sys.trim_integrands(),
            max_grid,
        )
    }

    /// Starts (or attaches to) the workers and hands them the case.
    pub fn start(
        opts: &FarmOptions,
        case_text: &str,
        rows: usize,
        result_rows: usize,
        max_grid_len: usize,
    ) -> Result<ShmFarm, FarmError> {
        let t = FarmError::Transport;
        remove_stale_farms();
        let pid = std::process::id() as u64;
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let (name, own) = match &opts.attach {
            Some(n) => {
                if !msg::valid_farm_name(n) {
                    return Err(FarmError::Mismatch(format!(
                        "--farm {n}: expected letters, digits and '-' (at most 64)"
                    )));
                }
                msg::remove_abandoned_farm(n);
                (n.clone(), false)
            }
            None => (format!("r{pid}-{:x}", nanos & 0xffff_ffff_ffff), true),
        };
        let session = nanos ^ (pid << 40) | 1;
        let node = msg::node(&name, "floquet-coordinator").map_err(t)?;
        let case_svc = msg::case_service(&node).map_err(t)?;
        let case_pub = case_svc
            .publisher_builder()
            .initial_max_slice_len(case_text.len().max(1))
            .create()
            .map_err(|e| match msg::other_coordinator(&name) {
                Some(p) => FarmError::Startup(format!(
                    "farm {name} is in use by the coordinator with pid {p}"
                )),
                None => t(format!("case publisher: {e:?}")),
            })?;
        let results_svc = msg::results_service(&node).map_err(t)?;
        let results = results_svc
            .subscriber_builder()
            .create()
            .map_err(|e| t(format!("results subscriber: {e:?}")))?;
        let wake_svc = msg::wake_service(&node, None).map_err(t)?;
        let listener = msg::listener(&wake_svc).map_err(t)?;
        let max_task_len = max_grid_len + (1 + CHUNK_WIDTH) * rows;
        let header = CaseHeader {
            session,
            hash: msg::fnv1a(case_text.as_bytes()),
            coordinator_pid: pid,
            rows: rows as u64,
            result_rows: result_rows as u64,
            max_task_len: max_task_len as u64,
            heartbeat_ns: msg::heartbeat_interval(opts.worker_timeout).as_nanos() as u64,
        };
        let sample = case_pub
            .loan_slice_uninit(case_text.len())
            .map_err(|e| t(format!("case loan: {e:?}")))?;
        let mut sample = sample.write_from_slice(case_text.as_bytes());
        *sample.user_header_mut() = header;
        sample.send().map_err(|e| t(format!("case send: {e:?}")))?;

        let mut farm = ShmFarm {
            name: name.clone(),
            own,
            ports: Some(Ports {
                node,
                _case_svc: case_svc,
                case_pub,
                _results_svc: results_svc,
                results,
                _wake_svc: wake_svc,
                listener,
                workers: Vec::new(),
            }),
            pending_children: Vec::new(),
            session,
            batch: 0,
            rows,
            result_rows,
            max_task_len,
            timeout: opts.worker_timeout,
            stats: FarmStats::default(),
            stopped: false,
        };
        let expected = if own {
            let exe = match &opts.worker_exe {
                Some(p) => p.clone(),
                None => std::env::current_exe()
                    .map_err(|e| FarmError::Startup(format!("cannot find this executable: {e}")))?,
            };
            for _ in 0..opts.workers {
                let child = Command::new(&exe)
                    .args([
                        "worker",
                        "--farm",
                        &name,
                        "--watch-stdin",
                        "--case-timeout",
                        "60",
                    ])
                    .stdin(Stdio::piped())
                    .stdout(Stdio::null())
                    .stderr(Stdio::inherit())
                    .process_group(0) // Ctrl-C reaches the coordinator, which stops them
                    .spawn()
                    .map_err(|e| {
                        FarmError::Startup(format!("cannot start a worker process: {e}"))
                    })?;
                farm.pending_children.push(child);
            }
            opts.workers
        } else {
            // Every hand-started worker already waiting on this farm.
            msg::alive_worker_nodes(&name).max(1)
        };
        // Wait for READY.
        let t0 = Instant::now();
        loop {
            farm.poll(Duration::from_millis(20), None, 0, &mut |_, _, _| Ok(()))?;
            let ready = farm.alive_workers();
            if ready >= expected {
                break;
            }
            if own {
                // Joined workers leave `pending_children`, dead ones are dropped here:
                // once it is empty nobody else can still come.
                farm.pending_children
                    .retain_mut(|c| !matches!(c.try_wait(), Ok(Some(_))));
                if farm.pending_children.is_empty() {
                    if ready == 0 {
                        return Err(FarmError::Startup(
                            "every worker process exited before it was ready".into(),
                        ));
                    }
                    eprintln!(
                        "warning: {} of {expected} worker processes exited at start; going on with {ready}",
                        expected - ready
                    );
                    break;
                }
            }
            if t0.elapsed() > opts.startup_timeout {
                if ready > 0 {
                    break; // go on with the workers that came up
                }
                return Err(FarmError::Startup(match &opts.attach {
                    Some(n) => format!(
                        "no worker of farm `{n}` reported ready within {:.0} s: start them with \
                         `floquet worker --farm {n}` (or floquet-worker --farm {n})",
                        opts.startup_timeout.as_secs_f64()
                    ),
                    None => format!(
                        "no worker reported ready within {:.0} s",
                        opts.startup_timeout.as_secs_f64()
                    ),
                }));
            }
        }
        farm.stats = FarmStats {
            worker_busy_s: farm.stats.worker_busy_s.clone(),
            startup_s: t0.elapsed().as_secs_f64(),
            ..FarmStats::default()
        };
        Ok(farm)
    }

    fn alive_workers(&self) -> usize {
        self.ports
            .as_ref()
            .map_or(0, |p| p.workers.iter().filter(|w| w.alive).count())
    }

    /// Adds a worker that reported ready.
    fn join(&mut self, pid: u64) -> Result<(), FarmError> {
        let t = FarmError::Transport;
        let ports = self.ports.as_mut().expect("ports live until drop");
        if ports.workers.iter().any(|w| w.pid == pid) {
            return Ok(());
        }
        let task_svc = msg::task_service(&ports.node, pid).map_err(t)?;
        let tasks = task_svc
            .publisher_builder()
            .initial_max_slice_len(self.max_task_len)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| t(format!("task publisher: {e:?}")))?;
        let wake_svc = msg::wake_service(&ports.node, Some(pid)).map_err(t)?;
        let notifier = msg::notifier(&wake_svc).map_err(t)?;
        let child = self
            .pending_children
            .iter()
            .position(|c| c.id() as u64 == pid)
            .map(|i| self.pending_children.swap_remove(i));
        ports.workers.push(WorkerSlot {
            pid,
            child,
            tasks,
            _task_svc: task_svc,
            notifier,
            _wake_svc: wake_svc,
            alive: true,
            busy_s: 0.0,
        });
        self.stats.worker_busy_s.push(0.0);
        Ok(())
    }

    /// Waits up to `timeout` for results and handles them: READY joins a worker, OK
    /// results of the current `batch` (with `result_rows` per column) are returned,
    /// errors end the batch.
    fn poll(
        &mut self,
        timeout: Duration,
        batch: Option<u64>,
        result_rows: usize,
        sink: &mut ResultSink<'_>,
    ) -> Result<(), FarmError> {
        let failed = FarmError::Transport;
        let ports = self.ports.as_ref().expect("ports live until drop");
        // Hands the case (history) to workers that subscribed since the last call.
        let _ = ports.case_pub.update_connections();
        let waitset = WaitSetBuilder::new()
            .create::<msg::Ipc>()
            .map_err(|e| failed(format!("waitset: {e:?}")))?;
        let guard = waitset
            .attach_notification(&ports.listener)
            .map_err(|e| failed(format!("waitset attach: {e:?}")))?;
        let tw = Instant::now();
        let r = waitset.wait_and_process_once_with_timeout(
            |_| {
                let _ = ports.listener.try_wait(|_| {});
                CallbackProgression::Continue
            },
            timeout,
        );
        drop(guard);
        self.stats.wait_s += tw.elapsed().as_secs_f64();
        match r {
            Ok(WaitSetRunResult::Interrupt) | Ok(WaitSetRunResult::TerminationRequest) => {
                return Err(FarmError::Interrupted)
            }
            Ok(_) => {}
            Err(e) => return Err(failed(format!("wait: {e:?}"))),
        }
        let tg = Instant::now();
        let mut joined = Vec::new();
        let mut got = Vec::new();
        let mut failure = None;
        while let Some(s) = ports
            .results
            .receive()
            .map_err(|e| failed(format!("results receive: {e:?}")))?
        {
            let h = *s.user_header();
            if h.session != self.session {
                continue;
            }
            match msg::ResultKind::try_from(h.kind) {
                Ok(msg::ResultKind::Ready) => joined.push(h.worker),
                Ok(msg::ResultKind::Error) => {
                    failure = Some(FarmError::Worker(msg::decode_message(s.payload())))
                }
                Ok(msg::ResultKind::NonFinite) if batch == Some(h.batch) => {
                    let slot = ports.workers.iter().position(|w| w.pid == h.worker);
                    sink(
                        slot,
                        h.chunk as usize,
                        Arrival::NonFinite(ColumnError {
                            column: h.column as usize,
                            row: h.row as usize,
                            step: h.step as usize,
                            t: h.t,
                        }),
                    )?;
                    got.push((slot, h.busy_ns));
                }
                Ok(msg::ResultKind::Ok) => {
                    if let Some(b) = batch {
                        if b == h.batch && h.rows as usize == result_rows {
                            let slot = ports.workers.iter().position(|w| w.pid == h.worker);
                            // Straight from shared memory into the batch result.
                            sink(slot, h.chunk as usize, Arrival::Values(s.payload()))?;
                            got.push((slot, h.busy_ns));
                        }
                    }
                }
                // Progress, whatever batch the chunk is of.
                Ok(msg::ResultKind::Heartbeat) => {
                    let slot = ports.workers.iter().position(|w| w.pid == h.worker);
                    sink(slot, h.chunk as usize, Arrival::Beat)?;
                }
                _ => {}
            }
        }
        self.stats.gather_s += tg.elapsed().as_secs_f64();
        for pid in joined {
            self.join(pid)?;
        }
        if let Some(f) = failure {
            return Err(f);
        }
        let ports = self.ports.as_mut().expect("ports live until drop");
        for (slot, busy) in got {
            if let Some(i) = slot {
                let w = &mut ports.workers[i];
                w.busy_s += busy as f64 * 1e-9;
                self.stats.worker_busy_s[i] = w.busy_s;
            }
        }
        Ok(())
    }

    /// Drops workers that exited or hung (holding chunks, silent for longer than the
    /// timeout); returns their chunks to the queue.
    fn check_workers(&mut self, ledger: &mut ChunkLedger) {
        let timeout = self.timeout;
        let ports = self.ports.as_mut().expect("ports live until drop");
        ledger.ensure_workers(ports.workers.len());
        for (i, w) in ports
            .workers
            .iter_mut()
            .enumerate()
            .filter(|(_, w)| w.alive)
        {
            let exited = match &mut w.child {
                Some(c) => !matches!(c.try_wait(), Ok(None)),
                None => !pid_alive(w.pid),
            };
            let silent = ledger.silent_past(i, timeout);
            if exited || silent.is_some() {
                if let Some(c) = &mut w.child {
                    let _ = c.kill();
                    let _ = c.wait();
                }
                w.alive = false;
                self.stats.workers_lost += 1;
                let why = match silent {
                    Some((_, s)) if !exited => format!(
                        "timed out (no progress for {:.1} s, --worker-timeout {:.1})",
                        s.as_secs_f64(),
                        timeout.as_secs_f64()
                    ),
                    _ => "exited".to_string(),
                };
                eprintln!(
                    "warning: worker {} {why}; its {} chunk(s) go to the others",
                    w.pid,
                    ledger.requeue(i)
                );
            }
        }
    }

    fn dispatch(
        &mut self,
        plan: &IntegrationPlan,
        batch: &ColumnBatch,
        ledger: &mut ChunkLedger,
        kind: msg::TaskKind,
    ) -> Result<(), FarmError> {
        let t = FarmError::Transport;
        let tp = Instant::now();
        let times = plan.grid.times();
        let gl = times.len();
        let rows = batch.rows;
        let method = msg::method_code(plan.method);
        let ports = self.ports.as_mut().expect("ports live until drop");
        ledger.ensure_workers(ports.workers.len());
        let mut notify = vec![false; ports.workers.len()];
        let (session, batch_id, stats) = (self.session, self.batch, &mut self.stats);
        let workers = &ports.workers;
        ledger.hand_out(
            |k| workers[k].alive,
            |k, chunk| {
                let w = &workers[k];
                let r = batch.chunk_range(chunk);
                let cols = &batch.data[r.start * rows..r.end * rows];
                // A tangent chunk carries its point between the grid and the directions.
                let point: &[f64] = batch.base.as_deref().unwrap_or(&[]);
                let head = gl + point.len();
                let sample = w
                    .tasks
                    .loan_slice_uninit(head + cols.len())
                    .map_err(|e| t(format!("task loan: {e:?}")))?;
                let mut sample = sample.write_from_fn(|i| {
                    if i < gl {
                        times[i]
                    } else if i < head {
                        point[i - gl]
                    } else {
                        cols[i - head]
                    }
                });
                *sample.user_header_mut() = TaskHeader {
                    session,
                    batch: batch_id,
                    kind: kind as u32,
                    chunk: chunk as u32,
                    first_column: r.start as u32,
                    count: r.len() as u32,
                    rows: rows as u32,
                    grid_len: gl as u32,
                    method,
                    width: floquet_shared::columns::chunk_width(batch.count) as u32,
                };
                sample.send().map_err(|e| t(format!("task send: {e:?}")))?;
                stats.chunks_sent += 1;
                notify[k] = true;
                Ok(())
            },
        )?;
        for (w, n) in ports.workers.iter().zip(notify) {
            if n {
                let _ = w.notifier.notify();
            }
        }
        self.stats.publish_s += tp.elapsed().as_secs_f64();
        Ok(())
    }
}

impl ShmFarm {
    /// One batch through the workers: integrated (`TaskKind::Chunk`) or echoed back
    /// (`TaskKind::Echo`, the transport benchmark).
    fn run_batch(
        &mut self,
        plan: &IntegrationPlan,
        batch: &ColumnBatch,
        kind: msg::TaskKind,
    ) -> Result<ColumnResults, FarmError> {
        check_batch_rows(batch, self.rows)?;
        self.batch += 1;
        let id = self.batch;
        let dim = if kind == msg::TaskKind::Echo {
            self.rows
        } else {
            self.result_rows
        };
        let nchunks = batch.chunks();
        let slots = self.ports.as_ref().map_or(0, |p| p.workers.len());
        let mut ledger = ChunkLedger::new(nchunks, slots);
        let mut data = vec![0.0; dim * batch.count];
        while !ledger.settled() {
            self.check_workers(&mut ledger);
            if self.alive_workers() == 0 {
                return Err(FarmError::NoWorkers {
                    farm: self.name.clone(),
                    unfinished: ledger.unfinished(),
                    chunks: nchunks,
                });
            }
            self.dispatch(plan, batch, &mut ledger, kind)?;
            let mut sink = |slot: Option<usize>, chunk: usize, arrival: Arrival<'_>| {
                let values = match arrival {
                    Arrival::Values(v) => v,
                    Arrival::NonFinite(e) => {
                        ledger.answered(slot, chunk, Err(e));
                        return Ok(());
                    }
                    Arrival::Beat => {
                        ledger.heard_from(slot);
                        return Ok(());
                    }
                };
                // A duplicate after a re-send is identical: only its worker is freed.
                if chunk < nchunks && !ledger.is_in(chunk) {
                    let r = batch.chunk_range(chunk);
                    if values.len() != r.len() * dim {
                        return Err(FarmError::Mismatch(format!(
                            "chunk {chunk}: {} result values for {} columns of {dim}",
                            values.len(),
                            r.len()
                        )));
                    }
                    data[r.start * dim..r.end * dim].copy_from_slice(values);
                }
                ledger.answered(slot, chunk, Ok(()));
                Ok(())
            };
            self.poll(Duration::from_millis(50), Some(id), dim, &mut sink)?;
        }
        ledger.finish(dim, batch.count, data)
    }

    /// Round trip of a batch without integration (see `TaskKind::Echo`).
    pub fn echo(&mut self, batch: &ColumnBatch) -> Result<ColumnResults, FarmError> {
        let plan = IntegrationPlan {
            method: Method::Rk4,
            grid: floquet_shared::integrate::Grid::uniform(0.0, 1.0, 1),
        };
        self.run_batch(&plan, batch, msg::TaskKind::Echo)
    }
}

impl Farm for ShmFarm {
    fn integrate(
        &mut self,
        plan: &IntegrationPlan,
        batch: &ColumnBatch,
    ) -> Result<ColumnResults, FarmError> {
        let kind = msg::TaskKind::for_batch(batch);
        self.run_batch(plan, batch, kind)
    }

    fn workers(&self) -> usize {
        self.alive_workers()
    }

    fn stats(&self) -> FarmStats {
        self.stats.clone()
    }

    fn interrupted(&mut self) -> bool {
        self.stopped =
            self.stopped || iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
        self.stopped
    }
}

impl Drop for ShmFarm {
    fn drop(&mut self) {
        let Some(mut ports) = self.ports.take() else {
            return;
        };
        for w in ports.workers.iter_mut().filter(|w| w.alive) {
            if let Ok(s) = w.tasks.loan_slice(0) {
                let mut s = s;
                *s.user_header_mut() = TaskHeader {
                    session: self.session,
                    kind: msg::TaskKind::Shutdown as u32,
                    ..Default::default()
                };
                let _ = s.send();
                let _ = w.notifier.notify();
            }
        }
        let deadline = Instant::now() + Duration::from_secs(3);
        for w in ports.workers.iter_mut() {
            if let Some(c) = &mut w.child {
                drop(c.stdin.take());
                while Instant::now() < deadline && matches!(c.try_wait(), Ok(None)) {
                    std::thread::sleep(Duration::from_millis(5));
                }
                let _ = c.kill();
                let _ = c.wait();
            }
        }
        for c in self.pending_children.iter_mut() {
            drop(c.stdin.take());
            let _ = c.kill();
            let _ = c.wait();
        }
        drop(ports);
        // Hand-started workers exit on the shutdown task; give them the same time. Their
        // nodes (not their pids: a zombie has none) say when the farm is empty.
        while Instant::now() < deadline && msg::alive_nodes(&self.name) > 0 {
            std::thread::sleep(Duration::from_millis(5));
        }
        if self.own || msg::alive_nodes(&self.name) == 0 {
            msg::remove_farm_files(&self.name);
        }
    }
}
