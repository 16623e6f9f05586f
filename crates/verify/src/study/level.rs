//! One level of one variant: its scene, and the run (step by step to every output time,
//! reading probes after every step, measuring the fields at the output times), never panicking
//! on a failing run: the error is recorded and the study goes on.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use mpfv_analytic::ExactSolution;
use mpfv_solver::scene::{BoundarySpec, Scene};

use super::functionals::functional_value;
use super::norms::{field_errors, relative_errors, FieldErrors};
use super::{energy_range, energy_records, LevelResult, Snapshot1d, MIN_FRACTION};
use crate::case::{Case, Field, FunctionalSpec, Measure};
use crate::solver::{RunError, Solver};

/// What a level gives the plots besides its numbers.
pub(crate) struct LevelExtras {
    /// 1D profile at the end (x, numeric, exact).
    pub profile: Vec<[f64; 3]>,
    /// First functional's probe history (t, displacement), thinned for the results file.
    pub history: Vec<[f64; 2]>,
    /// The same history, every sample (the figure's CSV).
    pub history_full: Vec<[f64; 2]>,
    /// The total energy's change since the first output record over the largest kinetic
    /// energy, (t, (E − E(0)) / K_max), when the case measures an energy drift.
    pub energy: Vec<[f64; 2]>,
    /// 2D: time and the markers (x, y, von Mises) at the output time nearest half the run.
    pub shape: Option<(f64, Vec<[f64; 3]>)>,
    /// 1D: (t, [x, σ, σ exact, ρ, ρ exact]) at a quarter, half, three quarters and the end, in
    /// the cells with φ ≥ MIN_FRACTION.
    pub snapshots: Vec<Snapshot1d>,
    /// The last good state after a divergence.
    pub last_good: Option<serde_json::Value>,
}

/// Peak resident memory of the process (bytes), where Linux reports it.
pub fn peak_memory() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace()
        .nth(1)?
        .parse::<u64>()
        .ok()
        .map(|kb| kb * 1024)
}

/// Resets the peak resident memory of the process.
pub fn reset_peak_memory() {
    // Linux ≥ 4.0: writing 5 resets the peak resident set size of the process.
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// A level that takes more than this many times the steps its first output interval's pace
/// predicts is stopped as diverged: its stable time step collapsed (a slowly growing
/// instability would otherwise run for hours). Generous: a compression to J = 0.5 raises the
/// wave speed, and so the steps per interval, by well under this.
pub const STEP_BUDGET_FACTOR: u64 = 8;

/// Why a level stopped before its end time.
enum Stop {
    /// The user interrupted it.
    Interrupted,
    /// The solver failed, or the time step collapsed.
    Failed(RunError),
}

/// A level while it runs: what it reads at every step and every output time.
struct LevelRun<'a, const D: usize> {
    case: &'a Case,
    solver: &'a mut dyn Solver,
    exact: Option<&'a dyn ExactSolution<D>>,
    /// The measures as written and parsed.
    measures: Vec<(String, Measure)>,
    /// Period of each periodic axis (displacements are compared modulo it).
    periods: [Option<f64>; 3],
    t_end: f64,
    n_out: usize,
    /// Field errors at every output time.
    time_errors: Vec<(f64, FieldErrors)>,
    /// (t, displacement at probe, at probe2 or NaN) per functional.
    probes: Vec<Vec<(f64, f64, f64)>>,
    shape: Option<(f64, Vec<[f64; 3]>)>,
    snapshots: Vec<Snapshot1d>,
    /// Most steps allowed, set after the first output interval.
    budget: Option<u64>,
}

/// Period of each periodic axis of the scene (below D), for displacements modulo the domain.
fn periods<const D: usize>(scene: &Scene) -> [Option<f64>; 3] {
    let b = &scene.boundaries;
    std::array::from_fn(|d| {
        let min_face = [&b.x_min, &b.y_min, &b.z_min][d];
        let periodic = matches!(min_face, Some(BoundarySpec::Periodic));
        (periodic && d < D).then(|| scene.domain.max[d] - scene.domain.min[d])
    })
}

