//! `cargo xtask run SCENE.json`: one scene, with progress, the diagnostics table and the results
//! as JSON. Named fields in the scene are resolved from mpfv-analytic.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use mpfv_solver::{AnySimulation, Diagnostics, Scene};
use serde::Serialize;

use crate::fields::AnalyticFields;
use crate::report::{to_json, write_atomic};
use crate::vtk::VtkSeries;

/// What a run wrote.
#[derive(Debug, Serialize)]
pub struct RunResult {
    /// Scene file.
    pub scene: String,
    /// Cells and markers.
    pub cells: usize,
    /// Markers at the end.
    pub markers: usize,
    /// Steps.
    pub steps: u64,
    /// Wall time (s).
    pub wall_time: f64,
    /// Per-phase wall time (s).
    pub phases: mpfv_solver::PhaseTimes,
    /// Diagnostics at every output time.
    pub diagnostics: Vec<Diagnostics>,
    /// The failure, if the run stopped early (what was computed up to it is kept).
    pub error: Option<String>,
    /// With a failure: the file holding the state after the last good step.
    pub last_good_file: Option<String>,
}

/// Loads a scene file with errors that name the file and the JSON path.
pub fn load_scene(path: &Path) -> Result<Scene, String> {
    if path.is_dir() {
        return Err(format!(
            "{}: is a directory; expected a scene JSON file",
            path.display()
        ));
    }
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Scene::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// One row of the diagnostics table.
pub fn diagnostics_row(d: &Diagnostics) -> String {
    format!(
        "{:>8} {:>12.5e} {:>10.3e} {:>13.6e} {:>13.6e} {:>12.5e} {:>12.5e} {:>9.6} {:>9.6} {:>10.3e}",
        d.step, d.time, d.dt, d.marker_mass, d.mesh_mass, d.kinetic_energy, d.strain_energy, d.min_j, d.max_j, d.max_speed
    )
}

/// Header of the diagnostics table.
pub const DIAGNOSTICS_HEADER: &str = "    step     time (s)     dt (s)   marker mass     mesh mass   kinetic (J)    strain (J)     min J     max J  max|v| m/s";

/// Runs a scene to its end time, printing progress (unless `quiet`) and the diagnostics table,
/// and writes `out` (JSON). With `vtk`, writes a VTK time series there at t = 0 and every output
/// interval (see [`crate::vtk`]). A failing run still writes what it had, with the error (and,
/// with `vtk`, a last frame of the state it stopped in).
pub fn run_scene(
    path: &Path,
    out: &Path,
    quiet: bool,
    vtk: Option<&Path>,
) -> Result<RunResult, String> {
    let scene = load_scene(path)?;
    let mut guarded = crate::guard::Guarded::new(
        AnySimulation::new(&scene, &AnalyticFields)
            .map_err(|e| format!("{}: {e}", path.display()))?,
    );
    let (cells, markers) = guarded.sim.sizes();
    if !quiet {
        println!(
            "{}: {}D, {cells} cells, {markers} markers, end time {} s",
            path.display(),
            guarded.sim.dimension(),
            scene.end_time
        );
    }
    let start = Instant::now();
    let end = scene.end_time;
    let mut last_print = Instant::now();
    let mut err = None;
    // The command line's folder wins over the scene's `output.vtk`.
    let scene_vtk = scene.output.vtk.as_ref().map(std::path::PathBuf::from);
    let mut series = match vtk.or(scene_vtk.as_deref()) {
        Some(dir) => {
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scene".into());
            let mut series = VtkSeries::new(dir, &name)?;
            series.write(&guarded.sim)?;
            Some(series)
        }
        None => None,
    };
    let interval = mpfv_solver::with_sim!(&guarded.sim, s => s.scene().output_interval);
    let mut progress = |p: &mpfv_solver::Progress| {
        if !quiet && last_print.elapsed().as_secs_f64() > 0.5 {
            last_print = Instant::now();
            let el = start.elapsed().as_secs_f64();
            let eta = if p.time > 0.0 {
                el * (end - p.time) / p.time
            } else {
                0.0
            };
            eprint!("\r  t = {:.4e} / {end:.4e} s  ({:5.1}%)  step {}  {:.0} steps/s  ~{eta:.0} s left   ", p.time, 100.0 * p.time / end, p.step, p.step as f64 / el);
            let _ = std::io::stderr().flush();
        }
    };
    // Advance output interval by output interval so that each VTK frame sits at an output time.
    let res = if series.is_none() {
        guarded.advance_to(end, &mut progress)
    } else {
        let mut k = 1u64;
        loop {
            // k·interval, not a running sum: the last frame lands on the end time exactly once.
            let mut target = interval * k as f64;
            if target >= end * (1.0 - 1e-9) {
                target = end;
            }
            let r = guarded.advance_to(target, &mut progress);
            if let Some(series) = &mut series {
                series.write(&guarded.sim)?;
            }
            if r.is_err() || target >= end {
                break r;
            }
            k += 1;
        }
    };
    if !quiet {
        eprintln!();
    }
    let mut last_good_file = None;
    if let Err(e) = res {
        err = Some(e.to_string());
        if let Some(good) = guarded.last_good() {
            let f = out.with_extension("diverged.json");
            crate::guard::write_diverged(&f, &e.to_string(), good)?;
            last_good_file = Some(f.display().to_string());
        }
    }
    let sim = &guarded.sim;
    let result = RunResult {
        scene: path.display().to_string(),
        cells,
        markers: sim.sizes().1,
        steps: sim.steps(),
        wall_time: start.elapsed().as_secs_f64(),
        phases: sim.timings(),
        diagnostics: sim.history().to_vec(),
        error: err.clone(),
        last_good_file: last_good_file.clone(),
    };
    if !quiet {
        println!("{DIAGNOSTICS_HEADER}");
        for d in &result.diagnostics {
            println!("{}", diagnostics_row(d));
        }
        println!(
            "{} steps in {:.2} s; results in {}",
            result.steps,
            result.wall_time,
            out.display()
        );
    }
    write_atomic(out, to_json(&result).as_bytes())
        .map_err(|e| format!("{}: {e}", out.display()))?;
    match err {
        Some(e) => Err(format!(
            "the run stopped: {e} (diagnostics up to then are in {}{})",
            out.display(),
            last_good_file
                .map(|f| format!(", the last good state in {f}"))
                .unwrap_or_default()
        )),
        None => Ok(result),
    }
}
