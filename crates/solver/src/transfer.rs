//! Step 1, markers → mesh (docs/design.md §3.1; paper §3(2)).
//!
//! Cell stress and density by inverse-distance weighting (IDW) of the markers within radius R of
//! the cell centre, `σ̄_c = Σ w_p σ_p / Σ w_p`, with Franke's modified Shepard weight
//! `w = ((R − d)₊ / (R d))^p` (default) or Shepard's `w = d^(−p)`; a marker at the centre gives its
//! value directly. Solid volume fraction `φ_c = min(1, Σ_p V_p N_c(x_p) / V_c)` with the
//! multilinear hat `N_c` and `V_p = J_p V0_p` (or the marker count option). Mixture values:
//! `ρ_c = φ_c ρ̄_c`, `σ_c = φ_c σ̄_c`.
//!
//! Option `fit: linear` (ours): the value at the centre of the weighted least-squares linear fit
//! `f ≈ a + b·(x − x_c)` (moving least squares), exact for linear fields, with the smooth kernel
//! `w = (1 − (d/R)²)²` over the same radius R. Not the IDW weight: that is singular at d = 0, so
//! the fit would interpolate the nearest marker and its conditioning would depend on how close
//! that marker is (the IDW average's flat spots at the markers are what makes it first order
//! where the markers are not symmetric about the centre).
//! With the zeroth and first moments `s = Σw`, `m = Σw dx`, `Q = Σw dx dxᵀ`, `F0 = Σw f`,
//! `F1 = Σw f dx` and `u = Q⁻¹ m`, the fit's value is `a = (F0 − u·F1) / (s − m·u)` (the Schur
//! complement of the normal equations); it reduces to `F0/s` when the markers are symmetric.
//!
//! Every cell gathers from the cell-sorted marker index; nothing is scattered, so the result does
//! not depend on the thread count.
//!
//! Next to a non-periodic domain face the hat sum also counts the mirror images of the markers
//! within one cell of the face (our choice): without them, solid that touches a wall or a
//! prescribed face had φ = 0.875 in the first cell (2 markers per cell), σ_c = φσ̄ dropped there,
//! and the central stress divergence saw a spurious jump at the face: a uniformly compressed bar
//! against a wall was pushed by a force of ~σ̄/(16h). The IDW averages stay one-sided.
//!
//! A cell whose whole hat support (itself and its 3^D − 1 neighbours) holds markers is full,
//! φ = 1 (our choice). The hat sum is exactly 1 only for a uniform lattice; for a deformed one, at
//! a fixed number of markers per cell, its quadrature error does not shrink with h, and interior
//! cells would get φ ≈ 0.97–1: σ_c = φσ̄ and ρ_c = φρ̄ would carry an O(1) error (a 4% density
//! error plateau on the 1D manufactured solution). The hat estimate is kept where the solid ends.

use rayon::prelude::*;

use crate::active::ActiveCells;
use crate::markers::{unravel_compact, Markers};
use crate::material::Material;
use crate::mesh::{Mesh, Tensor, Vector};
use crate::scene::{IdwWeight, TransferFit, TransferOptions, VolumeFraction};

/// Per-cell results of the transfer (compact ordering).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellSample<const D: usize> {
    /// Solid volume fraction φ.
    pub phi: f64,
    /// IDW density ρ̄ (kg/m³); 0 where no marker is within R.
    pub rho_bar: f64,
    /// IDW reference density ρ̄0 (kg/m³) (for incompressible handling).
    pub rho0_bar: f64,
    /// IDW stress σ̄ (Pa).
    pub sigma_bar: Tensor<D>,
    /// IDW P-wave speed (m/s).
    pub c_bar: f64,
    /// Whether any marker lies within the transfer radius or the hat support.
    pub near: bool,
}

impl<const D: usize> Default for CellSample<D> {
    fn default() -> Self {
        Self {
            phi: 0.0,
            rho_bar: 0.0,
            rho0_bar: 0.0,
            sigma_bar: Tensor::<D>::zeros(),
            c_bar: 0.0,
            near: false,
        }
    }
}

