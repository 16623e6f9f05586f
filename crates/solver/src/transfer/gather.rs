//! One cell's transfer: every marker of the neighbour blocks within R (IDW or the linear fit)
//! or the hat support (volume fraction), wrapped across periodic faces and mirrored at the
//! others (the module doc of `transfer`).

use super::fit::{fit_kernel, LinearMoments, TransferFitKind};
use super::weight::{idw_weight, IdwWeightKind};
use super::{reach, CellSample, TransferContext};
use crate::markers::Markers;
use crate::material::Material;
use crate::mesh::{Mesh, Tensor, Vector};
use crate::scene::VolumeFraction;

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

/// What the transfer of one cell reads, fixed for the whole mesh.
pub(super) struct Gather<'a, const D: usize> {
    pub(super) ctx: &'a TransferContext<'a, D>,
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
    pub(super) fn new(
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
    /// With weight `W`, fit `T`, and σ̄ gathered when `STRESS`.
    #[inline(never)]
    pub(super) fn cell<W: IdwWeightKind, T: TransferFitKind, const STRESS: bool>(
        &self,
        idx: [usize; D],
    ) -> CellSample<D> {
        let (linear, stress, exponent) = (T::LINEAR, STRESS, self.ctx.options.exponent);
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
                if let Some(w) = idw_weight::<W>(dist, self.r, exponent) {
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
        self.sample::<T, STRESS>(phi, near, &lin, exact, (wsum, rho, rho0, sigma, c))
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
    fn sample<T: TransferFitKind, const STRESS: bool>(
        &self,
        phi: f64,
        near: bool,
        lin: &LinearMoments<D>,
        exact: Option<usize>,
        idw: (f64, f64, f64, Tensor<D>, f64),
    ) -> CellSample<D> {
        let (wsum, rho, rho0, sigma, c) = idw;
        let fit = T::LINEAR.then(|| lin.fit(self.spread)).flatten();
        if let Some((rho_bar, rho0_bar, sigma_bar, c_bar)) = fit {
            CellSample {
                phi,
                rho_bar,
                rho0_bar,
                sigma_bar,
                c_bar,
                near,
            }
        } else if let Some(p) = exact {
            CellSample {
                phi,
                rho_bar: self.markers.rho[p],
                rho0_bar: self.materials[self.markers.material[p] as usize].rho0,
                sigma_bar: if STRESS {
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
