//! `cargo xtask`: a thin CLI over mpfv-verify. It parses arguments and calls the harness.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "cargo xtask", about = "mpfv: verify, stress, bench, run")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum ReadmeMode {
    Update,
    Check,
}

#[derive(Subcommand)]
enum Command {
    /// Run the verification suite (case files in verification/) and write reports/.
    Verify(VerifyArgs),
    /// Stability studies (CFL sweep, long runs, large deformation, hard parameters) with stated
    /// pass criteria; reports in reports/stress/.
    Stress(StressArgs),
    /// Benchmarks: work-precision per case, scaling with size, 1 against N threads, memory per
    /// marker and per cell; reports/bench/bench.json, plots, and a table.
    Bench(BenchArgs),
    /// Run one scene: progress, the diagnostics table, results as JSON.
    Run(RunArgs),
    /// Strong and weak scaling of distributed runs (mpirun -np 1, 2 of this executable, which
    /// must be built with `--features mpi`) and the communication model: reports/bench/mpi.md.
    BenchMpi(BenchMpiArgs),
    /// Compare two runs of one scene (say one process and `mpirun -np N`): their diagnostics to
    /// a tolerance and, with --states, their state images (bitwise with --bitwise).
    CompareRuns(CompareRunsArgs),
    /// Whether the paper-scale results kept in reports/full/ are current: a solver source file
    /// changed since they were made makes them stale (exit 1).
    FullStatus,
    /// Summarise mpfv-solver's line coverage from an `llvm-cov export` JSON (written by
    /// `scripts/coverage`): per-file lines, the total against the target, the functions that
    /// never ran.
    LineCoverage(LineCoverageArgs),
}

/// Arguments of `verify`.
#[derive(clap::Args)]
struct VerifyArgs {
    /// The CI-sized suite (fewer levels and cases; about 2 minutes on 2 cores).
    #[arg(long, conflicts_with = "full")]
    quick: bool,
    /// The paper-scale suite: every case, variant and level (hours; resumable with --resume;
    /// runs into reports/full/run/ unless --out says otherwise, and a complete run's results
    /// and provenance are then kept in reports/full/, which is tracked). Without --quick or --full: the
    /// default suite, every case family in about 10 minutes.
    #[arg(long)]
    full: bool,
    /// Exit non-zero if any gate fails or did not run, or no case ran, with a table of
    /// what failed (known failures do not fail it).
    #[arg(long)]
    gate: bool,
    /// Like --gate, and also fail on inconclusive verdicts, known failures and unexpected
    /// passes.
    #[arg(long)]
    strict: bool,
    /// Run only the case with this name.
    #[arg(long)]
    case: Option<String>,
    /// Output folder (default reports/, with --full reports/full/run/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Folder with the case files.
    #[arg(long, default_value = "verification")]
    cases: PathBuf,
    /// Solver threads per case (0: the cores shared among the jobs).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Only this variant (repeat for several); a gate of a variant left out shows as NOT RUN.
    #[arg(long = "variant", value_name = "NAME")]
    variants: Vec<String>,
    /// Only these levels: refinement factors of the case files' studies, comma-separated
    /// (e.g. `1,2`).
    #[arg(long, value_delimiter = ',', value_name = "R,R,...")]
    levels: Vec<u32>,
    /// Take every level an earlier run left in --out with the same scene, solver and code
    /// (commit, no uncommitted changes) instead of running it again.
    #[arg(long)]
    resume: bool,
    /// Cases run side by side, largest first (0: the cores divided by --threads; one thread
    /// each when neither is given). The results are the same for any value; wall times are not.
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Run scenes whose memory estimate exceeds the memory available.
    #[arg(long)]
    allow_large_memory: bool,
    /// Run scenes that imply more than 1e8 steps or 1e6 output frames.
    #[arg(long)]
    allow_long_run: bool,
    /// Run scenes whose material or initial motion is beyond any solid's (a P-wave speed over
    /// 1e5 m/s, an initial speed over 10 times it).
    #[arg(long)]
    allow_extreme: bool,
    /// With --quick over the whole suite: `update` writes the gated orders into
    /// docs/verification.md, `check` fails if its table differs from this run.
    #[arg(long, value_enum)]
    readme: Option<ReadmeMode>,
}

