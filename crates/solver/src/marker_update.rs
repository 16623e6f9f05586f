//! Step 6, markers (docs/design.md §3.6; paper §3(2)): velocity and velocity gradient interpolated to
//! the markers, deformation gradient and position advanced, then `J`, `ρ = ρ0/J`, `σ(F)`.
//!
//! - Interpolation: multilinear from cell centres; `L = ∇v` from central differences at cell
//!   centres, `L_ij = ∂v_i/∂x_j` (our choice, docs/design.md §3.6).
//! - `dF/dt = L F`: Cayley `F ← (I − ΔtL/2)⁻¹ (I + ΔtL/2) F` (default) or explicit Euler
//!   `F ← (I + ΔtL) F`.
//! - Position: Euler `x ← x + Δt v^{n+1}(x)` or midpoint `x ← x + Δt v^{n+1}(x + ½Δt v^{n+1}(x))`.

use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Matrix3;
use rayon::prelude::*;

use crate::error::SolverError;
use crate::extension::{extend_field, CellStatus, ExtensionScratch};
use crate::markers::{derived_state, Markers};
use crate::material::{Material, SVK_MIN_STRETCH_SQUARED};
use crate::mesh::{floor_clamped, round_clamped, Mesh, Tensor, Vector, GHOST};
use crate::scene::{DensityHandling, FUpdate, MarkerAdvection, MarkerKernel, ValidShape};

/// Velocity gradient `L_ij = ∂v_i/∂x_j` at cell centres: central differences
/// `(v_i[c+e_j] − v_i[c−e_j]) / (2h_j)` where both neighbours carry a velocity of the solid
/// (`Solid` cells, or ghosts, which hold the boundary values), one-sided differences towards the
/// solid at a free surface, computed in `Solid` cells and extended into the void band by
/// `extension::extend_field`; zero elsewhere (docs/design.md §3.6, our choice at the surface).
///
/// Why one-sided at the surface: the band's velocity is a constant extension (∂v/∂n = 0 beyond
/// the surface), so a central difference across the surface sees half the normal gradient, a
/// spurious shear rate at the top and bottom fibres in bending that stiffens a cantilever
/// (docs/decisions.md). Extending the gradient itself gives markers near the surface the solid's
/// gradient while the velocity extension (and so the momentum update) stays constant and stable.
pub fn velocity_gradient<const D: usize>(
    mesh: &Mesh<D>,
    v: &[Vector<D>],
    status: &[CellStatus],
    is_ghost: &[bool],
    out: &mut [Tensor<D>],
    set: &mut ExtensionScratch,
) {
    let carries = |q: usize| status[q] == CellStatus::Solid || is_ghost[q];
    let (n0, np0) = (mesh.n[0], mesh.n_pad[0]);
    // Interior cells (the active ones: the others keep their zero).
    let active = &set.active;
    out.par_chunks_mut(np0).enumerate().for_each(|(r, row)| {
        let Some(k0) = mesh.interior_row(r) else {
            return;
        };
        for q in active.cols(k0 / n0, n0) {
            let q = q + GHOST;
            let (p, l) = (r * np0 + q, &mut row[q]);
            *l = Tensor::<D>::zeros();
            if status[p] != CellStatus::Solid {
                continue;
            }
            for j in 0..D {
                let s = mesh.stride[j];
                let (lo, hi) = (p - s, p + s);
                let (a, b, scale) = match (carries(lo), carries(hi)) {
                    (true, true) => (lo, hi, 0.5 / mesh.h[j]),
                    (false, true) => (p, hi, 1.0 / mesh.h[j]),
                    (true, false) => (lo, p, 1.0 / mesh.h[j]),
                    (false, false) => continue,
                };
                for i in 0..D {
                    l[(i, j)] = (v[b][i] - v[a][i]) * scale;
                }
            }
        }
    });
    extend_field(mesh, status, out, set, Tensor::<D>::zeros());
    // Ghost layers (all but the outermost): central differences of the boundary values, so that
    // markers next to a domain face interpolate a gradient on both sides.
    out.par_chunks_mut(np0).enumerate().for_each(|(r, row)| {
        let ghost_cols = match mesh.interior_row(r) {
            Some(_) => [0..GHOST, GHOST + n0..np0],
            None => [0..np0, 0..0],
        };
        for q in ghost_cols.into_iter().flatten() {
            let (p, l) = (r * np0 + q, &mut row[q]);
            if mesh.in_outer_layer(p) {
                *l = Tensor::<D>::zeros();
                continue;
            }
            *l = Tensor::<D>::from_fn(|i, j| {
                let s = mesh.stride[j];
                (v[p + s][i] - v[p - s][i]) * (0.5 / mesh.h[j])
            });
        }
    });
}

