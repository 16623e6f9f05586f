//! The paper's step (`time_integrator: ab2`) and its time update (steps 3–4).

use std::time::Instant;

use rayon::prelude::*;

use crate::density::{convective_residual, recover_velocity};
use crate::error::SolverError;
use crate::extension::CellStatus;
use crate::mesh::Vector;
use crate::scene::{BodyForce, DensityHandling};
use crate::time_integration::{ab2_update, Ab2, Ab2History, HistoryCell};

use super::iterate::{for_active_in_units, unit_cells, unit_chunks_or_dummy};
use super::Simulation;

impl<const D: usize> Simulation<D> {
    /// The paper's step; returns the markers' largest signal speed.
    pub(super) fn step_ab2(&mut self, t: f64, dt: f64) -> Result<f64, SolverError> {
        // 1. Markers → mesh: σ_c = φ σ̄, ρ_c = φ ρ̄ (or the handling's density), status.
        self.markers_to_mesh_fields(t);

        // 2. Mesh residual R = −∇·F (Rusanov, piecewise constant) + ∇·D (central), where
        //    there is solid or band; cells far from every marker are skipped.
        self.timed_residual();

        // 3.–4. AB2 on the residual, Euler on ρb; the density handling recovers v^{n+1}.
        let tu = Instant::now();
        self.time_update(t, dt);
        self.timings.update += tu.elapsed().as_secs_f64();

        // 5. Boundaries on the new velocity: fixed regions, extension into the void band, ghosts.
        let tb = Instant::now();
        self.damp(dt);
        self.velocity_boundaries(t, dt)?;
        self.timings.boundaries += tb.elapsed().as_secs_f64();

        // 6. Markers: interpolate v^{n+1} and ∇v^{n+1}, update F and x, then J, ρ, σ.
        self.state.mesh_current = false;
        self.move_markers(t, dt)
    }

    /// Steps 3–4: AB2 on the residual, Euler on the body force, the density handling's new
    /// velocity into `v` in place (every cell reads only its own velocity) and the carried
    /// density into `rho_carried`; the history takes the current residual.
    pub(super) fn time_update(&mut self, t: f64, dt: f64) {
        let mut history = std::mem::replace(&mut self.state.ab2_history, Ab2History::None);
        match &mut history {
            Ab2History::Full(h) => self.time_update_with(t, dt, h),
            Ab2History::Momentum(h) => self.time_update_with(t, dt, h),
            // `verlet` steps never come here; `run_phase(TimeUpdate)` does: Euler, no history
            // (and a per-row dummy allocated for it).
            Ab2History::None => {
                let mut none: Vec<Vector<D>> = Vec::new();
                self.time_update_with(t, dt, &mut none)
            }
        }
        self.state.ab2_history = history;
    }

    /// [`Simulation::time_update`] over a history of either kind (empty: Euler, nothing kept).
    /// Without a mesh mass equation (the velocity-form handlings) ρ* is not formed: only ρ^n
    /// divides.
    pub(super) fn time_update_with<H: HistoryCell<D>>(
        &mut self,
        t: f64,
        dt: f64,
        history: &mut [H],
    ) {
        let handling = self.setup.scene.scheme.density;
        let keep = !history.is_empty();
        let ab = if keep {
            Ab2::new(dt, self.state.dt_prev)
        } else {
            Ab2::new(dt, None)
        };
        let mut v = std::mem::take(&mut self.state.v);
        let mut carried = std::mem::take(&mut self.state.rho_carried);
        let (mesh, rho, status) = (&self.setup.mesh, &self.fields.rho, &self.fields.status);
        let res = &self.scratch.residual;
        let (body_force, wrap) = (&self.setup.scene.body_force, &self.setup.field_wrap);
        let active = &self.scratch.extension_scratch.active;
        // One history chunk per unit either way (an empty history: chunks of a dummy cell).
        let mut dummy: Vec<H> = Vec::new();
        let hist: &mut [H] = if keep {
            history
        } else {
            dummy.resize(mesh.interior_units().count, H::zero());
            &mut dummy
        };
        let cu = unit_cells(mesh);
        let mut no_carried = std::mem::take(&mut self.scratch.unit_dummy);
        let compact = unit_chunks_or_dummy(mesh, &mut carried, &mut no_carried)
            .zip(hist.par_chunks_mut(if keep { cu } else { 1 }));
        for_active_in_units(mesh, active, &mut v, compact, |v_unit, chunks, c| {
            let (rho_unit, h_unit) = chunks;
            let v_cell = &mut v_unit[c.q];
            let p = mesh.interior[c.k];
            let r = &(
                res[c.k].0,
                convective_residual(handling, v_cell, res[c.k].0, &res[c.k].1),
            );
            let rp = if keep {
                let rp = h_unit[c.kc].get();
                h_unit[c.kc].set(r);
                rp
            } else {
                (0.0, Vector::<D>::zeros())
            };
            let b = match body_force {
                BodyForce::None => None,
                BodyForce::Uniform(b) => Some(*b),
                BodyForce::Field(f) => Some(f(&mesh.centre_wrapped(p, wrap), t)),
            };
            let rho_n = rho[p];
            let u = ab2_update(handling, ab, dt, rho_n, v_cell, r, &rp, b);
            if handling == DensityHandling::MeshDensity {
                rho_unit[c.kc] = u.rho_star;
            }
            if status[p] == CellStatus::Solid && u.divisor_ok {
                *v_cell = recover_velocity(handling, rho_n, u.rho_star, &u.m_star);
            }
        });
        self.state.v = v;
        self.state.rho_carried = carried;
        self.scratch.unit_dummy = no_carried;
    }
}