/// The IDW weight of a marker at distance `d` from a cell centre, radius `r`, exponent `p`;
/// `None` outside the radius.
#[inline]
pub fn idw_weight(weight: IdwWeight, d: f64, r: f64, p: f64) -> Option<f64> {
    if d >= r {
        return None;
    }
    let q = match weight {
        IdwWeight::Franke => (r - d) / (r * d),
        IdwWeight::Shepard => 1.0 / d,
    };
    // The default exponent 2 as a product, not `powf`: this is the transfer's innermost loop.
    Some(if p == 2.0 { q * q } else { q.powf(p) })
}

/// Centre (m) of the cell with interior multi-index `idx` (in the whole mesh for a part).
#[inline(always)]
fn interior_centre<const D: usize>(mesh: &Mesh<D>, idx: [usize; D]) -> Vector<D> {
    let mut x = mesh.origin;
    for d in 0..D {
        x[d] += ((idx[d] as isize + mesh.offset[d]) as f64 + 0.5) * mesh.h[d];
    }
    x
}

/// A marker's mirror image across the non-periodic faces `mirror` names (per axis).
#[inline(always)]
fn reflect<const D: usize>(x: &mut Vector<D>, mirror: &[Option<f64>; D]) {
    for d in 0..D {
        if let Some(face) = mirror[d] {
            x[d] = 2.0 * face - x[d];
        }
    }
}

/// Geometry the transfer needs: which axes wrap around.
#[derive(Clone, Copy, Debug)]
pub struct TransferContext<'a, const D: usize> {
    /// The mesh.
    pub mesh: &'a Mesh<D>,
    /// Periodic axes.
    pub periodic: [bool; D],
    /// Options.
    pub options: TransferOptions,
    /// Volume fraction measure.
    pub volume_fraction: VolumeFraction,
    /// Markers per cell per axis (for the count measure).
    pub markers_per_cell: usize,
    /// The neighbour cells to visit, from [`neighbour_blocks`] for this mesh and these options:
    /// the `(2 reach + 1)^D` block less the cells whose every point is at least R from the
    /// centre outside the hat's 3^D block. For the default R = 1.5 h only the 3^D block is left
    /// (25 → 9 cells in 2D, 125 → 27 in 3D).
    pub blocks: &'a [NeighbourBlock<D>],
    /// The cells to gather (the others keep their samples: inert cells' are empty), or `None`
    /// for every cell.
    pub active: Option<&'a ActiveCells>,
    /// Whether to gather σ̄. The step's transfer under the adjoint stress force leaves it out
    /// (nothing in that step reads the cells' σ, see `Simulation::set_skip_unneeded`): σ̄ = 0.
    pub stress: bool,
}

/// A neighbour cell offset the gather visits, and whether it lies in the hat's 3^D block.
pub type NeighbourBlock<const D: usize> = ([isize; D], bool);

/// Cells of reach per axis and the transfer radius R (m).
fn reach<const D: usize>(mesh: &Mesh<D>, options: &TransferOptions) -> ([usize; D], f64) {
    let r = options.radius * mesh.h_max();
    (
        std::array::from_fn(|d| (r / mesh.h[d]).ceil().max(1.0) as usize),
        r,
    )
}

/// The largest neighbour-block offset (cells) the transfer of `scene` visits.
pub fn block_reach<const D: usize>(scene: &crate::scene::ValidScene<D>) -> usize {
    let one = Mesh::new([1; D], scene.domain_min, scene.cell_size());
    reach(&one, &scene.scheme.transfer)
        .0
        .into_iter()
        .max()
        .unwrap_or(1)
}

/// The neighbour offsets the gather visits, in lexicographic order (first axis fastest), each
/// with whether it lies in the hat's 3^D block: the `(2 reach + 1)^D` block less the cells whose
/// nearest point to the centre cell's centre is at least `r` away.
/// Computed once per simulation and passed in [`TransferContext::blocks`].
pub fn neighbour_blocks<const D: usize>(
    mesh: &Mesh<D>,
    options: &TransferOptions,
) -> Vec<NeighbourBlock<D>> {
    let (reach, r) = reach(mesh, options);
    let h = &mesh.h;
    let span: [usize; D] = std::array::from_fn(|d| 2 * reach[d] + 1);
    let total: usize = span.iter().product();
    (0..total)
        .filter_map(|b| {
            let mut rem = b;
            let mut offset = [0isize; D];
            let mut nearest2 = 0.0;
            for d in 0..D {
                let o = (rem % span[d]) as isize - reach[d] as isize;
                rem /= span[d];
                offset[d] = o;
                let gap = (o.unsigned_abs() as f64 - 0.5).max(0.0) * h[d];
                nearest2 += gap * gap;
            }
            let hat_block = offset.iter().all(|o| o.abs() <= 1);
            (hat_block || nearest2 < r * r).then_some((offset, hat_block))
        })
        .collect()
}

