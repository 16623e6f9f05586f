//! Shared helpers for the solver's integration tests (and, by path, its benchmarks): scenes
//! built in Rust or read from `verification/scenes/`, and state fingerprints.
#![allow(dead_code)]

use std::sync::Arc;

use mpfv_solver::scene::*;
use mpfv_solver::{with_sim, AnySimulation};
use nalgebra::{Matrix3, SVector};

/// A 1D periodic bar of `n` cells on [0, 1] with a given material model.
pub fn periodic_bar(n: usize, model: &str, end_time: f64) -> Scene {
    let json = format!(
        r#"{{
        "dimension": 1,
        "domain": {{ "min": [0.0], "max": [1.0], "cells": [{n}] }},
        "boundaries": {{ "x_min": "periodic", "x_max": "periodic" }},
        "bodies": [{{ "shape": {{ "box": {{ "min": [0.0], "max": [1.0] }} }},
                     "material": {{ "model": "{model}", "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 }} }}],
        "initial": {{ "name": "travelling" }},
        "end_time": {end_time}
    }}"#
    );
    Scene::from_json(&json).unwrap()
}

/// u(X, t) = A sin(kX) sin(ωt) at t = 0: undeformed, velocity A ω sin(kx).
pub struct SineVelocity {
    pub amplitude: f64,
    pub k: f64,
    pub omega: f64,
}

impl InitialCondition<1> for SineVelocity {
    fn placement(&self, x: &SVector<f64, 1>) -> (SVector<f64, 1>, Matrix3<f64>) {
        (*x, Matrix3::identity())
    }
    fn velocity(&self, x: &SVector<f64, 1>) -> SVector<f64, 1> {
        SVector::<f64, 1>::new(self.amplitude * self.omega * (self.k * x[0]).sin())
    }
}

/// Wave speed sqrt((λ+2μ)/ρ0) for E = 1e6, ν = 0.3, ρ0 = 1000.
pub fn wave_speed() -> f64 {
    let (e, nu, rho0) = (1.0e6_f64, 0.3_f64, 1000.0_f64);
    let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    let mu = e / (2.0 * (1.0 + nu));
    ((lambda + 2.0 * mu) / rho0).sqrt()
}

/// A resolver with the sine initial velocity under the name `travelling`.
pub fn sine_fields(amplitude: f64) -> FieldMap<1> {
    let k = 2.0 * std::f64::consts::PI;
    let mut f = FieldMap::<1>::default();
    f.initial_conditions.insert(
        "travelling".into(),
        Arc::new(SineVelocity {
            amplitude,
            k,
            omega: k * wave_speed(),
        }),
    );
    f
}

/// `verification/scenes/<file>` as JSON, with `cells` cells per axis when given and the end
/// time when given.
pub fn scene_file(file: &str, cells: Option<usize>, end_time: Option<f64>) -> Scene {
    let path = format!(
        "{}/../../verification/scenes/{file}",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut j: serde_json::Value = serde_json::from_str(&text).expect("scene JSON");
    if let Some(n) = cells {
        let dim = j["dimension"].as_u64().expect("dimension") as usize;
        j["domain"]["cells"] = serde_json::json!(vec![n; dim]);
    }
    if let Some(t) = end_time {
        j["end_time"] = serde_json::json!(t);
    }
    Scene::from_json(&j.to_string()).expect("scene")
}

/// A periodic 16² box filled with solid, moving diagonally: markers wrap across the faces and
/// every cell stays solid (no void anywhere).
pub fn filled_periodic_2d(end_time: f64) -> Scene {
    let j = serde_json::json!({
        "dimension": 2,
        "domain": { "min": [0.0, 0.0], "max": [1.0, 1.0], "cells": [16, 16] },
        "boundaries": { "x_min": "periodic", "x_max": "periodic",
                        "y_min": "periodic", "y_max": "periodic" },
        "bodies": [{ "shape": { "box": { "min": [0.0, 0.0], "max": [1.0, 1.0] } },
                     "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 },
                     "velocity": [20.0, 10.0] }],
        "end_time": end_time
    });
    Scene::from_json(&j.to_string()).expect("filled periodic scene")
}

/// A ball flying across a periodic 2D domain (wrapping on both axes: 1.2 domain lengths in x),
/// so that cells enter and leave the active set every few steps and enter it again after the
/// wrap, with the given scheme options.
pub fn flying_ball(scheme: serde_json::Value, end_time: f64) -> Scene {
    let j = serde_json::json!({
        "dimension": 2,
        "domain": { "min": [0.0, 0.0], "max": [1.0, 0.75], "cells": [40, 30] },
        "boundaries": { "x_min": "periodic", "x_max": "periodic",
                        "y_min": "periodic", "y_max": "periodic" },
        "bodies": [{ "shape": { "ball": { "centre": [0.8, 0.6], "radius": 0.12 } },
                     "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 },
                     "velocity": [30.0, 12.0] }],
        "scheme": scheme,
        "end_time": end_time
    });
    Scene::from_json(&j.to_string()).expect("flying ball scene")
}

/// The bits of every marker's position and deformation gradient.
pub fn marker_bits(sim: &AnySimulation) -> Vec<u64> {
    with_sim!(sim, s => {
        let m = s.markers();
        let mut bits: Vec<u64> = Vec::new();
        for i in 0..m.len() {
            bits.extend(m.x[i].iter().map(|v| v.to_bits()));
            bits.extend(m.F[i].iter().map(|v| v.to_bits()));
        }
        bits
    })
}