/// A point given by up to three coordinates, padded with zeros.
fn point3(p: &[f64]) -> [f64; 3] {
    std::array::from_fn(|d| p.get(d).copied().unwrap_or(0.0))
}

/// Distance between a functional's two probes (NaN with one probe).
fn probe_distance(f: &FunctionalSpec) -> f64 {
    f.probe2.as_ref().map_or(f64::NAN, |p2| {
        p2.iter()
            .zip(&f.probe)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
    })
}

impl<'a, const D: usize> LevelRun<'a, D> {
    /// Advances through every output time, observing at each; stops at the first failure or
    /// interruption: (the error, the last good state, whether the user interrupted).
    fn advance_outputs(
        &mut self,
        cancel: &AtomicBool,
        progress: &mut dyn FnMut(f64),
    ) -> (Option<String>, Option<serde_json::Value>, bool) {
        let (mut error, mut last_good, mut interrupted) = (None, None, false);
        for k in 1..=self.n_out {
            let t = self.t_end * k as f64 / self.n_out as f64;
            let advanced = self.advance(t, cancel, progress);
            if k == 1 {
                self.budget = Some(
                    STEP_BUDGET_FACTOR * self.solver.steps().max(1) * self.n_out as u64 + 1000,
                );
            }
            match advanced {
                Ok(()) => self.observe(t),
                Err(Stop::Failed(e)) => {
                    error = Some(e.to_string());
                    last_good = self.solver.last_good_state();
                    break;
                }
                Err(Stop::Interrupted) => {
                    error = Some(format!(
                        "interrupted by the user at t = {:.4e} s, step {}",
                        self.solver.time(),
                        self.solver.steps()
                    ));
                    interrupted = true;
                    break;
                }
            }
        }
        (error, last_good, interrupted)
    }

    fn new(
        case: &'a Case,
        solver: &'a mut dyn Solver,
        exact: Option<&'a dyn ExactSolution<D>>,
        scene: &Scene,
    ) -> Self {
        let measures = case
            .measures
            .iter()
            .map(|m| (m.clone(), Measure::parse(m).expect("validated")))
            .collect();
        let mut run = Self {
            case,
            solver,
            exact,
            measures,
            periods: periods::<D>(scene),
            t_end: scene.end_time,
            n_out: case.time_samples.max(1),
            time_errors: Vec::new(),
            probes: vec![Vec::new(); case.functionals.len()],
            shape: None,
            snapshots: Vec::new(),
            budget: None,
        };
        run.record_probes();
        run
    }

    /// Reads every functional's probe(s) now.
    fn record_probes(&mut self) {
        for (k, f) in self.case.functionals.iter().enumerate() {
            let u2 = match &f.probe2 {
                Some(p2) => self.solver.probe_displacement(&point3(p2))[f.component],
                None => f64::NAN,
            };
            let u = self.solver.probe_displacement(&point3(&f.probe))[f.component];
            self.probes[k].push((self.solver.time(), u, u2));
        }
    }

    /// Steps to `t` (the solver's own steps, so the study stays at fixed CFL): probes are read
    /// after each, and an interrupt is seen within one step.
    fn advance(
        &mut self,
        t: f64,
        cancel: &AtomicBool,
        progress: &mut dyn FnMut(f64),
    ) -> Result<(), Stop> {
        let has_probes = !self.case.functionals.is_empty();
        loop {
            if cancel.load(Ordering::Relaxed) {
                return Err(Stop::Interrupted);
            }
            if let Some(b) = self.budget.filter(|&b| self.solver.steps() > b) {
                return Err(Stop::Failed(RunError {
                    kind: crate::solver::RunErrorKind::TimeStepCollapsed,
                    message: format!(
                        "t = {:.4e} s: more than {b} steps, {STEP_BUDGET_FACTOR}x the pace of the first output interval (the stable time step collapsed: an instability)",
                        self.solver.time(),
                    ),
                }));
            }
            match self.solver.step_toward(t, progress) {
                Ok(true) if has_probes => self.record_probes(),
                Ok(true) => {}
                Ok(false) => return Ok(()),
                Err(e) => return Err(Stop::Failed(e)),
            }
        }
    }

