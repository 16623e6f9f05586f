//! Large deformation: homogeneous compression to J = 0.5, a rigidly spinning disc (J and ρ must
//! stay constant), and a wall impact fast enough to shock, each against its exact solution.

use mpfv_analytic::compression::WallImpact;
use mpfv_analytic::ExactSolution;
use mpfv_solver::scene::NamedField;
use mpfv_solver::with_sim;
use mpfv_verify::error::Drawn;
use mpfv_verify::Error;
use rayon::prelude::*;
use serde_json::{json, Value};

use super::driver::{run_through, simulate_then, Trace};
use super::{scene_from, Ctx, StudyReport, Table};
use mpfv_verify::fields::{scene_material, solution};
use mpfv_verify::plot::{Curve, CurveStyle, XyPlot};

const DENSITIES: [&str; 4] = [
    "compressible",
    "nonconservative",
    "incompressible",
    "mesh_density",
];

/// Handling, J error, density error, stress error, solver error.
type CompressionRow = (String, f64, f64, f64, Option<String>);
/// Handling, the cells at the end, solver error.
type EndCells = (String, Vec<[f64; 4]>, Option<String>);

/// Cell state at the end of a 1D run: (x, ρ, σ11, φ).
fn cells_1d(sim: &mpfv_solver::AnySimulation) -> Vec<[f64; 4]> {
    with_sim!(sim, s => {
        let f = s.cell_fields();
        (0..f.x.len()).map(|k| [f.x[k][0], f.rho[k], f.sigma[k][(0, 0)], f.phi[k]]).collect()
    })
}

fn with_density(base: &Value, density: &str) -> Value {
    let mut j = base.clone();
    j["scheme"]["density"] = json!(density);
    j
}

/// Homogeneous uniaxial-strain compression to stretch (= J) 0.5.
fn compression(ctx: &Ctx, table: &mut Table, notes: &mut Vec<String>) -> Result<bool, Error> {
    let case = ctx.case_scene("compression_1d.json")?;
    let mut base = case;
    let params = base["boundaries"]["x_max"]["prescribed"]["params"].clone();
    let rate = params["rate"]
        .as_f64()
        .ok_or_else(|| Error::Input("compression_1d: params.rate".into()))?;
    let end = (0.5 - 1.0) / rate; // stretch 1 + rate t = 0.5
    base["end_time"] = json!(end);
    base["output"] = json!({ "interval": end / 10.0 });
    base["domain"]["cells"] = json!([if ctx.quick() { 16 } else { 64 }]);
    ctx.keep_scene("large_deformation", "compression_to_half", &base)?;
    let field = NamedField {
        name: "uniaxial_compression".into(),
        params,
    };
    let results: Vec<Result<CompressionRow, Error>> = DENSITIES
        .par_iter()
        .map(|d| {
            let j = with_density(&base, d);
            let scene = scene_from(&j)?;
            let exact = solution::<1>(&field, &scene).map_err(Error::Field)?;
            let mut cells = Vec::new();
            let t = simulate_then(&scene, end / 10.0, None, &run_through, &mut |s| {
                cells = cells_1d(s)
            })?;
            let last = t.samples.last();
            let j_err = last
                .map(|s| {
                    (s.j_range[0] / 0.5 - 1.0)
                        .abs()
                        .max((s.j_range[1] / 0.5 - 1.0).abs())
                })
                .unwrap_or(f64::NAN);
            let (mut rho_err, mut sig_err) = (0.0f64, 0.0f64);
            let sig_scale = exact.state(&[0.25], end).sigma[0][0].abs();
            for c in cells.iter().filter(|c| c[3] >= 0.99) {
                let e = exact.state(&[c[0]], end);
                rho_err = rho_err.max((c[1] / e.rho - 1.0).abs());
                sig_err = sig_err.max((c[2] - e.sigma[0][0]).abs() / sig_scale);
            }
            Ok((d.to_string(), j_err, rho_err, sig_err, t.error))
        })
        .collect();
    let mut ok = true;
    for r in results {
        let (d, j_err, rho_err, sig_err, err) = r?;
        let pass = err.is_none() && j_err <= 0.01 && rho_err <= 0.02;
        if d == "compressible" {
            ok &= pass;
        }
        table.push(vec![
            "compression to J = 0.5".into(),
            d.clone(),
            format!(
                "max |J/J_exact - 1| {j_err:.2e}; density {rho_err:.2e}; sigma11 {sig_err:.2e} (of |sigma11|)"
            ),
            err.map(|e| format!("stopped: {e}")).unwrap_or_else(|| if pass { "J <= 1%, density <= 2%: met".into() } else { "J <= 1%, density <= 2%: not met".into() }),
        ]);
    }
    notes.push(format!(
        "compression to J = 0.5 ({} cells): gated on the default (compressible) handling; others reported",
        base["domain"]["cells"][0]
    ));
    Ok(ok)
}

