//! The process boundary of the worker farm: every shared-memory service and every type
//! that crosses it is defined here, once, so coordinator and workers always open
//! services with identical settings (iceoryx2 treats them as minimum requirements).
//!
//! Layout of one farm (`prefix` unique per run, so parallel runs never meet):
//!
//! | service | pattern | payload | direction |
//! |---|---|---|---|
//! | `case` | publish-subscribe, history 1 | `[u8]` TOML text + [`CaseHeader`] | coordinator → all workers |
//! | `task/<pid>` | publish-subscribe | `[f64]`: grid times, then (tangent chunks) the point, then the chunk's columns + [`TaskHeader`] | coordinator → one worker |
//! | `results` | publish-subscribe | `[f64]`: the chunk's results + [`ResultHeader`]; heartbeats (empty, [`ResultKind::Heartbeat`]) from each worker's second publisher | workers → coordinator |
//! | `wake/coordinator`, `wake/<pid>` | event | - | wake-ups, so nobody busy-spins |
//!
//! Only numbers move after start-up; the case travels once, with a hash the workers check.
//!
//! Liveness: while a worker integrates it sends a heartbeat every
//! [`heartbeat_interval`] of the coordinator's timeout (from inside the integration loop,
//! `floquet_shared::progress`), so the coordinator tells a slow worker (beats, however
//! long its chunk takes) from a hung one (silent for longer than the timeout).

use floquet_shared::columns::{IntegrationPlan, CHUNK_WIDTH};
use floquet_shared::integrate::{Grid, Method};
use iceoryx2::config::Config;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

/// The most worker processes one farm serves (a service limit).
pub const MAX_WORKERS: usize = 64;
/// Chunks a worker may have in flight: one integrating, one queued, so it never idles
/// waiting for the next assignment.
pub const DEPTH: usize = 2;
/// Largest error text a worker can report.
pub const MAX_MESSAGE: usize = 2048;

#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
pub struct CaseHeader {
    pub session: u64,
    /// FNV-1a 64 of the case text.
    pub hash: u64,
    pub coordinator_pid: u64,
    /// Columns per batch row (N + c) and result rows (N + K), for sizing the ports.
    pub rows: u64,
    pub result_rows: u64,
    /// Largest task payload (grid + point + columns) the coordinator will send.
    pub max_task_len: u64,
    /// Nanoseconds between two heartbeats of an integrating worker
    /// ([`heartbeat_interval`] of the coordinator's timeout).
    pub heartbeat_ns: u64,
}

/// How often an integrating worker tells the coordinator that it progresses, for the
/// coordinator's `timeout` (`--worker-timeout`, seconds without progress before a worker
/// is declared hung): an eighth of it, between 10 ms and 1 s. Eight beats per timeout
/// leave room for a beat that comes late (it goes at the first integration step after its
/// interval, and the coordinator reads beats every 50 ms); 1 s keeps the default 60 s at
/// 60 beats per timeout, one small message a second; 10 ms bounds the rate of a very
/// short timeout (below 80 ms there are fewer than eight beats per timeout).
pub fn heartbeat_interval(timeout: std::time::Duration) -> std::time::Duration {
    use std::time::Duration;
    (timeout / 8).clamp(Duration::from_millis(10), Duration::from_secs(1))
}

/// What a task sample asks of a worker (`TaskHeader::kind` on the wire).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskKind {
    /// Integrate the chunk's columns.
    Chunk = 0,
    /// The session is over: exit.
    Shutdown = 1,
    /// Benchmark task: return the columns unchanged (transport + touching the data, no
    /// integration).
    Echo = 2,
    /// Integrate the chunk's directions through the variational equations at the point
    /// that follows the grid in the payload (grid, point, directions).
    Tangent = 3,
}

impl TaskKind {
    /// The kind of task a batch's chunks are: integrate values, or tangent directions.
    pub fn for_batch(batch: &floquet_shared::columns::ColumnBatch) -> TaskKind {
        match batch.base {
            Some(_) => TaskKind::Tangent,
            None => TaskKind::Chunk,
        }
    }
}

/// What a result sample carries (`ResultHeader::kind` on the wire).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResultKind {
    /// The worker joined the farm.
    Ready = 0,
    /// A chunk's results.
    Ok = 1,
    /// A column went non-finite (column, row, step, t in the header).
    NonFinite = 2,
    /// The worker failed; the payload is the message.
    Error = 3,
    /// The worker is integrating (no payload): a sign of progress, sent at most every
    /// [`heartbeat_interval`] while it integrates, never otherwise.
    Heartbeat = 4,
}

