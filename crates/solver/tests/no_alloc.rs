//! No allocation inside a step: a counting global allocator around `Simulation::step`
//! after warm-up, on 1 and 2 threads, for scenes that use the walls, the void band, gravity,
//! periodic faces, the adjoint stress force and clamped regions. The allocator counts only on
//! the threads of this test's pools (a thread-local flag their start handler sets), so the other
//! tests of the binary, running beside it, are not counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use mpfv_solver::scene::{Reconstruction, TimeIntegrator, TransferFit, TransferSpec};
use mpfv_solver::{with_sim, AnySimulation, NoFields, Scene};

use crate::common;
use common::{filled_periodic_2d, scene_file};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted: the workers of this test's pools.
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

/// Counts one allocation if this thread is counted (never on a thread being torn down).
fn count() {
    if COUNTED.try_with(|c| c.get()).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations during `steps` steps after `warm` warm-up steps.
fn allocations_in_steps(
    scene: &Scene,
    pool: &rayon::ThreadPool,
    warm: usize,
    steps: usize,
) -> usize {
    pool.install(|| {
        let mut sim = AnySimulation::new(scene, &NoFields).unwrap();
        with_sim!(&mut sim, s => {
            for _ in 0..warm {
                let dt = s.stable_dt();
                s.step(dt).unwrap();
            }
            let before = ALLOCATIONS.load(Ordering::SeqCst);
            for _ in 0..steps {
                let dt = s.stable_dt();
                s.step(dt).unwrap();
            }
            ALLOCATIONS.load(Ordering::SeqCst) - before
        })
    })
}

#[test]
fn a_step_does_not_allocate() {
    let scenes = [
        (
            "bench_block_1d.json",
            scene_file("bench_block_1d.json", Some(64), None),
        ),
        (
            "bench_block_2d.json",
            scene_file("bench_block_2d.json", Some(24), None),
        ),
        (
            "bench_block_3d.json",
            scene_file("bench_block_3d.json", Some(10), None),
        ),
        ("periodic 2D", filled_periodic_2d(1.0)),
        (
            "cantilever_2d.json",
            scene_file("cantilever_2d.json", None, None),
        ),
        ("bench_block_2d.json, second-order options", {
            let mut s = scene_file("bench_block_2d.json", Some(24), None);
            s.scheme.time_integrator = Some(TimeIntegrator::Verlet);
            s.scheme.reconstruction = Some(Reconstruction::VanLeer);
            s.scheme.transfer = Some(TransferSpec {
                fit: Some(TransferFit::Linear),
                ..TransferSpec::default()
            });
            s
        }),
    ];
    // The pools live through the whole test: a pool's threads starting or shutting down
    // allocate, and the counter sees each of their threads.
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .start_handler(|_| COUNTED.with(|c| c.set(true)))
                .build()
                .unwrap()
        })
        .collect();
    // Every worker started (a starting thread allocates) before anything is counted.
    for pool in &pools {
        pool.broadcast(|_| ());
    }
    // The counter sees the pools' threads: an allocation there is counted.
    for pool in &pools {
        let seen = pool.install(|| {
            let before = ALLOCATIONS.load(Ordering::SeqCst);
            let v: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
            drop(v);
            ALLOCATIONS.load(Ordering::SeqCst) - before
        });
        assert_eq!(
            seen, 1,
            "the counter must see an allocation on the pool's threads"
        );
    }
    let mut failures = Vec::new();
    for (name, s) in &scenes {
        for pool in &pools {
            let threads = pool.current_num_threads();
            let n = allocations_in_steps(s, pool, 5, 20);
            if n > 0 {
                failures.push(format!(
                    "{name}, {threads} thread(s): {n} allocations in 20 steps"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