/// The moments of the markers for the linear fit (distances in units of `R`), kernel weights.
#[derive(Clone, Copy)]
struct LinearMoments<const D: usize> {
    s: f64,
    m: Vector<D>,
    q: Tensor<D>,
    rho: (f64, Vector<D>),
    rho0: (f64, Vector<D>),
    c: (f64, Vector<D>),
    sigma: (Tensor<D>, [Tensor<D>; D]),
}

/// The linear fit's kernel `w = (1 − (d/R)²)²` of the distance in units of R (`None` outside).
#[inline]
fn fit_kernel(d_over_r: f64) -> Option<f64> {
    let q = 1.0 - d_over_r * d_over_r;
    (q > 0.0).then_some(q * q)
}

impl<const D: usize> LinearMoments<D> {
    fn zero() -> Self {
        let z = (0.0, Vector::<D>::zeros());
        Self {
            s: 0.0,
            m: Vector::<D>::zeros(),
            q: Tensor::<D>::zeros(),
            rho: z,
            rho0: z,
            c: z,
            sigma: (Tensor::<D>::zeros(), [Tensor::<D>::zeros(); D]),
        }
    }

    /// Adds one marker (its σ where given: `None` when σ̄ is not gathered).
    #[inline]
    fn add(
        &mut self,
        w: f64,
        dx: &Vector<D>,
        rho: f64,
        rho0: f64,
        c: f64,
        sigma: Option<&Tensor<D>>,
    ) {
        let wdx = dx * w;
        self.s += w;
        self.m += wdx;
        self.q += wdx * dx.transpose();
        for (acc, f) in [
            (&mut self.rho, rho),
            (&mut self.rho0, rho0),
            (&mut self.c, c),
        ] {
            acc.0 += w * f;
            acc.1 += wdx * f;
        }
        if let Some(sigma) = sigma {
            self.sigma.0 += sigma * w;
            for d in 0..D {
                self.sigma.1[d] += sigma * wdx[d];
            }
        }
    }

    /// The fit's value `(F0 − u·F1) / (s − m·u)` of one field's moments.
    #[inline]
    fn value(f: &(f64, Vector<D>), u: &Vector<D>, denom: f64) -> f64 {
        (f.0 - u.dot(&f.1)) / denom
    }

    /// `u = Q⁻¹ m` and `s − m·u`, or `None` where the markers do not span the neighbourhood
    /// (along some axis their weighted spread given the other axes, `1/√(C⁻¹)_ii` with the
    /// covariance C, is below `spread`).
    fn solve(&self, spread: f64) -> Option<(Vector<D>, f64)> {
        if self.s <= 0.0 {
            return None;
        }
        let mean = self.m / self.s;
        let cov = self.q / self.s - mean * mean.transpose();
        // The conditional variance along each axis given the others is 1 / (C⁻¹)_ii.
        let precision = cov.try_inverse()?;
        if !(0..D).all(|d| precision[(d, d)] > 0.0 && precision[(d, d)] * spread * spread < 1.0) {
            return None;
        }
        let u = self.q.try_inverse()? * self.m;
        let denom = self.s - self.m.dot(&u);
        (denom > 1e-9 * self.s).then_some((u, denom))
    }
}

/// Gathers the transfer for every (active) cell into `out` (compact ordering, length = cells).
pub fn markers_to_mesh<const D: usize>(
    ctx: &TransferContext<'_, D>,
    markers: &Markers<D>,
    materials: &[Material],
    out: &mut [CellSample<D>],
) {
    let rows = out.par_chunks_mut(ctx.mesh.n[0]).enumerate();
    markers_to_mesh_rows(ctx, markers, materials, rows, |row, i, _, s| row[i] = s);
}

