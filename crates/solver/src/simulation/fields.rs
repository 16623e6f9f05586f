//! Step 1: the markers → mesh transfer (ρ, σ, c, status), the active cells, the void band's
//! classification and the mesh ghosts (step 2, the residual, is `residual.rs`).

use rayon::prelude::*;

use crate::active::ActiveCells;
use crate::boundary::{mirror_scalar, mirror_stress, mirror_velocity};
use crate::density::{DensityRule, WithDensity};
use crate::extension::{classify_band, CellStatus};

use crate::markers::block;
use crate::mesh::{Mesh, Tensor, Vector, GHOST};
use crate::scene::{DensityHandling, Face, ValidScene};
use crate::transfer::{markers_to_mesh_rows, CellSample, NeighbourBlock, TransferContext};

use super::Simulation;

pub(super) fn transfer_context<'a, const D: usize>(
    mesh: &'a Mesh<D>,
    scene: &ValidScene<D>,
    blocks: &'a [NeighbourBlock<D>],
    active: Option<&'a ActiveCells>,
    stress: bool,
) -> TransferContext<'a, D> {
    TransferContext {
        mesh,
        periodic: std::array::from_fn(|a| matches!(scene.faces[a][0], Face::Periodic)),
        options: scene.scheme.transfer,
        volume_fraction: scene.scheme.volume_fraction,
        markers_per_cell: scene.markers_per_cell,
        blocks,
        active,
        stress,
    }
}

impl<const D: usize> Simulation<D> {
    /// After the transfer: the ghosts' status and the void band (nothing to classify when every
    /// cell is solid).
    pub(super) fn classify(&mut self) {
        self.scratch.residual.force_current = false;
        let all_solid = {
            let (mesh, status) = (&self.setup.mesh, &self.fields.status);
            self.scratch.band.extension.active.is_full()
                && (0..mesh.num_cells())
                    .into_par_iter()
                    .all(|k| status[mesh.padded(k)] == CellStatus::Solid)
        };
        // No void: no band to classify and nothing to extend (both would be the identity).
        let skip_band = all_solid && self.setup.skip_unneeded;
        self.scratch.band.extension.all_solid = skip_band;
        // Ghost status: copied across periodic faces, void elsewhere.
        self.setup.ghosts.fill(
            &self.setup.mesh,
            &self.setup.scene.faces,
            &mut self.fields.status,
            |_, _, _| CellStatus::Void,
            |_, _| CellStatus::Void,
        );
        if !skip_band {
            classify_band(
                &self.setup.mesh,
                &self.scratch.band.extension.active,
                &self.setup.periodic,
                self.setup.band_layers,
                &mut self.fields.status,
                &mut self.scratch.band.status,
            );
        }
    }

    /// The active-cell set for the markers as sorted now; the compact scratch of the cells that
    /// enter it gets its inert values (see [`crate::active`]).
    pub(super) fn update_active(&mut self) {
        let periodic =
            std::array::from_fn(|a| matches!(self.setup.scene.faces[a][0], Face::Periodic));
        let n0 = self.setup.mesh.n[0];
        let (residual, history, half) = (
            &mut self.scratch.residual.values,
            &mut self.state.ab2_history,
            &mut self.scratch.update.half,
        );
        self.scratch.band.extension.active.update(
            &self.setup.mesh,
            &self.state.markers,
            &self.setup.fixed_cells,
            self.setup.active_reach,
            periodic,
            self.setup.skip_unneeded,
            |r, cols| {
                for k in r * n0 + cols.start..r * n0 + cols.end {
                    if let Some(r) = residual.get_mut(k) {
                        *r = (0.0, Vector::<D>::zeros());
                    }
                    history.clear(k);
                    if let Some(h) = half.get_mut(k) {
                        *h = (0.0, Vector::<D>::zeros());
                    }
                }
            },
        );
    }

    pub(super) fn fill_velocity_ghosts(&mut self, t: f64) {
        self.setup.ghosts.fill(
            &self.setup.mesh,
            &self.setup.scene.faces,
            &mut self.state.v,
            mirror_velocity,
            |f, x| f(x, t).v,
        );
    }

