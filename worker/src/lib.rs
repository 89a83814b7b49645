//! The worker process of the shared-memory farm: receives the case once, then integrates
//! the column chunks the coordinator assigns it and publishes their results.
//!
//! The worker depends on `floquet-shared` only. It holds a task sample (a zero-copy view
//! of the coordinator's columns) only while integrating it, and writes its results
//! straight into a loaned result sample.

use floquet_farm::messages::{self as msg, ResultHeader};
use floquet_farm::pid_alive;
use floquet_models::case::parse_case;
use floquet_shared::columns::{integrate_task, ChunkWorkspace, IntegrationPlan};
use floquet_shared::integrate::Method;
use floquet_shared::system::PeriodicSystem;
use floquet_models::with_system;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How a worker is run.
#[derive(Clone, Debug)]
pub struct WorkerOptions {
    pub farm: String,
    /// Exit when standard input closes (set by a coordinator that spawns its workers, so
    /// they never outlive it, even when it is killed).
    pub watch_stdin: bool,
    /// Give up when no case arrives within this time.
    pub case_timeout: Duration,
}

/// The worker's command line, shared by `floquet-worker` and `floquet worker`.
#[derive(clap::Args, Clone, Debug)]
pub struct WorkerArgs {
    /// The farm to serve (letters, digits, '-').
    #[arg(long)]
    pub farm: String,
    /// Exit when standard input closes (used by a coordinator that spawns workers).
    #[arg(long)]
    pub watch_stdin: bool,
    /// Seconds to wait for a coordinator's case.
    #[arg(long, default_value_t = 3600.0)]
    pub case_timeout: f64,
    /// iceoryx2 log messages on stderr.
    #[arg(long, short)]
    pub verbose: bool,
}

pub use floquet_models::case::compact;

/// The longest timeout any flag accepts: 30 days.
pub const MAX_TIMEOUT_S: f64 = 30.0 * 24.0 * 3600.0;

/// A timeout flag's seconds as a duration: `flag` names it in the message. Zero is allowed
/// only where `allow_zero` (give up at once).
pub fn timeout(flag: &str, seconds: f64, allow_zero: bool) -> Result<Duration, String> {
    let low_ok = if allow_zero {
        seconds >= 0.0
    } else {
        seconds > 0.0
    };
    if !(low_ok && seconds <= MAX_TIMEOUT_S) {
        let low = if allow_zero {
            "at least 0"
        } else {
            "more than 0"
        };
        return Err(format!(
            "{flag} {}: expected {low} and at most {MAX_TIMEOUT_S} seconds (30 days)",
            compact(seconds)
        ));
    }
    Ok(Duration::from_secs_f64(seconds))
}

impl WorkerArgs {
    /// The options, or a message naming the flag that is out of range.
    pub fn options(&self) -> Result<WorkerOptions, String> {
        if !msg::valid_farm_name(&self.farm) {
            return Err(format!(
                "--farm {}: expected letters, digits and '-' (at most 64)",
                self.farm
            ));
        }
        Ok(WorkerOptions {
            farm: self.farm.clone(),
            watch_stdin: self.watch_stdin,
            case_timeout: timeout("--case-timeout", self.case_timeout, true)?,
        })
    }

    /// iceoryx2's own log level from the verbosity.
    pub fn set_log_level(&self) {
        iceoryx2::prelude::set_log_level(if self.verbose {
            iceoryx2::prelude::LogLevel::Info
        } else {
            iceoryx2::prelude::LogLevel::Fatal
        });
    }
}

/// Why a worker stopped early.
#[derive(Debug)]
pub struct WorkerError(pub String);

impl std::fmt::Display for WorkerError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// How a worker's session ended without an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    /// The coordinator finished (or went away, or closed the worker's stdin).
    Finished,
    /// SIGINT or SIGTERM (iceoryx2's signal handling): exit 130.
    Interrupted,
}

