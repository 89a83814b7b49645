//! One harness, shared test models with analytic answers, run against every integrator.

use super::*;
use faer::{MatMut, MatRef};

/// A test model with a closed-form solution for any initial condition.
trait Analytic: BlockOde<Workspace = ()> {
    fn exact(&self, y0: &[f64], t: f64) -> Vec<f64>;
}

/// Harmonic oscillator u'' = -w² u.
struct Oscillator {
    w: f64,
}

impl BlockOde for Oscillator {
    type Workspace = ();
    fn dim(&self) -> usize {
        2
    }
    fn workspace(&self, _width: usize) {}
    fn rhs(&self, _t: f64, y: MatRef<'_, f64>, mut dy: MatMut<'_, f64>, _ws: &mut ()) {
        for j in 0..y.ncols() {
            dy[(0, j)] = y[(1, j)];
            dy[(1, j)] = -self.w * self.w * y[(0, j)];
        }
    }
}

impl Analytic for Oscillator {
    fn exact(&self, y0: &[f64], t: f64) -> Vec<f64> {
        let (c, s) = ((self.w * t).cos(), (self.w * t).sin());
        vec![
            y0[0] * c + y0[1] / self.w * s,
            -y0[0] * self.w * s + y0[1] * c,
        ]
    }
}

/// Non-autonomous scalar y' = cos(t) y, solution y0 exp(sin t) (from t = 0).
struct Modulated;

impl BlockOde for Modulated {
    type Workspace = ();
    fn dim(&self) -> usize {
        1
    }
    fn workspace(&self, _width: usize) {}
    fn rhs(&self, t: f64, y: MatRef<'_, f64>, mut dy: MatMut<'_, f64>, _ws: &mut ()) {
        for j in 0..y.ncols() {
            dy[(0, j)] = t.cos() * y[(0, j)];
        }
    }
}

impl Analytic for Modulated {
    fn exact(&self, y0: &[f64], t: f64) -> Vec<f64> {
        vec![y0[0] * t.sin().exp()]
    }
}

