#![warn(missing_docs)]
//! # mpfv-verify
//!
//! The verification harness (docs/design.md §5): the [`solver::Solver`] trait with the Eulerian
//! marker scheme and an independent 1D Lagrangian reference as implementations, case files,
//! refinement studies, error norms, observed orders, Richardson/GCI, gates, and reports with
//! plots. It joins mpfv-solver and mpfv-analytic; neither knows the other.
//!
//! A gate compares an observed order with the analysis's. Errors that fall as h² give order 2
//! between every pair of levels:
//!
//! ```
//! use mpfv_verify::analysis::{fitted_order, pairwise_orders};
//!
//! let h = [0.1, 0.05, 0.025];
//! let e: Vec<f64> = h.iter().map(|h| 3.0 * h * h).collect();
//! for p in pairwise_orders(&h, &e) {
//!     assert!((p - 2.0).abs() < 1e-12);
//! }
//! assert!((fitted_order(&h, &e, 3) - 2.0).abs() < 1e-12);
//! ```
//!
//! Case files (`verification/*.json`, see its README) are read with [`load_case`] and run with
//! [`run_case`] or, as a suite, [`run_suite`]:
//!
//! ```
//! let text = include_str!("../../../verification/wave_standing_1d.json");
//! let case = mpfv_verify::load_case("wave_standing_1d.json", text).unwrap();
//! assert_eq!(case.scene.dimension, 1);
//! assert!(case.study.levels(mpfv_verify::Suite::Quick).len() >= 2);
//! ```

pub mod analysis;
pub mod case;
pub mod compare;
pub mod coverage;
pub mod decomposition;
pub mod error;
pub mod fields;
pub mod files;
pub mod full_store;
pub mod guard;
pub mod plot;
mod progress;
pub mod provenance;
pub mod readme;
pub mod references;
pub mod report;
pub mod run;
pub mod scene_checks;
pub mod schedule;
pub mod solver;
pub mod study;
pub mod tex;
pub mod vtk;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{SystemTime, UNIX_EPOCH};

pub use case::Suite;
use case::{Case, CaseError};
pub use error::Error;
use error::{At, Context};
use provenance::{commit, dirty};
use report::{Provenance, Summary};

/// Options of a suite run.
#[derive(Clone, Debug)]
pub struct SuiteOptions {
    /// Folder of case files.
    pub cases_dir: PathBuf,
    /// Output folder.
    pub out_dir: PathBuf,
    /// Which suite: `--quick`, the default, `--full`.
    pub suite: Suite,
    /// Only this case.
    pub case: Option<String>,
    /// Solver threads per case (0: the cores shared among the jobs).
    pub threads: usize,
    /// Only these variants (by name; empty: every variant). A gate of a variant left out shows
    /// as NOT RUN.
    pub variants: Vec<String>,
    /// Only these levels (refinement factors of the case files' studies; empty: every level).
    pub levels: Vec<u32>,
    /// Take every level an earlier run left in `out_dir` with the same scene, solver and code
    /// (commit, no uncommitted changes) instead of running it again (`--resume`).
    pub resume: bool,
    /// Cases run side by side, each in its own pool of `threads` (0: the cores divided by
    /// `threads`, one thread each when both are 0). Results do not depend on it; wall times do.
    pub jobs: usize,
    /// Show a progress bar.
    pub progress: bool,
    /// Set (for example by a Ctrl-C handler) to stop: the level running stops within a step,
    /// every finished level stays on disk, and the report lists what is missing.
    pub cancel: Option<Arc<AtomicBool>>,
}

impl SuiteOptions {
    /// The whole suite of `cases_dir` into `out_dir`: full levels, every variant and level, the
    /// cores shared automatically, no progress bar, no cancel flag. Change fields as needed:
    /// `SuiteOptions { suite: Suite::Quick, ..SuiteOptions::new(cases, out) }`.
    pub fn new(cases_dir: impl Into<PathBuf>, out_dir: impl Into<PathBuf>) -> Self {
        Self {
            cases_dir: cases_dir.into(),
            out_dir: out_dir.into(),
            suite: Suite::Default,
            case: None,
            threads: 0,
            variants: Vec::new(),
            levels: Vec::new(),
            jobs: 0,
            resume: false,
            progress: false,
            cancel: None,
        }
    }
}

