//! The communication model (the module documentation of `mpi/mod.rs`): bytes per rank and step,
//! and the efficiency it gives a block of cells on a grid of ranks.

use super::ModelEstimate;

/// Latency per message (s) in the model.
pub(super) const LATENCY: f64 = 2e-6;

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
