//! The elastic blade against the model document's oracles (E1-E9) and against second
//! methods written here.

use super::*;
use crate::models::rotor::{Aerodynamics, BladeModel, Inflow, RotorParams, Stations};
use crate::system::PeriodicSystem;
use faer::{MatMut, MatRef};

fn e9_params() -> RotorParams {
    RotorParams {
        blades: 3,
        elements: 5,
        stations: Stations::Gauss,
        blade_model: BladeModel::Elastic,
        aerodynamics: Aerodynamics::QsLinear,
        inflow: Inflow::DynamicUniform,
        hinge_offset: 0.05,
        advance_ratio: 0.3,
        lock_number: 5.0,
        solidity: 0.05,
        lift_slope: 6.28,
        profile_drag: 0.0079,
        elastic: ElasticParams {
            precone: 0.02,
            structural_coupling: 0.5,
            ..ElasticParams::default()
        },
        ..RotorParams::default()
    }
}

/// One right-hand side at (t, x, c): (dx, h).
fn rhs(rotor: &Rotor, t: f64, x: &[f64], c: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = rotor.states();
    let mut dx = vec![0.0; n];
    let mut h = vec![0.0; rotor.trim_integrands()];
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

/// E9, the golden right-hand side: precone, half structural coupling, a clamp offset,
/// forward flight, three blades at different deflections.
#[test]
fn golden_right_hand_side_e9() {
    let rotor = Rotor::new(e9_params());
    let nb = rotor.states_per_blade();
    assert_eq!(nb, 10);
    assert_eq!(rotor.states(), 31);
    let mut x = vec![0.0; rotor.states()];
    for q in 0..3 {
        let d = [0.02 + 0.005 * q as f64, -0.001, 0.003, 0.0005, -0.004];
        let r = [0.002, 0.0003, -0.001, 0.0002, 0.01];
        x[q * nb..q * nb + 5].copy_from_slice(&d);
        x[q * nb + 5..q * nb + 10].copy_from_slice(&r);
    }
    x[30] = 0.012;
    let (dx, h) = rhs(&rotor, 0.3, &x, &[0.16, 0.02, -0.09, 0.11]);
    // The document numbers blades from 1: its blade 1 is q = 0.
    let expect = [
        (
            0,
            [
                -0.0104942243,
                0.0204584375,
                -0.0048106481,
                -0.0079529606,
                -0.0985389663,
            ],
        ),
        (
            1,
            [
                -0.0174523845,
                0.0279081481,
                -0.0031845923,
                -0.008629014,
                -0.0997545146,
            ],
        ),
    ];
    for (q, acc) in expect {
        for (i, a) in acc.iter().enumerate() {
            let got = dx[q * nb + 5 + i];
            assert!(
                (got - a).abs() < 2e-10,
                "blade {q} acceleration {i}: {got} vs {a}"
            );
            assert_eq!(dx[q * nb + i], x[q * nb + 5 + i]);
        }
    }
    assert!((dx[30] - -0.0045080321).abs() < 2e-10, "λ0′ {}", dx[30]);
    let loads = [
        3.4544898e-3,
        -2.5066304e-5,
        -5.9327328e-5,
        -2.8385106e-4,
        -2.8848961e-5,
    ];
    for (i, l) in loads.iter().enumerate() {
        assert!(
            (h[i] - l).abs() < 1e-7 * l.abs(),
            "load {i}: {} vs {l}",
            h[i]
        );
    }
}
