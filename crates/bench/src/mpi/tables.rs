//! The `bench-mpi` report in Markdown: the runs, the scaling efficiencies, the model against the
//! measured bytes and the 1024³ estimate.

use mpfv_solver::distributed::{cell_values, exchanges_per_step, marker_values, stage_values};
use mpfv_verify::run::load_scene;
use mpfv_verify::Error;

use super::model::LATENCY;
use super::{MpiBenchOptions, MpiBenchReport, MpiRun};

/// The report: the scaling tables, the model checked against the 2-rank runs' bytes, and the
/// 1024³ estimate.
pub(super) fn markdown(
    r: &MpiBenchReport,
    opts: &MpiBenchOptions,
    model3: (usize, usize, usize, usize),
) -> Result<String, Error> {
    let mut s = String::new();
    s += "# Distributed runs: scaling on this machine and the communication model\n\n";
    s += "Written by `target/release/xtask bench-mpi` (built with `--features mpi`; see \
          `crates/bench/src/mpi/mod.rs`). 2 cores: the 2-rank runs use one solver thread \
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
pub(super) fn find<'a>(
    runs: &'a [MpiRun],
    scene: &str,
    ranks: usize,
    threads: usize,
) -> &'a MpiRun {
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
