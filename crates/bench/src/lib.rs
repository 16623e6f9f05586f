//! `cargo xtask bench` (docs/design.md §6): how fast the solver is, measured on this machine.
//!
//! 1. Work-precision: the verification suite runs (quick or full), and for every case the error
//!    of its first measure against the wall time of each level, one series per variant (the
//!    density handlings and the other options the case compares), one plot per case.
//! 2. Scaling: time per step of the benchmark block (`verification/scenes/bench_block_2d.json`,
//!    `bench_block_3d.json`) from 64² to 1024² cells in 2D and 32³ to 128³ in 3D (quick: up to
//!    256² and 32³), with the cost per cell-step and per marker-step.
//! 3. Threads: the 2D 256² block (and 3D 32³) on 1 and on `threads` threads.
//!
//! Every timing is the fastest of three blocks of steps (after two warm-up steps), each block
//! about three million marker-steps (3 to 50 steps): timings on a shared 2-core machine vary by
//! 10–20% from run to run.
//! 4. Memory: the structures' own sizes (capacities, per marker and per cell) and the peak
//!    resident set over each scaling run (its growth over the resident set before the run).
//!
//! Results go to `<out>/bench.json`, `<out>/scaling.{svg,png}`,
//! `<out>/work_precision/<case>.{svg,png}`, and the suite's own reports to `<out>/suite/`. The
//! performance targets (docs/benchmarks.md) are listed with the measured numbers and whether they are met; they are
//! reported, never asserted (timings belong to benchmarks, not tests).

pub mod mpi;
pub mod peer;

use mpfv_verify::error::{At, Drawn};
use mpfv_verify::Error;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use mpfv_solver::{AnySimulation, MemoryUse, NoFields, Scene};
use serde::Serialize;

use mpfv_verify::files::{to_json, write_atomic};

/// Options of `cargo xtask bench`.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Folder with the benchmark scenes (`bench_block_<D>d.json`).
    pub scenes_dir: PathBuf,
    /// Folder with the case files (work-precision).
    pub cases_dir: PathBuf,
    /// Output folder.
    pub out_dir: PathBuf,
    /// CI-sized: the quick suite, and scaling up to 256² and 32³.
    pub quick: bool,
    /// Threads of the scaling runs and the parallel side of the thread comparison (≥ 1).
    pub threads: usize,
    /// Skip the work-precision part (the suite run).
    pub no_suite: bool,
    /// Progress lines.
    pub progress: bool,
    /// Set to stop between measurements.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// One case's error against run time.
#[derive(Clone, Debug, Serialize)]
pub struct WorkPrecision {
    /// Case name.
    pub case: String,
    /// The measure on the y axis.
    pub measure: String,
    /// Per variant: (wall time s, error) per level, coarse to fine.
    pub variants: Vec<(String, Vec<(f64, f64)>)>,
    /// The plot, relative to the output folder.
    pub plot: String,
}

/// One timed run of the benchmark block.
#[derive(Clone, Debug, Serialize)]
pub struct Timing {
    /// Dimension.
    pub dimension: usize,
    /// Cells per axis.
    pub cells_per_axis: usize,
    /// Cells.
    pub cells: usize,
    /// Markers.
    pub markers: usize,
    /// Threads.
    pub threads: usize,
    /// Steps per timed block (three blocks after two warm-up steps; the fastest is kept).
    pub steps: u64,
    /// Wall time per step (s).
    pub seconds_per_step: f64,
    /// Wall time per cell-step (ns).
    pub ns_per_cell_step: f64,
    /// Wall time per marker-step (ns).
    pub ns_per_marker_step: f64,
    /// Marker-steps per second.
    pub marker_steps_per_second: f64,
    /// The structures' own heap bytes.
    pub memory: MemoryUse,
    /// Marker state and sort scratch per marker (bytes).
    pub bytes_per_marker: f64,
    /// Per-cell structures per cell (bytes).
    pub bytes_per_cell: f64,
    /// Peak resident set over the run less the resident set before it (bytes), where Linux
    /// reports it.
    pub peak_rss_growth: Option<u64>,
}

/// A performance target with the measured number.
#[derive(Clone, Debug, Serialize)]
pub struct Target {
    /// What is measured.
    pub name: String,
    /// The target, as text.
    pub target: String,
    /// The measured value.
    pub measured: f64,
    /// Whether it is met.
    pub met: bool,
}

