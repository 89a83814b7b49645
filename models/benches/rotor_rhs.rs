//! Where the run time of a rotor trim goes, on the columns of a Jacobian chunk (each
//! perturbed by the forward-difference step):
//!
//! - `rotor_rhs_block/M`: one right-hand side of a block of CHUNK_WIDTH columns at
//!   M = 94, 262, 430 and 1881, with its throughput in estimated floating-point operations
//!   (the flop model of `flops` below: dense wake products, the gain factorization and one
//!   refinement, ~150 per blade element), i.e. "Gelem/s" = GFLOP/s;
//! - `rhs_vs_harmonics/Mh`: the same at Q = 4, E = 10 for Mh = 1 … 19;
//! - `chunk_over_dt/M`: one chunk integrated across ΔT = 2π/Q with RK4 at the shipped
//!   cases' steps (what a worker does per task);
//! - `rotor_tangent_block/M`, `tangent_chunk_over_dt/M`: the same for a tangent chunk
//!   (the point and CHUNK_WIDTH directions of an exact Jacobian);
//! - `faer_matmul/n`: this machine's rate for faer's dense product (n × n times n × 8 and
//!   n × n × n, sequential), the reference the GFLOP/s above compare with.
//!
//! - `body_overhead`, `rotorcraft_overhead`: what a moving support and what several rotors
//!   on one body add.
//!
//! `cargo bench -p floquet-models --bench rotor_rhs` (one group: `-- body_overhead`)

use criterion::measurement::WallTime;
use criterion::{
    criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion, Throughput,
};
use floquet_models::rotor::body::{BodyAxis, BodyDof, BodyParams};
use floquet_models::rotor::elastic::ElasticParams;
use floquet_models::rotor::{BladeModel, Rotor, RotorParams};
use floquet_shared::columns::{
    integrate_chunk, integrate_tangent_chunk, ChunkWorkspace, IntegrationPlan, CHUNK_WIDTH,
};
use floquet_shared::faer::linalg::matmul::matmul;
use floquet_shared::faer::{Accum, Mat, MatMut, MatRef, Par};
use floquet_shared::integrate::{Grid, Method};
use floquet_shared::system::PeriodicSystem;

fn rotor(q: usize, e: usize, mh: usize) -> Rotor {
    Rotor::new(RotorParams {
        blades: q,
        elements: e,
        wake_harmonics: mh,
        ..RotorParams::default()
    })
}

/// (Q, E, Mh) of M = 94, 262, 430 (the shipped paper cases) and 1881 (Mh = 40, the limit).
const SIZES: [(usize, usize, usize); 4] = [(3, 5, 1), (3, 16, 2), (4, 10, 19), (4, 50, 40)];

/// Estimated flops of one block right-hand side: λ = S X_w and τ = Sᵀ f (2·QE·Nw·w each),
/// per gain matrix of order n the fill (n²), LU (2n³/3), first solve and one refinement
/// (3 · 2n²·w), and ~150 per blade element and column.
fn flops(r: &Rotor, w: usize) -> u64 {
    let p = r.params();
    let qe = p.blades * p.elements;
    let nw = r.wake_states();
    let ph_n = |mh: usize| {
        let mut c = 0;
        let mut s = 0;
        for m in 0..=mh {
            let k = (mh - m) / 2 + 1;
            c += k;
            if m > 0 {
                s += k;
            }
        }
        (c, s)
    };
    let (nc, ns) = ph_n(p.wake_harmonics);
    let gain = |n: usize| n * n + 2 * n * n * n / 3 + 3 * 2 * n * n * w;
    (4 * qe * nw * w + gain(nc) + gain(ns) + 150 * qe * w) as u64
}

/// A Jacobian chunk: column j perturbs one state or control by the forward-difference
/// step, and (as later in a step, once the perturbation has reached the mean inflow) its
/// first wake state slightly, so the skew X differs from column 0's.
fn chunk(r: &Rotor) -> (Vec<f64>, Vec<f64>) {
    let n = r.states();
    // The first wake state (the body's states, if any, follow the wake's).
    let wake0 = r.params().blades * r.states_per_blade();
    let (x0, c0) = r.initial_guess();
    let mut x: Vec<f64> = Vec::with_capacity(n * CHUNK_WIDTH);
    let mut cc: Vec<f64> = Vec::with_capacity(4 * CHUNK_WIDTH);
    for j in 0..CHUNK_WIDTH {
        let mut xj = x0.clone();
        let mut cj = c0.clone();
        match j {
            0 => {}
            1 => xj[wake0] += 1e-7,
            7 => cj[0] += 1e-7,
            _ => xj[j * 3 % n] += 1e-7,
        }
        if j > 0 && r.wake_states() > 0 {
            xj[wake0] *= 1.0 + 1e-9 * j as f64;
        }
        x.extend(xj);
        cc.extend(cj);
    }
    (x, cc)
}

