//! Step 2b, option `stress_force: adjoint` (our addition, not the paper's): the mesh force is the
//! exact adjoint of the strain rate the markers see, so the stress power the markers absorb is
//! the power the mesh forces release and the semi-discrete energy is conserved by construction.
//!
//! The markers' velocity gradient is `L_p = I(E(G v))`: `G` the cell gradient of
//! `marker_update::velocity_gradient` (central, one-sided at a free surface, central in the
//! ghost layers), `E` the layered extension into the band, `I` the multilinear interpolation.
//! With the stress power `P = Σ_p V_p σ_p : L_p`, the force on a cell is `f_c = −∂P/∂v_c`:
//!
//! 1. `S_q = Σ_p N_q(x_p) V_p σ_p` (the transpose of `I`; `N_q` the multilinear hat);
//! 2. the transpose of `E`: each band cell hands its `S` back, in equal parts, to the cells it
//!    averaged, last layer first (a periodic ghost's share going on to its partner);
//! 3. the transpose of `G`: for each gradient stencil `L_q[:, j] = (v_b − v_a) s`,
//!    `f_b −= S_q[:, j] s`, `f_a += S_q[:, j] s`;
//! 4. the transpose of the ghost fill: a ghost's force goes to the cell it mirrors (with the
//!    mirror's signs) or wraps; prescribed ghosts do not depend on the interior and drop it.
//!
//! In the interior this is the central divergence of the hat-transferred stress `S/V_c`; the
//! paper's scheme (the default `divergence`) takes the central divergence of the IDW stress.
//! Steps 2–4 are serial scatters in a fixed order (deterministic for any thread count).

use rayon::prelude::*;

use super::{CellInputs, MarkerInputs, StressForceKind};
use crate::flux::PaddedField;

use crate::boundary::{PeriodicGhosts, RegionCells};
use crate::extension::CellStatus;
use crate::marker_update::{
    stencil_node_gradient, MarkerKernelKind, MarkerStencil, WithMarkerKernel,
};
use crate::markers::Markers;
use crate::mesh::{Mesh, Tensor, Vector, GHOST};
use crate::scene::{MarkerKernel, SchemeOptions, ValidShape};

/// The adjoint force: the transpose of the markers' strain rate, formed by a pass over the
/// markers before the residual.
pub struct Adjoint;

impl StressForceKind for Adjoint {
    const READS_CELL_STRESS: bool = false;
    const MARKER_PASS: bool = true;
    const TRANSPOSES_KERNELS: bool = true;

    fn prepare<const D: usize>(
        i: &MarkerInputs<'_, D>,
        scratch: &mut AdjointScratch<D>,
        force: &mut Vec<Vector<D>>,
    ) {
        force.resize(i.mesh.len_pad, Vector::<D>::zeros());
        adjoint_force(i, scratch, force);
    }

    #[inline(always)]
    fn at<const D: usize, V: PaddedField<Vector<D>> + ?Sized>(
        cell: &CellInputs<'_, D>,
        p: usize,
        _v: &V,
    ) -> Vector<D> {
        cell.force[p] * cell.inv_vc
    }
}

/// `region_boundary: wall` in the adjoint: the markers inside a region are rigid (no stress
/// power: left out of `S`), and the region cells' image of the free cells is transposed.
#[derive(Clone, Copy)]
pub struct RegionWalls<'a, const D: usize> {
    /// The regions' shapes (a marker inside one is rigid).
    pub shapes: &'a [(ValidShape<D>, Vector<D>)],
    /// The imaging cells.
    pub cells: &'a RegionCells<D>,
}

impl<'a, const D: usize> RegionWalls<'a, D> {
    /// Whether a marker at `x` is rigid: inside a region of `walls`, if any.
    fn rigid(walls: Option<Self>, x: &Vector<D>) -> bool {
        walls.is_some_and(|w| w.shapes.iter().any(|(sh, _)| sh.contains(x)))
    }

