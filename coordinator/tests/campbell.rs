//! `floquet campbell`, black-box: the spring law against its closed form, the ground
//! resonance band against a sweep of the support frequency mapped to speed, the outputs
//! and the refusals.

mod common;
use common::{refused, run_json, temp, write_temp};

/// A flapping blade with a root spring and a hinge offset, in vacuum at fixed controls:
/// β″ + (1 + ε_S + k_β) β = 0, so ν² = 1 + ε_S + k_β with k_β = K_β/(I_b Ω²).
const SPRUNG_FLAP: &str = r#"
kind = "rotor"
name = "sprung-flap"
[rotor]
blades = 3
elements = 1
blade_model = "flap"
aerodynamics = "qs-linear"
inflow = "frozen"
frozen_inflow = 0.0
hinge_offset = 0.05
[flight]
advance_ratio = 0.0
[blade]
lock_number = 0.0
flap_frequency = 1.12
[trim]
mode = "none"
"#;

#[test]
fn the_rotating_flap_frequency_follows_the_spring_law() {
    let f = write_temp("campbell-flap.toml", SPRUNG_FLAP);
    let (_, v) = run_json(
        &[
            "campbell",
            f.to_str().unwrap(),
            "--speed",
            "0.5:2.0:0.25",
            "--reference-speed=1.25",
            "--workers",
            "0",
        ],
        "campbell-flap",
    );
    let eps = 1.5 * 0.05 / 0.95;
    // The case holds at speed 1.25: K_β/(I_b Ω_ref²) = (1.12² − 1 − ε_S)·1.25².
    let k_ref = (1.12f64.powi(2) - 1.0 - eps) * 1.25f64.powi(2);
    assert_eq!(v["parameter"]["key"], "speed");
    assert_eq!(v["parameter"]["reference_speed"], 1.25);
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 7);
    for p in points {
        let s = p["value"].as_f64().unwrap();
        let nu = (1.0 + eps + k_ref / (s * s)).sqrt();
        let modes = p["modes"].as_array().unwrap();
        assert_eq!(modes.len(), 3, "three blades, one flap mode each");
        for m in modes {
            let r = m["frame_frequency"]["rotating"].as_f64().unwrap();
            assert!(
                (r - nu).abs() < 1e-8,
                "speed {s}: ν = {r}, closed form {nu}"
            );
            let rr = m["frequency_reference"]["rotating"].as_f64().unwrap();
            assert!((rr - nu * s).abs() < 1e-8, "in reference units");
            let nr = m["frequency_reference"]["nonrotating"].as_f64().unwrap();
            let p_index = nr / s - r;
            assert!((p_index - p_index.round()).abs() < 1e-9);
        }
    }
}

/// Ground resonance with nothing but the support's frequency depending on the speed:
/// articulated blades (no springs), no dampers on the blades, in vacuum, one support
/// degree of freedom. At speed s the rotor is then exactly the case with
/// body.x.frequency = f_x/s, so the Campbell diagram's points are a sweep's mapped
/// (without blade dampers the regressive lag mode is unstable at every speed).
const SUPPORT_ONLY: &str = r#"
kind = "rotor"
name = "support-only"
[rotor]
blades = 4
elements = 1
blade_model = "flap-lag"
aerodynamics = "qs-linear"
inflow = "frozen"
frozen_inflow = 0.0
hinge_offset = 0.05
[flight]
advance_ratio = 0.0
[blade]
lock_number = 0.0
flap_frequency = FLAP
lag_frequency = LAG
[trim]
mode = "none"
[body]
x = { mass = 20.0, frequency = 0.7, damping = 0.1 }
"#;

/// SUPPORT_ONLY with its articulated frequencies: ε_S = 0.075/0.95, P_β = √(1 + ε_S),
/// ω_ζ = √ε_S (no springs).
fn support_only() -> String {
    let eps: f64 = 1.5 * 0.05 / 0.95;
    SUPPORT_ONLY
        .replace("FLAP", &format!("{:?}", (1.0 + eps).sqrt()))
        .replace("LAG", &format!("{:?}", eps.sqrt()))
}

/// `floquet campbell FILE --speed S1,S2,... --workers 0 --json`.
fn campbell_at(file: &std::path::Path, speeds: &[f64], tag: &str) -> serde_json::Value {
    let list: Vec<String> = speeds.iter().map(|s| format!("{s}")).collect();
    let args = [
        "campbell",
        file.to_str().unwrap(),
        "--speed",
        &list.join(","),
        "--workers",
        "0",
    ];
    run_json(&args, tag).1
}