/// Serves one coordinator session on farm `opts.farm`; afterwards, if no other process of
/// the farm is alive, removes the farm's files (iceoryx2 leaves its shared management
/// segment behind when the last node of a prefix goes), whatever the ending.
pub fn run(opts: &WorkerOptions) -> Result<Ending, WorkerError> {
    let r = serve_farm(opts);
    if msg::valid_farm_name(&opts.farm) && msg::alive_nodes(&opts.farm) == 0 {
        msg::remove_farm_files(&opts.farm);
    }
    r
}

fn serve_farm(opts: &WorkerOptions) -> Result<Ending, WorkerError> {
    if !msg::valid_farm_name(&opts.farm) {
        return Err(WorkerError(format!(
            "--farm {}: expected letters, digits and '-' (at most 64)",
            opts.farm
        )));
    }
    msg::remove_abandoned_farm(&opts.farm);
    let stop = Arc::new(AtomicBool::new(false));
    if opts.watch_stdin {
        let s = stop.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 64];
            let mut stdin = std::io::stdin();
            while let Ok(n) = stdin.read(&mut buf) {
                if n == 0 {
                    break;
                }
            }
            s.store(true, Ordering::SeqCst);
        });
    }
    let pid = std::process::id() as u64;
    let node = msg::node(&opts.farm, "floquet-worker").map_err(WorkerError)?;
    let case_svc = msg::case_service(&node).map_err(WorkerError)?;
    let case_sub = case_svc
        .subscriber_builder()
        .history_request(1)
        .create()
        .map_err(|e| WorkerError(format!("case subscriber: {e:?}")))?;
    let results_svc = msg::results_service(&node).map_err(WorkerError)?;
    let coord_wake = msg::wake_service(&node, None).map_err(WorkerError)?;
    let coord_notifier = msg::notifier(&coord_wake).map_err(WorkerError)?;

    // Wait for the case.
    let started = Instant::now();
    let (header, text) = loop {
        if stop.load(Ordering::SeqCst) {
            return Ok(Ending::Finished);
        }
        match case_sub.receive() {
            Ok(Some(s)) => break (*s.user_header(), s.payload().to_vec()),
            Ok(None) => {}
            Err(e) => return Err(WorkerError(format!("case: {e:?}"))),
        }
        if started.elapsed() > opts.case_timeout {
            return Err(WorkerError(format!(
                "no case arrived on farm {} within {} s (--case-timeout)",
                opts.farm,
                opts.case_timeout.as_secs_f64()
            )));
        }
        if node.wait(Duration::from_millis(20)).is_err() {
            return Ok(Ending::Interrupted);
        }
    };
    let publisher = results_svc
        .publisher_builder()
        .initial_max_slice_len(msg::result_slice_len(header.result_rows as usize))
        .create()
        .map_err(|e| WorkerError(format!("results publisher: {e:?}")))?;
    let report_error = |text: &str| {
        let mut v = Vec::new();
        msg::encode_message(text, &mut v);
        if let Ok(s) = publisher.loan_slice_uninit(v.len()) {
            let mut s = s.write_from_slice(&v);
            *s.user_header_mut() = ResultHeader {
                session: header.session,
                worker: pid,
                kind: msg::ResultKind::Error as u32,
                rows: v.len() as u32,
                ..Default::default()
            };
            let _ = s.send();
            let _ = coord_notifier.notify();
        }
    };
    if msg::fnv1a(&text) != header.hash {
        let m = "the case text does not match its hash".to_string();
        report_error(&m);
        return Err(WorkerError(m));
    }
    let text = String::from_utf8_lossy(&text).into_owned();
    let case = match parse_case(&text, "the case sent by the coordinator") {
        Ok(c) => c,
        Err(e) => {
            let m = format!("worker {pid} cannot use the case: {e}");
            report_error(&m);
            return Err(WorkerError(m));
        }
    };
    let ctx = Session {
        pid,
        header,
        node: &node,
        publisher: &publisher,
        coord_notifier: &coord_notifier,
        stop: &stop,
    };
    with_system!(case, sys => ctx.serve(sys))
}

