//! Stepping to a time: the stable Δt, the step plan, the end-of-step checks, single phases.

use std::time::Instant;

use rayon::prelude::*;

use crate::error::{SolverError, RUNAWAY_FACTOR};
use crate::markers::unravel_compact;
use crate::mesh::Vector;

use super::{Phase, Progress, Simulation};

impl<const D: usize> Simulation<D> {
    /// 7. Bookkeeping; the next step's CFL bound uses the new signal speed.
    pub(super) fn finish_step(&mut self, t: f64, dt: f64, speed: f64) -> Result<(), SolverError> {
        // Inert cells have no velocity: the active ones hold the largest.
        let (mesh, active, n0) = (
            &self.setup.mesh,
            &self.scratch.band.extension.active,
            self.setup.mesh.n[0],
        );
        let max_v = (0..mesh.num_cells() / n0)
            .into_par_iter()
            .map(|r| {
                active
                    .cols(r, n0)
                    .filter(|i| self.owns_cell(r * n0 + i))
                    .map(|i| self.state.v[mesh.padded(r * n0 + i)].norm())
                    .fold(0.0_f64, f64::max)
            })
            .reduce(|| 0.0, f64::max);
        self.state.signal_speed = speed.max(max_v);
        // A part's speed is its own: the driver checks the whole mesh's after the reduction.
        if !self.part.is_part() {
            self.check_runaway(t)?;
        }
        self.state.time = t + dt;
        self.state.step += 1;
        self.state.dt_prev = Some(dt);
        Ok(())
    }

    /// The runaway check on the signal speed of the step from `t` (the largest owned cell speed
    /// names the place).
    pub(crate) fn check_runaway(&self, t: f64) -> Result<(), SolverError> {
        if self.state.signal_speed > RUNAWAY_FACTOR * self.state.initial_signal_speed
            && self.state.initial_signal_speed > 0.0
        {
            let nc = self.setup.mesh.num_cells();
            let speed_of = |k: usize| {
                if self.owns_cell(k) {
                    self.state.v[self.setup.mesh.padded(k)].norm()
                } else {
                    -1.0
                }
            };
            let k = (0..nc)
                .max_by(|&a, &b| speed_of(a).total_cmp(&speed_of(b)).then(b.cmp(&a)))
                .unwrap_or(0);
            let p = self.setup.mesh.padded(k);
            return Err(SolverError::SpeedRunaway {
                step: self.state.step + 1,
                time: t,
                speed: self.state.signal_speed,
                initial: self.state.initial_signal_speed,
                factor: RUNAWAY_FACTOR,
                cell: self.global_cell(k),
                position: self.setup.mesh.centre_of(p).iter().copied().collect(),
            });
        }
        Ok(())
    }

    /// The whole mesh's multi-index of compact cell `k` (for reports).
    pub(super) fn global_cell(&self, k: usize) -> Vec<usize> {
        self.setup
            .mesh
            .global_index(unravel_compact(&self.setup.mesh, k))
            .to_vec()
    }

    /// The next time step: `Δt = C h_min / max(|v| + c_p)`, never above the scene's fixed Δt.
    pub fn stable_dt(&self) -> f64 {
        let cfl = self.setup.scene.scheme.cfl * self.setup.mesh.h_min() / self.state.signal_speed;
        match self.setup.scene.scheme.dt {
            Some(fixed) => cfl.min(fixed),
            None => cfl,
        }
    }

