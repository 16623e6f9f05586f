//! `cargo xtask bench --peer taichi`: mpfv's step against an explicit MLS-MPM peer for the same
//! kind of solid (`shared/peers/taichi_mpm2d.py`, Taichi's CPU backend, fp64), side by side in
//! one sitting.
//!
//! Both codes run the peer's elastic block: a neo-Hookean block (E = 1 MPa, ν = 0.3,
//! ρ0 = 1000 kg/m³) over [0.1 D, 0.9 D] × [0.05 D, 0.55 D] of a D = 1.25 m square on a 256² grid,
//! 2 × 2 particles (markers) per cell, under gravity with sticky (no-slip) walls
//! (`verification/scenes/peer_block_2d.json` is mpfv's copy). For 1 and 2 threads the two
//! alternate, three rounds each, and the fastest of each is kept: timings on this machine vary
//! 10–30% from run to run, so only a ratio measured in one sitting means anything. The measure is
//! particle-steps (marker-steps) per second; each code's count is reported beside it.
//!
//! Where the peer's Python or Taichi is missing, the report says SKIPPED and why, and nothing is
//! measured.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use mpfv_solver::scene::{Preset, SchemeSpec};
use mpfv_solver::Scene;
use serde::Serialize;

use crate::time_scene;
use mpfv_verify::error::At;
use mpfv_verify::files::{to_json, write_atomic};
use mpfv_verify::Error;

/// Options of the side-by-side run.
#[derive(Clone, Debug)]
pub struct PeerOptions {
    /// Folder with `peer_block_2d.json`.
    pub scenes_dir: PathBuf,
    /// Output folder (`peer.json`, `peer.md`).
    pub out_dir: PathBuf,
    /// The Python with Taichi (the peer's README sets up `../peers-venv`).
    pub python: PathBuf,
    /// The peer's script.
    pub script: PathBuf,
    /// Thread counts to compare.
    pub threads: Vec<usize>,
    /// Rounds per thread count (the fastest kept).
    pub rounds: usize,
    /// The peer's steps per run (after its JIT warm-up).
    pub peer_steps: usize,
    /// Progress lines.
    pub progress: bool,
    /// Set to stop between runs.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// mpfv's two paths against the peer (issue 43 (c)): the paper's scheme, inverse-distance
/// weighting to the cells and back by the cell gradient, and the `recommended` preset, whose
/// markers read the mesh through the quadratic B-spline kernel MLS-MPM also uses (with the
/// adjoint force and the wall clamp).
pub const PATHS: [(&str, Preset); 2] = [
    ("idw (preset paper)", Preset::Paper),
    ("bspline (preset recommended)", Preset::Recommended),
];

/// One thread count's and path's result.
#[derive(Clone, Debug, Serialize)]
pub struct PeerRow {
    /// Threads of both codes.
    pub threads: usize,
    /// mpfv's path ([`PATHS`]).
    pub path: String,
    /// The peer's particles.
    pub peer_particles: usize,
    /// The peer's particle-steps per second, every round.
    pub peer_rates: Vec<f64>,
    /// mpfv's markers.
    pub mpfv_markers: usize,
    /// mpfv's marker-steps per second, every round.
    pub mpfv_rates: Vec<f64>,
    /// The fastest of each, mpfv over the peer.
    pub ratio: f64,
}

/// The side-by-side report.
#[derive(Clone, Debug, Serialize)]
pub struct PeerReport {
    /// `taichi`.
    pub peer: String,
    /// Why nothing was measured, when it was not.
    pub skipped: Option<String>,
    /// The peer's own description of itself (version, backend), from its first run.
    pub peer_version: Option<String>,
    /// One row per thread count.
    pub rows: Vec<PeerRow>,
    /// Cores of this machine.
    pub cores: usize,
    /// The commit measured.
    pub commit: Option<String>,
    /// Stopped before every run finished.
    pub interrupted: bool,
}

/// The fastest of a list of rates (NaN for none).
fn best(rates: &[f64]) -> f64 {
    rates.iter().copied().fold(f64::NAN, f64::max)
}

/// Why the peer cannot run here, if it cannot: its Python or script is missing, or Taichi does
/// not import.
fn unavailable(opts: &PeerOptions) -> Option<String> {
    if !opts.script.is_file() {
        return Some(format!(
            "the peer's script {} is missing",
            opts.script.display()
        ));
    }
    let probe = Command::new(&opts.python)
        .args(["-c", "import taichi"])
        .output();
    match probe {
        Err(e) => Some(format!(
            "{} does not run ({e}); set it up as shared/peers/README.md says \
             (python3 -m venv ../peers-venv && ../peers-venv/bin/pip install numpy taichi==1.7.4)",
            opts.python.display()
        )),
        Ok(o) if !o.status.success() => Some(format!(
            "{} cannot import taichi: {}",
            opts.python.display(),
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        )),
        Ok(_) => None,
    }
}

/// One run of the peer's block on `threads` threads: its particles, particle-steps per second
/// and its version line.
fn run_peer(opts: &PeerOptions, threads: usize) -> Result<(usize, f64, String), Error> {
    let out = Command::new(&opts.python)
        .arg(&opts.script)
        .args(["--grid", "256", "--scene", "block", "--fp", "64"])
        .args(["--threads", &threads.to_string()])
        .args(["--steps", &opts.peer_steps.to_string()])
        .output()
        .map_err(|e| Error::Process(format!("{}: {e}", opts.python.display())))?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        return Err(Error::Process(format!(
            "the peer failed ({}): {}",
            out.status,
            stderr.lines().last().unwrap_or("")
        )));
    }
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .ok_or_else(|| Error::Process("the peer printed no JSON line".into()))?;
    let v: serde_json::Value = serde_json::from_str(line)
        .map_err(|e| Error::Process(format!("the peer's JSON line: {e}")))?;
    let field = |k: &str| {
        v[k].as_f64()
            .ok_or_else(|| Error::Process(format!("the peer's JSON line has no number `{k}`")))
    };
    if v["finite"].as_bool() != Some(true) {
        return Err(Error::Process("the peer's run did not stay finite".into()));
    }
    let version = stdout
        .lines()
        .chain(stderr.lines())
        .find(|l| l.contains("[Taichi] version"))
        .unwrap_or("")
        .trim()
        .to_string();
    Ok((
        field("n_particles")? as usize,
        field("particle_updates_per_s")?,
        version,
    ))
}

