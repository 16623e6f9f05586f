//! Long runs: the 1D standing wave for 100 periods (with the paper's scheme and with the improved
//! options) and the cantilever for 20, with energy drift,
//! amplitude decay and phase error against the exact solution (wave) or the FE reference
//! (cantilever), and for the wave against the von Neumann prediction for its own mode.

use mpfv_analytic::fe::convergence_study;
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use serde_json::json;

use super::driver::{run_through, simulate, Trace};
use super::{beam, p_wave_speed, scene_from, Ctx, StudyReport, Table};
use crate::plot::{Curve, CurveStyle, XyPlot};
use crate::von_neumann::principal_root;

/// Energy may not grow by more than this fraction (of the first sample for the wave, of the
/// largest mechanical energy for the cantilever).
const GROWTH_TOL: f64 = 0.01;
/// The wave's measured energy decay rate must be within this fraction of the prediction.
const DECAY_TOL: f64 = 0.2;
/// Samples per period.
const SAMPLES: f64 = 40.0;

/// One period-long window fitted with `m + a cos ωt + b sin ωt`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Window {
    /// Window start, in periods.
    pub periods: f64,
    /// Amplitude √(a² + b²) (m).
    pub amplitude: f64,
    /// Phase of `R sin(ωt + φ)` (degrees), unwrapped across windows.
    pub phase_deg: f64,
    /// Mean m (m).
    pub mean: f64,
}

/// Least-squares fit per window of one reference period `period` (s) of the probe's component
/// `axis`, from `t0` on.
pub fn windows(trace: &Trace, axis: usize, period: f64, t0: f64) -> Vec<Window> {
    let w = std::f64::consts::TAU / period;
    let pts: Vec<(f64, f64)> = trace
        .samples
        .iter()
        .filter_map(|s| s.probe.map(|p| (s.t, p[axis])))
        .collect();
    let mut out: Vec<Window> = Vec::new();
    let mut k = 0usize;
    loop {
        let (a, b) = (t0 + k as f64 * period, t0 + (k + 1) as f64 * period);
        let win: Vec<&(f64, f64)> = pts.iter().filter(|p| p.0 >= a && p.0 < b).collect();
        if win.len() < 8 || b > pts.last().map(|p| p.0).unwrap_or(0.0) + 1e-9 * period {
            break;
        }
        let mut n = Matrix3::zeros();
        let mut r = Vector3::zeros();
        for (t, y) in win {
            let basis = Vector3::new(1.0, (w * t).cos(), (w * t).sin());
            n += basis * basis.transpose();
            r += basis * *y;
        }
        let Some(c) = n.lu().solve(&r) else { break };
        let mut phase = c[1].atan2(c[2]).to_degrees();
        if let Some(prev) = out.last() {
            while phase - prev.phase_deg > 180.0 {
                phase -= 360.0;
            }
            while phase - prev.phase_deg < -180.0 {
                phase += 360.0;
            }
        }
        out.push(Window {
            periods: (a - t0) / period,
            amplitude: c[1].hypot(c[2]),
            phase_deg: phase,
            mean: c[0],
        });
        k += 1;
    }
    out
}

/// The standing wave's scene and what follows from it.
struct WaveSetup {
    scene: serde_json::Value,
    /// The P-wave speed c (m/s).
    c: f64,
    /// Mode 1 on a unit periodic domain (λ = 1 m): 1/c (s).
    period: f64,
    amplitude: f64,
    cells: f64,
    n_wave: f64,
}

impl WaveSetup {
    fn new(ctx: &Ctx) -> Result<Self, String> {
        let mut scene = ctx.base_scene("standing_wave_1d.json")?;
        let c = p_wave_speed(&scene)?;
        let amplitude = scene["initial"]["params"]["amplitude"]
            .as_f64()
            .unwrap_or(f64::NAN);
        let cells = scene["domain"]["cells"][0].as_f64().unwrap_or(64.0);
        let period = 1.0 / c;
        let n_wave = if ctx.quick() { 20.0 } else { 100.0 };
        scene["end_time"] = json!(n_wave * period);
        scene["output"] = json!({ "interval": period });
        Ok(Self {
            scene,
            c,
            period,
            amplitude,
            cells,
            n_wave,
        })
    }