/// The transfer of every (active) cell, handed to `write(row_item, column, k, sample)` row by
/// row in parallel: `rows` yields each compact row's index (`k / n[0]`) with whatever the caller
/// writes that row's samples into (for the simulation, the rows of its padded fields, so that no
/// per-cell sample is stored).
pub fn markers_to_mesh_rows<const D: usize, R: Send>(
    ctx: &TransferContext<'_, D>,
    markers: &Markers<D>,
    materials: &[Material],
    rows: impl ParallelIterator<Item = (usize, R)>,
    write: impl Fn(&mut R, usize, usize, CellSample<D>) + Sync,
) {
    let gather = Gather::new(ctx, markers, materials);
    let (mesh, row) = (ctx.mesh, ctx.mesh.n[0]);
    // Row by row (axis 0 fastest): one index division per row, not per cell.
    rows.for_each(|(row_index, mut out_row)| {
        let row_idx = unravel_compact(mesh, row_index * row);
        let cols = match ctx.active {
            Some(a) => a.cols(row_index, row),
            None => 0..row,
        };
        for i in cols {
            let mut idx = row_idx;
            idx[0] = i;
            let sample = if gather.defaults {
                gather.cell::<true>(idx)
            } else {
                gather.cell::<false>(idx)
            };
            write(&mut out_row, i, row_index * row + i, sample);
        }
    });
}

/// What the transfer of one cell reads, fixed for the whole mesh.
struct Gather<'a, const D: usize> {
    ctx: &'a TransferContext<'a, D>,
    markers: &'a Markers<D>,
    materials: &'a [Material],
    /// The IDW radius R.
    r: f64,
    /// Markers per cell at seeding (the `count` volume fraction's denominator).
    per_cell: f64,
    vc: f64,
    /// The domain's extent per axis (the shift of a wrapped marker).
    extent: Vector<D>,
    /// Distance below which a marker sits at the centre (its values are taken as they are).
    eps: f64,
    linear: bool,
    /// Whether the options are the default transfer's (see [`Gather::cell`]).
    defaults: bool,
    /// Whether σ̄ is gathered ([`TransferContext::stress`]).
    stress: bool,
    /// Distances in the fit in units of R; the spread threshold h/5 in the same units.
    inv_r: f64,
    spread: f64,
    /// The largest offset of a neighbour block per axis.
    max_offset: usize,
    compact_stride: [isize; D],
}

/// A neighbour block of a cell as the markers are seen from it: its compact cell, the shift of
/// markers wrapped across a periodic face, and the face a mirrored block is mirrored in per axis.
struct Neighbour<const D: usize> {
    kc: usize,
    shift: Vector<D>,
    mirror: [Option<f64>; D],
}

impl<'a, const D: usize> Gather<'a, D> {
    fn new(
        ctx: &'a TransferContext<'a, D>,
        markers: &'a Markers<D>,
        materials: &'a [Material],
    ) -> Self {
        let mesh = ctx.mesh;
        let (_, r) = reach(mesh, &ctx.options);
        let inv_r = 1.0 / r;
        Self {
            ctx,
            markers,
            materials,
            r,
            per_cell: (ctx.markers_per_cell as f64).powi(D as i32),
            vc: mesh.cell_volume(),
            extent: mesh
                .h
                .component_mul(&nalgebra::SVector::<f64, D>::from_fn(|d, _| {
                    mesh.n[d] as f64
                })),
            eps: 1e-12 * mesh.h_min(),
            linear: ctx.options.fit == TransferFit::Linear,
            defaults: ctx.options.fit == TransferFit::Constant
                && ctx.options.weight == IdwWeight::Franke
                && ctx.options.exponent == 2.0
                && ctx.stress,
            stress: ctx.stress,
            inv_r,
            spread: 0.2 * mesh.h_min() * inv_r,
            max_offset: ctx
                .blocks
                .iter()
                .flat_map(|(o, _)| o.iter().map(|x| x.unsigned_abs()))
                .max()
                .unwrap_or(0),
            compact_stride: std::array::from_fn(|d| mesh.n[..d].iter().product::<usize>() as isize),
        }
    }

