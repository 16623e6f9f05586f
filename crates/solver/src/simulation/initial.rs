//! The initial mesh state: the first transfer, the solid status and the initial velocity.

use crate::extension::CellStatus;
use crate::markers::{unravel_compact, Markers};
use crate::mesh::{Mesh, Vector};
use crate::par;
use crate::scene::DensityHandling;

use super::Simulation;

impl<const D: usize> Simulation<D> {
    /// Initial mesh state: transfer, solid status, velocity from the initial condition (or the
    /// body of the nearest marker), mesh density for `mesh_density`.
    pub(crate) fn initialise_mesh(&mut self) {
        self.state.markers.sort_by_cell(&self.setup.mesh);
        self.update_active();
        // The carried density starts as the markers' (φ ρ̄, or φ ρ̄0 when incompressible).
        let handling = self.setup.scene.scheme.density;
        self.transfer(if handling.carries_density() {
            DensityHandling::Compressible
        } else {
            handling
        });
        self.classify();
        if handling.carries_density() {
            for (k, p) in self.setup.mesh.interior_cells().enumerate() {
                self.state.rho_carried[k] = self.fields.rho[p];
            }
        }
        let mesh = &self.setup.mesh;
        for (k, p) in mesh.interior_cells().enumerate() {
            if self.fields.status[p] != CellStatus::Solid {
                continue;
            }
            let x = mesh.centre_wrapped(p, &self.setup.field_wrap);
            self.state.v[p] = match &self.setup.scene.initial {
                Some(ic) => ic.velocity(&x),
                None => {
                    // The velocity (uniform or a field) of the body owning the nearest marker.
                    nearest_marker(mesh, &self.state.markers, unravel_compact(mesh, k), &x)
                        .map(|i| {
                            let b =
                                &self.setup.scene.bodies[self.state.markers.material[i] as usize];
                            match &b.velocity_field {
                                Some(f) => f(&x, 0.0),
                                None => b.velocity,
                            }
                        })
                        .unwrap_or_else(Vector::<D>::zeros)
                }
            };
        }
        self.impose_velocity_boundaries(0.0);
        let max_v = par::max(self.setup.mesh.num_cells(), |k| {
            if self.owns_cell(k) {
                self.state.v[self.setup.mesh.padded(k)].norm()
            } else {
                0.0
            }
        });
        let max_c = par::max(self.state.markers.len(), |i| {
            if self.owns_cell(self.state.markers.cell[i] as usize) {
                self.state.markers.c[i]
            } else {
                0.0
            }
        });
        self.state.signal_speed = max_v.max(0.0) + max_c.max(0.0);
        self.state.initial_signal_speed = self.state.signal_speed;
        if !self.part.is_part() {
            // The reference record: never an error (see `Watchdog::observe`).
            let _reference = self.push_history(self.diagnostics_now(0.0));
        }
    }
}

/// boxes of cells around `cell` until the box holds a marker, then the box that can hold any
/// closer one: the same answer as a search over all markers, without its O(cells × markers).
pub(super) fn nearest_marker<const D: usize>(
    mesh: &Mesh<D>,
    markers: &Markers<D>,
    cell: [usize; D],
    x: &Vector<D>,
) -> Option<usize> {
    let in_box = |r: usize| {
        let lo: [usize; D] = std::array::from_fn(|d| cell[d].saturating_sub(r));
        let hi: [usize; D] = std::array::from_fn(|d| (cell[d] + r).min(mesh.n[d] - 1));
        let span: [usize; D] = std::array::from_fn(|d| hi[d] - lo[d] + 1);
        let total: usize = span.iter().product();
        let mut best: Option<(f64, usize)> = None;
        for b in 0..total {
            let mut rem = b;
            let idx: [usize; D] = std::array::from_fn(|d| {
                let i = lo[d] + rem % span[d];
                rem /= span[d];
                i
            });
            let kc = mesh.compact(idx);
            for i in markers.cell_start[kc] as usize..markers.cell_start[kc + 1] as usize {
                let d2 = (markers.x[i] - x).norm_squared();
                if best.is_none_or(|(bd, bi)| d2.total_cmp(&bd).then(i.cmp(&bi)).is_lt()) {
                    best = Some((d2, i));
                }
            }
        }
        best
    };
    let reach = mesh.n.iter().copied().max().unwrap_or(1);
    let mut r = 0;
    loop {
        if let Some((d2, _)) = in_box(r) {
            // Every marker outside the box of radius R cells is at least (R + 1/2) h_min away.
            let cover = (d2.sqrt() / mesh.h_min() + 1.0).ceil() as usize;
            return in_box(cover.max(r)).map(|(_, i)| i);
        }
        if r >= reach {
            return None;
        }
        r += 1;
    }
}

#[cfg(test)]
mod nearest_tests {
    use super::*;
    use crate::material::{Material, MaterialModel};
    use nalgebra::Matrix3;

    /// The box search finds the same marker as a search over all markers, ties included, for
    /// clustered markers and points far from any of them.
    #[test]
    fn nearest_marker_matches_brute_force() {
        let mesh = Mesh::<2>::new([12, 9], Vector::<2>::zeros(), Vector::<2>::new(0.1, 0.15));
        let mat = Material::new(MaterialModel::Hookean, 1.0e6, 0.3, 1000.0).unwrap();
        let mut m = Markers::<2>::default();
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..40 {
            // A cluster in one corner, and two markers at the same place (a tie).
            let x = Vector::<2>::new(0.3 * rnd(), 0.4 * rnd());
            m.push(
                x,
                x,
                Matrix3::identity(),
                1.0,
                0,
                &mat,
                DensityHandling::Compressible,
            );
        }
        for _ in 0..2 {
            let x = Vector::<2>::new(1.05, 1.2);
            m.push(
                x,
                x,
                Matrix3::identity(),
                1.0,
                0,
                &mat,
                DensityHandling::Compressible,
            );
        }
        m.sort_by_cell(&mesh);
        for (k, p) in mesh.interior_cells().enumerate() {
            let x = mesh.centre_of(p);
            let brute = (0..m.len()).min_by(|&a, &b| {
                let da = (m.x[a] - x).norm_squared();
                let db = (m.x[b] - x).norm_squared();
                da.total_cmp(&db).then(a.cmp(&b))
            });
            assert_eq!(
                nearest_marker(&mesh, &m, unravel_compact(&mesh, k), &x),
                brute,
                "cell {k}"
            );
        }
        let empty = Markers::<2>::default();
        let mut e = empty.clone();
        e.sort_by_cell(&mesh);
        assert_eq!(
            nearest_marker(&mesh, &e, [0, 0], &mesh.centre_of(mesh.padded(0))),
            None
        );
    }
}
