//! The rotor against the spec's oracles (rotor-model.md §10): the golden right-hand
//! side of the full ONERA + Peters-He model, symmetry, airfoil limits.

use super::*;
use floquet_shared::columns::CHUNK_WIDTH;

fn baseline(q: usize, e: usize, mh: usize) -> RotorParams {
    RotorParams {
        blades: q,
        elements: e,
        wake_harmonics: mh,
        ..RotorParams::default()
    }
}

/// Evaluates the block right-hand side on one column (the elastic blade's tests use it too).
pub(in crate::rotor) fn eval(rotor: &Rotor, t: f64, x: &[f64], c: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = rotor.states();
    let mut dx = vec![0.0; n];
    let mut h = vec![0.0; 5];
    let mut ws = rotor.workspace(1);
    rotor.rhs_block(
        t,
        MatRef::from_column_major_slice(x, n, 1),
        MatRef::from_column_major_slice(c, 4, 1),
        MatMut::from_column_major_slice_mut(&mut dx, n, 1),
        MatMut::from_column_major_slice_mut(&mut h, 5, 1),
        &mut ws,
    );
    (dx, h)
}

/// `a` equals the printed reference `b` to relative `tol`, or to half a unit in its last
/// printed decimal `abs` (the spec prints 10 decimals).
fn close_to(a: f64, b: f64, tol: f64, abs: f64, what: &str) {
    assert!(
        (a - b).abs() <= (tol * b.abs()).max(abs),
        "{what}: {a:.12e} vs expected {b:.12e}"
    );
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    close_to(a, b, tol, 0.0, what)
}

#[test]
fn golden_right_hand_side() {
    let rotor = Rotor::new(baseline(3, 5, 1));
    assert_eq!(rotor.states(), 90);
    let nb = rotor.states_per_blade();
    let mut x = vec![0.0; rotor.states()];
    for q in 0..3 {
        let o = q * nb;
        x[o] = 0.05 + 0.01 * q as f64;
        x[o + 1] = 0.01;
        x[o + 2] = 0.02;
        x[o + 3] = -0.005;
        for k in 0..5 {
            let s = o + 4 + 5 * k;
            x[s..s + 5].copy_from_slice(&[0.3, -0.01, 0.002, 0.001, 0.0]);
        }
    }
    x[87..90].copy_from_slice(&[0.004, 0.005, -0.0003]);
    let c = [0.16, 0.02, -0.09, 0.11];
    let (dx, h) = eval(&rotor, 0.3, &x, &c);
    // The references are printed with 10 decimals.
    let (tol, d10) = (1e-9, 5.1e-11);
    close(dx[0], 0.01, 1e-15, "β′");
    close_to(dx[1], -0.0032547888, tol, d10, "blade 1 β″");
    close(dx[2], -0.005, 1e-15, "ζ′");
    close_to(dx[3], -0.0206393575, tol, d10, "blade 1 ζ″");
    close_to(dx[nb + 1], -0.0017062856, tol, d10, "blade 2 β″");
    close_to(dx[nb + 3], -0.0236466738, tol, d10, "blade 2 ζ″");
    let e1 = [-0.927001073, -0.1442766054, 0.1890512211, 0.0, 0.0100203809];
    let e5 = [
        -0.4516358869,
        0.0796298319,
        -0.0039814916,
        0.0,
        -0.0015925966,
    ];
    for i in 0..5 {
        // The first entry of element 1 is printed with 9 decimals.
        let d = if i == 0 { 5.1e-10 } else { d10 };
        close_to(dx[4 + i], e1[i], tol, d, &format!("element 1 ONERA {i}"));
        close_to(
            dx[4 + 20 + i],
            e5[i],
            tol,
            d10,
            &format!("element 5 ONERA {i}"),
        );
    }
    let wake = [0.0004932226, -0.0006598479, 0.0029351425];
    for i in 0..3 {
        close_to(dx[87 + i], wake[i], tol, d10, &format!("wake {i}"));
    }
    // Loads are printed with 8 significant digits.
    let loads = [
        4.6786142e-3,
        6.2274027e-5,
        -1.3846552e-4,
        -8.5395466e-4,
        6.5763045e-5,
    ];
    for i in 0..5 {
        close(h[i], loads[i], 6e-8, LOAD_NAMES[i]);
    }
}