    /// The block at `offset` from cell `idx` (compact `k`); `inside`: the cell is at least
    /// `max_offset` from every face, so the block is a plain compact-index offset (the fast path).
    /// `None` beyond a non-periodic face farther than the hat's mirror images reach.
    #[inline(always)]
    fn neighbour(
        &self,
        k: usize,
        idx: &[usize; D],
        offset: &[isize; D],
        inside: bool,
    ) -> Option<Neighbour<D>> {
        let mesh = self.ctx.mesh;
        let mut shift = Vector::<D>::zeros();
        let mut mirror: [Option<f64>; D] = [None; D];
        if inside {
            let mut kc = k as isize;
            for d in 0..D {
                kc += offset[d] * self.compact_stride[d];
            }
            return Some(Neighbour {
                kc: kc as usize,
                shift,
                mirror,
            });
        }
        let mut nb = [0usize; D];
        for d in 0..D {
            let o = offset[d];
            let mut j = idx[d] as isize + o;
            let n = mesh.n[d] as isize;
            if j < 0 || j >= n {
                if !self.ctx.periodic[d] {
                    if o.abs() > 1 {
                        return None;
                    }
                    // Beyond a non-periodic face, the hat sees the mirror images of the markers
                    // next to the face (volume fraction only; see the module doc).
                    j = if j < 0 { -1 - j } else { 2 * n - 1 - j };
                    mirror[d] = Some(if o < 0 {
                        mesh.face_lo(d)
                    } else {
                        mesh.face_hi(d)
                    });
                } else {
                    // A marker in the wrapped cell sits one period away from this centre.
                    let wraps = j.div_euclid(n);
                    j = j.rem_euclid(n);
                    shift[d] = wraps as f64 * self.extent[d];
                }
            }
            nb[d] = j as usize;
        }
        Some(Neighbour {
            kc: mesh.compact(nb),
            shift,
            mirror,
        })
    }