/// Arguments of `stress`.
#[derive(clap::Args)]
struct StressArgs {
    /// The CI-sized studies.
    #[arg(long)]
    quick: bool,
    /// Exit non-zero if any study's criterion is not met.
    #[arg(long)]
    gate: bool,
    /// Run only this study.
    #[arg(long)]
    study: Option<String>,
    /// Output folder.
    #[arg(long, default_value = "reports/stress")]
    out: PathBuf,
    /// Folder with the base scenes.
    #[arg(long, default_value = "verification/scenes")]
    scenes: PathBuf,
    /// Folder with the case files (some studies start from a case's scene).
    #[arg(long, default_value = "verification")]
    cases: PathBuf,
    /// Solver threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// No progress lines.
    #[arg(long)]
    quiet: bool,
}

/// Arguments of `bench`.
#[derive(clap::Args)]
struct BenchArgs {
    /// CI-sized: the quick suite, scaling up to 256² and 32³.
    #[arg(long)]
    quick: bool,
    /// Threads of the scaling runs and the parallel side of the thread comparison.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..))]
    threads: u32,
    /// Skip the work-precision part (the verification suite run).
    #[arg(long)]
    no_suite: bool,
    /// Output folder.
    #[arg(long, default_value = "reports/bench")]
    out: PathBuf,
    /// Folder with the benchmark scenes (bench_block_<D>d.json).
    #[arg(long, default_value = "verification/scenes")]
    scenes: PathBuf,
    /// Folder with the case files.
    #[arg(long, default_value = "verification")]
    cases: PathBuf,
    /// No progress lines.
    #[arg(long)]
    quiet: bool,
    /// Instead of the benchmark: mpfv side by side with a peer solver on the peer's 2D block,
    /// 1 and 2 threads, alternating, best of three (reports/bench/peer.{json,md}).
    #[arg(long, value_enum)]
    peer: Option<Peer>,
    /// The peer's Python (with Taichi; see shared/peers/README.md).
    #[arg(long, default_value = "../peers-venv/bin/python")]
    peer_python: PathBuf,
    /// The peer's script.
    #[arg(long, default_value = "../shared/peers/taichi_mpm2d.py")]
    peer_script: PathBuf,
}

/// A peer solver to measure against.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Peer {
    /// Explicit 2D MLS-MPM in Taichi (CPU, fp64).
    Taichi,
}

/// Arguments of `run`.
#[derive(clap::Args)]
struct RunArgs {
    /// Scene file (JSON).
    scene: PathBuf,
    /// Results file (default: reports/runs/<scene name>.json).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
    /// Solver threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Run even when the memory estimate exceeds the memory available.
    #[arg(long)]
    allow_large_memory: bool,
    /// Run even when the scene implies more than 1e8 steps or 1e6 output frames.
    #[arg(long)]
    allow_long_run: bool,
    /// Run even when the material or the initial motion is beyond any solid's (a P-wave speed
    /// over 1e5 m/s, an initial speed over 10 times it).
    #[arg(long)]
    allow_extreme: bool,
    /// Also write a VTK time series (cells .vti, markers .vtp, one .pvd each) into this
    /// folder, at t = 0 and every output interval of the scene.
    #[arg(long, value_name = "DIR")]
    vtk: Option<PathBuf>,
    /// Also write the final state image here: every cell's velocity and every marker's
    /// state, the same bytes for the same results on any number of MPI ranks.
    #[arg(long, value_name = "FILE")]
    state: Option<PathBuf>,
}

/// Arguments of `bench-mpi`.
#[derive(clap::Args)]
struct BenchMpiArgs {
    /// Output folder.
    #[arg(long, default_value = "reports/bench")]
    out: PathBuf,
    /// Folder with the scaling scenes.
    #[arg(long, default_value = "verification/scenes/distributed/bench")]
    scenes: PathBuf,
    /// No progress lines.
    #[arg(long)]
    quiet: bool,
}

/// Arguments of `compare-runs`.
#[derive(clap::Args)]
struct CompareRunsArgs {
    /// Results JSON of the first run.
    a: PathBuf,
    /// Results JSON of the second run.
    b: PathBuf,
    /// The runs' state images (`run --state`), first and second.
    #[arg(long, num_args = 2, value_names = ["A_STATE", "B_STATE"])]
    states: Option<Vec<PathBuf>>,
    /// The state images must be the same bytes.
    #[arg(long)]
    bitwise: bool,
    /// Relative tolerance (to the largest magnitude of each diagnostic, of each image).
    #[arg(long, default_value_t = 1e-12)]
    tolerance: f64,
}

/// Arguments of `line-coverage`.
#[derive(clap::Args)]
struct LineCoverageArgs {
    /// The export (cargo llvm-cov --json).
    export: PathBuf,
    /// Where the Markdown summary goes.
    #[arg(long, default_value = "docs/solver_coverage.md")]
    out: PathBuf,
    /// Target fraction of lines executed.
    #[arg(long, default_value_t = 0.9)]
    target: f64,
    /// Exit non-zero when the target is not met.
    #[arg(long)]
    gate: bool,
    /// The commit the export measured (named in the summary).
    #[arg(long)]
    commit: Option<String>,
}

