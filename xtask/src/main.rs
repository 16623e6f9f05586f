//! `cargo xtask`: a thin CLI over mpfv-verify. It parses arguments and calls the harness.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Result;
use clap::Parser;

mod args;
use args::*;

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
    let whole = opts.case.is_none() && opts.variants.is_empty() && opts.levels.is_empty();
    if full && whole {
        keep_full_run(&out, &summary);
    }
    let kept = std::path::Path::new("reports/full");
    if let Ok(s) = mpfv_verify::full_store::status(kept, std::path::Path::new(".")) {
        println!("{s}");
    }
    Ok(verdict(&summary, gate, strict))
}

/// A whole `--full` run written to its default folder is kept in reports/full/ with its
/// provenance.
fn keep_full_run(out: &std::path::Path, summary: &mpfv_verify::report::Summary) {
    let full_dir = std::path::Path::new("reports/full");
    if out == full_dir.join("run") {
        match mpfv_verify::full_store::store(out, full_dir, std::path::Path::new("."), summary) {
            Ok(()) => println!(
                "the complete --full run is kept in {}/ (with provenance.json)",
                full_dir.display()
            ),
            Err(e) => eprintln!("not kept in {}/: {e}", full_dir.display()),
        }
    }
}

/// Prints the known failures and, under `--gate` or `--strict`, the failed gates: the exit code.
fn verdict(summary: &mpfv_verify::report::Summary, gate: bool, strict: bool) -> ExitCode {
    let known = mpfv_verify::report::known_failures(summary);
    if !known.is_empty() {
        println!(
            "\n{} known failure(s) (fail --strict, not --gate):",
            known.len()
        );
        for k in &known {
            println!("  {k}");
        }
    }
    let failed = mpfv_verify::report::gate_failures(summary, strict);
    if (gate || strict) && !failed.is_empty() {
        eprintln!(
            "\n{} gate(s) failed{}:",
            failed.len(),
            if strict { " (--strict)" } else { "" }
        );
        for f in &failed {
            eprintln!("  {f}");
        }
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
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