    /// One wave run: the scene kept, run with a probe at X = 0.25, and its per-period windows.
    fn run(
        &self,
        ctx: &Ctx,
        scene: &serde_json::Value,
        name: &str,
    ) -> Result<(Trace, Vec<Window>), String> {
        ctx.keep_scene("long_runs", name, scene)?;
        let t = simulate(
            &scene_from(scene)?,
            self.period / SAMPLES,
            Some([0.25, 0.0, 0.0]),
            &run_through,
        )?;
        ctx.say(&format!(
            "  long_runs: {name}, {} periods in {:.1} s",
            self.n_wave, t.wall
        ));
        let w = windows(&t, 0, self.period, 0.0);
        Ok((t, w))
    }
}

/// A table row under the previous one's run: the quantity, what was measured, the reference.
fn continuation_row(
    table: &mut Table,
    quantity: impl Into<String>,
    measured: impl Into<String>,
    reference: impl Into<String>,
) {
    table.push(vec![
        String::new(),
        quantity.into(),
        measured.into(),
        reference.into(),
    ]);
}

/// (periods, energy / first sample's) of every sample.
fn energy_ratio(trace: &Trace, period: f64) -> Vec<(f64, f64)> {
    let first = trace
        .samples
        .first()
        .map(|s| s.energy())
        .unwrap_or(f64::NAN);
    trace
        .samples
        .iter()
        .map(|s| (s.t / period, s.energy() / first))
        .collect()
}

/// The paper's standing wave against the von Neumann prediction for its mode.
struct PaperWave {
    windows: Vec<Window>,
    e_ratio: Vec<(f64, f64)>,
    e_end: f64,
    pred_e_end: f64,
    /// The amplification factor of the wave's mode.
    g: nalgebra::Complex<f64>,
    courant: f64,
    theta: f64,
    dt: f64,
    steps_per_period: f64,
    t_first: f64,
    ok: bool,
}

impl PaperWave {
    /// The phase error von Neumann predicts after `periods` periods (degrees).
    fn phase_pred(&self, periods: f64) -> f64 {
        (self.g.arg() - self.courant * self.theta) * self.steps_per_period * periods * 180.0
            / std::f64::consts::PI
    }
}

