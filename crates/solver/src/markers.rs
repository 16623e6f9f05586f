//! Lagrangian marker particles, stored struct-of-arrays and sorted by cell (DESIGN.md §3, §6).
//!
//! Each marker carries its position `x`, reference position `X`, deformation gradient `F`
//! (embedded 3×3), reference volume `V0`, material, and the derived `ρ = ρ0/J`, Cauchy stress
//! `σ` (its D×D block, the part the momentum equation sees) and P-wave speed bound `c`.

use nalgebra::Matrix3;
use rayon::prelude::*;

use crate::material::Material;
use crate::mesh::{Mesh, Tensor, Vector};
use crate::scene::{DensityHandling, ValidScene};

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
    scratch: SortScratch<D>,
}

#[derive(Clone, Debug, Default)]
#[allow(non_snake_case)]
struct SortScratch<const D: usize> {
    count: Vec<u32>,
    perm: Vec<u32>,
    x: Vec<Vector<D>>,
    X: Vec<Vector<D>>,
    F: Vec<Matrix3<f64>>,
    f64s: Vec<f64>,
    material: Vec<u16>,
    sigma: Vec<Tensor<D>>,
    cell: Vec<u32>,
}

/// A number uniform in [−1, 1) from (seed, cell, marker, axis): splitmix64 over their mix.
fn unit_hash(seed: u64, cell: usize, marker: usize, axis: usize) -> f64 {
    let mut z = seed
        ^ (cell as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (marker as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (axis as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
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

    /// Appends one marker and evaluates its derived state.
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
        let (rho, sigma, c) = derived_state(&F, material, density);
        self.x.push(x);
        self.X.push(X);
        self.F.push(F);
        self.V0.push(V0);
        self.material.push(material_index);
        self.rho.push(rho);
        self.sigma.push(sigma);
        self.c.push(c);
        self.cell.push(0);
    }

    /// Seeds `markers_per_cell^D` markers per cell on a regular sub-lattice inside each body (the
    /// first body containing a lattice point owns it), placed and deformed by the scene's initial
    /// condition when it has one.
    #[allow(non_snake_case)]
    pub fn seed(scene: &ValidScene<D>, mesh: &Mesh<D>, materials: &[Material]) -> Self {
        let mut m = Markers::default();
        let n = scene.markers_per_cell;
        let per_cell = n.pow(D as u32);
        let v0 = mesh.cell_volume() / per_cell as f64;
        for k in 0..mesh.num_cells() {
            let idx = unravel_compact(mesh, k);
            for s in 0..per_cell {
                let mut rem = s;
                let mut X = mesh.origin;
                for d in 0..D {
                    let sub = rem % n;
                    rem /= n;
                    let jitter = match &scene.marker_jitter {
                        Some(j) => j.fraction * unit_hash(j.seed, k, s, d),
                        None => 0.0,
                    };
                    X[d] += (idx[d] as f64 + (sub as f64 + 0.5 + jitter) / n as f64) * mesh.h[d];
                }
                if let Some(b) = scene.bodies.iter().position(|b| b.shape.contains(&X)) {
                    let (x, F) = match &scene.initial {
                        Some(ic) => ic.placement(&X),
                        None => (X, Matrix3::identity()),
                    };
                    m.push(x, X, F, v0, b as u16, &materials[b], scene.scheme.density);
                }
            }
        }
        m
    }

    /// Recomputes each marker's cell and reorders all arrays by cell (a stable counting sort), so
    /// gathers read contiguous memory and `cell_start` indexes the markers of every cell. The
    /// cells and the reordering run in parallel (a gather by the permutation, the same for any
    /// thread count); when no marker changed place in the order, nothing is moved.
    pub fn sort_by_cell(&mut self, mesh: &Mesh<D>) {
        let ncell = mesh.num_cells();
        let n = self.len();
        {
            let x = &self.x;
            self.cell
                .par_iter_mut()
                .enumerate()
                .for_each(|(i, c)| *c = mesh.compact(mesh.cell_of(&x[i])) as u32);
        }
        let s = &mut self.scratch;
        s.count.clear();
        s.count.resize(ncell + 1, 0);
        for &c in &self.cell {
            s.count[c as usize + 1] += 1;
        }
        for k in 0..ncell {
            s.count[k + 1] += s.count[k];
        }
        self.cell_start.clear();
        self.cell_start.extend_from_slice(&s.count);
        s.perm.resize(n, 0);
        let mut identity = true;
        for i in 0..n {
            let c = self.cell[i] as usize;
            let to = s.count[c] as usize;
            identity &= to == i;
            s.perm[to] = i as u32;
            s.count[c] += 1;
        }
        if identity {
            return;
        }
        let perm = &s.perm;
        permute(&mut self.x, perm, &mut s.x);
        permute(&mut self.X, perm, &mut s.X);
        permute(&mut self.F, perm, &mut s.F);
        permute(&mut self.V0, perm, &mut s.f64s);
        permute(&mut self.rho, perm, &mut s.f64s);
        permute(&mut self.c, perm, &mut s.f64s);
        permute(&mut self.material, perm, &mut s.material);
        permute(&mut self.sigma, perm, &mut s.sigma);
        permute(&mut self.cell, perm, &mut s.cell);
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

/// ρ, σ (D×D) and c of a marker with deformation F.
#[allow(non_snake_case)]
#[inline]
pub fn derived_state<const D: usize>(
    F: &Matrix3<f64>,
    material: &Material,
    density: DensityHandling,
) -> (f64, Tensor<D>, f64) {
    let J = F.determinant();
    let rho = match density {
        DensityHandling::Incompressible => material.rho0,
        _ => material.rho0 / J,
    };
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

/// `v ← v[perm]`, gathered in parallel into `scratch` (which keeps its capacity) and swapped.
fn permute<T: Copy + Send + Sync>(v: &mut Vec<T>, perm: &[u32], scratch: &mut Vec<T>) {
    let Some(&first) = v.first() else {
        return;
    };
    scratch.resize(perm.len(), first);
    let src = &*v;
    scratch
        .par_iter_mut()
        .zip(perm.par_iter())
        .for_each(|(o, &p)| *o = src[p as usize]);
    std::mem::swap(v, scratch);
}
