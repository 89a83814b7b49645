//! The shared-memory worker farm, black-box: results identical to in-process for every
//! worker count, a SIGKILLed or hung worker loses no work, interrupts and killed
//! coordinators leave no shared memory behind.

mod common;
use common::{case_path, read_json, slow_case};
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_floquet")
}

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("floquet-farm-{}-{name}", std::process::id()))
}

/// The JSON result without the parts that legitimately differ between runs.
fn result_json(path: &std::path::Path) -> serde_json::Value {
    strip(read_json(path))
}

fn strip(mut v: serde_json::Value) -> serde_json::Value {
    let o = v.as_object_mut().unwrap();
    o.remove("timing");
    o.remove("workers");
    v
}

fn run_json(args: &[&str], tag: &str) -> (Output, serde_json::Value) {
    let (o, v) = common::run_json(args, tag);
    (o, strip(v))
}

/// Files of farm prefixes `fq_r<pid>-…` still on disk.
fn farm_files_of(pid: u32) -> Vec<String> {
    files_with_prefix(&format!("fq_r{pid}-"))
}

/// Files whose name starts with `prefix` under /dev/shm and iceoryx2's root.
fn files_with_prefix(prefix: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::from("/dev/shm"), PathBuf::from("/tmp/iceoryx2")];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            if e.path().is_dir() {
                stack.push(e.path());
            } else if e.file_name().to_string_lossy().starts_with(prefix) {
                out.push(e.path().display().to_string());
            }
        }
    }
    out
}

fn children_of(pid: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(p) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{p}/stat")) else {
            continue;
        };
        // pid (comm) state ppid ...
        let Some(after) = stat.rsplit_once(')').map(|x| x.1) else {
            continue;
        };
        let f: Vec<&str> = after.split_whitespace().collect();
        if f.get(1).and_then(|v| v.parse::<u32>().ok()) == Some(pid) && f[0] != "Z" {
            out.push(p);
        }
    }
    out
}