fn paper_wave(
    ctx: &Ctx,
    setup: &WaveSetup,
    table: &mut Table,
    notes: &mut Vec<String>,
) -> Result<PaperWave, String> {
    let (period, n_wave) = (setup.period, setup.n_wave);
    let (wt, ww) = setup.run(ctx, &setup.scene, "standing_wave_long")?;
    let h = 1.0 / setup.cells;
    let dt = wt.samples.last().map(|s| s.t).unwrap_or(0.0) / wt.steps.max(1) as f64;
    let courant = setup.c * dt / h;
    let theta = std::f64::consts::TAU * h;
    let g = principal_root(courant * theta.sin(), 0.0);
    let steps_per_period = period / dt;
    let e_ratio = energy_ratio(&wt, period);
    let e_end = e_ratio.last().map(|p| p.1).unwrap_or(f64::NAN);
    let t_first = wt.samples.first().map(|s| s.t).unwrap_or(0.0);
    let pred_e_end = g.norm().powf(2.0 * (n_wave * period - t_first) / dt);
    let max_growth = e_ratio.iter().map(|p| p.1).fold(f64::NAN, f64::max) - 1.0;
    let rate_ratio = e_end.ln() / pred_e_end.ln();
    let ok =
        wt.error.is_none() && max_growth <= GROWTH_TOL && (rate_ratio - 1.0).abs() <= DECAY_TOL;
    let wave = PaperWave {
        windows: ww,
        e_ratio,
        e_end,
        pred_e_end,
        g,
        courant,
        theta,
        dt,
        steps_per_period,
        t_first,
        ok,
    };
    table.push(vec![
        format!("standing wave, {n_wave} periods, C = {courant:.3}"),
        "energy at the end / first sample".into(),
        format!("{e_end:.3e}"),
        format!("{pred_e_end:.3e} (von Neumann, the wave's mode)"),
    ]);
    continuation_row(
        table,
        "largest energy growth",
        format!("{:+.2e}", max_growth),
        format!("<= {GROWTH_TOL}"),
    );
    if let Some(l) = wave.windows.last() {
        continuation_row(
            table,
            "amplitude in the last period / exact A",
            format!("{:.3e}", l.amplitude / setup.amplitude),
            format!(
                "{:.3e} (von Neumann)",
                g.norm().powf(l.periods * steps_per_period)
            ),
        );
        continuation_row(
            table,
            format!("phase error after {:.0} periods (deg)", l.periods),
            format!("{:+.1}", l.phase_deg),
            format!("{:+.1} (von Neumann)", wave.phase_pred(l.periods)),
        );
    }
    notes.push(format!(
        "standing wave: energy decay rate {:.3} of the von Neumann prediction (allowed {:.1}..{:.1}){}; the first-order scheme's AB2 velocity update damps the wave (see cfl_sweep)",
        rate_ratio,
        1.0 - DECAY_TOL,
        1.0 + DECAY_TOL,
        if ok { "" } else { " - FAILED" }
    ));
    if let Some(e) = &wt.error {
        notes.push(format!("standing wave stopped: {e}"));
    }
    Ok(wave)
}

/// The standing wave with the second-order options together (Verlet does not damp).
struct ImprovedWave {
    windows: Vec<Window>,
    e_ratio: Vec<(f64, f64)>,
    e_end: f64,
    growth: f64,
    ok: bool,
}

fn improved_wave(
    ctx: &Ctx,
    setup: &WaveSetup,
    table: &mut Table,
    notes: &mut Vec<String>,
) -> Result<ImprovedWave, String> {
    let mut scene = setup.scene.clone();
    for (k, v) in super::improved_options("advective_plus_sound")
        .as_object()
        .into_iter()
        .flatten()
    {
        scene["scheme"][k] = v.clone();
    }
    let (it, iw) = setup.run(ctx, &scene, "standing_wave_long_improved")?;
    let e_ratio = energy_ratio(&it, setup.period);
    let e_end = e_ratio.last().map(|p| p.1).unwrap_or(f64::NAN);
    let growth = e_ratio.iter().map(|p| p.1).fold(f64::NAN, f64::max) - 1.0;
    let ok = it.error.is_none() && growth <= GROWTH_TOL;
    table.push(vec![
        format!("standing wave, improved options, {} periods", setup.n_wave),
        "energy at the end / first sample".into(),
        format!("{e_end:.3e}"),
        "1 (the exact wave keeps its energy)".into(),
    ]);
    continuation_row(
        table,
        "largest energy growth",
        format!("{:+.2e}", growth),
        format!("<= {GROWTH_TOL}"),
    );
    if let Some(l) = iw.last() {
        continuation_row(
            table,
            "amplitude in the last period / exact A",
            format!("{:.3e}", l.amplitude / setup.amplitude),
            "1",
        );
        continuation_row(
            table,
            format!("phase error after {:.0} periods (deg)", l.periods),
            format!("{:+.1}", l.phase_deg),
            "0",
        );
    }
    notes.push(format!(
        "standing wave with the improved options (verlet, van_leer, advective_plus_sound, linear fit): no energy growth beyond {GROWTH_TOL}: {}",
        if ok { "met" } else { "FAILED" }
    ));
    if let Some(e) = &it.error {
        notes.push(format!("improved standing wave stopped: {e}"));
    }
    Ok(ImprovedWave {
        windows: iw,
        e_ratio,
        e_end,
        growth,
        ok,
    })
}