/// Everything `cargo xtask bench` measured.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Quick (CI-sized) or full.
    pub quick: bool,
    /// Cores the machine reports.
    pub cores: usize,
    /// `git rev-parse HEAD`, if available.
    pub commit: Option<String>,
    /// Wall time of the verification suite run (s); `None` with `--no-suite`.
    pub suite_seconds: Option<f64>,
    /// Work-precision per case.
    pub work_precision: Vec<WorkPrecision>,
    /// Scaling runs (at `threads` threads).
    pub scaling: Vec<Timing>,
    /// Thread comparison runs.
    pub threads: Vec<Timing>,
    /// The targets.
    pub targets: Vec<Target>,
    /// The user interrupted the run; what is here is partial.
    pub interrupted: bool,
}

fn current_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The benchmark block of `dir/bench_block_<dim>d.json` with `n` cells per axis.
pub fn bench_scene(dir: &Path, dim: usize, n: usize) -> Result<Scene, Error> {
    let path = dir.join(format!("bench_block_{dim}d.json"));
    let text = std::fs::read_to_string(&path).at(&path)?;
    let mut j: serde_json::Value = serde_json::from_str(&text).at(&path)?;
    j["domain"]["cells"] = serde_json::json!(vec![n; dim]);
    Scene::from_json(&j.to_string()).at(&path)
}

/// Builds the scene on `threads` threads, takes two warm-up steps, then times three blocks of
/// about three million marker-steps each (at least 3, at most 50 steps) and keeps the fastest.
pub fn time_scene(scene: &Scene, threads: usize) -> Result<Timing, Error> {
    let pool = mpfv_verify::pool(threads)?;
    pool.install(|| {
        mpfv_verify::study::reset_peak_memory();
        let rss0 = current_rss();
        let mut sim = AnySimulation::new(scene, &NoFields)?;
        let (cells, markers) = sim.sizes();
        // A target far past any step: every call takes one CFL step.
        let end = 1.0e30;
        let step = |sim: &mut AnySimulation| {
            sim.step_toward(end, &mut |_| {})
                .map(|_| ())
                .map_err(Error::from)
        };
        step(&mut sim)?;
        step(&mut sim)?;
        let steps = (3.0e6 / markers.max(1) as f64).ceil().clamp(3.0, 50.0) as u64;
        // Three blocks of steps, the fastest kept: this machine's timings vary by 10–20%.
        let mut per = f64::INFINITY;
        for _ in 0..3 {
            let t0 = Instant::now();
            for _ in 0..steps {
                step(&mut sim)?;
            }
            per = per.min(t0.elapsed().as_secs_f64() / steps as f64);
        }
        let memory = sim.memory();
        let peak = mpfv_verify::study::peak_memory();
        Ok(Timing {
            dimension: sim.dimension(),
            cells_per_axis: scene.domain.cells[0],
            cells,
            markers,
            threads: pool.current_num_threads(),
            steps,
            seconds_per_step: per,
            ns_per_cell_step: per * 1e9 / cells as f64,
            ns_per_marker_step: per * 1e9 / markers.max(1) as f64,
            marker_steps_per_second: markers as f64 / per,
            memory,
            bytes_per_marker: (memory.marker_state + memory.marker_scratch) as f64
                / markers.max(1) as f64,
            bytes_per_cell: memory.cells as f64 / cells as f64,
            peak_rss_growth: match (peak, rss0) {
                (Some(p), Some(r)) => Some(p.saturating_sub(r)),
                _ => None,
            },
        })
    })
}

/// Runs the benchmark and writes its results; returns them.
pub fn run_bench(opts: &BenchOptions) -> Result<BenchReport, Error> {
    if opts.threads == 0 {
        return Err(Error::Input(
            "--threads must be at least 1 (the thread comparison runs 1 against it)".into(),
        ));
    }
    let out = &opts.out_dir;
    std::fs::create_dir_all(out).at(out)?;
    let never = AtomicBool::new(false);
    let cancel: &AtomicBool = opts.cancel.as_deref().unwrap_or(&never);
    let say = |s: &str| {
        if opts.progress {
            eprintln!("{s}");
        }
    };
    let mut report = BenchReport {
        quick: opts.quick,
        cores: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        commit: mpfv_verify::provenance::commit(),
        suite_seconds: None,
        work_precision: Vec::new(),
        scaling: Vec::new(),
        threads: Vec::new(),
        targets: Vec::new(),
        interrupted: false,
    };
    let write = |r: &BenchReport| {
        let path = out.join("bench.json");
        write_atomic(&path, to_json(r).as_bytes()).at(&path)
    };

    // 3. Threads first (the headline numbers), then 2. scaling, then 1. the suite.
    bench_threads(opts, cancel, &say, &mut report, &write)?;
    bench_scaling(opts, cancel, &say, &mut report, &write)?;
    scaling_plot(out, &report.scaling)?;
    if !opts.no_suite && !cancel.load(Ordering::Relaxed) {
        bench_work_precision(opts, &say, &mut report)?;
    }
    report.targets = targets(&report);
    report.interrupted = cancel.load(Ordering::Relaxed);
    write(&report)?;
    Ok(report)
}