    /// The walls of a scheme with `region_boundary: wall` and at least one region, else none.
    pub fn of(
        scheme: &SchemeOptions,
        shapes: &'a [(ValidShape<D>, Vector<D>)],
        cells: &'a RegionCells<D>,
    ) -> Option<Self> {
        (scheme.region_boundary.traits().wall && !shapes.is_empty())
            .then_some(Self { shapes, cells })
    }
}

/// Reusable buffers.
#[derive(Clone, Debug, Default)]
pub struct AdjointScratch<const D: usize> {
    s: Vec<Tensor<D>>,
    layer: Vec<u32>,
    order: Vec<usize>,
    /// Per marker, for `marker_kernel: linear` or `quadratic_bspline` (empty otherwise).
    stencils: Vec<MarkerStencil<D>>,
}

impl<const D: usize> AdjointScratch<D> {
    /// Heap bytes of the per-cell scratch.
    pub fn heap_bytes(&self) -> usize {
        self.s.capacity() * std::mem::size_of::<Tensor<D>>()
            + self.layer.capacity() * 4
            + self.order.capacity() * std::mem::size_of::<usize>()
    }

    /// The markers' stencils of the last force evaluation with a kernel (empty without one):
    /// valid while the markers have not changed since.
    pub fn stencils(&self) -> &[MarkerStencil<D>] {
        &self.stencils
    }

    /// Heap bytes of the per-marker scratch.
    pub fn marker_bytes(&self) -> usize {
        self.stencils.capacity() * std::mem::size_of::<MarkerStencil<D>>()
    }
}

/// Whether padded index `idx` is an interior cell.
#[inline]
fn interior_idx<const D: usize>(mesh: &Mesh<D>, idx: &[isize; D]) -> Option<[usize; D]> {
    let mut out = [0usize; D];
    for d in 0..D {
        let i = idx[d] - GHOST as isize;
        if i < 0 || i >= mesh.n[d] as isize {
            return None;
        }
        out[d] = i as usize;
    }
    Some(out)
}

/// Calls `visit(p)` for every marker of the (up to 3^D) interior cells around the padded cell
/// `idx`, in a fixed order.
#[inline]
fn for_markers_around<const D: usize>(
    mesh: &Mesh<D>,
    markers: &Markers<D>,
    idx: [usize; D],
    mut visit: impl FnMut(usize),
) {
    for b in 0..3usize.pow(D as u32) {
        let mut rem = b;
        let mut nb = [0isize; D];
        for d in 0..D {
            nb[d] = idx[d] as isize + (rem % 3) as isize - 1;
            rem /= 3;
        }
        let Some(c) = interior_idx(mesh, &nb) else {
            continue;
        };
        let k = mesh.compact(c);
        (markers.cell_start[k] as usize..markers.cell_start[k + 1] as usize).for_each(&mut visit);
    }
}

/// Transpose of the layered extension `extension::extend_field` applied to `field`: replays the
/// layers (with the periodic ghosts' layers copied from their partners after each, as the
/// extension does) and hands each band cell's value back, in equal parts and last layer first,
/// to the cells it averaged; between layers, what reached a periodic ghost goes on to its
/// partner (the transpose of the extension's copies), so no ghost keeps a share.
fn extension_transpose<const D: usize, T>(
    mesh: &Mesh<D>,
    periodic: &PeriodicGhosts,
    status: &[CellStatus],
    layer: &mut Vec<u32>,
    order: &mut Vec<usize>,
    s: &mut [T],
    zero: T,
) where
    T: Copy + std::ops::AddAssign + std::ops::Mul<f64, Output = T>,
{
    layer.clear();
    layer.extend(
        status
            .iter()
            .map(|&st| if st == CellStatus::Solid { 0 } else { u32::MAX }),
    );
    periodic.copy(layer);
    order.clear();
    let mut current = 0u32;
    loop {
        let start = order.len();
        for p in mesh.interior_cells() {
            if status[p] == CellStatus::Extend
                && layer[p] == u32::MAX
                && (0..D).any(|a| {
                    let st = mesh.stride[a];
                    layer[p - st] <= current || layer[p + st] <= current
                })
            {
                order.push(p);
            }
        }
        if order.len() == start {
            break;
        }
        current += 1;
        for &p in &order[start..] {
            layer[p] = current;
        }
        periodic.copy(layer);
    }
    periodic.copy_transpose(s, zero);
    let mut last = current;
    for &p in order.iter().rev() {
        let lp = layer[p];
        if lp != last {
            periodic.copy_transpose(s, zero);
            last = lp;
        }
        let mut count = 0.0;
        for a in 0..D {
            let st = mesh.stride[a];
            for q in [p - st, p + st] {
                if layer[q] < lp {
                    count += 1.0;
                }
            }
        }
        let share = s[p] * (1.0 / count);
        for a in 0..D {
            let st = mesh.stride[a];
            for q in [p - st, p + st] {
                if layer[q] < lp {
                    s[q] += share;
                }
            }
        }
    }
    periodic.copy_transpose(s, zero);
}

