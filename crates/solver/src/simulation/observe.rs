//! What a caller reads: diagnostics, cell fields, memory, accessors.

use nalgebra::Matrix3;

use crate::diagnostics::{Diagnostics, MemoryUse, PhaseTimes};
use crate::markers::Markers;
use crate::material::Material;
use crate::mesh::{Mesh, Tensor, Vector};
use crate::par;
use crate::scene::{BodyForce, ValidScene};
use crate::transfer::{markers_to_mesh, CellSample};

use super::{CellFields, Simulation};

impl<const D: usize> Simulation<D> {
    /// The mesh velocity of every interior cell, in compact order (m/s).
    pub fn cell_velocities(&self) -> Vec<Vector<D>> {
        self.setup
            .mesh
            .interior_cells()
            .map(|p| self.state.v[p])
            .collect()
    }

    /// Whether to skip the passes a scene does not need (on by default): the cells outside the
    /// active set (far from every marker, [`crate::active`]) in every per-cell pass, and the void
    /// band's classification and the velocity and gradient extensions when every cell is solid,
    /// the cells' σ under the adjoint force, and the residual field of the `ab2` step (fused
    /// into the time update in 2D and 3D). Off only to measure what skipping saves (`cargo bench
    /// --bench skip`); the results are the same bit for bit either way (`tests/skip.rs`).
    pub fn set_skip_unneeded(&mut self, on: bool) {
        self.scratch.residual.force_current = false;
        self.setup.skip_unneeded = on;
        self.size_step_scratch();
    }

    /// Whether the last transfer found every cell solid and so skipped the void band's
    /// classification and the extensions (see [`Simulation::set_skip_unneeded`]).
    pub fn band_skipped(&self) -> bool {
        self.scratch.band.extension.all_solid
    }

    /// Cells in the active set of the last transfer (every cell with
    /// [`Simulation::set_skip_unneeded`] off; see [`crate::active`]).
    pub fn active_cells(&self) -> usize {
        self.scratch.band.extension.active.count()
    }

    /// Heap bytes of the simulation's structures, by what they scale with (capacities).
    pub fn memory(&self) -> MemoryUse {
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        let (marker_state, marker_scratch) = self.state.markers.heap_bytes();
        let cells = b(&self.fields.rho)
            + b(&self.state.v)
            + b(&self.fields.sigma)
            + b(&self.fields.c)
            + b(&self.fields.status)
            + b(&self.scratch.markers.grad_v)
            + b(&self.fields.near)
            + b(&self.scratch.residual.values)
            + self.scratch.update.fused.heap_bytes()
            + self.state.ab2_history.heap_bytes()
            + b(&self.scratch.update.half)
            + b(&self.state.rho_carried)
            + b(&self.scratch.band.status)
            + self.scratch.band.extension.heap_bytes()
            + b(&self.setup.is_ghost)
            + b(&self.scratch.residual.force)
            + self.setup.mesh.index_bytes()
            + self.scratch.residual.adjoint.heap_bytes()
            + self.setup.ghosts.heap_bytes()
            + self.setup.periodic.heap_bytes()
            + self.state.markers.cell_index_bytes();
        let other = b(&self.setup.region_cells.cells)
            + b(&self.scratch.markers.remove)
            + b(&self.setup.transfer_blocks)
            + b(&self.state.history);
        MemoryUse {
            marker_state,
            marker_scratch: marker_scratch + self.scratch.residual.adjoint.marker_bytes(),
            cells,
            other,
        }
    }