/// Multilinear interpolation weights: the lower padded corner and the fractions per axis.
#[inline]
fn locate<const D: usize>(mesh: &Mesh<D>, x: &Vector<D>) -> ([usize; D], [f64; D]) {
    let mut base = [0usize; D];
    let mut frac = [0.0; D];
    for d in 0..D {
        // Global index space, then the part's offset (exact: the mesh-part results are bitwise
        // the whole mesh's).
        let s = (x[d] - mesh.origin[d]) / mesh.h[d] - 0.5 + GHOST as f64 - mesh.offset[d] as f64;
        let i = floor_clamped(s, 1.0, (mesh.n_pad[d] - 3) as f64);
        base[d] = i as usize;
        frac[d] = (s - i).clamp(0.0, 1.0);
    }
    (base, frac)
}

/// The 2^D cells and multilinear weights of a point (the first `1 << D` entries are used), so
/// that several fields interpolate at one point with one search.
#[derive(Clone, Copy, Debug)]
pub struct Stencil {
    cells: [usize; 8],
    weights: [f64; 8],
}

impl Stencil {
    /// The stencil of x on the padded mesh.
    #[inline(always)]
    pub fn at<const D: usize>(mesh: &Mesh<D>, x: &Vector<D>) -> Self {
        let (base, frac) = locate(mesh, x);
        let p0 = mesh.ravel(base);
        let mut st = Stencil {
            cells: [p0; 8],
            weights: [0.0; 8],
        };
        for corner in 0..(1usize << D) {
            let mut w = 1.0;
            let mut p = p0;
            for d in 0..D {
                if corner >> d & 1 == 1 {
                    w *= frac[d];
                    p += mesh.stride[d];
                } else {
                    w *= 1.0 - frac[d];
                }
            }
            st.cells[corner] = p;
            st.weights[corner] = w;
        }
        st
    }

    /// The interpolated value of a padded cell-centred field.
    #[inline]
    pub fn apply<const D: usize, T>(&self, field: &[T]) -> T
    where
        T: Copy + std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>,
    {
        let mut acc = field[self.cells[0]] * self.weights[0];
        for corner in 1..(1usize << D) {
            acc = acc + field[self.cells[corner]] * self.weights[corner];
        }
        acc
    }
}

/// One axis of a point's kernel stencil ([`AxisStencil`]).
#[inline]
fn axis_stencil(kernel: MarkerKernel, s: f64, n_pad: usize, h: f64) -> AxisStencil {
    match kernel {
        MarkerKernel::QuadraticBspline => {
            // Nearest centre i, ξ ∈ [−½, ½]: weights ½(½ − ξ)², ¾ − ξ², ½(½ + ξ)².
            let i = round_clamped(s, 1.0, (n_pad - 2) as f64);
            let xi = (s - i).clamp(-0.5, 0.5);
            (
                i as usize - 1,
                3,
                [
                    0.5 * (0.5 - xi).powi(2),
                    0.75 - xi * xi,
                    0.5 * (0.5 + xi).powi(2),
                ],
                [-(0.5 - xi) / h, -2.0 * xi / h, (0.5 + xi) / h],
            )
        }
        _ => {
            let i = floor_clamped(s, 1.0, (n_pad - 3) as f64);
            let f = (s - i).clamp(0.0, 1.0);
            (i as usize, 2, [1.0 - f, f, 0.0], [-1.0 / h, 1.0 / h, 0.0])
        }
    }
}