/// Loads and validates every `*.json` case in `dir` (sorted by file name).
pub fn load_cases(dir: &Path) -> Result<Vec<Case>, CaseError> {
    let err = |m: String| CaseError {
        file: dir.display().to_string(),
        path: "(dir)".into(),
        message: m,
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| err(format!("cannot read the case folder: {e}")))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    if let Some(d) = files.iter().find(|p| !p.is_file()) {
        return Err(CaseError {
            file: d.display().to_string(),
            path: "(file)".into(),
            message: "is a directory (or not a regular file); a case is a JSON file".into(),
        });
    }
    files
        .iter()
        .map(|f| {
            let text = read_text(f).map_err(|e| CaseError {
                file: f.display().to_string(),
                path: "(file)".into(),
                message: match e {
                    Error::Io { source, .. } => source.to_string(),
                    e => e.to_string(),
                },
            })?;
            load_case(&f.display().to_string(), &text)
        })
        .collect()
}

/// Reads a case file's text and checks all of it: the file on its own terms
/// ([`Case::from_json`]), then that the template and every variant's coarsest scene build, that
/// field measures have an exact reference ([`solver::check_case_scenes`]) and that the
/// decomposition check finds its levels ([`decomposition::validate`]).
pub fn load_case(file: &str, text: &str) -> Result<Case, CaseError> {
    let case = Case::from_json(file, text)?;
    solver::check_case_scenes(&case)
        .and_then(|_| decomposition::validate(&case))
        .map_err(|(path, message)| CaseError {
            file: file.into(),
            path,
            message,
        })?;
    Ok(case)
}

/// Lets scenes through whose memory estimate exceeds the memory available (see
/// `mpfv_solver::memory`); the run may then fail when an allocation does.
pub fn allow_large_memory(yes: bool) {
    mpfv_solver::memory::allow_large_memory(yes);
}

/// Lets scenes through that imply more than `mpfv_solver::limits::MAX_STEPS` steps or
/// `MAX_FRAMES` output frames.
pub fn allow_long_runs(yes: bool) {
    mpfv_solver::limits::allow_long_runs(yes);
}

/// Lets scenes through whose material or initial motion is beyond any solid's
/// (`mpfv_solver::sanity`).
pub fn allow_extremes(yes: bool) {
    mpfv_solver::sanity::allow_extremes(yes);
}

/// Reads a text file; errors name the file, and text that is not UTF-8 names the byte where it
/// stops being so.
pub fn read_text(path: &Path) -> Result<String, Error> {
    let bytes = std::fs::read(path).at(path)?;
    String::from_utf8(bytes).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text: invalid byte at offset {} (a scene or case file is UTF-8 JSON)",
                e.utf8_error().valid_up_to()
            ),
        ),
    })
}

/// Runs the suite and writes the reports; returns the summary.
pub fn run_suite(opts: &SuiteOptions) -> Result<Summary, Error> {
    let cases = load_cases(&opts.cases_dir)?;
    let filtered = filter_cases(select_cases(&cases, opts)?, opts)?;
    let selected: Vec<&Case> = filtered.iter().collect();
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    check_jobs(opts.jobs, cores)?;
    let plan = schedule::plan(opts.jobs, opts.threads, cores, selected.len());
    let pools = (0..plan.jobs)
        .map(|_| pool(plan.threads))
        .collect::<Result<Vec<_>, _>>()?;
    let summary = Mutex::new(Summary {
        provenance: provenance(opts.suite, plan),
        cases: Vec::new(),
        missing: selected.iter().map(|c| c.name.clone()).collect(),
        interrupted: false,
        coverage: coverage::matrix(&filtered, opts.suite),
        // The whole suite checks its example scenes and refused inputs; one case does not.
        scene_checks: opts
            .case
            .is_none()
            .then(|| scene_checks::run(&opts.cases_dir)),
    });
    let progress = progress::SuiteProgress::new(&selected, opts.suite, opts.progress)?;
    let out = &opts.out_dir;
    std::fs::create_dir_all(out).at(out)?;
    let never = AtomicBool::new(false);
    let cancel: &AtomicBool = opts.cancel.as_deref().unwrap_or(&never);
    let run_one = |worker: usize, i: usize| -> Result<(), Error> {
        let case = selected[i];
        let previous = if opts.resume {
            study::resume::Previous::read(&out.join(&case.name).join("results.json"))
        } else {
            study::resume::Previous::default()
        };
        let result = pools[worker].install(|| {
            run_case_resuming(
                case,
                opts.suite,
                &previous,
                cancel,
                &mut |label, frac| progress.case_at(i, &case.name, label, frac),
                &mut |partial| {
                    progress.case_levels(i, partial);
                    // Level by level: nothing finished is lost if the run is interrupted.
                    let _ = report::write_results(out, partial);
                },
            )
        });
        report::write_case(out, &result)
            .context(format!("writing the report of case {}", case.name))?;
        let finished = result.missing_levels.is_empty()
            && result
                .variants
                .iter()
                .all(|v| v.levels.iter().all(|l| !l.interrupted));
        progress.case_done();
        let mut s = summary.lock().unwrap_or_else(|p| p.into_inner());
        if finished {
            s.missing.retain(|m| m != &case.name);
        }
        s.cases.push(result);
        report::write_summary(out, &s).context("writing the summary")
    };
    schedule::run_ordered(
        &schedule::order(&selected, opts.suite),
        plan.jobs,
        cancel,
        &run_one,
    )?;
    progress.finish();
    let mut summary = summary.into_inner().unwrap_or_else(|p| p.into_inner());
    // Suite order, whatever order the workers finished in.
    let rank = |name: &str| selected.iter().position(|c| c.name == name);
    summary.cases.sort_by_key(|c| rank(&c.name));
    summary.interrupted = cancel.load(Ordering::Relaxed);
    summary.coverage =
        std::mem::take(&mut summary.coverage).with_finite_strain(&filtered, &summary.cases);
    report::write_summary(out, &summary).context("writing the summary")?;
    Ok(summary)
}

