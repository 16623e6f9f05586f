//! The communication model's byte count (`bench::mpi::exchange_bytes`) is what the exchanges send:
//! the middle rank of three (two neighbours, like the interior of a large grid) in a domain
//! filled with solid, against the bytes it counted sending — the first exchange (every cell's
//! whole state and the markers) and then per step the `ab2` stage refreshes and the markers.

use mpfv_bench::mpi::exchange_bytes;
use mpfv_solver::distributed::{
    cell_values, marker_values, stage_values, DistributedSimulation, ThreadComm,
};
use mpfv_solver::{NoFields, Scene};

#[test]
fn model_bytes_are_the_bytes_sent() {
    let j = serde_json::json!({
        "dimension": 2,
        "domain": { "min": [0.0, 0.0], "max": [1.0, 1.0], "cells": [48, 48] },
        "boundaries": { "x_min": "slip", "x_max": "slip", "y_min": "slip", "y_max": "slip" },
        "bodies": [{ "shape": { "box": { "min": [0.0, 0.0], "max": [1.0, 1.0] } },
                     "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 } }],
        "end_time": 1e-3
    });
    let scene = Scene::from_json(&j.to_string()).unwrap();
    let valid = scene.validate::<2>(&NoFields).unwrap();
    let handles: Vec<_> = ThreadComm::group(3)
        .into_iter()
        .map(|comm| {
            let valid = valid.clone();
            std::thread::spawn(move || {
                let mut d = DistributedSimulation::new(valid, comm, None).unwrap();
                d.run(&mut |_| {}).unwrap();
                let (c, m) = d.bytes_sent();
                (d.decomposition(), (c + m) as f64, d.steps() as f64)
            })
        })
        .collect();
    let results: Vec<_> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    let (layout, middle, steps) = results[1];
    assert_eq!(layout.dims, [1, 3]);
    assert!(steps >= 2.0, "{steps} steps");
    let markers = (valid.markers_per_cell as f64).powi(2);
    let model = |vc: usize| {
        exchange_bytes(
            &[48.0, 16.0],
            &layout.dims,
            layout.halo,
            vc,
            marker_values(2),
            markers,
        )
    };
    let (first, per_step) = (
        model(cell_values(2, &valid.scheme)),
        model(stage_values(2, &valid.scheme)),
    );
    assert_eq!(
        middle,
        first + steps * per_step,
        "bytes the middle rank sent over {steps} steps"
    );
}