/// The same 2D and 3D blocks on one thread and on `opts.threads`.
fn bench_threads(
    opts: &BenchOptions,
    cancel: &AtomicBool,
    say: &dyn Fn(&str),
    report: &mut BenchReport,
    write: &dyn Fn(&BenchReport) -> Result<(), Error>,
) -> Result<(), Error> {
    for (dim, n) in [(2, 256), (3, 32)] {
        for threads in [1, opts.threads] {
            if cancel.load(Ordering::Relaxed) {
                break;
            }
            let t = time_scene(&bench_scene(&opts.scenes_dir, dim, n)?, threads)?;
            say(&format!(
                "threads: {dim}D {n}^{dim}, {threads} thread(s): {:.2} ms/step, {:.2} M marker-steps/s",
                t.seconds_per_step * 1e3,
                t.marker_steps_per_second / 1e6
            ));
            report.threads.push(t);
            write(report)?;
        }
    }
    Ok(())
}

/// Cost per cell- and marker-step over a range of 2D and 3D block sizes.
fn bench_scaling(
    opts: &BenchOptions,
    cancel: &AtomicBool,
    say: &dyn Fn(&str),
    report: &mut BenchReport,
    write: &dyn Fn(&BenchReport) -> Result<(), Error>,
) -> Result<(), Error> {
    let sizes_2d: &[usize] = if opts.quick {
        &[64, 128, 256]
    } else {
        &[64, 128, 256, 512, 1024]
    };
    let sizes_3d: &[usize] = if opts.quick {
        &[16, 32]
    } else {
        &[32, 64, 128]
    };
    let runs = sizes_2d
        .iter()
        .map(|&n| (2, n))
        .chain(sizes_3d.iter().map(|&n| (3, n)));
    for (dim, n) in runs {
        if cancel.load(Ordering::Relaxed) {
            break;
        }
        let t = time_scene(&bench_scene(&opts.scenes_dir, dim, n)?, opts.threads)?;
        say(&format!(
            "scaling: {dim}D {n}^{dim}: {:.1} ns/cell-step, {:.1} ns/marker-step, {:.0} B/marker, {:.0} B/cell",
            t.ns_per_cell_step, t.ns_per_marker_step, t.bytes_per_marker, t.bytes_per_cell
        ));
        report.scaling.push(t);
        write(report)?;
    }
    Ok(())
}

/// The verification suite timed, and each case's error against run time.
fn bench_work_precision(
    opts: &BenchOptions,
    say: &dyn Fn(&str),
    report: &mut BenchReport,
) -> Result<(), Error> {
    say("work-precision: running the verification suite");
    let suite = mpfv_verify::SuiteOptions {
        suite: if opts.quick {
            mpfv_verify::Suite::Quick
        } else {
            mpfv_verify::Suite::Default
        },
        threads: opts.threads,
        // One case at a time: the work-precision curves are wall times, and a neighbour run
        // would be in them.
        jobs: 1,
        progress: opts.progress,
        cancel: opts.cancel.clone(),
        ..mpfv_verify::SuiteOptions::new(&opts.cases_dir, opts.out_dir.join("suite"))
    };
    let t0 = Instant::now();
    let summary = mpfv_verify::run_suite(&suite)?;
    if !summary.interrupted {
        report.suite_seconds = Some(t0.elapsed().as_secs_f64());
    }
    let dir = opts.out_dir.join("work_precision");
    for c in &summary.cases {
        let Some((measure, ylab, curves)) = mpfv_verify::plot::work_series(c) else {
            continue;
        };
        mpfv_verify::plot::loglog_plot(
            &dir,
            &c.name,
            &format!("{}: {measure} against run time", c.name),
            "wall time per run (s)",
            &ylab,
            &curves,
        )
        .figure(format!("plotting {}", c.name))?;
        report.work_precision.push(WorkPrecision {
            case: c.name.clone(),
            measure,
            variants: curves,
            plot: format!("work_precision/{}.png", c.name),
        });
    }
    Ok(())
}