#[test]
fn stations_and_counts() {
    let (x, w) = gauss_legendre(5);
    assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-15);
    // Exact for degree 9.
    let i: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(8)).sum();
    assert!((i - 2.0 / 9.0).abs() < 1e-15);
    let r = Rotor::new(baseline(3, 5, 1));
    close(r.stations().0[0], 0.0469100770, 1e-9, "first station");
    close(r.stations().1[0], 0.1184634425, 1e-9, "first weight");
    for (q, e, mh, m) in [
        (3, 5, 1, 94),
        (4, 10, 19, 430),
        (3, 10, 1, 169),
        (3, 16, 2, 262),
        (4, 11, 15, 376),
    ] {
        let r = Rotor::new(baseline(q, e, mh));
        assert_eq!(r.states() + 4, m, "Q {q} E {e} Mh {mh}");
    }
}

/// rhs(ψ + ΔT, P x) = P rhs(ψ, x) for random states and controls, and the trim
/// integrands are invariant: the property fast Floquet relies on.
#[test]
fn right_hand_side_is_blade_shift_equivariant() {
    let mut seed = 0x1234_5678_9abc_def0u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for params in [
        baseline(3, 5, 1),
        baseline(4, 3, 4),
        RotorParams {
            inflow: Inflow::PittPeters,
            ..baseline(3, 4, 0)
        },
        RotorParams {
            aerodynamics: Aerodynamics::QsStatic,
            blade_model: BladeModel::Flap,
            ..baseline(2, 4, 2)
        },
    ] {
        let rotor = Rotor::new(params);
        let n = rotor.states();
        let shift = rotor.symmetry().clone();
        let dt = 2.0 * PI / rotor.params().blades as f64;
        for _ in 0..5 {
            let t = 6.0 * rnd();
            let x: Vec<f64> = (0..n)
                .map(|i| {
                    0.1 * rnd()
                        + if i >= n - rotor.wake_states() {
                            0.02
                        } else {
                            0.0
                        }
                })
                .collect();
            let c = [
                0.15 + 0.1 * rnd(),
                0.05 * rnd(),
                0.05 * rnd(),
                0.1 + 0.05 * rnd(),
            ];
            let mut px = vec![0.0; n];
            shift.apply(&x, &mut px);
            let (f0, h0) = eval(&rotor, t, &x, &c);
            let (f1, h1) = eval(&rotor, t + dt, &px, &c);
            let mut pf0 = vec![0.0; n];
            shift.apply(&f0, &mut pf0);
            for i in 0..n {
                assert!(
                    (f1[i] - pf0[i]).abs() <= 1e-11 * (1.0 + pf0[i].abs()),
                    "row {i}: {} vs {}",
                    f1[i],
                    pf0[i]
                );
            }
            for i in 0..5 {
                assert!((h1[i] - h0[i]).abs() <= 1e-13, "load {i}");
            }
        }
    }
}

