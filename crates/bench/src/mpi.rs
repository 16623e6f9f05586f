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

use mpfv_verify::error::At;
use mpfv_verify::Error;
use std::path::PathBuf;
use std::process::Command;

use mpfv_solver::distributed::{
    cell_values, exchanges_per_step, halo_depth, marker_values, stage_values,
};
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

/// Latency per message (s) in the model.
const LATENCY: f64 = 2e-6;

/// Bytes per rank per step the exchanges send for a block of `owned` cells per axis on a grid
/// of `dims` ranks (every axis with more than one rank has neighbours on both sides: the interior
/// of a large grid), with halo `h`, `vc` values per halo cell over the step, `vm` per marker and
/// `markers` per cell (sent once per step).
pub fn exchange_bytes(
    owned: &[f64],
    dims: &[usize],
    h: usize,
    vc: usize,
    vm: usize,
    markers: f64,
) -> f64 {
    let h = h as f64;
    let local: Vec<f64> = owned
        .iter()
        .zip(dims)
        .map(|(&n, &k)| if k > 1 { n + 2.0 * h } else { n })
        .collect();
    let mut cells = 0.0;
    for a in 0..owned.len() {
        if dims[a] == 1 {
            continue;
        }
        let face: f64 = (0..owned.len())
            .filter(|&b| b != a)
            .map(|b| local[b])
            .product();
        cells += 2.0 * h * face;
    }
    cells * 8.0 * (vc as f64 + markers * vm as f64)
}

