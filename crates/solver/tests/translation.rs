//! A body translating through void at uniform velocity stays undeformed and keeps its kinetic
//! energy: the void band must give every marker's gradient stencil the solid's velocity.
//! (Regression: with the band counted from φ ≥ void fraction, the leading-edge markers read the
//! zero velocity beyond the band once the body had moved ~0.75 cell, and picked up strain.)
use mpfv_solver::{AnySimulation, Diagnostics, NoFields, Scene};

/// Runs a scene to its end; its first and last diagnostics.
fn first_and_last(json: &str) -> (Diagnostics, Diagnostics) {
    let scene = Scene::from_json(json).unwrap();
    let mut sim = AnySimulation::new(&scene, &NoFields).unwrap();
    sim.run(&mut |_| {}).unwrap();
    let h = sim.history();
    (h[0].clone(), h.last().unwrap().clone())
}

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
    // Moved 0.075 m = 3 cells in x.
    let (first, last) = first_and_last(json);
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

/// `scheme.damping` γ: a body filling a periodic domain, moving uniformly, decays as
/// `exp(−γ t)` to round-off (the damping is the exact solution of `dv/dt = −γ v` per step), so
/// its kinetic energy as `exp(−2γ t)`, and it stays undeformed. (A body in void decays the same
/// to ~2e-5: cells at its edges that change status in a step carry their velocity over.)
#[test]
fn damping_decays_a_uniform_motion_exponentially() {
    let json = r#"{
        "dimension": 2,
        "domain": { "min": [0.0, 0.0], "max": [1.0, 0.5], "cells": [20, 10] },
        "boundaries": { "x_min": "periodic", "x_max": "periodic", "y_min": "periodic", "y_max": "periodic" },
        "bodies": [{ "shape": { "box": { "min": [0.0, 0.0], "max": [1.0, 0.5] } },
                     "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 }, "velocity": [0.3, 0.1] }],
        "scheme": { "damping": 4.0 },
        "end_time": 0.25
    }"#;
    let (first, last) = first_and_last(json);
    let expected = (-2.0 * 4.0 * (last.time - first.time)).exp();
    let ratio = last.kinetic_energy / first.kinetic_energy;
    assert!(
        (ratio / expected - 1.0).abs() < 1e-9,
        "kinetic energy ratio {ratio}, exp(-2 gamma t) = {expected}"
    );
    assert!((last.min_j - 1.0).abs() < 1e-12 && (last.max_j - 1.0).abs() < 1e-12);
}