/// Columns of a block are independent: a block of CHUNK_WIDTH gives each column what it
/// gives alone.
#[test]
fn block_evaluation_matches_single_columns() {
    let rotor = Rotor::new(baseline(3, 4, 3));
    let n = rotor.states();
    let mut xs = Vec::new();
    let mut cs = Vec::new();
    for j in 0..CHUNK_WIDTH {
        for i in 0..n {
            xs.push(
                0.01 * ((i * 7 + j * 13) % 11) as f64 - 0.03
                    + if i >= n - rotor.wake_states() {
                        0.02
                    } else {
                        0.0
                    },
            );
        }
        cs.extend_from_slice(&[0.15 + 0.01 * j as f64, 0.02, -0.05, 0.1]);
    }
    let mut dx = vec![0.0; n * CHUNK_WIDTH];
    let mut h = vec![0.0; 5 * CHUNK_WIDTH];
    let mut ws = rotor.workspace(CHUNK_WIDTH);
    rotor.rhs_block(
        0.7,
        MatRef::from_column_major_slice(&xs, n, CHUNK_WIDTH),
        MatRef::from_column_major_slice(&cs, 4, CHUNK_WIDTH),
        MatMut::from_column_major_slice_mut(&mut dx, n, CHUNK_WIDTH),
        MatMut::from_column_major_slice_mut(&mut h, 5, CHUNK_WIDTH),
        &mut ws,
    );
    for j in 0..CHUNK_WIDTH {
        let (d1, h1) = eval(
            &rotor,
            0.7,
            &xs[j * n..(j + 1) * n],
            &cs[j * 4..(j + 1) * 4],
        );
        for i in 0..n {
            assert!((d1[i] - dx[j * n + i]).abs() <= 1e-14 * (1.0 + d1[i].abs()));
        }
        for i in 0..5 {
            assert!((h1[i] - h[j * 5 + i]).abs() <= 1e-15);
        }
    }
}

#[test]
fn peters_he_forcing_gives_the_thrust() {
    // τ₁⁰ᶜ = (√3/2) C_T at every instant (spec 6.5): the steady hover solution of one
    // axisymmetric state then gives λm = (3/4)√C_T.
    let rotor = Rotor::new(baseline(3, 5, 1));
    let mut ws = rotor.workspace(1);
    let n = rotor.states();
    let mut x = vec![0.0; n];
    x[n - 3] = 0.01;
    let c = [0.15, 0.0, 0.0, 0.05];
    let mut dx = vec![0.0; n];
    let mut h = vec![0.0; 5];
    rotor.rhs_block(
        0.2,
        MatRef::from_column_major_slice(&x, n, 1),
        MatRef::from_column_major_slice(&c, 4, 1),
        MatMut::from_column_major_slice_mut(&mut dx, n, 1),
        MatMut::from_column_major_slice_mut(&mut h, 5, 1),
        &mut ws,
    );
    let tau = 0.5 * rotor.params().solidity / 3.0 * ws.tau[(0, 0)];
    close(tau, 3f64.sqrt() / 2.0 * h[0], 1e-12, "τ₁⁰ᶜ");
}

#[test]
fn onera_reduces_to_the_static_polar_in_steady_flow() {
    let air = Airfoil::new(6.28, 0.0079);
    for alpha_deg in [-30.0f64, -8.0, 3.0, 11.0, 15.0, 25.0, 70.0, 160.0] {
        let al = alpha_deg.to_radians();
        let dcl = air.delta_cl(al);
        let s = [
            (1.0 - air.alpha_l) * air.cl_lin(al),
            -dcl,
            air.e2 / 3.0 * dcl.powi(3),
            air.delta_cd(al),
            0.0,
        ];
        let mut ds = [0.0; 5];
        let (cl, cd) = air.onera(al, 40.0, &s, &mut ds);
        for d in ds {
            assert!(d.abs() < 1e-12, "{alpha_deg}°: not steady ({ds:?})");
        }
        assert!((cl - air.cl_static(al)).abs() < 1e-12, "{alpha_deg}°");
        assert!((cd - air.cd_static(al)).abs() < 1e-12);
    }
    // Spec values of the static polar.
    assert!((air.cl_static(12f64.to_radians()) - 3.14 * 24f64.to_radians().sin()).abs() < 1e-12);
    assert!((air.cl_static(20f64.to_radians()) - 0.82).abs() < 0.01);
    assert!((air.cl_static(45f64.to_radians()) - 1.1).abs() < 0.01);
    // 2 (1 − sin² 12°) + c_d0 = 1.9215, "≈ 1.9" in the spec.
    assert!((air.cd_static(90f64.to_radians()) - 1.9215).abs() < 1e-4);
}