    pub(super) fn transfer_context(&self) -> TransferContext<'_, D> {
        transfer_context(
            &self.setup.mesh,
            &self.setup.scene,
            &self.setup.transfer_blocks,
            None,
            true,
        )
    }

    /// The markers → mesh transfer (markers sorted) straight into the active cells of the padded
    /// fields, no sample stored: status from φ (`Solid` at φ ≥ the void fraction, `Occupied`
    /// below, `Void` at 0), whether a marker is within reach, ρ (the start density of `rule`),
    /// σ = φ σ̄ (zero outside solid: void carries no stress, docs/design.md §3) and c. Under the
    /// adjoint stress force the residual reads the markers' σ, not the cells': σ is not gathered
    /// and stays zero (unless skipping is off, [`Simulation::set_skip_unneeded`]). The density
    /// handling `rule` gives the start density, read through its function (one call per cell
    /// beside the gather's own, `transfer/gather.rs`) rather than as a type, so that the
    /// transfer's rows are compiled once for all the rules.
    pub(super) fn transfer(&mut self, rule: DensityHandling) {
        struct Start<const D: usize>;
        impl<const D: usize> WithDensity for Start<D> {
            type Output = fn(&CellSample<D>, f64) -> f64;
            fn run<Rho: DensityRule>(self) -> Self::Output {
                Rho::start_density::<D>
            }
        }
        let start_density = rule.dispatch(Start::<D>);
        self.scratch.residual.force_current = false;
        let reads_stress = self
            .setup
            .scene
            .scheme
            .stress_force
            .traits()
            .reads_cell_stress;
        let ctx = transfer_context(
            &self.setup.mesh,
            &self.setup.scene,
            &self.setup.transfer_blocks,
            Some(&self.scratch.band.extension.active),
            reads_stress || !self.setup.skip_unneeded,
        );
        let (mesh, carried) = (&self.setup.mesh, &self.state.rho_carried);
        let vf = self.setup.scene.scheme.void_fraction;
        let speed = self.setup.scene.scheme.rusanov_speed;
        let (n0, np0) = (mesh.n[0], mesh.n_pad[0]);
        let rows = self
            .fields
            .rho
            .par_chunks_mut(np0)
            .zip(self.fields.sigma.par_chunks_mut(np0))
            .zip(self.fields.c.par_chunks_mut(np0))
            .zip(self.fields.status.par_chunks_mut(np0))
            .zip(self.fields.near.par_chunks_mut(np0))
            .enumerate()
            .filter_map(|(r, rows)| mesh.interior_row(r).map(|k0| (k0 / n0, rows)));
        markers_to_mesh_rows(
            &ctx,
            &self.state.markers,
            &self.setup.materials,
            rows,
            |rows, i, k, s| {
                let ((((rho, sigma), c), status), near) = rows;
                let q = GHOST + i;
                let solid = s.phi >= vf;
                status[q] = if solid {
                    CellStatus::Solid
                } else if s.phi > 0.0 {
                    CellStatus::Occupied
                } else {
                    CellStatus::Void
                };
                near[q] = s.near;
                // The carried density exists under `mesh_density` only (the only rule reading it).
                rho[q] = start_density(&s, carried.get(k).copied().unwrap_or(0.0));
                sigma[q] = if solid {
                    s.sigma_bar * s.phi
                } else {
                    Tensor::<D>::zeros()
                };
                c[q] = crate::flux::cell_sound_speed(speed, s.phi, s.c_bar);
            },
        );
    }

    /// Step 1's ghosts of ρ, σ, c and v at time `t` (the interior is the transfer's).
    pub(super) fn fill_mesh_ghosts(&mut self, t: f64) {
        let status = &self.fields.status;
        self.setup
            .region_cells
            .mirror_stress(&mut self.fields.sigma, |q| status[q] == CellStatus::Solid);
        let mat = self.setup.face_material;
        let (mesh, faces) = (&self.setup.mesh, &self.setup.scene.faces);
        self.setup
            .ghosts
            .fill(mesh, faces, &mut self.fields.rho, mirror_scalar, |f, x| {
                mat.rho0 / f(x, t).F.determinant()
            });
        self.setup.ghosts.fill(
            mesh,
            faces,
            &mut self.fields.sigma,
            mirror_stress,
            |f, x| block::<D>(&mat.cauchy_stress(&f(x, t).F)),
        );
        self.setup
            .ghosts
            .fill(mesh, faces, &mut self.fields.c, mirror_scalar, |f, x| {
                mat.wave_speed_bound(&f(x, t).F)
            });
        self.fill_velocity_ghosts(t);
    }

    /// `mesh_density`: the mesh density ← the carried one (after the `verlet` second kick).
    pub(super) fn reload_carried_density(&mut self) {
        let (mesh, carried, active) = (
            &self.setup.mesh,
            &self.state.rho_carried,
            &self.scratch.band.extension.active,
        );
        let (n0, np0) = (mesh.n[0], mesh.n_pad[0]);
        self.fields
            .rho
            .par_chunks_mut(np0)
            .enumerate()
            .for_each(|(r, row)| {
                if let Some(k0) = mesh.interior_row(r) {
                    for i in active.cols(k0 / n0, n0) {
                        row[GHOST + i] = carried[k0 + i];
                    }
                }
            });
    }
}
