//! The memory a scene will need, estimated before anything is allocated, against the memory the
//! machine has available: a scene that would not fit is refused at once with the estimate and
//! the fields to change, unless the caller allows it ([`allow_large_memory`]).

use std::sync::atomic::{AtomicBool, Ordering};

use crate::scene::{SceneError, ValidScene};

/// Heap bytes per *padded* cell (the mesh with its [`crate::mesh::GHOST`] layers) by dimension
/// (1D, 2D, 3D): the largest the solver's own accounting (`Simulation::memory`) holds over the
/// scheme options, measured on 24^D blocks with every density handling, both integrators, both
/// stress forces and the B-spline kernel (122, 221 and 361 B, with `stress_force = adjoint`,
/// `marker_kernel = cell_central`), rounded up by about 5%; an upper bound for every option.
/// The quick gate's example-scene check holds every example scene to it.
pub const BYTES_PER_CELL: [f64; 3] = [130.0, 235.0, 380.0];
/// Heap bytes per marker (state and sort scratch; 145, 185 and 241 B measured), rounded up.
pub const BYTES_PER_MARKER: [f64; 3] = [150.0, 190.0, 245.0];
/// Heap bytes per marker of the adjoint force's per-marker stencils, with `stress_force: adjoint`
/// and `marker_kernel: linear` or `quadratic_bspline` (counted on top of [`BYTES_PER_MARKER`]).
pub fn adjoint_stencil_bytes<const D: usize>() -> f64 {
    std::mem::size_of::<crate::marker_update::MarkerStencil<D>>() as f64
}
/// Heap bytes per cell of the fixed-velocity regions' cell list, counted for every cell when a
/// scene has a region (an upper bound).
pub const BYTES_PER_REGION_CELL: f64 = 8.0;
/// What does not scale with cells or markers (removal flags, transfer offsets), rounded up.
pub const FIXED_BYTES: f64 = 4096.0;

static ALLOW: AtomicBool = AtomicBool::new(false);

/// Lets scenes through whose estimate exceeds the available memory (the run may then fail when
/// an allocation does).
pub fn allow_large_memory(yes: bool) {
    ALLOW.store(yes, Ordering::Relaxed);
}

/// A scene's estimated heap bytes by what drives them.
#[derive(Clone, Copy, Debug)]
pub struct MemoryParts {
    /// Padded cells × bytes per cell (driven by `domain.cells`).
    pub cells: f64,
    /// Markers × bytes per marker (driven by `markers_per_cell` and the bodies' sizes).
    pub markers: f64,
    /// The diagnostics history (driven by `end_time / output.interval`).
    pub history: f64,
    /// The regions' cell list and what does not scale.
    pub other: f64,
    /// Interior cells.
    pub n_cells: f64,
    /// Markers (from the bodies' bounding boxes).
    pub n_markers: f64,
}

impl MemoryParts {
    /// Total bytes.
    pub fn total(&self) -> f64 {
        self.cells + self.markers + self.history + self.other
    }
}

/// Estimated heap bytes of a simulation of `scene`, an upper bound: padded cells × bytes per
/// cell + markers × bytes per marker (markers counted from the bodies' bounding boxes), the
/// regions' cell list, and the diagnostics history (one entry per output, with a vector's
/// doubling).
pub fn estimate_parts<const D: usize>(scene: &ValidScene<D>) -> MemoryParts {
    let cells: f64 = scene.cells.iter().map(|&n| n as f64).product();
    let padded: f64 = scene
        .cells
        .iter()
        .map(|&n| (n + 2 * crate::mesh::GHOST) as f64)
        .product();
    let h = scene.cell_size();
    let cell_volume: f64 = (0..D).map(|d| h[d]).product();
    let per_cell = (scene.markers_per_cell as f64).powi(D as i32);
    let marker_cells: f64 = scene
        .bodies
        .iter()
        .map(|b| {
            let (lo, hi) = b.shape.bounds();
            (0..D).map(|d| (hi[d] - lo[d]).max(0.0)).product::<f64>() / cell_volume
        })
        .sum::<f64>()
        .min(cells);
    let markers = marker_cells * per_cell;
    let regions = if scene.regions.is_empty() {
        0.0
    } else {
        cells * BYTES_PER_REGION_CELL
    };
    let outputs = (scene.end_time / scene.output_interval).ceil() + 2.0;
    let history = 2.0
        * outputs
        * (std::mem::size_of::<crate::Diagnostics>() + D * std::mem::size_of::<f64>()) as f64;
    let scheme = &scene.scheme;
    let stencils = if scheme.stress_force.traits().transposes_kernels
        && scheme.marker_kernel != crate::scene::MarkerKernel::CellCentral
    {
        adjoint_stencil_bytes::<D>()
    } else {
        0.0
    };
    MemoryParts {
        cells: padded * BYTES_PER_CELL[D - 1],
        markers: markers * (BYTES_PER_MARKER[D - 1] + stencils),
        history,
        other: regions + FIXED_BYTES,
        n_cells: cells,
        n_markers: markers,
    }
}

/// [`estimate_parts`] as (total bytes, interior cells, markers).
pub fn estimate<const D: usize>(scene: &ValidScene<D>) -> (f64, f64, f64) {
    let p = estimate_parts(scene);
    (p.total(), p.n_cells, p.n_markers)
}

/// Available memory (bytes): Linux's `MemAvailable`; None where it cannot be read.
pub fn available() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// Refuses a scene whose estimate exceeds the available memory (unless allowed), naming the
/// field behind the largest part and listing every part with its fields.
pub fn check<const D: usize>(scene: &ValidScene<D>) -> Result<(), SceneError> {
    if ALLOW.load(Ordering::Relaxed) {
        return Ok(());
    }
    let Some(free) = available() else {
        return Ok(());
    };
    refuse_over(scene, free)
}

/// The refusal of [`check`] against `free` bytes.
pub fn refuse_over<const D: usize>(scene: &ValidScene<D>, free: f64) -> Result<(), SceneError> {
    let p = estimate_parts(scene);
    let bytes = p.total();
    if bytes <= free {
        return Ok(());
    }
    let size = |b: f64| {
        if b >= (1u64 << 30) as f64 {
            format!("{:.2} GiB", b / (1u64 << 30) as f64)
        } else {
            format!("{:.2} MiB", b / (1u64 << 20) as f64)
        }
    };
    let parts = [
        ("domain.cells", p.cells),
        ("markers_per_cell", p.markers),
        ("output.interval", p.history),
    ];
    let path = parts
        .iter()
        .fold(parts[0], |m, &x| if x.1 > m.1 { x } else { m })
        .0;
    Err(SceneError::new(
        path,
        format!(
            "the scene needs about {}, more than the {} available: {:.3e} cells {} (domain.cells), \
             about {:.3e} markers {} (markers_per_cell and the bodies' sizes), {:.3e} output records {} \
             (end_time / output.interval); reduce the largest, or allow it anyway (--allow-large-memory)",
            size(bytes),
            size(free),
            p.n_cells,
            size(p.cells),
            p.n_markers,
            size(p.markers),
            (scene.end_time / scene.output_interval).ceil() + 1.0,
            size(p.history),
        ),
    ))
}