/// One axis of a point's kernel stencil: the first padded index, the node count (2 or 3), and
/// the weights and their x-derivatives.
pub type AxisStencil = (usize, usize, [f64; 3], [f64; 3]);

/// What the kernel adjoint reads of one marker, computed once per force evaluation: its kernel
/// stencil, its volume `V_p = J_p V0_p`, and whether it is rigid (inside a region wall). The
/// marker update reads the stencil again where the markers have not moved since.
pub type MarkerStencil<const D: usize> = ([AxisStencil; D], f64, bool);

/// Per-axis stencils of x for a kernel (`locate`'s index space).
#[inline]
pub fn kernel_stencil<const D: usize>(
    kernel: MarkerKernel,
    mesh: &Mesh<D>,
    x: &Vector<D>,
) -> [AxisStencil; D] {
    std::array::from_fn(|d| {
        let s = (x[d] - mesh.origin[d]) / mesh.h[d] - 0.5 + GHOST as f64 - mesh.offset[d] as f64;
        axis_stencil(kernel, s, mesh.n_pad[d], mesh.h[d])
    })
}

/// The x_j-derivative of a tensor-product weight at stencil node `node`.
#[inline]
fn weight_derivative<const D: usize>(st: &[AxisStencil; D], node: &[usize; D], j: usize) -> f64 {
    (0..D)
        .map(|d| {
            if d == j {
                st[d].3[node[d]]
            } else {
                st[d].2[node[d]]
            }
        })
        .product()
}

/// Velocity and its gradient `L_ij = ∂v_i/∂x_j` at x from a kernel's weights (`linear`:
/// multilinear; `quadratic_bspline`), so that L is the exact derivative of the velocity that
/// moves the marker.
#[inline]
pub fn kernel_velocity<const D: usize>(
    kernel: MarkerKernel,
    mesh: &Mesh<D>,
    v: &[Vector<D>],
    x: &Vector<D>,
) -> (Vector<D>, Tensor<D>) {
    stencil_velocity(&kernel_stencil(kernel, mesh, x), mesh, v)
}

/// [`kernel_velocity`] from the point's stencil ([`kernel_stencil`]).
#[inline]
pub fn stencil_velocity<const D: usize>(
    st: &[AxisStencil; D],
    mesh: &Mesh<D>,
    v: &[Vector<D>],
) -> (Vector<D>, Tensor<D>) {
    let count: usize = st.iter().map(|a| a.1).product();
    let (mut vel, mut l) = (Vector::<D>::zeros(), Tensor::<D>::zeros());
    // The nodes in lexicographic order, axis 0 fastest, counted like an odometer (not by
    // dividing a running index by the node counts: integer divisions were most of this loop).
    let mut node = [0usize; D];
    for _ in 0..count {
        let mut p = 0usize;
        for d in 0..D {
            p += (st[d].0 + node[d]) * mesh.stride[d];
        }
        let mut w = 1.0;
        for d in 0..D {
            w *= st[d].2[node[d]];
        }
        vel += v[p] * w;
        for j in 0..D {
            let dw = weight_derivative(st, &node, j);
            for i in 0..D {
                l[(i, j)] += v[p][i] * dw;
            }
        }
        for d in 0..D {
            node[d] += 1;
            if node[d] < st[d].1 {
                break;
            }
            node[d] = 0;
        }
    }
    (vel, l)
}

/// The gradient at x of the kernel weight of the padded cell `cell` (indices per axis), or None
/// when the cell is not in x's stencil: [`kernel_velocity`]'s L transposed, cell by cell (the
/// adjoint force of `stress_force`).
#[inline]
pub fn kernel_weight_gradient<const D: usize>(
    kernel: MarkerKernel,
    mesh: &Mesh<D>,
    x: &Vector<D>,
    cell: [usize; D],
) -> Option<Vector<D>> {
    stencil_weight_gradient(&kernel_stencil(kernel, mesh, x), cell)
}

