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
mod tests {
    use super::*;
    use crate::active::ActiveCells;
    use crate::boundary::{mirror_velocity, GhostMap};
    use crate::extension::{classify_band, CellStatus};
    use crate::marker_update::{interpolate, kernel_stencil, kernel_velocity, velocity_gradient};
    use crate::material::{Material, MaterialModel};
    use crate::scene::DensityHandling;
    use crate::scene::Face;
    use nalgebra::Matrix3;

    /// A small deterministic pseudo-random sequence in [−1, 1).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    /// The defining identity: for any velocity field and any marker stresses,
    /// `Σ_c f_c · v_c = −Σ_p V_p σ_p : L_p(v)` with `L_p` exactly as the markers get it
    /// (gradient, surface one-sided, band extension, ghosts, multilinear interpolation). A body
    /// touching a no-slip wall and a periodic pair of faces, markers jittered, status from a
    /// threshold so that the body has Solid, Extend and Void cells around it. With `across`,
    /// the body lies across the periodic faces instead of between them (its band continues
    /// through them).
    ///
    /// With `wall`, a fixed-velocity region (v = 0) over the body's first two cell columns with
    /// `region_boundary: wall`: its cells image the free side, its markers are rigid, and the
    /// identity holds over the free cells.
    fn check_identity<const D: usize>(
        faces: [[Face<D>; 2]; D],
        wall: bool,
        gradient: MarkerKernel,
        across: bool,
    ) {
        let n = [9usize; D];
        let mesh = Mesh::<D>::new(n, Vector::<D>::zeros(), Vector::<D>::from_element(0.1));
        let mat = Material::new(MaterialModel::NeoHookean, 1e6, 0.3, 1000.0).unwrap();
        let mut rng = Lcg(7);
        let mut markers = Markers::<D>::default();
        // A body over cells [0, 5) on axis 0 (touching the x_min face) and [2, 6) on the others,
        // two markers per cell per axis, jittered by up to 20% of their spacing.
        let per = 2usize;
        let mut count = [0usize; D];
        for d in 0..D {
            count[d] = per * if d == 0 { 5 } else { 4 };
        }
        let total: usize = count.iter().product();
        for k in 0..total {
            let mut rem = k;
            let mut x = Vector::<D>::zeros();
            for d in 0..D {
                let i = rem % count[d];
                rem /= count[d];
                let periodic = matches!(faces[d][0], Face::Periodic);
                let start = match d {
                    0 => 0.0,
                    _ if across && periodic => 0.65,
                    _ => 0.2,
                };
                x[d] = start + (i as f64 + 0.5 + 0.2 * rng.next()) * 0.1 / per as f64;
                if x[d] >= 0.9 {
                    x[d] -= 0.9;
                }
            }
            markers.push(
                x,
                x,
                Matrix3::identity(),
                (0.1f64 / per as f64).powi(D as i32),
                0,
                &mat,
                DensityHandling::Compressible,
            );
        }
        for p in 0..markers.len() {
            markers.F[p] = Matrix3::from_fn(|i, j| f64::from(u8::from(i == j)) + 0.05 * rng.next());
            let a = Tensor::<D>::from_fn(|_, _| rng.next());
            markers.sigma[p] = (a + a.transpose()) * 1e3;
        }
        markers.sort_by_cell(&mesh);
        // Status: cells holding markers are Solid or Occupied (alternating, to exercise thin
        // cells), then the band.
        let mut status = vec![CellStatus::Void; mesh.len_pad];
        let mut is_ghost = vec![true; mesh.len_pad];
        for (k, p) in mesh.interior_cells().enumerate() {
            is_ghost[p] = false;
            if markers.cell_start[k + 1] > markers.cell_start[k] {
                status[p] = if k % 7 == 3 {
                    CellStatus::Occupied
                } else {
                    CellStatus::Solid
                };
            }
        }
        let ghosts = GhostMap::new(&mesh, &faces);
        ghosts.fill(
            &mesh,
            &faces,
            &mut status,
            |_, _, _| CellStatus::Void,
            |_, _| CellStatus::Void,
        );
        let periodic = ghosts.periodic(&faces);
        let mut scratch = Vec::new();
        classify_band(
            &mesh,
            &ActiveCells::default(),
            &periodic,
            crate::extension::BAND_LAYERS,
            &mut status,
            &mut scratch,
        );
        assert!(status.contains(&CellStatus::Extend) && status.contains(&CellStatus::Solid));

        let mut v = vec![Vector::<D>::zeros(); mesh.len_pad];
        for p in mesh.interior_cells() {
            v[p] = Vector::<D>::from_fn(|_, _| rng.next());
        }
        let mut lo = Vector::<D>::from_element(-1.0);
        lo[0] = -0.05;
        let mut hi = Vector::<D>::from_element(2.0);
        hi[0] = 0.2;
        let regions = if wall {
            vec![(ValidShape::Box { min: lo, max: hi }, Vector::<D>::zeros())]
        } else {
            Vec::new()
        };
        let cells = RegionCells::new(&mesh, &regions, true);
        assert_eq!(cells.mirrors.is_empty(), !wall);
        let in_region = |x: &Vector<D>| regions.iter().any(|(sh, _)| sh.contains(x));
        // The forward map: the step's velocity as the markers see it, then the stress power.
        let forward = |v: &mut Vec<Vector<D>>| -> f64 {
            for (p, vr) in &cells.cells {
                v[*p] = *vr;
            }
            cells.mirror_velocity(v, |q| status[q] == CellStatus::Solid);
            let mut set = crate::extension::ExtensionScratch::default();
            if gradient != MarkerKernel::CellCentral {
                // The markers read the band too: extend as the step does, fill the ghosts,
                // extrapolate next to the solid and fill the ghosts of that.
                crate::extension::extend_velocity(&mesh, &periodic, &status, v, &mut set);
                ghosts.fill(&mesh, &faces, v, mirror_velocity, |_, _| unreachable!());
                let mut out = Vec::new();
                crate::extension::extrapolate_band(&mesh, &status, &is_ghost, v, &mut out);
                *v = out;
            }
            ghosts.fill(&mesh, &faces, v, mirror_velocity, |_, _| unreachable!());
            let mut grad = vec![Tensor::<D>::zeros(); mesh.len_pad];
            velocity_gradient(&mesh, v, &status, &is_ghost, &periodic, &mut grad, &mut set);
            (0..markers.len())
                .map(|p| {
                    if in_region(&markers.x[p]) {
                        return 0.0;
                    }
                    let l = match gradient {
                        MarkerKernel::CellCentral => interpolate(&mesh, &grad, &markers.x[p]),
                        k => kernel_velocity(k, &mesh, v, &markers.x[p]).1,
                    };
                    let vp = markers.F[p].determinant() * markers.V0[p];
                    vp * markers.sigma[p].component_mul(&l).sum()
                })
                .sum()
        };
        let v_free = v.clone();
        let power = forward(&mut v);

        let mut f = vec![Vector::<D>::zeros(); mesh.len_pad];
        let mut s = AdjointScratch::default();
        let inputs = MarkerInputs {
            kernel: gradient,
            mesh: &mesh,
            markers: &markers,
            status: &status,
            is_ghost: &is_ghost,
            ghosts: &ghosts,
            periodic: &periodic,
            faces: &faces,
            walls: wall.then_some(RegionWalls {
                shapes: &regions,
                cells: &cells,
            }),
        };
        adjoint_force(&inputs, &mut s, &mut f);
        if gradient != MarkerKernel::CellCentral {
            scatter_is_the_gather(&mesh, &markers, gradient, &in_region);
        }
        let fixed: Vec<usize> = cells.cells.iter().map(|c| c.0).collect();
        let work: f64 = mesh
            .interior_cells()
            .filter(|p| !fixed.contains(p))
            .map(|p| f[p].dot(&v[p]))
            .sum();
        for p in 0..mesh.len_pad {
            if is_ghost[p] {
                assert_eq!(f[p], Vector::<D>::zeros(), "ghost {p} kept a force");
            }
        }
        assert!(power.abs() > 1.0, "vacuous test: power {power}");
        if (work + power).abs() >= 1e-12 * power.abs() {
            // Name the cells whose force is not −∂P/∂v (P is linear in v: a unit step is exact).
            for p in mesh.interior_cells().filter(|p| !fixed.contains(p)) {
                for i in 0..D {
                    let mut vp = v_free.clone();
                    vp[p][i] += 1.0;
                    let g = forward(&mut vp) - power;
                    if (g + f[p][i]).abs() > 1e-9 * power.abs() {
                        eprintln!(
                            "cell {:?} status {:?} component {i}: f {:.6e}, −∂P/∂v {:.6e}",
                            mesh.unravel(p),
                            status[p],
                            f[p][i],
                            -g
                        );
                    }
                }
            }
        }
        assert!(
            (work + power).abs() < 1e-12 * power.abs(),
            "Σ f·v = {work} but −P = {}",
            -power
        );
    }