    /// What is read at the output time `t`: the 1D snapshots, the 2D shape near half the run,
    /// and the field errors.
    fn observe(&mut self, t: f64) {
        let out_every = self.t_end / self.n_out as f64;
        if let (1, Some(exact)) = (D, self.exact) {
            let k = (t / out_every).round() as usize;
            if self.n_out >= 4 && k.is_multiple_of(self.n_out / 4) {
                // The cells the norms measure (interface mixtures φρ̄ left out, as there).
                let time = self.solver.time();
                let rows = self
                    .solver
                    .field_samples()
                    .iter()
                    .filter(|s| s.phi >= MIN_FRACTION)
                    .map(|s| {
                        let e = exact.state(&std::array::from_fn(|i| s.x[i]), time);
                        // The solid's stress and density (σ/φ, ρ/φ), as the norms compare.
                        [
                            s.x[0],
                            s.sigma[0][0] / s.phi,
                            e.sigma[0][0],
                            s.rho / s.phi,
                            e.rho,
                        ]
                    })
                    .collect();
                self.snapshots.push((time, rows));
            }
        }
        if D == 2 && self.shape.is_none() && t >= 0.5 * self.t_end * (1.0 - 1e-9) {
            let pts = self
                .solver
                .point_samples()
                .iter()
                .map(|p| [p.x[0], p.x[1], p.von_mises])
                .collect();
            self.shape = Some((self.solver.time(), pts));
        }
        let k = (t / out_every).round();
        let parsed: Vec<Measure> = self.measures.iter().map(|m| m.1).collect();
        if let (Some(exact), true) = (
            self.exact,
            (t - k * out_every).abs() < 1e-9 * self.t_end && !parsed.is_empty(),
        ) {
            let errors = field_errors::<D>(
                exact,
                &self.solver.field_samples(),
                &self.solver.point_samples(),
                &self.periods,
                t,
                &parsed,
            );
            self.time_errors.push((t, errors));
        }
    }

    /// The functionals from the probe histories (and the energy records).
    fn functionals(&self) -> BTreeMap<String, f64> {
        let energy = energy_records(&self.solver.diagnostics());
        self.case
            .functionals
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let v = functional_value(f.kind, &self.probes[k], probe_distance(f), &energy);
                (f.name.clone(), v)
            })
            .collect()
    }

    /// The functionals' references at the material points their probes read.
    fn probe_references(&self) -> BTreeMap<String, f64> {
        let positions = self
            .case
            .functionals
            .iter()
            .map(|f| {
                (
                    f.name.clone(),
                    self.solver.probe_position(&point3(&f.probe)),
                )
            })
            .collect();
        crate::references::probe_references(self.case, &positions)
    }

    /// 1D: the first field measure along the bar at the end time (x, numeric, exact).
    fn profile(&self) -> Vec<[f64; 3]> {
        let mut profile = Vec::new();
        let (true, Some(exact)) = (D == 1, self.exact) else {
            return profile;
        };
        let Some(m) = self
            .measures
            .iter()
            .map(|m| m.1)
            .find(|m| m.field != Field::Displacement)
        else {
            return profile;
        };
        // The cells the norms measure, with the solid's stress and density (σ/φ, ρ/φ).
        for s in self
            .solver
            .field_samples()
            .iter()
            .filter(|s| s.phi >= MIN_FRACTION)
        {
            let e = exact.state(&std::array::from_fn(|i| s.x[i]), self.solver.time());
            let (num, ex) = match m.field {
                Field::Velocity => (s.v[0], e.v[0]),
                Field::Stress => (s.sigma[0][0] / s.phi, e.sigma[0][0]),
                _ => (s.rho / s.phi, e.rho),
            };
            profile.push([s.x[0], num, ex]);
        }
        profile
    }

    /// The first functional's probe history, thinned to at most about 2000 points.
    fn history(&self) -> Vec<[f64; 2]> {
        match self.probes.first() {
            Some(h) if !h.is_empty() => {
                let every = h.len().div_ceil(2000);
                h.iter()
                    .enumerate()
                    .filter(|(i, _)| i % every == 0 || *i + 1 == h.len())
                    .map(|(_, p)| [p.0, p.1])
                    .collect()
            }
            _ => Vec::new(),
        }
    }
}