/// [`kernel_weight_gradient`] from the point's stencil ([`kernel_stencil`]), for a caller that
/// visits one point from several cells.
#[inline]
pub fn stencil_weight_gradient<const D: usize>(
    st: &[AxisStencil; D],
    cell: [usize; D],
) -> Option<Vector<D>> {
    let mut node = [0usize; D];
    for d in 0..D {
        if cell[d] < st[d].0 || cell[d] >= st[d].0 + st[d].1 {
            return None;
        }
        node[d] = cell[d] - st[d].0;
    }
    Some(Vector::<D>::from_fn(|j, _| weight_derivative(st, &node, j)))
}

/// Multilinear interpolation of a padded cell-centred field at x.
#[inline]
pub fn interpolate<const D: usize, T>(mesh: &Mesh<D>, field: &[T], x: &Vector<D>) -> T
where
    T: Copy + std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>,
{
    Stencil::at(mesh, x).apply::<D, T>(field)
}

/// Everything the marker update reads.
pub struct MarkerUpdateInput<'a, const D: usize> {
    /// Mesh.
    pub mesh: &'a Mesh<D>,
    /// New velocity v^{n+1}, padded, ghosts filled.
    pub v: &'a [Vector<D>],
    /// Its central gradient, padded (read with `marker_kernel: cell_central`).
    pub grad_v: &'a [Tensor<D>],
    /// Where the markers' L comes from.
    pub marker_kernel: MarkerKernel,
    /// With a kernel: each marker's stencil at its current position, where the adjoint force
    /// has just computed them (the same values [`kernel_stencil`] gives), or `None`.
    pub stencils: Option<&'a [MarkerStencil<D>]>,
    /// Materials by index.
    pub materials: &'a [Material],
    /// Fixed-velocity regions.
    pub regions: &'a [(ValidShape<D>, Vector<D>)],
    /// Step Δt (s).
    pub dt: f64,
    /// F update.
    pub f_update: FUpdate,
    /// Position update.
    pub advection: MarkerAdvection,
    /// Take v and L at the midpoint of the marker's path, `x + Δt/2 v(x)`, for both the position
    /// and F (the `verlet` integrator's drift with the half-step velocity; overrides `advection`).
    pub midpoint_path: bool,
    /// `region_boundary: wall`: markers inside a fixed-velocity region move rigidly with it
    /// (`L = 0`, F kept).
    pub rigid_regions: bool,
    /// Density handling (incompressible keeps ρ = ρ0).
    pub density: DensityHandling,
    /// Step number and start time, for error reports.
    pub step: u64,
    /// Time at the start of the step (s).
    pub time: f64,
    /// For a part of a decomposed mesh: which compact cells the part owns. Only the markers in
    /// owned cells (by `Markers::cell`, the last sort's) count towards the signal speed and can
    /// fail the step; the others are the neighbours' copies, replaced after the step.
    pub owned: Option<&'a [bool]>,
}

/// The new F from `dF/dt = L F` over Δt.
#[allow(non_snake_case)]
#[inline]
pub fn update_F(method: FUpdate, L: &Matrix3<f64>, F: &Matrix3<f64>, dt: f64) -> Matrix3<f64> {
    let I = Matrix3::identity();
    match method {
        FUpdate::ExplicitEuler => (I + L * dt) * F,
        FUpdate::Cayley => {
            let A = I - L * (0.5 * dt);
            let B = (I + L * (0.5 * dt)) * F;
            // (I − ΔtL/2) is invertible for Δt|L| < 2, which the CFL bound guarantees in practice;
            // a singular matrix yields NaN and is caught as non-finite below. The closed-form 3×3
            // inverse, not an LU solve: the marker update's largest cost before.
            A.try_inverse()
                .map(|inv| inv * B)
                .unwrap_or_else(|| Matrix3::from_element(f64::NAN))
        }
    }
}

