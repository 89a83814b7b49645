//! One right-hand-side evaluation of a block of CHUNK_WIDTH columns of the rotor model
//! at M = 94, 430 and 1966 (where the run time of a trim goes), on the columns of a
//! Jacobian chunk (each perturbed by the forward-difference step).
//!
//! `cargo bench -p floquet-shared --bench rotor_rhs`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use floquet_shared::columns::CHUNK_WIDTH;
use floquet_shared::faer::{MatMut, MatRef};
use floquet_shared::models::rotor::{Rotor, RotorParams};
use floquet_shared::system::PeriodicSystem;

fn rotor(q: usize, e: usize, mh: usize) -> Rotor {
    Rotor::new(RotorParams {
        blades: q,
        elements: e,
        wake_harmonics: mh,
        ..RotorParams::default()
    })
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("rotor_rhs_block");
    // M = 94, 430, and 1966 = 4(4 + 5·50) + 946 + 4 (Q = 4, E = 50, Mh = 42).
    for (q, e, mh) in [(3, 5, 1), (4, 10, 19), (4, 50, 42)] {
        let r = rotor(q, e, mh);
        let n = r.states();
        let m = n + 4;
        let (x0, c0) = r.initial_guess();
        // A Jacobian chunk: column j perturbs one state (the wake's first state for j = 1,
        // which moves the skew X) or control by the forward-difference step.
        let mut x: Vec<f64> = Vec::with_capacity(n * CHUNK_WIDTH);
        let mut cc: Vec<f64> = Vec::with_capacity(4 * CHUNK_WIDTH);
        for j in 0..CHUNK_WIDTH {
            let mut xj = x0.clone();
            let mut cj = c0.clone();
            match j {
                0 => {}
                1 => xj[n - r.wake_states()] += 1e-7,
                7 => cj[0] += 1e-7,
                _ => xj[j * 3 % n] += 1e-7,
            }
            // Later in a step every perturbation has reached the mean inflow (and the skew
            // X): each column's differs from column 0's.
            if j > 0 && r.wake_states() > 0 {
                xj[n - r.wake_states()] *= 1.0 + 1e-9 * j as f64;
            }
            x.extend(xj);
            cc.extend(cj);
        }
        let mut dx = vec![0.0; n * CHUNK_WIDTH];
        let mut h = vec![0.0; 5 * CHUNK_WIDTH];
        let mut ws = r.workspace(CHUNK_WIDTH);
        let mut t = 0.0;
        g.bench_with_input(BenchmarkId::new("M", m), &m, |b, _| {
            b.iter(|| {
                t += 1e-3; // a new azimuth each call, as in an integration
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
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
