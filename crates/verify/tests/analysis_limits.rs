//! The error limits that come from the linear analysis of the step (issue 44 item 2): every gate
//! whose `max_error_source` names the von Neumann analysis has, as its `max_error`, the margin
//! times what `mpfv_verify::analysis::von_neumann::resolved_mode` predicts for its case's mode at
//! the finest level of the quick suite, recomputed here from the case file alone (the scene's
//! material, mesh, Courant number, output times and the reference's mode). So the number in a
//! case file is the analysis's, not the code's output, and it moves with the case.

use std::f64::consts::PI;
use std::path::Path;

use mpfv_verify::analysis::von_neumann::{resolved_mode, time_rms};
use serde_json::Value;

/// How a `max_error_source` from the analysis begins.
const SOURCE: &str = "Linear (von Neumann) analysis";
/// The margin over the prediction: the analysis leaves out the transfer's filter, the first step
/// and the O(θ²) terms of the symbol (crates/verify/src/analysis/von_neumann.rs).
const MARGIN: f64 = 1.25;

fn num(v: &Value, what: &str) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("{what} is not a number: {v}"))
}

/// The P-wave speed sqrt((λ + 2μ)/ρ0) of the case's first body.
fn p_wave_speed(scene: &Value) -> f64 {
    let m = &scene["bodies"][0]["material"];
    let (e, nu, rho0) = (
        num(&m["E"], "E"),
        num(&m["nu"], "nu"),
        num(&m["rho0"], "rho0"),
    );
    let modulus = e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu));
    (modulus / rho0).sqrt()
}

/// The mode's wavenumber and the kind of its time factor, from the case's reference.
enum Mode {
    Travelling,
    /// A standing mode: velocity ∝ cos ωt, stress ∝ sin ωt.
    Standing,
}

fn wavenumber(case: &Value) -> (f64, Mode) {
    let r = &case["reference"];
    let scene = &case["scene"];
    let m = r["params"]["mode"].as_f64().unwrap_or(1.0);
    match r["name"].as_str() {
        Some("elastic_wave_1d") => {
            let length =
                num(&scene["domain"]["max"][0], "max") - num(&scene["domain"]["min"][0], "min");
            match r["params"]["kind"].as_str() {
                Some("travelling") => (2.0 * PI * m / length, Mode::Travelling),
                Some("standing") => (2.0 * PI * m / length, Mode::Standing),
                Some("fixed_free") => ((2.0 * m - 1.0) * PI / (2.0 * length), Mode::Standing),
                k => panic!("no forecast for elastic_wave_1d kind {k:?}"),
            }
        }
        Some("free_free_bar") => {
            let b = &scene["bodies"][0]["shape"]["box"];
            let length = num(&b["max"][0], "box max") - num(&b["min"][0], "box min");
            (m * PI / length, Mode::Standing)
        }
        n => panic!("no forecast for the reference {n:?}"),
    }
}

/// The analysis's value of `measure` at the quick suite's finest level of `case`.
fn forecast(case: &Value, measure: &str) -> f64 {
    let scene = &case["scene"];
    let c = p_wave_speed(scene);
    let study = &case["study"];
    let refinements: Vec<f64> = study["refinements"]
        .as_array()
        .expect("refinements")
        .iter()
        .map(|r| num(r, "refinement"))
        .collect();
    let quick = study["quick_levels"]
        .as_u64()
        .map_or(refinements.len(), |q| q as usize);
    let finest = refinements[..quick].iter().copied().fold(0.0, f64::max);
    let length = num(&scene["domain"]["max"][0], "max") - num(&scene["domain"]["min"][0], "min");
    let h = length / (num(&scene["domain"]["cells"][0], "cells") * finest);
    let courant = scene["scheme"]["cfl"].as_f64().unwrap_or(0.3);
    let dt = courant * h / c;
    let (k, mode) = wavenumber(case);
    let f = resolved_mode(courant, k * h, 0.0, dt);
    let omega = c * k;
    let end = num(&scene["end_time"], "end_time");
    let interval = num(&scene["output"]["interval"], "output interval");
    let outputs = (end / interval).round() as usize;
    let times: Vec<f64> = (1..=outputs).map(|i| i as f64 * interval).collect();
    let phase = if measure.starts_with("stress") {
        -PI / 2.0
    } else {
        0.0
    };
    match (measure, mode) {
        (m, _) if m.contains("decay") => f.decay_rate,
        (m, Mode::Travelling) if m.ends_with("_time") => {
            time_rms(&times, |t| f.travelling_error(omega, t))
        }
        (_, Mode::Travelling) => f.travelling_error(omega, end),
        (m, Mode::Standing) if m.ends_with("_time") => {
            time_rms(&times, |t| f.standing_error(omega, phase, t))
        }
        (_, Mode::Standing) => f.standing_error(omega, phase, end),
    }
}

/// The forecast is for the AB2 step with the `advective` Rusanov speed (κ = 0 at rest): the
/// paper's scheme and `recommended`, with options that leave both alone.
fn is_ab2_advective(case: &Value, variant: &str) -> bool {
    let v = case["variants"]
        .as_array()
        .expect("variants")
        .iter()
        .find(|v| v["name"] == variant)
        .unwrap_or_else(|| panic!("no variant {variant}"));
    let s = &v["scheme"];
    let preset = s["preset"]
        .as_str()
        .or(case["scene"]["scheme"]["preset"].as_str())
        .unwrap_or("recommended");
    matches!(preset, "paper" | "recommended")
        && s.get("time_integrator").is_none_or(|t| t == "ab2")
        && s.get("rusanov_speed").is_none_or(|t| t == "advective")
}

#[test]
fn limits_from_the_analysis_are_the_analysis_s() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../verification");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("verification/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    let mut checked = 0;
    let mut wrong = Vec::new();
    for path in files {
        let case: Value =
            serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("json");
        let name = case["name"].as_str().unwrap_or("?").to_string();
        for g in case["gates"].as_array().into_iter().flatten() {
            let Some(source) = g["max_error_source"].as_str() else {
                continue;
            };
            if !source.starts_with(SOURCE) {
                continue;
            }
            let (variant, measure) = (
                g["variant"].as_str().unwrap_or("?"),
                g["measure"].as_str().unwrap_or("?"),
            );
            assert!(
                is_ab2_advective(&case, variant),
                "{name}/{variant}/{measure}: the forecast is for AB2 with the advective Rusanov speed"
            );
            let expected = MARGIN * forecast(&case, measure);
            let given = num(&g["max_error"], "max_error");
            checked += 1;
            if (given / expected - 1.0).abs() > 5e-3 {
                wrong.push(format!(
                    "{name}/{variant}/{measure}: max_error {given:.4e}, the analysis gives {MARGIN} x {:.4e} = {expected:.3e}",
                    expected / MARGIN
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "limits not the analysis's:\n{}",
        wrong.join("\n")
    );
    assert!(
        checked >= 20,
        "only {checked} gates take their limit from the analysis"
    );
}
