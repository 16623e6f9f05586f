//! `xtask bench-mpi`: strong and weak scaling of distributed runs on this machine, and the
//! communication model that extrapolates them.
//!
//! The runs are `mpirun -np N <this xtask> run SCENE --threads 1` (the executable must be built
//! with the `mpi` feature) and, for comparison, one process with 1 and 2 threads. The scenes are
//! `verification/scenes/distributed/bench/`: the benchmark block (80% of the domain per axis,
//! 2 markers per cell per axis) at 512² and 64³ (strong: the same scene on 1 and 2 ranks), and
//! the half domains 512 × 256 and 64 × 64 × 32 (weak: half the cells on 1 rank against the whole
//! on 2). Wall times come from the runs' results (`wall_time`, after the set-up), the exchanged
//! bytes and the exchange time from rank 0's `distributed` record.
//!
//! # The model
//!
//! A rank owns a block of `n_a` cells per axis and computes it with `H` halo layers towards
//! every neighbour ([`mpfv_solver::distributed::halo_depth`]). Per step it makes `E` exchanges
//! ([`mpfv_solver::distributed::exchanges_per_step`]: the halo refreshed after each phase, five
//! for `ab2` and eight for `verlet`, and the markers sent once), each axis by axis, `H` layers
//! per face: `H Π_{b≠a} (n_b + 2H)` cells, sending `v_c` values (8 bytes) per cell over the step
//! ([`mpfv_solver::distributed::stage_values`]) and the markers in them once, `m^D φ`
//! per cell (`m` markers per cell per axis, `φ` the solid fraction) of `8 v_m` bytes
//! ([`mpfv_solver::distributed::marker_values`]). A step then costs `t_cell Π (n_a + 2H)` of
//! compute (`t_cell` the measured single-thread cost per cell-step, markers included) plus
//! `6 E α + bytes / β` of communication in 3D (`α` latency, `β` bandwidth per rank), against
//! `t_cell Π n_a` on one rank per block: the efficiency is their ratio. The model's byte counts
//! are checked against the bytes the 2-rank runs sent.

mod model;
mod tables;

pub use self::model::{estimate, exchange_bytes};
use self::tables::{find, markdown};

use mpfv_verify::error::At;
use mpfv_verify::Error;
use std::path::PathBuf;
use std::process::Command;

use mpfv_solver::distributed::{exchanges_per_step, halo_depth, marker_values, stage_values};
use serde::Serialize;

use mpfv_verify::files::{to_json, write_atomic};
use mpfv_verify::run::load_scene;

/// What `bench-mpi` runs and where it writes.
pub struct MpiBenchOptions {
    /// Folder with `strong_2d.json`, `weak_2d_half.json`, `strong_3d.json`, `weak_3d_half.json`.
    pub scenes_dir: PathBuf,
    /// Output folder (`mpi.md`, `mpi.json`, the runs' results in `mpi_runs/`).
    pub out_dir: PathBuf,
    /// The executable to run (this xtask, built with the `mpi` feature).
    pub exe: PathBuf,
    /// Progress lines.
    pub progress: bool,
}

/// One measured run.
#[derive(Clone, Debug, Serialize)]
pub struct MpiRun {
    /// Scene file stem.
    pub scene: String,
    /// Cells of the whole mesh.
    pub cells: usize,
    /// Ranks (0: one process without MPI).
    pub ranks: usize,
    /// Solver threads per process.
    pub threads: usize,
    /// Steps.
    pub steps: u64,
    /// Wall time per step (s).
    pub step_time: f64,
    /// Rank 0's exchange and reduction time per step (s).
    pub comm_time: f64,
    /// Rank 0's cell-state bytes sent per step (the first exchange's spread over the steps).
    pub cell_bytes: f64,
    /// Rank 0's marker bytes sent per step (likewise).
    pub marker_bytes: f64,
    /// Ranks along each axis.
    pub dims: Vec<usize>,
    /// Halo depth (cells).
    pub halo: usize,
}

/// The model's estimate for a mesh on a grid of ranks.
#[derive(Clone, Debug, Serialize)]
pub struct ModelEstimate {
    /// Cells per axis of the whole mesh.
    pub cells: Vec<usize>,
    /// Ranks per axis.
    pub dims: Vec<usize>,
    /// Bandwidth per rank (bytes/s).
    pub bandwidth: f64,
    /// Compute per step on a block without halo (s).
    pub owned_compute: f64,
    /// Compute per step on the block with its halo (s).
    pub compute: f64,
    /// Bytes sent per rank per step.
    pub bytes: f64,
    /// Communication per step (s).
    pub comm: f64,
    /// Parallel efficiency: owned compute over (compute + communication).
    pub efficiency: f64,
}