/// The model for `cells` per axis on `dims` ranks per axis at bandwidth `beta` (bytes/s), with
/// `exchanges` per step.
#[allow(clippy::too_many_arguments)]
pub fn estimate(
    cells: &[usize],
    dims: &[usize],
    h: usize,
    exchanges: usize,
    vc: usize,
    vm: usize,
    markers: f64,
    t_cell: f64,
    beta: f64,
) -> ModelEstimate {
    let owned: Vec<f64> = cells
        .iter()
        .zip(dims)
        .map(|(&n, &k)| n as f64 / k as f64)
        .collect();
    let with_halo: f64 = owned
        .iter()
        .zip(dims)
        .map(|(&n, &k)| if k > 1 { n + 2.0 * h as f64 } else { n })
        .product();
    let owned_cells: f64 = owned.iter().product();
    let bytes = exchange_bytes(&owned, dims, h, vc, vm, markers);
    let messages = 2 * exchanges * dims.iter().filter(|&&k| k > 1).count();
    let comm = messages as f64 * LATENCY + bytes / beta;
    let (owned_compute, compute) = (t_cell * owned_cells, t_cell * with_halo);
    ModelEstimate {
        cells: cells.to_vec(),
        dims: dims.to_vec(),
        bandwidth: beta,
        owned_compute,
        compute,
        bytes,
        comm,
        efficiency: owned_compute / (compute + comm),
    }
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

/// The report: the scaling tables, the model checked against the 2-rank runs' bytes, and the
/// 1024³ estimate.
fn markdown(
    r: &MpiBenchReport,
    opts: &MpiBenchOptions,
    model3: (usize, usize, usize, usize),
) -> Result<String, Error> {
    let mut s = String::new();
    s += "# Distributed runs: scaling on this machine and the communication model\n\n";
    s += "Written by `target/release/xtask bench-mpi` (built with `--features mpi`; see \
          `crates/bench/src/mpi.rs`). 2 cores: the 2-rank runs use one solver thread \
          per rank.\n\n";
    s += &runs_table(r);
    s += &efficiency_table(r);
    s += &model_table(r, opts)?;
    s += &estimate_section(r, model3);
    Ok(s)
}

/// Every run: step time, exchange time and bytes.
fn runs_table(r: &MpiBenchReport) -> String {
    let mut s = String::new();
    s += "| scene | cells | processes × threads | grid | ms/step | exchange ms/step (rank 0) | \
          sent per step, rank 0 (cells + markers) |\n|---|---:|---|---|---:|---:|---:|\n";
    for x in &r.runs {
        let procs = if x.ranks == 0 {
            format!("1 process × {}", x.threads)
        } else {
            format!("{} rank(s) × {}", x.ranks, x.threads)
        };
        s += &format!(
            "| {} | {} | {procs} | {} | {:.1} | {} | {} |\n",
            x.scene,
            x.cells,
            if x.dims.is_empty() {
                "–".into()
            } else {
                format!("{:?}", x.dims)
            },
            1e3 * x.step_time,
            if x.ranks == 0 {
                "–".into()
            } else {
                format!("{:.2}", 1e3 * x.comm_time)
            },
            if x.ranks == 0 {
                "–".into()
            } else {
                format!("{:.2} + {:.2} MB", x.cell_bytes / 1e6, x.marker_bytes / 1e6)
            }
        );
    }
    s
}

/// Strong and weak scaling, threads for comparison, the driver's overhead and the exchange's
/// share, in 2D and 3D.
fn efficiency_table(r: &MpiBenchReport) -> String {
    let mut s = String::new();
    let find = |scene: &str, ranks: usize, threads: usize| find(&r.runs, scene, ranks, threads);
    s += "\n| | 2D | 3D |\n|---|---:|---:|\n";
    let eff = |dim: &str| {
        let (one, two) = (
            find(&format!("strong_{dim}"), 0, 1),
            find(&format!("strong_{dim}"), 2, 1),
        );
        let threads = find(&format!("strong_{dim}"), 0, 2);
        let mpi1 = find(&format!("strong_{dim}"), 1, 1);
        let weak1 = find(&format!("weak_{dim}_half"), 1, 1);
        (
            one.step_time / (2.0 * two.step_time),
            weak1.step_time / two.step_time,
            one.step_time / (2.0 * threads.step_time),
            mpi1.step_time / one.step_time,
            two.comm_time / two.step_time,
        )
    };
    let (e2, e3) = (eff("2d"), eff("3d"));
    let rows: [(&str, f64, f64, bool); 5] = [
        (
            "strong scaling, 2 ranks: T(1 process, 1 thread) / (2 T(2 ranks))",
            e2.0,
            e3.0,
            false,
        ),
        (
            "weak scaling, 2 ranks: T(half, 1 rank) / T(whole, 2 ranks)",
            e2.1,
            e3.1,
            false,
        ),
        (
            "for comparison, 2 threads in one process: T(1 thread) / (2 T(2 threads))",
            e2.2,
            e3.2,
            false,
        ),
        (
            "the distributed driver on 1 rank against the plain run",
            e2.3,
            e3.3,
            false,
        ),
        (
            "share of a 2-rank step in the exchange and reductions (rank 0)",
            e2.4,
            e3.4,
            true,
        ),
    ];
    for (label, x2, x3, percent) in rows {
        s += &if percent {
            format!("| {label} | {:.0}% | {:.0}% |\n", 100.0 * x2, 100.0 * x3)
        } else {
            format!("| {label} | {x2:.2} | {x3:.2} |\n")
        };
    }
    s
}

/// The model against the measured bytes: the bench block's slab at the cut holds solid over
/// 0.8 of each other axis.
fn model_table(r: &MpiBenchReport, opts: &MpiBenchOptions) -> Result<String, Error> {
    let mut s = String::new();
    let find = |scene: &str, ranks: usize, threads: usize| find(&r.runs, scene, ranks, threads);
    s += "\n## The model against the measured exchange\n\n";
    s += "Per step, rank 0 of the 2-rank runs sends one halo slab per exchange (it has one \
          neighbour): `H Π_{b≠a} n_b` cells, `8 v_c` bytes each over the step, and the markers \
          in them once, `m^D` per solid cell, the bench block covering 0.8 of each other axis at \
          the cut; the first exchange (every cell's whole state, `v_0` values, and the markers) \
          spread over the run's steps.\n\n\
          | scene | H | exchanges per step | v_c | v_0 | v_m | cells predicted | measured | \
          markers predicted | measured |\n\
          |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (dim, d) in [("2d", 2usize), ("3d", 3)] {
        let scene = load_scene(&opts.scenes_dir.join(format!("strong_{dim}.json")))?;
        let two = find(&format!("strong_{dim}"), 2, 1);
        let cut = two.dims.iter().position(|&k| k > 1).unwrap_or(0);
        let (cells_per_axis, scheme) = shape(&scene)?;
        let (vc, v0, vm, mpc) = (
            stage_values(d, &scheme),
            cell_values(d, &scheme),
            marker_values(d),
            scene.markers_per_cell,
        );
        let first = 1.0 / two.steps as f64;
        let face: usize = (0..d)
            .filter(|&b| b != cut)
            .map(|b| cells_per_axis[b])
            .product();
        let cells = (two.halo * face) as f64;
        let markers = cells * (mpc as f64).powi(d as i32) * 0.8_f64.powi(d as i32 - 1);
        s += &format!(
            "| strong_{dim} | {} | {} | {vc} | {v0} | {vm} | {:.3} MB | {:.3} MB | {:.3} MB | \
             {:.3} MB |\n",
            two.halo,
            exchanges_per_step(scheme.time_integrator),
            cells * 8.0 * (vc as f64 + first * v0 as f64) / 1e6,
            two.cell_bytes / 1e6,
            markers * 8.0 * vm as f64 * (1.0 + first) / 1e6,
            two.marker_bytes / 1e6
        );
    }
    Ok(s)
}