/// `marker_kernel: linear` or `quadratic_bspline`: the transpose of `L_p = Σ_q v_q ⊗ ∇w_q(x_p)`
/// with the velocity as the markers see it (region image, band extension, ghosts):
/// `f_q = −Σ_p V_p σ_p ∇w_q(x_p)`, `w_q` the kernel weight of cell q in the marker's stencil
/// (exactly the weights that move it), then the transposes of the ghost fill, the extension and
/// the region image.
fn kernel_adjoint<const D: usize, K: MarkerKernelKind>(
    i: &MarkerInputs<'_, D>,
    scratch: &mut AdjointScratch<D>,
    f: &mut [Vector<D>],
) {
    let MarkerInputs {
        mesh,
        markers,
        status,
        is_ghost,
        ghosts,
        periodic,
        faces,
        walls,
        ..
    } = *i;
    let AdjointScratch {
        layer,
        order,
        stencils,
        ..
    } = scratch;
    let rigid = |x: &Vector<D>| RegionWalls::rigid(walls, x);
    // 0. Each marker's stencil, volume and rigidity once, not once for each of the 3^D cells
    // that gather it (the stencil's rounding and divisions were half of a B-spline step).
    stencils.clear();
    stencils.resize(markers.len(), ([(0, 0, [0.0; 3], [0.0; 3]); D], 0.0, false));
    stencils.par_iter_mut().enumerate().for_each(|(p, st)| {
        let x = &markers.x[p];
        *st = (
            K::stencil(mesh, x),
            markers.F[p].determinant() * markers.V0[p],
            rigid(x),
        );
    });
    let stencils = &*stencils;
    // 1. Each marker hands `−V_p σ_p ∇w_q(x_p)` to the nodes q of its stencil.
    kernel_scatter(mesh, markers, stencils, f);
    // 2. Transpose of the ghost fill (applied last in the forward map).
    ghosts.adjoint_velocity(faces, f);
    // 3. Transpose of the band's linear extrapolation, then of the constant extension.
    crate::extension::extrapolate_band_transpose(mesh, status, is_ghost, f);
    extension_transpose(
        mesh,
        periodic,
        status,
        layer,
        order,
        f,
        Vector::<D>::zeros(),
    );
    // Band and void cells hold no velocity of their own (extended, or zero).
    for p in mesh.interior_cells() {
        if status[p] != CellStatus::Solid {
            f[p] = Vector::<D>::zeros();
        }
    }
    // 4. Transpose of the regions' wall image (applied before the extension).
    if let Some(w) = walls {
        w.cells
            .adjoint_mirror(f, |q| status[q] == CellStatus::Solid);
    }
}