/// The largest damping among a point's (or an analysis's) modes.
fn least_damped(modes: &serde_json::Value) -> f64 {
    modes
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["damping"].as_f64().unwrap())
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn the_diagram_is_the_support_sweep_mapped_to_speed() {
    let f = write_temp("campbell-gr.toml", &support_only());
    let speeds: Vec<f64> = (0..13).map(|k| 0.8 + 0.05 * k as f64).collect();
    let c = campbell_at(&f, &speeds, "campbell-gr");
    let freqs: Vec<String> = speeds.iter().map(|s| format!("{}", 0.7 / s)).collect();
    let (_, w) = run_json(
        &[
            "sweep",
            f.to_str().unwrap(),
            "--set",
            &format!("body.x.frequency={}", freqs.join(",")),
            "--workers",
            "0",
        ],
        "campbell-gr-sweep",
    );
    let cp = c["points"].as_array().unwrap();
    let sp = w["points"].as_array().unwrap();
    for (a, b) in cp.iter().zip(sp) {
        let (da, db) = (least_damped(&a["modes"]), least_damped(&b["modes"]));
        assert!((da - db).abs() < 1e-9, "speed {}: {da} vs {db}", a["value"]);
    }
}

#[test]
fn the_ground_resonance_band_in_speed_is_the_case_with_its_keys_scaled() {
    // Now with lag dampers (η_ζ = C_ζ/(I_b Ω)): at speed s the rotor is the case with
    // body.x.frequency = f_x/s and blade.lag_damping = η_ζ/s; each point of the diagram is
    // that case, run on its own, and the diagram shows a band of instability (Coleman:
    // the regressive lag mode meets the support mode) with stable speeds on both sides.
    let case = |fx: f64, eta: f64| {
        support_only()
            .replace(
                "mass = 20.0, frequency = 0.7, damping = 0.1",
                &format!("mass = 85.0, frequency = {fx:?}, damping = 0.06"),
            )
            .replace("[trim]", &format!("lag_damping = {eta:?}\n[trim]"))
    };
    let f = write_temp("campbell-gr-damped.toml", &case(0.7, 0.08));
    // The band is 0.867 … 1.028 (seen).
    let speeds: Vec<f64> = (0..10).map(|k| 0.75 + 0.05 * k as f64).collect();
    let c = campbell_at(&f, &speeds, "campbell-gr-damped");
    let cp = c["points"].as_array().unwrap();
    let mut unstable = Vec::new();
    for (p, s) in cp.iter().zip(&speeds) {
        let one = write_temp("campbell-gr-one.toml", &case(0.7 / s, 0.08 / s));
        let (_, a) = run_json(
            &["analyze", one.to_str().unwrap(), "--workers", "0"],
            "campbell-gr-one",
        );
        let want = least_damped(&a["stability"]["modes"]);
        let got = least_damped(&p["modes"]);
        assert!((want - got).abs() < 1e-9, "speed {s}: {got} vs {want}");
        if got > 1e-6 {
            unstable.push(*s);
        }
    }
    assert!(
        !unstable.is_empty() && unstable[0] > speeds[0] && unstable[unstable.len() - 1] < speeds[9],
        "a band inside the range: {unstable:?}"
    );
    let band = c["tracks"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|t| t["unstable_between"].as_array().unwrap().clone())
        .collect::<Vec<_>>();
    assert_eq!(band.len(), 1, "{band:?}");
    let (lo, hi) = (band[0][0].as_f64().unwrap(), band[0][1].as_f64().unwrap());
    assert!(lo < unstable[0] && hi > unstable[unstable.len() - 1]);
}

#[test]
fn campbell_writes_its_plot_and_refuses_what_it_cannot_scale() {
    let svg = temp("campbell.svg");
    let csv = temp("campbell.csv");
    let (_, v) = run_json(
        &[
            "campbell",
            "ground-resonance-q4",
            "--speed",
            "0.8:1.2:0.1",
            "--plot",
            svg.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
            "--workers",
            "0",
        ],
        "campbell-plot",
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("Campbell diagram") && text.contains("1P") && text.contains("4P"));
    assert!(text.contains("lag regressive"));
    assert!(std::fs::read_to_string(&csv).unwrap().lines().count() > 5);
    let keys: Vec<&str> = v["parameter"]["scaled_keys"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k["key"].as_str().unwrap())
        .collect();
    for k in [
        "blade.lag_frequency",
        "blade.lag_damping",
        "body.x.frequency",
        "body.y.frequency",
    ] {
        assert!(keys.contains(&k), "{k} in {keys:?}");
    }
    let e = refused(&["campbell", "tandem", "--speed", "0.9,1.0"]);
    assert!(e.contains("rotorcraft"), "{e}");
    let e = refused(&["campbell", "mathieu", "--speed", "0.9,1.0"]);
    assert!(e.contains("no rotor speed"), "{e}");
    let e = refused(&["campbell", "hover-flap", "--speed", "0:1:0.5"]);
    assert!(e.contains("positive"), "{e}");
    let e = refused(&["campbell", "hover-flap", "--speed", "a:b"]);
    assert!(e.contains("--speed"), "{e}");
    let e = refused(&[
        "campbell",
        "hover-flap",
        "--speed",
        "1",
        "--reference-speed=-1",
    ]);
    assert!(e.contains("--reference-speed"), "{e}");
}
