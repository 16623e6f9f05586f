//! The benchmark scene, shared by the full-step and per-phase benchmarks and the profiling
//! example.

use mpfv_solver::Scene;

/// A block of solid filling most of the domain, moving and under gravity (every phase works):
/// `n` cells per axis, 2 markers per cell per axis.
pub fn scene(dim: usize, n: usize) -> Scene {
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