/// The cantilever under gravity (as in the verification case), coarse, against FE.
struct CantileverRun {
    label: String,
    windows: Vec<Window>,
    /// (periods, (total energy − first) / largest mechanical energy).
    drift: Vec<(f64, f64)>,
    n_cant: f64,
    t_fe: f64,
    static_tip: f64,
    c_end: f64,
    ok: bool,
}

fn cantilever(
    ctx: &Ctx,
    table: &mut Table,
    notes: &mut Vec<String>,
) -> Result<CantileverRun, String> {
    let quick = ctx.quick();
    let mut cant = ctx.base_scene("cantilever_2d.json")?;
    // 3 cells through the beam's height in the quick run, 5 in the full one (the verification
    // case's coarsest level).
    cant["domain"]["cells"] = if quick {
        json!([42, 18])
    } else {
        json!([70, 30])
    };
    let b = beam(&cant)?;
    let grav = -cant["body_force"]["gravity"][1].as_f64().unwrap_or(9.81);
    let fe =
        convergence_study(&b, 2, 0.0, grav, true).map_err(|e| format!("FE reference: {e:?}"))?;
    let t_fe = 1.0 / fe.extrapolated_frequency.unwrap_or(f64::NAN);
    let static_tip = fe.extrapolated_tip;
    let n_cant = if quick { 3.0 } else { 20.0 };
    cant["end_time"] = json!(n_cant * t_fe);
    cant["output"] = json!({ "interval": t_fe });
    let label = format!(
        "cantilever {}, {n_cant} periods",
        if quick { "42x18" } else { "70x30" }
    );
    ctx.keep_scene("long_runs", "cantilever_long", &cant)?;
    let tip = [b.length, 0.0, 0.0];
    let ct = simulate(&scene_from(&cant)?, t_fe / SAMPLES, Some(tip), &run_through)?;
    ctx.say(&format!(
        "  long_runs: cantilever {n_cant} periods in {:.1} s",
        ct.wall
    ));
    let cw = windows(&ct, 1, t_fe, 0.0);
    let drift = energy_drift(&ct, t_fe);
    let c_growth = drift.iter().map(|p| p.1).fold(f64::NAN, f64::max);
    let c_end = drift.last().map(|p| p.1).unwrap_or(f64::NAN);
    let ok = ct.error.is_none() && c_growth <= GROWTH_TOL;
    table.push(vec![
        label.clone(),
        "total energy change at the end / largest mechanical energy".into(),
        format!("{c_end:+.3e}"),
        "0 (conservative)".into(),
    ]);
    continuation_row(
        table,
        "largest total energy growth / largest mechanical energy",
        format!("{c_growth:+.2e}"),
        format!("<= {GROWTH_TOL}"),
    );
    if let (Some(f), Some(l)) = (cw.first(), cw.last()) {
        cantilever_rows(table, f, l, t_fe, static_tip);
    }
    notes.push(format!(
        "cantilever: no energy growth beyond {GROWTH_TOL} of the largest mechanical energy: {}",
        if ok { "met" } else { "FAILED" }
    ));
    if let Some(e) = &ct.error {
        notes.push(format!("cantilever stopped: {e}"));
    }
    Ok(CantileverRun {
        label,
        windows: cw,
        drift,
        n_cant,
        t_fe,
        static_tip,
        c_end,
        ok,
    })
}

/// (periods, (total energy − first sample's) / largest mechanical energy) of every sample: the
/// drift of a run that starts at rest, whose total energy (with gravity's potential) starts at 0.
fn energy_drift(trace: &Trace, period: f64) -> Vec<(f64, f64)> {
    let mech_max = trace
        .samples
        .iter()
        .map(|s| s.kinetic + s.strain)
        .fold(0.0, f64::max);
    let e0 = trace.samples.first().map(|s| s.energy()).unwrap_or(0.0);
    trace
        .samples
        .iter()
        .map(|s| (s.t / period, (s.energy() - e0) / mech_max))
        .collect()
}

