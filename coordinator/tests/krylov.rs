//! The Krylov paths from the command line, black-box: `--solver krylov --modes K` against
//! the dense run of the same case (trim, the K least-damped multipliers, the guarantee),
//! the same bits for 0 and 2 workers, and the refusals.

mod common;
use common::{case_path, refused, run_json};

fn eigenvalues(v: &serde_json::Value) -> Vec<(f64, f64)> {
    v["stability"]["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            (
                m["eigenvalue"][0].as_f64().unwrap(),
                m["eigenvalue"][1].as_f64().unwrap(),
            )
        })
        .collect()
}

fn unknowns(v: &serde_json::Value) -> Vec<f64> {
    let t = &v["trim"];
    t["initial_state"]
        .as_array()
        .unwrap()
        .iter()
        .chain(t["controls"].as_array().unwrap())
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn krylov_trim_and_modes_match_the_dense_run() {
    let case = "paper-q3-e5-h1";
    let (_, dense) = run_json(&["analyze", case, "--workers", "0"], "kr-dense");
    let (_, kr) = run_json(
        &[
            "analyze",
            case,
            "--workers",
            "0",
            "--solver",
            "krylov",
            "--modes",
            "12",
        ],
        "kr-krylov",
    );
    assert_eq!(dense["newton"]["solver"], "dense");
    assert_eq!(dense["stability"]["method"], "dense");
    assert!(dense["stability"]["bound"].is_null());
    assert_eq!(kr["newton"]["solver"], "krylov");
    assert_eq!(kr["stability"]["method"], "krylov");
    assert!(kr["trim"]["jacobian_condition"].is_null());
    let (sd, sk) = (unknowns(&dense), unknowns(&kr));
    let trim_diff = sd
        .iter()
        .zip(&sk)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(trim_diff < 1e-9, "trim differs by {trim_diff:e}");
    let dz = eigenvalues(&dense);
    let kz = eigenvalues(&kr);
    assert!(kz.len() >= 12 && kz.len() < dz.len());
    let near = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
    for z in &kz {
        let d = dz
            .iter()
            .map(|w| near(*z, *w))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d < 1e-8,
            "Krylov multiplier {z:?} off the dense ones by {d:e}"
        );
    }
    // The guarantee: every dense eigenvalue not listed lies within the bound.
    let bound = kr["stability"]["bound"].as_f64().expect("a bound");
    for w in &dz {
        if kz.iter().all(|z| near(*z, *w) > 1e-8) {
            assert!(
                w.0.hypot(w.1) <= bound,
                "{w:?} outside the set above {bound}"
            );
        }
    }
    assert!(kr["stability"]["modes"]
        .as_array()
        .unwrap()
        .iter()
        .all(|m| m["converged"] == true));
}

#[test]
fn the_krylov_paths_give_the_same_bits_with_workers() {
    let args = |w: &'static str| {
        vec![
            "analyze",
            "hover-flap",
            "--workers",
            w,
            "--solver",
            "krylov",
            "--modes",
            "4",
        ]
    };
    let (_, a) = run_json(&args("0"), "kr-w0");
    let (_, b) = run_json(&args("2"), "kr-w2");
    assert_eq!(a["trim"], b["trim"]);
    assert_eq!(a["stability"]["modes"], b["stability"]["modes"]);
    assert_eq!(a["stability"]["bound"], b["stability"]["bound"]);
}

#[test]
fn bad_krylov_options_are_refused() {
    let e = refused(&["analyze", "hover-flap", "--modes", "0"]);
    assert!(e.contains("--modes") && e.contains("from 1"), "{e}");
    let e = refused(&["analyze", "hover-flap", "--solver", "gauss"]);
    assert!(e.contains("--solver"), "{e}");
    let e = refused(&[
        "analyze",
        "hover-flap",
        "--modes",
        "4",
        "--export",
        "/tmp/floquet-kr-export",
    ]);
    assert!(e.contains("--export") && e.contains("dense"), "{e}");
}

/// A dense eigenanalysis of minutes is announced before the run starts (the check runs
/// before the workers are counted, so an impossible `--workers` stops it right after),
/// and not when the modes are by Krylov-Schur or the order is small.
#[test]
fn a_dense_eigenanalysis_of_minutes_is_announced_before_it_starts() {
    let big = case_path("elastic-q4-e85-h19.toml");
    let warned = |args: &[&str]| {
        let mut a = vec!["analyze"];
        a.extend_from_slice(args);
        a.extend_from_slice(&["--workers", "100000", "--quiet"]);
        refused(&a).contains("warning: the dense eigenanalysis")
    };
    assert!(warned(&[&big, "--modes", "all"]));
    assert!(!warned(&[&big, "--modes", "40"]));
    assert!(!warned(&[&big]));
    assert!(!warned(&["paper-q3-e5-h1", "--modes", "all"]));
}
