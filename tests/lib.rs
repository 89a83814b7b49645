//! Helpers shared by the cross-crate tests: deterministic random symmetric systems, a
//! one-call trim, and eigenvalue-set matching.

use floquet_models::linear::{Harmonic, LinearSystem};
use floquet_shared::faer::{c64, Mat};
use floquet_shared::faer::{linalg::matmul::matmul, Accum, MatMut, MatRef, Par};
use floquet_shared::farm::SequentialFarm;
use floquet_shared::integrate::{
    adaptive_grid, integrate_on_grid, IntegrationConfig, Method, Probes, Stages, Tolerances,
};
use floquet_shared::ode::BlockOde;
use floquet_shared::permutation::{BladeShift, Ratio};
use floquet_shared::shooting::{solve_trim, NewtonConfig, ShootingSetup, Theory, TrimSolution};
use floquet_shared::stability::Mode;
use floquet_shared::system::PeriodicSystem;
use std::f64::consts::PI;

/// A small deterministic generator (SplitMix64) so tests need no crate and never flake.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    pub fn sym(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// A random linear system with exact Q-fold blade symmetry, built from blade-relative
/// templates: the block coupling blade q to blade q' is T_{(q'−q) mod Q}(ψ_q), blade q's
/// coupling to the shared states U(ψ_q), theirs to blade q V(ψ_q), and the shared block
/// a function of Qψ. Then A(ψ+ΔT) = P A(ψ) Pᵀ holds identically.
pub fn random_symmetric_linear(
    seed: u64,
    q: usize,
    nb: usize,
    ns: usize,
    kmax: u32,
) -> LinearSystem {
    let mut rng = Rng::new(seed);
    let n = q * nb + ns;
    let mut a0 = Mat::<f64>::zeros(n, n);
    let mut hc: Vec<Mat<f64>> = (0..=kmax).map(|_| Mat::zeros(n, n)).collect();
    let mut hs: Vec<Mat<f64>> = (0..=kmax).map(|_| Mat::zeros(n, n)).collect();
    // Templates: [harmonic 0..=kmax][cos/sin] nb×nb (T_d), nb×ns (U), ns×nb (V).
    let mut tmpl = |r: usize, c: usize, scale: f64| -> Vec<[Mat<f64>; 2]> {
        (0..=kmax)
            .map(|k| {
                let s = if k == 0 {
                    scale
                } else {
                    0.5 * scale / k as f64
                };
                [
                    Mat::from_fn(r, c, |_, _| s * rng.sym()),
                    Mat::from_fn(r, c, |_, _| if k == 0 { 0.0 } else { s * rng.sym() }),
                ]
            })
            .collect()
    };
    let t: Vec<Vec<[Mat<f64>; 2]>> = (0..q).map(|_| tmpl(nb, nb, 0.4)).collect();
    let u = tmpl(nb, ns, 0.3);
    let v = tmpl(ns, nb, 0.3);
    // Adds template `tm` evaluated at ψ + θ into rows r0.., cols c0...
    let mut place = |tm: &Vec<[Mat<f64>; 2]>, theta: f64, r0: usize, c0: usize| {
        for (k, [tc, ts]) in tm.iter().enumerate() {
            let (sk, ck) = (k as f64 * theta).sin_cos();
            for i in 0..tc.nrows() {
                for j in 0..tc.ncols() {
                    if k == 0 {
                        a0[(r0 + i, c0 + j)] += tc[(i, j)];
                    } else {
                        hc[k][(r0 + i, c0 + j)] += tc[(i, j)] * ck + ts[(i, j)] * sk;
                        hs[k][(r0 + i, c0 + j)] += -tc[(i, j)] * sk + ts[(i, j)] * ck;
                    }
                }
            }
        }
    };
    for b in 0..q {
        let theta = 2.0 * PI * b as f64 / q as f64;
        for (d, td) in t.iter().enumerate() {
            let b2 = (b + d) % q;
            place(td, theta, b * nb, b2 * nb);
        }
        if ns > 0 {
            place(&u, theta, b * nb, q * nb);
            place(&v, theta, q * nb, b * nb);
        }
    }
    // Damping on the diagonal keeps the multipliers moderate.
    for i in 0..n {
        a0[(i, i)] -= 0.3;
    }
    // The shared block: a function of Qψ only (harmonic Q, if within kmax).
    for i in 0..ns {
        for j in 0..ns {
            a0[(q * nb + i, q * nb + j)] += 0.2 * rng.sym();
            if (q as u32) <= kmax {
                hc[q][(q * nb + i, q * nb + j)] += 0.1 * rng.sym();
            }
        }
    }
    // Forcing: blade template g(ψ_q) with harmonics 0..=kmax, shared constant.
    let gt: Vec<[Vec<f64>; 2]> = (0..=kmax)
        .map(|_| {
            [
                (0..nb).map(|_| 0.2 * rng.sym()).collect(),
                (0..nb).map(|_| 0.2 * rng.sym()).collect(),
            ]
        })
        .collect();
    let mut g0 = vec![0.0; n];
    let mut gf: Vec<(Ratio, Vec<f64>, Vec<f64>)> = (1..=kmax)
        .map(|k| (Ratio::int(k as i64), vec![0.0; n], vec![0.0; n]))
        .collect();
    for b in 0..q {
        let theta = 2.0 * PI * b as f64 / q as f64;
        for (k, [gc, gs]) in gt.iter().enumerate() {
            let (sk, ck) = (k as f64 * theta).sin_cos();
            for i in 0..nb {
                if k == 0 {
                    g0[b * nb + i] += gc[i];
                } else {
                    gf[k - 1].1[b * nb + i] += gc[i] * ck + gs[i] * sk;
                    gf[k - 1].2[b * nb + i] += -gc[i] * sk + gs[i] * ck;
                }
            }
        }
    }
    for i in 0..ns {
        g0[q * nb + i] = 0.1 * rng.sym();
    }
    let harmonics = (1..=kmax as usize)
        .map(|k| Harmonic {
            k: Ratio::int(k as i64),
            cos: hc[k].clone(),
            sin: hs[k].clone(),
        })
        .collect();
    LinearSystem::new(
        format!("random-q{q}-nb{nb}-ns{ns}"),
        a0,
        harmonics,
        g0,
        gf,
        BladeShift::new(q, nb, n),
    )
}