/// Everything `bench-mpi` measured and estimated.
#[derive(Clone, Debug, Serialize)]
pub struct MpiBenchReport {
    /// The runs.
    pub runs: Vec<MpiRun>,
    /// Single-thread cost per cell-step of the 3D block on one process (s), the model's `t_cell`.
    pub t_cell_3d: f64,
    /// Markers per filled cell in the estimates (`markers_per_cell^3` of the 3D scene).
    pub markers_per_cell_3d: f64,
    /// Estimates for 1024³ on 1,000 ranks.
    pub estimates: Vec<ModelEstimate>,
}

/// Runs one configuration: `ranks` = 0 for one process without `mpirun`.
fn run_one(
    opts: &MpiBenchOptions,
    scene: &str,
    ranks: usize,
    threads: usize,
) -> Result<MpiRun, Error> {
    let path = opts.scenes_dir.join(format!("{scene}.json"));
    let runs = opts.out_dir.join("mpi_runs");
    std::fs::create_dir_all(&runs).at(&runs)?;
    let out = runs.join(format!("{scene}_np{ranks}_t{threads}.json"));
    let mut cmd = if ranks == 0 {
        Command::new(&opts.exe)
    } else {
        let mut c = Command::new("mpirun");
        c.args(["--oversubscribe", "-np", &ranks.to_string()]);
        if is_root() {
            c.arg("--allow-run-as-root");
        }
        c.arg(&opts.exe);
        c
    };
    cmd.arg("run")
        .arg(&path)
        .args(["--quiet", "--threads", &threads.to_string(), "--out"])
        .arg(&out);
    if opts.progress {
        eprintln!(
            "  {scene}: {} × {threads} thread(s)",
            if ranks == 0 {
                "1 process".to_string()
            } else {
                format!("{ranks} rank(s)")
            }
        );
    }
    let status = cmd.status().map_err(|e| {
        Error::Process(format!(
            "could not start {:?}: {e} (is Open MPI installed?)",
            cmd
        ))
    })?;
    if !status.success() {
        return Err(Error::Process(format!("{:?} failed: {status}", cmd)));
    }
    let text = std::fs::read_to_string(&out).at(&out)?;
    let v: serde_json::Value = serde_json::from_str(&text).at(&out)?;
    let steps = v["steps"].as_u64().unwrap_or(0).max(1);
    let d = &v["distributed"];
    if ranks > 0 && d.is_null() {
        return Err(Error::Input(format!(
            "{}: not a distributed run: build the executable with `--features mpi`",
            out.display()
        )));
    }
    let per_step = |x: &serde_json::Value| x.as_f64().unwrap_or(0.0) / steps as f64;
    Ok(MpiRun {
        scene: scene.to_string(),
        cells: v["cells"].as_u64().unwrap_or(0) as usize,
        ranks,
        threads,
        steps,
        step_time: v["wall_time"].as_f64().unwrap_or(f64::NAN) / steps as f64,
        comm_time: d["comm_time"].as_f64().unwrap_or(0.0) / steps as f64,
        cell_bytes: per_step(&d["cell_bytes_sent"]),
        marker_bytes: per_step(&d["marker_bytes_sent"]),
        dims: d["dims"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|x| x.as_u64())
                    .map(|x| x as usize)
                    .collect()
            })
            .unwrap_or_default(),
        halo: d["halo"].as_u64().unwrap_or(0) as usize,
    })
}

fn is_root() -> bool {
    std::env::var("USER").map(|u| u == "root").unwrap_or(false)
        || std::fs::read_to_string("/proc/self/status")
            .map(|s| {
                s.lines()
                    .any(|l| l.starts_with("Uid:") && l.split_whitespace().nth(1) == Some("0"))
            })
            .unwrap_or(false)
}