/// The coordinator in the background, its stderr captured.
fn spawn(args: &[&str]) -> Child {
    Command::new(bin())
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn signal(pid: u32, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {sig} {pid}");
}

fn wait_children(c: &Child, n: usize) -> Vec<u32> {
    let t = Instant::now();
    loop {
        let k = children_of(c.id());
        if k.len() >= n || t.elapsed() > Duration::from_secs(20) {
            return k;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn results_do_not_depend_on_the_worker_count() {
    for case in ["duffing-ring", "hill-ring-q3", "mathieu"] {
        let (_, base) = run_json(&["analyze", case, "--workers", "0"], &format!("{case}-0"));
        for w in ["1", "2", "3"] {
            let (_, v) = run_json(&["analyze", case, "--workers", w], &format!("{case}-{w}"));
            assert_eq!(v, base, "{case} with {w} workers differs from in-process");
        }
    }
    // The rotor: ONERA + Peters-He flap-lag, M = 94.
    let rotor = case_path("paper-q3-e5-h1.toml");
    let args = |w: &'static str| {
        vec![
            "analyze",
            rotor.as_str(),
            "--steps-per-rev",
            "180",
            "--workers",
            w,
        ]
    };
    let (_, r0) = run_json(&args("0"), "rotor-0");
    let (_, r2) = run_json(&args("2"), "rotor-2");
    let (_, r3) = run_json(&args("3"), "rotor-3");
    assert_eq!(r2, r0, "rotor with 2 workers differs from in-process");
    assert_eq!(r3, r0, "rotor with 3 workers differs from in-process");
    assert_eq!(r0["trim"]["converged"], true);
    // The elastic flap-lag-torsion rotor: ONERA + Peters-He, M = 166.
    let elastic = case_path("elastic-q3-e8-h2.toml");
    let args = |w: &'static str| {
        vec![
            "analyze",
            elastic.as_str(),
            "--steps-per-rev",
            "180",
            "--workers",
            w,
        ]
    };
    let (_, e0) = run_json(&args("0"), "elastic-0");
    assert_eq!(e0["trim"]["converged"], true);
    for w in ["1", "2", "3"] {
        let (_, v) = run_json(&args(w), &format!("elastic-{w}"));
        assert_eq!(
            v, e0,
            "elastic rotor with {w} workers differs from in-process"
        );
    }
}

/// Adaptive grids are chosen by the coordinator from the batch's inputs alone, so both
/// adaptive methods give the same bits for 0, 1, 2 and 3 workers: a linear case, the
/// Duffing ring in the classical theory, and the M = 94 rotor.
#[test]
fn adaptive_results_do_not_depend_on_the_worker_count() {
    let rotor = case_path("paper-q3-e5-h1.toml");
    let runs: [(&str, &[&str], &[&str]); 3] = [
        ("hill", &["hill-ring-q3"], &["0", "1", "2", "3"]),
        (
            "duffing",
            &["duffing-ring", "--theory", "classical"],
            &["0", "2", "3"],
        ),
        (
            "rotor",
            &[rotor.as_str(), "--rtol", "1e-7"],
            &["0", "1", "2", "3"],
        ),
    ];
    for method in ["dp45", "dop853"] {
        for (tag, case, workers) in runs {
            let args = |w: &str| -> Vec<String> {
                let mut v: Vec<String> = vec!["analyze".into()];
                v.extend(case.iter().map(|s| s.to_string()));
                v.extend(["--integrator", method, "--workers", w].map(String::from));
                v
            };
            let run = |w: &str| {
                let a = args(w);
                let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
                run_json(&a, &format!("{tag}-{method}-{w}")).1
            };
            let base = run(workers[0]);
            assert_eq!(base["trim"]["converged"], true, "{tag} {method}");
            assert_eq!(base["integration"]["method"], method);
            for w in &workers[1..] {
                assert_eq!(run(w), base, "{tag} {method} with {w} workers differs");
            }
        }
    }
}

#[test]
fn a_killed_worker_loses_no_work() {
    let case = slow_case();
    let c = case.to_str().unwrap();
    let (_, base) = run_json(
        &["analyze", c, "--workers", "0", "--steps-per-rev", "6000"],
        "kill-base",
    );
    let j = tmp("kill.json");
    let child = spawn(&[
        "analyze",
        c,
        "--workers",
        "2",
        "--steps-per-rev",
        "6000",
        "--quiet",
        "--json",
        j.to_str().unwrap(),
    ]);
    let workers = wait_children(&child, 2);
    assert_eq!(workers.len(), 2, "workers did not start");
    std::thread::sleep(Duration::from_millis(300));
    let t = Instant::now();
    signal(workers[0], "-KILL");
    let cpid = child.id();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains(&format!("worker {} exited", workers[0])),
        "{err}"
    );
    assert!(t.elapsed() < Duration::from_secs(60));
    let full: serde_json::Value = read_json(&j);
    assert_eq!(full["timing"]["workers_lost"], 1);
    assert_eq!(
        result_json(&j),
        base,
        "the disturbed run differs from the undisturbed one"
    );
    assert!(farm_files_of(cpid).is_empty(), "{:?}", farm_files_of(cpid));
    let _ = std::fs::remove_file(j);
}

#[test]
fn a_hung_worker_times_out_and_its_work_moves() {
    let case = slow_case();
    let c = case.to_str().unwrap();
    let (_, base) = run_json(
        &["analyze", c, "--workers", "0", "--steps-per-rev", "3000"],
        "hang-base",
    );
    let j = tmp("hang.json");
    let child = spawn(&[
        "analyze",
        c,
        "--workers",
        "2",
        "--steps-per-rev",
        "3000",
        "--worker-timeout",
        "1",
        "--quiet",
        "--json",
        j.to_str().unwrap(),
    ]);
    let workers = wait_children(&child, 2);
    assert_eq!(workers.len(), 2);
    std::thread::sleep(Duration::from_millis(300));
    signal(workers[1], "-STOP"); // alive, holding its chunks, never answering
    let cpid = child.id();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("timed out"), "{err}");
    assert_eq!(result_json(&j), base);
    assert!(farm_files_of(cpid).is_empty());
    let _ = std::fs::remove_file(j);
}

#[test]
fn no_worker_left_stops_with_a_message() {
    let case = slow_case();
    let child = spawn(&[
        "analyze",
        case.to_str().unwrap(),
        "--workers",
        "1",
        "--steps-per-rev",
        "3000",
        "--worker-timeout",
        "1",
        "--quiet",
    ]);
    let workers = wait_children(&child, 1);
    std::thread::sleep(Duration::from_millis(300));
    signal(workers[0], "-STOP");
    let t = Instant::now();
    let cpid = child.id();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("no worker is left"), "{err}");
    assert!(t.elapsed() < Duration::from_secs(20));
    assert!(farm_files_of(cpid).is_empty());
    // The stopped worker was killed, not left behind.
    assert!(
        !std::path::Path::new(&format!("/proc/{}/stat", workers[0])).exists()
            || std::fs::read_to_string(format!("/proc/{}/stat", workers[0]))
                .unwrap()
                .contains(" Z ")
    );
}

