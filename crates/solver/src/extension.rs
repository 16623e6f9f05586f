//! Void handling (DESIGN.md §3): velocity extended from the solid into a band of two cells, so
//! that markers near a free surface see the solid's velocity; cells beyond the band get zero.
//!
//! Cells are `SOLID` (φ ≥ void fraction: velocity from the momentum update), `EXTEND` (thin
//! cells with 0 < φ < void fraction, and every cell within two face layers of a cell with φ > 0),
//! or `VOID`. The two band layers are counted from the cells that hold any solid (φ > 0), not
//! from the `SOLID` ones: a marker always lies in a cell with φ > 0, and the central velocity
//! gradient its interpolation stencil reads must not see the zero velocity beyond the band (it
//! did, and a translating body in void picked up spurious strain at its leading edge).
//!
//! Extension (our choice, the paper is silent): layer by layer outward from the `SOLID` cells,
//! each `EXTEND` cell takes the mean velocity of its face neighbours set in earlier layers: a
//! Jacobi sweep that does not depend on the order cells are visited in.

use rayon::prelude::*;

use crate::mesh::{Mesh, Vector};

/// A cell with φ below the threshold beyond the band.
pub const VOID: u8 = 0;
/// A cell with φ ≥ the void fraction.
pub const SOLID: u8 = 1;
/// A thin or band cell whose velocity is extended from the solid.
pub const EXTEND: u8 = 2;
/// Marks cells with φ > 0 during classification (internal).
pub const OCCUPIED: u8 = 3;

/// Band depth in face layers beyond the cells that hold solid.
pub const BAND_LAYERS: usize = 2;

/// Turns a status array of `SOLID` / `OCCUPIED` (0 < φ < threshold) / `VOID` into `SOLID` /
/// `EXTEND` / `VOID` (in place on the padded array; ghosts are read as they are).
pub fn classify_band<const D: usize>(mesh: &Mesh<D>, status: &mut [u8], scratch: &mut Vec<u8>) {
    for &p in &mesh.interior {
        if status[p] == OCCUPIED {
            status[p] = EXTEND;
        }
    }
    // `holds solid` = SOLID or EXTEND at this point; grow the band from those.
    for _ in 0..BAND_LAYERS {
        scratch.clear();
        scratch.extend_from_slice(status);
        let snapshot = &*scratch;
        let updates: Vec<usize> = mesh
            .interior
            .par_iter()
            .filter(|&&p| {
                snapshot[p] == VOID
                    && (0..D).any(|a| {
                        let s = mesh.stride[a];
                        snapshot[p - s] != VOID || snapshot[p + s] != VOID
                    })
            })
            .copied()
            .collect();
        for p in updates {
            status[p] = EXTEND;
        }
    }
}

/// Extends the velocity into the `EXTEND` cells layer by layer from the `SOLID` ones; `EXTEND`
/// cells no layer reaches, and `VOID` cells, get zero velocity.
pub fn extend_velocity<const D: usize>(
    mesh: &Mesh<D>,
    status: &[u8],
    v: &mut [Vector<D>],
    set: &mut Vec<bool>,
) {
    extend_field(mesh, status, v, set, Vector::<D>::zeros());
}

/// Layered constant extension of any cell field from the `SOLID` cells into the `EXTEND` cells
/// (mean of the face neighbours set in earlier layers); unreached cells get `zero`.
pub fn extend_field<const D: usize, T>(
    mesh: &Mesh<D>,
    status: &[u8],
    f: &mut [T],
    set: &mut Vec<bool>,
    zero: T,
) where
    T: Copy + Send + Sync + std::ops::Add<Output = T> + std::ops::Mul<f64, Output = T>,
{
    set.clear();
    set.extend(status.iter().map(|&s| s == SOLID));
    loop {
        let (fs, ss): (&[T], &[bool]) = (f, set);
        let values: Vec<(usize, T)> = mesh
            .interior
            .par_iter()
            .filter(|&&p| status[p] == EXTEND && !ss[p])
            .filter_map(|&p| {
                let mut sum = zero;
                let mut count = 0.0;
                for a in 0..D {
                    let s = mesh.stride[a];
                    for q in [p - s, p + s] {
                        if ss[q] {
                            sum = sum + fs[q];
                            count += 1.0;
                        }
                    }
                }
                (count > 0.0).then(|| (p, sum * (1.0 / count)))
            })
            .collect();
        if values.is_empty() {
            break;
        }
        for (p, val) in values {
            f[p] = val;
            set[p] = true;
        }
    }
    for &p in &mesh.interior {
        if !set[p] {
            f[p] = zero;
        }
    }
}