/// The wire value is not one of the enum's: the message is from another build or garbled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownKind(pub u32);

impl TryFrom<u32> for TaskKind {
    type Error = UnknownKind;
    fn try_from(v: u32) -> Result<Self, UnknownKind> {
        [
            TaskKind::Chunk,
            TaskKind::Shutdown,
            TaskKind::Echo,
            TaskKind::Tangent,
        ]
        .into_iter()
        .find(|k| *k as u32 == v)
        .ok_or(UnknownKind(v))
    }
}

impl TryFrom<u32> for ResultKind {
    type Error = UnknownKind;
    fn try_from(v: u32) -> Result<Self, UnknownKind> {
        [
            ResultKind::Ready,
            ResultKind::Ok,
            ResultKind::NonFinite,
            ResultKind::Error,
            ResultKind::Heartbeat,
        ]
        .into_iter()
        .find(|k| *k as u32 == v)
        .ok_or(UnknownKind(v))
    }
}

#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
pub struct TaskHeader {
    pub session: u64,
    pub batch: u64,
    /// `TaskKind as u32`.
    pub kind: u32,
    pub chunk: u32,
    /// Batch index of the chunk's first column.
    pub first_column: u32,
    pub count: u32,
    /// Rows per column, N + c.
    pub rows: u32,
    /// Grid boundaries at the start of the payload.
    pub grid_len: u32,
    /// [`method_code`]: 0 = RK4, 1 = DP45, 2 = DOP853.
    pub method: u32,
    /// Block width to integrate at (`columns::chunk_width` of the batch).
    pub width: u32,
}

#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
pub struct ResultHeader {
    pub session: u64,
    /// The worker's process id.
    pub worker: u64,
    pub batch: u64,
    /// Nanoseconds the worker spent integrating this chunk.
    pub busy_ns: u64,
    pub kind: u32,
    pub chunk: u32,
    pub count: u32,
    /// Rows per result column, N + K (or the byte length of an error message).
    pub rows: u32,
    /// For RESULT_NONFINITE: batch column, row and step; `t` the time.
    pub column: u32,
    pub row: u32,
    pub step: u32,
    pub _pad: u32,
    pub t: f64,
}

/// The transport's own log messages on stderr: iceoryx2's informational ones when
/// `verbose`, only its fatal ones otherwise.
pub fn set_transport_logging(verbose: bool) {
    set_log_level(if verbose {
        LogLevel::Info
    } else {
        LogLevel::Fatal
    });
}

/// An integration method's number on the wire (`TaskHeader::method`).
pub fn method_code(m: Method) -> u32 {
    match m {
        Method::Rk4 => 0,
        Method::Dp45 => 1,
        Method::Dop853 => 2,
    }
}

/// The method a wire number names (None: another build's, or garbled).
pub fn method_from_code(code: u32) -> Option<Method> {
    Method::ALL.into_iter().find(|&m| method_code(m) == code)
}

/// The plan of a task as a worker receives it, a method's wire number and the grid's
/// times, reusing the grid of `last` when it is the same one (every task of a batch, and
/// of a Newton solve, shares it). None when the number or the times are invalid.
pub fn plan_from_wire(
    method: u32,
    times: &[f64],
    last: &Option<IntegrationPlan>,
) -> Option<IntegrationPlan> {
    let method = method_from_code(method)?;
    let grid = match last {
        Some(p) if p.grid.times() == times => p.grid.clone(),
        _ => Grid::from_times(times.to_vec())?,
    };
    Some(IntegrationPlan { method, grid })
}

/// Words of a [`TaskHeader`] on a word-oriented carrier (the MPI farm).
pub const TASK_WORDS: usize = 10;
/// Words of a [`ResultHeader`] on a word-oriented carrier.
pub const RESULT_WORDS: usize = 12;

/// A task header as words, in field order.
pub fn task_words(h: &TaskHeader) -> [u64; TASK_WORDS] {
    [
        h.session,
        h.batch,
        h.kind as u64,
        h.chunk as u64,
        h.first_column as u64,
        h.count as u64,
        h.rows as u64,
        h.grid_len as u64,
        h.method as u64,
        h.width as u64,
    ]
}

/// The task header of `w`, or None when it has the wrong length or a field overflows.
pub fn task_from_words(w: &[u64]) -> Option<TaskHeader> {
    let w: &[u64; TASK_WORDS] = w.try_into().ok()?;
    let n = |i: usize| u32::try_from(w[i]).ok();
    Some(TaskHeader {
        session: w[0],
        batch: w[1],
        kind: n(2)?,
        chunk: n(3)?,
        first_column: n(4)?,
        count: n(5)?,
        rows: n(6)?,
        grid_len: n(7)?,
        method: n(8)?,
        width: n(9)?,
    })
}