/// One block right-hand side of the Jacobian chunk of `r`, at a new azimuth each call (as
/// in an integration).
fn bench_block(g: &mut BenchmarkGroup<'_, WallTime>, id: BenchmarkId, r: &Rotor) {
    let n = r.states();
    let (x, cc) = chunk(r);
    let mut dx = vec![0.0; n * CHUNK_WIDTH];
    let mut h = vec![0.0; 5 * CHUNK_WIDTH];
    let mut ws = r.workspace(CHUNK_WIDTH);
    let mut t = 0.0;
    g.bench_function(id, |b| {
        b.iter(|| {
            t += 1e-3;
            r.rhs_block(
                t,
                MatRef::from_column_major_slice(&x, n, CHUNK_WIDTH),
                MatRef::from_column_major_slice(&cc, 4, CHUNK_WIDTH),
                MatMut::from_column_major_slice_mut(&mut dx, n, CHUNK_WIDTH),
                MatMut::from_column_major_slice_mut(&mut h, 5, CHUNK_WIDTH),
                &mut ws,
            );
        })
    });
}

fn rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("rotor_rhs_block");
    for (q, e, mh) in SIZES {
        let r = rotor(q, e, mh);
        let n = r.states();
        let m = n + 4;
        g.throughput(Throughput::Elements(flops(&r, CHUNK_WIDTH)));
        bench_block(&mut g, BenchmarkId::new("M", m), &r);
    }
    g.finish();
}

/// The cost of a block right-hand side against the wake harmonics Mh at Q = 4, E = 10 (the
/// wake order grows as Mh²/2; the exponent of the time in Mh is fitted in docs/paper.md).
fn rhs_vs_harmonics(c: &mut Criterion) {
    let mut g = c.benchmark_group("rhs_vs_harmonics");
    for mh in [1, 3, 7, 11, 15, 19] {
        bench_block(&mut g, BenchmarkId::new("Mh", mh), &rotor(4, 10, mh));
    }
    g.finish();
}

fn chunk_over_dt(c: &mut Criterion) {
    let mut g = c.benchmark_group("chunk_over_dt");
    g.sample_size(10);
    // Steps per rev of the shipped cases: 720 (M = 94), 360 (M = 262, 430).
    for ((q, e, mh), spr) in SIZES[..3].iter().zip([720, 360, 360]) {
        let r = rotor(*q, *e, *mh);
        let n = r.states();
        let m = n + 4;
        let (x, cc) = chunk(&r);
        let s: Vec<f64> = (0..CHUNK_WIDTH)
            .flat_map(|j| {
                x[j * n..(j + 1) * n]
                    .iter()
                    .chain(&cc[j * 4..(j + 1) * 4])
                    .copied()
                    .collect::<Vec<f64>>()
            })
            .collect();
        let dt = 2.0 * std::f64::consts::PI / *q as f64;
        let plan = IntegrationPlan {
            method: Method::Rk4,
            grid: Grid::uniform(0.0, dt, spr / q),
        };
        let mut cw = ChunkWorkspace::new(&r);
        let mut out = vec![0.0; (n + 5) * CHUNK_WIDTH];
        g.throughput(Throughput::Elements(
            flops(&r, CHUNK_WIDTH) * 4 * (spr / q) as u64,
        ));
        g.bench_with_input(BenchmarkId::new("M", m), &m, |b, _| {
            b.iter(|| integrate_chunk(&r, &plan, &s, 0, CHUNK_WIDTH, &mut cw, &mut out).unwrap())
        });
    }
    g.finish();
}

