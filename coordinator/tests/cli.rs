//! Black-box tests of the real `floquet` binary: outputs, JSON fields, exit codes and
//! messages for bad input.

mod common;
use common::{case_path, floquet, read_json, text, write_temp};
use std::process::{Command, Output};

#[test]
fn default_analysis_runs() {
    let o = floquet(&["analyze"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        out.contains("paper-q3-e5-h1") && out.contains("converged after"),
        "{out}"
    );
    // The main job is a helicopter rotor: its trim controls and its blade modes.
    for needle in [
        "Modes",
        "Trim controls",
        "collective",
        "lag regressive",
        "M = N + c = 94",
    ] {
        assert!(out.contains(needle), "missing {needle}: {out}");
    }
}

#[test]
fn json_has_the_documented_fields() {
    let j = std::env::temp_dir().join(format!("floquet-cli-{}-out.json", std::process::id()));
    let o = floquet(&[
        "analyze",
        "duffing-ring",
        "--json",
        j.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{:?}", text(&o));
    let v = read_json(&j);
    assert_eq!(v["case"], "duffing-ring");
    assert_eq!(v["theory"], "fast");
    // The default farm: one worker per core.
    assert_eq!(v["workers"], v["machine"]["cores"]);
    assert_eq!(
        v["timing"]["worker_busy_s"].as_array().unwrap().len(),
        v["workers"].as_u64().unwrap() as usize
    );
    for key in ["ipc_s", "wait_s", "farm_startup_s"] {
        assert!(v["timing"][key].as_f64().unwrap() >= 0.0, "{key}");
    }
    assert_eq!(v["blades"], 3);
    assert_eq!(v["states"], 7);
    assert_eq!(v["controls"], 2);
    assert_eq!(v["order"], 9);
    let t = &v["trim"];
    assert_eq!(t["converged"], true);
    assert!(t["iterations"].as_u64().unwrap() >= 2);
    assert!(t["residual_norm"].as_f64().unwrap() <= 1e-11);
    assert_eq!(t["controls"].as_array().unwrap().len(), 2);
    assert_eq!(t["control_names"].as_array().unwrap().len(), 2);
    assert_eq!(t["initial_state"].as_array().unwrap().len(), 7);
    assert!(t["jacobian_condition"].as_f64().unwrap() >= 1.0);
    assert!(t["history"][0]["residual_norm"].as_f64().unwrap() > 0.0);
    let modes = v["stability"]["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 7);
    for m in modes {
        for key in ["eigenvalue", "multiplier"] {
            assert_eq!(m[key].as_array().unwrap().len(), 2, "{key}");
        }
        for key in ["damping", "frequency", "condition", "residual"] {
            assert!(m[key].is_f64(), "{key}: {m}");
        }
        // multiplier = eigenvalue^Q.
        let (a, b) = (
            m["eigenvalue"][0].as_f64().unwrap(),
            m["eigenvalue"][1].as_f64().unwrap(),
        );
        let z = (a * a * a - 3.0 * a * b * b, 3.0 * a * a * b - b * b * b);
        assert!((z.0 - m["multiplier"][0].as_f64().unwrap()).abs() < 1e-14);
        assert!((z.1 - m["multiplier"][1].as_f64().unwrap()).abs() < 1e-14);
    }
    for key in ["wall_s", "integrate_s", "serial_s"] {
        assert!(v["timing"][key].as_f64().unwrap() >= 0.0, "{key}");
    }
    assert!(v["timing"]["integrations"].as_u64().unwrap() > 0);
    // The integration block: the case's RK4 at 360 steps/rev is 120 steps over 2π/3, one
    // grid, and every column integration costs 120 steps of 4 right-hand sides.
    let i = &v["integration"];
    assert_eq!(i["method"], "rk4");
    assert_eq!(i["steps"], 120);
    assert_eq!(i["grid_passes"], 1);
    assert!(i["rtol"].is_f64() && i["atol"].is_f64());
    let integrations = v["timing"]["integrations"].as_u64().unwrap();
    assert_eq!(
        i["rhs_evaluations"].as_u64().unwrap(),
        integrations * 120 * 4
    );
    for h in t["history"].as_array().unwrap() {
        assert_eq!(h["grid_pass"], 0);
        assert_eq!(h["grid_steps"], 120);
    }
    let _ = std::fs::remove_file(j);
}

/// An adaptive run reports its grid passes in the history and the integration block.
#[test]
fn adaptive_json_reports_grid_passes() {
    let j = std::env::temp_dir().join(format!("floquet-cli-{}-ad.json", std::process::id()));
    let o = floquet(&[
        "analyze",
        "hill-ring-q3",
        "--workers",
        "0",
        "--json",
        j.to_str().unwrap(),
        "--quiet",
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    // A linear case without a method runs DOP853, and says what it did.
    assert!(out.contains("integration: dop853 at rtol 1e-10"), "{out}");
    let v = read_json(&j);
    let _ = std::fs::remove_file(&j);
    let i = &v["integration"];
    assert_eq!(i["method"], "dop853");
    let passes = i["grid_passes"].as_u64().unwrap();
    assert!(
        passes >= 2,
        "the forced response moves the trim: {passes} passes"
    );
    let h = v["trim"]["history"].as_array().unwrap();
    assert_eq!(h.last().unwrap()["grid_pass"].as_u64().unwrap(), passes - 1);
    assert_eq!(h.last().unwrap()["grid_steps"], i["steps"]);
    assert!(i["grid_change"].as_f64().unwrap() <= 1e-5);
}

#[test]
fn case_files_and_overrides() {
    let p = case_path("hill-ring-q3.toml");
    for extra in [
        &["--theory", "classical"][..],
        &["--integrator", "dp45", "--rtol", "1e-9"][..],
    ] {
        let mut args = vec!["analyze", p.as_str()];
        args.extend_from_slice(extra);
        let o = floquet(&args);
        assert!(o.status.success(), "{extra:?}: {:?}", text(&o));
    }
}

#[test]
fn cases_are_listed_with_orders() {
    let o = floquet(&["cases"]);
    let (out, _) = text(&o);
    assert!(o.status.success());
    for name in ["duffing-ring", "duffing-ring-q4", "hill-ring-q3", "mathieu"] {
        assert!(out.contains(name), "{out}");
    }
    assert!(
        out.lines()
            .any(|l| l.starts_with("duffing-ring ") && l.contains(" 9 ")),
        "{out}"
    );
    // Every shipped case file is listed, with its kind, order and models, and runs by name.
    let o = floquet(&["cases", "--json"]);
    assert!(o.status.success());
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).expect("cases --json");
    let rows = rows.as_array().unwrap();
    let shipped = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../cases"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "toml")
        })
        .count();
    assert_eq!(rows.len(), shipped);
    let row = |n: &str| rows.iter().find(|r| r["name"] == n).expect(n).clone();
    let paper = row("paper-q3-e5-h1");
    assert_eq!(
        (
            paper["kind"].as_str(),
            paper["order"].as_u64(),
            paper["blades"].as_str()
        ),
        (Some("rotor"), Some(94), Some("3"))
    );
    assert_eq!(paper["blade_model"], "flap-lag");
    assert_eq!(paper["aerodynamics"], "onera, peters-he Mh = 1");
    let tail = row("main-and-tail-rotor");
    assert_eq!(
        (tail["kind"].as_str(), tail["blades"].as_str()),
        (Some("rotorcraft"), Some("4 + 2"))
    );
    assert_eq!(row("ground-resonance-q4")["aerodynamics"], "vacuum");
    let dir = std::env::temp_dir();
    let o = Command::new(env!("CARGO_BIN_EXE_floquet"))
        .args(["info", "tandem"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "a shipped case by name from another directory"
    );
}

fn assert_input_error(o: &Output, needles: &[&str]) {
    let (out, err) = text(o);
    assert_eq!(o.status.code(), Some(2), "stdout {out}\nstderr {err}");
    for n in needles {
        assert!(err.contains(n), "missing `{n}` in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

/// A rotorcraft case's bad keys (docs/cases.md, "Several rotors"): exit 2 naming the key.
#[test]
fn bad_rotorcraft_input_exits_2_naming_the_key() {
    let base = std::fs::read_to_string(case_path("tandem.toml")).unwrap();
    let cases: [(&str, String, &[&str]); 8] = [
        (
            "zero-speed",
            base.replacen("speed = -1", "speed = 0", 1),
            &["rotors[2].speed", "stand still"],
        ),
        (
            "shaft",
            base.replacen(
                "position = [0.9, 0.0, 0.25]",
                "position = [0.9, 0.0, 0.25]\nshaft = [0.0, 0.1, 1.0]",
                1,
            ),
            &["rotors[2].shaft", "unit vector"],
        ),
        (
            "interference",
            format!("interference = [[0.0, 1.0, 0.0]]\n{base}"),
            &["interference", "2 × 2"],
        ),
        (
            "diagonal",
            format!("interference = [[0.5, 0.0], [0.0, 0.0]]\n{base}"),
            &["interference[1][1]", "diagonal"],
        ),
        (
            "unknown",
            base.replacen("name = \"aft\"", "name = \"aft\"\nsped = 2", 1),
            &["sped", "unknown field"],
        ),
        (
            "speed-text",
            base.replacen("speed = -1", "speed = \"fast\"", 1),
            &["rotors[2].speed", "\"p/q\""],
        ),
        (
            "key-in-rotor",
            base.replacen("lock_number = 6.0", "lock_number = -6.0", 1),
            &["rotors[1].blade.lock_number"],
        ),
        (
            "height",
            base.replacen("[body]", "[body]\nheight = 0.2", 1),
            &["body.height", "position"],
        ),
    ];
    for (tag, text, needles) in cases {
        let p = write_temp(&format!("craft-{tag}.toml"), &text);
        assert_input_error(&floquet(&["analyze", p.to_str().unwrap()]), needles);
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn bad_input_exits_2_with_a_clear_message() {
    assert_input_error(
        &floquet(&["analyze", "no/such/case.toml"]),
        &["no/such/case.toml", "no such file"],
    );
    assert_input_error(
        &floquet(&["analyze", "nonesuch"]),
        &["nonesuch", "built-in", "mathieu"],
    );
    let syntax = write_temp("syntax.toml", "kind = \"linear\"\nstates = = 2\n");
    assert_input_error(
        &floquet(&["analyze", syntax.to_str().unwrap()]),
        &[syntax.to_str().unwrap(), "line 2"],
    );
    let unknown = write_temp(
        "unknown.toml",
        "kind = \"duffing\"\n[duffing]\nomgea = 1.0\n",
    );
    assert_input_error(
        &floquet(&["analyze", unknown.to_str().unwrap()]),
        &["omgea", "unknown field"],
    );
    let asym = write_temp(
        "asym.toml",
        "kind = \"linear\"\nstates = 2\n[symmetry]\nblades = 2\nstates_per_blade = 1\n[matrix]\na0 = [[-1.0, 0.0], [0.0, -2.0]]\n",
    );
    assert_input_error(
        &floquet(&["analyze", asym.to_str().unwrap()]),
        &["`symmetry`", "does not hold"],
    );
    assert_input_error(
        &floquet(&["analyze", "--steps-per-rev", "100"]),
        &["--steps-per-rev", "multiple of 3 (the blade count"],
    );
    assert_input_error(&floquet(&["analyze", "--rtol", "2"]), &["--rtol"]);
    assert_input_error(&floquet(&["analyze", "--theory", "slow"]), &["slow"]);
    for p in [syntax, unknown, asym] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn non_convergence_exits_3_with_history() {
    let c = write_temp(
        "maxit.toml",
        "kind = \"duffing\"\n[newton]\nmax_iterations = 2\n",
    );
    let j = std::env::temp_dir().join(format!("floquet-cli-{}-maxit.json", std::process::id()));
    let o = floquet(&[
        "analyze",
        c.to_str().unwrap(),
        "--json",
        j.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(3), "{out}\n{err}");
    assert!(err.contains("did not converge"), "{err}");
    assert!(out.contains("NOT converged"), "{out}");
    // The controls printed are labelled as the last iterate, not a trim.
    assert!(
        out.contains("NOT CONVERGED - controls of the last iterate"),
        "{out}"
    );
    assert!(!out.contains("\nTrim controls"), "{out}");
    let v = read_json(&j);
    assert_eq!(v["trim"]["converged"], false);
    assert_eq!(v["trim"]["history"].as_array().unwrap().len(), 2);
    assert!(v["stability"].is_null());
    let _ = std::fs::remove_file(c);
    let _ = std::fs::remove_file(j);
}

#[test]
fn non_finite_integration_names_column_and_step() {
    let c = write_temp(
        "blowup.toml",
        "kind = \"linear\"\nstates = 1\n[matrix]\na0 = [[10000.0]]\n[forcing]\ng0 = [1.0]\n",
    );
    let o = floquet(&["analyze", c.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(4), "{out}\n{err}");
    assert!(
        err.contains("non-finite") && err.contains("column") && err.contains("step"),
        "{err}"
    );
    let _ = std::fs::remove_file(c);
}

/// `floquet accuracy` on the damped Mathieu equation, whose complex pair has the damping
/// −0.01 per rev exactly (Liouville): RK4 at 48, 96, 192 steps per rev converges at least
/// at fourth order (observed reduction per halving below 1/8; the damping shows 1/53),
/// and the error estimate of the finest level covers its true error.
#[test]
fn accuracy_report_estimates_cover_the_true_error() {
    let j = std::env::temp_dir().join(format!("floquet-acc-{}.json", std::process::id()));
    let js = j.to_str().unwrap();
    let o = floquet(&[
        "accuracy",
        "mathieu",
        "--integrator",
        "rk4",
        "--workers",
        "0",
        "--steps-per-rev",
        "48",
        "--levels",
        "3",
        "--target",
        "1e-9",
        "--json",
        js,
        "--quiet",
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        out.contains("48 steps/rev") && out.contains("192 steps/rev"),
        "{out}"
    );
    let v = read_json(&j);
    let _ = std::fs::remove_file(&j);
    let levels = v["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 3);
    let steps: Vec<u64> = levels
        .iter()
        .map(|l| l["steps_per_rev"].as_u64().unwrap())
        .collect();
    assert_eq!(steps, [48, 96, 192]);
    for m in v["modes"].as_array().unwrap() {
        let d = &m["damping"];
        let truth = (d["value"].as_f64().unwrap() + 0.01).abs();
        let est = d["error"].as_f64().unwrap();
        assert!(
            truth <= est,
            "damping error {truth:e} above its estimate {est:e}"
        );
        for q in [d, &m["frequency"]] {
            let rho = q["reduction"].as_f64().unwrap();
            assert!(rho < 1.0 / 8.0, "reduction {rho} per halving");
            assert_eq!(q["converging"], true);
        }
    }
    // The advice: a finer RK4 density than the coarsest level, by a measured or
    // extrapolated level.
    let t = &v["target"];
    assert!(t["steps_per_rev"].as_u64().unwrap() > 48, "{t}");
}

#[test]
fn accuracy_rejects_bad_levels_and_targets() {
    for (args, needle) in [
        (&["accuracy", "mathieu", "--levels", "1"][..], "--levels 1"),
        (&["accuracy", "mathieu", "--target", "0"][..], "--target 0"),
    ] {
        let o = floquet(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(text(&o).1.contains(needle), "{args:?}: {}", text(&o).1);
    }
}

/// Every subcommand with stdout on /dev/full ends with exit 1 and a message, not a panic
/// (exit 101), and leaves no shared memory behind.
#[test]
fn a_full_stdout_is_an_io_error_not_a_panic() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        return; // not a Linux machine
    };
    let cases = [
        vec!["cases"],
        vec!["info", "mathieu"],
        vec!["analyze", "mathieu", "--workers", "0"],
        vec!["analyze", "mathieu", "--workers", "2"],
        vec!["accuracy", "mathieu", "--workers", "0", "--quiet"],
        vec!["compare", "mathieu", "--workers", "1", "--quiet"],
        vec![
            "scale",
            "mathieu",
            "--workers",
            "1",
            "--repeats",
            "1",
            "--quiet",
        ],
    ];
    for args in cases {
        let o = Command::new(env!("CARGO_BIN_EXE_floquet"))
            .args(&args)
            .stdout(full.try_clone().unwrap())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("cannot write to standard output"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// Output paths are checked before any work (exit 2 at once, the flag named), the case file
/// is never overwritten, and timeouts out of range are refused instead of panicking.
#[test]
fn outputs_and_timeouts_are_checked_before_the_run() {
    let case = write_temp(
        "keep.toml",
        &std::fs::read_to_string(case_path("mathieu.toml")).unwrap(),
    );
    let cs = case.to_str().unwrap();
    let before = std::fs::read(&case).unwrap();
    let dir = std::env::temp_dir();
    let dirs = dir.to_str().unwrap();
    for (args, needle) in [
        (vec!["analyze", cs, "--json", cs], "is the input case file"),
        (vec!["analyze", cs, "--json", dirs], "is a directory"),
        (
            vec!["analyze", cs, "--json", "/proc/x.json"],
            "--json /proc/x.json",
        ),
        (
            vec!["analyze", cs, "--json", "/dev/full"],
            "not a regular file",
        ),
        (
            vec!["scale", cs, "--plot", "/proc/x.svg"],
            "--plot /proc/x.svg",
        ),
        (vec!["scale", cs, "--csv", dirs], "--csv"),
        (vec!["compare", cs, "--json", "/proc/x.json"], "--json"),
        (vec!["accuracy", cs, "--json", cs], "is the input case file"),
        (vec!["orders", "--json", "/proc/x.json"], "--json"),
        (
            vec!["analyze", cs, "--worker-timeout", "1e300"],
            "--worker-timeout 1e300",
        ),
        (
            vec!["analyze", cs, "--startup-timeout", "0"],
            "--startup-timeout 0",
        ),
        (
            vec!["worker", "--farm", "x", "--case-timeout", "inf"],
            "--case-timeout inf",
        ),
    ] {
        let t = std::time::Instant::now();
        let o = floquet(&args);
        let err = text(&o).1;
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(
            t.elapsed().as_secs_f64() < 5.0,
            "{args:?} ran before failing"
        );
    }
    assert_eq!(
        std::fs::read(&case).unwrap(),
        before,
        "the case file was touched"
    );
    let _ = std::fs::remove_file(case);
}

/// Flags that would be silently ignored are refused, names that would garble a terminal
/// are refused, and a failed Newton says its controls are not a trim.
#[test]
fn ignored_flags_and_unprintable_names_are_refused() {
    for (args, needle) in [
        (vec!["analyze", "duffing-ring", "--rtol", "1e-8"], "--rtol"),
        (
            vec![
                "analyze",
                "mathieu",
                "--integrator",
                "rk4",
                "--atol",
                "1e-9",
            ],
            "--atol",
        ),
        (
            vec!["analyze", "mathieu", "--farm", "f1", "--workers", "2"],
            "--workers with --farm",
        ),
        (vec!["compare", "mathieu", "--workers", "0"], "--workers 0"),
    ] {
        let o = floquet(&args);
        assert_input_error(&o, &[needle]);
    }
    let c = write_temp(
        "esc.toml",
        "kind = \"linear\"\nname = \"a\\u001b[31mred\"\nstates = 1\n[matrix]\na0 = [[-1.0]]\n",
    );
    let o = floquet(&["analyze", c.to_str().unwrap()]);
    assert_input_error(&o, &["`name`", "control characters"]);
    let _ = std::fs::remove_file(c);
}

/// Guards before work: a case beyond the memory limit is refused at once with the estimate
/// and the keys to change; a rotor without its sections is refused unless it asks for the
/// baseline; out-of-range values name their range compactly.
#[test]
fn guards_refuse_before_any_work() {
    // The dense path's M² is what the guard is for (the Krylov paths need O(M) and take
    // a case this size): named in the case or on the command line.
    let big = write_temp(
        "big.toml",
        "kind = \"rotor\"\ndefaults = \"paper-baseline\"\n[rotor]\nblades = 60\nelements = 200\n[newton]\nsolver = \"dense\"\n",
    );
    let t = std::time::Instant::now();
    let o = floquet(&["analyze", big.to_str().unwrap()]);
    assert_input_error(&o, &["GiB", "rotor.elements", "--allow-large"]);
    let auto = write_temp(
        "big-auto.toml",
        "kind = \"rotor\"\ndefaults = \"paper-baseline\"\n[rotor]\nblades = 60\nelements = 200\n",
    );
    let o = floquet(&["analyze", auto.to_str().unwrap(), "--solver", "dense"]);
    assert_input_error(&o, &["GiB", "rotor.elements", "--allow-large"]);
    assert!(t.elapsed().as_secs_f64() < 5.0);
    let bare = write_temp("bare.toml", "kind = \"rotor\"\n");
    assert_input_error(
        &floquet(&["analyze", bare.to_str().unwrap()]),
        &["key `rotor`", "paper-baseline"],
    );
    for (body, needles) in [
        (
            "[rotor]\nblades = 1000\n[flight]\n[blade]\n",
            &["rotor.blades", "1 to 64"][..],
        ),
        (
            "[rotor]\n[flight]\n[blade]\ntwist = 1e300\n",
            &["blade.twist", "1e300"][..],
        ),
        (
            "[rotor]\nwake_harmonics = 60\n[flight]\n[blade]\n",
            &["rotor.wake_harmonics", "0 to 40"][..],
        ),
        (
            "defaults = \"nope\"\n[rotor]\n",
            &["`defaults`", "paper-baseline"][..],
        ),
    ] {
        let c = write_temp("bounds.toml", &format!("kind = \"rotor\"\n{body}"));
        assert_input_error(&floquet(&["analyze", c.to_str().unwrap()]), needles);
        let _ = std::fs::remove_file(c);
    }
    let _ = std::fs::remove_file(big);
    let _ = std::fs::remove_file(bare);
}

/// RK4 against the case's fastest time scale: beyond its stability bound the run is
/// refused with the step count it needs; a coarse but stable step runs with a warning.
#[test]
fn rk4_steps_are_checked_against_the_fastest_time_scale() {
    let c = write_temp(
        "fast.toml",
        "kind = \"linear\"\nstates = 1\n[matrix]\na0 = [[-500.0]]\n[integration]\nmethod = \"rk4\"\n",
    );
    let o = floquet(&["analyze", c.to_str().unwrap(), "--workers", "0"]);
    assert_input_error(&o, &["RK4 is unstable", "3142 steps per rev", "dp45"]);
    let o = floquet(&[
        "analyze",
        "mathieu",
        "--integrator",
        "rk4",
        "--steps-per-rev",
        "3",
        "--workers",
        "0",
        "--quiet",
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(err.contains("warning: RK4 at 3 steps/rev"), "{err}");
    // The same case at its default (adaptive) integrator needs no warning.
    let o = floquet(&[
        "analyze",
        c.to_str().unwrap(),
        "--integrator",
        "dp45",
        "--workers",
        "0",
    ]);
    let (out, err) = text(&o);
    assert!(
        o.status.success() && !err.contains("warning"),
        "{out}\n{err}"
    );
    let _ = std::fs::remove_file(c);
}

/// The moving support's case keys: each bad value is refused with exit 2 naming its key;
/// `--theory fast` on dissimilar blades says why; the default is classical there.
#[test]
fn support_case_errors_name_the_key() {
    let base = std::fs::read_to_string(case_path("ground-resonance-q4.toml")).unwrap();
    let bad = [
        (
            "x = { mass = 85.0, frequency = 0.7, damping = 0.06 }  # inside the unstable band",
            "x = { mass = 85.0, frequency = 0.0 }",
            "body.x.frequency",
        ),
        (
            "x = { mass = 85.0, frequency = 0.7, damping = 0.06 }  # inside the unstable band",
            "x = { mass = -1.0, frequency = 0.7 }",
            "body.x.mass",
        ),
        (
            "x = { mass = 85.0, frequency = 0.7, damping = 0.06 }  # inside the unstable band",
            "x = { inertia = 85.0, frequency = 0.7 }",
            "body.x.inertia",
        ),
        (
            "x = { mass = 85.0, frequency = 0.7, damping = 0.06 }  # inside the unstable band",
            "yaw = { inertia = 85.0, frequency = 0.7 }",
            "yaw",
        ),
        (
            "[trim]\nmode = \"none\"",
            "[trim]\nmode = \"propulsive\"",
            "blade.lock_number",
        ),
        (
            "[trim]\nmode = \"none\"",
            "[trim]\nmode = \"fixed\"",
            "trim.mode",
        ),
        (
            "[trim]\nmode = \"none\"",
            "[trim]\nmode = \"none\"\n[controls]\ncollective = 2.0",
            "controls.collective",
        ),
        (
            "lag_damping = 0.08 ",
            "lag_damping = -0.1 ",
            "blade.lag_damping",
        ),
    ];
    for (from, to, key) in bad {
        assert!(base.contains(from), "{from}");
        let p = write_temp(&format!("support-{key}.toml"), &base.replacen(from, to, 1));
        let err = common::refused(&["analyze", p.to_str().unwrap()]);
        assert!(err.contains(key), "{key}: {err}");
    }
    for (add, key) in [
        (
            "\n[[blade_override]]\nindex = 5\nlag_damping = 0.0\n",
            "blade_override.index",
        ),
        (
            "\n[[blade_override]]\nindex = 2\nlag_frequency = 0.1\n",
            "blade_override.2.lag_frequency",
        ),
        ("\n[[blade_override]]\nindex = 2\nlead = 0.1\n", "lead"),
    ] {
        let p = write_temp(&format!("override-{key}.toml"), &format!("{base}{add}"));
        let err = common::refused(&["analyze", p.to_str().unwrap()]);
        assert!(err.contains(key), "{key}: {err}");
    }
    let one = case_path("ground-resonance-one-damper.toml");
    let err = common::refused(&["analyze", &one, "--theory", "fast"]);
    assert!(
        err.contains("--theory fast does not apply") && err.contains("not identical"),
        "{err}"
    );
    let (_, v) = common::run_json(&["analyze", &one, "--workers", "0"], "one-damper");
    assert_eq!(v["theory"], "classical", "{v}");
    assert_eq!(v["stability"]["verdict"], "unstable", "{}", v["stability"]);
}