/// Largest |J − 1| over a revolution of the spinning disc asked of the B-spline kernel
/// (the target for the improved scheme at 64×64, docs/bodies_in_void.md).
const J_TARGET: f64 = 1e-2;

/// The rigidly spinning disc: the paper's scheme with Cayley and explicit Euler, and the
/// quadratic B-spline marker kernel alone and with the improved options.
fn disc(ctx: &Ctx, table: &mut Table, open: &mut Vec<String>) -> Result<Vec<Curve>, Error> {
    let n = if ctx.quick() { 32 } else { 64 };
    let (radius, omega) = (0.3, 12.0);
    let field =
        json!({ "name": "rigid_rotation", "params": { "omega": omega, "centre": [0.0, 0.0] } });
    let revolution = std::f64::consts::TAU / omega;
    let base = json!({
        "dimension": 2,
        "domain": { "min": [-0.5, -0.5], "max": [0.5, 0.5], "cells": [n, n] },
        "boundaries": { "x_min": "no_slip", "x_max": "no_slip", "y_min": "no_slip", "y_max": "no_slip" },
        "bodies": [{ "shape": { "ball": { "centre": [0.0, 0.0], "radius": radius } },
                     "material": { "model": "neo_hookean", "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 } }],
        "initial": field,
        "body_force": { "field": field },
        "end_time": revolution,
        "output": { "interval": revolution / 20.0 }
    });
    ctx.keep_scene("large_deformation", "spinning_disc", &base)?;
    // The paper's scheme with either F update, then the quadratic B-spline marker kernel (L the
    // exact gradient of the velocity that moves the markers, with its adjoint force) alone and
    // with the improved options.
    let bspline = super::bspline_options();
    let mut improved_bspline = super::improved_options("advective_plus_sound");
    improved_bspline
        .as_object_mut()
        .unwrap()
        .extend(bspline.as_object().unwrap().clone());
    let configs: Vec<(&str, Value)> = vec![
        ("cayley", json!({ "f_update": "cayley" })),
        ("explicit_euler", json!({ "f_update": "explicit_euler" })),
        ("bspline", bspline),
        ("improved+bspline", improved_bspline),
    ];
    let runs = disc_runs(&base, &field, &configs, revolution);
    let mut curves = Vec::new();
    let mut devs = Vec::new();
    for r in runs {
        let (f, t, pos_err) = r?;
        let DiscMeasures {
            ke,
            j_dev,
            m_dev,
            c_dev,
        } = DiscMeasures::of(&t);
        let round_off = 1e-10;
        let pass = t.error.is_none() && j_dev <= round_off && m_dev <= round_off;
        devs.push((f.clone(), pass, j_dev, ke));
        table.push(vec![
            format!("spinning disc, one revolution, {n}x{n}, tip speed {:.1} m/s", omega * radius),
            match f.as_str() {
                "cayley" | "explicit_euler" => format!("f_update = {f}"),
                _ => format!("{f} (Cayley)"),
            },
            format!(
                "max |J - 1| {j_dev:.2e}; markers max |rho/rho0 - 1| {m_dev:.2e}; full cells {c_dev:.2e}; kinetic energy kept {ke:.3}; marker position error {:.2e} R",
                pos_err / radius
            ),
            match &t.error {
                Some(e) => format!("stopped: {e}"),
                None if f == "cayley" => format!("J and marker density to round-off (<= {round_off:.0e}): {}", if pass { "met" } else { "not met" }),
                None if f == "explicit_euler" => "reported (explicit Euler grows det F by (omega dt)^2 per step)".into(),
                None => format!(
                    "max |J - 1| <= {J_TARGET:.0e} (issue 18's target for 64x64): {}; kinetic energy kept {ke:.3} (rigid rotation keeps 1)",
                    if j_dev <= J_TARGET { "met" } else { "not met" }
                ),
            },
        ]);
        curves.extend(disc_curves(&f, &t, revolution));
    }
    if let [(_, false, j_cayley, ke), (_, _, j_euler, _), ..] = devs.as_slice() {
        open.push(format!(
            "the spinning disc ({n}x{n}, Cayley) should keep J and the marker density at 1 to round-off (<= 1e-10); measured max |J - 1| = {j_cayley:.2e} (explicit Euler: {j_euler:.2e}, so the F update is not what limits it). The scheme's mesh velocity does not stay rigid: the disc keeps {ke:.2} of its kinetic energy over the revolution, and a velocity gradient that is not trace-free changes det F under any F update"
        ));
    }
    Ok(curves)
}

/// What a disc run keeps of the rigid rotation: kinetic energy (end / start), and the largest
/// |J − 1| over the markers, |ρ/ρ0 − 1| over the markers and over the full cells.
struct DiscMeasures {
    ke: f64,
    j_dev: f64,
    m_dev: f64,
    c_dev: f64,
}

impl DiscMeasures {
    fn of(t: &Trace) -> Self {
        let ke = match (t.samples.first(), t.samples.last()) {
            (Some(a), Some(b)) => b.kinetic / a.kinetic,
            _ => f64::NAN,
        };
        let j_dev = t
            .samples
            .iter()
            .map(|s| (s.j_range[0] - 1.0).abs().max((s.j_range[1] - 1.0).abs()))
            .fold(0.0, f64::max);
        let m_dev = t
            .samples
            .iter()
            .map(|s| s.marker_rho_dev)
            .fold(0.0, f64::max);
        let c_dev = t.samples.iter().map(|s| s.cell_rho_dev).fold(0.0, f64::max);
        Self {
            ke,
            j_dev,
            m_dev,
            c_dev,
        }
    }
}

/// One revolution of the disc per scheme, in parallel: (scheme name, trace, the largest marker
/// position error against the exact rotation at the end).
fn disc_runs(
    base: &Value,
    field: &Value,
    configs: &[(&str, Value)],
    revolution: f64,
) -> Vec<Result<(String, Trace, f64), Error>> {
    configs
        .par_iter()
        .map(|(f, scheme)| {
            let mut j = base.clone();
            j["scheme"] = scheme.clone();
            let scene = scene_from(&j)?;
            let exact = solution::<2>(&NamedField { name: "rigid_rotation".into(), params: field["params"].clone() }, &scene).map_err(Error::Field)?;
            let mut pos_err = f64::NAN;
            let t = simulate_then(&scene, revolution / 40.0, None, &run_through, &mut |s| {
                with_sim!(s, s => {
                    let m = s.markers();
                    let time = s.time();
                    pos_err = (0..m.len())
                        .map(|i| {
                            let e = exact.state_at_reference(&[m.X[i][0], m.X[i][1 % m.X[i].len()]], time);
                            ((m.x[i][0] - e.x[0]).powi(2) + (m.x[i][1 % m.x[i].len()] - e.x[1]).powi(2)).sqrt()
                        })
                        .fold(0.0, f64::max);
                })
            })?;
            Ok((f.to_string(), t, pos_err))
        })
        .collect()
}

/// The disc's curves of one scheme: max |J − 1|, kinetic energy, and the full cells' density.
fn disc_curves(f: &str, t: &Trace, revolution: f64) -> [Curve; 3] {
    [
        Curve {
            label: format!("{f}: max |J - 1| over markers"),
            points: t
                .samples
                .iter()
                .map(|s| {
                    (
                        s.t / revolution,
                        (s.j_range[0] - 1.0)
                            .abs()
                            .max((s.j_range[1] - 1.0).abs())
                            .max(1e-17),
                    )
                })
                .collect(),
            style: CurveStyle::Line,
        },
        Curve {
            label: format!("{f}: kinetic energy / start"),
            points: t
                .samples
                .iter()
                .map(|s| (s.t / revolution, s.kinetic / t.samples[0].kinetic))
                .collect(),
            style: CurveStyle::Dots,
        },
        Curve {
            label: format!("{f}: max |rho/rho0 - 1| over full cells"),
            points: t
                .samples
                .iter()
                .map(|s| (s.t / revolution, s.cell_rho_dev.max(1e-17)))
                .collect(),
            style: CurveStyle::Dashed,
        },
    ]
}

/// A wall impact at a quarter of the wave speed: a strong shock against Rankine–Hugoniot.
fn shock(
    ctx: &Ctx,
    table: &mut Table,
    notes: &mut Vec<String>,
) -> Result<(bool, Vec<Curve>), Error> {
    let mut base = ctx.case_scene("wall_impact_1d.json")?;
    let material = scene_material(&scene_from(&base)?).map_err(Error::Field)?;
    let speed = 0.25 * material.p_wave_speed();
    let exact = WallImpact {
        speed,
        length: 1.0,
        material,
    };
    let end = 0.8 * exact.valid_until();
    base["initial"]["params"]["speed"] = json!(speed);
    base["end_time"] = json!(end);
    base["output"] = json!({ "interval": end / 8.0 });
    base["domain"]["cells"] = json!([if ctx.quick() { 40 } else { 100 }]);
    ctx.keep_scene("large_deformation", "shock_impact", &base)?;
    let h = 1.25 / base["domain"]["cells"][0].as_f64().unwrap_or(1.0);
    let rho1 = material.rho0 / exact.compressed_stretch();
    let xs = (exact.shock_speed() - speed) * end;
    let runs: Vec<Result<EndCells, Error>> = DENSITIES
        .par_iter()
        .map(|d| {
            let scene = scene_from(&with_density(&base, d))?;
            let mut cells = Vec::new();
            let t = simulate_then(&scene, end / 8.0, None, &run_through, &mut |s| {
                cells = cells_1d(s)
            })?;
            Ok((d.to_string(), cells, t.error))
        })
        .collect();
    let mut ok = true;
    let mut curves = Vec::new();
    for r in runs {
        let (d, cells, err) = r?;
        let (plateau_err, shift) = shock_errors(&cells, h, xs, material.rho0, rho1);
        let pass = err.is_none() && plateau_err.abs() <= 0.02 && shift.abs() <= 2.0;
        if d == "compressible" {
            ok &= pass;
        }
        table.push(vec![
            format!("wall impact at v = c/4 = {speed:.2} m/s, stretch {:.3} behind the shock", exact.compressed_stretch()),
            d.clone(),
            format!("plateau density {plateau_err:+.2e} of Rankine-Hugoniot; shock position {shift:+.2} cells"),
            err.map(|e| format!("stopped: {e}")).unwrap_or_else(|| format!("plateau <= 2%, shock <= 2 cells: {}", if pass { "met" } else { "not met" })),
        ]);
        curves.push(Curve {
            label: d.clone(),
            points: cells
                .iter()
                .filter(|c| c[3] >= 0.5)
                .map(|c| (c[0], c[1]))
                .collect(),
            style: CurveStyle::LineDots,
        });
    }
    let fine: Vec<(f64, f64)> = (0..=500)
        .map(|k| {
            let x = k as f64 / 500.0 * (1.0 - speed * end);
            (x, exact.state(&[x], end).rho)
        })
        .collect();
    curves.push(Curve {
        label: "exact (Rankine-Hugoniot)".into(),
        points: fine,
        style: CurveStyle::Dashed,
    });
    notes.push("shock: gated on the default (compressible) handling; others reported".into());
    Ok((ok, curves))
}

/// The shocked plateau's density error relative to Rankine–Hugoniot's `rho1`, and the shock's
/// shift in cells from the exact position `xs`. Plateau: the full cells in the inner half of the
/// shocked region; shock: the last full cell, from the wall, above the mid density.
fn shock_errors(cells: &[[f64; 4]], h: f64, xs: f64, rho0: f64, rho1: f64) -> (f64, f64) {
    let plateau: Vec<f64> = cells
        .iter()
        .filter(|c| c[0] > 2.0 * h && c[0] < 0.5 * xs && c[3] >= 0.99)
        .map(|c| c[1])
        .collect();
    let mean = plateau.iter().sum::<f64>() / plateau.len().max(1) as f64;
    let mid = 0.5 * (rho0 + rho1);
    let x_meas = cells
        .iter()
        .filter(|c| c[1] > mid && c[3] >= 0.99)
        .map(|c| c[0])
        .fold(f64::NAN, f64::max);
    (mean / rho1 - 1.0, (x_meas - xs) / h)
}

/// The cantilever at large deflection: the softening of the mean tip deflection from a small
/// load to one whose linear deflection is 35% of the length, against the elastica's (the ratio
/// cancels the scheme's own stiffness error at small loads).
fn elastica(
    ctx: &Ctx,
    table: &mut Table,
    notes: &mut Vec<String>,
    open: &mut Vec<String>,
) -> Result<bool, Error> {
    let mut cant = ctx.cantilever_scene()?;
    let nx = if ctx.quick() { 42 } else { 70 };
    let h = 1.4 / nx as f64;
    // Room below for the swing to twice the static deflection.
    cant["domain"]["min"] = json!([-0.2, -1.0]);
    cant["domain"]["cells"] = json!([nx, (1.2 / h).round() as usize]);
    let b = super::beam(&cant)?;
    let g_large = 0.35 * b.length / b.self_weight_tip_deflection(1.0);
    let g_small = g_large / 20.0;
    let fe = mpfv_analytic::fe::convergence_study(&b, 2, 0.0, g_small, true)
        .map_err(|e| Error::Reference(format!("FE reference: {e:?}")))?;
    let period = 1.0 / fe.extrapolated_frequency.unwrap_or(f64::NAN);
    // The load ramps up over three small-load periods, then one period is averaged.
    let ramp = 3.0 * period;
    let periods = 4.0;
    // The suite's default (the paper's force, the cell clamp) and the B-spline kernel with its
    // adjoint force and the wall clamp.
    let configs = [
        ("paper, cell clamp", "", Value::Null),
        ("adjoint + B-spline kernel, wall clamp", "_bspline_wall", {
            let mut o = super::bspline_options();
            o["region_boundary"] = json!("wall");
            o
        }),
    ];
    let plan = LoadPlan {
        ramp,
        period,
        periods,
        tip: b.length,
    };
    let el = b.elastica(0.0, b.self_weight_load(g_large), 4000);
    let lin_large = b.self_weight_tip_deflection(g_large);
    let ratio_exact = el.tip_deflection() / lin_large;
    let mut ok = true;
    for (label, suffix, scheme) in &configs {
        let (means, finished) =
            elastica_means(ctx, &cant, scheme, suffix, [g_small, g_large], &plan)?;
        ok &= finished;
        let ((_, d_small, _, e_small), (_, d_large, x_large, e_large)) =
            (means[0].clone(), means[1].clone());
        let ratio = (d_large / d_small) * (g_small / g_large);
        let pass = finished && (ratio / ratio_exact - 1.0).abs() <= 0.05;
        // Gated for the B-spline kernel (it meets the 5%), an open target for the paper's.
        ok &= pass || suffix.is_empty();
        if finished && !pass && suffix.is_empty() {
            open.push(format!(
                "the cantilever at large deflection ({nx} cells along, linear tip 0.35 L, {label}) should soften like the elastica (mean tip deflection per unit load {ratio_exact:.3} of the small load's, within 5%); measured {ratio:.3}: the mean tip sits {d_large:.3} m down against the elastica's {:.3} m, too soft at large rotation",
                el.tip_deflection()
            ));
        }
        table.push(vec![
            format!("cantilever at large deflection, {nx}x{}, {periods} periods", cant["domain"]["cells"][1]),
            format!("{label}: g = {g_small:.1} and {g_large:.1} m/s^2 (linear tip {:.3} L at the large)", lin_large / b.length),
            format!(
                "mean tip deflection {d_small:.4e} and {d_large:.4e} m: softening {ratio:.3}; mean tip x shift {x_large:+.4e} m",
            ),
            format!(
                "elastica softening {ratio_exact:.3} (tip {:.4e} m, x shift {:+.4e} m), within 5%: {}{}",
                el.tip_deflection(),
                el.tip_x() - b.length,
                if pass { "met" } else { "not met" },
                match (e_small, e_large) {
                    (None, None) => String::new(),
                    (a, b) => format!("; stopped: {}", a.or(b).unwrap_or_default()),
                }
            ),
        ]);
    }
    notes.push("large deflection: gravity ramped up over three small-load FE periods (`ramped_gravity`), then the tip averaged over the next period; the softening ratio (mean tip deflection per unit load, large over small) is compared with the elastica's over linear Euler-Bernoulli, so the scheme's small-load stiffness error cancels".into());
    // Gated: every run finishes, and the B-spline kernel's softening is within 5%.
    Ok(ok)
}

/// How a large-deflection run loads the beam: gravity ramped over `ramp` (s), the run
/// `periods` small-load FE periods of `period` (s) long, the tip probe at x = `tip`.
struct LoadPlan {
    ramp: f64,
    period: f64,
    periods: f64,
    tip: f64,
}

/// Mean tip deflection per load (after the ramp, over whole periods): (g, mean deflection
/// down, mean x shift, the run's error), and whether every run finished.
#[allow(clippy::type_complexity)]
fn elastica_means(
    ctx: &Ctx,
    cant: &Value,
    scheme: &Value,
    suffix: &str,
    loads: [f64; 2],
    plan: &LoadPlan,
) -> Result<(Vec<(f64, f64, f64, Option<String>)>, bool), Error> {
    let runs: Vec<Result<(f64, Trace), Error>> = loads
        .par_iter()
        .map(|&g| {
            let mut j = cant.clone();
            if !scheme.is_null() {
                j["scheme"] = scheme.clone();
            }
            j["body_force"] = json!({ "field": { "name": "ramped_gravity", "params": { "g": [0.0, -g], "ramp": plan.ramp } } });
            j["end_time"] = json!(plan.periods * plan.period);
            j["output"] = json!({ "interval": plan.period / 4.0 });
            ctx.keep_scene("large_deformation", &format!("cantilever_g{g:.0}{suffix}"), &j)?;
            let t = simulate_then(&scene_from(&j)?, plan.period / 40.0, Some([plan.tip, 0.0, 0.0]), &run_through, &mut |_| {})?;
            Ok((g, t))
        })
        .collect();
    let mut means = Vec::new();
    let mut finished = true;
    for r in runs {
        let (g, t) = r?;
        let wy = super::long::windows(&t, 1, plan.period, plan.ramp);
        let wx = super::long::windows(&t, 0, plan.period, plan.ramp);
        let mean = |w: &[super::long::Window]| {
            w.iter().map(|x| x.mean).sum::<f64>() / w.len().max(1) as f64
        };
        finished &= t.error.is_none();
        means.push((g, -mean(&wy), mean(&wx), t.error.clone()));
    }
    Ok((means, finished))
}

/// Runs the four.
pub fn run(ctx: &Ctx) -> Result<StudyReport, Error> {
    let mut table = Table::new(&["test", "variant", "measured", "criterion"]);
    let mut notes = Vec::new();
    let c_ok = compression(ctx, &mut table, &mut notes)?;
    ctx.say("  large_deformation: compression done");
    notes.push("spinning disc: rigid rotation held by its centripetal body force (mpfv-analytic `rigid_rotation`): the exact J is 1 and ρ is ρ0 for all time".into());
    let mut open = Vec::new();
    let d_curves = disc(ctx, &mut table, &mut open)?;
    ctx.say("  large_deformation: disc done");
    let (s_ok, s_curves) = shock(ctx, &mut table, &mut notes)?;
    ctx.say("  large_deformation: shock done");
    let e_ok = elastica(ctx, &mut table, &mut notes, &mut open)?;
    let dir = ctx.dir("large_deformation");
    mpfv_verify::plot::xy_plot(
        &dir,
        "disc_j",
        &XyPlot {
            title: "Spinning disc: J and density deviations (exact: 0), kinetic energy (exact: 1)"
                .into(),
            x_label: "revolutions".into(),
            y_label: "max deviation (floored at 1e-17)".into(),
            log_y: true,
            curves: d_curves,
        },
    )
    .figure("disc_j")?;
    mpfv_verify::plot::xy_plot(
        &dir,
        "shock_density",
        &XyPlot {
            title: "Wall impact at c/4: density at 0.8 of the transit time".into(),
            x_label: "x (m)".into(),
            y_label: "density (kg/m^3), cells with phi >= 0.5".into(),
            log_y: false,
            curves: s_curves,
        },
    )
    .figure("shock_density")?;
    Ok(StudyReport {
        name: "large_deformation".into(),
        title: "Large deformation: compression to J = 0.5, spinning disc, shock, elastica".into(),
        criterion: "default scheme: compression to J = 0.5 with J within 1% and density within 2% of exact; the c/4 wall impact's plateau density within 2% of Rankine-Hugoniot and its shock within 2 cells; the large-deflection cantilever runs finish (gated); its softening at a load of 0.35 L linear deflection within 5% of the elastica's (open target with the paper's force and the cell clamp; gated with the adjoint force, the B-spline kernel and the wall clamp); the spinning disc keeps J and marker density at 1 to round-off (1e-10) over a revolution (open target); with the quadratic B-spline marker kernel (alone and with the improved options) max |J - 1| <= 1e-2 over the revolution (issue 18's target, reported)".into(),
        passed: c_ok && s_ok && e_ok,
        open,
        table,
        notes,
        plots: vec!["disc_j".into(), "shock_density".into()],
        data: json!({}),
    })
}
