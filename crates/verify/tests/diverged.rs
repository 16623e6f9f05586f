//! A run that diverges stops with what, where and when, writes the last good state, and the
//! report marks the level as diverged.

use mpfv_solver::{with_sim, AnySimulation, Scene};
use mpfv_verify::fields::AnalyticFields;
use mpfv_verify::guard::Guarded;
use serde_json::json;

/// The standing wave far past its stable Courant number, with a large amplitude: its energy
/// grows past the watchdog's stop level within ten steps (J ≤ 0 would follow a few dozen later).
fn unstable_scene() -> serde_json::Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../verification/scenes/standing_wave_1d.json"
    ))
    .unwrap();
    let mut s: serde_json::Value = serde_json::from_str(&text).unwrap();
    s["scheme"] = json!({ "cfl": 1.95 });
    s["initial"]["params"]["amplitude"] = json!(1e-3);
    s["end_time"] = json!(1.0);
    s
}

fn positions(sim: &AnySimulation) -> Vec<u64> {
    with_sim!(sim, s => s.markers().x.iter().flat_map(|x| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>()).collect())
}

#[test]
fn the_last_good_state_is_the_step_before_the_failure_exactly() {
    let scene = Scene::from_json(&unstable_scene().to_string()).unwrap();
    let mut g = Guarded::new(AnySimulation::new(&scene, &AnalyticFields).unwrap());
    let err = g.advance_to(1.0, &mut |_| {}).expect_err("diverges");
    let msg = err.to_string();
    assert!(msg.starts_with("step "), "{msg}");
    assert!(
        msg.contains("energy growth") && msg.contains("the fastest cell ["),
        "{msg}"
    );
    let good = g.last_good().expect("recovered");
    let failed_step: u64 = msg[5..msg.find(',').unwrap()].parse().unwrap();
    assert_eq!(good.steps() + 1, failed_step);
    // The recovery replayed good.steps() steps from the checkpoint taken at step 0.
    assert!(good.steps() >= 1, "nothing was replayed");
    // The same steps from scratch give the same state, bit for bit.
    let mut fresh = AnySimulation::new(&scene, &AnalyticFields).unwrap();
    while fresh.steps() < good.steps() {
        fresh.step_toward(1.0, &mut |_| {}).unwrap();
    }
    assert_eq!(positions(&fresh), positions(good));
    assert!(good.history().last().is_none_or(|d| d.min_j > 0.0));
    let state = mpfv_verify::guard::state_json(good);
    assert_eq!(state["step"], json!(good.steps()));
    assert!(state["markers"]
        .as_array()
        .unwrap()
        .iter()
        .all(|m| m["J"].as_f64().unwrap() > 0.0));
}

#[test]
fn a_diverged_level_is_reported_and_its_state_written() {
    let dir = std::env::temp_dir().join(format!("mpfv-diverged-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cases = dir.join("cases");
    std::fs::create_dir_all(&cases).unwrap();
    let case = json!({
        "name": "unstable_wave",
        "description": "the standing wave at C = 1.95: must diverge",
        "scene": unstable_scene(),
        "reference": { "name": "elastic_wave_1d", "params": { "kind": "standing", "amplitude": 1e-3, "mode": 1 } },
        "study": { "kind": "space", "refinements": [1, 2] },
        "variants": [{ "name": "compressible", "scheme": { "density": "compressible", "cfl": 1.95 } }],
        "measures": ["velocity_l2_time"],
        "gates": [{ "measure": "velocity_l2_time", "variant": "compressible", "expected_order": 1.0, "reason": "first order" }],
        "quick": true
    });
    std::fs::write(cases.join("unstable.json"), case.to_string()).unwrap();
    let out = dir.join("reports");
    let summary = mpfv_verify::run_suite(&mpfv_verify::SuiteOptions {
        suite: mpfv_verify::Suite::Quick,
        threads: 1,
        jobs: 1,
        ..mpfv_verify::SuiteOptions::new(cases, &out)
    })
    .unwrap();
    let level = &summary.cases[0].variants[0].levels[0];
    assert!(level.diverged, "{level:?}");
    let file = level.last_good_file.clone().expect("a last-good file");
    let written: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("unstable_wave").join(&file)).unwrap(),
    )
    .unwrap();
    assert!(
        written["error"]
            .as_str()
            .unwrap()
            .contains("past the stop tolerance"),
        "{}",
        written["error"]
    );
    assert!(written["last_good_state"]["markers"]
        .as_array()
        .is_some_and(|m| !m.is_empty()));
    let index = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(
        index.contains("diverged: invariant_broken: step"),
        "{index}"
    );
    assert!(
        index.contains("last good state: unstable_wave/diverged_compressible_x1.json"),
        "{index}"
    );
    // The gate on a measure with no finite value has no analysis, and is still a row of the
    // table, failed (it was missing from it).
    let table = mpfv_verify::report::index_table_text(&summary);
    assert!(
        table
            .lines()
            .any(|l| l.contains("velocity_l2_time") && l.contains("FAIL")),
        "{table}"
    );
}