/// A flag set by the first Ctrl-C (the run stops within a step and writes what it has); a
/// second Ctrl-C quits at once.
fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let installed = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond interrupt: quitting now");
            std::process::exit(130);
        }
        eprintln!("\ninterrupt: stopping after the current step and writing what is done (Ctrl-C again to quit now)");
    });
    if let Err(e) = installed {
        eprintln!("warning: no Ctrl-C handler ({e}); an interrupt will lose the running level");
    }
    flag
}

fn main() -> ExitCode {
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn real_main() -> Result<ExitCode> {
    match Cli::parse().command {
        Command::Verify(args) => verify(args),
        Command::Stress(args) => stress(args),
        Command::Bench(args) => bench(args),
        Command::Run(args) => run(args),
        Command::BenchMpi(args) => bench_mpi(args),
        Command::CompareRuns(args) => compare_runs(args),
        Command::LineCoverage(args) => line_coverage(args),
        Command::FullStatus => {
            let s = mpfv_verify::full_store::status(
                std::path::Path::new("reports/full"),
                std::path::Path::new("."),
            )
            .map_err(anyhow::Error::msg)?;
            println!("{s}");
            Ok(match s {
                mpfv_verify::full_store::FullStatus::Current { .. } => ExitCode::SUCCESS,
                _ => ExitCode::FAILURE,
            })
        }
    }
}

/// `cargo xtask verify`.
fn verify(args: VerifyArgs) -> Result<ExitCode> {
    let VerifyArgs {
        quick,
        full,
        gate,
        strict,
        case,
        out,
        cases,
        threads: n,
        variants,
        levels,
        resume,
        jobs,
        quiet,
        allow_large_memory,
        allow_long_run,
        allow_extreme,
        readme,
    } = args;
    mpfv_verify::allow_large_memory(allow_large_memory);
    mpfv_verify::allow_long_runs(allow_long_run);
    mpfv_verify::allow_extremes(allow_extreme);
    if readme.is_some() && (!quick || case.is_some() || !variants.is_empty() || !levels.is_empty())
    {
        anyhow::bail!("--readme needs --quick over the whole suite (no --case, --variant or --levels): the README table is the quick suite's");
    }
    let suite = match (quick, full) {
        (true, _) => mpfv_verify::Suite::Quick,
        (_, true) => mpfv_verify::Suite::Full,
        _ => mpfv_verify::Suite::Default,
    };
    let out =
        out.unwrap_or_else(|| PathBuf::from(if full { "reports/full/run" } else { "reports" }));
    let cases_dir = cases.clone();
    let opts = mpfv_verify::SuiteOptions {
        cases_dir: cases,
        out_dir: out.clone(),
        suite,
        case,
        threads: n,
        variants,
        levels,
        resume,
        jobs,
        progress: !quiet,
        cancel: Some(interrupt_flag()),
    };
    let summary = mpfv_verify::run_suite(&opts).map_err(anyhow::Error::msg)?;
    if summary.interrupted {
        println!("{}", mpfv_verify::report::index_table_text(&summary));
        eprintln!(
            "interrupted: every finished level is in {}/; not finished: {}",
            out.display(),
            if summary.missing.is_empty() {
                "-".to_string()
            } else {
                summary.missing.join(", ")
            }
        );
        return Ok(ExitCode::from(130));
    }
    println!("{}", mpfv_verify::report::index_table_text(&summary));
    println!(
        "reports written to {}/index.md and {}/index.html",
        out.display(),
        out.display()
    );
    if let Some(mode) = readme {
        readme_table(mode, &summary, &cases_dir)?;
    }
    let full_dir = std::path::Path::new("reports/full");
    if full
        && out == full_dir.join("run")
        && opts.case.is_none()
        && opts.variants.is_empty()
        && opts.levels.is_empty()
    {
        match mpfv_verify::full_store::store(&out, full_dir, std::path::Path::new("."), &summary) {
            Ok(()) => println!(
                "the complete --full run is kept in {}/ (with provenance.json)",
                full_dir.display()
            ),
            Err(e) => eprintln!("not kept in {}/: {e}", full_dir.display()),
        }
    }
    if let Ok(s) = mpfv_verify::full_store::status(full_dir, std::path::Path::new(".")) {
        println!("{s}");
    }
    let known = mpfv_verify::report::known_failures(&summary);
    if !known.is_empty() {
        println!(
            "\n{} known failure(s) (fail --strict, not --gate):",
            known.len()
        );
        for k in &known {
            println!("  {k}");
        }
    }
    let failed = mpfv_verify::report::gate_failures(&summary, strict);
    if (gate || strict) && !failed.is_empty() {
        eprintln!(
            "\n{} gate(s) failed{}:",
            failed.len(),
            if strict { " (--strict)" } else { "" }
        );
        for f in &failed {
            eprintln!("  {f}");
        }
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}

/// `--readme`: writes the quick suite's gated orders into docs/verification.md (linked from the
/// README's correctness summary), or checks them.
fn readme_table(
    mode: ReadmeMode,
    summary: &mpfv_verify::report::Summary,
    cases_dir: &std::path::Path,
) -> Result<()> {
    let all = mpfv_verify::load_cases(cases_dir).map_err(anyhow::Error::msg)?;
    let table = mpfv_verify::readme::orders_table(summary, &all);
    let path = std::path::Path::new(mpfv_verify::readme::TABLE_FILE);
    match mode {
        ReadmeMode::Update => {
            let changed = mpfv_verify::readme::update(path, &table).map_err(anyhow::Error::msg)?;
            println!(
                "{} table {}",
                path.display(),
                if changed { "updated" } else { "unchanged" }
            );
        }
        ReadmeMode::Check => {
            mpfv_verify::readme::check(path, &table).map_err(anyhow::Error::msg)?;
            println!("{} table is current", path.display());
        }
    }
    Ok(())
}

/// `cargo xtask stress`.
fn stress(args: StressArgs) -> Result<ExitCode> {
    let StressArgs {
        quick,
        gate,
        study,
        out,
        scenes,
        cases,
        threads: n,
        quiet,
    } = args;
    let opts = mpfv_stability::StressOptions {
        scenes_dir: scenes,
        cases_dir: cases,
        out_dir: out.clone(),
        quick,
        study,
        threads: n,
        progress: !quiet,
        cancel: Some(interrupt_flag()),
    };
    let summary = mpfv_stability::run_stress(&opts).map_err(anyhow::Error::msg)?;
    for (name, passed, open, wall) in &summary.studies {
        println!(
            "{name:<20} {:<5} {wall:7.1} s{}",
            if *passed { "pass" } else { "FAIL" },
            if *open > 0 {
                format!("  ({open} open target(s) not met, reported, not gated)")
            } else {
                String::new()
            }
        );
    }
    println!("reports written to {}/index.md", out.display());
    let failed = mpfv_stability::failures(&summary);
    if !failed.is_empty() {
        eprintln!("\n{} stress stud(ies) not passing:", failed.len());
        for f in &failed {
            eprintln!("  {f}");
        }
        if gate {
            return Ok(ExitCode::FAILURE);
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `cargo xtask bench`.
fn bench(args: BenchArgs) -> Result<ExitCode> {
    let BenchArgs {
        quick,
        threads,
        no_suite,
        out,
        scenes,
        cases,
        quiet,
        peer,
        peer_python,
        peer_script,
    } = args;
    if let Some(Peer::Taichi) = peer {
        let opts = mpfv_bench::peer::PeerOptions {
            scenes_dir: scenes,
            out_dir: out.clone(),
            python: peer_python,
            script: peer_script,
            threads: if threads > 1 {
                vec![1, threads as usize]
            } else {
                vec![1]
            },
            rounds: 3,
            peer_steps: 400,
            progress: !quiet,
            cancel: Some(interrupt_flag()),
        };
        let report = mpfv_bench::peer::run_peer_bench(&opts)?;
        println!("{}", mpfv_bench::peer::table(&report));
        println!("results written to {}/peer.json", out.display());
        return Ok(if report.interrupted {
            ExitCode::from(130)
        } else {
            ExitCode::SUCCESS
        });
    }
    let opts = mpfv_bench::BenchOptions {
        scenes_dir: scenes,
        cases_dir: cases,
        out_dir: out.clone(),
        quick,
        threads: threads as usize,
        no_suite,
        progress: !quiet,
        cancel: Some(interrupt_flag()),
    };
    let report = mpfv_bench::run_bench(&opts).map_err(anyhow::Error::msg)?;
    println!("{}", mpfv_bench::table(&report));
    println!("results written to {}/bench.json", out.display());
    if report.interrupted {
        eprintln!("interrupted: the results are partial");
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

/// `cargo xtask run`.
fn run(args: RunArgs) -> Result<ExitCode> {
    let RunArgs {
        scene,
        out,
        quiet,
        threads: n,
        allow_large_memory,
        allow_long_run,
        allow_extreme,
        vtk,
        state,
    } = args;
    mpfv_verify::allow_large_memory(allow_large_memory);
    mpfv_verify::allow_long_runs(allow_long_run);
    mpfv_verify::allow_extremes(allow_extreme);
    let out = out.unwrap_or_else(|| {
        let stem = scene
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "run".into());
        PathBuf::from("reports")
            .join("runs")
            .join(format!("{stem}.json"))
    });
    let cancel = interrupt_flag();
    let opts = mpfv_verify::run::RunOptions {
        quiet,
        vtk: vtk.as_deref(),
        state: state.as_deref(),
        cancel: Some(&cancel),
    };
    let pool = mpfv_verify::pool(n).map_err(anyhow::Error::msg)?;
    let ranks = mpfv_verify::run::mpirun_ranks();
    #[cfg(feature = "mpi")]
    if ranks.is_some() {
        pool.install(|| mpfv_verify::run::run_scene_mpi(&scene, &out, &opts))
            .map_err(anyhow::Error::msg)?;
        return Ok(ExitCode::SUCCESS);
    }
    if !cfg!(feature = "mpi") && ranks.is_some_and(|r| r > 1) {
        anyhow::bail!(
            "started by mpirun on {} ranks, but this binary was built without MPI: \
             build it with `cargo build --release -p xtask --features mpi` (needs an MPI \
             library; `scripts/mpi-check` installs Open MPI)",
            ranks.unwrap_or(0)
        );
    }
    let result = pool
        .install(|| mpfv_verify::run::run_scene(&scene, &out, &opts))
        .map_err(anyhow::Error::msg)?;
    if result.interrupted {
        eprintln!(
            "interrupted at t = {:.4e} s after step {}: the results up to then are in {}",
            result.diagnostics.last().map(|d| d.time).unwrap_or(0.0),
            result.steps,
            out.display()
        );
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

/// `cargo xtask bench-mpi`.
fn bench_mpi(args: BenchMpiArgs) -> Result<ExitCode> {
    let BenchMpiArgs { out, scenes, quiet } = args;
    if !cfg!(feature = "mpi") {
        anyhow::bail!(
            "bench-mpi runs this executable under mpirun: build it with `cargo build \
             --release -p xtask --features mpi` and run target/release/xtask bench-mpi"
        );
    }
    let opts = mpfv_bench::mpi::MpiBenchOptions {
        scenes_dir: scenes,
        out_dir: out.clone(),
        exe: std::env::current_exe()?,
        progress: !quiet,
    };
    let (_, md) = mpfv_bench::mpi::run_mpi_bench(&opts).map_err(anyhow::Error::msg)?;
    println!("{md}");
    println!("written to {}/mpi.md", out.display());
    Ok(ExitCode::SUCCESS)
}

/// `cargo xtask compare-runs`.
fn compare_runs(args: CompareRunsArgs) -> Result<ExitCode> {
    let CompareRunsArgs {
        a,
        b,
        states,
        bitwise,
        tolerance,
    } = args;
    if tolerance.is_nan() || tolerance < 0.0 {
        anyhow::bail!("--tolerance {tolerance}: must be a number >= 0");
    }
    let states = states.as_ref().map(|s| (s[0].as_path(), s[1].as_path()));
    let found = mpfv_verify::run::compare_runs(&a, &b, states, tolerance, bitwise)
        .map_err(anyhow::Error::msg)?;
    println!("{}", found);
    Ok(ExitCode::SUCCESS)
}

/// `cargo xtask line-coverage`.
fn line_coverage(args: LineCoverageArgs) -> Result<ExitCode> {
    let LineCoverageArgs {
        export,
        out,
        target,
        gate,
        commit,
    } = args;
    if !(0.0..=1.0).contains(&target) {
        anyhow::bail!("--target {target}: must be a fraction in [0, 1]");
    }
    let (c, _) = mpfv_verify::coverage::lines::summarize_solver_file(
        &export,
        &out,
        target,
        commit.as_deref(),
    )
    .map_err(anyhow::Error::msg)?;
    let met = c.fraction() >= target;
    println!(
        "mpfv-solver line coverage by the quick gate: {:.1}% ({} of {} lines; target {:.0}%: {}); {} functions never ran; written to {}",
        100.0 * c.fraction(),
        c.covered(),
        c.lines(),
        100.0 * target,
        if met { "met" } else { "NOT met" },
        c.unrun.len(),
        out.display()
    );
    Ok(if gate && !met {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
