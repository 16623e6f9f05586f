//! Seeding the markers: a lattice of points per cell inside each body, jittered by a hash of the
//! global cell when the scene asks (so that the parts of a mesh seed the whole mesh's markers
//! bitwise), and the checks on the bodies made before anything is allocated.

use nalgebra::Matrix3;

use crate::material::Material;
use crate::mesh::{Mesh, Vector};
use crate::scene::{SceneError, ValidScene};

use super::{unravel_compact, Markers};

/// A number uniform in [−1, 1) from (seed, cell, marker, axis): splitmix64 over their mix.
pub(super) fn unit_hash(seed: u64, cell: usize, marker: usize, axis: usize) -> f64 {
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

impl<const D: usize> Markers<D> {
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
}
