//! Hard parameters: near-incompressible ν, a 10⁴ stiffness contrast between two bodies, 1 to 4
//! markers per cell per axis, and a marker lattice jittered by up to 40% of its spacing.

use mpfv_analytic::fe::convergence_study;
use mpfv_verify::Error;
use rayon::prelude::*;
use serde_json::{json, Value};

use super::driver::{run_through, simulate, Trace};
use super::long::windows;
use super::{beam, p_wave_speed, scene_from, Ctx, StudyReport, Table};

/// Energy may not grow by more than this (of the first sample; with gravity, of the largest
/// mechanical energy).
const GROWTH_TOL: f64 = 0.01;

/// Largest energy growth: over the first sample without gravity, over the largest kinetic +
/// strain energy with it (the total then starts near zero).
fn growth(t: &Trace, gravity: bool) -> f64 {
    let Some(first) = t.samples.first() else {
        return f64::NAN;
    };
    let e0 = first.energy();
    let scale = if gravity {
        t.samples
            .iter()
            .map(|s| s.kinetic + s.strain)
            .fold(0.0, f64::max)
    } else {
        e0
    };
    t.samples
        .iter()
        .map(|s| (s.energy() - e0) / scale)
        .fold(f64::NAN, f64::max)
}

fn verdict(t: &Trace, g: f64) -> (bool, String) {
    match &t.error {
        Some(e) => (false, format!("stopped: {e}")),
        None if g <= GROWTH_TOL => (true, "stable".into()),
        None => (false, format!("energy grew {g:+.2e}")),
    }
}

/// A labelled scene.
struct Run {
    label: String,
    scene: Value,
}

/// The standing wave for `periods`: amplitude and phase in the last period against exact.
fn wave_rows(runs: Vec<Run>, periods: f64, table: &mut Table) -> Result<bool, Error> {
    let results: Vec<Result<(String, Trace, f64, f64), Error>> = runs
        .into_par_iter()
        .map(|r| {
            let c = p_wave_speed(&r.scene)?;
            let period = 1.0 / c;
            let amplitude = r.scene["initial"]["params"]["amplitude"]
                .as_f64()
                .unwrap_or(f64::NAN);
            let mut j = r.scene;
            j["end_time"] = json!(periods * period);
            j["output"] = json!({ "interval": period });
            let t = simulate(
                &scene_from(&j)?,
                period / 40.0,
                Some([0.25, 0.0, 0.0]),
                &run_through,
            )?;
            let w = windows(&t, 0, period, 0.0);
            let (a, p) = w
                .last()
                .map(|w| (w.amplitude / amplitude, w.phase_deg))
                .unwrap_or((f64::NAN, f64::NAN));
            Ok((r.label, t, a, p))
        })
        .collect();
    let mut ok = true;
    for r in results {
        let (label, t, a, p) = r?;
        let g = growth(&t, false);
        let (pass, v) = verdict(&t, g);
        ok &= pass;
        table.push(vec![
            label,
            format!("standing wave, {periods} periods"),
            format!("amplitude in the last period / exact {a:.3}; phase {p:+.1} deg; energy growth {g:+.1e}"),
            v,
        ]);
    }
    Ok(ok)
}

/// The cantilever under gravity for one FE period: tip amplitude against the FE static
/// deflection for the scene's own ν.
fn beam_rows(runs: Vec<Run>, table: &mut Table) -> Result<bool, Error> {
    let results: Vec<Result<(String, Trace, f64, f64), Error>> = runs
        .into_par_iter()
        .map(|r| {
            let b = beam(&r.scene)?;
            let g = -r.scene["body_force"]["gravity"][1].as_f64().unwrap_or(9.81);
            let fe = convergence_study(&b, 2, 0.0, g, true)
                .map_err(|e| Error::Reference(format!("FE reference: {e:?}")))?;
            let period = 1.0 / fe.extrapolated_frequency.unwrap_or(f64::NAN);
            let mut j = r.scene;
            j["end_time"] = json!(period);
            j["output"] = json!({ "interval": period / 4.0 });
            let t = simulate(
                &scene_from(&j)?,
                period / 40.0,
                Some([b.length, 0.0, 0.0]),
                &run_through,
            )?;
            let a = windows(&t, 1, period, 0.0)
                .first()
                .map(|w| w.amplitude)
                .unwrap_or(f64::NAN);
            Ok((r.label, t, a / fe.extrapolated_tip, period))
        })
        .collect();
    let mut ok = true;
    for r in results {
        let (label, t, ratio, period) = r?;
        let g = growth(&t, true);
        let (pass, v) = verdict(&t, g);
        ok &= pass;
        table.push(vec![
            label,
            format!(
                "cantilever {}x{}, one FE period ({period:.4} s)",
                t.sizes.0 / 18,
                18
            ),
            format!(
                "tip amplitude / FE static deflection {ratio:.3}; energy growth {g:+.1e}; {} steps",
                t.steps
            ),
            v,
        ]);
    }
    Ok(ok)
}