fn scaling_plot(out: &Path, scaling: &[Timing]) -> Result<(), Error> {
    let mut curves = Vec::new();
    let per_cell = |t: &Timing| t.ns_per_cell_step;
    let per_marker = |t: &Timing| t.ns_per_marker_step;
    for dim in [2, 3] {
        for (what, cost) in [
            ("cell", &per_cell as &dyn Fn(&Timing) -> f64),
            ("marker", &per_marker),
        ] {
            let pts: Vec<(f64, f64)> = scaling
                .iter()
                .filter(|t| t.dimension == dim)
                .map(|t| (t.cells as f64, cost(t)))
                .collect();
            if !pts.is_empty() {
                curves.push((format!("{dim}D, ns per {what}-step"), pts));
            }
        }
    }
    let threads = scaling.first().map(|t| t.threads).unwrap_or(0);
    mpfv_verify::plot::loglog_plot(
        out,
        "scaling",
        &format!("benchmark block, {threads} thread(s): cost per step against size"),
        "cells",
        "wall time per cell-step or marker-step (ns)",
        &curves,
    )
    .figure("plotting scaling")
}

/// The performance targets from what was measured (those whose measurements ran).
fn targets(r: &BenchReport) -> Vec<Target> {
    let mut out = Vec::new();
    let mut push = |name: &str, target: &str, measured: f64, met: bool| {
        out.push(Target {
            name: name.into(),
            target: target.into(),
            measured,
            met,
        })
    };
    let at = |dim: usize, n: usize, threads: usize| {
        r.threads
            .iter()
            .find(|t| t.dimension == dim && t.cells_per_axis == n && t.threads == threads)
    };
    let par = r.threads.iter().map(|t| t.threads).max().unwrap_or(1);
    if let Some(t) = at(2, 256, par) {
        let m = t.marker_steps_per_second / 1e6;
        let name = format!("2D 256², {par} threads: M marker-steps/s");
        push(&name, "≥ 25", m, m >= 25.0);
        let (bm, bc) = (t.bytes_per_marker, t.bytes_per_cell);
        push(
            "2D 256²: bytes per marker (state + sort scratch)",
            "≤ 200",
            bm,
            bm <= 200.0,
        );
        push("2D 256²: bytes per cell", "≤ 150", bc, bc <= 150.0);
        if let Some(one) = at(2, 256, 1) {
            let s = one.seconds_per_step / t.seconds_per_step;
            push(
                &format!("2D 256²: speed-up {par} threads over 1"),
                "≥ 1.8",
                s,
                s >= 1.8,
            );
        }
    }
    if let Some((sizes, spread)) = cell_cost_spread(r) {
        let name = format!("2D cost per cell-step, spread (max/min − 1) over {sizes}");
        push(&name, "≤ 0.20", spread, spread <= 0.2);
    }
    if let Some(s) = r.suite_seconds.filter(|_| !r.quick) {
        push(
            "full verification suite wall time (s)",
            "< 180",
            s,
            s < 180.0,
        );
    }
    out
}

/// The 2D sizes of the scaling runs and the spread of their cost per cell-step (max/min − 1);
/// none with fewer than two sizes.
fn cell_cost_spread(r: &BenchReport) -> Option<(String, f64)> {
    let runs: Vec<&Timing> = r.scaling.iter().filter(|t| t.dimension == 2).collect();
    if runs.len() < 2 {
        return None;
    }
    let costs = runs.iter().map(|t| t.ns_per_cell_step);
    let lo = costs.clone().fold(f64::INFINITY, f64::min);
    let hi = costs.fold(0.0, f64::max);
    let sizes: Vec<String> = runs
        .iter()
        .map(|t| format!("{}²", t.cells_per_axis))
        .collect();
    Some((sizes.join(", "), hi / lo - 1.0))
}

/// The closing table: targets, then the timings.
pub fn table(r: &BenchReport) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "{:<4} {:>9} {:>10} {:>7} {:>11} {:>12} {:>12} {:>9} {:>8}\n",
        "dim",
        "cells",
        "markers",
        "threads",
        "ms/step",
        "ns/cell-step",
        "M mk-step/s",
        "B/marker",
        "B/cell"
    ));
    for t in r.threads.iter().chain(&r.scaling) {
        s.push_str(&format!(
            "{:<4} {:>9} {:>10} {:>7} {:>11.2} {:>12.1} {:>12.2} {:>9.0} {:>8.0}\n",
            format!("{}D", t.dimension),
            t.cells,
            t.markers,
            t.threads,
            t.seconds_per_step * 1e3,
            t.ns_per_cell_step,
            t.marker_steps_per_second / 1e6,
            t.bytes_per_marker,
            t.bytes_per_cell
        ));
    }
    s.push('\n');
    for t in &r.targets {
        s.push_str(&format!(
            "{:<4} {:<62} {:>10.3}  target {}\n",
            if t.met { "met" } else { "NOT" },
            t.name,
            t.measured,
            t.target
        ));
    }
    s
}
