//! The memory a scene will need, estimated before anything is allocated, against the memory the
//! machine has available: a scene that would not fit is refused at once with the estimate and
//! the fields to change, unless the caller allows it ([`allow_large_memory`]).

use std::sync::atomic::{AtomicBool, Ordering};

use crate::scene::{SceneError, ValidScene};

/// Heap bytes per cell and per marker by dimension (1D, 2D, 3D), from the solver's own
/// accounting (`Simulation::memory_bytes`, `cargo xtask bench`: 2D 180–196 B/cell and 185
/// B/marker, 3D 326–404 B/cell and 241 B/marker), rounded up; 1D from the same arrays at D = 1.
pub const BYTES_PER_CELL: [f64; 3] = [120.0, 200.0, 410.0];
/// See [`BYTES_PER_CELL`].
pub const BYTES_PER_MARKER: [f64; 3] = [150.0, 190.0, 245.0];

static ALLOW: AtomicBool = AtomicBool::new(false);

/// Lets scenes through whose estimate exceeds the available memory (the run may then fail when
/// an allocation does).
pub fn allow_large_memory(yes: bool) {
    ALLOW.store(yes, Ordering::Relaxed);
}

/// Estimated heap bytes of a simulation of `scene`: cells × bytes per cell + markers × bytes per
/// marker, with the markers counted from the bodies' bounding boxes (an upper bound).
pub fn estimate<const D: usize>(scene: &ValidScene<D>) -> (f64, f64, f64) {
    let cells: f64 = scene.cells.iter().map(|&n| n as f64).product();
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
    let bytes = cells * BYTES_PER_CELL[D - 1] + markers * BYTES_PER_MARKER[D - 1];
    (bytes, cells, markers)
}

/// Available memory (bytes): Linux's `MemAvailable`; None where it cannot be read.
pub fn available() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// Refuses a scene whose estimate exceeds the available memory (unless allowed).
pub fn check<const D: usize>(scene: &ValidScene<D>) -> Result<(), SceneError> {
    if ALLOW.load(Ordering::Relaxed) {
        return Ok(());
    }
    let (bytes, cells, markers) = estimate(scene);
    let Some(free) = available() else {
        return Ok(());
    };
    if bytes <= free {
        return Ok(());
    }
    Err(SceneError::new(
        "domain.cells",
        format!(
            "{cells:.3e} cells and about {markers:.3e} markers need about {:.1} GiB, more than the {:.1} GiB available; use fewer cells (domain.cells), fewer markers (markers_per_cell) or smaller bodies, or allow it anyway (--allow-large-memory)",
            bytes / (1u64 << 30) as f64,
            free / (1u64 << 30) as f64
        ),
    ))
}
