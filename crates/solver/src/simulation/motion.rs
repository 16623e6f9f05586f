//! Step 6: the markers move with the mesh velocity; face crossings; inflow seeding.

use rayon::prelude::*;

use crate::boundary::mirror_velocity;
use crate::error::SolverError;
use crate::extension::extrapolate_band;
use crate::marker_update::{update_markers, velocity_gradient, MarkerUpdateInput};
use crate::mesh::Vector;
use crate::scene::{Face, MarkerKernel, FACE_NAMES};

use super::Simulation;

impl<const D: usize> Simulation<D> {
    /// Step 6's marker part, after the gradient ([`Simulation::marker_gradient`]): the marker
    /// update, face crossings, inflow seeding. Returns the markers' largest signal speed.
    pub(super) fn move_markers(&mut self, t: f64, dt: f64) -> Result<f64, SolverError> {
        let speed = self.update_markers(t, dt)?;
        self.cross_faces(t)?;
        let handling = self.setup.scene.scheme.density;
        let (mesh, owned) = (&self.setup.mesh, self.part.owned_mask());
        let counts = |x: &Vector<D>| owned.is_none_or(|o| o[mesh.compact(mesh.cell_of(x))]);
        for face in &mut self.state.inflow {
            self.state.inflow_mass += face.seed(
                t,
                dt,
                &mut self.state.markers,
                &self.setup.materials,
                handling,
                &counts,
            );
        }
        Ok(speed)
    }

    /// Step 6's mesh part: ∇v^{n+1} at the cells (`cell_central`), or the velocity the kernels
    /// read, extrapolated into the band, with its ghosts at `t + dt`.
    pub(super) fn marker_gradient(&mut self, t: f64, dt: f64) {
        if self.setup.scene.scheme.marker_kernel == MarkerKernel::CellCentral {
            velocity_gradient(
                &self.setup.mesh,
                &self.state.v,
                &self.fields.status,
                &self.setup.is_ghost,
                &self.setup.periodic,
                &mut self.scratch.markers.grad_v,
                &mut self.scratch.band.extension,
            );
        } else {
            extrapolate_band(
                &self.setup.mesh,
                &self.fields.status,
                &self.setup.is_ghost,
                &self.state.v,
                &mut self.scratch.markers.v_kernel,
            );
            self.fill_kernel_ghosts(t + dt);
        }
    }

    /// Step 6 without the face crossings, after the gradient: every marker's v, L, F, x, J, ρ,
    /// σ; returns the largest marker signal speed |v| + c.
    pub(super) fn update_markers(&mut self, t: f64, dt: f64) -> Result<f64, SolverError> {
        // With a kernel, the adjoint force's stencils are the markers' own while the force is
        // current (nothing has moved a marker since it was computed).
        let scheme = &self.setup.scene.scheme;
        let keep_stencils = self.scratch.residual.force_current
            && scheme.stress_force.traits().transposes_kernels
            && scheme.marker_kernel != MarkerKernel::CellCentral;
        self.scratch.residual.force_current = false;
        let stencils = keep_stencils.then(|| self.scratch.residual.adjoint.stencils());
        debug_assert!(stencils.is_none_or(|s| s.len() == self.state.markers.len()));
        let input = MarkerUpdateInput {
            mesh: &self.setup.mesh,
            v: if self.setup.scene.scheme.marker_kernel == MarkerKernel::CellCentral {
                &self.state.v
            } else {
                &self.scratch.markers.v_kernel
            },
            grad_v: &self.scratch.markers.grad_v,
            marker_kernel: self.setup.scene.scheme.marker_kernel,
            stencils,
            materials: &self.setup.materials,
            regions: &self.setup.regions,
            dt,
            f_update: self.setup.scene.scheme.f_update,
            advection: self.setup.scene.scheme.advection,
            midpoint_path: self
                .setup
                .scene
                .scheme
                .time_integrator
                .traits()
                .midpoint_path,
            rigid_regions: self
                .setup
                .scene
                .scheme
                .region_boundary
                .traits()
                .rigid_markers,
            marker_density: self.setup.scene.scheme.density.traits().marker_density,
            step: self.state.step + 1,
            time: t,
            owned: self.part.owned_mask(),
        };
        update_markers(&input, &mut self.state.markers)
    }

    /// The ghosts of the marker kernels' velocity at time `t1`.
    pub(super) fn fill_kernel_ghosts(&mut self, t1: f64) {
        self.setup.ghosts.fill(
            &self.setup.mesh,
            &self.setup.scene.faces,
            &mut self.scratch.markers.v_kernel,
            mirror_velocity,
            |f, x| f(x, t1).v,
        );
    }

    /// Markers past a face: wrapped (periodic), removed (outflow, prescribed) or an error (walls).
    pub(super) fn cross_faces(&mut self, t: f64) -> Result<(), SolverError> {
        self.scratch.residual.force_current = false;
        let (lo, hi) = (self.setup.scene.domain_min, self.setup.scene.domain_max);
        let outside = |x: &Vector<D>| (0..D).any(|a| x[a] < lo[a] || x[a] >= hi[a]);
        if !self.state.markers.x.par_iter().any(outside) {
            return Ok(());
        }
        let n = self.state.markers.len();
        self.scratch.markers.remove.clear();
        self.scratch.markers.remove.resize(n, false);
        let mut any_removed = false;
        for i in 0..n {
            for a in 0..D {
                let x = self.state.markers.x[i][a];
                let side = if x < lo[a] {
                    0
                } else if x >= hi[a] {
                    1
                } else {
                    continue;
                };
                match &self.setup.scene.faces[a][side] {
                    Face::Periodic => {
                        let l = hi[a] - lo[a];
                        let mut w = x - l * ((x - lo[a]) / l).floor();
                        if w >= hi[a] {
                            w = lo[a];
                        }
                        self.state.markers.x[i][a] = w;
                    }
                    // Through a part's cut: the neighbour has it (if it is still in the domain).
                    _ if self.part.is_cut(a, side) => {
                        self.scratch.markers.remove[i] = true;
                        any_removed = true;
                    }
                    Face::Outflow | Face::Prescribed(_) => {
                        self.scratch.markers.remove[i] = true;
                        any_removed = true;
                    }
                    _ => {
                        return Err(SolverError::MarkerLeftDomain {
                            step: self.state.step + 1,
                            time: t,
                            marker: i,
                            position: self.state.markers.x[i].iter().copied().collect(),
                            face: FACE_NAMES[a][side],
                        })
                    }
                }
            }
        }
        if any_removed {
            for i in 0..n {
                // Out through a face of the whole mesh, counted by the owner of its cell.
                let outflow = (0..D).all(|a| {
                    let x = self.state.markers.x[i][a];
                    !(x < lo[a] && self.part.is_cut(a, 0) || x >= hi[a] && self.part.is_cut(a, 1))
                });
                if self.scratch.markers.remove[i]
                    && outflow
                    && self.owns_cell(self.state.markers.cell[i] as usize)
                {
                    self.state.outflow_mass += self.state.markers.mass(i, &self.setup.materials);
                }
            }
            self.state
                .markers
                .remove_flagged(&self.scratch.markers.remove);
        }
        Ok(())
    }
}