/// Runs the side-by-side comparison and writes `peer.json` and `peer.md`; a missing peer gives a
/// SKIPPED report, not an error.
pub fn run_peer_bench(opts: &PeerOptions) -> Result<PeerReport, Error> {
    let mut report = PeerReport {
        peer: "taichi".into(),
        skipped: unavailable(opts),
        peer_version: None,
        rows: Vec::new(),
        cores: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        commit: mpfv_verify::provenance::commit(),
        interrupted: false,
    };
    std::fs::create_dir_all(&opts.out_dir).at(&opts.out_dir)?;
    if report.skipped.is_none() {
        let path = opts.scenes_dir.join("peer_block_2d.json");
        let scene = mpfv_verify::run::load_scene(&path)?;
        let scenes: Vec<Scene> = PATHS
            .iter()
            .map(|&(_, preset)| {
                let mut s = scene.clone();
                s.scheme = SchemeSpec {
                    preset: Some(preset),
                    ..Default::default()
                };
                s
            })
            .collect();
        let stop = || {
            opts.cancel
                .as_ref()
                .is_some_and(|c| c.load(Ordering::Relaxed))
        };
        for &threads in &opts.threads {
            let mut rows: Vec<PeerRow> = PATHS
                .iter()
                .map(|&(name, _)| PeerRow {
                    threads,
                    path: name.into(),
                    peer_particles: 0,
                    peer_rates: Vec::new(),
                    mpfv_markers: 0,
                    mpfv_rates: Vec::new(),
                    ratio: f64::NAN,
                })
                .collect();
            for round in 0..opts.rounds {
                if stop() {
                    report.interrupted = true;
                    break;
                }
                // Each round: the peer, then each of mpfv's paths, so that all share the sitting.
                let (n, rate, version) = run_peer(opts, threads)?;
                report.peer_version.get_or_insert(version);
                for (row, scene) in rows.iter_mut().zip(&scenes) {
                    row.peer_particles = n;
                    row.peer_rates.push(rate);
                    let t = time_scene(scene, threads)?;
                    row.mpfv_markers = t.markers;
                    row.mpfv_rates.push(t.marker_steps_per_second);
                    if opts.progress {
                        eprintln!(
                            "  {threads} thread(s), round {}: peer {:.2} M, mpfv {} {:.2} M marker-steps/s",
                            round + 1,
                            rate / 1e6,
                            row.path,
                            t.marker_steps_per_second / 1e6
                        );
                    }
                }
            }
            for mut row in rows {
                row.ratio = best(&row.mpfv_rates) / best(&row.peer_rates);
                report.rows.push(row);
            }
            if report.interrupted {
                break;
            }
        }
    }
    write_report(&opts.out_dir, &report)?;
    Ok(report)
}