    /// The sample of the cell with multi-index `idx`: every marker of the neighbour blocks within
    /// R (IDW or the linear fit) or the hat support (volume fraction). Compiled on its own (not
    /// inlined into the parallel loop), so its speed does not depend on how the caller inlines.
    ///
    /// `DEFAULTS`: the scheme's default transfer (Franke's weight, exponent 2, the constant fit,
    /// σ̄ gathered) compiled as a copy of its own with these options as constants, which the
    /// 2D benchmark block's transfer runs 14% faster (docs/decisions.md); the caller checks that
    /// they hold ([`Gather::defaults`]).
    #[inline(never)]
    fn cell<const DEFAULTS: bool>(&self, idx: [usize; D]) -> CellSample<D> {
        debug_assert!(!DEFAULTS || self.defaults);
        // Constants in the `DEFAULTS` copy, folded into its loop.
        let (linear, stress, weight, exponent) = if DEFAULTS {
            (false, true, IdwWeight::Franke, 2.0)
        } else {
            let o = &self.ctx.options;
            (self.linear, self.stress, o.weight, o.exponent)
        };
        let (ctx, markers, materials, mesh) =
            (self.ctx, self.markers, self.materials, self.ctx.mesh);
        let k = mesh.compact(idx);
        let xc = interior_centre(mesh, idx);
        // The IDW sums Σw, Σwρ, Σwρ0, Σwσ, Σwc; the hat's Σ V N; any marker within reach.
        let (mut wsum, mut rho, mut rho0, mut c) = (0.0, 0.0, 0.0, 0.0);
        let mut sigma = Tensor::<D>::zeros();
        let (mut exact, mut vol, mut near) = (None::<usize>, 0.0, false);
        let mut lin = LinearMoments::<D>::zero();
        // Whether every cell of the hat support (3^D block, mirrored or wrapped) holds markers.
        let mut support_full = true;
        let inside =
            (0..D).all(|d| idx[d] >= self.max_offset && idx[d] + self.max_offset < mesh.n[d]);
        for (offset, hat_block) in ctx.blocks {
            let Some(nb) = self.neighbour(k, &idx, offset, inside) else {
                continue;
            };
            let (s, e) = (
                markers.cell_start[nb.kc] as usize,
                markers.cell_start[nb.kc + 1] as usize,
            );
            if *hat_block && s == e {
                support_full = false;
            }
            let mirrored = nb.mirror.iter().any(Option::is_some);
            // The block's markers as slices of one length, so that the loop's reads carry no
            // bounds checks of their own.
            let (xs, vols, rhos, mats) = (
                &markers.x[s..e],
                &markers.volume[s..e],
                &markers.rho[s..e],
                &markers.material[s..e],
            );
            let (sigmas, cs) = (&markers.sigma[s..e], &markers.c[s..e]);
            for j in 0..xs.len() {
                let p = s + j;
                let mut xp = xs[j] + nb.shift;
                // Tested per block, not per marker and axis: inside the mesh no block is
                // mirrored, and the marker loop stays free of the per-axis test.
                if mirrored {
                    reflect(&mut xp, &nb.mirror);
                }
                let dx = xp - xc;
                if *hat_block {
                    let mut hat = 1.0;
                    for d in 0..D {
                        hat *= (1.0 - dx[d].abs() / mesh.h[d]).max(0.0);
                    }
                    if hat > 0.0 {
                        near = true;
                        vol += vols[j] * hat;
                    }
                }
                if mirrored {
                    continue;
                }
                let dist = dx.norm();
                if linear {
                    if let Some(w) = fit_kernel(dist * self.inv_r) {
                        near = true;
                        let rho0_p = materials[mats[j] as usize].rho0;
                        lin.add(
                            w,
                            &(dx * self.inv_r),
                            rhos[j],
                            rho0_p,
                            cs[j],
                            stress.then_some(&sigmas[j]),
                        );
                    }
                }
                if dist < self.eps {
                    exact.get_or_insert(p);
                    continue;
                }
                if let Some(w) = idw_weight(weight, dist, self.r, exponent) {
                    near = true;
                    wsum += w;
                    rho += w * rhos[j];
                    rho0 += w * materials[mats[j] as usize].rho0;
                    if stress {
                        sigma += sigmas[j] * w;
                    }
                    c += w * cs[j];
                }
            }
        }
        let phi = self.volume_fraction(k, support_full, vol);
        self.sample(phi, near, &lin, exact, (wsum, rho, rho0, sigma, c))
    }
    /// The cell's volume fraction: 1 where the whole hat support holds markers, else the hat
    /// estimate `vol / V_c` (the `volume` option), or the marker count over the lattice's.
    #[inline(always)]
    fn volume_fraction(&self, k: usize, support_full: bool, vol: f64) -> f64 {
        match self.ctx.volume_fraction {
            VolumeFraction::Volume if support_full => 1.0,
            VolumeFraction::Volume => (vol / self.vc).min(1.0),
            VolumeFraction::Count => {
                let s = self.markers.cell_start[k] as usize;
                let e = self.markers.cell_start[k + 1] as usize;
                ((e - s) as f64 / self.per_cell).min(1.0)
            }
        }
    }

