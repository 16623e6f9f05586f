//! Marker seeding through `prescribed` faces (docs/design.md §4): material that the exact solution
//! carries into the domain is given markers with the exact state.
//!
//! Our construction (the paper has no inflow): the markers form columns normal to the face, one
//! per transverse lattice position. Each column remembers where its outermost marker would be
//! (`d`, the outward distance from the face, tracked with the exact velocity) and that marker's
//! reference coordinate. The next material point upstream lies one current lattice spacing
//! `s = F_nn s0` further out; once it has crossed into the domain it becomes a marker with the exact
//! F, and the column moves on. Exact for the homogeneous states it is used with.

use nalgebra::Matrix3;

use crate::markers::Markers;
use crate::material::Material;
use crate::mesh::{Mesh, Vector};
use crate::scene::{DensityHandling, StateFn};

#[derive(Clone, Debug)]
struct Column<const D: usize> {
    /// A point of the column (its normal coordinate is irrelevant).
    x: Vector<D>,
    /// Outward distance from the face of the outermost marker (negative: inside).
    d: f64,
    /// Reference normal coordinate of that marker.
    reference: f64,
}

/// Seeding state of one prescribed face.
#[derive(Clone)]
pub struct InflowFace<const D: usize> {
    axis: usize,
    /// +1 for the max face, −1 for the min face.
    normal: f64,
    face_coordinate: f64,
    s0: f64,
    v0: f64,
    material: u16,
    columns: Vec<Column<D>>,
    state: StateFn<D>,
}

impl<const D: usize> InflowFace<D> {
    /// Builds the columns from the markers present at t = 0 (one per distinct transverse position).
    pub fn new(
        mesh: &Mesh<D>,
        axis: usize,
        side: usize,
        markers_per_cell: usize,
        markers: &Markers<D>,
        state: StateFn<D>,
    ) -> Self {
        let normal = if side == 0 { -1.0 } else { 1.0 };
        let face_coordinate = mesh.origin[axis]
            + if side == 0 {
                0.0
            } else {
                mesh.global_n[axis] as f64 * mesh.h[axis]
            };
        let s0 = mesh.h[axis] / markers_per_cell as f64;
        let mut by_column: std::collections::BTreeMap<Vec<i64>, Column<D>> = Default::default();
        for i in 0..markers.len() {
            let x = markers.x[i];
            let key: Vec<i64> = (0..D)
                .filter(|&d| d != axis)
                .map(|d| {
                    ((x[d] - mesh.origin[d]) / mesh.h[d] * markers_per_cell as f64 * 2.0).round()
                        as i64
                })
                .collect();
            let d = (x[axis] - face_coordinate) * normal;
            let col = by_column.entry(key).or_insert(Column {
                x,
                d: f64::NEG_INFINITY,
                reference: 0.0,
            });
            if d > col.d {
                *col = Column {
                    x,
                    d,
                    reference: markers.X[i][axis],
                };
            }
        }
        Self {
            axis,
            normal,
            face_coordinate,
            s0,
            v0: mesh.cell_volume() / (markers_per_cell as f64).powi(D as i32),
            material: 0,
            columns: by_column.into_values().collect(),
            state,
        }
    }

    /// Advances the columns over [t, t + dt] and appends the markers that entered.
    /// Returns the mass seeded at the positions `counts` accepts (a part of a decomposed mesh
    /// counts only what lands in its own cells).
    #[allow(non_snake_case)]
    pub fn seed(
        &mut self,
        t: f64,
        dt: f64,
        markers: &mut Markers<D>,
        materials: &[Material],
        density: DensityHandling,
        counts: &dyn Fn(&Vector<D>) -> bool,
    ) -> f64 {
        let mut mass = 0.0;
        let mat = materials[self.material as usize];
        for col in &mut self.columns {
            let mut x = col.x;
            x[self.axis] = self.face_coordinate + col.d * self.normal;
            // Midpoint rule for the column's own motion.
            let v0 = (self.state)(&x, t).v[self.axis] * self.normal;
            let mut xm = x;
            xm[self.axis] += 0.5 * dt * v0 * self.normal;
            col.d += dt * (self.state)(&xm, t + 0.5 * dt).v[self.axis] * self.normal;
            loop {
                let mut xo = col.x;
                xo[self.axis] = self.face_coordinate + col.d * self.normal;
                let F: Matrix3<f64> = (self.state)(&xo, t + dt).F;
                let s = F[(self.axis, self.axis)] * self.s0;
                let d_new = col.d + s;
                if !(d_new < 0.0 && s > 0.0) {
                    break;
                }
                let mut xn = col.x;
                xn[self.axis] = self.face_coordinate + d_new * self.normal;
                let Fn = (self.state)(&xn, t + dt).F;
                let mut X = col.x;
                col.reference += self.s0 * self.normal;
                X[self.axis] = col.reference;
                markers.push(xn, X, Fn, self.v0, self.material, &mat, density);
                if counts(&xn) {
                    mass += mat.rho0 * self.v0;
                }
                col.d = d_new;
            }
        }
        mass
    }
}
