//! `cargo xtask run SCENE.json`: one scene, with progress, the diagnostics table and the results
//! as JSON. Named fields in the scene are resolved from mpfv-analytic.

use crate::error::At;
use crate::solver::RunError;
use crate::Error;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use mpfv_solver::{AnySimulation, Diagnostics, Scene};
use serde::Serialize;

use crate::fields::AnalyticFields;
use crate::files::{to_json, write_atomic};
use crate::vtk::VtkSeries;

mod compare;
mod probes;

pub use compare::compare_runs;
pub use probes::ProbeRecorder;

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
    /// The worst value of each watched invariant (`mpfv_solver::watchdog`).
    pub invariants: mpfv_solver::watchdog::Worst,
    /// The watchdog's warnings.
    pub invariant_warnings: Vec<String>,
    /// The failure, if the run stopped early (what was computed up to it is kept).
    pub error: Option<String>,
    /// With a failure: the file holding the state after the last good step.
    pub last_good_file: Option<String>,
    /// The user interrupted the run (Ctrl-C): the results are those up to the step it stopped
    /// after.
    pub interrupted: bool,
    /// A distributed run's decomposition and communication (absent for a single process).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distributed: Option<DistributedInfo>,
}

/// How a distributed run split the work, and what rank 0 exchanged.
#[derive(Debug, Serialize)]
pub struct DistributedInfo {
    /// Ranks.
    pub ranks: usize,
    /// Ranks along each axis.
    pub dims: Vec<usize>,
    /// Halo depth (cells).
    pub halo: usize,
    /// Bytes rank 0 sent in halo exchanges: cell state.
    pub cell_bytes_sent: u64,
    /// Bytes rank 0 sent in halo exchanges: markers (ghost and migrating).
    pub marker_bytes_sent: u64,
    /// Wall time rank 0 spent exchanging and reducing (s).
    pub comm_time: f64,
}

/// What `cargo xtask run` writes besides the results JSON.
#[derive(Clone, Debug, Default)]
pub struct RunOptions<'a> {
    /// No progress and no table.
    pub quiet: bool,
    /// A VTK time series into this folder.
    pub vtk: Option<&'a Path>,
    /// The final state image (every cell's velocity, every marker's state; the same bytes for
    /// the same results on any number of ranks, see `mpfv_solver::distributed::state_image`).
    pub state: Option<&'a Path>,
    /// Set (by a Ctrl-C handler) to stop after the current step: the results up to then are
    /// written and the result says it was interrupted.
    pub cancel: Option<&'a AtomicBool>,
}

/// Steps above which a run prints its estimated step count at the start.
pub const MANY_STEPS: f64 = 1e6;

/// Prints the diagnostics table (unless `quiet`) and writes the results JSON.
fn finish(out: &Path, result: &RunResult, quiet: bool) -> Result<(), Error> {
    if !quiet {
        println!("{DIAGNOSTICS_HEADER}");
        for d in &result.diagnostics {
            println!("{}", diagnostics_row(d));
        }
        println!("{}", invariants_line(&result.invariants));
        for w in &result.invariant_warnings {
            println!("warning: {w}");
        }
        println!(
            "{} steps in {:.2} s; results in {}",
            result.steps,
            result.wall_time,
            out.display()
        );
    }
    write_atomic(out, to_json(result).as_bytes()).at(out)
}

/// The run's worst value of each watched invariant against its stop tolerance.
pub fn invariants_line(w: &mpfv_solver::watchdog::Worst) -> String {
    use mpfv_solver::watchdog::{ENERGY_GROWTH, MARKER_MASS, MAX_J, MESH_MASS, MIN_J};
    let energy = if w.energy_growth.is_nan() {
        "not checked (a face, region or body-force field does work)".to_string()
    } else {
        format!("{:.2e} (stop {:e})", w.energy_growth, ENERGY_GROWTH.stop)
    };
    format!(
        "worst invariants: marker mass budget {:.2e} (stop {:e}), mesh/marker mass gap {:.2e} (stop {:e}), energy growth {energy}, J in [{:.4}, {:.4}] (stop outside [{}, {}])",
        w.marker_mass, MARKER_MASS.stop, w.mesh_mass, MESH_MASS.stop, w.min_j, w.max_j, MIN_J.stop, MAX_J.stop
    )
}

/// Whether this process was started by `mpirun` (Open MPI, MPICH or a PMIx launcher), and with
/// how many ranks.
pub fn mpirun_ranks() -> Option<usize> {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"]
        .iter()
        .find_map(|v| std::env::var(v).ok())
        .and_then(|s| s.parse().ok())
}

