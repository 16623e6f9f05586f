//! Full-step throughput in 1D, 2D and 3D (issue 5, first slice): marker-steps per second and
//! cell-steps per second of `Simulation::step`, all phases, on 1 and 2 threads, and the share of
//! each phase from the solver's own phase timers. Targets live here, not in tests: the issue's
//! 2D target is 25 million marker-steps/s at 256² cells, 4 markers per cell, 2 threads.
//!
//! `cargo bench -p mpfv-solver --bench step`
//!
//! Measured (2 cores): 2D 256², 168,100 markers: 1.39 M marker-steps/s on 1 thread and 2.87 M
//! on 2 at first, the marker → mesh transfer 51–57% of the step (74–78% in 3D); with the IDW
//! weight's `powf(2)` as a product, 2.14 M and 3.63 M (target 25 M: not met).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mpfv_solver::{AnySimulation, NoFields, Scene};

/// A block of solid filling most of the domain, moving and under gravity (every phase works):
/// `n` cells per axis, 2 markers per cell per axis.
fn scene(dim: usize, n: usize) -> Scene {
    let v = |x: f64| vec![x; dim];
    let mut g = vec![0.0; dim];
    g[dim - 1] = -9.81;
    let mut vel = vec![0.0; dim];
    vel[0] = 1.0;
    let faces: Vec<(String, &str)> = ["x", "y", "z"][..dim]
        .iter()
        .flat_map(|a| {
            [
                (format!("{a}_min"), "no_slip"),
                (format!("{a}_max"), "no_slip"),
            ]
        })
        .collect();
    let boundaries: serde_json::Map<String, serde_json::Value> =
        faces.into_iter().map(|(k, f)| (k, f.into())).collect();
    let j = serde_json::json!({
        "dimension": dim,
        "domain": { "min": v(0.0), "max": v(1.0), "cells": vec![n; dim] },
        "boundaries": boundaries,
        "bodies": [{ "shape": { "box": { "min": v(0.1), "max": v(0.9) } },
                     "material": { "model": "neo_hookean", "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 },
                     "velocity": vel }],
        "markers_per_cell": 2,
        "body_force": { "gravity": g },
        "end_time": 1.0
    });
    Scene::from_json(&j.to_string()).expect("bench scene")
}

fn bench_step(c: &mut Criterion, dim: usize, n: usize) {
    let scene = scene(dim, n);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut sim = pool.install(|| AnySimulation::new(&scene, &NoFields).unwrap());
        let (cells, markers) = sim.sizes();
        // A few steps first: the void band and history buffers settle.
        pool.install(|| {
            for _ in 0..3 {
                sim.step_toward(1.0, &mut |_| {}).unwrap();
            }
        });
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