/// The selected cases with only the variants and levels `opts` names; an error names a variant
/// or level none of them has, and the ones there are.
fn filter_cases(selected: Vec<&Case>, opts: &SuiteOptions) -> Result<Vec<Case>, Error> {
    let mut out: Vec<Case> = selected.into_iter().cloned().collect();
    for name in &opts.variants {
        if !out
            .iter()
            .any(|c| c.variants.iter().any(|v| &v.name == name))
        {
            let mut known: Vec<&str> = out
                .iter()
                .flat_map(|c| c.variants.iter().map(|v| v.name.as_str()))
                .collect();
            known.sort_unstable();
            known.dedup();
            return Err(Error::Input(format!(
                "--variant {name}: no selected case has it; their variants: {}",
                known.join(", ")
            )));
        }
    }
    for r in &opts.levels {
        if !out.iter().any(|c| c.study.levels(opts.suite).contains(r)) {
            let mut known: Vec<u32> = out
                .iter()
                .flat_map(|c| c.study.levels(opts.suite))
                .collect();
            known.sort_unstable();
            known.dedup();
            let known: Vec<String> = known.iter().map(|k| k.to_string()).collect();
            return Err(Error::Input(format!(
                "--levels {r}: no selected case has that refinement{}; theirs: {}",
                match opts.suite {
                    Suite::Quick => " in its quick levels",
                    Suite::Default => " in its default-suite levels (--full runs them all)",
                    Suite::Full => "",
                },
                known.join(", ")
            )));
        }
    }
    for c in &mut out {
        if !opts.variants.is_empty() {
            c.variants.retain(|v| opts.variants.contains(&v.name));
        }
        if !opts.levels.is_empty() {
            c.study.only = Some(opts.levels.clone());
        }
    }
    // A case left with nothing to run is not run.
    out.retain(|c| !c.variants.is_empty() && !c.study.levels(opts.suite).is_empty());
    Ok(out)
}

/// `--jobs`: at most [`MAX_THREADS_PER_CORE`] per core, like `--threads`.
fn check_jobs(jobs: usize, cores: usize) -> Result<(), Error> {
    let max = MAX_THREADS_PER_CORE * cores;
    if jobs > max {
        return Err(Error::Input(format!(
            "--jobs {jobs}: at most {max} ({MAX_THREADS_PER_CORE} per core on this machine's {cores}); 0 chooses from the cores and --threads"
        )));
    }
    Ok(())
}

