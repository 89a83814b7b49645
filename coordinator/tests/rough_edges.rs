//! Black-box tests of the rough edges a new user hit (issue: the mode table a dynamicist
//! reads), one per edge, and the README's own examples run as written.

mod common;
use common::{case_path, floquet, read_json, refused, temp, text, write_temp as write};
use std::process::Command;

/// A seven-bladed case that never names `steps_per_rev` runs (360 rounded up to 364).
#[test]
fn seven_blades_without_steps_per_rev_run() {
    let case = std::fs::read_to_string(case_path("hover-flap.toml"))
        .unwrap()
        .replace("blades = 3", "blades = 7")
        .replace("steps_per_rev = 360\n", "");
    let p = write("q7.toml", &case);
    let o = floquet(&["analyze", p.to_str().unwrap(), "--workers", "0", "--quiet"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(out.contains("364 steps/rev"), "{out}");
}

/// Too many workers is refused by every command that starts a farm, before any work.
#[test]
fn too_many_workers_refused_everywhere() {
    let c = case_path("mathieu.toml");
    for args in [
        vec![
            "sweep",
            &c,
            "--set",
            "integration.steps_per_rev=360,720",
            "--workers",
            "65",
        ],
        vec!["accuracy", &c, "--workers", "65"],
        vec!["analyze", &c, "--workers", "65"],
    ] {
        let err = refused(&args);
        assert!(err.contains("--workers 65: at most 64"), "{args:?}: {err}");
    }
}

/// `--steps-per-rev` beyond the case key's cap is refused with the cap named, and the
/// case key's message names it too.
#[test]
fn huge_step_counts_refused() {
    let err = refused(&["analyze", "mathieu", "--steps-per-rev", "3000000000"]);
    assert!(err.contains("at most 100000000"), "{err}");
    let p = write(
        "huge.toml",
        "kind = \"duffing\"\n[integration]\nmethod = \"rk4\"\nsteps_per_rev = 300000000\n",
    );
    let err = refused(&["analyze", p.to_str().unwrap()]);
    assert!(
        err.contains("integration.steps_per_rev") && err.contains("up to 100000000"),
        "{err}"
    );
}

#[test]
fn a_key_set_twice_is_refused() {
    let err = refused(&[
        "sweep",
        "mathieu",
        "--set",
        "integration.steps_per_rev=360:720:360",
        "--set",
        "integration.steps_per_rev=360",
    ]);
    assert!(err.contains("set twice"), "{err}");
}

#[test]
fn a_plot_must_be_svg() {
    let png = temp("plot.png");
    let err = refused(&[
        "sweep",
        "mathieu",
        "--set",
        "integration.steps_per_rev=360,720",
        "--plot",
        png.to_str().unwrap(),
        "--workers",
        "0",
    ]);
    assert!(err.contains(".svg"), "{err}");
    assert!(!png.exists());
}

/// A sweep whose last point does not trim exits 3, with every output written.
#[test]
fn a_sweep_with_a_failed_point_exits_3_after_writing() {
    let j = temp("failed-sweep.json");
    let o = floquet(&[
        "sweep",
        &case_path("flap-classical-mu03.toml"),
        "--set",
        "flight.advance_ratio=0.3,0.4",
        "--workers",
        "0",
        "--quiet",
        "--json",
        j.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(3), "{out}\n{err}");
    assert!(err.contains("1 of 2 points"), "{err}");
    let v = read_json(&j);
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    assert_eq!(pts[0]["converged"], true);
    assert_eq!(pts[1]["converged"], false);
    let _ = std::fs::remove_file(j);
}

/// rtol or atol in a case file whose method is rk4 is refused, as `--rtol` with rk4 is.
#[test]
fn tolerances_with_rk4_in_a_case_are_refused() {
    let p = write(
        "rk4-rtol.toml",
        "kind = \"duffing\"\n[integration]\nmethod = \"rk4\"\nrtol = 1e-8\n",
    );
    let err = refused(&["analyze", p.to_str().unwrap()]);
    assert!(
        err.contains("integration.rtol") && err.contains("rk4"),
        "{err}"
    );
}

/// A closed pipe ends the run with exit 1 and a message, not a kill by SIGPIPE.
#[test]
fn a_closed_pipe_is_exit_1_with_a_message() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_floquet"))
        .args(["analyze", "mathieu", "--workers", "0"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read end before the child writes.
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot write to standard output"), "{err}");
}

/// Several rotors: the header counts every rotor's blades, and `info` lists each rotor's
/// first blade.
#[test]
fn several_rotors_are_counted_as_such() {
    let c = case_path("main-and-tail.toml");
    let o = floquet(&["analyze", &c, "--workers", "0", "--quiet"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("Q = 4 + 2 blades on 2 rotors"), "{out}");
    // Six eigenvalues, six rows (real multipliers all).
    assert!(
        out.contains("6 eigenvalues: 0 conjugate pairs (one row each) and 6 real"),
        "{out}"
    );
    let j = temp("mt.json");
    let o = floquet(&[
        "analyze",
        &c,
        "--workers",
        "0",
        "--quiet",
        "--json",
        j.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert_eq!(read_json(&j)["blades"], 6);
    let _ = std::fs::remove_file(j);
    let o = floquet(&["info", &c]);
    let (out, _) = text(&o);
    assert_eq!(out.matches("  blade 1 ").count(), 2, "{out}");
}

#[test]
fn zero_states_per_blade_is_refused() {
    let p = write(
        "spb0.toml",
        "kind = \"linear\"\nstates = 2\n[symmetry]\nblades = 2\nstates_per_blade = 0\n\
         [matrix]\na0 = [[-1.0, 0.0], [0.0, -1.0]]\n",
    );
    let err = refused(&["info", p.to_str().unwrap()]);
    assert!(err.contains("symmetry.states_per_blade"), "{err}");
}

#[test]
fn a_symlink_loop_is_named_as_such() {
    let a = temp("loop-a.toml");
    let b = temp("loop-b.toml");
    let _ = std::fs::remove_file(&a);
    let _ = std::fs::remove_file(&b);
    std::os::unix::fs::symlink(&b, &a).unwrap();
    std::os::unix::fs::symlink(&a, &b).unwrap();
    let err = refused(&["info", a.to_str().unwrap()]);
    assert!(
        err.contains("cannot read") && !err.contains("no such file"),
        "{err}"
    );
    let _ = std::fs::remove_file(&a);
    let _ = std::fs::remove_file(&b);
}

/// The mode table: every row of a four-bladed overdamped flap rotor, the differential
/// modes included, and the system's verdict.
#[test]
fn the_table_shows_every_mode_and_a_verdict() {
    let case = std::fs::read_to_string(case_path("hover-flap.toml"))
        .unwrap()
        .replace("blades = 3", "blades = 4")
        .replace("lock_number = 5.0", "lock_number = 24.0")
        .replace("flap_frequency = 1.15", "flap_frequency = 1.0");
    let p = write("overdamped.toml", &case);
    let o = floquet(&["analyze", p.to_str().unwrap(), "--workers", "0", "--quiet"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        out.contains("8 eigenvalues: 2 conjugate pairs (one row each) and 4 real"),
        "{out}"
    );
    assert_eq!(out.matches("flap differential").count(), 2, "{out}");
    let rows = out
        .lines()
        .filter(|l| {
            l.trim_start().starts_with(|c: char| c.is_ascii_digit()) && l.contains(" flap ")
        })
        .count();
    assert_eq!(rows, 6, "{out}");
    assert!(out.contains("Stability: stable"), "{out}");
}

/// The examples of the README and of every page of docs/ (every `cargo run --release -- …`
/// and `floquet …` line of their sh blocks, except the MPI ones and those marked
/// `# slow`) run as written, from a directory with the shipped cases; a line marked
/// `# exits N` must exit N.
#[test]
fn the_readme_examples_run() {
    let root = format!("{}/..", env!("CARGO_MANIFEST_DIR"));
    let mut pages = vec![format!("{root}/README.md")];
    let mut docs: Vec<String> = std::fs::read_dir(format!("{root}/docs"))
        .unwrap()
        .flatten()
        .map(|e| e.path().display().to_string())
        .filter(|p| p.ends_with(".md"))
        .collect();
    docs.sort();
    pages.extend(docs);
    let readme: String = pages
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect::<Vec<_>>()
        .join("\n");
    let dir = temp("readme");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("docs")).unwrap();
    std::os::unix::fs::symlink(
        format!("{}/../cases", env!("CARGO_MANIFEST_DIR")),
        dir.join("cases"),
    )
    .unwrap();
    let mut ran = 0;
    for block in readme.split("```sh\n").skip(1) {
        let block = block.split("```").next().unwrap();
        let joined = block.replace("\\\n", " ");
        for line in joined.lines() {
            let line = line.trim();
            let args = if let Some(r) = line.strip_prefix("cargo run --release -- ") {
                r
            } else if let Some(r) = line.strip_prefix("floquet ") {
                r
            } else {
                continue;
            };
            if line.contains("# slow") || line.contains("--farm mpi") {
                continue;
            }
            let expect: i32 = line
                .split("# exits ")
                .nth(1)
                .and_then(|r| r.split_whitespace().next())
                .and_then(|c| c.trim_end_matches(':').parse().ok())
                .unwrap_or(0);
            let cmd = args.split(" #").next().unwrap();
            let argv: Vec<&str> = cmd.split_whitespace().collect();
            let o = Command::new(env!("CARGO_BIN_EXE_floquet"))
                .args(&argv)
                .current_dir(&dir)
                .output()
                .unwrap();
            let (out, err) = text(&o);
            assert_eq!(
                o.status.code(),
                Some(expect),
                "README: {line}\n{out}\n{err}"
            );
            assert!(!out.contains("out of reach"), "README: {line}\n{out}");
            ran += 1;
        }
    }
    assert!(ran >= 9, "only {ran} README examples found");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Ctrl-C in an in-process sweep writes the points finished so far and exits 130.
#[test]
fn ctrl_c_in_a_sweep_keeps_the_finished_points() {
    let j = temp("interrupted-sweep.json");
    let _ = std::fs::remove_file(&j);
    let child = Command::new(env!("CARGO_BIN_EXE_floquet"))
        .args([
            "sweep",
            &case_path("paper-q3-e5-h1.toml"),
            "--set",
            "flight.advance_ratio=0.1:0.3:0.01",
            "--steps-per-rev",
            "1800",
            "--workers",
            "0",
            "--json",
            j.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(3000));
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let o = child.wait_with_output().unwrap();
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(130), "{out}\n{err}");
    assert!(err.contains("interrupted at flight.advance_ratio"), "{err}");
    let v = read_json(&j);
    let n = v["points"].as_array().unwrap().len();
    assert!(n < 21, "{n} points written");
    for p in v["points"].as_array().unwrap() {
        assert_eq!(p["converged"], true, "{p}");
    }
    let _ = std::fs::remove_file(j);
}

/// Two blades: p = 1 = Q/2 is the differential mode (it was labelled progressive).
#[test]
fn two_bladed_cyclic_mode_is_differential() {
    let case = std::fs::read_to_string(case_path("hover-flap.toml"))
        .unwrap()
        .replace("blades = 3", "blades = 2");
    let p = write("q2.toml", &case);
    let o = floquet(&["analyze", p.to_str().unwrap(), "--workers", "0", "--quiet"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        out.contains("flap differential") && out.contains("flap collective"),
        "{out}"
    );
    assert!(
        !out.contains("progressive") && !out.contains("regressive"),
        "{out}"
    );
}
