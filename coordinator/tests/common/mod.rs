//! What the black-box test files share: running the real binary and reading its output.
// Each test file is its own crate and uses a part of this.
#![allow(dead_code)]

use std::process::{Command, Output};

pub fn floquet(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_floquet"))
        .args(args)
        .output()
        .expect("run floquet")
}

pub fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

pub fn case_path(name: &str) -> String {
    format!("{}/../cases/{name}", env!("CARGO_MANIFEST_DIR"))
}

pub fn temp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("floquet-test-{}-{name}", std::process::id()))
}

/// A temporary file named after `name` holding `contents`.
pub fn write_temp(name: &str, contents: &str) -> std::path::PathBuf {
    let p = temp(name);
    std::fs::write(&p, contents).unwrap();
    p
}

/// Runs `floquet ARGS`, requires exit 2 (bad input), and returns its stderr.
pub fn refused(args: &[&str]) -> String {
    let o = floquet(args);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {out}\n{err}");
    err
}

pub fn read_json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Runs `floquet ARGS --json TMP --quiet`, requires success, and returns the output and
/// the JSON written (`tag` names the temporary file).
pub fn run_json(args: &[&str], tag: &str) -> (Output, serde_json::Value) {
    let j = temp(&format!("{tag}.json"));
    let js = j.to_str().unwrap().to_string();
    let mut a = args.to_vec();
    a.extend_from_slice(&["--json", &js, "--quiet"]);
    let o = floquet(&a);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = read_json(&j);
    let _ = std::fs::remove_file(j);
    (o, v)
}

/// A linear case big enough to run a few seconds at the given step density (RK4, so
/// `--steps-per-rev` fixes its work), with finite-difference Jacobians: 2M
/// central-difference columns for stability, where the exact ones would do half the work
/// and can finish before a fault test's signal lands.
pub fn slow_case() -> std::path::PathBuf {
    let n = 40;
    let mut rows = Vec::new();
    for i in 0..n {
        let r: Vec<String> = (0..n)
            .map(|j| {
                let v = if i == j {
                    -0.5
                } else {
                    0.02 * (((i * 7 + j * 3) % 5) as f64 - 2.0)
                };
                format!("{v:?}")
            })
            .collect();
        rows.push(format!("[{}]", r.join(", ")));
    }
    let g: Vec<String> = (0..n)
        .map(|i| format!("{:?}", 0.01 * (i % 3) as f64))
        .collect();
    let text = format!(
        "kind = \"linear\"\nname = \"slow\"\nstates = {n}\n[matrix]\na0 = [{}]\n[[matrix.harmonic]]\nk = 1\ncos = [{}]\n[forcing]\ng0 = [{}]\n[integration]\nmethod = \"rk4\"\n[newton]\nderivatives = \"finite-difference\"\n",
        rows.join(", "),
        rows.join(", "),
        g.join(", ")
    );
    let p = temp("slow.toml");
    std::fs::write(&p, text).unwrap();
    p
}
