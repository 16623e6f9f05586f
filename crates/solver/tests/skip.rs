//! Skipping what a scene does not need changes nothing: the same run with
//! `set_skip_unneeded(false)` (every pass runs) and with the default gives bitwise identical
//! markers and velocities, for a domain filled with solid (the band and the extensions are
//! skipped) and for a body in void (nothing is skipped), in 2D and 3D.

use mpfv_solver::{with_sim, AnySimulation, NoFields, Scene};

/// A periodic box filled with solid, with a shear velocity (markers wrap, cells stay solid).
const FILLED_2D: &str = r#"{
    "dimension": 2,
    "domain": { "min": [0.0, 0.0], "max": [1.0, 1.0], "cells": [16, 16] },
    "boundaries": { "x_min": "periodic", "x_max": "periodic",
                    "y_min": "periodic", "y_max": "periodic" },
    "bodies": [{ "shape": { "box": { "min": [0.0, 0.0], "max": [1.0, 1.0] } },
                 "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 },
                 "velocity": [20.0, 10.0] }],
    "end_time": 0.02
}"#;

fn bench_block(dim: usize, n: usize) -> Scene {
    let path = format!(
        "{}/../../verification/scenes/bench_block_{dim}d.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    j["domain"]["cells"] = serde_json::json!(vec![n; dim]);
    j["end_time"] = serde_json::json!(0.002);
    Scene::from_json(&j.to_string()).unwrap()
}

fn state(scene: &Scene, skip: bool) -> Vec<u64> {
    let mut sim = AnySimulation::new(scene, &NoFields).unwrap();
    sim.set_skip_unneeded(skip);
    sim.run(&mut |_| {}).unwrap();
    with_sim!(&sim, s => {
        let m = s.markers();
        let mut bits: Vec<u64> = Vec::new();
        for i in 0..m.len() {
            bits.extend(m.x[i].iter().map(|v| v.to_bits()));
            bits.extend(m.F[i].iter().map(|v| v.to_bits()));
        }
        for v in s.marker_velocities() {
            bits.extend(v.iter().map(|x| x.to_bits()));
        }
        bits.push(s.steps());
        bits
    })
}

#[test]
fn skipping_unneeded_passes_changes_no_bit() {
    for (name, scene) in [
        ("filled periodic 2D", Scene::from_json(FILLED_2D).unwrap()),
        ("2D block in void", bench_block(2, 24)),
        ("3D block in void", bench_block(3, 10)),
    ] {
        let (on, off) = (state(&scene, true), state(&scene, false));
        assert!(on.len() > 10, "{name}: the run did something");
        assert_eq!(on, off, "{name}: skipping changed the result");
    }
}
