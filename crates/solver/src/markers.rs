//! Lagrangian marker particles, stored struct-of-arrays and sorted by cell (docs/design.md §3, §6).
//!
//! Each marker carries its position `x`, reference position `X`, deformation gradient `F`
//! (embedded 3×3), reference volume `V0`, material, and the derived `ρ = ρ0/J`, Cauchy stress
//! `σ` (its D×D block, the part the momentum equation sees) and P-wave speed bound `c`.

use nalgebra::Matrix3;
use rayon::prelude::*;

use crate::material::{is_plane_strain, Material};
use crate::mesh::{Mesh, Tensor, Vector};
use crate::scene::{DensityHandling, SceneError, ValidScene};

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

/// The sort's scratch: per marker only the permutation and a visited flag; the reordering
/// moves the markers that changed place along the permutation's cycles, in place.
#[derive(Clone, Debug, Default)]
struct SortScratch {
    count: Vec<u32>,
    perm: Vec<u32>,
    visited: Vec<bool>,
    /// The non-trivial cycles of the permutation, concatenated; `cycle_start` delimits them.
    cycles: Vec<u32>,
    cycle_start: Vec<u32>,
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

/// Most bodies a scene may have: the marker's body (material) index is 16 bits.
pub const MAX_BODIES: usize = 1 << 16;

/// The seeding lattice: `per_axis^D` points per cell at sub-cell centres, each jittered by its
/// hash when the scene asks, placed by the global cell so that parts of a mesh agree.
pub(crate) struct Lattice<const D: usize> {
    pub origin: Vector<D>,
    pub h: Vector<D>,
    pub global_n: [usize; D],
    pub per_axis: usize,
    pub jitter: Option<crate::scene::MarkerJitter>,
}

impl<const D: usize> Lattice<D> {
    /// Points per cell.
    pub fn per_cell(&self) -> usize {
        self.per_axis.pow(D as u32)
    }

    /// Point `s` of the cell with global multi-index `idx` and global compact index `kg`.
    #[allow(non_snake_case)]
    pub fn point(&self, idx: [isize; D], kg: usize, s: usize) -> Vector<D> {
        let n = self.per_axis;
        let mut rem = s;
        let mut X = self.origin;
        for d in 0..D {
            let sub = rem % n;
            rem /= n;
            let jitter = match &self.jitter {
                Some(j) => j.fraction * unit_hash(j.seed, kg, s, d),
                None => 0.0,
            };
            X[d] += (idx[d] as f64 + (sub as f64 + 0.5 + jitter) / n as f64) * self.h[d];
        }
        X
    }