struct Session<'a> {
    pid: u64,
    header: msg::CaseHeader,
    node: &'a Node<msg::Ipc>,
    publisher: &'a msg::ResultPublisher,
    coord_notifier: &'a iceoryx2::port::notifier::Notifier<msg::Ipc>,
    stop: &'a AtomicBool,
}

impl Session<'_> {
    fn serve<S: PeriodicSystem>(&self, sys: &S) -> Result<Ending, WorkerError> {
        let e = |m: String| WorkerError(m);
        let task_svc = msg::task_service(self.node, self.pid).map_err(e)?;
        let tasks = task_svc
            .subscriber_builder()
            .create()
            .map_err(|x| WorkerError(format!("task subscriber: {x:?}")))?;
        let wake_svc = msg::wake_service(self.node, Some(self.pid)).map_err(e)?;
        let listener = msg::listener(&wake_svc).map_err(e)?;
        let waitset = WaitSetBuilder::new()
            .create::<msg::Ipc>()
            .map_err(|x| WorkerError(format!("waitset: {x:?}")))?;
        let _guard = waitset
            .attach_notification(&listener)
            .map_err(|x| WorkerError(format!("waitset attach: {x:?}")))?;

        let rows = sys.states() + sys.controls();
        let dim = sys.states() + sys.trim_integrands();
        if self.header.rows as usize != rows || self.header.result_rows as usize != dim {
            let m = format!(
                "worker {}: the coordinator's layout ({} rows, {} result rows) does not match the case ({rows}, {dim})",
                self.pid, self.header.rows, self.header.result_rows
            );
            self.send_error(&m);
            return Err(WorkerError(m));
        }
        let mut cw = ChunkWorkspace::new(sys);
        let mut last_plan: Option<IntegrationPlan> = None;
        self.send(msg::ResultKind::Ready, 0, 0, 0, 0, &[]);

        loop {
            if self.stop.load(Ordering::SeqCst) || !pid_alive(self.header.coordinator_pid) {
                return Ok(Ending::Finished);
            }
            match waitset.wait_and_process_once_with_timeout(
                |_| {
                    let _ = listener.try_wait(|_| {});
                    CallbackProgression::Continue
                },
                Duration::from_millis(200),
            ) {
                Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => {
                    return Ok(Ending::Interrupted)
                }
                Ok(_) => {}
                Err(x) => return Err(WorkerError(format!("wait: {x:?}"))),
            }
            loop {
                let sample = match tasks.receive() {
                    Ok(Some(s)) => s,
                    Ok(None) => break,
                    Err(x) => return Err(WorkerError(format!("task receive: {x:?}"))),
                };
                let h = *sample.user_header();
                if h.session != self.header.session {
                    continue;
                }
                let kind = match msg::TaskKind::try_from(h.kind) {
                    Ok(k) => k,
                    Err(msg::UnknownKind(k)) => {
                        let m = format!(
                            "worker {}: batch {} has the unknown task kind {k} (a coordinator \
                             of another build?)",
                            self.pid, h.batch
                        );
                        self.send_error(&m);
                        return Err(WorkerError(m));
                    }
                };
                if kind == msg::TaskKind::Shutdown {
                    return Ok(Ending::Finished);
                }
                let payload = sample.payload();
                let (gl, cnt) = (h.grid_len as usize, h.count as usize);
                if kind == msg::TaskKind::Echo {
                    let cols = &payload[(h.grid_len as usize).min(payload.len())..];
                    let mut out = self
                        .publisher
                        .loan_slice_uninit(cols.len())
                        .map_err(|x| WorkerError(format!("result loan: {x:?}")))?
                        .write_from_slice(cols);
                    drop(sample);
                    *out.user_header_mut() = ResultHeader {
                        session: self.header.session,
                        worker: self.pid,
                        batch: h.batch,
                        kind: msg::ResultKind::Ok as u32,
                        chunk: h.chunk,
                        count: h.count,
                        rows: h.rows,
                        ..Default::default()
                    };
                    out.send()
                        .map_err(|x| WorkerError(format!("result send: {x:?}")))?;
                    let _ = self.coord_notifier.notify();
                    continue;
                }
                // A tangent chunk's point sits between the grid and the directions.
                let point_len = if kind == msg::TaskKind::Tangent {
                    rows
                } else {
                    0
                };
                let tangents_ok =
                    kind != msg::TaskKind::Tangent || sys.tangent_unsupported().is_none();
                let layout_ok = h.rows as usize == rows
                    && gl >= 2
                    && tangents_ok
                    && (1..=floquet_shared::columns::CHUNK_WIDTH).contains(&cnt)
                    && payload.len() == gl + point_len + cnt * rows
                    && Method::from_wire_code(h.method).is_some()
                    && (h.width == 1 || h.width as usize == floquet_shared::columns::CHUNK_WIDTH)
                    && cnt <= h.width as usize;
                if !layout_ok {
                    let m = format!(
                        "worker {}: batch {} chunk {} has a layout that does not match the case \
                         ({} rows per column for {rows}, {} values for grid {gl} + {cnt} columns)",
                        self.pid,
                        h.batch,
                        h.chunk,
                        h.rows,
                        payload.len()
                    );
                    self.send_error(&m);
                    return Err(WorkerError(m));
                }
                let Some(plan) = IntegrationPlan::from_wire(h.method, &payload[..gl], &last_plan)
                else {
                    let m = format!("worker {}: batch {} has an invalid grid", self.pid, h.batch);
                    self.send_error(&m);
                    return Err(WorkerError(m));
                };
                last_plan = Some(plan.clone());
                let mut out = self
                    .publisher
                    .loan_slice(cnt * dim)
                    .map_err(|x| WorkerError(format!("result loan: {x:?}")))?;
                let t0 = Instant::now();
                // A tangent chunk's point sits between the grid and its directions.
                let (point, cols) = if kind == msg::TaskKind::Tangent {
                    (Some(&payload[gl..gl + rows]), &payload[gl + rows..])
                } else {
                    (None, &payload[gl..])
                };
                let r = integrate_task(
                    sys,
                    &plan,
                    point,
                    cols,
                    h.first_column as usize,
                    h.width as usize,
                    &mut cw,
                    out.payload_mut(),
                );
                let busy = t0.elapsed().as_nanos() as u64;
                drop(sample); // release the coordinator's columns before publishing
                let mut rh = ResultHeader {
                    session: self.header.session,
                    worker: self.pid,
                    batch: h.batch,
                    busy_ns: busy,
                    kind: msg::ResultKind::Ok as u32,
                    chunk: h.chunk,
                    count: cnt as u32,
                    rows: dim as u32,
                    ..Default::default()
                };
                if let Err(ce) = r {
                    rh.kind = msg::ResultKind::NonFinite as u32;
                    rh.column = ce.column as u32;
                    rh.row = ce.row as u32;
                    rh.step = ce.step as u32;
                    rh.t = ce.t;
                }
                *out.user_header_mut() = rh;
                out.send()
                    .map_err(|x| WorkerError(format!("result send: {x:?}")))?;
                let _ = self.coord_notifier.notify();
            }
        }
    }

    fn send(
        &self,
        kind: msg::ResultKind,
        batch: u64,
        chunk: u32,
        count: u32,
        rows: u32,
        data: &[f64],
    ) {
        if let Ok(s) = self.publisher.loan_slice_uninit(data.len()) {
            let mut s = s.write_from_slice(data);
            *s.user_header_mut() = ResultHeader {
                session: self.header.session,
                worker: self.pid,
                batch,
                kind: kind as u32,
                chunk,
                count,
                rows,
                ..Default::default()
            };
            let _ = s.send();
            let _ = self.coord_notifier.notify();
        }
    }

    fn send_error(&self, m: &str) {
        let mut v = Vec::new();
        msg::encode_message(m, &mut v);
        self.send(msg::ResultKind::Error, 0, 0, 0, v.len() as u32, &v);
    }
}
