//! Stepping that keeps what a failure needs: after a run diverges, the *last good state* (the
//! state after the last step that passed every check) is recovered and written beside the
//! results, so the user sees what the fields were just before the first non-finite value or
//! J ≤ 0 (docs/design.md §7).
//!
//! A copy of the simulation is kept every [`CHECKPOINT_EVERY`] steps with the targets of the
//! steps since; after a failure the copy is replayed through those targets, which takes exactly
//! the same steps because the solver is deterministic. The cost is one copy per 64 steps while
//! running, and at most 63 replayed steps after a failure.

use crate::error::At;
use crate::Error;
use std::path::Path;

use mpfv_solver::{with_sim, AnySimulation, Progress, SolverError};
use serde_json::{json, Value};

use crate::files::{to_json, write_atomic};

/// Steps between copies.
pub const CHECKPOINT_EVERY: u64 = 64;

/// A simulation stepped with recovery of its last good state.
#[derive(Clone)]
pub struct Guarded {
    /// The simulation (after a failure: as it stopped).
    pub sim: AnySimulation,
    checkpoint: Option<AnySimulation>,
    targets: Vec<f64>,
    last_good: Option<AnySimulation>,
}

impl Guarded {
    /// Wraps a fresh simulation.
    pub fn new(sim: AnySimulation) -> Self {
        Self {
            sim,
            checkpoint: None,
            targets: Vec::new(),
            last_good: None,
        }
    }

    /// [`AnySimulation::step_toward`], keeping the checkpoint; on failure the last good state
    /// is recovered before the error is returned.
    pub fn step_toward(
        &mut self,
        t: f64,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<bool, SolverError> {
        if self.checkpoint.is_none() || self.sim.steps().is_multiple_of(CHECKPOINT_EVERY) {
            self.checkpoint = Some(self.sim.clone());
            self.targets.clear();
        }
        match self.sim.step_toward(t, progress) {
            Ok(true) => {
                self.targets.push(t);
                Ok(true)
            }
            Ok(false) => Ok(false),
            Err(e) => {
                self.recover();
                Err(e)
            }
        }
    }

    /// [`AnySimulation::advance_to`] through [`Guarded::step_toward`].
    pub fn advance_to(
        &mut self,
        t: f64,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<(), SolverError> {
        while self.step_toward(t, progress)? {}
        Ok(())
    }

    fn recover(&mut self) {
        let Some(mut s) = self.checkpoint.clone() else {
            return;
        };
        for &t in &self.targets {
            if s.step_toward(t, &mut |_| {}).is_err() {
                // Cannot happen for a deterministic solver; keep the checkpoint rather than lie.
                s = match self.checkpoint.clone() {
                    Some(c) => c,
                    None => return,
                };
                break;
            }
        }
        self.last_good = Some(s);
    }

    /// The state after the last step that succeeded, once a step has failed.
    pub fn last_good(&self) -> Option<&AnySimulation> {
        self.last_good.as_ref()
    }
}

/// A state as JSON: time, step, the diagnostics so far, every cell (centre, φ, ρ, v, σ, solid)
/// and every marker (x, X, F, J, ρ, V0, material).
pub fn state_json(sim: &AnySimulation) -> Value {
    with_sim!(sim, s => {
        let f = s.cell_fields();
        let m = s.markers();
        let vec = |v: &[f64]| v.to_vec();
        let cells: Vec<Value> = (0..f.x.len())
            .map(|k| json!({
                "x": vec(f.x[k].as_slice()),
                "phi": f.phi[k],
                "rho": f.rho[k],
                "v": vec(f.v[k].as_slice()),
                "sigma": f.sigma[k].row_iter().map(|r| r.iter().copied().collect::<Vec<f64>>()).collect::<Vec<_>>(),
                "solid": f.solid[k],
            }))
            .collect();
        let markers: Vec<Value> = (0..m.len())
            .map(|i| {
                let ff = s.marker_f(i);
                json!({
                    "x": vec(m.x[i].as_slice()),
                    "X": vec(m.X[i].as_slice()),
                    "F": ff.row_iter().map(|r| r.iter().copied().collect::<Vec<f64>>()).collect::<Vec<_>>(),
                    "J": ff.determinant(),
                    "rho": m.rho[i],
                    "V0": m.V0[i],
                    "material": m.material[i],
                })
            })
            .collect();
        json!({
            "time": s.time(),
            "step": s.steps(),
            "diagnostics": s.history(),
            "cells": cells,
            "markers": markers,
        })
    })
}

/// Writes `{ "error": …, "last_good_state": … }` to `path` (atomically).
pub fn write_diverged(path: &Path, error: &str, last_good: &AnySimulation) -> Result<(), Error> {
    let v = json!({ "error": error, "last_good_state": state_json(last_good) });
    write_atomic(path, to_json(&v).as_bytes()).at(path)
}