    /// Advances to `target` (s), calling `progress` after every step and recording diagnostics at
    /// every output interval. The last two steps share what remains so AB2 never sees a sliver.
    pub fn advance_to(
        &mut self,
        target: f64,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<(), SolverError> {
        while self.step_toward(target, progress)? {}
        Ok(())
    }

    /// Takes one step towards `target` (s), of the CFL size unless what remains is shorter (the
    /// last two steps share it), records diagnostics when an output time is reached, and calls
    /// `progress`. Returns false, taking no step, once `target` is reached; stepping this way
    /// takes the same steps as [`Simulation::advance_to`].
    pub fn step_toward(
        &mut self,
        target: f64,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<bool, SolverError> {
        let Some((dt, next_output)) = self.plan_step(target)? else {
            return Ok(false);
        };
        self.step(dt)?;
        if self.output_due(target, next_output) {
            let td = Instant::now();
            let d = self.diagnostics_now(dt);
            let checked = self.push_history(d);
            self.timings.diagnostics += td.elapsed().as_secs_f64();
            checked?;
        }
        progress(&Progress {
            step: self.state.step,
            time: self.state.time,
            target,
            dt,
        });
        Ok(true)
    }

    /// Whether the step just taken reached the output time `next_output` or `target`.
    pub(crate) fn output_due(&self, target: f64, next_output: f64) -> bool {
        self.state.time >= next_output - 1e-12 * next_output
            || target - self.state.time <= 1e-12 * target
    }

    /// The next step towards `target`: its Δt and the next output time, `None` once `target`
    /// is reached; an error when the step collapsed.
    pub(crate) fn plan_step(&self, target: f64) -> Result<Option<(f64, f64)>, SolverError> {
        if target - self.state.time <= 1e-12 * target.abs().max(1e-300) {
            return Ok(None);
        }
        let interval = self.setup.scene.output_interval;
        let mut next_output = (self.state.history.last().map(|d| d.time).unwrap_or(0.0) + interval)
            .min(self.setup.scene.end_time);
        while next_output <= self.state.time + 1e-12 * self.state.time {
            next_output += interval;
        }
        let mut dt = self.stable_dt();
        if !(dt.is_finite() && dt > 1e-14 * self.setup.scene.end_time) {
            return Err(SolverError::TimeStepCollapsed {
                step: self.state.step,
                time: self.state.time,
                dt,
                speed: self.state.signal_speed,
            });
        }
        let remaining = target - self.state.time;
        if remaining <= dt * (1.0 + 1e-9) {
            dt = remaining;
        } else if remaining < 2.0 * dt {
            dt = 0.5 * remaining;
        }
        Ok(Some((dt, next_output)))
    }

    /// Runs to the scene's end time.
    pub fn run(&mut self, progress: &mut dyn FnMut(&Progress)) -> Result<(), SolverError> {
        let end = self.setup.scene.end_time;
        self.advance_to(end, progress)
    }

    /// Runs one phase of a step again on the current state, for the per-phase benchmarks: what
    /// the step's schedule runs for it (`schedule.rs`), untimed, no halo refreshed, with no force
    /// kept from before; `Advection` and `StressDivergence` each alone into the residual. The
    /// time update changes the mesh velocity and the AB2 history, the marker update moves the
    /// markers by `dt`; the others leave the physical state as it is. A phase that no step of
    /// this simulation runs (a kick under `ab2`) is an error. Call [`Simulation::step`] for a
    /// step.
    pub fn run_phase(&mut self, phase: Phase, dt: f64) -> Result<(), SolverError> {
        if !self.schedules(phase) {
            return Err(SolverError::PhaseNotInStep {
                phase: format!("{phase:?}"),
                integrator: self.setup.scene.scheme.time_integrator.traits().name,
            });
        }
        let t = self.state.time;
        self.scratch.residual.force_current = false;
        if matches!(
            phase,
            Phase::TimeUpdate | Phase::Advection | Phase::StressDivergence
        ) {
            // The residual the fused step does not store (zero unless a phase above ran).
            let n = self.setup.mesh.num_cells();
            self.scratch
                .residual
                .values
                .resize(n, (0.0, Vector::<D>::zeros()));
        }
        self.run_scheduled(phase, t, dt).map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use crate::{NoFields, Scene};

    /// A signal speed past `RUNAWAY_FACTOR` times its start stops the run as a runaway, naming
    /// the fastest cell and its position; below it, nothing.
    #[test]
    fn a_runaway_speed_names_the_fastest_cell() {
        let scene = Scene::from_json(
            r#"{"dimension": 1, "domain": {"min": [0.0], "max": [1.0], "cells": [8]},
                "boundaries": {"x_min": "slip", "x_max": "slip"},
                "bodies": [{"shape": {"box": {"min": [0.0], "max": [1.0]}},
                            "material": {"E": 1e6, "nu": 0.3, "rho0": 1000.0}}],
                "end_time": 0.01}"#,
        )
        .unwrap();
        let mut sim = super::Simulation::<1>::new(scene.validate::<1>(&NoFields).unwrap());
        let start = sim.signal_speed();
        assert!(sim.check_runaway(0.0).is_ok());
        sim.set_signal_speed(start * 0.5 * crate::error::RUNAWAY_FACTOR, false);
        assert!(sim.check_runaway(0.0).is_ok());
        sim.set_signal_speed(start * 2.0 * crate::error::RUNAWAY_FACTOR, false);
        let err = sim.check_runaway(0.0).unwrap_err();
        assert_eq!(err.kind(), "speed_runaway", "{err}");
        assert!(err.to_string().contains("fastest cell ["), "{err}");
    }
}