/// The 1024³ estimate on 1,000 ranks at three bandwidths.
fn estimate_section(r: &MpiBenchReport, model3: (usize, usize, usize, usize)) -> String {
    let (h3, e3, vc3, vm3) = model3;
    let mut s = String::new();
    s += &format!(
        "\n## 1024³ on 1,000 ranks\n\nA 10 × 10 × 10 grid of 102.4³-cell blocks, filled with \
         solid ({:.0} markers per cell), the paper's scheme (`ab2`, compressible): halo H = {h3}, \
         {e3} exchanges per step, v_c = {vc3} over the step, v_m = {vm3}; t_cell = {:.2} µs per \
         cell-step (the 64³ block on one thread here, markers included); {:.0} µs latency per \
         message, {} messages per step.\n\n\
         | bandwidth per rank | compute, owned block | compute with halo | sent per step | \
         communication | efficiency |\n|---:|---:|---:|---:|---:|---:|\n",
        r.markers_per_cell_3d,
        1e6 * r.t_cell_3d,
        1e6 * LATENCY,
        6 * e3
    );
    for (i, e) in r.estimates.iter().enumerate() {
        s += &format!(
            "| {:.2} GB/s{} | {:.2} s | {:.2} s | {:.2} GB | {:.2} s | {:.0}% |\n",
            e.bandwidth / 1e9,
            if i == 2 {
                " (this machine's exchange, measured)"
            } else {
                ""
            },
            e.owned_compute,
            e.compute,
            e.bytes / 1e9,
            e.comm,
            100.0 * e.efficiency
        );
    }
    s
}

/// The run of `scene` on `ranks` ranks (0: one process) with `threads` threads.
fn find<'a>(runs: &'a [MpiRun], scene: &str, ranks: usize, threads: usize) -> &'a MpiRun {
    runs.iter()
        .find(|r| r.scene == scene && r.ranks == ranks && r.threads == threads)
        .expect("every configuration was measured")
}

/// A 2D or 3D scene's cells per axis and scheme.
fn shape(
    scene: &mpfv_solver::Scene,
) -> Result<(Vec<usize>, mpfv_solver::scene::SchemeOptions), Error> {
    match scene.dimension {
        2 => scene
            .validate::<2>(&mpfv_solver::NoFields)
            .map(|v| (v.cells.to_vec(), v.scheme)),
        _ => scene
            .validate::<3>(&mpfv_solver::NoFields)
            .map(|v| (v.cells.to_vec(), v.scheme)),
    }
    .map_err(Error::from)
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
