//! The command line's arguments (clap), one struct per subcommand.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "cargo xtask", about = "mpfv: verify, stress, bench, run")]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub(crate) enum ReadmeMode {
    Update,
    Check,
}

#[derive(Subcommand)]
pub(crate) enum Command {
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
pub(crate) struct VerifyArgs {
    /// The CI-sized suite (fewer levels and cases; about 2 minutes on 2 cores).
    #[arg(long, conflicts_with = "full")]
    pub(crate) quick: bool,
    /// The paper-scale suite: every case, variant and level (hours; resumable with --resume;
    /// runs into reports/full/run/ unless --out says otherwise, and a complete run's results
    /// and provenance are then kept in reports/full/, which is tracked). Without --quick or --full: the
    /// default suite, every case family in about 10 minutes.
    #[arg(long)]
    pub(crate) full: bool,
    /// Exit non-zero if any gate fails or did not run, or no case ran, with a table of
    /// what failed (known failures do not fail it).
    #[arg(long)]
    pub(crate) gate: bool,
    /// Like --gate, and also fail on inconclusive verdicts, known failures and unexpected
    /// passes.
    #[arg(long)]
    pub(crate) strict: bool,
    /// Run only the case with this name.
    #[arg(long)]
    pub(crate) case: Option<String>,
    /// Output folder (default reports/, with --full reports/full/run/).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Folder with the case files.
    #[arg(long, default_value = "verification")]
    pub(crate) cases: PathBuf,
    /// Solver threads per case (0: the cores shared among the jobs).
    #[arg(long, default_value_t = 0)]
    pub(crate) threads: usize,
    /// Only this variant (repeat for several); a gate of a variant left out shows as NOT RUN.
    #[arg(long = "variant", value_name = "NAME")]
    pub(crate) variants: Vec<String>,
    /// Only these levels: refinement factors of the case files' studies, comma-separated
    /// (e.g. `1,2`).
    #[arg(long, value_delimiter = ',', value_name = "R,R,...")]
    pub(crate) levels: Vec<u32>,
    /// Take every level an earlier run left in --out with the same scene, solver and code
    /// (commit, no uncommitted changes) instead of running it again.
    #[arg(long)]
    pub(crate) resume: bool,
    /// Cases run side by side, largest first (0: the cores divided by --threads; one thread
    /// each when neither is given). The results are the same for any value; wall times are not.
    #[arg(long, default_value_t = 0)]
    pub(crate) jobs: usize,
    /// No progress bar.
    #[arg(long)]
    pub(crate) quiet: bool,
    /// Run scenes whose memory estimate exceeds the memory available.
    #[arg(long)]
    pub(crate) allow_large_memory: bool,
    /// Run scenes that imply more than 1e8 steps or 1e6 output frames.
    #[arg(long)]
    pub(crate) allow_long_run: bool,
    /// Run scenes whose material or initial motion is beyond any solid's (a P-wave speed over
    /// 1e5 m/s, an initial speed over 10 times it).
    #[arg(long)]
    pub(crate) allow_extreme: bool,
    /// With --quick over the whole suite: `update` writes the gated orders into
    /// docs/verification.md, `check` fails if its table differs from this run.
    #[arg(long, value_enum)]
    pub(crate) readme: Option<ReadmeMode>,
}

/// Arguments of `stress`.
#[derive(clap::Args)]
pub(crate) struct StressArgs {
    /// The CI-sized studies.
    #[arg(long)]
    pub(crate) quick: bool,
    /// Exit non-zero if any study's criterion is not met.
    #[arg(long)]
    pub(crate) gate: bool,
    /// Run only this study.
    #[arg(long)]
    pub(crate) study: Option<String>,
    /// Output folder.
    #[arg(long, default_value = "reports/stress")]
    pub(crate) out: PathBuf,
    /// Folder with the base scenes.
    #[arg(long, default_value = "verification/scenes")]
    pub(crate) scenes: PathBuf,
    /// Folder with the case files (some studies start from a case's scene).
    #[arg(long, default_value = "verification")]
    pub(crate) cases: PathBuf,
    /// Solver threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub(crate) threads: usize,
    /// No progress lines.
    #[arg(long)]
    pub(crate) quiet: bool,
}

/// Arguments of `bench`.
#[derive(clap::Args)]
pub(crate) struct BenchArgs {
    /// CI-sized: the quick suite, scaling up to 256² and 32³.
    #[arg(long)]
    pub(crate) quick: bool,
    /// Threads of the scaling runs and the parallel side of the thread comparison.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..))]
    pub(crate) threads: u32,
    /// Skip the work-precision part (the verification suite run).
    #[arg(long)]
    pub(crate) no_suite: bool,
    /// Output folder.
    #[arg(long, default_value = "reports/bench")]
    pub(crate) out: PathBuf,
    /// Folder with the benchmark scenes (bench_block_<D>d.json).
    #[arg(long, default_value = "verification/scenes")]
    pub(crate) scenes: PathBuf,
    /// Folder with the case files.
    #[arg(long, default_value = "verification")]
    pub(crate) cases: PathBuf,
    /// No progress lines.
    #[arg(long)]
    pub(crate) quiet: bool,
    /// Instead of the benchmark: mpfv side by side with a peer solver on the peer's 2D block,
    /// 1 and 2 threads, alternating, best of three (reports/bench/peer.{json,md}).
    #[arg(long, value_enum)]
    pub(crate) peer: Option<Peer>,
    /// The peer's Python (with Taichi; see shared/peers/README.md).
    #[arg(long, default_value = "../peers-venv/bin/python")]
    pub(crate) peer_python: PathBuf,
    /// The peer's script.
    #[arg(long, default_value = "../shared/peers/taichi_mpm2d.py")]
    pub(crate) peer_script: PathBuf,
}

/// A peer solver to measure against.
#[derive(Clone, Copy, clap::ValueEnum)]
pub(crate) enum Peer {
    /// Explicit 2D MLS-MPM in Taichi (CPU, fp64).
    Taichi,
}

/// Arguments of `run`.
#[derive(clap::Args)]
pub(crate) struct RunArgs {
    /// Scene file (JSON).
    pub(crate) scene: PathBuf,
    /// Results file (default: reports/runs/<scene name>.json).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// No progress output.
    #[arg(long)]
    pub(crate) quiet: bool,
    /// Solver threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    pub(crate) threads: usize,
    /// Run even when the memory estimate exceeds the memory available.
    #[arg(long)]
    pub(crate) allow_large_memory: bool,
    /// Run even when the scene implies more than 1e8 steps or 1e6 output frames.
    #[arg(long)]
    pub(crate) allow_long_run: bool,
    /// Run even when the material or the initial motion is beyond any solid's (a P-wave speed
    /// over 1e5 m/s, an initial speed over 10 times it).
    #[arg(long)]
    pub(crate) allow_extreme: bool,
    /// Also write a VTK time series (cells .vti, markers .vtp, one .pvd each) into this
    /// folder, at t = 0 and every output interval of the scene.
    #[arg(long, value_name = "DIR")]
    pub(crate) vtk: Option<PathBuf>,
    /// Also write the final state image here: every cell's velocity and every marker's
    /// state, the same bytes for the same results on any number of MPI ranks.
    #[arg(long, value_name = "FILE")]
    pub(crate) state: Option<PathBuf>,
}

/// Arguments of `bench-mpi`.
#[derive(clap::Args)]
pub(crate) struct BenchMpiArgs {
    /// Output folder.
    #[arg(long, default_value = "reports/bench")]
    pub(crate) out: PathBuf,
    /// Folder with the scaling scenes.
    #[arg(long, default_value = "verification/scenes/distributed/bench")]
    pub(crate) scenes: PathBuf,
    /// No progress lines.
    #[arg(long)]
    pub(crate) quiet: bool,
}

/// Arguments of `compare-runs`.
#[derive(clap::Args)]
pub(crate) struct CompareRunsArgs {
    /// Results JSON of the first run.
    pub(crate) a: PathBuf,
    /// Results JSON of the second run.
    pub(crate) b: PathBuf,
    /// The runs' state images (`run --state`), first and second.
    #[arg(long, num_args = 2, value_names = ["A_STATE", "B_STATE"])]
    pub(crate) states: Option<Vec<PathBuf>>,
    /// The state images must be the same bytes.
    #[arg(long)]
    pub(crate) bitwise: bool,
    /// Relative tolerance (to the largest magnitude of each diagnostic, of each image).
    #[arg(long, default_value_t = 1e-12)]
    pub(crate) tolerance: f64,
}

/// Arguments of `line-coverage`.
#[derive(clap::Args)]
pub(crate) struct LineCoverageArgs {
    /// The export (cargo llvm-cov --json).
    pub(crate) export: PathBuf,
    /// Where the Markdown summary goes.
    #[arg(long, default_value = "docs/solver_coverage.md")]
    pub(crate) out: PathBuf,
    /// Target fraction of lines executed.
    #[arg(long, default_value_t = 0.9)]
    pub(crate) target: f64,
    /// Exit non-zero when the target is not met.
    #[arg(long)]
    pub(crate) gate: bool,
    /// The commit the export measured (named in the summary).
    #[arg(long)]
    pub(crate) commit: Option<String>,
}