/// Step 1 of the kernel adjoint: `f_q = −Σ_p V_p σ_p ∇w_q(x_p)` over the non-rigid markers whose
/// cell is within one cell of q on every axis (`f` zeroed first).
///
/// Each marker scatters to its stencil, but `f` is split into bands of rows along the last axis
/// and a band takes only the contributions to its own rows, from the markers of its rows and of
/// the row on either side (markers are sorted by cell, the last axis slowest). Every `f_q` so
/// sums its terms in ascending marker order, the order of a gather over the 3^D cells around q:
/// the same bits for any band size and thread count.
fn kernel_scatter<const D: usize>(
    mesh: &Mesh<D>,
    markers: &Markers<D>,
    stencils: &[MarkerStencil<D>],
    f: &mut [Vector<D>],
) {
    let last = D - 1;
    let row_len = mesh.stride[last];
    let rows = mesh.n_pad[last];
    let cells_per_row: usize = mesh.n[..last].iter().product();
    let band = rows.div_ceil(4 * rayon::current_num_threads()).max(1);
    f.par_chunks_mut(band * row_len)
        .enumerate()
        .for_each(|(c, chunk)| {
            chunk.fill(Vector::<D>::zeros());
            let (a, b) = (c * band, c * band + chunk.len() / row_len);
            let base = a * row_len;
            // Interior rows whose markers reach padded rows [a, b): padded rows [a − 1, b + 1).
            let r0 = a.saturating_sub(GHOST + 1).min(mesh.n[last]);
            let r1 = (b + 1).saturating_sub(GHOST).min(mesh.n[last]).max(r0);
            let mut cell = [0usize; D];
            cell[last] = r0;
            for k in r0 * cells_per_row..r1 * cells_per_row {
                for p in markers.cell_start[k] as usize..markers.cell_start[k + 1] as usize {
                    let (st, vp, rigid) = &stencils[p];
                    if !*rigid {
                        scatter_marker(mesh, st, &cell, (a, b), |q, grad_w| {
                            chunk[q - base] -= markers.sigma[p] * grad_w * *vp;
                        });
                    }
                }
                for d in 0..D {
                    cell[d] += 1;
                    if cell[d] < mesh.n[d] {
                        break;
                    }
                    cell[d] = 0;
                }
            }
        });
}

/// Calls `visit(q, ∇w_q)` for each node q of a marker's stencil `st` that lies within one cell of
/// the marker's interior cell `cell` on every axis and in padded rows `rows` of the last axis.
#[inline(always)]
fn scatter_marker<const D: usize>(
    mesh: &Mesh<D>,
    st: &[crate::marker_update::AxisStencil; D],
    cell: &[usize; D],
    rows: (usize, usize),
    mut visit: impl FnMut(usize, Vector<D>),
) {
    let count: usize = st.iter().map(|a| a.1).product();
    let mut node = [0usize; D];
    for _ in 0..count {
        let mut q = 0usize;
        let mut near = true;
        for d in 0..D {
            let m = st[d].0 + node[d];
            let c = cell[d] + GHOST;
            near &= m + 1 >= c && m <= c + 1;
            q += m * mesh.stride[d];
        }
        let m = st[D - 1].0 + node[D - 1];
        if near && m >= rows.0 && m < rows.1 {
            visit(q, stencil_node_gradient(st, &node));
        }
        for d in 0..D {
            node[d] += 1;
            if node[d] < st[d].1 {
                break;
            }
            node[d] = 0;
        }
    }
}

