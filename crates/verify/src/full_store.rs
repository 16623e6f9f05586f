//! The paper-scale suite's last complete results, kept in the repository (`reports/full/`), and
//! whether they are stale.
//!
//! `cargo xtask verify --full` runs into `reports/full/run/` (not tracked: every chart of every
//! level is hundreds of megabytes); when the run completes (no case missing, not interrupted)
//! [`store`] copies the report's index, the LaTeX orders table and each case's convergence data
//! and chart into `reports/full/`, with `provenance.json`: the commit, the machine, the date,
//! the wall time of every case and a hash of every solver source file. [`status`] compares
//! those hashes with the sources now: the stored results are *stale* once a file of the solver
//! (`crates/solver/src`, its `Cargo.toml`) changed, was added or removed since. The default and
//! quick suites print the status at the end, and `cargo xtask full-status` prints it alone.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::At;
use crate::report::Summary;
use crate::Error;

/// The solver's sources the stored results depend on, relative to the workspace root.
pub const SOLVER_SOURCES: [&str; 2] = ["crates/solver/src", "crates/solver/Cargo.toml"];

/// Files of each case's report folder that are kept.
pub const KEPT_CASE_FILES: [&str; 4] = [
    "convergence.csv",
    "convergence.png",
    "errors.tex",
    "paper_vs_recommended.csv",
];

/// `reports/full/provenance.json`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FullProvenance {
    /// Commit of the run (`None` outside git).
    pub commit: Option<String>,
    /// The work tree had uncommitted changes.
    pub dirty: Option<bool>,
    /// The machine: CPU model and cores.
    pub machine: String,
    /// Start of the run (UTC).
    pub date: String,
    /// The command line.
    pub command: String,
    /// Wall time of each case (s), in suite order.
    pub case_wall_times: Vec<(String, f64)>,
    /// FNV-1a 64 hash (hex) of each solver source file, by path relative to the root.
    pub solver_sources: BTreeMap<String, String>,
}

/// Whether the stored results match the solver's sources.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FullStatus {
    /// No `provenance.json`: no complete paper-scale run is stored.
    Missing,
    /// Every solver source file hashes as when the results were made.
    Current {
        /// The commit they were made at.
        commit: Option<String>,
        /// When.
        date: String,
    },
    /// Solver files changed, appeared or disappeared since.
    Stale {
        /// The commit they were made at.
        commit: Option<String>,
        /// The files that differ.
        changed: Vec<String>,
    },
}

impl std::fmt::Display for FullStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FullStatus::Missing => write!(
                f,
                "reports/full/: no complete paper-scale run is stored (cargo xtask verify --full makes one)"
            ),
            FullStatus::Current { commit, date } => write!(
                f,
                "reports/full/: current (made at commit {} on {date}; the solver's sources have not changed since)",
                commit.as_deref().unwrap_or("unknown")
            ),
            FullStatus::Stale { commit, changed } => write!(
                f,
                "reports/full/: STALE: made at commit {}, and {} solver file(s) changed since: {}; rerun cargo xtask verify --full",
                commit.as_deref().unwrap_or("unknown"),
                changed.len(),
                changed.join(", ")
            ),
        }
    }
}

/// FNV-1a 64 of `bytes`, as 16 hex digits.
fn fnv(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Every file under `root/<source>` for each of [`SOLVER_SOURCES`], with its hash.
pub fn source_hashes(root: &Path) -> Result<BTreeMap<String, String>, Error> {
    let mut out = BTreeMap::new();
    for s in SOLVER_SOURCES {
        let mut stack = vec![root.join(s)];
        while let Some(p) = stack.pop() {
            if p.is_dir() {
                for e in std::fs::read_dir(&p).at(&p)? {
                    stack.push(e.at(&p)?.path());
                }
            } else if p.is_file() {
                let bytes = std::fs::read(&p).at(&p)?;
                let rel = p
                    .strip_prefix(root)
                    .unwrap_or(&p)
                    .to_string_lossy()
                    .replace('\\', "/");
                out.insert(rel, fnv(&bytes));
            }
        }
    }
    Ok(out)
}

/// The CPU model (Linux's `/proc/cpuinfo`) and the cores.
fn machine() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    format!("{model}, {cores} cores")
}

