//! No heap allocation in the hot path: after a warm-up call, a rotor right-hand side of a
//! block (every inflow model, ONERA and quasi-steady aerodynamics, √3 and momentum mean
//! inflow) and a whole chunk integration allocate nothing. Counted per thread (tests run
//! in parallel) by a global allocator of this test binary only.

use floquet_models::rotor::elastic::ElasticParams;
use floquet_models::rotor::{Aerodynamics, BladeModel, Inflow, MeanInflow, Rotor, RotorParams};
use floquet_shared::columns::{integrate_chunk, ChunkWorkspace, IntegrationPlan, CHUNK_WIDTH};
use floquet_shared::faer::{MatMut, MatRef};
use floquet_shared::integrate::{Grid, Method};
use floquet_shared::system::PeriodicSystem;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    ALLOCATIONS.with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

fn rotors() -> Vec<(String, Rotor)> {
    let mut v = Vec::new();
    for inflow in [
        Inflow::PetersHe,
        Inflow::PittPeters,
        Inflow::DynamicUniform,
        Inflow::Frozen,
    ] {
        for aero in [Aerodynamics::Onera, Aerodynamics::QsLinear] {
            for mean in [MeanInflow::Sqrt3, MeanInflow::Momentum] {
                if mean == MeanInflow::Momentum && inflow != Inflow::PetersHe {
                    continue;
                }
                for blade in [BladeModel::FlapLag, BladeModel::Elastic] {
                    let p = RotorParams {
                        blades: 3,
                        elements: 5,
                        inflow,
                        aerodynamics: aero,
                        mean_inflow: mean,
                        wake_harmonics: 3,
                        blade_model: blade,
                        elastic: ElasticParams {
                            flap_modes: 3,
                            precone: 0.02,
                            ..ElasticParams::default()
                        },
                        ..RotorParams::default()
                    };
                    v.push((
                        format!("{blade:?} {inflow:?} {aero:?} {mean:?}"),
                        Rotor::new(p),
                    ));
                }
            }
        }
    }
    v
}

#[test]
fn the_rotor_right_hand_side_allocates_nothing() {
    // The counter sees an allocation when there is one.
    assert_eq!(
        allocations_during(|| {
            std::hint::black_box(vec![1u8; 10]);
        }),
        1
    );
    for (name, r) in rotors() {
        let n = r.states();
        for width in [1, CHUNK_WIDTH] {
            let (x0, c0) = r.initial_guess();
            let x: Vec<f64> = (0..width)
                .flat_map(|j| x0.iter().map(move |v| v + 1e-7 * j as f64))
                .collect();
            let c: Vec<f64> = (0..width).flat_map(|_| c0.iter().copied()).collect();
            let mut dx = vec![0.0; n * width];
            let mut h = vec![0.0; 5 * width];
            let mut ws = r.workspace(width);
            let mut call = |t: f64| {
                r.rhs_block(
                    t,
                    MatRef::from_column_major_slice(&x, n, width),
                    MatRef::from_column_major_slice(&c, 4, width),
                    MatMut::from_column_major_slice_mut(&mut dx, n, width),
                    MatMut::from_column_major_slice_mut(&mut h, 5, width),
                    &mut ws,
                )
            };
            call(0.0); // warm-up: faer's and the solver's scratch
            let count = allocations_during(|| {
                for k in 1..=20 {
                    call(0.01 * k as f64);
                }
            });
            assert_eq!(
                count, 0,
                "{name}, width {width}: {count} allocations in 20 calls"
            );
        }
    }
}

#[test]
fn a_chunk_integration_allocates_nothing_after_the_first() {
    let r = Rotor::new(RotorParams {
        blades: 3,
        elements: 5,
        wake_harmonics: 2,
        ..RotorParams::default()
    });
    let (x0, c0) = r.initial_guess();
    let rows = x0.len() + c0.len();
    let s: Vec<f64> = (0..CHUNK_WIDTH)
        .flat_map(|_| x0.iter().chain(&c0).copied())
        .collect();
    let plan = IntegrationPlan {
        method: Method::Rk4,
        grid: Grid::uniform(0.0, 2.0, 16),
    };
    let mut cw = ChunkWorkspace::new(&r);
    let mut out = vec![0.0; (r.states() + 5) * CHUNK_WIDTH];
    integrate_chunk(&r, &plan, &s, 0, CHUNK_WIDTH, &mut cw, &mut out).unwrap();
    let count = allocations_during(|| {
        integrate_chunk(&r, &plan, &s, 0, CHUNK_WIDTH, &mut cw, &mut out).unwrap();
    });
    assert_eq!(count, 0, "{count} allocations in a chunk of {} rows", rows);
}
