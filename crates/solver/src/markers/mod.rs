//! Lagrangian marker particles, stored struct-of-arrays and sorted by cell (docs/design.md §3, §6).
//!
//! Each marker carries its position `x`, reference position `X`, deformation gradient `F`
//! (embedded 3×3), reference volume `V0`, material, and the derived `ρ = ρ0/J`, Cauchy stress
//! `σ` (its D×D block, the part the momentum equation sees) and P-wave speed bound `c`. Seeding
//! is `seed.rs`, the sort by cell `sort.rs`.

use nalgebra::Matrix3;

use crate::material::{is_plane_strain, Material};
use crate::mesh::{Mesh, Tensor, Vector};
use crate::scene::DensityHandling;

mod seed;
mod sort;

pub use self::seed::{check_bodies, MAX_BODIES};
use self::sort::SortScratch;

/// Markers, struct-of-arrays.
#[derive(Clone, Debug, Default)]
#[allow(non_snake_case)]
pub struct Markers<const D: usize> {
    /// Current positions x (m).
    pub x: Vec<Vector<D>>,
    /// Reference positions X (m); displacement is x − X.
    pub X: Vec<Vector<D>>,
    /// Deformation gradients F (embedded 3×3).
    pub F: Vec<Matrix3<f64>>,
    /// Reference volumes V0 (m^D).
    pub V0: Vec<f64>,
    /// Current volumes `J V0 = det(F) V0` (m^D), kept with F (the transfer's volume fraction
    /// reads it nine times per marker in 2D).
    pub volume: Vec<f64>,
    /// Material index into the simulation's material table.
    pub material: Vec<u16>,
    /// Density ρ = ρ0 / J (kg/m³), or ρ0 under incompressible density handling.
    pub rho: Vec<f64>,
    /// Cauchy stress, D×D block (Pa).
    pub sigma: Vec<Tensor<D>>,
    /// P-wave speed bound c (m/s).
    pub c: Vec<f64>,
    /// Compact index of the cell containing x.
    pub cell: Vec<u32>,
    /// `cell_start[k]..cell_start[k+1]` are the markers of cell k after [`Markers::sort_by_cell`].
    pub cell_start: Vec<u32>,
    scratch: SortScratch,
}

/// The D×D block of a 3×3 tensor.
#[inline]
pub fn block<const D: usize>(m: &Matrix3<f64>) -> Tensor<D> {
    Tensor::<D>::from_fn(|i, j| m[(i, j)])
}

/// A 3×3 tensor with the D×D block `t` and zeros elsewhere.
#[inline]
pub fn embed<const D: usize>(t: &Tensor<D>) -> Matrix3<f64> {
    let mut m = Matrix3::zeros();
    for i in 0..D {
        for j in 0..D {
            m[(i, j)] = t[(i, j)];
        }
    }
    m
}

impl<const D: usize> Markers<D> {
    /// Number of markers.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no markers.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Room for `additional` more markers in every list.
    pub fn reserve(&mut self, additional: usize) {
        self.x.reserve(additional);
        self.X.reserve(additional);
        self.F.reserve(additional);
        self.V0.reserve(additional);
        self.volume.reserve(additional);
        self.material.reserve(additional);
        self.rho.reserve(additional);
        self.sigma.reserve(additional);
        self.c.reserve(additional);
        self.cell.reserve(additional);
    }

    /// Appends one marker and evaluates its derived state (current volume, ρ, σ, c) from F.
    #[allow(clippy::too_many_arguments)]
    #[allow(non_snake_case)]
    pub fn push(
        &mut self,
        x: Vector<D>,
        X: Vector<D>,
        F: Matrix3<f64>,
        V0: f64,
        material_index: u16,
        material: &Material,
        density: DensityHandling,
    ) {
        let J = F.determinant();
        let (rho, sigma, c) = derived_state(&F, J, material, density.traits().marker_density);
        self.x.push(x);
        self.X.push(X);
        self.F.push(F);
        self.V0.push(V0);
        self.volume.push(J * V0);
        self.material.push(material_index);
        self.rho.push(rho);
        self.sigma.push(sigma);
        self.c.push(c);
        self.cell.push(0);
    }

    /// Drops the spare capacity of the marker arrays (pushing one by one leaves up to half).
    pub fn shrink_to_fit(&mut self) {
        self.x.shrink_to_fit();
        self.X.shrink_to_fit();
        self.F.shrink_to_fit();
        self.V0.shrink_to_fit();
        self.volume.shrink_to_fit();
        self.material.shrink_to_fit();
        self.rho.shrink_to_fit();
        self.sigma.shrink_to_fit();
        self.c.shrink_to_fit();
        self.cell.shrink_to_fit();
    }

    /// Heap bytes held by the marker arrays, `cell_start` excluded (it is per cell): the state
    /// itself and, separately, the sort's scratch (capacities, not lengths).
    pub fn heap_bytes(&self) -> (usize, usize) {
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        let state = b(&self.x)
            + b(&self.X)
            + b(&self.F)
            + b(&self.V0)
            + b(&self.volume)
            + b(&self.material)
            + b(&self.rho)
            + b(&self.sigma)
            + b(&self.c)
            + b(&self.cell);
        let s = &self.scratch;
        let scratch = b(&s.perm) + b(&s.visited) + b(&s.cycles) + b(&s.cycle_start);
        (state, scratch)
    }

