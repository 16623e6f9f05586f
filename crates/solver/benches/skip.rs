//! What the step skips when a scene does not need it, measured:
//!
//! - `body_force`: the time update of the 2D 256² benchmark block with gravity and without (the
//!   body-force term is a branch per cell, not a pass).
//! - `sparse`: a full step of the same 32 × 32-cell solid block (1,024 cells holding solid,
//!   4,096 markers) in domains of 64², 128², 256² and 512² cells, with the active-cell set
//!   (`crate::active`, the default) and with every pass over every cell
//!   (`set_skip_unneeded(false)`; bit-identical results, `tests/skip.rs`). With the set the time
//!   hardly grows with the domain; what is left per empty cell is the sort's per-cell count and
//!   prefix sum, the per-row loop heads and the ghosts.
//!
//! Measured (1 thread): time update 497 µs with gravity, 460 µs without (within the noise).
//! Sparse, active set: 1.15, 1.32, 1.48, 2.51 ms per step for 64²…512² (1,444 active cells in
//! each), 5.3 ns per added empty cell-step at 512², mostly the sort's per-cell count; every cell: 2.05, 4.70, 15.0, 65.1 ms per step,
//! 210–245 ns per added empty cell-step (an occupied cell-step costs about 600 ns): 23× at 512².
//! Void band, filled 256² box, 1 thread: boundaries 2.25 against 2.99 ms per step with and
//! without skipping. Mass history: 195.6 bytes per cell with it (`compressible`), 187.6 without
//! (`nonconservative`); the time update 766 against 582 µs.
//!
//! - `void_band`: a full step of a periodic 256² box filled with solid, with the void band's
//!   classification and the velocity and gradient extensions skipped (the default) and run
//!   (`set_skip_unneeded(false)`; the results are identical, `tests/skip.rs`).
//!
//! - `history`: the time update of the 2D 256² block with the AB2 history of `compressible`
//!   (mass and momentum residuals) and of `nonconservative` (momentum only: no mesh mass
//!   equation), and the bytes per cell of each.
//!
//! `cargo bench -p mpfv-solver --bench skip`

use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use mpfv_solver::{with_sim, AnySimulation, NoFields, Phase, Scene};

mod common;

fn pool() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
}

fn body_force(c: &mut Criterion) {
    let with = common::scene(2, 256);
    let mut j: serde_json::Value = serde_json::to_value(&with).unwrap();
    j.as_object_mut().unwrap().remove("body_force");
    let without = Scene::from_json(&j.to_string()).unwrap();
    let mut group = c.benchmark_group("skip_body_force_2d_256^2_time_update");
    group.sample_size(20);
    let pool = pool();
    for (name, scene) in [("gravity", &with), ("none", &without)] {
        let mut sim = pool.install(|| AnySimulation::new(scene, &NoFields).unwrap());
        pool.install(|| sim.step_toward(1.0, &mut |_| {}).unwrap());
        let dt = sim.stable_dt();
        group.bench_function(name, |b| {
            b.iter(|| pool.install(|| sim.run_phase(Phase::TimeUpdate, dt).unwrap()))
        });
    }
    group.finish();
}

/// The 2D benchmark block reduced to a 32 × 32-cell body in the middle of an n² domain.
fn sparse_scene(n: usize) -> Scene {
    let mut j: serde_json::Value = serde_json::to_value(common::scene(2, n)).unwrap();
    let half = 16.0 / n as f64;
    j["bodies"][0]["shape"]["box"]["min"] = serde_json::json!([0.5 - half, 0.5 - half]);
    j["bodies"][0]["shape"]["box"]["max"] = serde_json::json!([0.5 + half, 0.5 + half]);
    Scene::from_json(&j.to_string()).unwrap()
}

