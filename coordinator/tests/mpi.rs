//! The MPI farm, black-box under the real `mpirun` (built with `--features mpi`; `.ci/run`
//! installs Open MPI and runs these): the conformance suite over `MpiFarm`, bit-identical
//! JSON against the in-process run for a linear, a Duffing and a rotor case (the rotor also
//! on the Krylov paths) and a sweep,
//! bad input, too few ranks, a hung rank and a killed rank. Skipped, saying why, where
//! `mpirun` is missing.
#![cfg(feature = "mpi")]

mod common;
use common::*;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// One MPI job at a time: every job oversubscribes this machine, and the signal tests
/// find their ranks by command line.
static ONE_JOB: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_job() -> std::sync::MutexGuard<'static, ()> {
    ONE_JOB.lock().unwrap_or_else(|e| e.into_inner())
}

fn have_mpirun() -> bool {
    let ok = Command::new("mpirun").arg("--version").output().is_ok();
    if !ok {
        eprintln!("skipped: no mpirun on PATH (install openmpi-bin)");
    }
    ok
}

fn mpirun_cmd(ranks: usize, args: &[&str]) -> Command {
    let mut c = Command::new("mpirun");
    c.args(["--allow-run-as-root", "--oversubscribe", "-n"])
        .arg(ranks.to_string())
        .arg(env!("CARGO_BIN_EXE_floquet"))
        .args(args);
    c
}

fn mpirun(ranks: usize, args: &[&str]) -> Output {
    mpirun_cmd(ranks, args).output().expect("run mpirun")
}

/// `mpirun -n 3 floquet ARGS --farm mpi --quiet --json TMP`: requires success, returns
/// the JSON.
fn mpi_json(args: &[&str]) -> serde_json::Value {
    let j = temp("mpi-run.json");
    let mut a = args.to_vec();
    a.extend_from_slice(&["--farm", "mpi", "--quiet", "--json", j.to_str().unwrap()]);
    let o = mpirun(3, &a);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{args:?}: {out}{err}");
    let v = read_json(&j);
    let _ = std::fs::remove_file(&j);
    v
}

/// The JSON of a report without what may differ between farms (timing, worker count).
fn comparable(mut v: serde_json::Value) -> serde_json::Value {
    if let Some(o) = v.as_object_mut() {
        o.remove("timing");
        o.remove("workers");
    }
    v
}

