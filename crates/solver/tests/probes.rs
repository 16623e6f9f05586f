//! Probes and initial-velocity fields of a scene: what they record, and what is refused.
use mpfv_solver::{AnySimulation, NoFields, Scene};

const BAR: &str = r#"{
    "dimension": 1,
    "domain": { "min": [0.0], "max": [1.0], "cells": [16] },
    "boundaries": { "x_min": "no_slip", "x_max": "traction_free" },
    "bodies": [{ "shape": { "box": { "min": [0.0], "max": [1.0] } },
                 "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 },
                 "velocity": { "expression": ["0.01 * math::sin(pi * x / 2)"] } }],
    "probes": [
        { "name": "end", "at": [1.0], "quantities": ["displacement", "velocity", "stress", "J", "density"] },
        { "name": "mid", "at": [0.5], "kind": "point", "quantities": ["velocity", "density"] }
    ],
    "end_time": 0.002
}"#;

fn error_of(json: &str) -> String {
    match Scene::from_json(json).and_then(|s| AnySimulation::new(&s, &NoFields).map(|_| ())) {
        Ok(()) => panic!("scene was accepted:\n{json}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn an_expression_sets_the_initial_velocity_and_probes_record_it() {
    let scene = Scene::from_json(BAR).unwrap();
    let mut sim = AnySimulation::new(&scene, &NoFields).unwrap();
    let cols = sim.probe_columns();
    let names: Vec<Vec<&str>> = cols
        .iter()
        .map(|(_, c)| c.iter().map(|(n, _)| n.as_str()).collect())
        .collect();
    assert_eq!(names[0], ["u_x", "v_x", "sigma_xx", "J", "rho"]);
    assert_eq!(names[1], ["v_x", "rho"]);
    let targets = sim.probe_targets();
    let start = sim.probe_values(&targets);
    // The followed marker is the one nearest x = 1 (a quarter cell inside), at rest in
    // displacement, J = 1, ρ = ρ0; its velocity the mesh's, near 0.01 sin(π x / 2).
    let end = &start[0];
    assert_eq!(end[0], 0.0);
    assert!(
        (end[3] - 1.0).abs() < 1e-12 && (end[4] - 1000.0).abs() < 1e-9,
        "{end:?}"
    );
    assert!(end[1] > 0.009 && end[1] < 0.0101, "{end:?}");
    // At the middle point the mesh velocity is the expression's there to the interpolation.
    let mid = &start[1];
    let exact = 0.01 * (std::f64::consts::PI * 0.25).sin();
    assert!((mid[0] - exact).abs() < 2e-4, "{mid:?} against {exact}");
    assert!((mid[1] - 1000.0).abs() < 1e-6, "{mid:?}");
    sim.run(&mut |_| {}).unwrap();
    let later = sim.probe_values(&targets);
    // The bar moves right: the end marker has a positive displacement.
    assert!(later[0][0] > 0.0, "{:?}", later[0]);
}

#[test]
fn bad_probes_and_expressions_name_their_path() {
    let cases: &[(&str, &str, &str)] = &[
        (
            "\"name\": \"mid\"",
            "\"name\": \"end\"",
            "probes[1].name: 'end' names two probes",
        ),
        (
            "\"name\": \"mid\"",
            "\"name\": \"a b\"",
            "probes[1].name: 'a b' is not a name",
        ),
        (
            "\"at\": [0.5]",
            "\"at\": [1.5]",
            "probes[1].at: 1.5 on axis 0 is outside the domain [0, 1]",
        ),
        (
            "\"at\": [0.5]",
            "\"at\": [0.5, 0.5]",
            "probes[1].at: has 2 entries; the scene's dimension is 1",
        ),
        (
            "\"kind\": \"point\", \"quantities\": [\"velocity\", \"density\"]",
            "\"kind\": \"point\", \"quantities\": [\"displacement\"]",
            "probes[1].quantities: \"displacement\" needs \"kind\": \"marker\"",
        ),
        (
            "\"kind\": \"point\", \"quantities\": [\"velocity\", \"density\"]",
            "\"kind\": \"point\", \"quantities\": []",
            "probes[1].quantities: is empty",
        ),
        (
            "\"kind\": \"point\"",
            "\"kind\": \"cell\"",
            "probes[1].kind: unknown variant `cell`, expected `marker` or `point`",
        ),
        (
            "\"J\", \"density\"",
            "\"J\", \"pressure\"",
            "probes[0].quantities[4]: unknown variant `pressure`",
        ),
        (
            "0.01 * math::sin(pi * x / 2)",
            "0.01 * math::sin(pi * q)",
            "bodies[0].velocity.expression[0]: '0.01 * math::sin(pi * q)': ",
        ),
        (
            "0.01 * math::sin(pi * x / 2)",
            "0.01 * (x",
            "bodies[0].velocity.expression[0]: '0.01 * (x': ",
        ),
        (
            "0.01 * math::sin(pi * x / 2)",
            "1 / 0",
            "bodies[0].velocity.expression[0]",
        ),
        (
            "[\"0.01 * math::sin(pi * x / 2)\"]",
            "[\"x\", \"x\"]",
            "bodies[0].velocity.expression: has 2 expressions; the scene's dimension is 1",
        ),
        (
            "{ \"expression\": [\"0.01 * math::sin(pi * x / 2)\"] }",
            "{ \"formula\": \"x\" }",
            "bodies[0].velocity: {\"formula\":\"x\"} is not an initial velocity; expected a vector",
        ),
        (
            "{ \"expression\": [\"0.01 * math::sin(pi * x / 2)\"] }",
            "{ \"field\": { \"name\": \"wobble\" } }",
            "bodies[0].velocity.field.name:",
        ),
    ];
    for (from, to, expected) in cases {
        assert!(BAR.contains(from), "test table: {from}");
        let got = error_of(&BAR.replacen(from, to, 1));
        assert!(
            got.starts_with(expected),
            "for {to}:\n  got      {got}\n  expected {expected}"
        );
    }
}
