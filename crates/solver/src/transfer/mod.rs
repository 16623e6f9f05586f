//! Step 1, markers → mesh (docs/design.md §3; paper §3(2)). The weight (`weight/`: `franke`,
//! `shepard`) and the fit (`fit/`: `constant`, `linear`) are one type per option, matched once
//! per transfer, so the gather of a cell (`gather.rs`) is compiled per (weight, fit, σ̄ gathered
//! or not) with all of them inlined.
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

mod fit;
mod gather;
mod weight;

pub use fit::{Constant, Linear, TransferFitKind, WithTransferFit};
pub use weight::{idw_weight, Franke, IdwWeightKind, Shepard, WithIdwWeight};

use std::marker::PhantomData;

use rayon::prelude::*;

use crate::active::ActiveCells;
use crate::markers::{unravel_compact, Markers};
use crate::material::Material;
use crate::mesh::{Mesh, Tensor};
use crate::scene::{TransferOptions, VolumeFraction};
use gather::Gather;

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
    ctx.options.weight.dispatch(ByWeight {
        gather,
        rows,
        write,
        row: PhantomData,
    });
}

/// [`markers_to_mesh_rows`] on its way to the types: the weight, then the fit, then whether σ̄
/// is gathered.
struct ByWeight<'a, const D: usize, I, F, R> {
    gather: Gather<'a, D>,
    rows: I,
    write: F,
    row: PhantomData<fn() -> R>,
}

impl<const D: usize, R: Send, I, F> WithIdwWeight for ByWeight<'_, D, I, F, R>
where
    I: ParallelIterator<Item = (usize, R)>,
    F: Fn(&mut R, usize, usize, CellSample<D>) + Sync,
{
    type Output = ();
    fn run<W: IdwWeightKind>(self) {
        let fit = self.gather.ctx.options.fit;
        fit.dispatch(ByFit::<D, I, F, R, W> {
            inner: self,
            weight: PhantomData,
        });
    }
}

/// [`markers_to_mesh_rows`] with its weight `W`.
struct ByFit<'a, const D: usize, I, F, R, W> {
    inner: ByWeight<'a, D, I, F, R>,
    weight: PhantomData<fn() -> W>,
}

impl<const D: usize, R: Send, I, F, W: IdwWeightKind> WithTransferFit for ByFit<'_, D, I, F, R, W>
where
    I: ParallelIterator<Item = (usize, R)>,
    F: Fn(&mut R, usize, usize, CellSample<D>) + Sync,
{
    type Output = ();
    fn run<T: TransferFitKind>(self) {
        let ByWeight {
            gather,
            rows,
            write,
            ..
        } = self.inner;
        if gather.ctx.stress {
            gather_rows::<D, R, W, T, true>(&gather, rows, write);
        } else {
            gather_rows::<D, R, W, T, false>(&gather, rows, write);
        }
    }
}

/// Every (active) cell's sample, row by row (axis 0 fastest: one index division per row, not
/// per cell), with the options as types.
fn gather_rows<const D: usize, R: Send, W, T, const STRESS: bool>(
    gather: &Gather<'_, D>,
    rows: impl ParallelIterator<Item = (usize, R)>,
    write: impl Fn(&mut R, usize, usize, CellSample<D>) + Sync,
) where
    W: IdwWeightKind,
    T: TransferFitKind,
{
    let (mesh, row) = (gather.ctx.mesh, gather.ctx.mesh.n[0]);
    rows.for_each(|(row_index, mut out_row)| {
        let row_idx = unravel_compact(mesh, row_index * row);
        let cols = match gather.ctx.active {
            Some(a) => a.cols(row_index, row),
            None => 0..row,
        };
        for i in cols {
            let mut idx = row_idx;
            idx[0] = i;
            let sample = gather.cell::<W, T, STRESS>(idx);
            write(&mut out_row, i, row_index * row + i, sample);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::MaterialModel;
    use crate::mesh::Vector;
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

    /// The gather without σ̄ (the adjoint force's step) gives the bytes of the gather with it in
    /// every value but σ̄, which it leaves zero, for each weight and fit: a jittered, strained
    /// disc of markers in void, next to walls and across a periodic face.
    #[test]
    fn leaving_out_the_stress_keeps_every_other_value() {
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
        let mats = [mat];
        fn check<W: IdwWeightKind, T: TransferFitKind>(
            mesh: &Mesh<2>,
            m: &Markers<2>,
            mats: &[Material],
        ) -> (usize, usize) {
            let options = TransferOptions {
                weight: W::OPTION,
                fit: T::OPTION,
                ..TransferOptions::default()
            };
            let blocks = neighbour_blocks(mesh, &options);
            let ctx = TransferContext {
                mesh,
                periodic: [true, false],
                options,
                volume_fraction: VolumeFraction::default(),
                markers_per_cell: 2,
                blocks: &blocks,
                active: None,
                stress: true,
            };
            let gather = Gather::new(&ctx, m, mats);
            let (mut solid, mut empty) = (0, 0);
            for k in 0..mesh.num_cells() {
                let idx = unravel_compact(mesh, k);
                let with = gather.cell::<W, T, true>(idx);
                let without = gather.cell::<W, T, false>(idx);
                assert_eq!(without.sigma_bar, Tensor::<2>::zeros(), "cell {idx:?}");
                let sigma_free = CellSample {
                    sigma_bar: Tensor::<2>::zeros(),
                    ..with
                };
                assert_eq!(
                    bits(&sigma_free),
                    bits(&without),
                    "cell {idx:?}, {options:?}"
                );
                solid += usize::from(with.phi > 0.5);
                empty += usize::from(!with.near);
                if with.phi > 0.99 {
                    assert!(
                        with.sigma_bar.norm() > 0.0,
                        "cell {idx:?}: no stress gathered"
                    );
                }
            }
            (solid, empty)
        }
        for (solid, empty) in [
            check::<Franke, Constant>(&mesh, &m, &mats),
            check::<Shepard, Constant>(&mesh, &m, &mats),
            check::<Franke, Linear>(&mesh, &m, &mats),
            check::<Shepard, Linear>(&mesh, &m, &mats),
        ] {
            assert!(
                solid > 10 && empty > 10,
                "{solid} solid, {empty} empty cells"
            );
        }
    }

    /// Each dispatch reaches the type of its option.
    #[test]
    fn dispatch_reaches_the_option_type() {
        struct Weight;
        impl WithIdwWeight for Weight {
            type Output = crate::scene::IdwWeight;
            fn run<W: IdwWeightKind>(self) -> crate::scene::IdwWeight {
                W::OPTION
            }
        }
        struct Fit;
        impl WithTransferFit for Fit {
            type Output = crate::scene::TransferFit;
            fn run<T: TransferFitKind>(self) -> crate::scene::TransferFit {
                T::OPTION
            }
        }
        use crate::scene::{IdwWeight, TransferFit};
        for w in [IdwWeight::Franke, IdwWeight::Shepard] {
            assert_eq!(w.dispatch(Weight), w);
        }
        for f in [TransferFit::Constant, TransferFit::Linear] {
            assert_eq!(f.dispatch(Fit), f);
        }
    }
}
