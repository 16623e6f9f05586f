//! Full-step throughput in 1D, 2D and 3D: marker-steps per second and
//! cell-steps per second of `Simulation::step`, all phases, on 1 and 2 threads, and the share of
//! each phase from the solver's own phase timers. Targets live here, not in tests: the issue's
//! 2D target is 25 million marker-steps/s at 256² cells, 4 markers per cell, 2 threads.
//!
//! `cargo bench -p mpfv-solver --bench step`
//!
//! Measured (2 cores): 2D 256², 168,100 markers: 1.39 M marker-steps/s on 1 thread and 2.87 M
//! on 2 at first, the marker → mesh transfer 51–57% of the step (74–78% in 3D); with the IDW
//! weight's `powf(2)` as a product, 2.14 M and 3.63 M; with the transfer visiting only the
//! neighbour cells within R, the marker update's D×D Cayley inverse and shared invariants, and
//! the sort in parallel: 4.30 M and 6.14 M; with the per-cell passes in parallel by rows, the
//! markers' current volume stored and the sort reordering in place: 4.77 M (35.2 ms) and 8.60 M
//! (19.5 ms), 1.80× (target 25 M: not met). Per-phase figures:
//! `cargo bench -p mpfv-solver --bench phases`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

mod common;
use common::{scene, warmed};

fn bench_step(c: &mut Criterion, dim: usize, n: usize) {
    let scene = scene(dim, n);
    for threads in [1, 2] {
        let (pool, mut sim) = warmed(&scene, threads);
        let (cells, markers) = sim.sizes();
        let mut group = c.benchmark_group(format!("step_{dim}d_{n}^{dim}"));
        group.sample_size(10);
        group.throughput(Throughput::Elements(markers as u64));
        group.bench_function(format!("{threads}_threads_marker_steps"), |b| {
            b.iter(|| pool.install(|| sim.step_toward(1.0, &mut |_| {}).unwrap()))
        });
        group.finish();
        let t = sim.timings();
        let total = t.total();
        eprintln!(
            "{dim}D {n}^{dim}: {cells} cells, {markers} markers, {threads} thread(s): phases sort {:.0}%, transfer {:.0}%, boundaries {:.0}%, residual {:.0}%, update {:.0}%, markers {:.0}%, diagnostics {:.0}%",
            100.0 * t.sort / total,
            100.0 * t.transfer / total,
            100.0 * t.boundaries / total,
            100.0 * t.residual / total,
            100.0 * t.update / total,
            100.0 * t.markers / total,
            100.0 * t.diagnostics / total,
        );
    }
}

fn steps(c: &mut Criterion) {
    bench_step(c, 1, 4096);
    bench_step(c, 2, 256);
    bench_step(c, 3, 32);
}

criterion_group!(benches, steps);
criterion_main!(benches);
