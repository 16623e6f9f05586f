//! The standing wave's long runs: the paper's scheme against the von Neumann prediction for its
//! mode, and the improved options.

use mpfv_verify::Error;
use serde_json::json;

use super::{continuation_row, windows, Window, DECAY_TOL, GROWTH_TOL, SAMPLES};
use crate::driver::{run_through, simulate, Trace};
use crate::{p_wave_speed, scene_from, Ctx, Table};
use mpfv_verify::analysis::von_neumann::principal_root;

/// The standing wave's scene and what follows from it.
pub(super) struct WaveSetup {
    pub(super) scene: serde_json::Value,
    /// The P-wave speed c (m/s).
    pub(super) c: f64,
    /// Mode 1 on a unit periodic domain (λ = 1 m): 1/c (s).
    pub(super) period: f64,
    pub(super) amplitude: f64,
    pub(super) cells: f64,
    pub(super) n_wave: f64,
}

impl WaveSetup {
    pub(super) fn new(ctx: &Ctx) -> Result<Self, Error> {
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
    ) -> Result<(Trace, Vec<Window>), Error> {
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
pub(super) struct PaperWave {
    pub(super) windows: Vec<Window>,
    pub(super) e_ratio: Vec<(f64, f64)>,
    pub(super) e_end: f64,
    pub(super) pred_e_end: f64,
    /// The amplification factor of the wave's mode.
    pub(super) g: nalgebra::Complex<f64>,
    pub(super) courant: f64,
    pub(super) theta: f64,
    pub(super) dt: f64,
    pub(super) steps_per_period: f64,
    pub(super) t_first: f64,
    pub(super) ok: bool,
}

impl PaperWave {
    /// The phase error von Neumann predicts after `periods` periods (degrees).
    pub(super) fn phase_pred(&self, periods: f64) -> f64 {
        (self.g.arg() - self.courant * self.theta) * self.steps_per_period * periods * 180.0
            / std::f64::consts::PI
    }
}

pub(super) fn paper_wave(
    ctx: &Ctx,
    setup: &WaveSetup,
    table: &mut Table,
    notes: &mut Vec<String>,
) -> Result<PaperWave, Error> {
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
pub(super) struct ImprovedWave {
    pub(super) windows: Vec<Window>,
    pub(super) e_ratio: Vec<(f64, f64)>,
    pub(super) e_end: f64,
    pub(super) growth: f64,
    pub(super) ok: bool,
}

pub(super) fn improved_wave(
    ctx: &Ctx,
    setup: &WaveSetup,
    table: &mut Table,
    notes: &mut Vec<String>,
) -> Result<ImprovedWave, Error> {
    let mut scene = setup.scene.clone();
    for (k, v) in crate::improved_options("advective_plus_sound")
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