    /// Heap bytes of the per-cell index (`cell_start` and the sort's count).
    pub fn cell_index_bytes(&self) -> usize {
        (self.cell_start.capacity() + self.scratch.count.capacity()) * std::mem::size_of::<u32>()
    }

    /// Removes the markers for which `remove[i]` is true, keeping the order of the rest.
    pub fn remove_flagged(&mut self, remove: &[bool]) {
        fn retain<T: Copy>(v: &mut Vec<T>, remove: &[bool]) {
            let mut k = 0;
            for i in 0..v.len() {
                if !remove[i] {
                    v[k] = v[i];
                    k += 1;
                }
            }
            v.truncate(k);
        }
        retain(&mut self.x, remove);
        retain(&mut self.X, remove);
        retain(&mut self.F, remove);
        retain(&mut self.V0, remove);
        retain(&mut self.volume, remove);
        retain(&mut self.material, remove);
        retain(&mut self.rho, remove);
        retain(&mut self.sigma, remove);
        retain(&mut self.c, remove);
        retain(&mut self.cell, remove);
    }

    /// Mass of marker i, ρ0 V0 (kg, or kg/m^(3−D) per unit out-of-plane extent).
    #[inline]
    pub fn mass(&self, i: usize, materials: &[Material]) -> f64 {
        materials[self.material[i] as usize].rho0 * self.V0[i]
    }
}

/// ρ, σ (D×D) and c of a marker with deformation F and `J = det F` (computed once by the caller,
/// which also needs it for the volume or checks it). A 2D plane-strain F with the neo-Hookean
/// model takes the 2×2 path ([`Material::plane_neo_hookean`], the same bits).
#[allow(non_snake_case)]
#[inline(always)]
pub fn derived_state<const D: usize>(
    F: &Matrix3<f64>,
    J: f64,
    material: &Material,
    marker_density: fn(f64, f64) -> f64,
) -> (f64, Tensor<D>, f64) {
    let rho = marker_density(material.rho0, J);
    if D == 2 && is_plane_strain(F) {
        if let Some(([s00, s01, s11], c)) = material.plane_neo_hookean(F, J) {
            let sigma = Tensor::<D>::from_fn(|i, j| match (i, j) {
                (0, 0) => s00,
                (1, 1) => s11,
                _ => s01,
            });
            return (rho, sigma, c);
        }
    }
    let (sigma, c) = material.stress_and_wave_speed(F);
    (rho, block::<D>(&sigma), c)
}

/// Interior multi-index of a compact index.
#[inline]
pub fn unravel_compact<const D: usize>(mesh: &Mesh<D>, k: usize) -> [usize; D] {
    let mut idx = [0; D];
    let mut rem = k;
    for d in 0..D {
        idx[d] = rem % mesh.n[d];
        rem /= mesh.n[d];
    }
    idx
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::seed::unit_hash;
    use super::*;
    use crate::material::MaterialModel;

    /// The sort orders markers by cell, keeps the original order within a cell (stable), and
    /// carries every field along; a second sort changes nothing. Checked against a plain
    /// stable sort of the indices, on 1 and 2 threads.
    #[test]
    fn sort_is_a_stable_sort_by_cell_carrying_every_field() {
        let mesh = Mesh::<2>::new([7, 5], Vector::<2>::zeros(), Vector::<2>::new(0.1, 0.2));
        let mat = Material::new(MaterialModel::NeoHookean, 1.0e6, 0.3, 1000.0).unwrap();
        let mut m = Markers::<2>::default();
        let n = 300;
        for i in 0..n {
            let x = Vector::<2>::new(
                0.7 * (0.5 + 0.5 * unit_hash(1, i, 0, 0)),
                1.0 * (0.5 + 0.5 * unit_hash(1, i, 0, 1)),
            );
            let F = Matrix3::identity() * (1.0 + 1e-3 * i as f64);
            m.push(
                x,
                x * 2.0,
                F,
                i as f64,
                (i % 3) as u16,
                &mat,
                DensityHandling::Compressible,
            );
        }
        let cell_of = |x: &Vector<2>| mesh.compact(mesh.cell_of(x));
        let mut expected: Vec<usize> = (0..n).collect();
        expected.sort_by_key(|&i| cell_of(&m.x[i]));
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut s = m.clone();
            pool.install(|| s.sort_by_cell(&mesh));
            for (j, &i) in expected.iter().enumerate() {
                assert_eq!(s.x[j], m.x[i]);
                assert_eq!(s.X[j], m.X[i]);
                assert_eq!(s.F[j], m.F[i]);
                assert_eq!(s.V0[j], m.V0[i]);
                assert_eq!(s.volume[j], m.volume[i]);
                assert_eq!(s.material[j], m.material[i]);
                assert_eq!(s.rho[j], m.rho[i]);
                assert_eq!(s.sigma[j], m.sigma[i]);
                assert_eq!(s.c[j], m.c[i]);
                assert_eq!(s.cell[j] as usize, cell_of(&m.x[i]));
            }
            for k in 0..mesh.num_cells() {
                for j in s.cell_start[k] as usize..s.cell_start[k + 1] as usize {
                    assert_eq!(s.cell[j] as usize, k);
                }
            }
            let once = s.x.clone();
            pool.install(|| s.sort_by_cell(&mesh));
            assert_eq!(s.x, once);
        }
    }
}