/// Loads a scene file with errors that name the file and the JSON path.
pub fn load_scene(path: &Path) -> Result<Scene, Error> {
    if path.is_dir() {
        return Err(Error::Input(format!(
            "{}: is a directory; expected a scene JSON file",
            path.display()
        )));
    }
    let text = crate::read_text(path)?;
    Scene::from_json(&text).at(path)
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

/// Prints the scene's size (unless `quiet`), and a note when the run will take very many steps
/// (always: the user should know before waiting).
fn announce(path: &Path, sim: &AnySimulation, scene: &Scene, quiet: bool) {
    let (cells, markers) = sim.sizes();
    if !quiet {
        println!(
            "{}: {}D, {cells} cells, {markers} markers, end time {} s",
            path.display(),
            sim.dimension(),
            scene.end_time
        );
    }
    if let Some(why) = sim.scheme_warning() {
        eprintln!("warning: {why}");
    }
    let estimated = scene.end_time / sim.stable_dt();
    if estimated > MANY_STEPS {
        eprintln!(
            "note: about {estimated:.2e} steps at the initial stable time step ({:.3e} s); the run may take long",
            sim.stable_dt()
        );
    }
}

/// The VTK series to write, with its first frame written: into the command line's folder, else
/// the scene's `output.vtk`, else none.
fn open_series(
    path: &Path,
    vtk: Option<&Path>,
    scene: &Scene,
    sim: &AnySimulation,
) -> Result<Option<VtkSeries>, Error> {
    let scene_vtk = scene.output.vtk.as_ref().map(std::path::PathBuf::from);
    let Some(dir) = vtk.or(scene_vtk.as_deref()) else {
        return Ok(None);
    };
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into());
    let mut series = VtkSeries::new(dir, &name)?;
    series.write(sim)?;
    Ok(Some(series))
}

/// The progress line on stderr, at most twice a second (nothing when `quiet`): time, percent,
/// step, steps per second and the time left at that pace.
fn progress_line(quiet: bool, end: f64, start: Instant) -> impl FnMut(&mpfv_solver::Progress) {
    let mut last_print = Instant::now();
    move |p: &mpfv_solver::Progress| {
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
    }
}

/// Runs to the end time step by step (an interrupt is seen within one step), printing progress
/// unless quiet; with a VTK series, output interval by output interval with a frame at each
/// output time. Returns the run's outcome and whether the user interrupted it; an error writing
/// a frame stops everything.
fn advance_run(
    guarded: &mut crate::guard::Guarded,
    mut series: Option<&mut VtkSeries>,
    mut probes: Option<&mut ProbeRecorder>,
    opts: &RunOptions<'_>,
    start: Instant,
) -> Result<(Result<(), mpfv_solver::SolverError>, bool), Error> {
    let (quiet, cancel) = (opts.quiet, opts.cancel);
    let end = mpfv_solver::with_sim!(&guarded.sim, s => s.scene().end_time);
    let interval = mpfv_solver::with_sim!(&guarded.sim, s => s.scene().output_interval);
    let mut progress = progress_line(quiet, end, start);
    let mut advance =
        |g: &mut crate::guard::Guarded, target: f64| -> Result<bool, mpfv_solver::SolverError> {
            loop {
                if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                    return Ok(false);
                }
                if !g.step_toward(target, &mut progress)? {
                    return Ok(true);
                }
            }
        };
    if series.is_none() && probes.is_none() {
        return Ok(match advance(guarded, end) {
            Ok(done) => (Ok(()), !done),
            Err(e) => (Err(e), false),
        });
    }
    let mut k = 1u64;
    loop {
        // k·interval, not a running sum: the last frame lands on the end time exactly once.
        let mut target = interval * k as f64;
        if target >= end * (1.0 - 1e-9) {
            target = end;
        }
        let r = advance(guarded, target);
        if let Some(s) = series.as_mut() {
            s.write(&guarded.sim)?;
        }
        if let Some(p) = probes.as_mut() {
            p.record(&guarded.sim);
        }
        if let Ok(false) = r {
            return Ok((Ok(()), true));
        }
        if r.is_err() || target >= end {
            return Ok((r.map(|_| ()), false));
        }
        k += 1;
    }
}

/// Runs a scene to its end time, printing progress (unless `quiet`) and the diagnostics table,
/// and writes `out` (JSON). With `vtk`, writes a VTK time series there at t = 0 and every output
/// interval (see [`crate::vtk`]). A failing run still writes what it had, with the error (and,
/// with `vtk`, a last frame of the state it stopped in).
pub fn run_scene(path: &Path, out: &Path, opts: &RunOptions<'_>) -> Result<RunResult, Error> {
    let quiet = opts.quiet;
    let scene = load_scene(path)?;
    let mut guarded =
        crate::guard::Guarded::new(AnySimulation::new(&scene, &AnalyticFields).at(path)?);
    let (cells, _) = guarded.sim.sizes();
    announce(path, &guarded.sim, &scene, quiet);
    let start = Instant::now();
    let mut series = open_series(path, opts.vtk, &scene, &guarded.sim)?;
    let mut probes = ProbeRecorder::new(&guarded.sim);
    let (res, interrupted) =
        advance_run(&mut guarded, series.as_mut(), probes.as_mut(), opts, start)?;
    if let Some(p) = &probes {
        for f in p.write(path, out)? {
            if !quiet {
                println!("probe history: {}", f.display());
            }
        }
    }
    if !quiet {
        eprintln!();
    }
    let mut last_good_file = None;
    let stop = res.err().map(RunError::from);
    if let (Some(e), Some(good)) = (&stop, guarded.last_good()) {
        let f = out.with_extension("diverged.json");
        crate::guard::write_diverged(&f, &e.message, good)?;
        last_good_file = Some(f);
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
        invariants: sim.invariants(),
        invariant_warnings: sim.invariant_warnings().to_vec(),
        error: stop.as_ref().map(|e| e.message.clone()),
        last_good_file: last_good_file.as_ref().map(|f| f.display().to_string()),
        interrupted,
        distributed: None,
    };
    if let Some(f) = opts.state {
        let image = mpfv_solver::with_sim!(sim, s => mpfv_solver::distributed::state_image(s));
        write_atomic(f, &image).at(f)?;
    }
    finish(out, &result, quiet)?;
    match stop {
        Some(error) => Err(Error::Stopped {
            error,
            out: out.to_path_buf(),
            last_good: last_good_file,
        }),
        None => Ok(result),
    }
}