/// Computes the adjoint force `f` (N per cell, padded, zero outside the dynamic cells' reach)
/// of the markers' velocity gradient under `kernel`.
pub fn adjoint_force<const D: usize>(
    i: &MarkerInputs<'_, D>,
    scratch: &mut AdjointScratch<D>,
    f: &mut [Vector<D>],
) {
    if i.kernel != MarkerKernel::CellCentral {
        struct Job<'a, 'b, const D: usize> {
            i: &'a MarkerInputs<'b, D>,
            scratch: &'a mut AdjointScratch<D>,
            f: &'a mut [Vector<D>],
        }
        impl<const D: usize> WithMarkerKernel for Job<'_, '_, D> {
            type Output = ();
            fn run<K: MarkerKernelKind>(self) {
                kernel_adjoint::<D, K>(self.i, self.scratch, self.f);
            }
        }
        i.kernel.dispatch(Job { i, scratch, f });
        return;
    }
    let MarkerInputs {
        mesh,
        markers,
        status,
        is_ghost,
        ghosts,
        periodic,
        faces,
        walls,
        ..
    } = *i;
    let AdjointScratch {
        s, layer, order, ..
    } = scratch;
    let rigid = |x: &Vector<D>| RegionWalls::rigid(walls, x);
    // 1. S_q = Σ_p N_q(x_p) V_p σ_p on every padded cell (markers sit in interior cells).
    s.clear();
    s.resize(mesh.len_pad, Tensor::<D>::zeros());
    s.par_iter_mut().enumerate().for_each(|(q, sq)| {
        let idx = mesh.unravel(q);
        let xq = mesh.centre(idx);
        let mut acc = Tensor::<D>::zeros();
        for_markers_around(mesh, markers, idx, |p| {
            let mut hat = 1.0;
            for d in 0..D {
                hat *= (1.0 - (markers.x[p][d] - xq[d]).abs() / mesh.h[d]).max(0.0);
            }
            if hat > 0.0 && !rigid(&markers.x[p]) {
                let vp = markers.F[p].determinant() * markers.V0[p];
                acc += markers.sigma[p] * (vp * hat);
            }
        });
        *sq = acc;
    });
    // (The outermost ghost layer, where L = 0, is two cells from every marker: its S is zero.)

    // 2. Transpose of the periodic ghosts' copy of their partners' gradients (the last thing the
    // gradient does), then of the layered extension (extension::extend_field) of the gradient.
    periodic.copy_transpose(s, Tensor::<D>::zeros());
    extension_transpose(
        mesh,
        periodic,
        status,
        layer,
        order,
        s,
        Tensor::<D>::zeros(),
    );

    // 3. Transpose of the cell gradient, in Solid interior cells and the inner ghost layers.
    gradient_transpose(mesh, status, is_ghost, s, f);

    // 4. Transpose of the ghost fill.
    ghosts.adjoint_velocity(faces, f);

    // 5. Transpose of the regions' wall image (applied before the ghost fill).
    if let Some(w) = walls {
        w.cells
            .adjoint_mirror(f, |q| status[q] == CellStatus::Solid);
    }
}

/// The transpose of the cell velocity gradient (`marker_update::velocity_gradient`): every
/// `Solid` interior cell and inner ghost scatters its `S_q` to the neighbours its gradient read
/// (central, or one-sided towards the solid at a free surface), into `f` (zeroed first).
fn gradient_transpose<const D: usize>(
    mesh: &Mesh<D>,
    status: &[CellStatus],
    is_ghost: &[bool],
    s: &[Tensor<D>],
    f: &mut [Vector<D>],
) {
    for v in f.iter_mut() {
        *v = Vector::<D>::zeros();
    }
    let carries = |q: usize| status[q] == CellStatus::Solid || is_ghost[q];
    let mut scatter = |q: usize, a: usize, b: usize, j: usize, scale: f64| {
        for i in 0..D {
            let t = s[q][(i, j)] * scale;
            f[b][i] -= t;
            f[a][i] += t;
        }
    };
    for q in 0..mesh.len_pad {
        if is_ghost[q] {
            if mesh.in_outer_layer(q) {
                continue;
            }
            for j in 0..D {
                let st = mesh.stride[j];
                scatter(q, q - st, q + st, j, 0.5 / mesh.h[j]);
            }
        } else if status[q] == CellStatus::Solid {
            for j in 0..D {
                let st = mesh.stride[j];
                let (lo, hi) = (q - st, q + st);
                match (carries(lo), carries(hi)) {
                    (true, true) => scatter(q, lo, hi, j, 0.5 / mesh.h[j]),
                    (false, true) => scatter(q, q, hi, j, 1.0 / mesh.h[j]),
                    (true, false) => scatter(q, lo, q, j, 1.0 / mesh.h[j]),
                    (false, false) => {}
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