#[test]
fn the_mpi_farm_conforms() {
    let _job = one_job();
    if !have_mpirun() {
        return;
    }
    for case in [
        "duffing-ring",
        "hill-ring-q3",
        &case_path("paper-q3-e5-h1.toml"),
    ] {
        let o = mpirun(3, &["check-farm", case, "--farm", "mpi"]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{case}: {out}{err}");
        assert!(
            out.contains("bit-identical to the sequential farm on mpi (2 workers)"),
            "{out}"
        );
    }
}

/// `mpirun -n 3 floquet analyze CASE --farm mpi` equals `floquet analyze CASE --workers 0`,
/// timing aside, for a linear, a Duffing and a rotor case (exact Jacobians: tangent chunks),
/// and for the rotor on both Krylov paths (Newton-Krylov, Krylov-Schur modes).
#[test]
fn mpi_runs_are_bit_identical_to_in_process() {
    let _job = one_job();
    if !have_mpirun() {
        return;
    }
    let (hill, rotor) = (
        case_path("hill-ring-q3.toml"),
        case_path("paper-q3-e5-h1.toml"),
    );
    let (hill, rotor) = (hill.as_str(), rotor.as_str());
    let runs: [&[&str]; 4] = [
        &["analyze", hill],
        &["analyze", "duffing-ring"],
        &["analyze", rotor],
        &["analyze", rotor, "--solver", "krylov", "--modes", "12"],
    ];
    for args in runs {
        let mut serial = args.to_vec();
        serial.extend_from_slice(&["--workers", "0"]);
        let (_, reference) = run_json(&serial, "mpi-ref");
        let got = mpi_json(args);
        assert_eq!(got["workers"], 2, "{args:?}");
        assert!(got["timing"]["chunks_sent"].as_u64().unwrap() > 0);
        assert_eq!(comparable(got), comparable(reference), "{args:?}");
    }
}

/// A sweep runs one farm per point in one job (the workers take case after case).
#[test]
fn an_mpi_sweep_equals_the_in_process_sweep() {
    let _job = one_job();
    if !have_mpirun() {
        return;
    }
    let case = case_path("hover-flap.toml");
    let set = "flight.advance_ratio=0.0:0.2:0.1";
    let (_, reference) = run_json(&["sweep", &case, "--set", set, "--workers", "0"], "mpi-sw");
    let got = mpi_json(&["sweep", &case, "--set", set]);
    assert_eq!(got["points"], reference["points"]);
    assert_eq!(got["tracks"], reference["tracks"]);
}

#[test]
fn bad_input_and_too_few_ranks_exit_2_with_a_message() {
    let _job = one_job();
    if !have_mpirun() {
        return;
    }
    let o = mpirun(
        3,
        &[
            "analyze",
            "/nonexistent/case.toml",
            "--farm",
            "mpi",
            "--quiet",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
    assert!(text(&o).1.contains("/nonexistent/case.toml"));
    let o = mpirun(1, &["analyze", "duffing-ring", "--farm", "mpi", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
    assert!(
        text(&o).1.contains("at least 2 MPI ranks"),
        "{:?}",
        text(&o)
    );
    let o = mpirun(
        3,
        &["analyze", "duffing-ring", "--farm", "mpi", "--workers", "2"],
    );
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
}

/// A slow rank is not a hung one: every chunk takes about twice `--worker-timeout`
/// (0.25 s), yet the job ends normally (the ranks beat while integrating) with the
/// in-process result.
#[test]
fn chunks_longer_than_the_timeout_finish_when_ranks_progress() {
    let _job = one_job();
    if !have_mpirun() {
        return;
    }
    let case = slow_case();
    let c = case.to_str().unwrap();
    let steps = "30000";
    let (_, reference) = run_json(
        &["analyze", c, "--workers", "0", "--steps-per-rev", steps],
        "mpi-slow",
    );
    let got = mpi_json(&[
        "analyze",
        c,
        "--steps-per-rev",
        steps,
        "--worker-timeout",
        "0.25",
    ]);
    let t = &got["timing"];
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
    assert_eq!(comparable(got), comparable(reference));
}

/// The pid of the rank `rank` of a running job started with `marker` in its command line
/// (Open MPI puts the rank in each process's environment).
fn rank_pid(marker: &str, rank: usize) -> Option<u32> {
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
        if !cmd.contains(marker) || cmd.contains("mpirun") {
            continue;
        }
        let env = std::fs::read(format!("/proc/{pid}/environ")).unwrap_or_default();
        let env = String::from_utf8_lossy(&env);
        if env
            .split('\0')
            .any(|v| v == format!("OMPI_COMM_WORLD_RANK={rank}"))
        {
            return Some(pid);
        }
    }
    None
}

/// Starts a long run (M = 430) under mpirun, waits until rank 2 is integrating, and sends
/// it `signal`; returns the job's output.
fn signal_rank_two(signal: &str, extra: &[&str]) -> Output {
    let case = case_path("paper-q4-e10-h19.toml");
    let mut args = vec!["analyze", case.as_str(), "--farm", "mpi", "--quiet"];
    args.extend_from_slice(extra);
    let child = mpirun_cmd(3, &args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start mpirun");
    let t0 = Instant::now();
    let pid = loop {
        if let Some(p) = rank_pid("paper-q4-e10-h19", 2) {
            break p;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "rank 2 never started"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    std::thread::sleep(Duration::from_millis(1500)); // into the first batches
    let _ = Command::new("kill")
        .args([signal, &pid.to_string()])
        .status();
    let out = child.wait_with_output().expect("mpirun ends");
    let _ = Command::new("kill")
        .args(["-KILL", &pid.to_string()])
        .stderr(std::process::Stdio::null())
        .status();
    out
}

/// A hung rank (SIGSTOP) ends the run within --worker-timeout with a message naming it,
/// exit 1; not a hang.
#[test]
fn a_hung_rank_ends_the_job_with_a_message() {
    let _job = one_job();
    if !have_mpirun() {
        return;
    }
    let t0 = Instant::now();
    let o = signal_rank_two("-STOP", &["--worker-timeout", "2"]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("MPI rank 2 has shown no progress"), "{err}");
    assert!(err.contains("it is hung"), "{err}");
    assert!(t0.elapsed() < Duration::from_secs(60));
}

/// A rank that dies makes MPI end the whole job: a non-zero exit and mpirun's report
/// naming the rank.
#[test]
fn a_killed_rank_ends_the_job() {
    let _job = one_job();
    if !have_mpirun() {
        return;
    }
    let o = signal_rank_two("-KILL", &[]);
    let (out, err) = text(&o);
    assert!(!o.status.success());
    let all = format!("{out}{err}");
    assert!(all.contains("rank 2"), "{all}");
}
