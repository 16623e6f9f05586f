//! The `verlet` step (ours): kick–drift–kick, with the two kicks.

use std::time::Instant;

use rayon::prelude::*;

use crate::error::SolverError;
use crate::extension::CellStatus;
use crate::scene::DensityHandling;
use crate::time_integration::{first_kick, second_kick};

use super::iterate::{commit_velocity, for_active_in_units, unit_cells, unit_chunks_or_dummy};
use super::{Refresh, Simulation, Stage};

impl<const D: usize> Simulation<D> {
    /// The `verlet` step (kick–drift–kick); returns the markers' largest signal speed. The mesh
    /// fields at the start are those the previous step's closing transfer left (or a fresh
    /// transfer on the first step and after an `ab2` step).
    pub(super) fn step_verlet(
        &mut self,
        t: f64,
        dt: f64,
        refresh: &mut Refresh<D>,
    ) -> Result<f64, SolverError> {
        if !self.state.mesh_current {
            self.markers_to_mesh_fields(t, refresh);
        }
        // Kick: R^n, then the half-step velocity (to drift with), the half-step state (kept in
        // `half`) and the Euler-predicted velocity (kept in `residual`, for the second advection
        // residual).
        self.timed_residual();
        let tu = Instant::now();
        self.half_kick(t, dt);
        self.timings.update += tu.elapsed().as_secs_f64();
        refresh(Stage::HalfKicked, self);
        let tb = Instant::now();
        self.velocity_boundaries(t, 0.5 * dt)?;
        self.timings.boundaries += tb.elapsed().as_secs_f64();
        self.refresh_velocity(t + 0.5 * dt, refresh);

        // Drift: the markers move over Δt with the half-step velocity at their path's midpoint.
        let speed = self.move_markers(t, dt, refresh)?;
        refresh(Stage::Moved, self);

        // The moved markers on the mesh (this transfer also starts the next step).
        self.transfer_and_classify(refresh);
        let tb = Instant::now();
        self.fill_mesh_ghosts(t + dt);
        commit_velocity(
            &self.setup.mesh,
            &self.scratch.extension_scratch.active,
            &mut self.state.v,
            |k| self.scratch.residual[k].1,
        );
        self.velocity_boundaries(t, dt)?;
        self.timings.boundaries += tb.elapsed().as_secs_f64();
        self.refresh_velocity(t + dt, refresh);

        // Kick: the residual with the new stress and the predicted velocity's advection.
        self.timed_residual();
        let tu = Instant::now();
        self.second_kick(t + dt, dt);
        self.timings.update += tu.elapsed().as_secs_f64();
        refresh(Stage::Updated, self);
        let tb = Instant::now();
        if self.setup.scene.scheme.density == DensityHandling::MeshDensity {
            // The mesh density was the predictor's for the second residual; now the new one.
            self.reload_carried_density();
            self.fill_mesh_ghosts(t + dt);
        }
        self.damp(dt);
        self.velocity_boundaries(t, dt)?;
        self.timings.boundaries += tb.elapsed().as_secs_f64();
        self.refresh_velocity(t + dt, refresh);
        self.state.mesh_current = true;
        Ok(speed)
    }

    /// The `verlet` first half kick from `R^n` (in `residual`) in Solid cells: `v` ← the
    /// half-step velocity (in place), `half` ← the half-step state (ρ, and ρv for the
    /// conservative handlings or v for the velocity-form ones; ρ = 0 marks a cell that was not
    /// updated), `residual` ← (·, the Euler-predicted velocity); elsewhere both velocities stay
    /// v^n. For `mesh_density` the carried density becomes the predicted one.
    pub(super) fn half_kick(&mut self, t: f64, dt: f64) {
        let handling = self.setup.scene.scheme.density;
        let mut residual = std::mem::take(&mut self.scratch.residual);
        let mut half = std::mem::take(&mut self.scratch.half);
        let mut v = std::mem::take(&mut self.state.v);
        let mut carried = std::mem::take(&mut self.state.rho_carried);
        let mut no_carried = std::mem::take(&mut self.scratch.unit_dummy);
        let this = &*self;
        let (mesh, rho, status) = (&this.setup.mesh, &this.fields.rho, &this.fields.status);
        let cu = unit_cells(mesh);
        let compact = residual
            .par_chunks_mut(cu)
            .zip(half.par_chunks_mut(cu))
            .zip(unit_chunks_or_dummy(mesh, &mut carried, &mut no_carried));
        let active = &this.scratch.extension_scratch.active;
        for_active_in_units(mesh, active, &mut v, compact, |v_unit, chunks, c| {
            let ((r_unit, h_unit), rc_unit) = chunks;
            let (r, h, vh) = (&mut r_unit[c.kc], &mut h_unit[c.kc], &mut v_unit[c.q]);
            let p = mesh.padded(c.k);
            let (rho_n, v_n) = (rho[p], *vh);
            let r_m = r.1 + this.body_force_at(p, rho_n, t);
            let r_rho = r.0;
            *h = (0.0, v_n);
            *r = (0.0, v_n);
            if status[p] != CellStatus::Solid {
                return;
            }
            if let Some(k) = first_kick(handling, dt, rho_n, &v_n, r_rho, &r_m) {
                *h = k.half;
                *vh = k.v_half;
                *r = (0.0, k.v_predicted);
                if handling == DensityHandling::MeshDensity {
                    rc_unit[c.kc] = k.rho_predicted;
                }
            }
        });
        self.scratch.residual = residual;
        self.scratch.half = half;
        self.state.v = v;
        self.state.rho_carried = carried;
        self.scratch.unit_dummy = no_carried;
    }

    /// The `verlet` second half kick from the half-step state (`half`) and the residual after
    /// the drift (`residual`), into `v` in place (and the carried density for `mesh_density`);
    /// cells not updated in the first kick or not Solid keep their current velocity.
    pub(super) fn second_kick(&mut self, t: f64, dt: f64) {
        let handling = self.setup.scene.scheme.density;
        let mut v = std::mem::take(&mut self.state.v);
        let mut carried = std::mem::take(&mut self.state.rho_carried);
        let mut no_carried = std::mem::take(&mut self.scratch.unit_dummy);
        let this = &*self;
        let (mesh, rho, status) = (&this.setup.mesh, &this.fields.rho, &this.fields.status);
        let (res, half) = (&this.scratch.residual, &this.scratch.half);
        let active = &this.scratch.extension_scratch.active;
        let compact = unit_chunks_or_dummy(mesh, &mut carried, &mut no_carried);
        for_active_in_units(mesh, active, &mut v, compact, |v_unit, rc_unit, c| {
            let vn = &mut v_unit[c.q];
            let p = mesh.padded(c.k);
            let (r, h) = (&res[c.k], &half[c.k]);
            let rho_1 = rho[p];
            if status[p] != CellStatus::Solid {
                return;
            }
            let r_m = r.1 + this.body_force_at(p, rho_1, t);
            if let Some((v_new, rho_new)) = second_kick(handling, dt, rho_1, h, r.0, &r_m) {
                *vn = v_new;
                if handling == DensityHandling::MeshDensity {
                    rc_unit[c.kc] = rho_new;
                }
            }
        });
        self.state.v = v;
        self.state.rho_carried = carried;
        self.scratch.unit_dummy = no_carried;
    }
}