/// A slow worker is not a dead one: every chunk takes about twice `--worker-timeout`
/// (0.25 s), yet no worker times out (they beat while integrating) and the result is the
/// in-process one.
#[test]
fn chunks_longer_than_the_timeout_finish_when_workers_progress() {
    let case = slow_case();
    let c = case.to_str().unwrap();
    let steps = "30000";
    let (_, base) = run_json(
        &["analyze", c, "--workers", "0", "--steps-per-rev", steps],
        "slow-base",
    );
    let j = tmp("slow-chunks.json");
    let out = Command::new(bin())
        .args([
            "analyze",
            c,
            "--workers",
            "2",
            "--steps-per-rev",
            steps,
            "--worker-timeout",
            "0.25",
            "--quiet",
            "--json",
            j.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("timed out"), "{err}");
    let full = read_json(&j);
    let t = &full["timing"];
    assert_eq!(t["workers_lost"], 0, "{t}");
    let busy: f64 = t["worker_busy_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_f64().unwrap())
        .sum();
    let per_chunk = busy / t["chunks_sent"].as_f64().unwrap();
    assert!(
        per_chunk > 0.25,
        "a chunk took {per_chunk:.3} s on average: not longer than the timeout, the test proves nothing"
    );
    assert_eq!(result_json(&j), base);
    let _ = std::fs::remove_file(j);
}

#[test]
fn ctrl_c_stops_workers_and_cleans_up() {
    let case = slow_case();
    let child = spawn(&[
        "analyze",
        case.to_str().unwrap(),
        "--workers",
        "2",
        "--steps-per-rev",
        "6000",
        "--quiet",
    ]);
    let workers = wait_children(&child, 2);
    std::thread::sleep(Duration::from_millis(500));
    signal(child.id(), "-INT");
    let cpid = child.id();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    for w in workers {
        assert!(
            !std::path::Path::new(&format!("/proc/{w}")).exists(),
            "worker {w} still runs"
        );
    }
    assert!(farm_files_of(cpid).is_empty(), "{:?}", farm_files_of(cpid));
}

#[test]
fn files_of_a_killed_coordinator_are_cleaned_by_the_next_run() {
    let case = slow_case();
    let mut child = Command::new(bin())
        .args([
            "analyze",
            case.to_str().unwrap(),
            "--workers",
            "1",
            "--steps-per-rev",
            "6000",
            "--quiet",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let workers = wait_children(&child, 1);
    std::thread::sleep(Duration::from_millis(400));
    // Kill the whole run at once, so nobody of it cleans up.
    let cpid = child.id();
    for w in &workers {
        signal(*w, "-KILL");
    }
    signal(cpid, "-KILL");
    let _ = child.wait();
    let t = Instant::now();
    while workers
        .iter()
        .any(|w| std::path::Path::new(&format!("/proc/{w}")).exists())
    {
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "killed worker still runs"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // Every process of that run died at once, so only a later run can remove its files
    // (a coordinator of a parallel test may already have done so).
    let o = Command::new(bin())
        .args(["analyze", "mathieu", "--workers", "1", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(
        farm_files_of(cpid).is_empty(),
        "stale files survived: {:?}",
        farm_files_of(cpid)
    );
}

#[test]
fn hand_started_workers_can_be_attached() {
    let farm = format!("t{}", std::process::id());
    let mut workers: Vec<Child> = (0..2)
        .map(|_| {
            Command::new(bin())
                .args(["worker", "--farm", &farm, "--case-timeout", "30"])
                .stdin(Stdio::null())
                .spawn()
                .unwrap()
        })
        .collect();
    let (_, base) = run_json(
        &["analyze", "duffing-ring", "--workers", "0"],
        "attach-base",
    );
    let (o, v) = run_json(&["analyze", "duffing-ring", "--farm", &farm], "attach");
    assert_eq!(v, base);
    let _ = o;
    for w in workers.iter_mut() {
        let s = w.wait().unwrap();
        assert!(s.success(), "a worker did not shut down cleanly");
    }
    let prefix = format!("fq_{farm}_");
    let left: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&prefix))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn attaching_to_an_empty_farm_fails_clearly() {
    let o = Command::new(bin())
        .args(["analyze", "--farm", "nobody-here", "--startup-timeout", "1"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("no worker of farm `nobody-here`")
            && err.contains("floquet worker --farm nobody-here"),
        "{err}"
    );
    let _ = case_path("mathieu.toml");
}

/// A hand-started worker cleans up in every ending: no case within --case-timeout (exit
/// 1), SIGINT (exit 130), SIGTERM (exit 130); none of its farm's files remain. A bad farm
/// name is a usage error (exit 2) for the worker and the coordinator alike.
#[test]
fn hand_started_workers_clean_up_in_every_ending() {
    let farm = format!("endings{}", std::process::id());
    let prefix = format!("fq_{farm}_");
    let o = Command::new(bin())
        .args(["worker", "--farm", &farm, "--case-timeout", "0"])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("--case-timeout"));
    assert!(
        files_with_prefix(&prefix).is_empty(),
        "{:?}",
        files_with_prefix(&prefix)
    );
    for sig in ["-INT", "-TERM"] {
        let mut w = Command::new(bin())
            .args(["worker", "--farm", &farm, "--case-timeout", "60"])
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let t = Instant::now();
        while files_with_prefix(&prefix).is_empty() && t.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(200));
        signal(w.id(), sig);
        let status = w.wait().unwrap();
        assert_eq!(status.code(), Some(130), "{sig}");
        assert!(
            files_with_prefix(&prefix).is_empty(),
            "{sig}: {:?}",
            files_with_prefix(&prefix)
        );
    }
    for args in [
        &["worker", "--farm", "bad name"][..],
        &["analyze", "mathieu", "--farm", "bad name"][..],
    ] {
        let o = Command::new(bin()).args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
    }
}

/// A hand-started worker SIGKILLed before any coordinator attaches leaves its files; the
/// next process of that farm (a worker here) finds the dead node and removes them.
#[test]
fn files_of_a_killed_idle_worker_are_removed_by_the_next_one() {
    let farm = format!("killedidle{}", std::process::id());
    let prefix = format!("fq_{farm}_");
    let start = || {
        Command::new(bin())
            .args(["worker", "--farm", &farm, "--case-timeout", "60"])
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    let wait_files = || {
        let t = Instant::now();
        while files_with_prefix(&prefix).is_empty() && t.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let mut w = start();
    wait_files();
    signal(w.id(), "-KILL");
    let _ = w.wait();
    let left = files_with_prefix(&prefix);
    assert!(!left.is_empty(), "SIGKILL should leave the worker's files");
    // The next worker of the farm cleans up before it starts, then ends by SIGINT and
    // removes its own files: nothing of either is left.
    let mut w = start();
    wait_files();
    signal(w.id(), "-INT");
    assert_eq!(w.wait().unwrap().code(), Some(130));
    assert!(
        files_with_prefix(&prefix).is_empty(),
        "{:?}",
        files_with_prefix(&prefix)
    );
}

/// A rotor on a moving support (vacuum with one damper off, classical; trimmed in hover on
/// a gimbal, fast): the same bits from 0 to 3 workers.
#[test]
fn support_results_do_not_depend_on_the_worker_count() {
    for name in [
        "ground-resonance-one-damper.toml",
        "air-resonance-hover.toml",
    ] {
        let p = case_path(name);
        let (_, base) = run_json(&["analyze", &p, "--workers", "0"], &format!("{name}-0"));
        for w in ["1", "2", "3"] {
            let (_, v) = run_json(&["analyze", &p, "--workers", w], &format!("{name}-{w}"));
            assert_eq!(v, base, "{name} with {w} workers differs from in-process");
        }
    }
}

/// Several rotors on one body (docs/rotorcraft.md: a main rotor and a tail rotor at 9/2 on a
/// body with x, y, roll and pitch): the same bits from 0 to 3 workers.
#[test]
fn rotorcraft_results_do_not_depend_on_the_worker_count() {
    let name = "main-and-tail-rotor.toml";
    let p = case_path(name);
    let (_, base) = run_json(&["analyze", &p, "--workers", "0"], &format!("{name}-0"));
    for w in ["1", "2", "3"] {
        let (_, v) = run_json(&["analyze", &p, "--workers", w], &format!("{name}-{w}"));
        assert_eq!(v, base, "{name} with {w} workers differs from in-process");
    }
}