/// Copies a complete run's kept files from `run_dir` into `full_dir` and writes its
/// provenance there (the hashes of the sources under `root` now). Refuses an incomplete run.
pub fn store(run_dir: &Path, full_dir: &Path, root: &Path, summary: &Summary) -> Result<(), Error> {
    if summary.interrupted || !summary.missing.is_empty() {
        return Err(Error::Input(format!(
            "the --full run is not complete (missing: {}); reports/full/ keeps the last complete one",
            summary.missing.join(", ")
        )));
    }
    std::fs::create_dir_all(full_dir).at(full_dir)?;
    for f in ["index.md", "orders.tex"] {
        copy(&run_dir.join(f), &full_dir.join(f))?;
    }
    for c in &summary.cases {
        let dst = full_dir.join(&c.name);
        std::fs::create_dir_all(&dst).at(&dst)?;
        for f in KEPT_CASE_FILES {
            let src = run_dir.join(&c.name).join(f);
            if src.is_file() {
                copy(&src, &dst.join(f))?;
            }
        }
    }
    let p = &summary.provenance;
    let prov = FullProvenance {
        commit: p.commit.clone(),
        dirty: p.dirty,
        machine: machine(),
        date: crate::provenance::utc_of(p.started),
        command: p.command.clone(),
        case_wall_times: summary
            .cases
            .iter()
            .map(|c| (c.name.clone(), c.run_time))
            .collect(),
        solver_sources: source_hashes(root)?,
    };
    let path = full_dir.join("provenance.json");
    let text = serde_json::to_string_pretty(&prov).map_err(|e| Error::Input(e.to_string()))?;
    crate::files::write_atomic(&path, format!("{text}\n").as_bytes()).at(&path)
}

fn copy(src: &Path, dst: &Path) -> Result<(), Error> {
    let bytes = std::fs::read(src).at(src)?;
    crate::files::write_atomic(dst, &bytes).at(dst)
}

/// Whether `full_dir`'s stored results are current for the sources under `root`.
pub fn status(full_dir: &Path, root: &Path) -> Result<FullStatus, Error> {
    let path = full_dir.join("provenance.json");
    if !path.is_file() {
        return Ok(FullStatus::Missing);
    }
    let text = std::fs::read_to_string(&path).at(&path)?;
    let prov: FullProvenance = serde_json::from_str(&text)
        .map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
    let now = source_hashes(root)?;
    let mut changed: Vec<String> = now
        .iter()
        .filter(|(f, h)| prov.solver_sources.get(*f) != Some(h))
        .map(|(f, _)| f.clone())
        .chain(
            prov.solver_sources
                .keys()
                .filter(|f| !now.contains_key(*f))
                .map(|f| format!("{f} (removed)")),
        )
        .collect();
    changed.sort();
    Ok(if changed.is_empty() {
        FullStatus::Current {
            commit: prov.commit,
            date: prov.date,
        }
    } else {
        FullStatus::Stale {
            commit: prov.commit,
            changed,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(dir: &Path) {
        std::fs::create_dir_all(dir.join("crates/solver/src/sub")).unwrap();
        std::fs::write(dir.join("crates/solver/Cargo.toml"), "[package]\n").unwrap();
        std::fs::write(dir.join("crates/solver/src/lib.rs"), "pub mod sub;\n").unwrap();
        std::fs::write(dir.join("crates/solver/src/sub/mod.rs"), "// flux\n").unwrap();
    }

    fn provenance(dir: &Path) -> FullProvenance {
        FullProvenance {
            commit: Some("abc".into()),
            dirty: Some(false),
            machine: "test".into(),
            date: "2026-12-23".into(),
            command: "xtask verify --full".into(),
            case_wall_times: vec![("mms_1d".into(), 1.0)],
            solver_sources: source_hashes(dir).unwrap(),
        }
    }

    #[test]
    fn a_changed_added_or_removed_solver_file_makes_the_results_stale() {
        let dir = std::env::temp_dir().join(format!("mpfv-full-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        tree(&dir);
        let full = dir.join("reports/full");
        assert_eq!(status(&full, &dir).unwrap(), FullStatus::Missing);
        std::fs::create_dir_all(&full).unwrap();
        let write = |p: &FullProvenance| {
            std::fs::write(
                full.join("provenance.json"),
                serde_json::to_string(p).unwrap(),
            )
            .unwrap()
        };
        write(&provenance(&dir));
        assert!(matches!(
            status(&full, &dir).unwrap(),
            FullStatus::Current { .. }
        ));
        // Outside the solver: still current.
        std::fs::write(dir.join("README.md"), "changed").unwrap();
        assert!(matches!(
            status(&full, &dir).unwrap(),
            FullStatus::Current { .. }
        ));
        // One byte of a solver file.
        std::fs::write(dir.join("crates/solver/src/sub/mod.rs"), "// flux!\n").unwrap();
        match status(&full, &dir).unwrap() {
            FullStatus::Stale { changed, .. } => {
                assert_eq!(changed, vec!["crates/solver/src/sub/mod.rs".to_string()])
            }
            s => panic!("expected stale, got {s:?}"),
        }
        // Added and removed files.
        write(&provenance(&dir));
        std::fs::write(dir.join("crates/solver/src/new.rs"), "").unwrap();
        std::fs::remove_file(dir.join("crates/solver/src/lib.rs")).unwrap();
        match status(&full, &dir).unwrap() {
            FullStatus::Stale { changed, .. } => assert_eq!(
                changed,
                vec![
                    "crates/solver/src/lib.rs (removed)".to_string(),
                    "crates/solver/src/new.rs".to_string()
                ]
            ),
            s => panic!("expected stale, got {s:?}"),
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