/// A result header as words, in field order (`t` as its bits).
pub fn result_words(h: &ResultHeader) -> [u64; RESULT_WORDS] {
    [
        h.session,
        h.worker,
        h.batch,
        h.busy_ns,
        h.kind as u64,
        h.chunk as u64,
        h.count as u64,
        h.rows as u64,
        h.column as u64,
        h.row as u64,
        h.step as u64,
        h.t.to_bits(),
    ]
}

/// The result header of `w`, or None when it has the wrong length or a field overflows.
pub fn result_from_words(w: &[u64]) -> Option<ResultHeader> {
    let w: &[u64; RESULT_WORDS] = w.try_into().ok()?;
    let n = |i: usize| u32::try_from(w[i]).ok();
    Some(ResultHeader {
        session: w[0],
        worker: w[1],
        batch: w[2],
        busy_ns: w[3],
        kind: n(4)?,
        chunk: n(5)?,
        count: n(6)?,
        rows: n(7)?,
        column: n(8)?,
        row: n(9)?,
        step: n(10)?,
        _pad: 0,
        t: f64::from_bits(w[11]),
    })
}

pub type Ipc = ipc::Service;
pub type CasePublisher = Publisher<Ipc, [u8], CaseHeader>;
pub type CaseSubscriber = Subscriber<Ipc, [u8], CaseHeader>;
pub type TaskPublisher = Publisher<Ipc, [f64], TaskHeader>;
pub type TaskSubscriber = Subscriber<Ipc, [f64], TaskHeader>;
pub type ResultPublisher = Publisher<Ipc, [f64], ResultHeader>;
pub type ResultSubscriber = Subscriber<Ipc, [f64], ResultHeader>;

/// FNV-1a, 64 bit: the case hash workers verify.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// The iceoryx2 file prefix of a farm: every shared-memory file and every file under
/// iceoryx2's root starts with it, which is what cleanup removes.
pub fn prefix_for(farm: &str) -> String {
    format!("fq_{farm}_")
}

/// A farm name is used in file names: letters, digits and '-' only, at most 64.
pub fn valid_farm_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
}

/// iceoryx2's configuration for a farm, built in code (no config file is read).
pub fn config(farm: &str) -> Config {
    let mut c = Config::default();
    c.global.prefix = FileName::new(prefix_for(farm).as_bytes()).expect("valid farm name");
    c
}

/// A node of the farm; `LogLevel` is set by the caller (CLI verbosity).
pub fn node(farm: &str, name: &str) -> Result<Node<Ipc>, String> {
    NodeBuilder::new()
        .config(&config(farm))
        .name(&NodeName::new(name).map_err(|e| format!("node name: {e:?}"))?)
        .create::<Ipc>()
        .map_err(|e| format!("cannot create the iceoryx2 node: {e:?}"))
}

fn sname(s: &str) -> Result<ServiceName, String> {
    ServiceName::new(s).map_err(|e| format!("service name {s}: {e:?}"))
}

/// The case service (history 1: a worker that subscribes late still gets the case).
pub fn case_service(
    node: &Node<Ipc>,
) -> Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [u8], CaseHeader>,
    String,
> {
    node.service_builder(&sname("case")?)
        .publish_subscribe::<[u8]>()
        .user_header::<CaseHeader>()
        .history_size(1)
        .subscriber_max_buffer_size(1)
        .max_publishers(1)
        .max_subscribers(MAX_WORKERS)
        .max_nodes(MAX_WORKERS + 2)
        .open_or_create()
        .map_err(|e| format!("case service: {e:?}"))
}

/// The per-worker task service.
pub fn task_service(
    node: &Node<Ipc>,
    worker: u64,
) -> Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [f64], TaskHeader>,
    String,
> {
    node.service_builder(&sname(&format!("task/{worker}"))?)
        .publish_subscribe::<[f64]>()
        .user_header::<TaskHeader>()
        .enable_safe_overflow(false)
        .subscriber_max_buffer_size(DEPTH + 1)
        .subscriber_max_borrowed_samples(2)
        .max_publishers(1)
        .max_subscribers(1)
        .max_nodes(4)
        .open_or_create()
        .map_err(|e| format!("task service: {e:?}"))
}

/// The results service shared by all workers (each has a publisher for its results and
/// one for its heartbeats, [`heartbeat_publisher`]).
pub fn results_service(
    node: &Node<Ipc>,
) -> Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [f64], ResultHeader>,
    String,