pub fn setup(theory: Theory, method: Method, steps_per_rev: usize) -> ShootingSetup {
    ShootingSetup {
        theory,
        integration: IntegrationConfig {
            method,
            steps_per_rev,
            ..IntegrationConfig::default()
        },
        newton: NewtonConfig::default(),
    }
}

/// Trim from the system's own initial guess on the in-process farm.
pub fn trim<S: PeriodicSystem>(sys: &S, setup: &ShootingSetup) -> TrimSolution {
    let mut farm = SequentialFarm::new(sys);
    solve_trim(
        sys,
        &mut farm,
        setup,
        sys.initial_guess(),
        &mut floquet_shared::shooting::NoObserver,
    )
    .unwrap_or_else(|e| panic!("trim failed: {e}"))
}

/// The modes of a converged trim: EFTM for fast, FTM for classical.
pub fn modes<S: PeriodicSystem>(sys: &S, sol: &TrimSolution) -> Vec<Mode> {
    floquet_shared::stability::trim_modes(sys, sol).unwrap().0
}

/// ∫₀¹ f by the composite Simpson rule on `n` (even) panels: the tests' own quadrature,
/// independent of the models' Gauss rules.
pub fn simpson(f: impl Fn(f64) -> f64, n: usize) -> f64 {
    assert!(
        n.is_multiple_of(2),
        "Simpson's rule needs an even panel count"
    );
    let s: f64 = (0..=n)
        .map(|i| {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * f(i as f64 / n as f64)
        })
        .sum();
    s / (3.0 * n as f64)
}

/// Largest distance from each of `a` to a distinct nearest member of `b`, relative to
/// max(1, |a|) (greedy matching, closest pairs first).
pub fn match_sets(a: &[c64], b: &[c64]) -> f64 {
    assert_eq!(a.len(), b.len(), "eigenvalue counts differ");
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            pairs.push(((x - y).norm() / x.norm().max(1.0), i, j));
        }
    }
    pairs.sort_by(|p, q| p.0.total_cmp(&q.0));
    let (mut ua, mut ub) = (vec![false; a.len()], vec![false; b.len()]);
    let mut worst: f64 = 0.0;
    for (d, i, j) in pairs {
        if !ua[i] && !ub[j] {
            ua[i] = true;
            ub[j] = true;
            worst = worst.max(d);
        }
    }
    worst
}

