//! `floquet analyze --export DIR` and mode shapes, black-box: the files are read back
//! with an independent .npy reader and checked against the JSON report, the symmetry law
//! and the closed forms the mode shapes must meet.

mod common;
use common::{refused, run_json, temp, text};
use faer::{c64, Mat};
use std::path::Path;

fn npy_f64(path: &Path) -> (Vec<u64>, Vec<f64>) {
    let bytes = std::fs::read(path).unwrap();
    let f = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape = f.shape().to_vec();
    (shape, f.into_vec::<f64>().unwrap())
}

fn npy_c64(path: &Path) -> (Vec<u64>, Vec<c64>) {
    let bytes = std::fs::read(path).unwrap();
    let f = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape = f.shape().to_vec();
    let v = f.into_vec::<num_complex::Complex<f64>>().unwrap();
    (shape, v.into_iter().map(|z| c64::new(z.re, z.im)).collect())
}

/// A row-major n × n file as a matrix.
fn square(shape: &[u64], v: &[f64]) -> Mat<f64> {
    let n = shape[0] as usize;
    assert_eq!(shape, [n as u64, n as u64]);
    Mat::from_fn(n, n, |i, j| v[i * n + j])
}

fn export(case: &str, extra: &[&str], tag: &str) -> (std::path::PathBuf, serde_json::Value) {
    let dir = temp(tag);
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap().to_string();
    let mut args = vec!["analyze", case, "--workers", "0", "--export", &d];
    args.extend_from_slice(extra);
    let (_, v) = run_json(&args, tag);
    (dir, v)
}