/// `dF/dt = L F` over one step for a velocity gradient with only its D×D block non-zero (the
/// embedded `L` of a D-dimensional run): `F ← M F` with `M = I + ΔtL` or the Cayley
/// `M = (I − ΔtL/2)⁻¹ (I + ΔtL/2)`, which are the identity outside the block, so only the first
/// D rows of F change. The same as [`update_F`] with the embedded L, at a D×D inverse's cost.
#[allow(non_snake_case)]
#[inline]
pub fn update_F_block<const D: usize>(
    method: FUpdate,
    L: &Tensor<D>,
    F: &Matrix3<f64>,
    dt: f64,
) -> Matrix3<f64> {
    let I = Tensor::<D>::identity();
    let M = match method {
        FUpdate::ExplicitEuler => I + L * dt,
        // (I − ΔtL/2) is invertible for Δt|L| < 2, which the CFL bound guarantees in practice;
        // a singular matrix yields NaN and is caught as non-finite.
        FUpdate::Cayley => (I - L * (0.5 * dt))
            .try_inverse()
            .map(|inv| inv * (I + L * (0.5 * dt)))
            .unwrap_or_else(|| Tensor::<D>::from_element(f64::NAN)),
    };
    let mut out = *F;
    for i in 0..D {
        for j in 0..3 {
            let mut acc = 0.0;
            for k in 0..D {
                acc += M[(i, k)] * F[(k, j)];
            }
            out[(i, j)] = acc;
        }
    }
    out
}

