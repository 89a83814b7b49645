//! The shared-memory worker loop: the case from its iceoryx2 service (history 1), READY on
//! `results`, then one task sample per chunk on `task/<pid>`, each answered by one
//! `results` sample written in place. While it integrates, the worker beats on `results`
//! (a second publisher, see [`heartbeats`]) so that a long chunk is not taken for a hang.

use crate::chunk::{ChunkStep, Task};
use crate::{Ending, WorkerError, WorkerOptions};
use floquet_farm::messages::{self as msg, ResultHeader};
use floquet_farm::pid_alive;
use floquet_models::case::parse_case;
use floquet_models::with_system;
use floquet_shared::system::PeriodicSystem;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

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
    let _beats = heartbeats(&results_svc, &header, pid)?;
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

/// Heartbeats while this thread integrates: every `header.heartbeat_ns`, from inside the
/// integration loop (`floquet_shared::progress`), one empty `Heartbeat` sample on its own
/// publisher, which drops it rather than wait when the coordinator's buffer is full; no
/// wake-up (the coordinator reads every 50 ms during a batch). A stopped or stuck worker
/// takes no steps and so sends none. None when the coordinator asks for none.
fn heartbeats(
    results: &iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        msg::Ipc,
        [f64],
        ResultHeader,
    >,
    header: &msg::CaseHeader,
    pid: u64,
) -> Result<Option<floquet_shared::progress::Installed>, WorkerError> {
    if header.heartbeat_ns == 0 {
        return Ok(None);
    }
    let beats = msg::heartbeat_publisher(results).map_err(WorkerError)?;
    let session = header.session;
    let every = Duration::from_nanos(header.heartbeat_ns);
    Ok(Some(floquet_shared::progress::install(every, move || {
        if let Ok(mut s) = beats.loan_slice(0) {
            *s.user_header_mut() = ResultHeader {
                session,
                worker: pid,
                kind: msg::ResultKind::Heartbeat as u32,
                ..Default::default()
            };
            let _ = s.send();
        }
    })))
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

        let mut step = ChunkStep::new(sys);
        let (rows, dim) = (step.rows(), step.result_rows());
        if self.header.rows as usize != rows || self.header.result_rows as usize != dim {
            let m = format!(
                "worker {}: the coordinator's layout ({} rows, {} result rows) does not match the case ({rows}, {dim})",
                self.pid, self.header.rows, self.header.result_rows
            );
            return Err(self.fail(m));
        }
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
                        return Err(self.fail(m));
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
                // A tangent chunk's point sits between the grid and its directions.
                let point_len = if kind == msg::TaskKind::Tangent {
                    rows
                } else {
                    0
                };
                let (times, rest) = payload.split_at(gl.min(payload.len()));
                let (point, columns) = rest.split_at(point_len.min(rest.len()));
                let task = Task {
                    header: h,
                    kind,
                    times,
                    point: (kind == msg::TaskKind::Tangent).then_some(point),
                    columns,
                };
                if let Err(m) = step.check(&task) {
                    return Err(self.fail(format!("worker {}: {m}", self.pid)));
                }
                let mut out = self
                    .publisher
                    .loan_slice(cnt * dim)
                    .map_err(|x| WorkerError(format!("result loan: {x:?}")))?;
                let rh = match step.run(&task, self.pid, out.payload_mut()) {
                    Ok(rh) => rh,
                    Err(m) => return Err(self.fail(format!("worker {}: {m}", self.pid))),
                };
                drop(sample); // release the coordinator's columns before publishing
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

    /// Tells the coordinator why this worker stops, and returns that as the error.
    fn fail(&self, m: String) -> WorkerError {
        let mut v = Vec::new();
        msg::encode_message(&m, &mut v);
        self.send(msg::ResultKind::Error, 0, 0, 0, v.len() as u32, &v);
        WorkerError(m)
    }
}