    /// The cell's sample from the gathered sums: the linear fit where it is on and its density
    /// stays positive, else a marker at the centre, else the IDW average `(Σw, Σwρ, Σwρ0, Σwσ,
    /// Σwc)`, else only φ (no marker within R).
    #[inline(always)]
    fn sample(
        &self,
        phi: f64,
        near: bool,
        lin: &LinearMoments<D>,
        exact: Option<usize>,
        idw: (f64, f64, f64, Tensor<D>, f64),
    ) -> CellSample<D> {
        let (wsum, rho, rho0, sigma, c) = idw;
        let fit = self
            .linear
            .then(|| lin.solve(self.spread))
            .flatten()
            .filter(|(u, denom)| LinearMoments::value(&lin.rho, u, *denom) > 0.0);
        if let Some((u, denom)) = fit {
            let mut sigma_fit = lin.sigma.0;
            for d in 0..D {
                sigma_fit -= lin.sigma.1[d] * u[d];
            }
            CellSample {
                phi,
                rho_bar: LinearMoments::value(&lin.rho, &u, denom),
                rho0_bar: LinearMoments::value(&lin.rho0, &u, denom),
                sigma_bar: sigma_fit / denom,
                c_bar: LinearMoments::value(&lin.c, &u, denom).max(0.0),
                near,
            }
        } else if let Some(p) = exact {
            CellSample {
                phi,
                rho_bar: self.markers.rho[p],
                rho0_bar: self.materials[self.markers.material[p] as usize].rho0,
                sigma_bar: if self.stress {
                    self.markers.sigma[p]
                } else {
                    Tensor::<D>::zeros()
                },
                c_bar: self.markers.c[p],
                near: true,
            }
        } else if wsum > 0.0 {
            CellSample {
                phi,
                rho_bar: rho / wsum,
                rho0_bar: rho0 / wsum,
                sigma_bar: sigma / wsum,
                c_bar: c / wsum,
                near,
            }
        } else {
            CellSample {
                phi,
                near,
                ..Default::default()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::MaterialModel;
    use crate::scene::DensityHandling;
    use nalgebra::Matrix3;

    /// A fixed pseudo-random value in [-1, 1) for the integers `i`, `j`, `k`.
    fn hash(i: usize, j: usize, k: usize) -> f64 {
        let z = (i * 7919 + j * 104_729 + k * 1_299_709) as u64;
        let z = z.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11;
        2.0 * (z as f64 / (1u64 << 53) as f64) - 1.0
    }

    /// Every value of a sample, as bits.
    fn bits<const D: usize>(s: &CellSample<D>) -> Vec<u64> {
        let mut b = vec![
            s.phi.to_bits(),
            s.rho_bar.to_bits(),
            s.rho0_bar.to_bits(),
            s.c_bar.to_bits(),
            u64::from(s.near),
        ];
        b.extend(s.sigma_bar.iter().map(|x| x.to_bits()));
        b
    }

    /// The default transfer's own copy of the gather (`cell::<true>`, options as constants)
    /// gives the general gather's bytes in every cell: a jittered, strained disc of markers in
    /// void, next to walls and across a periodic face.
    #[test]
    fn the_default_copy_is_the_general_gather() {
        let n = [14, 11];
        let h = 1.0 / 14.0;
        let mesh = Mesh::<2>::new(n, Vector::<2>::zeros(), Vector::<2>::from_element(h));
        let mat = Material::new(MaterialModel::NeoHookean, 1e6, 0.3, 1000.0).unwrap();
        let mut m = Markers::<2>::default();
        let s = h / 2.0;
        for i in 0..2 * n[0] {
            for j in 0..2 * n[1] {
                let x = Vector::<2>::new(
                    (i as f64 + 0.5 + 0.3 * hash(i, j, 0)) * s,
                    (j as f64 + 0.5 + 0.3 * hash(i, j, 1)) * s,
                );
                // A disc crossing the periodic face x = 0 and touching the wall y = 0.
                let c = Vector::<2>::new(0.1, 0.3);
                if (x - c).norm() > 0.3 {
                    continue;
                }
                let mut f = Matrix3::identity();
                f[(0, 0)] += 0.05 * hash(i, j, 2);
                f[(0, 1)] += 0.05 * hash(i, j, 3);
                f[(1, 1)] -= 0.04 * hash(i, j, 4);
                m.push(x, x, f, s * s, 0, &mat, DensityHandling::Compressible);
            }
        }
        m.sort_by_cell(&mesh);
        let options = TransferOptions::default();
        let blocks = neighbour_blocks(&mesh, &options);
        let ctx = TransferContext {
            mesh: &mesh,
            periodic: [true, false],
            options,
            volume_fraction: VolumeFraction::default(),
            markers_per_cell: 2,
            blocks: &blocks,
            active: None,
            stress: true,
        };
        let mats = [mat];
        let gather = Gather::new(&ctx, &m, &mats);
        assert!(gather.defaults);
        let (mut solid, mut empty) = (0, 0);
        for k in 0..mesh.num_cells() {
            let idx = unravel_compact(&mesh, k);
            let (a, b) = (gather.cell::<true>(idx), gather.cell::<false>(idx));
            assert_eq!(bits(&a), bits(&b), "cell {idx:?}: {a:?} against {b:?}");
            solid += usize::from(a.phi > 0.5);
            empty += usize::from(!a.near);
        }
        assert!(
            solid > 10 && empty > 10,
            "{solid} solid, {empty} empty cells"
        );
    }
}