/// Estimated flops of one tangent right-hand side (point + L = CHUNK_WIDTH directions) in
/// the steady state of a batch: the two wake products over 1 + L columns, per gain matrix
/// the solve of 1 + L columns, L′y₀ and its solve (4n²) with the factorization cached, and
/// the dual blade loop at ~150 operations per element, each costing 1 + 2L flops.
fn tangent_flops(r: &Rotor) -> u64 {
    let p = r.params();
    let qe = p.blades * p.elements;
    let nw = r.wake_states();
    let w = 1 + CHUNK_WIDTH;
    let (mut nc, mut ns) = (0, 0);
    for m in 0..=p.wake_harmonics {
        let k = (p.wake_harmonics - m) / 2 + 1;
        nc += k;
        if m > 0 {
            ns += k;
        }
    }
    if nw == 0 {
        (nc, ns) = (0, 0);
    }
    let gain = |n: usize| 2 * n * n * w + 4 * n * n;
    (4 * qe * nw * w + gain(nc) + gain(ns) + 150 * qe * (1 + 2 * CHUNK_WIDTH)) as u64
}

/// The tangent chunk of `r`: its point (column 0 of [`chunk`]) and CHUNK_WIDTH unit
/// directions, states first, then the controls (as in a Jacobian batch).
fn tangent_chunk(r: &Rotor) -> (Vec<f64>, Vec<f64>) {
    let n = r.states();
    let (x, cc) = chunk(r);
    let w = 1 + CHUNK_WIDTH;
    let mut xt = vec![0.0; n * w];
    let mut ct = vec![0.0; 4 * w];
    xt[..n].copy_from_slice(&x[..n]);
    ct[..4].copy_from_slice(&cc[..4]);
    for j in 1..w {
        let i = (j * 37) % (n + 4);
        if i < n {
            xt[j * n + i] = 1.0;
        } else {
            ct[j * 4 + i - n] = 1.0;
        }
    }
    (xt, ct)
}

/// One tangent right-hand side (the point and CHUNK_WIDTH directions, what an exact
/// Jacobian integrates) at M = 94, 262, 430, with [`tangent_flops`] as its throughput.
fn tangent_rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("rotor_tangent_block");
    for (q, e, mh) in SIZES[..3].iter().copied() {
        let r = rotor(q, e, mh);
        g.throughput(Throughput::Elements(tangent_flops(&r)));
        bench_tangent(&mut g, BenchmarkId::new("M", r.states() + 4), &r);
    }
    g.finish();
}

fn bench_tangent(g: &mut BenchmarkGroup<'_, WallTime>, id: BenchmarkId, r: &Rotor) {
    let n = r.states();
    let w = 1 + CHUNK_WIDTH;
    let (x, cc) = tangent_chunk(r);
    let mut dx = vec![0.0; n * w];
    let mut h = vec![0.0; 5 * w];
    let mut ws = r.workspace(w);
    let mut t = 0.0;
    g.bench_function(id, |b| {
        b.iter(|| {
            t += 1e-3;
            r.tangent_block(
                t,
                MatRef::from_column_major_slice(&x, n, w),
                MatRef::from_column_major_slice(&cc, 4, w),
                MatMut::from_column_major_slice_mut(&mut dx, n, w),
                MatMut::from_column_major_slice_mut(&mut h, 5, w),
                &mut ws,
            );
        })
    });
}

/// The benches' support: every degree of freedom, mass (or inertia) 100, 0.5 per rev, 2 %.
fn every_dof() -> Vec<BodyDof> {
    BodyAxis::ALL
        .iter()
        .map(|&axis| BodyDof {
            axis,
            mass: 100.0,
            frequency: 0.5,
            damping: 0.02,
        })
        .collect()
}

/// What a moving support with every degree of freedom (docs/rotor-body.md) adds to the
/// value and tangent right-hand sides of the rigid rotor at M = 94 and 430 and the elastic
/// one at M = 166: `fixed` and `body` per model, one run, so the ratio is read off one
/// report.
fn body_overhead(c: &mut Criterion) {
    let mut g = c.benchmark_group("body_overhead");
    let rigid = |(q, e, mh): (usize, usize, usize)| RotorParams {
        blades: q,
        elements: e,
        wake_harmonics: mh,
        ..RotorParams::default()
    };
    // elastic-q3-e8-h2: 3 + 2 + 1 modes, ONERA, Peters-He Mh = 2 (M = 166).
    let elastic = RotorParams {
        blades: 3,
        elements: 8,
        wake_harmonics: 2,
        blade_model: BladeModel::Elastic,
        elastic: ElasticParams {
            flap_modes: 3,
            lag_modes: 2,
            torsion_modes: 1,
            ..ElasticParams::default()
        },
        ..RotorParams::default()
    };
    for (kind, base) in [
        ("rigid", rigid(SIZES[0])),
        ("rigid", rigid(SIZES[2])),
        ("elastic", elastic),
    ] {
        let fixed = Rotor::new(base.clone());
        let body = Rotor::new(RotorParams {
            body: Some(BodyParams {
                height: 0.25,
                dofs: every_dof(),
            }),
            ..base
        });
        let m = fixed.states() + 4;
        let id = |what: &str| BenchmarkId::new(format!("{what}/{kind}/M"), m);
        bench_block(&mut g, id("value/fixed"), &fixed);
        bench_block(&mut g, id("value/body"), &body);
        bench_tangent(&mut g, id("tangent/fixed"), &fixed);
        bench_tangent(&mut g, id("tangent/body"), &body);
    }
    g.finish();
}

