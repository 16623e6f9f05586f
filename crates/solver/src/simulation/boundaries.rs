//! Step 5: damping, fixed regions, the void band's velocity and the ghosts.

use rayon::prelude::*;

use crate::error::SolverError;
use crate::extension::{extend_velocity, CellStatus};

use super::Simulation;

impl<const D: usize> Simulation<D> {
    /// The scheme's mass-proportional damping over a step (`scheme.damping`): the new velocity
    /// of every solid cell times `exp(−γ Δt)`, before the boundaries fill the rest.
    pub(super) fn damp(&mut self, dt: f64) {
        let gamma = self.setup.scene.scheme.damping;
        if gamma <= 0.0 {
            return;
        }
        let factor = (-gamma * dt).exp();
        let (status, active) = (&self.fields.status, &self.scratch.band.extension.active);
        let (mesh, n0) = (&self.setup.mesh, self.setup.mesh.n[0]);
        for r in 0..self.setup.mesh.num_cells() / n0 {
            for k in active.cols(r, n0).map(|i| r * n0 + i) {
                let p = mesh.padded(k);
                if status[p] == CellStatus::Solid {
                    self.state.v[p] *= factor;
                }
            }
        }
    }

    /// The velocity's boundaries at time `t`: fixed regions (and their mirror for `wall`),
    /// the extension into the void band, the ghosts.
    pub(super) fn impose_velocity_boundaries(&mut self, t: f64) {
        for (p, v) in &self.setup.region_cells.cells {
            self.state.v[*p] = *v;
        }
        let status = &self.fields.status;
        self.setup
            .region_cells
            .mirror_velocity(&mut self.state.v, |q| status[q] == CellStatus::Solid);
        extend_velocity(
            &self.setup.mesh,
            &self.setup.periodic,
            &self.fields.status,
            &mut self.state.v,
            &mut self.scratch.band.extension,
        );
        self.fill_velocity_ghosts(t);
    }

    /// Step 5: fixed regions, extension into the void band, ghosts; a non-finite velocity is an
    /// error naming the cell.
    pub(super) fn velocity_boundaries(&mut self, t: f64, dt: f64) -> Result<(), SolverError> {
        self.impose_velocity_boundaries(t + dt);
        let (mesh, v) = (&self.setup.mesh, &self.state.v);
        let (active, n0) = (&self.scratch.band.extension.active, mesh.n[0]);
        if let Some(k) = (0..mesh.num_cells() / n0)
            .into_par_iter()
            .find_map_first(|r| {
                active.cols(r, n0).map(|i| r * n0 + i).find(|&k| {
                    self.owns_cell(k) && !v[mesh.padded(k)].iter().all(|x| x.is_finite())
                })
            })
        {
            let p = self.setup.mesh.padded(k);
            return Err(SolverError::NonFiniteCell {
                step: self.state.step + 1,
                time: t,
                field: "velocity",
                cell: self.global_cell(k),
                position: self.setup.mesh.centre_of(p).iter().copied().collect(),
            });
        }
        Ok(())
    }
}