/// Runs the scaling benchmark and writes `mpi.md` and `mpi.json` into the output folder.
pub fn run_mpi_bench(opts: &MpiBenchOptions) -> Result<(MpiBenchReport, String), Error> {
    let mut runs = Vec::new();
    for dim in ["2d", "3d"] {
        let (strong, weak) = (format!("strong_{dim}"), format!("weak_{dim}_half"));
        runs.push(run_one(opts, &strong, 0, 1)?);
        runs.push(run_one(opts, &strong, 0, 2)?);
        runs.push(run_one(opts, &strong, 1, 1)?);
        runs.push(run_one(opts, &strong, 2, 1)?);
        runs.push(run_one(opts, &weak, 1, 1)?);
    }
    let s3 = find(&runs, "strong_3d", 0, 1);
    let t_cell_3d = s3.step_time / s3.cells as f64;
    // 1024³ on 1,000 ranks (10 per axis), the scene's scheme (the paper's: ab2, compressible).
    let scene3 = load_scene(&opts.scenes_dir.join("strong_3d.json"))?;
    let valid3 = scene3
        .validate::<3>(&mpfv_solver::NoFields)
        .at("strong_3d.json")?;
    let h = halo_depth(&valid3);
    let (vc, vm) = (stage_values(3, &valid3.scheme), marker_values(3));
    let exchanges = exchanges_per_step(valid3.scheme.time_integrator);
    let m3 = (valid3.markers_per_cell as f64).powi(3);
    // The exchange as implemented, measured: bytes over rank 0's exchange time in the 3D 2-rank
    // run (packing, copying, unpacking and waiting for the partner included).
    let two = find(&runs, "strong_3d", 2, 1);
    let measured_rate = (two.cell_bytes + two.marker_bytes) / two.comm_time.max(1e-12);
    let estimates: Vec<ModelEstimate> = [10e9, 1e9, measured_rate]
        .iter()
        .map(|&beta| {
            estimate(
                &[1024; 3], &[10; 3], h, exchanges, vc, vm, m3, t_cell_3d, beta,
            )
        })
        .collect();
    let report = MpiBenchReport {
        runs,
        t_cell_3d,
        markers_per_cell_3d: m3,
        estimates,
    };
    let md = markdown(&report, opts, (h, exchanges, vc, vm))?;
    std::fs::create_dir_all(&opts.out_dir).at(&opts.out_dir)?;
    let (jp, mp) = (opts.out_dir.join("mpi.json"), opts.out_dir.join("mpi.md"));
    write_atomic(&jp, to_json(&report).as_bytes()).at(&jp)?;
    write_atomic(&mp, md.as_bytes()).at(&mp)?;
    Ok((report, md))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(scene: &str, ranks: usize, threads: usize, step_time: f64) -> MpiRun {
        MpiRun {
            scene: scene.into(),
            cells: 4096,
            ranks,
            threads,
            steps: 10,
            step_time,
            comm_time: if ranks > 1 { 0.1 * step_time } else { 0.0 },
            cell_bytes: if ranks > 1 { 1.5e5 } else { 0.0 },
            marker_bytes: if ranks > 1 { 2.5e5 } else { 0.0 },
            dims: if ranks > 1 { vec![2, 1] } else { Vec::new() },
            halo: 17,
        }
    }

    /// The report has every section, a row per run, and the ratios the runs give.
    #[test]
    fn markdown_has_every_table() {
        let mut runs = Vec::new();
        for d in ["2d", "3d"] {
            let strong = format!("strong_{d}");
            runs.push(run(&strong, 0, 1, 1.0));
            runs.push(run(&strong, 0, 2, 0.6));
            runs.push(run(&strong, 1, 1, 1.05));
            runs.push(run(&strong, 2, 1, 0.625));
            runs.push(run(&format!("weak_{d}_half"), 1, 1, 0.5));
        }
        let estimates = (0..3)
            .map(|i| ModelEstimate {
                cells: vec![1024; 3],
                dims: vec![10; 3],
                bandwidth: 1e9 * (i + 1) as f64,
                owned_compute: 1.0,
                compute: 1.2,
                bytes: 2e9,
                comm: 0.5 / (i + 1) as f64,
                efficiency: 0.7,
            })
            .collect();
        let report = MpiBenchReport {
            runs,
            t_cell_3d: 1e-6,
            markers_per_cell_3d: 8.0,
            estimates,
        };
        let opts = MpiBenchOptions {
            scenes_dir: concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../verification/scenes/distributed/bench"
            )
            .into(),
            out_dir: std::env::temp_dir(),
            exe: PathBuf::new(),
            progress: false,
        };
        let md = markdown(&report, &opts, (17, 1, 12, 30)).unwrap();
        if std::env::var_os("MPFV_PRINT").is_some() {
            println!("{md}");
        }
        for section in [
            "# Distributed runs",
            "## The model against the measured exchange",
            "## 1024³ on 1,000 ranks",
        ] {
            assert!(md.contains(section), "{section}");
        }
        assert_eq!(md.matches("| strong_2d | 4096 |").count(), 4);
        assert_eq!(md.matches("| weak_3d_half | 4096 |").count(), 1);
        // Strong scaling 1.0 / (2 × 0.625) = 0.80; weak 0.5 / 0.625 = 0.80; threads 1 / 1.2.
        assert!(md.contains("T(1 process, 1 thread) / (2 T(2 ranks)) | 0.80 | 0.80 |"));
        assert!(md.contains("(2 T(2 threads)) | 0.83 | 0.83 |"));
        assert!(md.contains("(this machine's exchange, measured)"));
    }
}