pub fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt();
    let den: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-300);
    num / den
}

/// An independent reference solution: `y` integrated from 0 to `t1` by DP45 on a grid its
/// own error control picks for this one column at rtol 1e-13 (no shooting, no probes).
pub fn reference_solve<O: BlockOde<Workspace = ()>>(ode: &O, y: &mut [f64], t1: f64) {
    let tol = Tolerances {
        rtol: 1e-13,
        atol: 1e-15,
        h0: 0.01,
        max_steps: 1_000_000,
    };
    let grid = adaptive_grid(
        ode,
        Method::Dp45,
        y,
        1,
        Probes::Differences(0.0),
        0.0,
        t1,
        tol,
    )
    .unwrap()
    .grid;
    let mut st = Stages::new(y.len(), 1);
    integrate_on_grid(ode, Method::Dp45, &grid, y, 1, &mut (), &mut st).unwrap();
}

/// x' = A(t) x (+ G(t) when `forced`), through the integrator only.
pub struct Direct<'a> {
    pub sys: &'a LinearSystem,
    pub forced: bool,
}

impl BlockOde for Direct<'_> {
    type Workspace = ();
    fn dim(&self) -> usize {
        self.sys.states()
    }
    fn workspace(&self, _w: usize) {}
    fn rhs(&self, t: f64, y: MatRef<'_, f64>, mut dy: MatMut<'_, f64>, _ws: &mut ()) {
        let a = self.sys.a_at(t);
        matmul(dy.as_mut(), Accum::Replace, a.as_ref(), y, 1.0, Par::Seq);
        if self.forced {
            let g = self.sys.g_at(t);
            for j in 0..y.ncols() {
                for i in 0..g.len() {
                    dy[(i, j)] += g[i];
                }
            }
        }
    }
}

/// φ(T_c) (the common period: 2π for one rotor) by DP45 with its own adaptive grid per
/// column at rtol 1e-13.
pub fn reference_ftm(sys: &LinearSystem) -> Mat<f64> {
    let n = sys.states();
    let ode = Direct { sys, forced: false };
    let mut phi = Mat::<f64>::zeros(n, n);
    for j in 0..n {
        let mut y = vec![0.0; n];
        y[j] = 1.0;
        reference_solve(&ode, &mut y, sys.symmetry().period());
        for i in 0..n {
            phi[(i, j)] = y[i];
        }
    }
    phi
}

/// The rotor of a rotor case's text.
pub fn rotor(text: &str) -> floquet_models::rotor::Rotor {
    match floquet_models::case::parse_case(text, "test")
        .unwrap()
        .system
    {
        floquet_models::case::CaseSystem::Rotor(r) => r,
        _ => panic!("rotor case expected"),
    }
}

/// A shipped case file's text.
pub fn case_file(name: &str) -> String {
    std::fs::read_to_string(format!("{}/../cases/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// Fast theory (over ΔT, with the blade shift) against the classical theory (over T_c) on
/// `sys` at `steps` per rev: both converge, the trims agree to `trim_tol` (relative), the
/// multipliers eig(EFTM)^K = eig(FTM) to `mult_tol`, and the fast run integrates K-fold
/// fewer steps per column. Returns (fast, classical).
pub fn fast_against_classical<S: PeriodicSystem>(
    sys: &S,
    method: Method,
    steps: usize,
    trim_tol: f64,
    mult_tol: f64,
) -> (TrimSolution, TrimSolution) {
    let fast = trim(sys, &setup(Theory::Fast, method, steps));
    let classical = trim(sys, &setup(Theory::Classical, method, steps));
    assert!(fast.converged && classical.converged);
    let d = rel_diff(&fast.s, &classical.s);
    assert!(d < trim_tol, "trim differs by {d:e} (relative)");
    let zf: Vec<c64> = modes(sys, &fast).iter().map(|m| m.multiplier).collect();
    let zc: Vec<c64> = modes(sys, &classical)
        .iter()
        .map(|m| m.eigenvalue)
        .collect();
    let e = match_sets(&zf, &zc);
    eprintln!("trim difference {d:.2e}, multiplier difference {e:.2e}");
    assert!(e < mult_tol, "multipliers differ by {e:e}");
    assert_eq!(
        fast.grid_steps * sys.symmetry().order(),
        classical.grid_steps
    );
    (fast, classical)
}
