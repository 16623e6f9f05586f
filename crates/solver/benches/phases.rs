//! Per-phase throughput: each phase of the step run alone on the state of a running
//! simulation (`Simulation::run_phase`), in 1D, 2D and 3D, on 1 and 2 threads. Criterion reports
//! marker-steps per second (elements = markers); after each phase the cell-steps per second are
//! printed from the same kind of timing. `sort` re-sorts markers that are already sorted (the
//! common case between cell crossings: the reorder is skipped); in a step it also reorders the
//! markers that changed cell.
//!
//! `cargo bench -p mpfv-solver --bench phases`

use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mpfv_solver::Phase;

mod common;
use common::{scene, warmed};

const PHASES: [(Phase, &str); 7] = [
    (Phase::Sort, "sort"),
    (Phase::Transfer, "transfer"),
    (Phase::Advection, "advection"),
    (Phase::StressDivergence, "stress_divergence"),
    (Phase::TimeUpdate, "time_update"),
    (Phase::Gradient, "gradient"),
    (Phase::MarkerUpdate, "marker_update"),
];

fn bench_phases(c: &mut Criterion, dim: usize, n: usize) {
    let scene = scene(dim, n);
    for threads in [1, 2] {
        let (pool, mut sim) = warmed(&scene, threads);
        let (cells, markers) = sim.sizes();
        // A small step for the marker update, so that repeated calls barely move the markers.
        let dt = 1e-3 * sim.stable_dt();
        let mut group = c.benchmark_group(format!("phase_{dim}d_{n}^{dim}_{threads}_threads"));
        group.sample_size(10);
        group.throughput(Throughput::Elements(markers as u64));
        for (phase, name) in PHASES {
            group.bench_function(name, |b| {
                b.iter(|| pool.install(|| sim.run_phase(phase, dt).unwrap()))
            });
            let reps = 5;
            let t0 = Instant::now();
            pool.install(|| {
                for _ in 0..reps {
                    sim.run_phase(phase, dt).unwrap();
                }
            });
            let per = t0.elapsed().as_secs_f64() / reps as f64;
            eprintln!(
                "{dim}D {n}^{dim}, {threads} thread(s), {name}: {:.3} ms, {:.1} M cell-steps/s, {:.1} M marker-steps/s",
                per * 1e3,
                cells as f64 / per / 1e6,
                markers as f64 / per / 1e6
            );
        }
        group.finish();
    }
}

fn phases(c: &mut Criterion) {
    bench_phases(c, 1, 4096);
    bench_phases(c, 2, 256);
    bench_phases(c, 3, 32);
}

criterion_group!(benches, phases);
criterion_main!(benches);