/// Why one marker's update failed (the error itself is built afterwards, for the first one).
#[derive(Clone, Copy, Debug)]
enum Failure {
    NonFinite(&'static str),
    NonPositiveJacobian(f64),
    Hyperbolicity(f64),
}

/// A marker's new state: x, F, J, ρ, σ, c and its signal speed |v| + c.
type NewState<const D: usize> = (Vector<D>, Matrix3<f64>, f64, f64, Tensor<D>, f64, f64);

/// Whether `inp` asks for the default marker update (see [`update_one`]).
fn default_update<const D: usize>(inp: &MarkerUpdateInput<'_, D>) -> bool {
    inp.marker_kernel == MarkerKernel::CellCentral
        && !inp.midpoint_path
        && inp.advection == MarkerAdvection::Euler
        && inp.f_update == FUpdate::Cayley
        && inp.regions.is_empty()
}

/// One marker's update from x and F (unchanged on failure). `DEFAULTS`: the scheme's default
/// update (the cell-centred gradient, no midpoint path, Euler positions, the Cayley F update,
/// no fixed-velocity regions; [`default_update`]) compiled as a copy with these as constants.
#[allow(non_snake_case)]
#[inline]
fn update_one<const D: usize, const DEFAULTS: bool>(
    inp: &MarkerUpdateInput<'_, D>,
    mat: &Material,
    x: &Vector<D>,
    F: &Matrix3<f64>,
    stencil: Option<&[AxisStencil; D]>,
) -> Result<NewState<D>, Failure> {
    let (marker_kernel, midpoint_path, advection, f_update, regions) = if DEFAULTS {
        (
            MarkerKernel::CellCentral,
            false,
            MarkerAdvection::Euler,
            FUpdate::Cayley,
            &[][..],
        )
    } else {
        (
            inp.marker_kernel,
            inp.midpoint_path,
            inp.advection,
            inp.f_update,
            inp.regions,
        )
    };
    let region = regions.iter().find(|(s, _)| s.contains(x));
    let rigid = inp.rigid_regions && region.is_some();
    let (L, v) = if marker_kernel == MarkerKernel::CellCentral {
        let mut at = Stencil::at(inp.mesh, x);
        if midpoint_path && region.is_none() {
            let mid = *x + at.apply::<D, _>(inp.v) * (0.5 * inp.dt);
            at = Stencil::at(inp.mesh, &mid);
        }
        let L = if rigid {
            Tensor::<D>::zeros()
        } else {
            at.apply::<D, _>(inp.grad_v)
        };
        (L, at.apply::<D, _>(inp.v))
    } else {
        // v and L from one kernel, at the midpoint of the path under `verlet`.
        let at_x = || match stencil {
            Some(st) => stencil_velocity(st, inp.mesh, inp.v),
            None => kernel_velocity(marker_kernel, inp.mesh, inp.v, x),
        };
        let (v, L) = if midpoint_path && region.is_none() {
            let point = *x + at_x().0 * (0.5 * inp.dt);
            kernel_velocity(marker_kernel, inp.mesh, inp.v, &point)
        } else {
            at_x()
        };
        (if rigid { Tensor::<D>::zeros() } else { L }, v)
    };
    // Clamped markers keep their place. With `region_boundary: cells` they strain with the
    // mesh gradient (zero inside the clamp, whose cells all have the imposed velocity; non-zero
    // only at its edge): with L = 0 there and no wall image, the root of a cantilever faced a
    // spurious stress jump that drove it unstable. With `wall` the region cells image the free
    // side, and the markers inside are rigid (L = 0 above).
    let v = match region {
        Some((_, vr)) => *vr,
        None => v,
    };
    let F_new = update_F_block(f_update, &L, F, inp.dt);
    let x_new = match (advection, region) {
        (_, Some(_)) | (MarkerAdvection::Euler, None) => *x + v * inp.dt,
        (_, None) if midpoint_path => *x + v * inp.dt,
        (MarkerAdvection::Midpoint, None) => {
            let mid = *x + v * (0.5 * inp.dt);
            let v_mid = match marker_kernel {
                MarkerKernel::QuadraticBspline => {
                    kernel_velocity(marker_kernel, inp.mesh, inp.v, &mid).0
                }
                _ => interpolate(inp.mesh, inp.v, &mid),
            };
            *x + v_mid * inp.dt
        }
    };
    if !F_new.iter().all(|f| f.is_finite()) {
        return Err(Failure::NonFinite("deformation gradient F"));
    }
    if !x_new.iter().all(|f| f.is_finite()) {
        return Err(Failure::NonFinite("position x"));
    }
    let J = F_new.determinant();
    if J <= 0.0 {
        return Err(Failure::NonPositiveJacobian(J));
    }
    if let Some(c_min) = mat.hyperbolicity_margin(&F_new) {
        if c_min < SVK_MIN_STRETCH_SQUARED {
            return Err(Failure::Hyperbolicity(c_min));
        }
    }
    let (r, s, cp) = derived_state::<D>(&F_new, J, mat, inp.density);
    if !(r.is_finite() && cp.is_finite() && s.iter().all(|v| v.is_finite())) {
        return Err(Failure::NonFinite("stress or density"));
    }
    Ok((x_new, F_new, J, r, s, cp, v.norm() + cp))
}

/// Advances every marker. Returns the largest signal speed `max_p(|v_p| + c_p)` for the next
/// time step, or the first failure (lowest marker index, so the report is deterministic).
#[allow(non_snake_case)]
pub fn update_markers<const D: usize>(
    input: &MarkerUpdateInput<'_, D>,
    m: &mut Markers<D>,
) -> Result<f64, SolverError> {
    let inp = input;
    let Markers {
        x,
        F,
        V0,
        volume,
        rho,
        sigma,
        c,
        material,
        cell,
        ..
    } = m;
    let (material, V0, cell) = (&*material, &*V0, &*cell);
    let owned = |i: usize| inp.owned.is_none_or(|o| o[cell[i] as usize]);
    let first_failure = AtomicUsize::new(usize::MAX);
    let defaults = default_update(inp);
    let speed = x
        .par_iter_mut()
        .zip(F.par_iter_mut())
        .zip(rho.par_iter_mut())
        .zip(sigma.par_iter_mut())
        .zip(c.par_iter_mut())
        .zip(volume.par_iter_mut())
        .enumerate()
        .map(|(i, (((((x, F), rho), sigma), c), vol))| {
            let mat = &inp.materials[material[i] as usize];
            let stencil = inp.stencils.map(|s| &s[i].0);
            let new = if defaults {
                update_one::<D, true>(inp, mat, x, F, stencil)
            } else {
                update_one::<D, false>(inp, mat, x, F, stencil)
            };
            match new {
                Ok((x_new, F_new, J, r, s, cp, speed)) => {
                    *x = x_new;
                    *F = F_new;
                    *vol = J * V0[i];
                    *rho = r;
                    *sigma = s;
                    *c = cp;
                    if owned(i) {
                        speed
                    } else {
                        0.0
                    }
                }
                Err(_) => {
                    if owned(i) {
                        first_failure.fetch_min(i, Ordering::Relaxed);
                    }
                    0.0
                }
            }
        })
        .reduce(|| 0.0, f64::max);
    let i = first_failure.into_inner();
    if i == usize::MAX {
        return Ok(speed);
    }
    // The failed marker kept its state: evaluate it again for the report.
    let mat = &inp.materials[material[i] as usize];
    let failure = update_one::<D, false>(inp, mat, &x[i], &F[i], inp.stencils.map(|s| &s[i].0))
        .expect_err("the marker failed on the same input");
    let position = x[i].iter().copied().collect();
    Err(failure.into_error(inp.step, inp.time, i, position))
}

impl Failure {
    /// The solver error for marker `marker` at `position` failing this way in step `step` at
    /// time `time`.
    fn into_error(self, step: u64, time: f64, marker: usize, position: Vec<f64>) -> SolverError {
        match self {
            Failure::NonFinite(field) => SolverError::NonFiniteMarker {
                step,
                time,
                field,
                marker,
                position,
            },
            Failure::NonPositiveJacobian(j) => SolverError::NonPositiveJacobian {
                step,
                time,
                marker,
                position,
                j,
            },
            Failure::Hyperbolicity(c_min) => SolverError::LossOfHyperbolicity {
                step,
                time,
                marker,
                position,
                c_min,
            },
        }
    }
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::*;
    use crate::markers::embed;