    /// The kernel scatter gives the bits of a gather over the 3^D cells around each cell (markers
    /// ascending), whatever the thread count and so the band size.
    fn scatter_is_the_gather<const D: usize>(
        mesh: &Mesh<D>,
        markers: &Markers<D>,
        kernel: MarkerKernel,
        rigid: &dyn Fn(&Vector<D>) -> bool,
    ) {
        let stencils: Vec<MarkerStencil<D>> = (0..markers.len())
            .map(|p| {
                let x = &markers.x[p];
                let vp = markers.F[p].determinant() * markers.V0[p];
                (kernel_stencil(kernel, mesh, x), vp, rigid(x))
            })
            .collect();
        let gather: Vec<Vector<D>> = (0..mesh.len_pad)
            .map(|q| {
                let idx = mesh.unravel(q);
                let mut acc = Vector::<D>::zeros();
                for_markers_around(mesh, markers, idx, |p| {
                    let (st, vp, rigid) = &stencils[p];
                    if !*rigid {
                        if let Some(g) = crate::marker_update::stencil_weight_gradient(st, idx) {
                            acc -= markers.sigma[p] * g * *vp;
                        }
                    }
                });
                acc
            })
            .collect();
        assert!(gather.iter().any(|g| g.norm() > 0.0));
        for threads in [1, 2, 3, 5] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut f = vec![Vector::<D>::from_element(f64::NAN); mesh.len_pad];
            pool.install(|| kernel_scatter(mesh, markers, &stencils, &mut f));
            for q in 0..mesh.len_pad {
                for i in 0..D {
                    assert_eq!(
                        f[q][i].to_bits(),
                        gather[q][i].to_bits(),
                        "{D}D, {threads} threads, cell {:?}",
                        mesh.unravel(q)
                    );
                }
            }
        }
    }

    #[test]
    fn force_is_the_adjoint_of_the_marker_strain_rate() {
        for (wall, gradient) in [false, true].into_iter().flat_map(|w| {
            [
                (w, MarkerKernel::CellCentral),
                (w, MarkerKernel::Linear),
                (w, MarkerKernel::QuadraticBspline),
            ]
        }) {
            check_identity::<1>([[Face::NoSlip, Face::TractionFree]], wall, gradient, false);
            for across in [false, true] {
                check_identity::<2>(
                    [
                        [Face::NoSlip, Face::Outflow],
                        [Face::Periodic, Face::Periodic],
                    ],
                    wall,
                    gradient,
                    across,
                );
                check_identity::<3>(
                    [
                        [Face::NoSlip, Face::Slip],
                        [Face::Periodic, Face::Periodic],
                        [Face::TractionFree, Face::NoSlip],
                    ],
                    wall,
                    gradient,
                    across,
                );
            }
            check_identity::<2>(
                [[Face::Slip, Face::Slip], [Face::NoSlip, Face::NoSlip]],
                wall,
                gradient,
                false,
            );
            // Across two periodic pairs at once: the band continues through an edge.
            check_identity::<3>(
                [
                    [Face::NoSlip, Face::Slip],
                    [Face::Periodic, Face::Periodic],
                    [Face::Periodic, Face::Periodic],
                ],
                wall,
                gradient,
                true,
            );
        }
    }
}
