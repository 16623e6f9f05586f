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

/// Runs both long runs.
pub fn run(ctx: &Ctx) -> Result<StudyReport, String> {
    let quick = ctx.quick();
    let mut table = Table::new(&["run", "quantity", "measured", "reference / predicted"]);
    let mut notes = Vec::new();
    let mut passed = true;

    // --- The standing wave.
    let mut wave = ctx.base_scene("standing_wave_1d.json")?;
    let c = p_wave_speed(&wave)?;
    let amplitude = wave["initial"]["params"]["amplitude"]
        .as_f64()
        .unwrap_or(f64::NAN);
    let cells = wave["domain"]["cells"][0].as_f64().unwrap_or(64.0);
    let period = 1.0 / c; // mode 1 on a unit periodic domain: λ = 1 m
    let n_wave = if quick { 20.0 } else { 100.0 };
    wave["end_time"] = json!(n_wave * period);
    wave["output"] = json!({ "interval": period });
    // One wave run: the scene kept, run with a probe at X = 0.25, and its per-period windows.
    let run_wave =
        |scene: &serde_json::Value, name: &str| -> Result<(Trace, Vec<Window>), String> {
            ctx.keep_scene("long_runs", name, scene)?;
            let t = simulate(
                &scene_from(scene)?,
                period / SAMPLES,
                Some([0.25, 0.0, 0.0]),
                &run_through,
            )?;
            ctx.say(&format!(
                "  long_runs: {name}, {n_wave} periods in {:.1} s",
                t.wall
            ));
            let w = windows(&t, 0, period, 0.0);
            Ok((t, w))
        };
    let (wt, ww) = run_wave(&wave, "standing_wave_long")?;
    let h = 1.0 / cells;
    let dt = wt.samples.last().map(|s| s.t).unwrap_or(0.0) / wt.steps.max(1) as f64;
    let courant = c * dt / h;
    let theta = std::f64::consts::TAU * h;
    let g = principal_root(courant * theta.sin(), 0.0);
    let steps_per_period = period / dt;
    let e_first = wt.samples.first().map(|s| s.energy()).unwrap_or(f64::NAN);
    let e_ratio: Vec<(f64, f64)> = wt
        .samples
        .iter()
        .map(|s| (s.t / period, s.energy() / e_first))
        .collect();
    let e_end = e_ratio.last().map(|p| p.1).unwrap_or(f64::NAN);
    let t_first = wt.samples.first().map(|s| s.t).unwrap_or(0.0);
    let pred_e_end = g.norm().powf(2.0 * (n_wave * period - t_first) / dt);
    let max_growth = e_ratio.iter().map(|p| p.1).fold(f64::NAN, f64::max) - 1.0;
    let rate_ratio = e_end.ln() / pred_e_end.ln();
    let wave_ok =
        wt.error.is_none() && max_growth <= GROWTH_TOL && (rate_ratio - 1.0).abs() <= DECAY_TOL;
    passed &= wave_ok;
    let last = ww.last().copied();
    let phase_pred = |periods: f64| {
        (g.arg() - courant * theta) * steps_per_period * periods * 180.0 / std::f64::consts::PI
    };
    table.push(vec![
        format!("standing wave, {n_wave} periods, C = {courant:.3}"),
        "energy at the end / first sample".into(),
        format!("{e_end:.3e}"),
        format!("{pred_e_end:.3e} (von Neumann, the wave's mode)"),
    ]);
    table.push(vec![
        String::new(),
        "largest energy growth".into(),
        format!("{:+.2e}", max_growth),
        format!("<= {GROWTH_TOL}"),
    ]);
    if let Some(l) = last {
        table.push(vec![
            String::new(),
            format!("amplitude in the last period / exact A"),
            format!("{:.3e}", l.amplitude / amplitude),
            format!(
                "{:.3e} (von Neumann)",
                g.norm().powf(l.periods * steps_per_period)
            ),
        ]);
        table.push(vec![
            String::new(),
            format!("phase error after {:.0} periods (deg)", l.periods),
            format!("{:+.1}", l.phase_deg),
            format!("{:+.1} (von Neumann)", phase_pred(l.periods)),
        ]);
    }
    notes.push(format!(
        "standing wave: energy decay rate {:.3} of the von Neumann prediction (allowed {:.1}..{:.1}){}; the first-order scheme's AB2 velocity update damps the wave (see cfl_sweep)",
        rate_ratio,
        1.0 - DECAY_TOL,
        1.0 + DECAY_TOL,
        if wave_ok { "" } else { " - FAILED" }
    ));
    if let Some(e) = &wt.error {
        notes.push(format!("standing wave stopped: {e}"));
    }

    // --- The same wave with the second-order options together (issue 8; Verlet does not damp).
    let mut wave_imp = wave.clone();
    for (k, v) in super::improved_options("advective_plus_sound")
        .as_object()
        .into_iter()
        .flatten()
    {
        wave_imp["scheme"][k] = v.clone();
    }
    let (it, iw) = run_wave(&wave_imp, "standing_wave_long_improved")?;
    let ie_first = it.samples.first().map(|s| s.energy()).unwrap_or(f64::NAN);
    let ie_ratio: Vec<(f64, f64)> = it
        .samples
        .iter()
        .map(|s| (s.t / period, s.energy() / ie_first))
        .collect();
    let ie_end = ie_ratio.last().map(|p| p.1).unwrap_or(f64::NAN);
    let i_growth = ie_ratio.iter().map(|p| p.1).fold(f64::NAN, f64::max) - 1.0;
    let imp_ok = it.error.is_none() && i_growth <= GROWTH_TOL;
    passed &= imp_ok;
    table.push(vec![
        format!("standing wave, improved options, {n_wave} periods"),
        "energy at the end / first sample".into(),
        format!("{ie_end:.3e}"),
        "1 (the exact wave keeps its energy)".into(),
    ]);
    table.push(vec![
        String::new(),
        "largest energy growth".into(),
        format!("{:+.2e}", i_growth),
        format!("<= {GROWTH_TOL}"),
    ]);
    if let Some(l) = iw.last() {
        table.push(vec![
            String::new(),
            "amplitude in the last period / exact A".into(),
            format!("{:.3e}", l.amplitude / amplitude),
            "1".into(),
        ]);
        table.push(vec![
            String::new(),
            format!("phase error after {:.0} periods (deg)", l.periods),
            format!("{:+.1}", l.phase_deg),
            "0".into(),
        ]);
    }
    notes.push(format!(
        "standing wave with the improved options (verlet, van_leer, advective_plus_sound, linear fit): no energy growth beyond {GROWTH_TOL}: {}",
        if imp_ok { "met" } else { "FAILED" }
    ));
    if let Some(e) = &it.error {
        notes.push(format!("improved standing wave stopped: {e}"));
    }

    // --- The cantilever under gravity (as in the verification case), coarse.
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
    let mech_max = ct
        .samples
        .iter()
        .map(|s| s.kinetic + s.strain)
        .fold(0.0, f64::max);
    let e0 = ct.samples.first().map(|s| s.energy()).unwrap_or(0.0);
    let drift: Vec<(f64, f64)> = ct
        .samples
        .iter()
        .map(|s| (s.t / t_fe, (s.energy() - e0) / mech_max))
        .collect();
    let c_growth = drift.iter().map(|p| p.1).fold(f64::NAN, f64::max);
    let c_end = drift.last().map(|p| p.1).unwrap_or(f64::NAN);
    let cant_ok = ct.error.is_none() && c_growth <= GROWTH_TOL;
    passed &= cant_ok;
    table.push(vec![
        label.clone(),
        "total energy change at the end / largest mechanical energy".into(),
        format!("{c_end:+.3e}"),
        "0 (conservative)".into(),
    ]);
    table.push(vec![
        String::new(),
        "largest total energy growth / largest mechanical energy".into(),
        format!("{c_growth:+.2e}"),
        format!("<= {GROWTH_TOL}"),
    ]);
    if let (Some(f), Some(l)) = (cw.first(), cw.last()) {
        let slope = if l.periods > 0.0 {
            (l.phase_deg - f.phase_deg) / l.periods
        } else {
            0.0
        };
        // R sin(ωt + φ) with φ drifting at `slope` degrees per reference period.
        let t_num = t_fe / (1.0 + slope / 360.0);
        table.push(vec![
            String::new(),
            "tip amplitude, first period / FE static deflection".into(),
            format!("{:.3}", f.amplitude / static_tip),
            "1 (undamped response to a suddenly applied load)".into(),
        ]);
        table.push(vec![
            String::new(),
            "tip amplitude, last period / first period".into(),
            format!("{:.3}", l.amplitude / f.amplitude),
            "1 (undamped)".into(),
        ]);
        table.push(vec![
            String::new(),
            format!("phase drift over {:.0} periods (deg)", l.periods),
            format!("{:+.1}", l.phase_deg - f.phase_deg),
            "0".into(),
        ]);
        table.push(vec![
            String::new(),
            "period from the phase drift (s)".into(),
            format!("{t_num:.5} ({:+.2}%)", 100.0 * (t_num / t_fe - 1.0)),
            format!("{t_fe:.5} (FE, Richardson over 3 meshes)"),
        ]);
    }
    notes.push(format!(
        "cantilever: no energy growth beyond {GROWTH_TOL} of the largest mechanical energy: {}",
        if cant_ok { "met" } else { "FAILED" }
    ));
    if let Some(e) = &ct.error {
        notes.push(format!("cantilever stopped: {e}"));
    }

    // --- Plots.
    let dir = ctx.dir("long_runs");
    let wave_pred: Vec<(f64, f64)> = e_ratio
        .iter()
        .map(|&(p, _)| (p, g.norm().powf(2.0 * (p * period - t_first) / dt)))
        .collect();
    crate::plot::xy_plot(
        &dir,
        "energy",
        &XyPlot {
            title: format!("Energy over {n_wave} wave periods and {n_cant} beam periods"),
            x_label: "periods".into(),
            y_label: "energy / first sample (wave); 1 + change / max mechanical (beam)".into(),
            log_y: true,
            curves: vec![
                Curve {
                    label: "standing wave".into(),
                    points: e_ratio,
                    style: CurveStyle::Line,
                },
                Curve {
                    label: "standing wave, von Neumann".into(),
                    points: wave_pred,
                    style: CurveStyle::Dashed,
                },
                Curve {
                    label: "standing wave, improved options".into(),
                    points: ie_ratio,
                    style: CurveStyle::Line,
                },
                Curve {
                    label: label.clone(),
                    points: drift.iter().map(|&(p, d)| (p, 1.0 + d)).collect(),
                    style: CurveStyle::Line,
                },
            ],
        },
    )
    .map_err(|e| e.to_string())?;
    let amp = |w: &[Window], scale: f64| -> Vec<(f64, f64)> {
        w.iter()
            .map(|x| (x.periods + 0.5, x.amplitude / scale))
            .collect()
    };
    crate::plot::xy_plot(
        &dir,
        "amplitude",
        &XyPlot {
            title: "Amplitude per period (least-squares fit over each period)".into(),
            x_label: "periods".into(),
            y_label: "amplitude / exact (wave), / FE static deflection (beam)".into(),
            log_y: true,
            curves: vec![
                Curve {
                    label: "standing wave".into(),
                    points: amp(&ww, amplitude),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: "standing wave, von Neumann".into(),
                    points: ww
                        .iter()
                        .map(|x| {
                            (
                                x.periods + 0.5,
                                g.norm().powf((x.periods + 0.5) * steps_per_period),
                            )
                        })
                        .collect(),
                    style: CurveStyle::Dashed,
                },
                Curve {
                    label: "standing wave, improved options".into(),
                    points: amp(&iw, amplitude),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: label.clone(),
                    points: amp(&cw, static_tip),
                    style: CurveStyle::LineDots,
                },
            ],
        },
    )
    .map_err(|e| e.to_string())?;
    let c0 = cw.first().map(|w| w.phase_deg).unwrap_or(0.0);
    crate::plot::xy_plot(
        &dir,
        "phase",
        &XyPlot {
            title: "Phase error per period".into(),
            x_label: "periods".into(),
            y_label: "phase error (degrees)".into(),
            log_y: false,
            curves: vec![
                Curve {
                    label: "standing wave (against exact)".into(),
                    points: ww.iter().map(|x| (x.periods + 0.5, x.phase_deg)).collect(),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: "standing wave, von Neumann".into(),
                    points: ww
                        .iter()
                        .map(|x| (x.periods + 0.5, phase_pred(x.periods + 0.5)))
                        .collect(),
                    style: CurveStyle::Dashed,
                },
                Curve {
                    label: "standing wave, improved options".into(),
                    points: iw.iter().map(|x| (x.periods + 0.5, x.phase_deg)).collect(),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: format!("{label} (against FE period, from its first period)"),
                    points: cw
                        .iter()
                        .map(|x| (x.periods + 0.5, x.phase_deg - c0))
                        .collect(),
                    style: CurveStyle::LineDots,
                },
            ],
        },
    )
    .map_err(|e| e.to_string())?;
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
            "wave_improved": { "windows": iw, "energy_end": ie_end, "largest_growth": i_growth },
            "wave": { "windows": ww, "courant": courant, "period": period, "energy_end": e_end, "predicted_energy_end": pred_e_end },
            "cantilever": { "windows": cw, "fe_period": t_fe, "fe_static_tip": static_tip, "energy_change_end": c_end },
        }),
    })
}
