//! CFL sweep: the largest stable Courant number per scheme variant, by bisection, on the 1D
//! standing wave and the 2D cantilever, against the von Neumann prediction.

use mpfv_verify::error::Drawn;
use mpfv_verify::Error;
use rayon::prelude::*;
use serde::Serialize;
use serde_json::{json, Value};

use super::driver::{energy_above, simulate, Trace};
use super::{scene_from, Ctx, StudyReport, Table};
use mpfv_verify::analysis::von_neumann::{growth, max_growth, max_stable_courant, Operator};
use mpfv_verify::compare::{bisect_stable_c, C_HI, C_LO};
use mpfv_verify::plot::{Curve, CurveStyle, XyPlot};

/// Stability is the harness's one definition ([`mpfv_verify::compare::energy_stable`]); these scenes
/// are free of body forces and prescribed faces, so the reference energy is the first sample.
const GROWTH_TOL: f64 = mpfv_verify::compare::ENERGY_GROWTH_TOL;
/// One scheme variant: a name and the `scheme` fields it sets.
#[derive(Clone, Debug, Serialize)]
pub struct Variant {
    /// Short name.
    pub name: String,
    /// Scheme fields set on top of the scene's.
    pub scheme: Value,
}

fn variant(density: &str, rusanov: &str, f_update: &str, extra: Option<(&str, &str)>) -> Variant {
    let mut scheme = json!({ "density": density, "rusanov_speed": rusanov, "f_update": f_update });
    let mut name = format!("{density} / {rusanov} / {f_update}");
    if let Some((k, v)) = extra {
        scheme[k] = json!(v);
        name = format!("{name} / {v}");
    }
    Variant { name, scheme }
}

/// The second-order options together: Verlet, Van Leer MUSCL, the sound speed in the
/// Rusanov flux, the linear-fit transfer; and the same with the advective Rusanov speed.
fn improved(rusanov: &str) -> Variant {
    Variant {
        name: format!("improved / {rusanov}"),
        scheme: super::improved_options(rusanov),
    }
}

/// Name prefix of the improved variants (no von Neumann prediction: the analysis is AB2's).
const IMPROVED_PREFIX: &str = "improved";

/// The swept variants: density handling × Rusanov speed × F update with the paper's AB2, plus
/// the other stress force where the scene's default is one of them, plus the improved options
/// (with either Rusanov speed).
fn variants(quick: bool, other_force: &str) -> Vec<Variant> {
    let densities = [
        "compressible",
        "nonconservative",
        "velocity_form",
        "incompressible",
        "mesh_density",
    ];
    let mut out = Vec::new();
    if quick {
        for d in densities {
            out.push(variant(d, "advective", "cayley", None));
        }
        out.push(variant(
            "compressible",
            "advective_plus_sound",
            "cayley",
            None,
        ));
        out.push(variant("compressible", "advective", "explicit_euler", None));
        out.push(improved("advective_plus_sound"));
        return out;
    }
    for d in densities {
        for r in ["advective", "advective_plus_sound"] {
            for f in ["cayley", "explicit_euler"] {
                out.push(variant(d, r, f, None));
            }
        }
    }
    for r in ["advective", "advective_plus_sound"] {
        out.push(variant(
            "compressible",
            r,
            "cayley",
            Some(("stress_force", other_force)),
        ));
    }
    out.push(improved("advective_plus_sound"));
    out.push(improved("advective_plus_sound_inside"));
    out.push(improved("advective"));
    out
}

/// One tested Courant number.
#[derive(Clone, Debug, Serialize)]
pub struct Probe {
    /// Courant number.
    pub cfl: f64,
    /// Largest energy over the first sample's.
    pub energy_ratio: f64,
    /// Stable by the criterion.
    pub stable: bool,
    /// The solver error or stop reason, if any.
    pub error: Option<String>,
    /// Steps and wall time.
    pub steps: u64,
    /// Wall time (s).
    pub wall: f64,
}

/// Bisection result for one variant on one scene.
#[derive(Clone, Debug, Serialize)]
pub struct Sweep {
    /// Variant name.
    pub variant: String,
    /// Largest stable Courant number found (None: unstable at the bracket's low end).
    pub max_stable: Option<f64>,
    /// Smallest unstable Courant number tested (None: stable at the bracket's top).
    pub min_unstable: Option<f64>,
    /// Every run, in the order taken.
    pub probes: Vec<Probe>,
}

fn probe_of(cfl: f64, t: &Trace) -> Probe {
    let ratio = t.max_energy_ratio();
    let stable = mpfv_verify::compare::energy_stable(t.error.is_some(), ratio, 1.0);
    Probe {
        cfl,
        energy_ratio: ratio,
        stable,
        error: t.error.clone(),
        steps: t.steps,
        wall: t.wall,
    }
}

