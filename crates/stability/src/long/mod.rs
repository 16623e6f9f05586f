//! Long runs: the 1D standing wave for 100 periods (with the paper's scheme and with the improved
//! options) and the cantilever for 20, with energy drift,
//! amplitude decay and phase error against the exact solution (wave) or the FE reference
//! (cantilever), and for the wave against the von Neumann prediction for its own mode.

mod cantilever;
mod plots;
mod wave;

use mpfv_verify::Error;
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use serde_json::json;

use super::driver::Trace;
use super::{Ctx, StudyReport, Table};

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

/// Runs both long runs.
pub fn run(ctx: &Ctx) -> Result<StudyReport, Error> {
    let mut table = Table::new(&["run", "quantity", "measured", "reference / predicted"]);
    let mut notes = Vec::new();
    let setup = wave::WaveSetup::new(ctx)?;
    let wave = wave::paper_wave(ctx, &setup, &mut table, &mut notes)?;
    let imp = wave::improved_wave(ctx, &setup, &mut table, &mut notes)?;
    let cant = cantilever::cantilever(ctx, &mut table, &mut notes)?;
    let passed = wave.ok && imp.ok && cant.ok;
    let dir = ctx.dir("long_runs");
    plots::energy_plot(&dir, &setup, &wave, &imp, &cant)?;
    plots::amplitude_plot(&dir, &setup, &wave, &imp, &cant)?;
    plots::phase_plot(&dir, &wave, &imp, &cant)?;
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
