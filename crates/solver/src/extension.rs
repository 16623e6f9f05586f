//! Void handling (docs/design.md §3): velocity extended from the solid into a band of two cells, so
//! that markers near a free surface see the solid's velocity; cells beyond the band get zero.
//!
//! Cells are `Solid` (φ ≥ void fraction: velocity from the momentum update), `Extend` (thin
//! cells with 0 < φ < void fraction, and every cell within two face layers of a cell with φ > 0),
//! or `Void`. The two band layers are counted from the cells that hold any solid (φ > 0), not
//! from the `Solid` ones: a marker always lies in a cell with φ > 0, and the central velocity
//! gradient its interpolation stencil reads must not see the zero velocity beyond the band, or a
//! translating body in void is strained at its leading edge (docs/decisions.md). The B-spline
//! kernel read at the midpoint of a marker's path (`verlet`) needs a third layer
//! ([`band_layers`]).
//!
//! Extension (our choice, the paper is silent): layer by layer outward from the `Solid` cells,
//! each `Extend` cell takes the mean velocity of its face neighbours set in earlier layers: a
//! Jacobi sweep that does not depend on the order cells are visited in.

use rayon::prelude::*;

use crate::active::ActiveCells;
use crate::boundary::PeriodicGhosts;
use crate::mesh::{Mesh, Vector, GHOST};

/// What a cell is for the velocity update and the void band.
#[repr(u8)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CellStatus {
    /// φ below the threshold and beyond the band: zero velocity, no stress.
    #[default]
    Void = 0,
    /// φ ≥ the void fraction: velocity from the momentum update.
    Solid = 1,
    /// A thin or band cell whose velocity is extended from the solid.
    Extend = 2,
    /// A cell with 0 < φ < the void fraction, during classification only.
    Occupied = 3,
}

impl CellStatus {
    /// The status as a wire value (the distributed exchange sends cells as `f64`s).
    pub fn to_wire(self) -> f64 {
        f64::from(self as u8)
    }

    /// The status from its wire value; anything but 1, 2 or 3 reads as `Void`.
    pub fn from_wire(x: f64) -> Self {
        match x as u8 {
            1 => CellStatus::Solid,
            2 => CellStatus::Extend,
            3 => CellStatus::Occupied,
            _ => CellStatus::Void,
        }
    }
}

/// Band depth in face layers beyond the cells that hold solid.
pub const BAND_LAYERS: usize = 2;

/// The band depth a scheme needs: [`BAND_LAYERS`], and one layer more when the quadratic
/// B-spline kernel is read at the midpoint of a marker's path (`verlet`). A marker's own 3^D
/// stencil reaches the corner cells of its cell, a face distance of D; the midpoint can lie in
/// the next cell, whose stencil reaches one face step further. In 2D two layers still cover that
/// corner; in 3D a ball moving along (2, 1, 1.5) m/s read a `Void` corner cell with a weight of
/// about 1e-8 and was strained by 1e-7 (`tests/second_order.rs`,
/// `verlet_keeps_a_ball_in_free_flight_unstrained_in_3d`). The extra layer only adds cells that
/// nothing else reads, so every other result keeps its bits.
pub fn band_layers(bspline_at_midpoint: bool) -> usize {
    BAND_LAYERS + usize::from(bspline_at_midpoint)
}

/// The band depth of a scheme's options ([`band_layers`]).
pub fn scheme_band_layers(scheme: &crate::scene::SchemeOptions) -> usize {
    band_layers(
        scheme.marker_kernel == crate::scene::MarkerKernel::QuadraticBspline
            && scheme.time_integrator.traits().midpoint_path,
    )
}

/// Turns a status array of `Solid` / `Occupied` (0 < φ < threshold) / `Void` into `Solid` /
/// `Extend` / `Void` (in place on the padded array; ghosts are read as they are), in the
/// `active` cells (the others are `Void` and stay so), with `layers` band layers
/// ([`band_layers`]). Row by row in parallel; it allocates
/// nothing once `scratch` has grown.
pub fn classify_band<const D: usize>(
    mesh: &Mesh<D>,
    active: &ActiveCells,
    periodic: &PeriodicGhosts,
    layers: usize,
    status: &mut [CellStatus],
    scratch: &mut Vec<CellStatus>,
) {
    let (n0, np0) = (mesh.n[0], mesh.n_pad[0]);
    status.par_chunks_mut(np0).enumerate().for_each(|(r, row)| {
        if let Some(k0) = mesh.interior_row(r) {
            for i in active.cols(k0 / n0, n0) {
                let st = &mut row[GHOST + i];
                if *st == CellStatus::Occupied {
                    *st = CellStatus::Extend;
                }
            }
        }
    });
    // `holds solid` = Solid or Extend at this point; grow the band from those, with the
    // periodic ghosts copied after each layer so that the band continues across their faces.
    periodic.copy(status);
    for _ in 0..layers {
        scratch.clear();
        scratch.extend_from_slice(status);
        let snapshot = &*scratch;
        status.par_chunks_mut(np0).enumerate().for_each(|(r, row)| {
            let Some(k0) = mesh.interior_row(r) else {
                return;
            };
            for i in active.cols(k0 / n0, n0) {
                let q = GHOST + i;
                let p = r * np0 + q;
                if snapshot[p] == CellStatus::Void
                    && (0..D).any(|a| {
                        let s = mesh.stride[a];
                        snapshot[p - s] != CellStatus::Void || snapshot[p + s] != CellStatus::Void
                    })
                {
                    row[q] = CellStatus::Extend;
                }
            }
        });
        periodic.copy(status);
    }
}

