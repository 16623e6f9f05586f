//! The adjoint force kept from the last evaluation (the `verlet` step's first kick reuses the
//! previous step's second-kick force; the marker update reuses the force's marker stencils)
//! changes nothing: a run that clears the kept force before every step (through
//! `set_skip_unneeded`, which changes no result, `tests/skip.rs`) leaves bitwise the same markers
//! and mesh velocities, for the B-spline kernel and the cell-centred gradient, under both
//! integrators, with a ball flying across a periodic domain and a cantilever clamped by a wall.

use mpfv_solver::{with_sim, AnySimulation, NoFields, Scene};

use crate::common;
use common::{flying_ball, marker_bits};

/// Markers (x, F) and every cell's velocity, as bits, after `scene`'s whole run; with `clear`,
/// the kept force is cleared before every step.
fn bits(scene: &Scene, clear: bool) -> Vec<u64> {
    let mut sim = AnySimulation::new(scene, &NoFields).unwrap();
    let end = scene.end_time;
    loop {
        if clear {
            sim.set_skip_unneeded(true);
        }
        if !sim.step_toward(end, &mut |_| {}).unwrap() {
            break;
        }
    }
    let mut out = marker_bits(&sim);
    with_sim!(&sim, s => {
        for v in s.cell_fields().v {
            out.extend(v.iter().map(|x| x.to_bits()));
        }
        out.push(s.steps());
    });
    out
}

#[test]
fn kept_adjoint_force_changes_nothing() {
    for integrator in ["ab2", "verlet"] {
        for kernel in ["quadratic_bspline", "cell_central"] {
            let scene = flying_ball(
                serde_json::json!({
                    "stress_force": "adjoint",
                    "marker_kernel": kernel,
                    "time_integrator": integrator,
                    "transfer": { "fit": "linear" },
                }),
                0.03,
            );
            assert_eq!(
                bits(&scene, false),
                bits(&scene, true),
                "flying ball, {integrator}, {kernel}"
            );
        }
    }
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../verification/scenes/cantilever_2d.json"
    );
    let mut j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    j["end_time"] = serde_json::json!(0.004);
    j["scheme"] = serde_json::json!({
        "cfl": 0.3, "stress_force": "adjoint", "marker_kernel": "quadratic_bspline",
        "region_boundary": "wall", "time_integrator": "verlet",
    });
    let cantilever = Scene::from_json(&j.to_string()).expect("cantilever scene");
    assert_eq!(
        bits(&cantilever, false),
        bits(&cantilever, true),
        "cantilever"
    );
}
