//! The benchmark commands run once on small cases with 2 workers; only the consistency of
//! their numbers is checked (S_p = t_1/t_p, E_p = S_p/p ≤ 1.05, the fit reproduces the
//! points, ratios positive), never that the machine was fast.

mod common;

fn floquet(args: &[&str]) -> serde_json::Value {
    common::run_json(args, &format!("scaling-{}", args[0])).1
}

#[test]
fn scale_numbers_are_consistent() {
    let v = floquet(&[
        "scale",
        "hill-ring-q3",
        "--workers",
        "1,2",
        "--repeats",
        "2",
        "--steps-per-rev",
        "3600",
    ]);
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    let t1 = pts[0]["t_p"].as_f64().unwrap();
    assert_eq!(pts[0]["workers"], 1);
    for p in pts {
        let w = p["workers"].as_f64().unwrap();
        let (tp, s, e) = (
            p["t_p"].as_f64().unwrap(),
            p["speedup"].as_f64().unwrap(),
            p["efficiency"].as_f64().unwrap(),
        );
        assert!((s - t1 / tp).abs() < 1e-12 * s);
        assert!((e - s / w).abs() < 1e-12);
        assert!(e <= 1.05, "efficiency {e}");
        assert!(p["t_min"].as_f64().unwrap() <= tp && tp <= p["t_max"].as_f64().unwrap());
        if w > 1.0 {
            // Eq. (43) inverts Eq. (42).
            let f = p["serial_fraction"].as_f64().unwrap();
            assert!((1.0 / (f + (1.0 - f) / w) - s).abs() < 1e-9);
        } else {
            assert!(p["serial_fraction"].is_null());
        }
    }
    let fit = &v["fit"];
    let (a, b, rms) = (
        fit["t1s"].as_f64().unwrap(),
        fit["t1p"].as_f64().unwrap(),
        fit["residual_rms"].as_f64().unwrap(),
    );
    for p in pts {
        let w = p["workers"].as_f64().unwrap();
        assert!((p["t_p"].as_f64().unwrap() - (a + b / w)).abs() <= 2.0 * rms + 1e-12);
    }
    assert!((fit["serial_fraction"].as_f64().unwrap() - a / (a + b)).abs() < 1e-12);
    assert!(v["cores"].as_u64().unwrap() >= 1);
    assert_eq!(v["facts"]["order"], 7);
}

#[test]
fn compare_has_the_four_analyses() {
    let v = floquet(&["compare", "duffing-ring", "--workers", "2"]);
    let a = v["analyses"].as_array().unwrap();
    assert_eq!(a.len(), 4);
    let names: Vec<&str> = a.iter().map(|x| x["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "sequential classical",
            "sequential fast",
            "parallel classical",
            "parallel fast"
        ]
    );
    for x in a {
        assert!(x["wall_s"].as_f64().unwrap() > 0.0);
        assert!(x["iterations"].as_u64().unwrap() >= 1);
        assert!(x["jacobian_condition"].as_f64().unwrap() >= 1.0);
        assert!(x["mode_condition"].as_f64().unwrap() >= 1.0 - 1e-12);
        assert!(x["mode_residual"].as_f64().unwrap() < 1e-10);
    }
    // The same numerics whoever integrates: sequential and parallel agree on the figures.
    assert_eq!(a[0]["jacobian_condition"], a[2]["jacobian_condition"]);
    assert_eq!(a[1]["jacobian_condition"], a[3]["jacobian_condition"]);
    for k in [
        "classical_over_fast_sequential",
        "classical_over_fast_parallel",
        "sequential_over_parallel_fast",
    ] {
        assert!(v["ratios"][k].as_f64().unwrap() > 0.0, "{k}");
    }
}

#[test]
fn orders_fits_a_growth_exponent() {
    let v = floquet(&[
        "orders",
        "--blades",
        "2",
        "--elements",
        "2,5",
        "--harmonics",
        "0,1",
        "--steps-per-rev",
        "120",
        "--workers",
        "2",
    ]);
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 4);
    let orders: Vec<u64> = pts.iter().map(|p| p["order"].as_u64().unwrap()).collect();
    // M = Q(4 + 5E) + (Mh+1)(Mh+2)/2 + 4 for Q = 2.
    assert_eq!(orders, [33, 35, 63, 65]);
    for p in pts {
        assert!(
            p["sequential_s"].as_f64().unwrap() > 0.0 && p["parallel_s"].as_f64().unwrap() > 0.0
        );
    }
    assert!(v["exponent"]["sequential"].as_f64().unwrap().is_finite());
    assert!(v["exponent"]["parallel"].as_f64().unwrap().is_finite());
    // Orders within a factor 1.5 of each other give no exponent, rather than noise.
    let narrow = floquet(&[
        "orders",
        "--blades",
        "2",
        "--elements",
        "2",
        "--harmonics",
        "0,1",
        "--steps-per-rev",
        "120",
        "--workers",
        "2",
        "--parallel-only",
    ]);
    assert!(narrow["exponent"]["parallel"].is_null(), "{narrow}");
}