/// Scratch of the layered extension: the layer each cell was set in (0 for `Solid`) and the
/// `Extend` cells still to set. Reused from step to step, so the extension allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct ExtensionScratch {
    layer: Vec<u16>,
    pending: Vec<usize>,
    /// Set by the caller when every interior cell is `Solid` (no void, no band): the extension
    /// is then the identity, and [`extend_field`] returns at once.
    pub all_solid: bool,
    /// The cells the simulation's passes visit (every cell by default; see [`ActiveCells`]).
    pub active: ActiveCells,
}

impl ExtensionScratch {
    /// Heap bytes.
    pub fn heap_bytes(&self) -> usize {
        self.layer.capacity() * 2
            + self.pending.capacity() * std::mem::size_of::<usize>()
            + self.active.heap_bytes()
    }
}

const UNSET: u16 = u16::MAX;

/// Extends the velocity into the `Extend` cells layer by layer from the `Solid` ones; `Extend`
/// cells no layer reaches, and `Void` cells, get zero velocity.
pub fn extend_velocity<const D: usize>(
    mesh: &Mesh<D>,
    periodic: &PeriodicGhosts,
    status: &[CellStatus],
    v: &mut [Vector<D>],
    scratch: &mut ExtensionScratch,
) {
    extend_field(mesh, periodic, status, v, scratch, Vector::<D>::zeros());
}

/// Layered constant extension of any cell field from the `Solid` cells into the `Extend` cells
/// (mean of the face neighbours set in earlier layers); unreached cells get `zero`. Layer L
/// reads only cells of layers < L and writes only cells of layer L, so it runs in place, in any
/// order, with the same result (a Jacobi sweep per layer). Serial over the band's cells, which
/// are few (a surface measure). The periodic ghosts take their partners' values and layers
/// before the first layer and after each one: across a periodic face the band is extended from
/// the body beyond it, from this step's values.
pub fn extend_field<const D: usize, T>(
    mesh: &Mesh<D>,
    periodic: &PeriodicGhosts,
    status: &[CellStatus],
    f: &mut [T],
    scratch: &mut ExtensionScratch,
    zero: T,
) where
    T: Copy + Send + Sync + std::ops::Add<Output = T> + std::ops::Mul<f64, Output = T>,
{
    if scratch.all_solid {
        return;
    }
    let ExtensionScratch {
        layer,
        pending,
        active,
        ..
    } = scratch;
    seed_layers(mesh, status, active, layer, pending);
    periodic.copy(layer);
    periodic.copy(f);
    let mut l: u16 = 1;
    while l < UNSET {
        let mut any = false;
        for &p in pending.iter() {
            if layer[p] != UNSET {
                continue;
            }
            let mut sum = zero;
            let mut count = 0.0;
            for a in 0..D {
                let s = mesh.stride[a];
                for q in [p - s, p + s] {
                    if layer[q] < l {
                        sum = sum + f[q];
                        count += 1.0;
                    }
                }
            }
            if count > 0.0 {
                f[p] = sum * (1.0 / count);
                layer[p] = l;
                any = true;
            }
        }
        if !any {
            break;
        }
        periodic.copy(layer);
        periodic.copy(f);
        l += 1;
    }
    zero_unreached(mesh, active, layer, f, zero);
}

/// The extension's start: layer 0 for the `Solid` cells, `UNSET` for the others (ghosts and
/// active cells; an inactive cell is `Void` and keeps its `UNSET`), and the `Extend` cells to
/// set, row by row.
fn seed_layers<const D: usize>(
    mesh: &Mesh<D>,
    status: &[CellStatus],
    active: &ActiveCells,
    layer: &mut Vec<u16>,
    pending: &mut Vec<usize>,
) {
    let (n0, np0) = (mesh.n[0], mesh.n_pad[0]);
    layer.resize(status.len(), UNSET);
    layer
        .par_chunks_mut(np0)
        .zip(status.par_chunks(np0))
        .enumerate()
        .for_each(|(r, (l, s))| {
            let cols = match mesh.interior_row(r) {
                Some(k0) => {
                    let c = active.cols(k0 / n0, n0);
                    [0..GHOST, GHOST + c.start..GHOST + c.end, GHOST + n0..np0]
                }
                None => [0..np0, 0..0, 0..0],
            };
            for q in cols.into_iter().flatten() {
                l[q] = if s[q] == CellStatus::Solid { 0 } else { UNSET };
            }
        });
    pending.clear();
    for (r, p0) in (0..mesh.num_cells() / n0).map(|r| (r, mesh.padded(r * n0))) {
        pending.extend(
            active
                .cols(r, n0)
                .map(|i| p0 + i)
                .filter(|&p| status[p] == CellStatus::Extend),
        );
    }
}