/// The cantilever's amplitude and phase rows from its first and last windows.
fn cantilever_rows(table: &mut Table, f: &Window, l: &Window, t_fe: f64, static_tip: f64) {
    let slope = if l.periods > 0.0 {
        (l.phase_deg - f.phase_deg) / l.periods
    } else {
        0.0
    };
    // R sin(ωt + φ) with φ drifting at `slope` degrees per reference period.
    let t_num = t_fe / (1.0 + slope / 360.0);
    continuation_row(
        table,
        "tip amplitude, first period / FE static deflection",
        format!("{:.3}", f.amplitude / static_tip),
        "1 (undamped response to a suddenly applied load)",
    );
    continuation_row(
        table,
        "tip amplitude, last period / first period",
        format!("{:.3}", l.amplitude / f.amplitude),
        "1 (undamped)",
    );
    continuation_row(
        table,
        format!("phase drift over {:.0} periods (deg)", l.periods),
        format!("{:+.1}", l.phase_deg - f.phase_deg),
        "0",
    );
    continuation_row(
        table,
        "period from the phase drift (s)",
        format!("{t_num:.5} ({:+.2}%)", 100.0 * (t_num / t_fe - 1.0)),
        format!("{t_fe:.5} (FE, Richardson over 3 meshes)"),
    );
}

/// Runs both long runs.
pub fn run(ctx: &Ctx) -> Result<StudyReport, String> {
    let mut table = Table::new(&["run", "quantity", "measured", "reference / predicted"]);
    let mut notes = Vec::new();
    let setup = WaveSetup::new(ctx)?;
    let wave = paper_wave(ctx, &setup, &mut table, &mut notes)?;
    let imp = improved_wave(ctx, &setup, &mut table, &mut notes)?;
    let cant = cantilever(ctx, &mut table, &mut notes)?;
    let passed = wave.ok && imp.ok && cant.ok;
    let dir = ctx.dir("long_runs");
    energy_plot(&dir, &setup, &wave, &imp, &cant)?;
    amplitude_plot(&dir, &setup, &wave, &imp, &cant)?;
    phase_plot(&dir, &wave, &imp, &cant)?;
    Ok(StudyReport {
        name: "long_runs".into(),
        title: "Long runs: energy drift, amplitude decay, phase error".into(),
        criterion: format!(
            "all runs finish; the energy never grows by more than {GROWTH_TOL} (wave: of its first sample; beam: total with gravity's potential, of the largest mechanical energy); the wave's energy decay rate is within {:.0}% of the von Neumann prediction for its mode",
            100.0 * DECAY_TOL
        ),
        passed,
        open: Vec::new(),
        table,
        notes,
        plots: vec!["energy".into(), "amplitude".into(), "phase".into()],
        data: json!({
            "wave_improved": { "windows": imp.windows, "energy_end": imp.e_end, "largest_growth": imp.growth },
            "wave": { "windows": wave.windows, "courant": wave.courant, "period": setup.period, "energy_end": wave.e_end, "predicted_energy_end": wave.pred_e_end },
            "cantilever": { "windows": cant.windows, "fe_period": cant.t_fe, "fe_static_tip": cant.static_tip, "energy_change_end": cant.c_end },
        }),
    })
}

