//! A body translating through void at uniform velocity stays undeformed and keeps its kinetic
//! energy: the void band must give every marker's gradient stencil the solid's velocity.
//! (Regression: with the band counted from φ ≥ void fraction, the leading-edge markers read the
//! zero velocity beyond the band once the body had moved ~0.75 cell, and picked up strain.)
use mpfv_solver::{AnySimulation, NoFields, Scene};

#[test]
fn translating_block_in_void_stays_rigid() {
    let json = r#"{
        "dimension": 2,
        "domain": { "min": [0.0, 0.0], "max": [1.0, 0.5], "cells": [40, 20] },
        "boundaries": { "x_min": "no_slip", "x_max": "no_slip", "y_min": "no_slip", "y_max": "no_slip" },
        "bodies": [{ "shape": { "box": { "min": [0.2, 0.2], "max": [0.5, 0.3] } },
                     "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 }, "velocity": [0.3, 0.1] }],
        "end_time": 0.25
    }"#;
    let scene = Scene::from_json(json).unwrap();
    let mut sim = AnySimulation::new(&scene, &NoFields).unwrap();
    sim.run(&mut |_| {}).unwrap();
    // Moved 0.075 m = 3 cells in x.
    let h = sim.history();
    let (first, last) = (&h[0], h.last().unwrap());
    assert!(
        (last.kinetic_energy / first.kinetic_energy - 1.0).abs() < 1e-9,
        "{} -> {}",
        first.kinetic_energy,
        last.kinetic_energy
    );
    assert!(
        last.strain_energy < 1e-12 * first.kinetic_energy,
        "strain energy {}",
        last.strain_energy
    );
    assert!((last.min_j - 1.0).abs() < 1e-12 && (last.max_j - 1.0).abs() < 1e-12);
}