/// `zero` in the active cells the layers did not reach.
fn zero_unreached<const D: usize, T: Copy + Send + Sync>(
    mesh: &Mesh<D>,
    active: &ActiveCells,
    layer: &[u16],
    f: &mut [T],
    zero: T,
) {
    let (n0, np0) = (mesh.n[0], mesh.n_pad[0]);
    f.par_chunks_mut(np0).enumerate().for_each(|(r, row)| {
        let Some(k0) = mesh.interior_row(r) else {
            return;
        };
        for i in active.cols(k0 / n0, n0) {
            let q = GHOST + i;
            if layer[r * np0 + q] == UNSET {
                row[q] = zero;
            }
        }
    });
}

/// The directions (stride offsets) along which the band cell `p` has two `Solid` interior cells
/// in a row, `p − o` and `p − 2o`.
fn extrapolation_pairs<const D: usize>(
    mesh: &Mesh<D>,
    status: &[CellStatus],
    is_ghost: &[bool],
    p: usize,
) -> ([(usize, usize); 6], usize) {
    let mut pairs = [(0usize, 0usize); 6];
    let mut n = 0;
    let solid = |q: usize| status[q] == CellStatus::Solid && !is_ghost[q];
    for a in 0..D {
        let s = mesh.stride[a];
        // Both sides: p − s, p − 2s (the solid below) and p + s, p + 2s (above), when inside
        // the padded mesh.
        if p >= 2 * s && solid(p - s) && solid(p - 2 * s) {
            pairs[n] = (p - s, p - 2 * s);
            n += 1;
        }
        if p + 2 * s < status.len() && solid(p + s) && solid(p + 2 * s) {
            pairs[n] = (p + s, p + 2 * s);
            n += 1;
        }
    }
    (pairs, n)
}

/// The band cells [`extrapolate_band`] replaces, with their direction pairs, in mesh order.
fn extrapolated_cells<'a, const D: usize>(
    mesh: &'a Mesh<D>,
    status: &'a [CellStatus],
    is_ghost: &'a [bool],
) -> impl Iterator<Item = (usize, [(usize, usize); 6], usize)> + 'a {
    mesh.interior_cells()
        .filter(|&p| status[p] == CellStatus::Extend)
        .map(|p| {
            let (pairs, n) = extrapolation_pairs(mesh, status, is_ghost, p);
            (p, pairs, n)
        })
        .filter(|e| e.2 > 0)
}

/// For the marker kernels (`marker_kernel: linear` or `quadratic_bspline`): every `Extend` cell
/// with two `Solid` cells in a row along an axis takes the mean over such directions of the
/// linear extrapolation `2 v(p − o) − v(p − 2o)` instead of the constant extension in `v`; the
/// others keep `v`. A marker near a free surface then reads the solid's normal gradient across
/// it (the constant extension has none, so in bending it adds a shear at the outer fibres). `out` is the field the kernels read (its ghosts are filled by the caller).
pub fn extrapolate_band<const D: usize>(
    mesh: &Mesh<D>,
    status: &[CellStatus],
    is_ghost: &[bool],
    v: &[Vector<D>],
    out: &mut Vec<Vector<D>>,
) {
    out.clear();
    out.extend_from_slice(v);
    for (p, pairs, n) in extrapolated_cells(mesh, status, is_ghost) {
        let mut acc = Vector::<D>::zeros();
        for &(q1, q2) in &pairs[..n] {
            acc += v[q1] * 2.0 - v[q2];
        }
        out[p] = acc / n as f64;
    }
}

/// Transpose of [`extrapolate_band`]'s replaced cells: each one's `f` goes back to the solid
/// cells it extrapolated from (`2/n` and `−1/n` per direction) and is cleared; the cells it kept
/// are left for the transpose of the constant extension.
pub fn extrapolate_band_transpose<const D: usize>(
    mesh: &Mesh<D>,
    status: &[CellStatus],
    is_ghost: &[bool],
    f: &mut [Vector<D>],
) {
    for (p, pairs, n) in extrapolated_cells(mesh, status, is_ghost) {
        let g = f[p] / n as f64;
        f[p] = Vector::<D>::zeros();
        for &(q1, q2) in &pairs[..n] {
            f[q1] += g * 2.0;
            f[q2] -= g;
        }
    }
}