    /// Calls `f` with every lattice point of the cells that meet the box `[lo, hi)` (a point stays
    /// in its cell, jitter included) until `f` returns false.
    pub fn points_in(&self, lo: &Vector<D>, hi: &Vector<D>, mut f: impl FnMut(Vector<D>) -> bool) {
        let mut first = [0usize; D];
        let mut last = [0usize; D];
        for d in 0..D {
            let a = ((lo[d] - self.origin[d]) / self.h[d]).floor();
            let b = ((hi[d] - self.origin[d]) / self.h[d]).ceil();
            first[d] = a.clamp(0.0, self.global_n[d] as f64) as usize;
            last[d] = b.clamp(0.0, self.global_n[d] as f64) as usize;
            if first[d] >= last[d] {
                return;
            }
        }
        let mut idx = first;
        loop {
            let (mut kg, mut stride) = (0, 1);
            for d in 0..D {
                kg += idx[d] * stride;
                stride *= self.global_n[d];
            }
            let gi: [isize; D] = std::array::from_fn(|d| idx[d] as isize);
            for s in 0..self.per_cell() {
                if !f(self.point(gi, kg, s)) {
                    return;
                }
            }
            let mut d = 0;
            loop {
                idx[d] += 1;
                if idx[d] < last[d] {
                    break;
                }
                idx[d] = first[d];
                d += 1;
                if d == D {
                    return;
                }
            }
        }
    }
}

/// Checks what seeding would do to the bodies, before anything is allocated: at most
/// [`MAX_BODIES`] bodies, no two bodies sharing a lattice point (a marker belongs to one body;
/// the check looks only where the bounding boxes meet, found by a sweep along x), and every body
/// gets at least one marker.
pub fn check_bodies<const D: usize>(scene: &ValidScene<D>) -> Result<(), SceneError> {
    let bodies = &scene.bodies;
    if bodies.len() > MAX_BODIES {
        return Err(SceneError::new(
            "bodies",
            format!(
                "{} bodies; at most {MAX_BODIES} are allowed (a marker's body index is 16 bits)",
                bodies.len()
            ),
        ));
    }
    let lattice = Lattice {
        origin: scene.domain_min,
        h: scene.cell_size(),
        global_n: scene.cells,
        per_axis: scene.markers_per_cell,
        jitter: scene.marker_jitter,
    };
    let bounds: Vec<(Vector<D>, Vector<D>)> = bodies.iter().map(|b| b.shape.bounds()).collect();
    for (i, b) in bodies.iter().enumerate() {
        let mut found = false;
        lattice.points_in(&bounds[i].0, &bounds[i].1, |x| {
            found = b.shape.contains(&x);
            !found
        });
        if !found {
            return Err(SceneError::new(
                format!("bodies[{i}].shape"),
                format!(
                    "no marker falls inside it (markers sit {:?} m apart on the {}-per-cell lattice); make the body larger, the cells smaller or markers_per_cell larger",
                    (0..D).map(|d| lattice.h[d] / lattice.per_axis as f64).collect::<Vec<_>>(),
                    lattice.per_cell()
                ),
            ));
        }
    }
    let mut order: Vec<usize> = (0..bodies.len()).collect();
    order.sort_by(|&a, &b| bounds[a].0[0].total_cmp(&bounds[b].0[0]));
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if bounds[j].0[0] >= bounds[i].1[0] {
                break;
            }
            let lo = bounds[i].0.sup(&bounds[j].0);
            let hi = bounds[i].1.inf(&bounds[j].1);
            if (0..D).any(|d| lo[d] >= hi[d]) {
                continue;
            }
            let mut shared = None;
            lattice.points_in(&lo, &hi, |x| {
                if bodies[i].shape.contains(&x) && bodies[j].shape.contains(&x) {
                    shared = Some(x);
                }
                shared.is_none()
            });
            if let Some(x) = shared {
                let (a, b) = (i.min(j), i.max(j));
                return Err(SceneError::new(
                    format!("bodies[{b}].shape"),
                    format!(
                        "overlaps bodies[{a}] (the marker at {:?} would lie in both); bodies must not overlap: a marker belongs to one body",
                        x.as_slice()
                    ),
                ));
            }
        }
    }
    Ok(())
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

    /// Seeds `markers_per_cell^D` markers per cell on a regular sub-lattice inside each body
    /// (bodies do not overlap: [`check_bodies`] refuses scenes where they do), placed and
    /// deformed by the scene's initial condition when it has one.
    #[allow(non_snake_case)]
    pub fn seed(scene: &ValidScene<D>, mesh: &Mesh<D>, materials: &[Material]) -> Self {
        let mut m = Markers::default();
        let lattice = Lattice {
            origin: mesh.origin,
            h: mesh.h,
            global_n: mesh.global_n,
            per_axis: scene.markers_per_cell,
            jitter: scene.marker_jitter,
        };
        let per_cell = lattice.per_cell();
        let v0 = mesh.cell_volume() / per_cell as f64;
        for k in 0..mesh.num_cells() {
            let idx = unravel_compact(mesh, k);
            // Hash and place by the global cell, so that a part of a decomposed mesh seeds the
            // whole mesh's markers bitwise.
            let kg = mesh.global_compact(idx);
            let idx: [isize; D] = std::array::from_fn(|d| idx[d] as isize + mesh.offset[d]);
            for s in 0..per_cell {
                let X = lattice.point(idx, kg, s);
                if let Some(b) = scene.bodies.iter().position(|b| b.shape.contains(&X)) {
                    let (x, F) = match &scene.initial {
                        Some(ic) => ic.placement(&X),
                        None => (X, Matrix3::identity()),
                    };
                    m.push(x, X, F, v0, b as u16, &materials[b], scene.scheme.density);
                }
            }
        }
        m.shrink_to_fit();
        m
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
        // The reorder's buffers at their largest (every marker on a cycle) from the first sort:
        // a step never allocates (7 bytes per marker).
        reserve_total(&mut s.visited, n);
        reserve_total(&mut s.cycles, n);
        reserve_total(&mut s.cycle_start, n / 2 + 1);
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
        // new[j] = old[perm[j]]: walk each cycle of the permutation once.
        s.visited.clear();
        s.visited.resize(n, false);
        s.cycles.clear();
        s.cycle_start.clear();
        for i in 0..n {
            if s.visited[i] || s.perm[i] as usize == i {
                continue;
            }
            s.cycle_start.push(s.cycles.len() as u32);
            let mut j = i;
            while !s.visited[j] {
                s.visited[j] = true;
                s.cycles.push(j as u32);
                j = s.perm[j] as usize;
            }
        }
        s.cycle_start.push(s.cycles.len() as u32);
        let (cycles, starts) = (&s.cycles, &s.cycle_start);
        permute_cycles(&mut self.x, cycles, starts);
        permute_cycles(&mut self.X, cycles, starts);
        permute_cycles(&mut self.F, cycles, starts);
        permute_cycles(&mut self.V0, cycles, starts);
        permute_cycles(&mut self.volume, cycles, starts);
        permute_cycles(&mut self.rho, cycles, starts);
        permute_cycles(&mut self.c, cycles, starts);
        permute_cycles(&mut self.material, cycles, starts);
        permute_cycles(&mut self.sigma, cycles, starts);
        permute_cycles(&mut self.cell, cycles, starts);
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

/// Capacity for at least `n` elements in all.
fn reserve_total<T>(v: &mut Vec<T>, n: usize) {
    if v.capacity() < n {
        v.reserve_exact(n - v.len());
    }
}

/// `v ← v[perm]` in place along the permutation's cycles (`cycles[starts[c]..starts[c+1]]` is
/// the cycle j0 → perm[j0] → …): only the markers that change place move. The cycles are
/// disjoint, so they run in parallel; the result does not depend on the thread count.
fn permute_cycles<T: Copy + Send + Sync>(v: &mut [T], cycles: &[u32], starts: &[u32]) {
    let ncycles = starts.len().saturating_sub(1);
    let shared = SharedSlice(v.as_mut_ptr(), v.len());
    (0..ncycles).into_par_iter().for_each(|c| {
        let cycle = &cycles[starts[c] as usize..starts[c + 1] as usize];
        // SAFETY: the cycles are disjoint sets of indices < len, so no two tasks touch the same
        // element, and `v` outlives the loop.
        unsafe {
            let first = shared.read(cycle[0] as usize);
            for w in cycle.windows(2) {
                shared.write(w[0] as usize, shared.read(w[1] as usize));
            }
            shared.write(cycle[cycle.len() - 1] as usize, first);
        }
    });
}

/// A slice shared by tasks that write disjoint indices ([`permute_cycles`]).
struct SharedSlice<T>(*mut T, usize);

// SAFETY: used only for disjoint-index access from `permute_cycles`.
unsafe impl<T: Send> Send for SharedSlice<T> {}
unsafe impl<T: Send> Sync for SharedSlice<T> {}

impl<T: Copy> SharedSlice<T> {
    /// # Safety
    /// `i < len` and no other task writes index `i` concurrently.
    unsafe fn read(&self, i: usize) -> T {
        assert!(i < self.1);
        *self.0.add(i)
    }

    /// # Safety
    /// `i < len` and no other task reads or writes index `i` concurrently.
    unsafe fn write(&self, i: usize, x: T) {
        assert!(i < self.1);
        *self.0.add(i) = x;
    }
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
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
