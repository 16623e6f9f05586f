//! The step as a schedule: the list of its phases in order, per time integrator. One loop
//! ([`Simulation::step_with`]) runs them; each phase names the timer it counts in
//! ([`Phase::timer`]) and what a distributed run refreshes in the halo after it ([`Phase::halo`]),
//! so neither the timers nor the halo order are written in the physics, and the halo order is
//! the schedule's own (docs/design.md §3 steps 1–7; `crate::distributed` for the halo).

use std::time::Instant;

use crate::diagnostics::PhaseTimes;
use crate::error::SolverError;
use crate::scene::{MarkerKernel, SchemeOptions, TimeIntegrator};

use super::iterate::commit_velocity;
use super::Simulation;

/// When within the step `[t, t + Δt]` a phase imposes its boundary values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum At {
    /// `t`.
    Start,
    /// `t + Δt/2` (`verlet`'s half-step velocity).
    Half,
    /// `t + Δt`.
    End,
}

impl At {
    /// The fraction of the step.
    fn fraction(self) -> f64 {
        match self {
            At::Start => 0.0,
            At::Half => 0.5,
            At::End => 1.0,
        }
    }
}

/// A phase of a step: one entry of the schedule ([`Simulation::step`]) and what
/// [`Simulation::run_phase`] runs alone for the benchmarks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Step 1: the markers sorted by cell, the active cells around them.
    Sort,
    /// Step 1: markers → mesh (ρ, σ, c, status from φ).
    Transfer,
    /// Step 1: the ghosts' status and the void band's classification.
    Classify,
    /// Step 1: the mesh fields' ghosts (walls, prescribed faces, regions' mirrors).
    MeshGhosts(At),
    /// Step 2: the residual R = −∇·F + ∇·σ of every cell with solid or band.
    Residual,
    /// Step 2's advection alone (a benchmark's half of [`Phase::Residual`]; not scheduled).
    Advection,
    /// Step 2's stress force alone (the other half; not scheduled).
    StressDivergence,
    /// Steps 2–4 in one pass: each cell's residual straight into its AB2 update (`ab2` in 2D
    /// and 3D).
    ResidualAndUpdate,
    /// Steps 3–4: AB2 on the residual, Euler on ρb, the density handling's new velocity.
    TimeUpdate,
    /// `verlet`'s first half kick (the half-step and the Euler-predicted velocities).
    HalfKick,
    /// `verlet`, after the drift's transfer: the predicted velocity becomes the mesh's, for the
    /// second residual's advection.
    CommitPredicted,
    /// `verlet`'s second half kick.
    SecondKick,
    /// `verlet` under `mesh_density`: the mesh density becomes the carried one (it was the
    /// predictor's for the second residual), ghosts anew.
    ReloadDensity,
    /// The scheme's mass-proportional damping of the new velocity.
    Damp,
    /// Step 5: fixed regions, the void band's extension and the ghosts of the velocity.
    Boundaries(At),
    /// Step 6: ∇v at the cells (`cell_central`) or the kernels' extrapolated velocity.
    Gradient,
    /// Step 6: every marker's v, L, F, x, J, ρ, σ, then the face crossings and inflow seeding.
    MarkerUpdate,
}

/// What a distributed run refreshes in the halo after a phase (`crate::distributed`): the fields
/// that phase wrote, in each halo cell, or the markers. A single process refreshes nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Halo {
    /// After the transfer (reach: the transfer's blocks): ρ, σ, c, status, marker proximity.
    Transferred,
    /// After the classification (2 cells): status.
    Classified,
    /// After an update or `verlet`'s second kick (2): v and the carried density.
    Updated,
    /// After `verlet`'s first kick (2): the half-step v, the predicted v (kept in the residual)
    /// and the carried density.
    HalfKicked,
    /// After the boundaries (2): v.
    Bounded,
    /// After the gradient (3): ∇v, or the kernels' velocity.
    Gradient,
    /// After the markers moved: the ghost and migrating markers.
    Moved,
}

impl Phase {
    /// The timer of [`PhaseTimes`] the phase counts in.
    fn timer(self, times: &mut PhaseTimes) -> &mut f64 {
        match self {
            Phase::Sort => &mut times.sort,
            Phase::Transfer => &mut times.transfer,
            Phase::Residual
            | Phase::Advection
            | Phase::StressDivergence
            | Phase::ResidualAndUpdate => &mut times.residual,
            Phase::TimeUpdate | Phase::HalfKick | Phase::SecondKick => &mut times.update,
            Phase::Classify
            | Phase::MeshGhosts(_)
            | Phase::CommitPredicted
            | Phase::ReloadDensity
            | Phase::Damp
            | Phase::Boundaries(_) => &mut times.boundaries,
            Phase::Gradient | Phase::MarkerUpdate => &mut times.markers,
        }
    }