fn bisect(run: &dyn Fn(f64) -> Result<Probe, Error>, iters: usize) -> Result<Sweep, Error> {
    let mut probes = Vec::new();
    let mut failed = None;
    let (max_stable, min_unstable) = bisect_stable_c(iters, |c| {
        if failed.is_some() {
            return None;
        }
        match run(c) {
            Ok(p) => {
                let stable = p.stable;
                probes.push(p);
                Some(stable)
            }
            Err(e) => {
                failed = Some(e);
                None
            }
        }
    });
    if let Some(e) = failed {
        return Err(e);
    }
    Ok(Sweep {
        variant: String::new(),
        max_stable,
        min_unstable,
        probes,
    })
}

/// A scene for one (variant, Courant number).
struct Setup {
    label: &'static str,
    base: Value,
    period: f64,
    periods: f64,
    samples_per_period: f64,
    operator: Operator,
    iters: usize,
    other_force: &'static str,
}

fn scene_for(s: &Setup, v: &Variant, cfl: f64) -> Result<mpfv_solver::Scene, Error> {
    let mut j = s.base.clone();
    for (k, val) in v.scheme.as_object().into_iter().flatten() {
        j["scheme"][k] = val.clone();
    }
    j["scheme"]["cfl"] = json!(cfl);
    j["end_time"] = json!(s.periods * s.period);
    j["output"] = json!({ "interval": s.period / s.samples_per_period });
    scene_from(&j)
}

fn sweep(ctx: &Ctx, s: &Setup) -> Result<Vec<Sweep>, Error> {
    let vs = variants(ctx.quick, s.other_force);
    let every = s.period / s.samples_per_period;
    let done = std::sync::atomic::AtomicUsize::new(0);
    vs.par_iter()
        .map(|v| {
            let run = |cfl: f64| -> Result<Probe, Error> {
                let scene = scene_for(s, v, cfl)?;
                let t = simulate(&scene, every, None, &energy_above(1.0 + 10.0 * GROWTH_TOL))?;
                Ok(probe_of(cfl, &t))
            };
            let mut sw = bisect(&run, s.iters)?;
            sw.variant = v.name.clone();
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            ctx.say(&format!(
                "  cfl_sweep {}: {n}/{} variants",
                s.label,
                vs.len()
            ));
            Ok(sw)
        })
        .collect()
}

fn fmt_c(x: Option<f64>, below: bool) -> String {
    match x {
        Some(c) if c >= C_HI => format!(">= {C_HI:.2}"),
        Some(c) => format!("{c:.3}"),
        None if below => format!("< {C_LO:.2}"),
        None => "-".into(),
    }
}

/// The two scenes of the sweep: the standing wave (1D) and the cantilever without gravity, set
/// moving at 0.1 m/s downwards against its clamp (an impulsive start that excites every mode
/// the mesh holds).
fn setups(ctx: &Ctx) -> Result<[Setup; 2], Error> {
    let wave = ctx.base_scene("standing_wave_1d.json")?;
    let c_wave = super::p_wave_speed(&wave)?;
    let mut cant = ctx.cantilever_scene()?;
    cant.as_object_mut().map(|o| o.remove("body_force"));
    cant["bodies"][0]["velocity"] = json!([0.0, -0.1]);
    cant["domain"]["cells"] = if ctx.quick {
        json!([28, 12])
    } else {
        json!([42, 18])
    };
    let beam_period = super::beam_period(&cant)?;
    let nu = cant["bodies"][0]["material"]["nu"].as_f64().unwrap_or(0.3);
    let shear_ratio = ((1.0 - 2.0 * nu) / (2.0 * (1.0 - nu))).sqrt();
    Ok([
        Setup {
            label: "standing wave 1D (64 cells)",
            base: wave,
            period: 1.0 / c_wave,
            periods: if ctx.quick { 10.0 } else { 20.0 },
            samples_per_period: 10.0,
            operator: Operator {
                dimension: 1,
                kappa: 0.0,
                shear_ratio: 1.0,
            },
            iters: if ctx.quick { 6 } else { 8 },
            other_force: "adjoint",
        },
        Setup {
            label: if ctx.quick {
                "cantilever 2D (28x12)"
            } else {
                "cantilever 2D (42x18)"
            },
            base: cant,
            period: beam_period,
            periods: if ctx.quick { 1.0 } else { 3.0 },
            samples_per_period: 20.0,
            operator: Operator {
                dimension: 2,
                kappa: 0.0,
                shear_ratio,
            },
            iters: if ctx.quick { 5 } else { 7 },
            other_force: "divergence",
        },
    ])
}

