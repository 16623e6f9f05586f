//! Our time integrator (`time_integrator: verlet`, kick–drift–kick): its type, its schedule (the
//! step's phases in order) and its two kicks.

use rayon::prelude::*;

use crate::density::{DensityRule, WithDensity};
use crate::extension::CellStatus;
use crate::time_integration::{first_kick, second_kick};

use super::integrator::TimeIntegratorKind;
use super::iterate::{for_active_in_units, unit_cells, unit_chunks_or_dummy};
use super::schedule::{At, Phase};
use super::Simulation;

/// `time_integrator: verlet`, ours: kick–drift–kick with the markers on their path's midpoint,
/// no history, two residuals and one transfer per step.
pub(super) struct VerletStep;

impl TimeIntegratorKind for VerletStep {
    const NAME: &'static str = "verlet";
    const CARRIES_HISTORY: bool = false;
    const HALF_STEP_STATE: bool = true;
    const MIDPOINT_PATH: bool = true;
    const FUSES_UPDATE: bool = false;
    const HOLDS_UNDAMPED_OSCILLATION: bool = true;
    const SCHEDULES: &'static [&'static [Phase]] = &[VERLET];

    fn schedule(_fused: bool, opening: bool) -> &'static [Phase] {
        if opening {
            VERLET
        } else {
            &VERLET[VERLET_OPENING..]
        }
    }
}

/// How many phases open [`VERLET`] with a transfer that the previous step's closing transfer
/// makes unneeded.
const VERLET_OPENING: usize = 4;

/// The `verlet` step (kick–drift–kick): the opening transfer, the first kick, the drift, the
/// closing transfer (which the next step starts from) and the second kick.
const VERLET: &[Phase] = &[
    Phase::Sort,
    Phase::Transfer,
    Phase::Classify,
    Phase::MeshGhosts(At::Start),
    // Kick: R^n, the half-step velocity to drift with.
    Phase::Residual,
    Phase::HalfKick,
    Phase::Boundaries(At::Half),
    // Drift: the markers over Δt with the half-step velocity at their path's midpoint.
    Phase::Gradient,
    Phase::MarkerUpdate,
    // The moved markers on the mesh.
    Phase::Sort,
    Phase::Transfer,
    Phase::Classify,
    Phase::MeshGhosts(At::End),
    Phase::CommitPredicted,
    Phase::Boundaries(At::End),
    // Kick: the new stress and the predicted velocity's advection.
    Phase::Residual,
    Phase::SecondKick,
    Phase::ReloadDensity,
    Phase::Damp,
    Phase::Boundaries(At::End),
];

impl<const D: usize> Simulation<D> {
    /// The `verlet` first half kick from `R^n` (in `residual`) in Solid cells: `v` ← the
    /// half-step velocity (in place), `half` ← the half-step state (ρ, and ρv for the
    /// conservative handlings or v for the velocity-form ones; ρ = 0 marks a cell that was not
    /// updated), `residual` ← (·, the Euler-predicted velocity); elsewhere both velocities stay
    /// v^n. For `mesh_density` the carried density becomes the predicted one.
    pub(super) fn half_kick(&mut self, t: f64, dt: f64) {
        self.by_density(t, dt, Kick::First);
    }

    /// The `verlet` second half kick from the half-step state (`half`) and the residual after
    /// the drift (`residual`), into `v` in place (and the carried density for `mesh_density`);
    /// cells not updated in the first kick or not Solid keep their current velocity.
    pub(super) fn second_kick(&mut self, t: f64, dt: f64) {
        self.by_density(t, dt, Kick::Second);
    }

    /// Runs `kick` with the scheme's density handling as a type: the one place it is matched.
    fn by_density(&mut self, t: f64, dt: f64, kick: Kick) {
        struct Job<'s, const D: usize> {
            sim: &'s mut Simulation<D>,
            t: f64,
            dt: f64,
            kick: Kick,
        }
        impl<const D: usize> WithDensity for Job<'_, D> {
            type Output = ();
            fn run<Rho: DensityRule>(self) {
                match self.kick {
                    Kick::First => self.sim.half_kick_with::<Rho>(self.t, self.dt),
                    Kick::Second => self.sim.second_kick_with::<Rho>(self.t, self.dt),
                }
            }
        }
        let density = self.setup.scene.scheme.density;
        density.dispatch(Job {
            sim: self,
            t,
            dt,
            kick,
        });
    }

    fn half_kick_with<Rho: DensityRule>(&mut self, t: f64, dt: f64) {
        let setup = &self.setup;
        let (mesh, rho, status) = (&setup.mesh, &self.fields.rho, &self.fields.status);
        let (update, active) = (
            &mut self.scratch.update,
            &self.scratch.band.extension.active,
        );
        let carried = &mut self.state.rho_carried;
        let cu = unit_cells(mesh);
        let compact = self
            .scratch
            .residual
            .values
            .par_chunks_mut(cu)
            .zip(update.half.par_chunks_mut(cu))
            .zip(unit_chunks_or_dummy(mesh, carried, &mut update.unit_dummy));
        for_active_in_units(
            mesh,
            active,
            &mut self.state.v,
            compact,
            |v_unit, chunks, c| {
                let ((r_unit, h_unit), rc_unit) = chunks;
                let (r, h, vh) = (&mut r_unit[c.kc], &mut h_unit[c.kc], &mut v_unit[c.q]);
                let p = mesh.padded(c.k);
                let (rho_n, v_n) = (rho[p], *vh);
                let r_m = r.1 + setup.body_force_at(p, rho_n, t);
                let r_rho = r.0;
                *h = (0.0, v_n);
                *r = (0.0, v_n);
                if status[p] != CellStatus::Solid {
                    return;
                }
                if let Some(k) = first_kick::<Rho, D>(dt, rho_n, &v_n, r_rho, &r_m) {
                    *h = k.half;
                    *vh = k.v_half;
                    *r = (0.0, k.v_predicted);
                    if Rho::CARRIES_DENSITY {
                        rc_unit[c.kc] = k.rho_predicted;
                    }
                }
            },
        );
    }

    fn second_kick_with<Rho: DensityRule>(&mut self, t: f64, dt: f64) {
        let setup = &self.setup;
        let (mesh, rho, status) = (&setup.mesh, &self.fields.rho, &self.fields.status);
        let (res, update) = (&self.scratch.residual.values, &mut self.scratch.update);
        let (half, active) = (&update.half, &self.scratch.band.extension.active);
        let carried = &mut self.state.rho_carried;
        let compact = unit_chunks_or_dummy(mesh, carried, &mut update.unit_dummy);
        for_active_in_units(
            mesh,
            active,
            &mut self.state.v,
            compact,
            |v_unit, rc_unit, c| {
                let vn = &mut v_unit[c.q];
                let p = mesh.padded(c.k);
                let (r, h) = (&res[c.k], &half[c.k]);
                let rho_1 = rho[p];
                if status[p] != CellStatus::Solid {
                    return;
                }
                let r_m = r.1 + setup.body_force_at(p, rho_1, t);
                if let Some((v_new, rho_new)) = second_kick::<Rho, D>(dt, rho_1, h, r.0, &r_m) {
                    *vn = v_new;
                    if Rho::CARRIES_DENSITY {
                        rc_unit[c.kc] = rho_new;
                    }
                }
            },
        );
    }
}

/// Which of the two kicks [`Simulation::by_density`] runs.
#[derive(Clone, Copy)]
enum Kick {
    First,
    Second,
}