/// `mpirun -np N … run SCENE.json`: the scene split over the N ranks of MPI's world
/// (`mpfv_solver::distributed`), progress and results from rank 0. The results JSON has the
/// whole run's diagnostics and the decomposition; `opts.state` gets the final state image, the
/// same bytes as a single-process run's where the results are bitwise. A failing run stops every
/// rank at the same step and still writes what it had.
#[cfg(feature = "mpi")]
pub fn run_scene_mpi(path: &Path, out: &Path, opts: &RunOptions<'_>) -> Result<RunResult, Error> {
    let comm = mpfv_solver::mpi_comm::MpiComm::init()
        .ok_or_else(|| Error::Distributed("MPI was already initialised in this process".into()))?;
    let scene = load_scene(path)?;
    if opts.vtk.is_some() || scene.output.vtk.is_some() {
        return Err(Error::Input(format!(
            "{}: VTK output is not available in distributed runs (drop --vtk and the scene's \
             output.vtk, or run on one process)",
            path.display()
        )));
    }
    match scene.dimension {
        1 => run_mpi_d::<1>(path, out, opts, &scene, comm),
        2 => run_mpi_d::<2>(path, out, opts, &scene, comm),
        3 => run_mpi_d::<3>(path, out, opts, &scene, comm),
        d => Err(Error::Input(format!(
            "{}: dimension {d} is not one of 1, 2, 3",
            path.display()
        ))),
    }
}

#[cfg(feature = "mpi")]
fn run_mpi_d<const D: usize>(
    path: &Path,
    out: &Path,
    opts: &RunOptions<'_>,
    scene: &Scene,
    comm: mpfv_solver::mpi_comm::MpiComm,
) -> Result<RunResult, Error> {
    use mpfv_solver::distributed::{Comm, DistributedSimulation};
    let valid = scene.validate::<D>(&AnalyticFields).at(path)?;
    let cells: usize = valid.cells.iter().product();
    let (ranks, root) = (comm.size(), comm.rank() == 0);
    let quiet = opts.quiet || !root;
    let mut sim = DistributedSimulation::new(valid, comm, None)
        .map_err(|e| Error::Distributed(format!("{}: {e}", path.display())))?;
    let layout = sim.decomposition();
    if !quiet {
        println!(
            "{}: {D}D, {cells} cells, {} markers, end time {} s, {ranks} ranks as {:?} (halo {})",
            path.display(),
            sim.history()[0].markers,
            scene.end_time,
            layout.dims,
            layout.halo
        );
    }
    let start = Instant::now();
    let res = sim.run(&mut progress_line(quiet, scene.end_time, start));
    if !quiet {
        eprintln!();
    }
    let stop = res.err().map(RunError::from);
    let (cell_bytes_sent, marker_bytes_sent) = sim.bytes_sent();
    let result = RunResult {
        scene: path.display().to_string(),
        cells,
        markers: sim.history().last().map(|d| d.markers).unwrap_or(0),
        steps: sim.steps(),
        wall_time: start.elapsed().as_secs_f64(),
        phases: sim.local().timings(),
        diagnostics: sim.history().to_vec(),
        invariants: sim.local().invariants(),
        invariant_warnings: sim.local().invariant_warnings().to_vec(),
        error: stop.as_ref().map(|e| e.message.clone()),
        last_good_file: None,
        interrupted: false,
        distributed: Some(DistributedInfo {
            ranks,
            dims: layout.dims.to_vec(),
            halo: layout.halo,
            cell_bytes_sent,
            marker_bytes_sent,
            comm_time: sim.comm_time(),
        }),
    };
    // Every rank takes part in assembling the image; rank 0 writes.
    let image = opts.state.and_then(|_| sim.state_image());
    if root {
        if let (Some(f), Some(image)) = (opts.state, image) {
            write_atomic(f, &image).at(f)?;
        }
        finish(out, &result, quiet)?;
    }
    match stop {
        Some(error) => Err(Error::Stopped {
            error,
            out: out.to_path_buf(),
            last_good: None,
        }),
        None => Ok(result),
    }
}