fn sparse(c: &mut Criterion) {
    let mut group = c.benchmark_group("skip_sparse_2d_32^2_body_step");
    group.sample_size(10);
    let pool = pool();
    let step = |sim: &mut AnySimulation| {
        pool.install(|| sim.step_toward(1.0, &mut |_| {}).unwrap());
    };
    for (mode, skip) in [("active_set", true), ("every_cell", false)] {
        let mut base: Option<(f64, usize)> = None;
        for n in [64, 128, 256, 512] {
            let scene = sparse_scene(n);
            let mut sim = pool.install(|| AnySimulation::new(&scene, &NoFields).unwrap());
            sim.set_skip_unneeded(skip);
            let (cells, markers) = sim.sizes();
            for _ in 0..3 {
                step(&mut sim);
            }
            group.bench_function(format!("{mode}/{n}^2_domain"), |b| {
                b.iter(|| step(&mut sim))
            });
            let reps = 20;
            let t0 = Instant::now();
            for _ in 0..reps {
                step(&mut sim);
            }
            let per = t0.elapsed().as_secs_f64() / reps as f64;
            let extra = match base {
                Some((t, c0)) => format!(
                    ", {:.1} ns per added empty cell",
                    (per - t) * 1e9 / (cells - c0) as f64
                ),
                None => String::new(),
            };
            let active = with_sim!(&sim, s => s.active_cells());
            eprintln!(
                "sparse, {mode}: {n}^2 domain, {cells} cells ({active} active), {markers} markers, 1 thread: {:.3} ms/step{extra}",
                per * 1e3
            );
            let (t, steps) = (sim.timings(), sim.steps() as f64);
            eprintln!(
                "  per step: sort {:.3} ms, transfer {:.3}, boundaries {:.3}, residual {:.3}, update {:.3}, markers {:.3}",
                t.sort / steps * 1e3,
                t.transfer / steps * 1e3,
                t.boundaries / steps * 1e3,
                t.residual / steps * 1e3,
                t.update / steps * 1e3,
                t.markers / steps * 1e3
            );
            base.get_or_insert((per, cells));
        }
    }
    group.finish();
}

/// A periodic 256² box filled with solid, moving diagonally: no void anywhere.
fn filled_scene() -> Scene {
    let mut j: serde_json::Value = serde_json::to_value(common::scene(2, 256)).unwrap();
    j["bodies"][0]["shape"]["box"]["min"] = serde_json::json!([0.0, 0.0]);
    j["bodies"][0]["shape"]["box"]["max"] = serde_json::json!([1.0, 1.0]);
    for face in ["x_min", "x_max", "y_min", "y_max"] {
        j["boundaries"][face] = serde_json::json!("periodic");
    }
    j.as_object_mut().unwrap().remove("body_force");
    Scene::from_json(&j.to_string()).unwrap()
}

fn void_band(c: &mut Criterion) {
    let scene = filled_scene();
    let mut group = c.benchmark_group("skip_void_band_2d_256^2_filled_step");
    group.sample_size(10);
    let pool = pool();
    for (name, skip) in [("skipped", true), ("every_pass", false)] {
        let mut sim = pool.install(|| AnySimulation::new(&scene, &NoFields).unwrap());
        sim.set_skip_unneeded(skip);
        for _ in 0..3 {
            pool.install(|| sim.step_toward(1.0, &mut |_| {}).unwrap());
        }
        group.bench_function(name, |b| {
            b.iter(|| pool.install(|| sim.step_toward(1.0, &mut |_| {}).unwrap()))
        });
        let steps = sim.steps() as f64;
        eprintln!(
            "void band, filled 256², {name}: boundaries {:.3} ms per step, markers {:.3} ms per step",
            sim.timings().boundaries / steps * 1e3,
            sim.timings().markers / steps * 1e3
        );
    }
    group.finish();
}

/// The AB2 history with and without the mass residual: the time update of the 2D 256² block
/// under `compressible` (mass and momentum history) and `nonconservative` (momentum only),
/// with the bytes per cell of each.
fn history(c: &mut Criterion) {
    let mut group = c.benchmark_group("skip_mass_history_2d_256^2_time_update");
    group.sample_size(20);
    let pool = pool();
    for density in ["compressible", "nonconservative"] {
        let mut j: serde_json::Value = serde_json::to_value(common::scene(2, 256)).unwrap();
        j["scheme"] = serde_json::json!({ "density": density });
        let scene = Scene::from_json(&j.to_string()).unwrap();
        let mut sim = pool.install(|| AnySimulation::new(&scene, &NoFields).unwrap());
        pool.install(|| sim.step_toward(1.0, &mut |_| {}).unwrap());
        let dt = sim.stable_dt();
        group.bench_function(density, |b| {
            b.iter(|| pool.install(|| sim.run_phase(Phase::TimeUpdate, dt).unwrap()))
        });
        let (cells, _) = sim.sizes();
        eprintln!(
            "history, {density}: {:.1} bytes per cell",
            sim.memory().cells as f64 / cells as f64
        );
    }
    group.finish();
}

criterion_group!(benches, body_force, sparse, void_band, history);
criterion_main!(benches);