/// Near-incompressible ν on the cantilever (the P-wave speed, hence the step count, grows as
/// 1/√(1 − 2ν)).
fn nu_rows(ctx: &Ctx, cant: &Value, table: &mut Table) -> Result<bool, Error> {
    let nus: &[f64] = if ctx.quick() {
        &[0.45, 0.49]
    } else {
        &[0.45, 0.49, 0.499]
    };
    let beams = nus
        .iter()
        .map(|&nu| {
            let mut j = cant.clone();
            j["bodies"][0]["material"]["nu"] = json!(nu);
            Run {
                label: format!("nu = {nu}"),
                scene: j,
            }
        })
        .collect();
    let ok = beam_rows(beams, table)?;
    ctx.say("  hard_parameters: nu done");
    Ok(ok)
}

/// The smallest and largest J over a run's samples.
fn j_range(t: &Trace) -> (f64, f64) {
    t.samples.iter().fold((f64::MAX, f64::MIN), |a, s| {
        (a.0.min(s.j_range[0]), a.1.max(s.j_range[1]))
    })
}

/// The last sample's energy over the first's.
fn end_energy_ratio(t: &Trace) -> f64 {
    match (t.samples.first(), t.samples.last()) {
        (Some(a), Some(b)) => b.energy() / a.energy(),
        _ => f64::NAN,
    }
}

/// Two bodies with a stiffness contrast of 1, 1e2 and 1e4, the stiff one moving into the soft
/// one: the paper's force (an open target) and the adjoint force (gated).
fn contrast_rows(
    ctx: &Ctx,
    wave: &Value,
    table: &mut Table,
    open: &mut Vec<String>,
) -> Result<bool, Error> {
    let mut ok = true;
    let mut two = wave.clone();
    if let Some(o) = two.as_object_mut() {
        o.remove("initial");
    }
    let mat = |e: f64| json!({ "model": "neo_hookean", "E": e, "nu": 0.3, "rho0": 1000.0 });
    let c_stiff = p_wave_speed(&json!({ "bodies": [{ "material": mat(1.0e6) }] }))?;
    let transit = 0.5 / c_stiff;
    let transits = if ctx.quick() { 20.0 } else { 80.0 };
    two["end_time"] = json!(transits * transit);
    two["output"] = json!({ "interval": transit });
    // The paper's force at every contrast (its energy growth is an open target), then the
    // adjoint force with the cell-central and with the B-spline marker kernel at the two
    // contrasts (gated: the adjoint force is the transpose of the markers' strain rate, so the
    // semi-discrete energy cannot grow through the stress).
    // `None`: the scene's own scheme (the paper's).
    let adjoint = json!({ "stress_force": "adjoint" });
    let bspline = super::bspline_options();
    let setups: Vec<(f64, &str, Option<&Value>)> = [1.0, 1.0e2, 1.0e4]
        .iter()
        .map(|&r| (r, "paper", None))
        .chain([1.0e2, 1.0e4].iter().flat_map(|&r| {
            [
                (r, "adjoint", Some(&adjoint)),
                (r, "adjoint+bspline", Some(&bspline)),
            ]
        }))
        .collect();
    let runs: Vec<Result<(f64, &str, Trace), Error>> = setups
        .par_iter()
        .map(|&(ratio, label, scheme)| {
            let mut j = two.clone();
            j["bodies"] = json!([
                { "shape": { "box": { "min": [0.0], "max": [0.5] } }, "material": mat(1.0e6 / ratio) },
                { "shape": { "box": { "min": [0.5], "max": [1.0] } }, "material": mat(1.0e6), "velocity": [0.01] }
            ]);
            if let Some(scheme) = scheme {
                j["scheme"] = scheme.clone();
            }
            let name = match label {
                "paper" => format!("stiffness_contrast_{ratio:.0e}"),
                l => format!("stiffness_contrast_{ratio:.0e}_{}", l.replace('+', "_")),
            };
            ctx.keep_scene("hard_parameters", &name, &j)?;
            Ok((ratio, label, simulate(&scene_from(&j)?, transit / 4.0, None, &run_through)?))
        })
        .collect();
    for r in runs {
        let (ratio, label, t) = r?;
        let g = growth(&t, false);
        let (pass, v) = verdict(&t, g);
        if label != "paper" {
            ok &= pass;
        } else if !pass {
            open.push(format!(
                "two bodies with a stiffness contrast of {ratio:.0e} (1D, the stiff half at 0.01 m/s into the soft one) should keep the energy from growing (<= {GROWTH_TOL}); measured with the paper's force: {v} within {transits} stiff transit times (with stress_force = adjoint it does not grow: the gated rows)"
            ));
        }
        let ((jmin, jmax), end) = (j_range(&t), end_energy_ratio(&t));
        table.push(vec![
            format!("E ratio {ratio:.0e} (two bodies), {label}"),
            format!("1D bar, stiff half at 0.01 m/s into the soft half, {transits} stiff transit times"),
            format!("energy growth {g:+.2e}, at the end {end:.3} of the start; J in [{jmin:.4}, {jmax:.4}]; {} steps", t.steps),
            match (pass, label) {
                (true, _) => v,
                (false, "paper") => format!("{v} (open target)"),
                (false, _) => format!("{v}: FAIL (gated: <= {GROWTH_TOL} with the adjoint force)"),
            },
        ]);
    }
    Ok(ok)
}