    /// Diagnostics at the current state (mesh quantities from the last transfer).
    pub fn diagnostics_now(&self, dt: f64) -> Diagnostics {
        let mesh = &self.setup.mesh;
        let vc = mesh.cell_volume();
        let m = &self.state.markers;
        let handling = self.setup.scene.scheme.density;
        // The start density of the last transfer (the carried one for `mesh_density`).
        let rho_cell = |k: usize| {
            if handling.carries_density() {
                self.state.rho_carried[k]
            } else {
                self.fields.rho[mesh.padded(k)]
            }
        };
        let nc = mesh.num_cells();
        // A part's own cells and markers (by the cell they are in now); all of a whole mesh's.
        let owned = self.part.owned_mask();
        let own_marker: Vec<bool> = match owned {
            None => Vec::new(),
            Some(o) => {
                m.x.iter()
                    .map(|x| o[mesh.compact(mesh.cell_of(x))])
                    .collect()
            }
        };
        let cell_in = |k: usize| owned.is_none_or(|o| o[k]);
        let marker_in = |i: usize| own_marker.is_empty() || own_marker[i];
        let cell_sum = |f: &(dyn Fn(usize) -> f64 + Sync)| {
            par::sum(nc, |k| if cell_in(k) { f(k) } else { 0.0 })
        };
        let marker_sum = |f: &(dyn Fn(usize) -> f64 + Sync)| {
            par::sum(m.len(), |i| if marker_in(i) { f(i) } else { 0.0 })
        };
        let j_or = |i: usize, none: f64| {
            if marker_in(i) {
                m.F[i].determinant()
            } else {
                none
            }
        };
        let momentum: Vec<f64> = (0..D)
            .map(|d| cell_sum(&|k| rho_cell(k) * self.state.v[mesh.padded(k)][d]) * vc)
            .collect();
        Diagnostics {
            step: self.state.step,
            time: self.state.time,
            dt,
            markers: (0..m.len()).filter(|&i| marker_in(i)).count(),
            marker_mass: marker_sum(&|i| m.mass(i, &self.setup.materials)),
            mesh_mass: cell_sum(&rho_cell) * vc,
            momentum,
            kinetic_energy: 0.5
                * vc
                * cell_sum(&|k| rho_cell(k) * self.state.v[mesh.padded(k)].norm_squared()),
            strain_energy: marker_sum(&|i| {
                m.V0[i]
                    * self.setup.materials[m.material[i] as usize].strain_energy_density(&m.F[i])
            }),
            potential_energy: match &self.setup.scene.body_force {
                BodyForce::None => 0.0,
                BodyForce::Uniform(g) => {
                    -marker_sum(&|i| m.mass(i, &self.setup.materials) * g.dot(&(m.x[i] - m.X[i])))
                }
                BodyForce::Field(_) => f64::NAN,
            },
            min_j: par::min(m.len(), |i| j_or(i, f64::INFINITY)),
            max_j: par::max(m.len(), |i| j_or(i, f64::NEG_INFINITY)),
            max_speed: par::max(nc, |k| {
                if cell_in(k) {
                    self.state.v[mesh.padded(k)].norm()
                } else {
                    0.0
                }
            }),
            inflow_mass: self.state.inflow_mass,
            outflow_mass: self.state.outflow_mass,
        }
    }

    /// Cell fields at the current time: a fresh transfer of the current markers (so density and
    /// stress belong to the same time as the velocity).
    pub fn cell_fields(&self) -> CellFields<D> {
        let mesh = &self.setup.mesh;
        let mut markers = self.state.markers.clone();
        markers.sort_by_cell(mesh);
        let ctx = self.transfer_context();
        let mut samples = vec![CellSample::default(); mesh.num_cells()];
        markers_to_mesh(&ctx, &markers, &self.setup.materials, &mut samples);
        let handling = self.setup.scene.scheme.density;
        let vf = self.setup.scene.scheme.void_fraction;
        CellFields {
            x: mesh.interior_cells().map(|p| mesh.centre_of(p)).collect(),
            phi: samples.iter().map(|s| s.phi).collect(),
            rho: samples
                .iter()
                .enumerate()
                .map(|(k, s)| {
                    let carried = self.state.rho_carried.get(k).copied().unwrap_or(0.0);
                    handling.start_density(s, carried)
                })
                .collect(),
            v: mesh.interior_cells().map(|p| self.state.v[p]).collect(),
            sigma: samples
                .iter()
                .map(|s| {
                    if s.phi >= vf {
                        s.sigma_bar * s.phi
                    } else {
                        Tensor::<D>::zeros()
                    }
                })
                .collect(),
            solid: samples.iter().map(|s| s.phi >= vf).collect(),
            j: samples
                .iter()
                .map(|s| {
                    if s.rho_bar > 0.0 {
                        s.rho0_bar / s.rho_bar
                    } else {
                        f64::NAN
                    }
                })
                .collect(),
        }
    }

    /// The markers (positions, reference positions, F, ρ, σ, ...).
    pub fn markers(&self) -> &Markers<D> {
        &self.state.markers
    }

    /// Marker velocities interpolated from the mesh velocity (m/s).
    pub fn marker_velocities(&self) -> Vec<Vector<D>> {
        self.state
            .markers
            .x
            .iter()
            .map(|x| crate::marker_update::interpolate(&self.setup.mesh, &self.state.v, x))
            .collect()
    }

    /// The mesh.
    pub fn mesh(&self) -> &Mesh<D> {
        &self.setup.mesh
    }

    /// The validated scene.
    pub fn scene(&self) -> &ValidScene<D> {
        &self.setup.scene
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.state.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.state.step
    }

    /// Diagnostics recorded so far (t = 0 first).
    pub fn history(&self) -> &[Diagnostics] {
        &self.state.history
    }

    /// Wall time per phase so far.
    pub fn timings(&self) -> PhaseTimes {
        self.timings
    }

    /// Materials by index.
    pub fn materials(&self) -> &[Material] {
        &self.setup.materials
    }

    /// Embedded deformation gradient of marker i.
    pub fn marker_f(&self, i: usize) -> Matrix3<f64> {
        self.state.markers.F[i]
    }
}
