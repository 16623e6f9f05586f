//! Shared helpers for the solver's integration tests: scenes built in Rust.
#![allow(dead_code)]

use std::sync::Arc;

use mpfv_solver::scene::*;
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
