//! The refactoring guard (issue 41): every option of the scheme, on the scenes that exercise it,
//! gives the same bytes as when `tests/reference/fingerprints.txt` was written. The file is not a claim
//! of accuracy (the verification suite measures that against exact solutions); it records what
//! this code computed at a commit, so that a change meant to keep the results (moving kernels,
//! renaming phases, new dispatch) can show that it did. A change meant to move results (a new
//! default, a fix) rewrites the file with `MPFV_BLESS=1 cargo test --release -p mpfv-verify --test same_bytes`
//! and says so in its commit message.
//!
//! A fingerprint is the FNV-1a hash of the final state image (`distributed::state_image`: every
//! cell's velocity, every marker's state, in a fixed order) and of the last diagnostics, after a
//! few steps.

use mpfv_solver::distributed::state_image;
use mpfv_solver::{with_sim, AnySimulation, Scene};
use mpfv_verify::fields::AnalyticFields;

/// FNV-1a, 64 bits.
fn fnv(bytes: impl IntoIterator<Item = u8>, mut h: u64) -> u64 {
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    h
}

/// `verification/scenes/<file>` with `cells` cells per axis (when given), the scheme options
/// of `scheme` over the scene's own, and an end time of `steps` steps of the scene's stable
/// step (fixed: `dt` is set, so every variant takes the same steps).
fn scene(file: &str, cells: Option<&[usize]>, scheme: &str, steps: u32) -> Scene {
    let path = format!(
        "{}/../../verification/scenes/{file}",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut j: serde_json::Value = serde_json::from_str(&text).expect("scene JSON");
    if let Some(n) = cells {
        j["domain"]["cells"] = serde_json::json!(n);
    }
    let over: serde_json::Value = serde_json::from_str(scheme).expect("scheme JSON");
    if j.get("scheme").is_none() {
        j["scheme"] = serde_json::json!({});
    }
    for (k, v) in over.as_object().expect("scheme object") {
        j["scheme"][k] = v.clone();
    }
    // The scene's own stable step at the start, fixed for the run.
    let probe = Scene::from_json(&j.to_string()).expect("scene");
    let dt = AnySimulation::new(&probe, &AnalyticFields)
        .unwrap_or_else(|e| panic!("{file} {scheme}: {e}"))
        .stable_dt();
    j["scheme"]["dt"] = serde_json::json!(dt);
    j["end_time"] = serde_json::json!(dt * (f64::from(steps) - 0.5));
    j["output"] = serde_json::json!({ "interval": dt * f64::from(steps) });
    Scene::from_json(&j.to_string()).expect("scene")
}

fn fingerprint(s: &Scene) -> u64 {
    let mut sim = AnySimulation::new(s, &AnalyticFields).expect("simulation");
    sim.run(&mut |_| {}).expect("run");
    with_sim!(&sim, s => {
        let d = s.history().last().expect("diagnostics");
        let diag = [
            d.kinetic_energy,
            d.strain_energy,
            d.potential_energy,
            d.mesh_mass,
            d.marker_mass,
        ];
        let h = fnv(state_image(s), 0xcbf2_9ce4_8422_2325);
        fnv(diag.iter().flat_map(|v| v.to_bits().to_le_bytes()), h)
    })
}

/// One case: (name, scene file, cells, scheme options, steps).
type Case = (String, &'static str, Option<&'static [usize]>, String, u32);

/// The cases. A body that only translates (the 1D outflow) has no stress, so its presets give
/// the same bytes: the case is there for its face.
fn cases() -> Vec<Case> {
    // The cantilever (a body in void, a clamp region, gravity) carries most options.
    let cantilever: &[usize] = &[56, 24];
    let mut out = Vec::new();
    let mut add = |name: &str, file, cells, scheme: &str, steps| {
        out.push((name.to_string(), file, cells, scheme.to_string(), steps));
    };
    for (name, scheme) in [
        ("recommended", r#"{}"#),
        ("paper", r#"{"preset": "paper"}"#),
        (
            "paper_adjoint",
            r#"{"preset": "paper", "stress_force": "adjoint"}"#,
        ),
        ("linear_kernel", r#"{"marker_kernel": "linear"}"#),
        (
            "cell_central_adjoint",
            r#"{"marker_kernel": "cell_central"}"#,
        ),
        ("region_cells", r#"{"region_boundary": "cells"}"#),
        ("nonconservative", r#"{"density": "nonconservative"}"#),
        ("velocity_form", r#"{"density": "velocity_form"}"#),
        ("incompressible", r#"{"density": "incompressible"}"#),
        ("mesh_density", r#"{"density": "mesh_density"}"#),
        ("shepard", r#"{"transfer": {"weight": "shepard"}}"#),
        ("linear_fit", r#"{"transfer": {"fit": "linear"}}"#),
        ("count_fraction", r#"{"volume_fraction": "count"}"#),
        (
            "sound_speed",
            r#"{"rusanov_speed": "advective_plus_sound"}"#,
        ),
        ("explicit_euler_f", r#"{"f_update": "explicit_euler"}"#),
        ("midpoint_advection", r#"{"advection": "midpoint"}"#),
        ("verlet", r#"{"time_integrator": "verlet"}"#),
        ("van_leer", r#"{"reconstruction": "van_leer"}"#),
        ("unlimited", r#"{"reconstruction": "unlimited"}"#),
        ("damping", r#"{"damping": 5.0}"#),
        (
            "divergence_hourglass",
            r#"{"preset": "paper", "stress_force": "divergence_hourglass"}"#,
        ),
        (
            "second_order",
            r#"{"time_integrator": "verlet", "reconstruction": "van_leer", "transfer": {"fit": "linear"}}"#,
        ),
        (
            "second_order_sound_inside",
            r#"{"time_integrator": "verlet", "reconstruction": "van_leer", "transfer": {"fit": "linear"}, "rusanov_speed": "advective_plus_sound_inside"}"#,
        ),
        (
            "paper_verlet_van_leer",
            r#"{"preset": "paper", "time_integrator": "verlet", "reconstruction": "van_leer"}"#,
        ),
    ] {
        add(
            &format!("cantilever_2d/{name}"),
            "cantilever_2d.json",
            Some(cantilever),
            scheme,
            30,
        );
    }
    // Faces and dimensions: prescribed and outflow faces, periodic wrap, 1D and 3D.
    // (The 1D bodies fly a while before they meet a wall or a face: more steps.)
    for (file, cells, steps) in [
        ("distributed/impact_1d.json", None, 600),
        ("distributed/inflow_1d.json", None, 200),
        ("distributed/outflow_1d.json", None, 600),
        (
            "distributed/periodic_ball_2d.json",
            Some(&[32usize, 24][..]),
            20,
        ),
        ("distributed/ball_3d.json", Some(&[12usize, 12, 12][..]), 20),
        ("block_3d.json", Some(&[10usize, 8, 8][..]), 20),
        ("standing_wave_1d.json", None, 200),
    ] {
        for (name, scheme) in [
            ("recommended", r#"{"preset": "recommended"}"#),
            ("paper", r#"{"preset": "paper"}"#),
            (
                "second_order",
                r#"{"time_integrator": "verlet", "reconstruction": "van_leer"}"#,
            ),
        ] {
            let stem = file.trim_end_matches(".json");
            add(&format!("{stem}/{name}"), file, cells, scheme, steps);
        }
    }
    // The distributed check's own combinations, as their scenes write them.
    for file in [
        "distributed/ball_2d_verlet.json",
        "distributed/ball_2d_verlet_adjoint.json",
    ] {
        let stem = file.trim_end_matches(".json");
        add(
            &format!("{stem}/own"),
            file,
            Some(&[32usize, 32][..]),
            "{}",
            20,
        );
    }
    out
}

#[test]
fn every_option_gives_the_bytes_on_record() {
    let path = format!(
        "{}/tests/reference/fingerprints.txt",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut got = String::from(
        "# The refactoring guard's record (tests/same_bytes.rs): case, FNV-1a of the state image.\n",
    );
    for (name, file, cells, scheme, steps) in cases() {
        let h = fingerprint(&scene(file, cells, &scheme, steps));
        got.push_str(&format!("{name} {h:016x}\n"));
    }
    if std::env::var_os("MPFV_BLESS").is_some() {
        std::fs::write(&path, &got).expect("write fingerprints");
        return;
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let lines = |s: &str| -> Vec<String> {
        s.lines()
            .filter(|l| !l.starts_with('#'))
            .map(str::to_string)
            .collect()
    };
    let (want, got) = (lines(&want), lines(&got));
    let differ: Vec<String> = got
        .iter()
        .filter(|l| !want.contains(l))
        .map(|l| l.split(' ').next().unwrap_or_default().to_string())
        .collect();
    assert!(
        differ.is_empty() && want.len() == got.len(),
        "results moved (or cases changed) against tests/reference/fingerprints.txt: {differ:?} \
         ({} on record, {} now)",
        want.len(),
        got.len()
    );
}
