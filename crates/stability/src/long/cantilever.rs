//! The cantilever's long run against FE: energy drift, amplitude and phase per period.

use mpfv_analytic::fe::convergence_study;
use mpfv_verify::Error;
use serde_json::json;

use super::{continuation_row, windows, Window, GROWTH_TOL, SAMPLES};
use crate::driver::{run_through, simulate, Trace};
use crate::{beam, scene_from, Ctx, Table};

/// The cantilever under gravity (as in the verification case), coarse, against FE.
pub(super) struct CantileverRun {
    pub(super) label: String,
    pub(super) windows: Vec<Window>,
    /// (periods, (total energy − first) / largest mechanical energy).
    pub(super) drift: Vec<(f64, f64)>,
    pub(super) n_cant: f64,
    pub(super) t_fe: f64,
    pub(super) static_tip: f64,
    pub(super) c_end: f64,
    pub(super) ok: bool,
}

pub(super) fn cantilever(
    ctx: &Ctx,
    table: &mut Table,
    notes: &mut Vec<String>,
) -> Result<CantileverRun, Error> {
    let quick = ctx.quick();
    let mut cant = ctx.cantilever_scene()?;
    // 3 cells through the beam's height in the quick run, 5 in the full one (the verification
    // case's coarsest level).
    cant["domain"]["cells"] = if quick {
        json!([42, 18])
    } else {
        json!([70, 30])
    };
    let b = beam(&cant)?;
    let grav = -cant["body_force"]["gravity"][1].as_f64().unwrap_or(9.81);
    let fe = convergence_study(&b, 2, 0.0, grav, true)
        .map_err(|e| Error::Reference(format!("FE reference: {e:?}")))?;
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