    /// What the halo takes after the phase in a distributed run, if anything.
    pub(crate) fn halo(self) -> Option<Halo> {
        match self {
            Phase::Transfer => Some(Halo::Transferred),
            Phase::Classify => Some(Halo::Classified),
            Phase::ResidualAndUpdate | Phase::TimeUpdate | Phase::SecondKick => Some(Halo::Updated),
            Phase::HalfKick => Some(Halo::HalfKicked),
            Phase::Boundaries(_) => Some(Halo::Bounded),
            Phase::Gradient => Some(Halo::Gradient),
            Phase::MarkerUpdate => Some(Halo::Moved),
            Phase::Sort
            | Phase::MeshGhosts(_)
            | Phase::Residual
            | Phase::Advection
            | Phase::StressDivergence
            | Phase::CommitPredicted
            | Phase::ReloadDensity
            | Phase::Damp => None,
        }
    }
}

/// What a step calls after each phase with a [`Halo`].
pub(crate) type Refresh<'a, const D: usize> = dyn FnMut(Halo, &mut Simulation<D>) + 'a;

impl Halo {
    /// Values (`f64`) the refresh sends per halo cell in `dimension` under `scheme`: the fields
    /// listed on each variant (the markers' are counted apart).
    pub(crate) fn values(self, dimension: usize, scheme: &SchemeOptions) -> usize {
        let d = dimension;
        let carried = usize::from(scheme.density.carries_density());
        match self {
            Halo::Transferred => 1 + d * d + 1 + 1 + 1,
            Halo::Classified => 1,
            Halo::Updated => d + carried,
            Halo::HalfKicked => 2 * d + carried,
            Halo::Bounded => d,
            Halo::Gradient => match scheme.marker_kernel {
                MarkerKernel::CellCentral => d * d,
                _ => d,
            },
            Halo::Moved => 0,
        }
    }
}

/// The phases of a step in order under `integrator` (its [`TimeIntegratorKind::schedule`]).
///
/// [`TimeIntegratorKind::schedule`]: super::integrator::TimeIntegratorKind::schedule
pub(crate) fn step_schedule(
    integrator: TimeIntegrator,
    fused: bool,
    opening: bool,
) -> &'static [Phase] {
    (integrator.traits().schedule)(fused, opening)
}