fn run<O: Analytic>(ode: &O, method: Method, y0: &[f64], t1: f64, n: usize) -> f64 {
    let grid = Grid::uniform(0.0, t1, n);
    let mut y = y0.to_vec();
    let mut st = Stages::new(ode.dim(), 1);
    integrate_on_grid(ode, method, &grid, &mut y, 1, &mut (), &mut st).unwrap();
    let ex = ode.exact(y0, t1);
    y.iter()
        .zip(&ex)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

fn check_order<O: Analytic>(ode: &O, y0: &[f64]) {
    // DOP853 on coarser grids, so its errors stay far above round-off.
    for (method, order, n) in [
        (Method::Rk4, 4.0, 40),
        (Method::Dp45, 5.0, 40),
        (Method::Dop853, 8.0, 8),
    ] {
        assert_eq!(method.order() as f64, order);
        let e1 = run(ode, method, y0, 3.0, n);
        let e2 = run(ode, method, y0, 3.0, 2 * n);
        let observed = (e1 / e2).log2();
        assert!(
            (observed - order).abs() < 0.35,
            "{method:?}: observed order {observed} (errors {e1:e}, {e2:e})"
        );
        assert!(run(ode, method, y0, 3.0, 2000) < 1e-11);
    }
}

#[test]
fn fixed_grid_orders_match_theory() {
    check_order(&Oscillator { w: 1.7 }, &[0.3, -0.8]);
    check_order(&Modulated, &[1.5]);
}

#[test]
fn adaptive_grid_meets_tolerance_and_refines() {
    let ode = Oscillator { w: 2.3 };
    let y0 = [1.0, 0.5];
    let t1 = 2.0 * std::f64::consts::PI;
    for method in [Method::Dp45, Method::Dop853] {
        let mut prev_steps = 0;
        for rtol in [1e-6, 1e-9, 1e-12] {
            let tol = Tolerances {
                rtol,
                atol: rtol * 1e-2,
                h0: 0.1,
                max_steps: 100_000,
            };
            let grid = adaptive_grid(&ode, method, &y0, 1, Probes::Differences(0.0), 0.0, t1, tol)
                .unwrap()
                .grid;
            assert_eq!(grid.start(), 0.0);
            assert_eq!(grid.end(), t1);
            assert!(
                grid.steps() > prev_steps,
                "{method:?}: tighter tolerance must take more steps"
            );
            prev_steps = grid.steps();
            let mut y = y0.to_vec();
            let mut st = Stages::new(2, 1);
            integrate_on_grid(&ode, method, &grid, &mut y, 1, &mut (), &mut st).unwrap();
            let ex = ode.exact(&y0, t1);
            let err = (y[0] - ex[0]).abs().max((y[1] - ex[1]).abs());
            // Global error of a tolerance-proportional method: within a modest multiple.
            assert!(err < 50.0 * rtol, "{method:?} rtol {rtol:e}: error {err:e}");
        }
    }
}

/// The case that fooled the base-column-only step control: an unforced linear system
/// with the base column at rest. Its error estimate is zero, so without probes the grid
/// is a handful of steps; with a probe it resolves the linearized response.
#[test]
fn probes_make_the_grid_see_the_linearized_response() {
    let ode = Oscillator { w: 2.3 };
    let t1 = 2.0 * std::f64::consts::PI;
    let rtol = 1e-10;
    let tol = Tolerances {
        rtol,
        atol: 1e-12,
        h0: 0.5,
        max_steps: 100_000,
    };
    for method in [Method::Dp45, Method::Dop853] {
        let blind = adaptive_grid(
            &ode,
            method,
            &[0.0, 0.0],
            1,
            Probes::Differences(0.0),
            0.0,
            t1,
            tol,
        )
        .unwrap();
        assert!(
            blind.grid.steps() < 20,
            "{method:?}: {}",
            blind.grid.steps()
        );
        let delta = 1e-4;
        let w = [0.7, -0.4];
        let block = [0.0, 0.0, delta * w[0], delta * w[1]];
        let seen = adaptive_grid(
            &ode,
            method,
            &block,
            2,
            Probes::Differences(delta),
            0.0,
            t1,
            tol,
        )
        .unwrap();
        // The linearized response (here the solution itself) on that grid is accurate.
        let mut y = w.to_vec();
        let mut st = Stages::new(2, 1);
        integrate_on_grid(&ode, method, &seen.grid, &mut y, 1, &mut (), &mut st).unwrap();
        let ex = ode.exact(&w, t1);
        let err = (y[0] - ex[0]).abs().max((y[1] - ex[1]).abs());
        assert!(err < 50.0 * rtol, "{method:?}: error {err:e}");
        assert!(seen.grid.steps() > 3 * blind.grid.steps());
        assert!(seen.rhs_evaluations > seen.grid.steps() * method.stages());
    }
}

#[test]
fn columns_of_a_block_are_independent() {
    let ode = Oscillator { w: 1.1 };
    let cols = [[1.0, 0.0], [0.2, -3.0], [-5.0, 0.7]];
    let grid = Grid::uniform(0.0, 1.3, 37);
    for method in Method::ALL {
        let mut block: Vec<f64> = cols.iter().flatten().copied().collect();
        let mut st = Stages::new(2, 3);
        integrate_on_grid(&ode, method, &grid, &mut block, 3, &mut (), &mut st).unwrap();
        for (j, c) in cols.iter().enumerate() {
            let mut y = c.to_vec();
            let mut st1 = Stages::new(2, 1);
            integrate_on_grid(&ode, method, &grid, &mut y, 1, &mut (), &mut st1).unwrap();
            assert_eq!(&block[2 * j..2 * j + 2], &y[..], "{method:?} column {j}");
        }
    }
}

/// y' = y² blows up at t = 1/y0: the integrator must name the column and the step.
struct Blowup;

impl BlockOde for Blowup {
    type Workspace = ();
    fn dim(&self) -> usize {
        1
    }
    fn workspace(&self, _width: usize) {}
    fn rhs(&self, _t: f64, y: MatRef<'_, f64>, mut dy: MatMut<'_, f64>, _ws: &mut ()) {
        for j in 0..y.ncols() {
            dy[(0, j)] = y[(0, j)] * y[(0, j)];
        }
    }
}

#[test]
fn non_finite_column_is_reported() {
    let grid = Grid::uniform(0.0, 2.0, 200);
    let mut y = vec![0.1, 100.0, 0.2];
    let mut st = Stages::new(1, 3);
    let err =
        integrate_on_grid(&Blowup, Method::Rk4, &grid, &mut y, 3, &mut (), &mut st).unwrap_err();
    assert_eq!(err.column, 1);
    assert!(err.step >= 1 && err.step < 200);
}