    /// The D×D block update agrees with the full 3×3 one on the embedded gradient, for a general
    /// (not block-structured) F, in 1D, 2D and 3D, with both methods.
    #[test]
    #[allow(non_snake_case)]
    fn block_update_matches_full_update() {
        fn check<const D: usize>() {
            let L = Tensor::<D>::from_fn(|i, j| 0.3 * (i as f64 + 1.0) - 0.7 * j as f64 + 0.11);
            let F = Matrix3::new(1.1, 0.2, -0.1, 0.05, 0.9, 0.3, -0.2, 0.1, 1.2);
            for method in [FUpdate::Cayley, FUpdate::ExplicitEuler] {
                let block = update_F_block(method, &L, &F, 0.05);
                let full = update_F(method, &embed(&L), &F, 0.05);
                assert!(
                    (block - full).norm() < 1e-14,
                    "{D}D {method:?}: {block} vs {full}"
                );
            }
        }
        check::<1>();
        check::<2>();
        check::<3>();
    }

    /// Cayley keeps det F = 1 to round-off under a rigid spin; Euler grows it by (1 + ω²Δt²) per step.
    #[test]
    fn cayley_preserves_det_under_rotation_and_euler_does_not() {
        let w = 3.0;
        let L = Matrix3::new(0.0, -w, 0.0, w, 0.0, 0.0, 0.0, 0.0, 0.0);
        let dt = 0.01;
        let mut Fc = Matrix3::identity();
        let mut Fe = Matrix3::identity();
        for _ in 0..1000 {
            Fc = update_F(FUpdate::Cayley, &L, &Fc, dt);
            Fe = update_F(FUpdate::ExplicitEuler, &L, &Fe, dt);
        }
        assert!(
            (Fc.determinant() - 1.0).abs() < 1e-12,
            "{}",
            Fc.determinant()
        );
        let expected = (1.0 + (w * dt).powi(2)).powi(1000);
        assert!((Fe.determinant() - expected).abs() < 1e-9 * expected);
        assert!(Fe.determinant() > 1.09);
    }

