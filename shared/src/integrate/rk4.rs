//! Classical fourth-order Runge-Kutta step on a block.

use super::{eval, Stages};
use crate::ode::BlockOde;

pub(super) fn step<O: BlockOde>(
    ode: &O,
    t: f64,
    h: f64,
    y: &mut [f64],
    width: usize,
    ws: &mut O::Workspace,
    s: &mut Stages,
) {
    let Stages { k, tmp, .. } = s;
    let (k1, rest) = k.split_at_mut(1);
    let (k2, rest) = rest.split_at_mut(1);
    let (k3, rest) = rest.split_at_mut(1);
    let (k1, k2, k3, k4) = (&mut k1[0], &mut k2[0], &mut k3[0], &mut rest[0]);
    let hh = 0.5 * h;
    eval(ode, t, y, k1, width, ws);
    for ((o, a), b) in tmp.iter_mut().zip(y.iter()).zip(k1.iter()) {
        *o = a + hh * b;
    }
    eval(ode, t + hh, tmp, k2, width, ws);
    for ((o, a), b) in tmp.iter_mut().zip(y.iter()).zip(k2.iter()) {
        *o = a + hh * b;
    }
    eval(ode, t + hh, tmp, k3, width, ws);
    for ((o, a), b) in tmp.iter_mut().zip(y.iter()).zip(k3.iter()) {
        *o = a + h * b;
    }
    eval(ode, t + h, tmp, k4, width, ws);
    let h6 = h / 6.0;
    for i in 0..y.len() {
        y[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
}