impl<const D: usize> Simulation<D> {
    /// The phases of this simulation's next step, in order.
    pub(crate) fn schedule(&self) -> &'static [Phase] {
        step_schedule(
            self.setup.scene.scheme.time_integrator,
            self.fuses_update(),
            !self.state.mesh_current,
        )
    }

    /// [`Simulation::step`]: the schedule's phases in order, each timed, the halo refreshed
    /// after each that has one. A step that fails part-way still refreshes every later halo of
    /// its schedule, computing nothing more, so that the parts of a distributed run exchange in
    /// step until they agree on the failure.
    pub(crate) fn step_with(
        &mut self,
        dt: f64,
        refresh: &mut Refresh<D>,
    ) -> Result<(), SolverError> {
        let t = self.state.time;
        let mut speed = 0.0;
        let mut failed = None;
        for &phase in self.schedule() {
            if failed.is_none() {
                let t0 = Instant::now();
                match self.run_scheduled(phase, t, dt) {
                    Ok(Some(s)) => speed = s,
                    Ok(None) => {}
                    Err(e) => failed = Some(e),
                }
                *phase.timer(&mut self.timings) += t0.elapsed().as_secs_f64();
            }
            if let Some(halo) = phase.halo() {
                refresh(halo, self);
                if failed.is_none() && self.part.is_part() {
                    self.after_halo(phase, t, dt);
                }
            }
        }
        match failed {
            Some(e) => Err(e),
            None => self.finish_step(t, dt, speed),
        }
    }

    /// Runs `phase` of the step from `t` to `t + dt`; the marker update returns the markers'
    /// largest signal speed.
    pub(super) fn run_scheduled(
        &mut self,
        phase: Phase,
        t: f64,
        dt: f64,
    ) -> Result<Option<f64>, SolverError> {
        let handling = self.setup.scene.scheme.density;
        match phase {
            Phase::Sort => {
                self.state.markers.sort_by_cell(&self.setup.mesh);
                self.update_active();
            }
            Phase::Transfer => {
                self.transfer(handling);
                self.state.mesh_current = true;
            }
            Phase::Classify => self.classify(),
            Phase::MeshGhosts(at) => self.fill_mesh_ghosts(t + at.fraction() * dt),
            Phase::Residual => self.compute_residual(true, true),
            Phase::Advection => self.compute_residual(true, false),
            Phase::StressDivergence => self.compute_residual(false, true),
            Phase::ResidualAndUpdate => self.residual_and_update(t, dt),
            Phase::TimeUpdate => self.time_update(t, dt),
            Phase::HalfKick => self.half_kick(t, dt),
            Phase::CommitPredicted => commit_velocity(
                &self.setup.mesh,
                &self.scratch.band.extension.active,
                &mut self.state.v,
                |k| self.scratch.residual.values[k].1,
            ),
            Phase::SecondKick => self.second_kick(t + dt, dt),
            Phase::ReloadDensity => {
                if handling.carries_density() {
                    self.reload_carried_density();
                    self.fill_mesh_ghosts(t + dt);
                }
            }
            Phase::Damp => self.damp(dt),
            Phase::Boundaries(at) => self.velocity_boundaries(t, at.fraction() * dt)?,
            Phase::Gradient => self.marker_gradient(t, dt),
            Phase::MarkerUpdate => {
                self.state.mesh_current = false;
                return self.move_markers(t, dt).map(Some);
            }
        }
        Ok(None)
    }

    /// After a part's halo was refreshed: the ghosts of the refreshed cells anew (walls, uncut
    /// periodic faces), for the velocity and the kernels' velocity (∇v's ghosts come from v's).
    fn after_halo(&mut self, phase: Phase, t: f64, dt: f64) {
        match phase {
            Phase::Boundaries(at) => self.fill_velocity_ghosts(t + at.fraction() * dt),
            Phase::Gradient
                if self.setup.scene.scheme.marker_kernel != MarkerKernel::CellCentral =>
            {
                self.fill_kernel_ghosts(t + dt)
            }
            _ => {}
        }
    }

    /// Whether `phase` is in a step of this simulation (or, for the residual's halves, its
    /// residual is).
    pub(super) fn schedules(&self, phase: Phase) -> bool {
        let steps = self.setup.scene.scheme.time_integrator.traits().schedules;
        matches!(phase, Phase::Advection | Phase::StressDivergence)
            || steps.iter().any(|s| s.contains(&phase))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn halos(phases: &[Phase]) -> Vec<Halo> {
        phases.iter().filter_map(|p| p.halo()).collect()
    }

    /// The parts of a distributed run may take `ab2`'s fused pass or not (it depends on the
    /// part's mesh), so both must refresh the same halos in the same order; `verlet`'s opening
    /// adds exactly a transfer's two refreshes in front.
    #[test]
    fn the_halo_order_does_not_depend_on_the_path() {
        let (ab2, verlet) = (TimeIntegrator::Ab2, TimeIntegrator::Verlet);
        let (stored, fused) = (
            step_schedule(ab2, false, false),
            step_schedule(ab2, true, false),
        );
        assert_eq!(halos(stored), halos(fused));
        let with = halos(step_schedule(verlet, true, true));
        let without = halos(step_schedule(verlet, true, false));
        assert_eq!(with[..2], [Halo::Transferred, Halo::Classified]);
        assert_eq!(with[2..], without[..]);
        // `ab2` ends with the markers' exchange, `verlet` with the closing boundaries'.
        assert_eq!(halos(stored).last(), Some(&Halo::Moved));
        assert_eq!(without.last(), Some(&Halo::Bounded));
    }

    /// A kick asked of an `ab2` simulation is an error naming the phase, not a panic.
    #[test]
    fn a_phase_outside_the_step_is_refused() {
        let scene = crate::Scene::from_json(
            r#"{"dimension": 1, "domain": {"min": [0.0], "max": [1.0], "cells": [8]},
                "boundaries": {"x_min": "slip", "x_max": "slip"},
                "bodies": [{"shape": {"box": {"min": [0.0], "max": [1.0]}},
                            "material": {"E": 1e6, "nu": 0.3, "rho0": 1000.0}}],
                "end_time": 0.01}"#,
        )
        .unwrap();
        let mut sim = Simulation::<1>::new(scene.validate::<1>(&crate::NoFields).unwrap());
        let err = sim.run_phase(Phase::HalfKick, 1e-6).unwrap_err();
        assert_eq!(err.kind(), "phase_not_in_step", "{err}");
        assert!(err.to_string().contains("HalfKick"), "{err}");
        assert!(sim.run_phase(Phase::TimeUpdate, 1e-6).is_ok());
    }
}