    /// The default update's own copy (`update_one::<D, true>`, options as constants) gives the
    /// general update's bytes, on a smooth non-affine velocity with its gradient, for markers
    /// spread over a mesh (walls' ghost layers included), in 2D and 3D, every material model.
    #[test]
    #[allow(non_snake_case)]
    fn the_default_copy_is_the_general_update() {
        fn check<const D: usize>(model: crate::material::MaterialModel) {
            let mesh = Mesh::<D>::new([6; D], Vector::<D>::zeros(), Vector::<D>::from_element(0.1));
            let v: Vec<Vector<D>> = (0..mesh.len_pad)
                .map(|p| {
                    let x = mesh.centre_of(p);
                    Vector::<D>::from_fn(|i, _| (3.0 * x[(i + 1) % D] + 0.7 * i as f64).sin())
                })
                .collect();
            let grad_v: Vec<Tensor<D>> = (0..mesh.len_pad)
                .map(|p| {
                    Tensor::<D>::from_fn(|i, j| 0.2 * (p as f64 * 0.37 + (i + 2 * j) as f64).cos())
                })
                .collect();
            let materials = [Material::new(model, 1e6, 0.3, 1000.0).unwrap()];
            let inp = MarkerUpdateInput {
                mesh: &mesh,
                v: &v,
                grad_v: &grad_v,
                marker_kernel: MarkerKernel::CellCentral,
                stencils: None,
                materials: &materials,
                regions: &[],
                dt: 1e-3,
                f_update: FUpdate::Cayley,
                advection: MarkerAdvection::Euler,
                midpoint_path: false,
                rigid_regions: false,
                density: DensityHandling::Compressible,
                step: 1,
                time: 0.0,
                owned: None,
            };
            assert!(default_update(&inp));
            let mut compared = 0;
            for i in 0..200 {
                let x = Vector::<D>::from_fn(|d, _| {
                    0.6 * ((i * (7 + 3 * d)) as f64 * 0.6180339887).fract()
                });
                let mut F = Matrix3::identity();
                F[(0, 0)] += 0.02 * (i as f64).sin();
                F[(D - 1, 0)] += 0.03 * (i as f64 * 1.3).cos();
                let a = update_one::<D, true>(&inp, &materials[0], &x, &F, None);
                let b = update_one::<D, false>(&inp, &materials[0], &x, &F, None);
                let (a, b) = (a.expect("updates"), b.expect("updates"));
                let bits = |s: &NewState<D>| {
                    let mut out: Vec<u64> = s.0.iter().map(|x| x.to_bits()).collect();
                    out.extend(s.1.iter().map(|x| x.to_bits()));
                    out.extend([s.2, s.3, s.5, s.6].map(f64::to_bits));
                    out.extend(s.4.iter().map(|x| x.to_bits()));
                    out
                };
                assert_eq!(bits(&a), bits(&b), "{D}D {model:?}, marker {i} at {x:?}");
                compared += 1;
            }
            assert_eq!(compared, 200);
        }
        for model in [
            crate::material::MaterialModel::NeoHookean,
            crate::material::MaterialModel::SaintVenantKirchhoff,
            crate::material::MaterialModel::Hookean,
        ] {
            check::<2>(model);
            check::<3>(model);
        }
    }

    /// Multilinear interpolation reproduces an affine field exactly.
    #[test]
    fn interpolation_is_exact_for_affine_fields() {
        let mesh = Mesh::<2>::new(
            [5, 4],
            Vector::<2>::new(0.0, -1.0),
            Vector::<2>::new(0.2, 0.5),
        );
        let f: Vec<f64> = (0..mesh.len_pad)
            .map(|p| {
                let x = mesh.centre_of(p);
                1.0 + 2.0 * x[0] - 3.0 * x[1]
            })
            .collect();
        for x in [
            Vector::<2>::new(0.01, -0.99),
            Vector::<2>::new(0.55, 0.3),
            Vector::<2>::new(0.999, 0.999),
        ] {
            let exact = 1.0 + 2.0 * x[0] - 3.0 * x[1];
            assert!((interpolate(&mesh, &f, &x) - exact).abs() < 1e-12);
        }
    }
}