#[test]
fn the_exported_eftm_has_the_reported_eigenvalues_and_condition() {
    // No controls: the Newton Jacobian is Φ11 − P = P(EFTM − I), so its condition (the
    // report's Eq. 32) is that of EFTM − I, computed here from the file.
    let (dir, v) = export("ground-resonance-q4", &[], "export-gr");
    let (shape, f) = npy_f64(&dir.join("eftm.npy"));
    let eftm = square(&shape, &f);
    let n = eftm.nrows();
    assert_eq!(n as u64, v["states"].as_u64().unwrap());
    let mut z = eftm.eigenvalues().unwrap();
    let modes = v["stability"]["modes"].as_array().unwrap();
    assert_eq!(modes.len(), n);
    // Every reported eigenvalue is one of the file's (1e-12), each used once.
    for m in modes {
        let e = c64::new(
            m["eigenvalue"][0].as_f64().unwrap(),
            m["eigenvalue"][1].as_f64().unwrap(),
        );
        let (k, d) = z
            .iter()
            .enumerate()
            .map(|(k, w)| (k, (w - e).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(d < 1e-12, "eigenvalue {e}: nearest in the file {d:e} away");
        z.remove(k);
    }
    // The file's eigenvalues, in the JSON's order.
    let (_, ev) = npy_c64(&dir.join("eigenvalues.npy"));
    for (m, e) in modes.iter().zip(&ev) {
        assert_eq!(m["eigenvalue"][0].as_f64().unwrap(), e.re);
        assert_eq!(m["eigenvalue"][1].as_f64().unwrap(), e.im);
    }
    let j = Mat::from_fn(n, n, |i, k| eftm[(i, k)] - f64::from(i == k));
    let s = j.singular_values().unwrap();
    let cond = s[0] / s[n - 1];
    let reported = v["trim"]["jacobian_condition"].as_f64().unwrap();
    assert!(
        (cond / reported - 1.0).abs() < 1e-9,
        "cond(EFTM − I) = {cond}, reported {reported}"
    );
    // Right and left vectors: F x = z̄ x, Fᵀ y = z̄ y, yᵀx = 1, for every mode.
    let (vs, right) = npy_c64(&dir.join("right_vectors.npy"));
    let (_, left) = npy_c64(&dir.join("left_vectors.npy"));
    assert_eq!(vs, [n as u64, n as u64]);
    for (k, zk) in ev.iter().enumerate() {
        let x: Vec<c64> = (0..n).map(|i| right[i * n + k]).collect();
        let y: Vec<c64> = (0..n).map(|i| left[i * n + k]).collect();
        let mut rx = 0.0f64;
        let mut ry = 0.0f64;
        for i in 0..n {
            let fx: c64 = (0..n).map(|j| x[j] * eftm[(i, j)]).sum();
            let fy: c64 = (0..n).map(|j| y[j] * eftm[(j, i)]).sum();
            rx = rx.max((fx - zk * x[i]).norm());
            ry = ry.max((fy - zk * y[i]).norm());
        }
        let dot: c64 = x.iter().zip(&y).map(|(a, b)| a * b).sum();
        assert!(rx < 1e-11 && ry < 1e-9 * y.iter().map(|v| v.norm()).fold(1.0, f64::max));
        assert!((dot - 1.0).norm() < 1e-10, "mode {k}: yᵀx = {dot}");
    }
    let names: Vec<String> =
        serde_json::from_str(&std::fs::read_to_string(dir.join("state_names.json")).unwrap())
            .unwrap();
    assert_eq!(names.len(), n);
    assert_eq!(names[0], "blade1.beta");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_linearization_obeys_the_blade_symmetry_on_the_orbit() {
    // Q = 3, fast: A(ψ + 2π/3) = P A(ψ) Pᵀ on the periodic orbit (one orientation: the
    // other fails by O(‖A‖)); exact A against difference quotients is
    // tests/derivatives.rs's `the_exact_state_jacobian_is_the_difference_quotient`.
    let (dir, v) = export(
        "paper-q3-e5-h1",
        &["--export-linearization", "6"],
        "export-lin",
    );
    let (shape, a) = npy_f64(&dir.join("a_matrices.npy"));
    let n = v["states"].as_u64().unwrap() as usize;
    assert_eq!(shape, [6, n as u64, n as u64]);
    let (_, psi) = npy_f64(&dir.join("azimuths.npy"));
    let about: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("linearization.json")).unwrap())
            .unwrap();
    assert_eq!(
        about["exact"], true,
        "the rotor has a variational right-hand side"
    );
    assert_eq!(about["period"], 2.0 * std::f64::consts::PI);
    assert!((psi[2] - 2.0 * std::f64::consts::PI / 3.0).abs() < 1e-15);
    let at = |k: usize, i: usize, j: usize| a[k * n * n + i * n + j];
    // The blade shift x(ψ + ΔT) = P x(ψ), (Px)_i = x_p(i): blade q's row reads blade
    // q + 1's (3 blades × nb, then shared states that stay), so A(ψ + ΔT)_ij =
    // A(ψ)_p(i)p(j).
    let nb = (n - 3) / 3; // Mh = 1: 3 wake states
    let p = |i: usize| {
        if i < 3 * nb {
            (i + nb) % (3 * nb)
        } else {
            i
        }
    };
    let scale = (0..n * n).map(|k| a[k].abs()).fold(0.0, f64::max);
    let mut worst = 0.0f64;
    // ψ_k = 2πk/6, so ψ_{k+2} = ψ_k + ΔT.
    for k in 0..4 {
        for i in 0..n {
            for j in 0..n {
                let d = (at(k + 2, i, j) - at(k, p(i), p(j))).abs();
                worst = worst.max(d);
            }
        }
    }
    // With the orbit integrated at RK4 720 steps/rev the mismatch is its integration error.
    // (seen: 2.2e-10 of 3.0e2; the other orientation is off by 5e2).
    assert!(
        worst < 1e-10 * scale,
        "A(ψ + ΔT) vs P A(ψ) Pᵀ: {worst:e} of {scale:e}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

fn shape_of(mode: &serde_json::Value, state: &str) -> (f64, f64) {
    let e = mode["shape"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["state"] == state)
        .unwrap_or_else(|| panic!("{state} in {mode}"));
    (
        e["amplitude"].as_f64().unwrap(),
        e["phase"].as_f64().unwrap(),
    )
}

#[test]
fn collective_and_cyclic_mode_shapes_of_the_hover_case() {
    let (o, v) = run_json(
        &["analyze", "hover-flap", "--workers", "0", "--mode", "2"],
        "shapes",
    );
    let (out, _) = text(&o);
    assert!(
        out.contains("Mode 2 (flap collective)") && out.contains("Multiblade"),
        "{out}"
    );
    let modes = v["stability"]["modes"].as_array().unwrap();
    let label = |m: &serde_json::Value| m["label"].as_str().unwrap_or("").to_string();
    let collective = modes
        .iter()
        .find(|m| label(m) == "flap collective")
        .unwrap();
    for b in 1..=3 {
        let (a, ph) = shape_of(collective, &format!("blade{b}.beta"));
        assert!(
            (a - 1.0).abs() < 1e-9 && ph.abs() < 1e-7,
            "blade {b}: {a} {ph}"
        );
    }
    // Only the collective multiblade component.
    for e in collective["multiblade"].as_array().unwrap() {
        let a = e["amplitude"].as_f64().unwrap();
        let want = if e["component"] == "collective" {
            1.0
        } else {
            0.0
        };
        assert!((a - want).abs() < 1e-9, "{e}");
    }
    // The cyclic modes: equal amplitudes, phases stepping by −2πp/Q from blade to blade,
    // |β_1c| = |β_1s| with the sine a quarter period off, no collective.
    for name in ["flap progressive", "flap regressive"] {
        for m in modes.iter().filter(|m| label(m) == name) {
            for b in 2..=3 {
                let (a, ph) = shape_of(m, &format!("blade{b}.beta"));
                assert!((a - 1.0).abs() < 1e-9, "{name} blade {b}: {a}");
                let (_, prev) = shape_of(m, &format!("blade{}.beta", b - 1));
                let step = (ph - prev).rem_euclid(360.0);
                let step = if step > 180.0 { step - 360.0 } else { step };
                assert!((step.abs() - 120.0).abs() < 1e-7, "{name}: step {step}");
            }
            let mb = m["multiblade"].as_array().unwrap();
            let get = |c: &str| mb.iter().find(|e| e["component"] == c).unwrap().clone();
            assert!(get("collective")["amplitude"].as_f64().unwrap() < 1e-9);
            let (c, s) = (get("cosine"), get("sine"));
            assert!(
                (c["amplitude"].as_f64().unwrap() - s["amplitude"].as_f64().unwrap()).abs() < 1e-9
            );
            let dphase =
                (s["phase"].as_f64().unwrap() - c["phase"].as_f64().unwrap()).rem_euclid(360.0);
            assert!((dphase - 90.0).abs() < 1e-7 || (dphase - 270.0).abs() < 1e-7);
        }
    }
}

#[test]
fn bad_exports_are_refused_before_the_run() {
    let file = temp("export-not-a-dir");
    std::fs::write(&file, "x").unwrap();
    let e = refused(&["analyze", "hover-flap", "--export", file.to_str().unwrap()]);
    assert!(
        e.contains("--export") && e.contains("not a directory"),
        "{e}"
    );
    let e = refused(&["analyze", "hover-flap", "--export", "/proc/no/such"]);
    assert!(e.contains("--export /proc/no/such"), "{e}");
    let e = refused(&["analyze", "hover-flap", "--export-linearization", "4"]);
    assert!(e.contains("--export"), "{e}");
    let d = temp("export-zero");
    let e = refused(&[
        "analyze",
        "hover-flap",
        "--export",
        d.to_str().unwrap(),
        "--export-linearization",
        "0",
    ]);
    assert!(e.contains("--export-linearization"), "{e}");
    let e = refused(&["analyze", "hover-flap", "--mode", "99", "--workers", "0"]);
    assert!(e.contains("--mode 99") && e.contains("3 rows"), "{e}");
    let _ = std::fs::remove_file(file);
}