/// Runs the sweep on both scenes.
pub fn run(ctx: &Ctx) -> Result<StudyReport, Error> {
    let setups = setups(ctx)?;
    let mut table = Table::new(&[
        "scene",
        "variant",
        "max stable C (measured)",
        "first unstable C",
        "predicted (von Neumann)",
        "runs",
    ]);
    let mut sweeps = Vec::new();
    let mut passed = true;
    let mut notes = Vec::new();
    for s in &setups {
        let res = sweep(ctx, s)?;
        for sw in &res {
            let rusanov = sw.variant.contains("advective_plus_sound");
            let op = Operator {
                kappa: if rusanov { 1.0 } else { 0.0 },
                ..s.operator
            };
            let predicted = if sw.variant.starts_with(IMPROVED_PREFIX) {
                "– (the analysis is of AB2)".to_string()
            } else {
                format!("{:.3}", max_stable_courant(&op, 1e-6, 3.0))
            };
            table.push(vec![
                s.label.into(),
                sw.variant.clone(),
                fmt_c(sw.max_stable, true),
                fmt_c(sw.min_unstable, false),
                predicted,
                sw.probes.len().to_string(),
            ]);
            if sw.variant == DEFAULT_VARIANT {
                let ok = sw.max_stable.is_some_and(|c| c >= 0.3);
                passed &= ok;
                notes.push(format!(
                    "{}: the default scheme's largest stable C is {} (needs >= 0.3, the default CFL){}",
                    s.label,
                    fmt_c(sw.max_stable, true),
                    if ok { "" } else { " - FAILED" }
                ));
            }
        }
        sweeps.push(json!({ "scene": s.label, "sweeps": res }));
    }
    let plots = plots(ctx, &setups[0])?;
    Ok(StudyReport {
        name: "cfl_sweep".into(),
        title: "CFL sweep: largest stable Courant number".into(),
        criterion: format!(
            "stable = no solver error and total energy (kinetic on the mesh + strain on the markers) at most {:.0}% above its first sample over the run ({} periods of the wave, {} of the beam); the gate: the default scheme is stable at the default C = 0.3 on both scenes",
            100.0 * GROWTH_TOL,
            setups[0].periods,
            setups[1].periods
        ),
        passed,
        open: Vec::new(),
        table,
        notes,
        plots,
        data: json!({ "setups": sweeps, "growth_tol": GROWTH_TOL }),
    })
}

/// The scene's own scheme: compressible / advective / cayley with the scene's stress force.
const DEFAULT_VARIANT: &str = "compressible / advective / cayley";

/// Energy ratio against C on a grid for five variants of the wave (the improved one among them), with the prediction for the
/// wave's own mode and for the worst mode.
fn plots(ctx: &Ctx, s: &Setup) -> Result<Vec<String>, Error> {
    let grid: Vec<f64> = (1..=if ctx.quick { 10 } else { 20 })
        .map(|k| k as f64 * if ctx.quick { 0.2 } else { 0.1 })
        .collect();
    let chosen = [
        variant("compressible", "advective", "cayley", None),
        variant("compressible", "advective_plus_sound", "cayley", None),
        variant("compressible", "advective", "explicit_euler", None),
        variant("mesh_density", "advective", "cayley", None),
        improved("advective_plus_sound"),
    ];
    let every = s.period / s.samples_per_period;
    let runs: Vec<Result<Curve, Error>> = chosen
        .par_iter()
        .map(|v| {
            let mut pts = Vec::new();
            for &c in &grid {
                let scene = scene_for(s, v, c)?;
                let t = simulate(&scene, every, None, &energy_above(PLOT_CAP))?;
                pts.push((c, final_ratio(&t).min(PLOT_CAP)));
            }
            Ok(Curve {
                label: v.name.clone(),
                points: pts,
                style: CurveStyle::LineDots,
            })
        })
        .collect();
    let mut curves = runs.into_iter().collect::<Result<Vec<_>, _>>()?;
    // Predictions: the wave's own mode (θ = 2πh/λ) and the worst mode, over the run's steps.
    let h = 1.0 / 64.0;
    let theta = std::f64::consts::TAU * h;
    let steps = |c: f64| s.periods / (c * h);
    let fine: Vec<f64> = (1..=200)
        .map(|k| k as f64 * grid[grid.len() - 1] / 200.0)
        .collect();
    curves.push(Curve {
        label: "von Neumann, the wave's mode (advective)".into(),
        points: fine
            .iter()
            .map(|&c| (c, growth(c * theta.sin(), 0.0).powf(2.0 * steps(c))))
            .collect(),
        style: CurveStyle::Dashed,
    });
    curves.push(Curve {
        label: "von Neumann, worst mode from a unit seed (advective)".into(),
        points: fine
            .iter()
            .map(|&c| {
                (
                    c,
                    max_growth(&s.operator, c)
                        .powf(2.0 * steps(c))
                        .min(PLOT_CAP),
                )
            })
            .collect(),
        style: CurveStyle::Dashed,
    });
    let stem = "energy_vs_cfl";
    mpfv_verify::plot::xy_plot(
        &ctx.dir("cfl_sweep"),
        stem,
        &XyPlot {
            title: format!(
                "Standing wave, {} periods: energy change against C (capped at {PLOT_CAP:.0e}: runs stop there)",
                s.periods
            ),
            x_label: "Courant number C".into(),
            y_label: "energy at the end / first sample".into(),
            log_y: true,
            curves,
        },
    )
    .figure(stem)?;
    Ok(vec![stem.into()])
}

/// Where the plotted runs stop and the plot is capped.
const PLOT_CAP: f64 = 1e4;

/// Energy at the last sample over the first's (the decay of a stable run).
fn final_ratio(t: &Trace) -> f64 {
    match (t.samples.first(), t.samples.last()) {
        (Some(a), Some(b)) => b.energy() / a.energy(),
        _ => f64::NAN,
    }
}
