//! Bad scenes give the documented, path-naming errors.
use mpfv_solver::{AnySimulation, NoFields, Scene};

const GOOD: &str = r#"{
    "dimension": 1,
    "domain": { "min": [0.0], "max": [1.0], "cells": [8] },
    "boundaries": { "x_min": "no_slip", "x_max": "traction_free" },
    "bodies": [{ "shape": { "box": { "min": [0.0], "max": [1.0] } },
                 "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 } }],
    "end_time": 0.001
}"#;

fn error_of(json: &str) -> String {
    match Scene::from_json(json).and_then(|s| AnySimulation::new(&s, &NoFields).map(|_| ())) {
        Ok(()) => panic!("scene was accepted:\n{json}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn good_scene_is_accepted() {
    let scene = Scene::from_json(GOOD).unwrap();
    let mut sim = AnySimulation::new(&scene, &NoFields).unwrap();
    sim.run(&mut |_| {}).unwrap();
}

#[test]
fn bad_scenes_name_the_path_and_the_allowed_range() {
    let cases: &[(&str, &str, &str)] = &[
        ("\"nu\": 0.3", "\"nu\": 0.5", "bodies[0].material.nu: 0.5 is not in (-1, 0.5)"),
        ("\"nu\": 0.3", "\"nu\": 0.52", "bodies[0].material.nu: 0.52 is not in (-1, 0.5)"),
        ("\"cells\": [8]", "\"cells\": [0]", "domain.cells[0]: 0 is not in [1, 65536]"),
        ("\"end_time\": 0.001", "\"end_time\": -1.0", "end_time: -1 is not in (0, inf)"),
        ("\"rho0\": 1000.0", "\"rho0\": 1000.0, \"colour\": 1", "bodies[0].material.colour: unknown field `colour`, expected one of `model`, `E`, `nu`, `rho0`"),
        ("\"E\": 1.0e6", "\"E\": -5", "bodies[0].material.E: -5 is not in (0, inf)"),
        ("\"dimension\": 1", "\"dimension\": 4", "dimension: 4 is not one of 1, 2, 3"),
        ("\"x_max\": \"traction_free\"", "\"x_max\": \"periodic\"", "boundaries.x_min: must be periodic because boundaries.x_max is"),
        ("\"end_time\": 0.001", "\"end_time\": 0.001, \"output\": { \"vtk\": \" \" }", "output.vtk: is empty; expected a folder path"),
        ("\"max\": [1.0] } }", "\"max\": [1.5] } }", "bodies[0].shape: extends over [0, 1.5] on axis 0, outside the domain [0, 1]"),
    ];
    for (from, to, expected) in cases {
        assert!(GOOD.contains(from), "test table: {from}");
        let got = error_of(&GOOD.replacen(from, to, 1));
        assert!(
            got.starts_with(expected),
            "for {to}:\n  got      {got}\n  expected {expected}"
        );
    }
    assert!(error_of("").contains("empty input"));
    assert!(error_of("{\"dimension\": \"two\"}").starts_with("dimension: invalid type"));
}