/// A chunk of any system: its initial guess in every column, column j > 0 with one state
/// (or control) moved by the forward-difference step, and its tangent chunk (the point and
/// CHUNK_WIDTH unit directions).
fn any_chunk<S: PeriodicSystem>(sys: &S) -> [(Vec<f64>, Vec<f64>); 2] {
    let (n, nc) = (sys.states(), sys.controls());
    let (x0, c0) = sys.initial_guess();
    let (mut x, mut cc) = (Vec::new(), Vec::new());
    for j in 0..CHUNK_WIDTH {
        let (mut xj, cj) = (x0.clone(), c0.clone());
        if j > 0 {
            xj[j * 3 % n] += 1e-7;
        }
        x.extend(xj);
        cc.extend(cj);
    }
    let w = 1 + CHUNK_WIDTH;
    let (mut xt, mut ct) = (vec![0.0; n * w], vec![0.0; nc * w]);
    xt[..n].copy_from_slice(&x0);
    ct[..nc].copy_from_slice(&c0);
    for j in 1..w {
        let i = (j * 37) % (n + nc);
        if i < n {
            xt[j * n + i] = 1.0;
        } else {
            ct[j * nc + i - n] = 1.0;
        }
    }
    [(x, cc), (xt, ct)]
}

/// One value (`tangent` false) or tangent block right-hand side of any system.
fn bench_any<S: PeriodicSystem>(
    g: &mut BenchmarkGroup<'_, WallTime>,
    id: BenchmarkId,
    sys: &S,
    tangent: bool,
) {
    let (n, nc, k) = (sys.states(), sys.controls(), sys.trim_integrands());
    let [value, tan] = any_chunk(sys);
    let (w, (x, cc)) = if tangent {
        (1 + CHUNK_WIDTH, tan)
    } else {
        (CHUNK_WIDTH, value)
    };
    let mut dx = vec![0.0; n * w];
    let mut h = vec![0.0; k * w];
    let mut ws = sys.workspace(w);
    let mut t = 0.0;
    g.bench_function(id, |b| {
        b.iter(|| {
            t += 1e-3;
            let args = (
                MatRef::from_column_major_slice(&x, n, w),
                MatRef::from_column_major_slice(&cc, nc, w),
                MatMut::from_column_major_slice_mut(&mut dx, n, w),
                MatMut::from_column_major_slice_mut(&mut h, k, w),
            );
            if tangent {
                sys.tangent_block(t, args.0, args.1, args.2, args.3, &mut ws);
            } else {
                sys.rhs_block(t, args.0, args.1, args.2, args.3, &mut ws);
            }
        })
    });
}