> {
    node.service_builder(&sname("results")?)
        .publish_subscribe::<[f64]>()
        .user_header::<ResultHeader>()
        .enable_safe_overflow(false)
        .subscriber_max_buffer_size(MAX_WORKERS * (DEPTH + 2))
        .subscriber_max_borrowed_samples(2)
        .max_publishers(2 * MAX_WORKERS)
        .max_subscribers(1)
        .max_nodes(MAX_WORKERS + 2)
        .open_or_create()
        .map_err(|e| format!("results service: {e:?}"))
}

/// A worker's heartbeat publisher on the results service: empty samples that are dropped,
/// never waited for, when the coordinator's buffer is full (a beat that cannot be
/// delivered is no loss; a worker must never block on one).
pub fn heartbeat_publisher(
    f: &iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [f64], ResultHeader>,
) -> Result<ResultPublisher, String> {
    f.publisher_builder()
        .initial_max_slice_len(1)
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
        .map_err(|e| format!("heartbeat publisher: {e:?}"))
}

/// The wake-up event of the coordinator (`None`) or of one worker.
pub fn wake_service(
    node: &Node<Ipc>,
    worker: Option<u64>,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, String> {
    let n = match worker {
        None => "wake/coordinator".to_string(),
        Some(w) => format!("wake/{w}"),
    };
    node.service_builder(&sname(&n)?)
        .event()
        .max_notifiers(MAX_WORKERS + 2)
        .max_listeners(2)
        .max_nodes(MAX_WORKERS + 2)
        .open_or_create()
        .map_err(|e| format!("event service {n}: {e:?}"))
}

pub fn listener(
    f: &iceoryx2::service::port_factory::event::PortFactory<Ipc>,
) -> Result<Listener<Ipc>, String> {
    f.listener_builder()
        .create()
        .map_err(|e| format!("listener: {e:?}"))
}

pub fn notifier(
    f: &iceoryx2::service::port_factory::event::PortFactory<Ipc>,
) -> Result<Notifier<Ipc>, String> {
    f.notifier_builder()
        .create()
        .map_err(|e| format!("notifier: {e:?}"))
}

/// Result payload length for chunks of `result_rows`, large enough for error text.
pub fn result_slice_len(result_rows: usize) -> usize {
    (CHUNK_WIDTH * result_rows).max(MAX_MESSAGE)
}

/// Error text travels as one byte per f64 (rare, short).
pub fn encode_message(msg: &str, out: &mut Vec<f64>) {
    out.clear();
    out.extend(msg.bytes().take(MAX_MESSAGE).map(|b| b as f64));
}

pub fn decode_message(v: &[f64]) -> String {
    let bytes: Vec<u8> = v.iter().map(|x| *x as u8).collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// Nodes of the farm whose process still runs.
pub fn alive_nodes(farm: &str) -> usize {
    let mut n = 0;
    let _ = Node::<Ipc>::list(&config(farm), |state| {
        if matches!(state, NodeState::Alive(_)) {
            n += 1;
        }
        CallbackProgression::Continue
    });
    n
}

/// Removes what earlier processes of a named farm left when they were killed (a
/// hand-started worker SIGKILLed before any coordinator attached leaves its node and
/// files, and iceoryx2 does not remove them): only when the farm has a dead node and no
/// live one, so a process of the farm that is starting is never touched. Returns the
/// files removed.
pub fn remove_abandoned_farm(farm: &str) -> usize {
    let (mut alive, mut dead) = (0, 0);
    let _ = Node::<Ipc>::list(&config(farm), |state| {
        match state {
            NodeState::Alive(_) => alive += 1,
            NodeState::Dead(_) => dead += 1,
            _ => {}
        }
        CallbackProgression::Continue
    });
    if alive == 0 && dead > 0 {
        remove_farm_files(farm)
    } else {
        0
    }
}

/// The process id of a live coordinator of the farm other than this process, if any.
pub fn other_coordinator(farm: &str) -> Option<u64> {
    use iceoryx2::node::NodeView;
    let me = std::process::id() as u64;
    let mut found = None;
    let _ = Node::<Ipc>::list(&config(farm), |state| {
        if let NodeState::Alive(v) = &state {
            let is_coordinator = v
                .details()
                .as_ref()
                .is_some_and(|d| d.name().as_str() == "floquet-coordinator");
            let pid = v.id().pid::<Ipc>().map(|p| p.value() as u64).ok();
            if is_coordinator && pid.is_some_and(|p| p != me) {
                found = pid;
            }
        }
        CallbackProgression::Continue
    });
    found
}

/// Worker nodes of the farm whose process still runs (hand-started workers waiting).
pub fn alive_worker_nodes(farm: &str) -> usize {
    use iceoryx2::node::NodeView;
    let mut n = 0;
    let _ = Node::<Ipc>::list(&config(farm), |state| {
        if let NodeState::Alive(v) = &state {
            if v.details()
                .as_ref()
                .is_some_and(|d| d.name().as_str() == "floquet-worker")
            {
                n += 1;
            }
        }
        CallbackProgression::Continue
    });
    n
}

/// Removes every file of a farm's prefix from /dev/shm and iceoryx2's root directory.
/// Call only when no process of the farm is left.
pub fn remove_farm_files(farm: &str) -> usize {
    let prefix = prefix_for(farm);
    let mut removed = 0;
    let root = std::path::PathBuf::from(config(farm).global.root_path().to_string());
    let mut dirs = vec![std::path::PathBuf::from("/dev/shm"), root.clone()];
    for sub in ["services", "nodes"] {
        dirs.push(root.join(sub));
    }
    // Node directories hold files with the prefix too.
    if let Ok(rd) = std::fs::read_dir(root.join("nodes")) {
        for e in rd.flatten() {
            if e.path().is_dir() {
                dirs.push(e.path());
            }
        }
    }
    for d in &dirs {
        let Ok(rd) = std::fs::read_dir(d) else {
            continue;
        };
        for e in rd.flatten() {
            let name = e.file_name();
            // Not only regular files: iceoryx2's event endpoints are sockets.
            if name.to_string_lossy().starts_with(&prefix)
                && !e.path().is_dir()
                && std::fs::remove_file(e.path()).is_ok()
            {
                removed += 1;
            }
        }
    }
    // Empty node directories left behind by this farm's nodes.
    for d in dirs.iter().skip(4) {
        let _ = std::fs::remove_dir(d); // fails unless empty: other runs' nodes stay
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every message kind survives the wire (as u32 and back); other values are refused.
    #[test]
    fn message_kinds_round_trip_and_unknown_ones_are_refused() {
        for k in [
            TaskKind::Chunk,
            TaskKind::Shutdown,
            TaskKind::Echo,
            TaskKind::Tangent,
        ] {
            assert_eq!(TaskKind::try_from(k as u32), Ok(k));
        }
        for k in [
            ResultKind::Ready,
            ResultKind::Ok,
            ResultKind::NonFinite,
            ResultKind::Error,
            ResultKind::Heartbeat,
        ] {
            assert_eq!(ResultKind::try_from(k as u32), Ok(k));
        }
        assert_eq!(ResultKind::try_from(5), Err(UnknownKind(5)));
        assert_eq!(TaskKind::try_from(4), Err(UnknownKind(4)));
        // The word carrier (MPI) round-trips both headers.
        let t = TaskHeader {
            session: 7,
            batch: 9,
            kind: TaskKind::Tangent as u32,
            chunk: 3,
            first_column: 24,
            count: 8,
            rows: 434,
            grid_len: 91,
            method: 1,
            width: 8,
        };
        let back = task_from_words(&task_words(&t)).unwrap();
        assert_eq!(task_words(&back), task_words(&t));
        assert!(task_from_words(&task_words(&t)[..9]).is_none());
        let r = ResultHeader {
            batch: 4,
            kind: ResultKind::NonFinite as u32,
            column: 17,
            t: 1.25,
            ..Default::default()
        };
        let back = result_from_words(&result_words(&r)).unwrap();
        assert_eq!(result_words(&back), result_words(&r));
        let mut bad = task_words(&t);
        bad[3] = u64::MAX;
        assert!(task_from_words(&bad).is_none());
        assert_eq!(ResultKind::try_from(u32::MAX), Err(UnknownKind(u32::MAX)));
        for m in Method::ALL {
            assert_eq!(method_from_code(method_code(m)), Some(m));
        }
        assert_eq!(method_from_code(3), None);
    }

    /// The heartbeat interval is an eighth of the timeout, within 10 ms and 1 s.
    #[test]
    fn heartbeats_come_eight_times_per_timeout_within_bounds() {
        let ms = |m: u64| std::time::Duration::from_millis(m);
        assert_eq!(heartbeat_interval(ms(60_000)), ms(1000));
        assert_eq!(heartbeat_interval(ms(2000)), ms(250));
        assert_eq!(heartbeat_interval(ms(400)), ms(50));
        assert_eq!(heartbeat_interval(ms(20)), ms(10));
    }
}
