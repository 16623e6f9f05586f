//! The time integrators' order on the coupled mesh–marker system, on a fixed mesh: the 1D
//! travelling wave (Hookean, linear in 1D) with fixed steps Δt, Δt/2, Δt/4 against a run with
//! Δt/32. `verlet` (kick–drift–kick) is second order; the paper's `ab2`, whose markers move with
//! v^{n+1} after the mesh update, is first order.
use crate::common;

use common::*;
use mpfv_solver::scene::{MarkerAdvection, Preset, TimeIntegrator};
use mpfv_solver::Simulation;

/// Marker positions and mesh velocities after 16 steps of `dt0`, taken in steps of `dt0 / r`.
fn state_after(integrator: TimeIntegrator, r: u32) -> (Vec<f64>, Vec<f64>) {
    let dt0 = 4e-4; // C ≈ 0.47 at 32 cells
    let mut scene = periodic_bar(32, "hookean", 16.0 * dt0);
    // The paper's scheme with the integrator swapped: the order is the integrator's.
    scene.scheme.preset = Some(Preset::Paper);
    scene.scheme.time_integrator = Some(integrator);
    scene.scheme.cfl = Some(1.0);
    scene.scheme.dt = Some(dt0 / r as f64);
    let mut sim = Simulation::new(scene.validate::<1>(&sine_fields(1e-5)).unwrap());
    sim.run(&mut |_| {}).unwrap();
    assert_eq!(
        sim.steps(),
        16 * r as u64,
        "the steps were not all dt0 / {r}"
    );
    let x = sim.markers().x.iter().map(|x| x[0]).collect();
    let v = sim.cell_fields().v.iter().map(|v| v[0]).collect();
    (x, v)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// Observed orders in time of the marker positions and the mesh velocity, from Δt, Δt/2, Δt/4.
fn orders(integrator: TimeIntegrator) -> [[f64; 2]; 2] {
    let (x_ref, v_ref) = state_after(integrator, 32);
    let errs: Vec<(f64, f64)> = [1, 2, 4]
        .iter()
        .map(|&r| {
            let (x, v) = state_after(integrator, r);
            (max_diff(&x, &x_ref), max_diff(&v, &v_ref))
        })
        .collect();
    eprintln!("{integrator:?}: errors (x, v) at dt0, dt0/2, dt0/4: {errs:?}");
    let o = |a: f64, b: f64| (a / b).log2();
    [
        [o(errs[0].0, errs[1].0), o(errs[1].0, errs[2].0)],
        [o(errs[0].1, errs[1].1), o(errs[1].1, errs[2].1)],
    ]
}

#[test]
fn verlet_is_second_order_in_time() {
    let [x, v] = orders(TimeIntegrator::Verlet);
    for o in x.iter().chain(&v) {
        assert!(
            (1.8..2.3).contains(o),
            "verlet: orders x {x:.3?}, v {v:.3?}"
        );
    }
}

#[test]
fn ab2_with_markers_moved_by_the_new_velocity_is_first_order_in_time() {
    let [x, v] = orders(TimeIntegrator::Ab2);
    for o in x.iter().chain(&v) {
        assert!((0.8..1.3).contains(o), "ab2: orders x {x:.3?}, v {v:.3?}");
    }
}

/// Under `verlet` the markers already move with the velocity at their path's midpoint
/// (`midpoint_path`), so the `advection` option has nothing left to do: `midpoint` takes the same
/// steps as `euler`, bit for bit, rather than a midpoint of the midpoint. No case of the suite runs
/// the two together, and a fault there changes the path only at second order.
#[test]
fn verlet_moves_markers_along_its_midpoint_path_whatever_the_advection() {
    let run = |advection: MarkerAdvection| {
        let mut scene = periodic_bar(32, "hookean", 8e-3);
        scene.scheme.preset = Some(Preset::Paper);
        scene.scheme.time_integrator = Some(TimeIntegrator::Verlet);
        scene.scheme.advection = Some(advection);
        let mut sim = Simulation::new(scene.validate::<1>(&sine_fields(1e-3)).unwrap());
        sim.run(&mut |_| {}).unwrap();
        let x: Vec<u64> = sim.markers().x.iter().map(|x| x[0].to_bits()).collect();
        (sim.steps(), x)
    };
    let (euler, midpoint) = (run(MarkerAdvection::Euler), run(MarkerAdvection::Midpoint));
    assert!(euler.0 > 10, "{} steps", euler.0);
    assert!(euler == midpoint, "the markers' positions differ");
}

/// A ball in free flight along (2, 1, 1.5) m/s stays a rigid translation under `verlet` with the
/// quadratic B-spline kernel: F = I and the velocity uniform to round-off. The kernel is read at
/// the midpoint of each marker's path, which can lie in the next cell; from there the 3^D
/// stencil's corner is one face step further out than the marker's own, beyond a two-layer band
/// in 3D (`mpfv_solver::extension::band_layers`). With two layers a surface marker read a `Void`
/// corner after 17 steps at 8 cells and strained by 1.4e-7.
#[test]
fn verlet_keeps_a_ball_in_free_flight_unstrained_in_3d() {
    let j = serde_json::json!({
        "dimension": 3,
        "domain": { "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0], "cells": [8, 8, 8] },
        "boundaries": { "x_min": "periodic", "x_max": "periodic", "y_min": "periodic",
                        "y_max": "periodic", "z_min": "periodic", "z_max": "periodic" },
        "bodies": [{ "shape": { "ball": { "centre": [0.5, 0.5, 0.5], "radius": 0.25 } },
                     "material": { "model": "neo_hookean", "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 },
                     "velocity": [2.0, 1.0, 1.5] }],
        "markers_per_cell": 2,
        "scheme": { "preset": "recommended", "time_integrator": "verlet" },
        "end_time": 1.0
    });
    let scene = mpfv_solver::scene::Scene::from_json(&j.to_string()).unwrap();
    let fields = mpfv_solver::scene::FieldMap::<3>::default();
    let mut sim = Simulation::<3>::new(scene.validate::<3>(&fields).unwrap());
    let v0 = [2.0, 1.0, 1.5];
    for _ in 0..30 {
        sim.step_toward(1.0, &mut |_| {}).unwrap();
    }
    let strain = (0..sim.markers().len())
        .map(|i| {
            (sim.marker_f(i) - nalgebra::Matrix3::identity())
                .abs()
                .max()
        })
        .fold(0.0, f64::max);
    let f = sim.cell_fields();
    let speed = (0..f.v.len())
        .filter(|&k| f.solid[k])
        .flat_map(|k| (0..3).map(move |a| (k, a)))
        .map(|(k, a)| (f.v[k][a] - v0[a]).abs())
        .fold(0.0, f64::max);
    assert!(strain < 1e-13, "max |F - I| = {strain:.2e} after 30 steps");
    assert!(
        speed < 1e-13,
        "max |v - v0| = {speed:.2e} in the solid cells"
    );
}
