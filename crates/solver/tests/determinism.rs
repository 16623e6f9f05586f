//! Results are bitwise identical for 1 and 2 threads, and from run to run, in 1D, 2D and 3D:
//! marker positions and deformation gradients, and the last diagnostics.
use mpfv_solver::{with_sim, AnySimulation, NoFields, Scene};

use crate::common;
use common::marker_bits;

/// 1D: a bar hitting a wall (a shock runs back through it).
const IMPACT_1D: &str = r#"{
    "dimension": 1,
    "domain": { "min": [0.0], "max": [1.25], "cells": [64] },
    "boundaries": { "x_min": "no_slip", "x_max": "outflow" },
    "bodies": [{ "shape": { "box": { "min": [0.0], "max": [1.0] } },
                 "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 }, "velocity": [-3.0] }],
    "end_time": 1.0
}"#;

/// The second-order options together (docs/design.md §3, ours): Verlet, Van Leer MUSCL with the
/// sound speed in the Rusanov flux, the linear-fit transfer.
const IMPROVED: &str = r#"{ "time_integrator": "verlet", "reconstruction": "van_leer",
    "rusanov_speed": "advective_plus_sound", "transfer": { "fit": "linear" } }"#;

fn run_with(file: &str, end_time: f64, threads: usize, scheme: Option<&str>) -> Vec<u64> {
    let text = if file.ends_with(".json") {
        std::fs::read_to_string(format!(
            "{}/../../verification/scenes/{file}",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap()
    } else {
        file.to_string()
    };
    let mut j: serde_json::Value = serde_json::from_str(&text).unwrap();
    if let Some(scheme) = scheme {
        let over: serde_json::Value = serde_json::from_str(scheme).unwrap();
        for (k, v) in over.as_object().unwrap() {
            j["scheme"][k] = v.clone();
        }
    }
    let mut scene = Scene::from_json(&j.to_string()).unwrap();
    scene.end_time = end_time;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = AnySimulation::new(&scene, &NoFields).unwrap();
        sim.run(&mut |_| {}).unwrap();
        let mut bits = marker_bits(&sim);
        with_sim!(&sim, s => {
            let d = s.history().last().unwrap();
            bits.extend([d.kinetic_energy, d.strain_energy, d.mesh_mass, d.momentum[0]].map(f64::to_bits));
            bits
        })
    })
}

/// The paper's scheme exactly.
const PAPER: &str = r#"{ "preset": "paper" }"#;

/// The default (`recommended`), the paper's scheme, and the improved options over the default.
#[test]
fn one_and_two_threads_are_bitwise_identical() {
    for scheme in [None, Some(PAPER), Some(IMPROVED)] {
        identical_for(scheme);
    }
}

fn identical_for(scheme: Option<&str>) {
    let run = |file: &str, end: f64, threads: usize| run_with(file, end, threads, scheme);
    for (file, end) in [
        (IMPACT_1D, 0.01),
        ("cantilever_2d.json", 0.004),
        ("block_3d.json", 0.002),
    ] {
        let one = run(file, end, 1);
        let two = run(file, end, 2);
        let again = run(file, end, 2);
        let name = if file.ends_with(".json") {
            file
        } else {
            "1D impact"
        };
        assert!(one.len() > 8, "{name}: nothing ran");
        assert!(one == two, "{name} ({scheme:?}): 1 and 2 threads differ");
        assert!(two == again, "{name} ({scheme:?}): two runs differ");
    }
}