fn write_report(dir: &Path, r: &PeerReport) -> Result<(), Error> {
    let json = dir.join("peer.json");
    write_atomic(&json, to_json(r).as_bytes()).at(&json)?;
    let md = dir.join("peer.md");
    write_atomic(&md, table(r).as_bytes()).at(&md)
}

/// The side-by-side table (Markdown), as written to `peer.md`.
pub fn table(r: &PeerReport) -> String {
    let mut s = String::from(
        "| threads | mpfv path | peer (MLS-MPM, Taichi) particle-steps/s | mpfv marker-steps/s | mpfv / peer |\n\
         |---|---|---|---|---|\n",
    );
    if let Some(why) = &r.skipped {
        s += &format!("| – | – | SKIPPED: {why} | – | – |\n");
        return s;
    }
    for row in &r.rows {
        s += &format!(
            "| {} | {} | {:.2} M ({} particles) | {:.2} M ({} markers) | {:.2} |\n",
            row.threads,
            row.path,
            best(&row.peer_rates) / 1e6,
            row.peer_particles,
            best(&row.mpfv_rates) / 1e6,
            row.mpfv_markers,
            row.ratio
        );
    }
    s += &format!(
        "\nThe fastest of {} alternating rounds each, on {} cores{}; {}.\n",
        r.rows.first().map(|x| x.peer_rates.len()).unwrap_or(0),
        r.cores,
        r.commit
            .as_ref()
            .map(|c| format!(", mpfv at {c}"))
            .unwrap_or_default(),
        r.peer_version.as_deref().unwrap_or("peer version unknown")
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_peer_is_skipped_with_the_reason() {
        let dir = std::env::temp_dir().join(format!("mpfv_peer_{}", std::process::id()));
        let opts = PeerOptions {
            scenes_dir: PathBuf::from("."),
            out_dir: dir.clone(),
            python: PathBuf::from("/nonexistent/python"),
            script: PathBuf::from("/nonexistent/taichi_mpm2d.py"),
            threads: vec![1],
            rounds: 1,
            peer_steps: 10,
            progress: false,
            cancel: None,
        };
        let r = run_peer_bench(&opts).expect("a skip is not an error");
        let why = r.skipped.as_deref().expect("skipped");
        assert!(why.contains("taichi_mpm2d.py is missing"), "{why}");
        assert!(r.rows.is_empty());
        let md = std::fs::read_to_string(dir.join("peer.md")).expect("peer.md");
        assert!(md.contains("SKIPPED"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_ratio_takes_the_fastest_of_each() {
        assert_eq!(best(&[1.0, 3.0, 2.0]), 3.0);
        assert!(best(&[]).is_nan());
    }
}
