//! `floquet sweep` and the failed-trim diagnosis, black-box: a short sweep farmed to two
//! workers with every output, bad sweep input, and a case with no trim.

mod common;
use common::{case_path, floquet, read_json, run_json, temp, text};

/// The flap-only rotor with classical loads and frozen inflow: at μ = 0.4 it cannot
/// balance its drag (the example).
const NO_TRIM: &str = "kind = \"rotor\"\nname = \"no-trim\"\n[rotor]\nblades = 3\nelements = 6\nblade_model = \"flap\"\naerodynamics = \"classical\"\ninflow = \"frozen\"\n[flight]\nadvance_ratio = 0.4\nweight_coefficient = 0.00375\nflat_plate_area = 0.01\n[blade]\nlock_number = 5.0\nflap_frequency = 1.0\nsolidity = 0.05\nlift_slope = 6.28\nprofile_drag = 0.0079\n[integration]\nmethod = \"rk4\"\nsteps_per_rev = 360\n";

#[test]
fn a_short_sweep_with_two_workers_writes_every_output() {
    let (json, csv, svg) = (temp("s.json"), temp("s.csv"), temp("s.svg"));
    let case = case_path("flap-classical-mu03.toml");
    let o = floquet(&[
        "sweep",
        &case,
        "--set",
        "flight.advance_ratio=0.1:0.3:0.1",
        "--workers",
        "2",
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        out.contains("flight.advance_ratio") && out.contains("flap collective"),
        "{out}"
    );
    let v = read_json(&json);
    assert_eq!(v["parameter"]["key"], "flight.advance_ratio");
    assert_eq!(v["parameter"]["values"], serde_json::json!([0.1, 0.2, 0.3]));
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 3);
    for p in points {
        assert_eq!(p["converged"], true);
        assert!(p["controls"]["collective"].is_number());
        assert!(p["outputs"]["thrust_coefficient"].is_number());
        let modes = p["modes"].as_array().unwrap();
        assert_eq!(
            modes.len(),
            3,
            "one member of each conjugate pair: {modes:?}"
        );
        for m in modes {
            assert!(
                m["track"].is_number() && m["damping"].is_number() && m["multiplier"].is_array()
            );
        }
    }
    // Later points carry the MAC with the previous one; tracks keep their labels.
    assert!(points[1]["modes"][0]["mac"].as_f64().unwrap() > 0.99);
    let tracks = v["tracks"].as_array().unwrap();
    assert_eq!(tracks.len(), 3);
    for t in tracks {
        assert!(t["label"].as_str().unwrap().starts_with("flap "), "{t}");
        assert_eq!(t["unstable_between"], serde_json::json!([]));
    }
    let c = std::fs::read_to_string(&csv).unwrap();
    assert!(c.starts_with(
        "value,converged,track,track_label,label,damping,damping_tolerance,verdict,frequency,\
         rotating_frequency,nonrotating_frequency,frames_nominal"
    ));
    assert_eq!(c.lines().count(), 1 + 3 * 3);
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(s.contains("<svg") && s.contains("damping per rev") && s.contains("frequency per rev"));
    for p in [json, csv, svg] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn bad_sweep_input_exits_2_naming_it() {
    let case = case_path("flap-classical-mu03.toml");
    for (set, needle) in [
        ("flight.nonesuch=0:1:0.5", "nonesuch"),
        ("flight.advance_ratio=a:b:c", "expected a number"),
        ("flight.advance_ratio=0.3:0.1:0.1", "does not lead"),
        ("flight.advance_ratio=0:0.3:0", "STEP 0"),
        ("flight.advance_ratio=0.5:1.5:0.5", "flight.advance_ratio"),
        ("flight.advance_ratio", "KEY=START:STOP:STEP"),
        ("rotor.aerodynamics=1,2", "not a numeric key"),
        ("elastic.lag_stiffness=0.1,0.2", "[elastic]"),
        ("rotor.elements=5:6:0.5", "takes whole numbers, found 5.5"),
    ] {
        let o = floquet(&["sweep", &case, "--set", set, "--workers", "0"]);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{set}: {out}\n{err}");
        assert!(err.contains(needle), "{set}: missing `{needle}` in {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn no_trim_exits_3_with_a_diagnosis_and_a_sweep_recovers_after_it() {
    let case = temp("no-trim.toml");
    std::fs::write(&case, NO_TRIM).unwrap();
    let json = temp("nt.json");
    let o = floquet(&[
        "analyze",
        case.to_str().unwrap(),
        "--workers",
        "0",
        "--json",
        json.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(3), "{out}\n{err}");
    assert!(
        err.contains("propulsive_force") && err.contains("no trim near"),
        "{err}"
    );
    assert!(
        err.contains("flat_plate_area") && err.contains("free the inflow"),
        "{err}"
    );
    let v = read_json(&json);
    let d = &v["trim"]["diagnosis"];
    assert_eq!(d["kind"], "stagnated");
    assert_eq!(d["components"][0]["name"], "propulsive_force");
    assert!(d["smallest_singular_value"].as_f64().unwrap() > 0.0);
    // A sweep through the point: reported, and the next point trims again.
    let sj = temp("nts.json");
    let o = floquet(&[
        "sweep",
        case.to_str().unwrap(),
        "--set",
        "flight.advance_ratio=0.3,0.4,0.25",
        "--workers",
        "0",
        "--json",
        sj.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    // A failed point makes the sweep exit 3, after every output is written.
    assert_eq!(o.status.code(), Some(3), "{out}\n{err}");
    assert!(err.contains("1 of 3 points"), "{err}");
    assert!(out.contains("no trim"), "{out}");
    let v = read_json(&sj);
    let conv: Vec<bool> = v["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["converged"].as_bool().unwrap())
        .collect();
    assert_eq!(conv, vec![true, false, true]);
    assert!(v["points"][1]["error"]
        .as_str()
        .unwrap()
        .contains("propulsive_force"));
    for p in [case, json, sj] {
        let _ = std::fs::remove_file(p);
    }
}

/// `analyze --start` takes a previous report's trim: from the converged trim of the same
/// case one iteration suffices; a report of another case is refused naming the key.
#[test]
fn analyze_starts_from_a_previous_trim() {
    let json = temp("start.json");
    let case = case_path("paper-q3-e5-h1.toml");
    let o = floquet(&[
        "analyze",
        &case,
        "--workers",
        "0",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let o = floquet(&[
        "analyze",
        &case,
        "--workers",
        "0",
        "--start",
        json.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert!(out.contains("converged after 1 iterations"), "{out}\n{err}");
    let o = floquet(&["analyze", "mathieu", "--start", json.to_str().unwrap()]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("trim.initial_state") && err.contains("expected 2 values"),
        "{err}"
    );
    let _ = std::fs::remove_file(json);
}

/// A two-rotor case: `info --json` and `analyze --json` carry T_c, ΔT, K and the rotors,
/// and every mode names its rotor.
#[test]
fn a_two_rotor_case_reports_its_symmetry() {
    let case = case_path("main-and-tail.toml");
    let o = floquet(&["info", &case, "--json"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let s = &v["symmetry"];
    assert_eq!(s["period_revs"], "1");
    assert_eq!(s["fast_interval_revs"], "1/2");
    assert_eq!(s["order"], 2);
    assert_eq!(s["rotors"][1]["speed"], "5");
    assert_eq!(s["rotors"][1]["shift"], 5);
    assert_eq!(s["rotors"][1]["states"], serde_json::json!([4, 6]));
    let (_, v) = run_json(&["analyze", &case, "--workers", "0"], "two-rotors");
    assert_eq!(v["symmetry"]["order"], 2);
    let modes = v["stability"]["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 6);
    // Rotor 1's blades are damped at −0.1, rotor 2's at −0.2 (uncoupled): each mode says so.
    for m in modes {
        let d = m["damping"].as_f64().unwrap();
        let r = m["rotor"].as_u64().unwrap();
        assert!((d - if r == 1 { -0.1 } else { -0.2 }).abs() < 1e-9, "{m}");
        assert!(m["label"]
            .as_str()
            .unwrap()
            .starts_with(&format!("rotor {r}")));
    }
}

/// `orders --elastic` takes three mode counts; anything else exits 2 naming the flag.
#[test]
fn orders_elastic_takes_three_mode_counts() {
    let o = floquet(&[
        "orders",
        "--elastic",
        "2,2",
        "--elements",
        "5",
        "--harmonics",
        "1",
    ]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--elastic") && err.contains("FLAP,LAG,TORSION"),
        "{err}"
    );
}

/// The README's ground-resonance sweeps: the regressive lag mode's damping crosses zero
/// where the README says (0.673 and 0.804 per rev with every damper, 0.651 and 0.810 with
/// blade 1's off), and the inoperative damper widens the band.
#[test]
fn the_ground_resonance_band_is_where_the_readme_says() {
    let band = |name: &str| -> Vec<f64> {
        let (_, v) = run_json(
            &[
                "sweep",
                &case_path(name),
                "--set",
                "body.x.frequency=0.5:0.95:0.025",
                "--workers",
                "0",
            ],
            name,
        );
        let tracks = v["tracks"].as_array().unwrap();
        let crossing: Vec<&serde_json::Value> = tracks
            .iter()
            .filter(|t| !t["crossings"].as_array().unwrap().is_empty())
            .collect();
        assert_eq!(crossing.len(), 1, "{name}: {tracks:?}");
        assert!(
            crossing[0]["label"]
                .as_str()
                .unwrap()
                .starts_with("lag regressive"),
            "{name}: {}",
            crossing[0]["label"]
        );
        crossing[0]["crossings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_f64().unwrap())
            .collect()
    };
    let all = band("ground-resonance-q4.toml");
    let one = band("ground-resonance-one-damper.toml");
    for (got, want) in [(&all, [0.673, 0.804]), (&one, [0.651, 0.810])] {
        assert_eq!(got.len(), 2, "{got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 5e-4, "crossings {got:?}, README {want:?}");
        }
    }
    assert!(
        one[0] < all[0] && one[1] > all[1],
        "{one:?} does not contain {all:?}"
    );
}