/// What composing rotors into a rotorcraft costs (docs/rotorcraft.md): a coaxial pair of
/// three-bladed ONERA + Peters-He rotors (E = 10, Mh = 4) against the two rotors alone, both
/// without a body (`pair/fixed` against `upper/fixed` + `lower/fixed`) and on a body with
/// x, y, roll and pitch (`pair/body` against each rotor on its own such body), value and
/// tangent right-hand sides, one run.
fn rotorcraft_overhead(c: &mut Criterion) {
    use floquet_models::rotorcraft::{RotorPlacement, Rotorcraft, RotorcraftParams};
    use floquet_shared::permutation::Ratio;
    let mut g = c.benchmark_group("rotorcraft_overhead");
    let own = RotorParams {
        blades: 3,
        elements: 10,
        wake_harmonics: 4,
        advance_ratio: 0.2,
        weight_coefficient: 0.0025,
        ..RotorParams::default()
    };
    let dofs = every_dof();
    let craft = |dofs: Vec<BodyDof>| {
        let place = |name: &str, speed: i64, z: f64| RotorPlacement {
            name: name.into(),
            speed: Ratio::int(speed),
            position: [0.0, 0.0, z],
            shaft: [0.0, 0.0, 1.0],
            radius: 1.0,
            mass: 1.0,
            start: None,
            rotor: own.clone(),
        };
        Rotorcraft::try_new(RotorcraftParams {
            rotors: vec![place("upper", 1, 0.09), place("lower", -1, -0.09)],
            advance_ratio: 0.2,
            body: dofs,
            interference: None,
        })
        .expect("valid")
    };
    let alone = |height: f64, body: bool| {
        Rotor::new(RotorParams {
            body: body.then(|| BodyParams {
                height,
                dofs: dofs.clone(),
            }),
            ..own.clone()
        })
    };
    for tangent in [false, true] {
        let kind = if tangent { "tangent" } else { "value" };
        let id = |what: &str| BenchmarkId::new(format!("{kind}/{what}"), "coaxial");
        bench_any(&mut g, id("pair/fixed"), &craft(Vec::new()), tangent);
        bench_any(&mut g, id("upper/fixed"), &alone(0.09, false), tangent);
        bench_any(&mut g, id("lower/fixed"), &alone(-0.09, false), tangent);
        bench_any(&mut g, id("pair/body"), &craft(dofs.clone()), tangent);
        bench_any(&mut g, id("upper/body"), &alone(0.09, true), tangent);
        bench_any(&mut g, id("lower/body"), &alone(-0.09, true), tangent);
    }
    g.finish();
}

/// One tangent chunk integrated across ΔT (a worker's task in an exact Jacobian batch). The
/// gain factorizations of the point's trajectory are cached per worker
/// (`gain_solve::FactorCache`), so after the first chunk of a batch every chunk reuses
/// them: this is the steady state.
fn tangent_chunk_over_dt(c: &mut Criterion) {
    let mut g = c.benchmark_group("tangent_chunk_over_dt");
    g.sample_size(10);
    for ((q, e, mh), spr) in SIZES[..3].iter().zip([720, 360, 360]) {
        let r = rotor(*q, *e, *mh);
        let n = r.states();
        let w = 1 + CHUNK_WIDTH;
        let (xt, ct) = tangent_chunk(&r);
        let col = |j: usize| -> Vec<f64> {
            xt[j * n..(j + 1) * n]
                .iter()
                .chain(&ct[j * 4..(j + 1) * 4])
                .copied()
                .collect()
        };
        let base = col(0);
        let dirs: Vec<f64> = (1..w).flat_map(col).collect();
        let dt = 2.0 * std::f64::consts::PI / *q as f64;
        let plan = IntegrationPlan {
            method: Method::Rk4,
            grid: Grid::uniform(0.0, dt, spr / q),
        };
        let mut cw = ChunkWorkspace::new(&r);
        let mut out = vec![0.0; (n + 5) * CHUNK_WIDTH];
        g.throughput(Throughput::Elements(
            tangent_flops(&r) * 4 * (spr / q) as u64,
        ));
        g.bench_with_input(BenchmarkId::new("M", n + 4), &n, |b, _| {
            b.iter(|| {
                integrate_tangent_chunk(&r, &plan, &base, &dirs, 0, &mut cw, &mut out).unwrap()
            })
        });
    }
    g.finish();
}

fn faer_rate(c: &mut Criterion) {
    let mut g = c.benchmark_group("faer_matmul");
    for (n, k) in [(110, CHUNK_WIDTH), (256, 256)] {
        let a = Mat::from_fn(n, n, |i, j| ((i * 7 + j) as f64).sin());
        let b = Mat::from_fn(n, k, |i, j| ((i + 3 * j) as f64).cos());
        let mut out = Mat::<f64>::zeros(n, k);
        g.throughput(Throughput::Elements((2 * n * n * k) as u64));
        g.bench_with_input(BenchmarkId::new(format!("{n}x{n}x"), k), &k, |bch, _| {
            bch.iter(|| {
                matmul(
                    out.as_mut(),
                    Accum::Replace,
                    a.as_ref(),
                    b.as_ref(),
                    1.0,
                    Par::Seq,
                )
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = rhs, rhs_vs_harmonics, chunk_over_dt, tangent_rhs, tangent_chunk_over_dt, faer_rate, body_overhead, rotorcraft_overhead
}
criterion_main!(benches);