/// The marker lattice: 1 to 4 markers per cell per axis, and jittered by up to 40%.
fn lattice_rows(ctx: &Ctx, wave: &Value, cant: &Value, table: &mut Table) -> Result<bool, Error> {
    let lattices: Vec<(String, &str, Value)> = (1..=4)
        .map(|n| {
            (
                format!("{n} marker(s) per cell per axis"),
                "markers_per_cell",
                json!(n),
            )
        })
        .chain([0.0, 0.2, 0.4].map(|f| {
            (
                format!("jitter {:.0}% of the spacing", 100.0 * f),
                "marker_jitter",
                json!({ "fraction": f, "seed": 7 }),
            )
        }))
        .collect();
    let runs_on = |base: &Value| -> Vec<Run> {
        lattices
            .iter()
            .map(|(label, key, value)| {
                let mut j = base.clone();
                j[*key] = value.clone();
                Run {
                    label: label.clone(),
                    scene: j,
                }
            })
            .collect()
    };
    let mut ok = wave_rows(runs_on(wave), 5.0, table)?;
    if !ctx.quick() {
        ok &= beam_rows(runs_on(cant), table)?;
    }
    ctx.say("  hard_parameters: marker lattices done");
    Ok(ok)
}

/// Runs the four groups.
pub fn run(ctx: &Ctx) -> Result<StudyReport, Error> {
    let mut table = Table::new(&["parameter", "scene", "measured", "verdict"]);
    let wave = ctx.base_scene("standing_wave_1d.json")?;
    let mut cant = ctx.cantilever_scene()?;
    cant["domain"]["cells"] = json!([42, 18]);
    let mut ok = nu_rows(ctx, &cant, &mut table)?;
    let mut open = Vec::new();
    ok &= contrast_rows(ctx, &wave, &mut table, &mut open)?;
    ok &= lattice_rows(ctx, &wave, &cant, &mut table)?;
    Ok(StudyReport {
        name: "hard_parameters".into(),
        title: "Hard parameters: nu to 0.499, stiffness contrast 1e4, 1-4 markers per cell, jittered lattice".into(),
        criterion: format!(
            "every run finishes with no energy growth beyond {GROWTH_TOL} (of the first sample; with gravity, of the largest mechanical energy); gated for nu, markers per cell, jitter, and the stiffness contrasts 1e2 and 1e4 with the adjoint force (cell-central and B-spline kernels); an open target for the stiffness contrast with the paper's force; accuracy is reported against the exact wave and the FE cantilever for the same parameters"
        ),
        passed: ok,
        open,
        table,
        notes: vec!["the cantilever runs are 42x18 (3 cells through the height): their accuracy is coarse-mesh accuracy; compare rows with each other".into()],
        plots: Vec::new(),
        data: json!({}),
    })
}