fn energy_plot(
    dir: &std::path::Path,
    setup: &WaveSetup,
    wave: &PaperWave,
    imp: &ImprovedWave,
    cant: &CantileverRun,
) -> Result<(), String> {
    let wave_pred: Vec<(f64, f64)> = wave
        .e_ratio
        .iter()
        .map(|&(p, _)| {
            (
                p,
                wave.g
                    .norm()
                    .powf(2.0 * (p * setup.period - wave.t_first) / wave.dt),
            )
        })
        .collect();
    crate::plot::xy_plot(
        dir,
        "energy",
        &XyPlot {
            title: format!(
                "Energy over {} wave periods and {} beam periods",
                setup.n_wave, cant.n_cant
            ),
            x_label: "periods".into(),
            y_label: "energy / first sample (wave); 1 + change / max mechanical (beam)".into(),
            log_y: true,
            curves: vec![
                Curve {
                    label: "standing wave".into(),
                    points: wave.e_ratio.clone(),
                    style: CurveStyle::Line,
                },
                Curve {
                    label: "standing wave, von Neumann".into(),
                    points: wave_pred,
                    style: CurveStyle::Dashed,
                },
                Curve {
                    label: "standing wave, improved options".into(),
                    points: imp.e_ratio.clone(),
                    style: CurveStyle::Line,
                },
                Curve {
                    label: cant.label.clone(),
                    points: cant.drift.iter().map(|&(p, d)| (p, 1.0 + d)).collect(),
                    style: CurveStyle::Line,
                },
            ],
        },
    )
    .map_err(|e| e.to_string())
}

/// (window centre in periods, amplitude / scale) of every window.
fn amplitudes(w: &[Window], scale: f64) -> Vec<(f64, f64)> {
    w.iter()
        .map(|x| (x.periods + 0.5, x.amplitude / scale))
        .collect()
}

fn amplitude_plot(
    dir: &std::path::Path,
    setup: &WaveSetup,
    wave: &PaperWave,
    imp: &ImprovedWave,
    cant: &CantileverRun,
) -> Result<(), String> {
    crate::plot::xy_plot(
        dir,
        "amplitude",
        &XyPlot {
            title: "Amplitude per period (least-squares fit over each period)".into(),
            x_label: "periods".into(),
            y_label: "amplitude / exact (wave), / FE static deflection (beam)".into(),
            log_y: true,
            curves: vec![
                Curve {
                    label: "standing wave".into(),
                    points: amplitudes(&wave.windows, setup.amplitude),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: "standing wave, von Neumann".into(),
                    points: wave
                        .windows
                        .iter()
                        .map(|x| {
                            (
                                x.periods + 0.5,
                                wave.g
                                    .norm()
                                    .powf((x.periods + 0.5) * wave.steps_per_period),
                            )
                        })
                        .collect(),
                    style: CurveStyle::Dashed,
                },
                Curve {
                    label: "standing wave, improved options".into(),
                    points: amplitudes(&imp.windows, setup.amplitude),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: cant.label.clone(),
                    points: amplitudes(&cant.windows, cant.static_tip),
                    style: CurveStyle::LineDots,
                },
            ],
        },
    )
    .map_err(|e| e.to_string())
}

fn phase_plot(
    dir: &std::path::Path,
    wave: &PaperWave,
    imp: &ImprovedWave,
    cant: &CantileverRun,
) -> Result<(), String> {
    let c0 = cant.windows.first().map(|w| w.phase_deg).unwrap_or(0.0);
    crate::plot::xy_plot(
        dir,
        "phase",
        &XyPlot {
            title: "Phase error per period".into(),
            x_label: "periods".into(),
            y_label: "phase error (degrees)".into(),
            log_y: false,
            curves: vec![
                Curve {
                    label: "standing wave (against exact)".into(),
                    points: wave
                        .windows
                        .iter()
                        .map(|x| (x.periods + 0.5, x.phase_deg))
                        .collect(),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: "standing wave, von Neumann".into(),
                    points: wave
                        .windows
                        .iter()
                        .map(|x| (x.periods + 0.5, wave.phase_pred(x.periods + 0.5)))
                        .collect(),
                    style: CurveStyle::Dashed,
                },
                Curve {
                    label: "standing wave, improved options".into(),
                    points: imp
                        .windows
                        .iter()
                        .map(|x| (x.periods + 0.5, x.phase_deg))
                        .collect(),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: format!("{} (against FE period, from its first period)", cant.label),
                    points: cant
                        .windows
                        .iter()
                        .map(|x| (x.periods + 0.5, x.phase_deg - c0))
                        .collect(),
                    style: CurveStyle::LineDots,
                },
            ],
        },
    )
    .map_err(|e| e.to_string())
}