/// The cases a run takes: the one named by `--case`, else the quick ones under `--quick`, else
/// all; an error when there is none to run.
fn select_cases<'a>(cases: &'a [Case], opts: &SuiteOptions) -> Result<Vec<&'a Case>, Error> {
    let names: Vec<String> = cases.iter().map(|c| c.name.clone()).collect();
    let selected: Vec<&Case> = cases
        .iter()
        .filter(|c| match &opts.case {
            Some(n) => &c.name == n,
            None => c.in_suite(opts.suite),
        })
        .collect();
    if cases.is_empty() {
        return Err(Error::Input(format!(
            "{}: no case files (*.json); a suite needs at least one case",
            opts.cases_dir.display()
        )));
    }
    if selected.is_empty() && opts.case.is_none() {
        return Err(Error::Input(format!(
            "{}: no case is in the {} suite (`\"quick\": true` for --quick, not `\"full_only\"` for the default); it would run nothing (known: {})",
            opts.cases_dir.display(),
            opts.suite.name(),
            names.join(", ")
        )));
    }
    if let Some(n) = &opts.case {
        if selected.is_empty() {
            return Err(Error::Input(format!(
                "--case {n}: no such case; known: {}",
                names.join(", ")
            )));
        }
    }
    Ok(selected)
}

/// Where and how this run ran: commit, cores, solver threads, cases side by side, quick, start
/// time.
fn provenance(suite: Suite, plan: schedule::Plan) -> Provenance {
    Provenance {
        commit: commit(),
        cores: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        threads: plan.threads,
        jobs: plan.jobs,
        dirty: dirty(),
        command: std::env::args().collect::<Vec<_>>().join(" "),
        suite,
        started: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0),
    }
}

/// Runs a case: its study (every variant on every level, the analyses, the gates, the
/// decomposition check), then its "paper vs recommended" comparison. `quick` runs the quick levels
/// and variants; `progress(message, fraction)` is called as it goes; `on_level` after every
/// finished level (to write results incrementally).
pub fn run_case(
    case: &Case,
    suite: Suite,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&str, f64),
    on_level: &mut dyn FnMut(&study::CaseResult),
) -> study::CaseResult {
    let nothing = study::resume::Previous::default();
    run_case_resuming(case, suite, &nothing, cancel, progress, on_level)
}

/// [`run_case`], taking every level `previous` (an earlier run's `results.json`, read with
/// [`study::resume::Previous::read`]) finished with the same scene, solver and code instead of
/// running it again.
pub fn run_case_resuming(
    case: &Case,
    suite: Suite,
    previous: &study::resume::Previous,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&str, f64),
    on_level: &mut dyn FnMut(&study::CaseResult),
) -> study::CaseResult {
    match case.scene.dimension {
        1 => run_case_d::<1>(case, suite, previous, cancel, progress, on_level),
        2 => run_case_d::<2>(case, suite, previous, cancel, progress, on_level),
        _ => run_case_d::<3>(case, suite, previous, cancel, progress, on_level),
    }
}

fn run_case_d<const D: usize>(
    case: &Case,
    suite: Suite,
    previous: &study::resume::Previous,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&str, f64),
    on_level: &mut dyn FnMut(&study::CaseResult),
) -> study::CaseResult {
    let start = std::time::Instant::now();
    let (mut result, variants) =
        study::run_study::<D>(case, suite, previous, cancel, progress, on_level);
    result.comparison = compare::comparison::<D>(case, &result, &variants, cancel, progress);
    result.run_time = start.elapsed().as_secs_f64();
    result
}

/// Most solver threads per core `--threads` accepts: more only oversubscribes the cores (and a
/// huge count fails spawning threads).
pub const MAX_THREADS_PER_CORE: usize = 8;

/// A rayon pool of `n` threads (0: rayon's default). Run the solver *inside* it
/// (`pool.install`): the parallel loops of a step then start on a worker thread, where calling
/// them from outside costs a cross-thread wake-up per loop (docs/decisions.md).
pub fn pool(n: usize) -> Result<rayon::ThreadPool, Error> {
    let cores = std::thread::available_parallelism()
        .map(|c| c.get())
        .unwrap_or(1);
    let max = MAX_THREADS_PER_CORE * cores;
    if n > max {
        return Err(Error::Input(format!(
            "--threads {n}: at most {max} ({MAX_THREADS_PER_CORE} per core on this machine's {cores}); 0 uses every core"
        )));
    }
    let mut b = rayon::ThreadPoolBuilder::new();
    if n > 0 {
        b = b.num_threads(n);
    }
    b.build()
        .map_err(|e| Error::Input(format!("--threads {n}: {e}")))
}