/// (t, (E − E(0)) / K_max) of energy records (t, E, K); empty without a kinetic energy.
fn energy_change(records: &[[f64; 3]]) -> Vec<[f64; 2]> {
    let k_max = records.iter().fold(0.0f64, |m, r| m.max(r[2]));
    match records.first() {
        Some(first) if k_max > 0.0 => records
            .iter()
            .map(|r| [r[0], (r[1] - first[1]) / k_max])
            .collect(),
        _ => Vec::new(),
    }
}

/// Runs one level; never panics on a failing run, the error is recorded.
pub(crate) fn run_level<const D: usize>(
    case: &Case,
    cancel: &AtomicBool,
    solver: &mut dyn Solver,
    exact: Option<&dyn ExactSolution<D>>,
    scene: &Scene,
    refinement: u32,
    progress: &mut dyn FnMut(f64),
) -> (LevelResult, LevelExtras) {
    let h = (scene.domain.max[0] - scene.domain.min[0]) / scene.domain.cells[0] as f64;
    let mut run = LevelRun::<D>::new(case, solver, exact, scene);
    reset_peak_memory();
    let start = Instant::now();
    let (error, last_good, interrupted) = run.advance_outputs(cancel, progress);
    let run_time = start.elapsed().as_secs_f64();
    let ok = error.is_none();
    let rho0 = exact.map(|e| e.material().rho0).unwrap_or(1.0);
    let steps = run.solver.steps();
    let level = LevelResult {
        refinement,
        h,
        dt: if steps > 0 {
            run.solver.time() / steps as f64
        } else {
            f64::NAN
        },
        steps,
        errors: if ok {
            relative_errors(&run.measures, &run.time_errors, rho0, run.t_end)
        } else {
            BTreeMap::new()
        },
        functionals: if ok {
            run.functionals()
        } else {
            BTreeMap::new()
        },
        probe_references: if ok {
            run.probe_references()
        } else {
            BTreeMap::new()
        },
        run_time,
        peak_memory: peak_memory(),
        size: (
            run.solver.field_samples().len(),
            run.solver.point_samples().len(),
        ),
        diverged: error.is_some() && !interrupted,
        last_good_file: None,
        interrupted,
        error,
        energy: energy_range(&run.solver.diagnostics()),
        invariants: run.solver.invariants(),
        key: None,
        reused: false,
    };
    let extras = LevelExtras {
        profile: if ok { run.profile() } else { Vec::new() },
        history: run.history(),
        history_full: run
            .probes
            .first()
            .map(|h| h.iter().map(|p| [p.0, p.1]).collect())
            .unwrap_or_default(),
        energy: if case
            .functionals
            .iter()
            .any(|f| f.kind == crate::case::FunctionalKind::EnergyDrift)
        {
            energy_change(&energy_records(&run.solver.diagnostics()))
        } else {
            Vec::new()
        },
        shape: run.shape.take(),
        snapshots: std::mem::take(&mut run.snapshots),
        last_good,
    };
    (level, extras)
}
