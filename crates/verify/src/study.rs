//! Runs a case: every variant on every level, errors against the reference, functionals, then
//! orders, GCI and gate verdicts. A level that diverges or errors is recorded with its error and
//! the study goes on.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use mpfv_analytic::ExactSolution;
use mpfv_solver::scene::Scene;
use serde::Serialize;

use crate::analysis::{
    describe_convergence, fitted_order, gci, order_verdict, pairwise_orders, Gci, Verdict,
};
use crate::case::{Case, Field, FunctionalKind, Measure, Norm, StudyKind};
use crate::fields::solution;
use crate::references::functional_reference;
use crate::solver::{build, PointSample, Sample, Solver};

/// Interface cells (φ below this) are left out of field norms: their mixture values ρ = φρ̄,
/// σ = φσ̄ are not the solid's, so they measure the smeared surface, not the scheme's accuracy.
pub const MIN_FRACTION: f64 = 0.99;

/// One run of one variant on one level.
#[derive(Clone, Debug, Serialize)]
pub struct LevelResult {
    /// Refinement factor.
    pub refinement: u32,
    /// Cell size along x (m).
    pub h: f64,
    /// Mean time step (s).
    pub dt: f64,
    /// Steps.
    pub steps: u64,
    /// Relative errors by measure name.
    pub errors: BTreeMap<String, f64>,
    /// Functionals by name.
    pub functionals: BTreeMap<String, f64>,
    /// Wall time (s).
    pub run_time: f64,
    /// Peak resident memory of the process during the run (bytes), where Linux reports it.
    pub peak_memory: Option<u64>,
    /// Cells and markers (or elements and nodes).
    pub size: (usize, usize),
    /// The failure, if the run stopped.
    pub error: Option<String>,
    /// The run stopped on a solver check (non-finite value, J ≤ 0, ...), not a set-up error.
    pub diverged: bool,
    /// File (in the case's folder) with the last good state, when the run diverged.
    pub last_good_file: Option<String>,
    /// The user interrupted the run (Ctrl-C); its numbers are partial and not analysed.
    pub interrupted: bool,
    /// Total energy (kinetic + strain) at the first output record and its largest over the run
    /// (J, per unit out-of-plane extent in 2D; NaN where the solver does not report it).
    pub energy: [f64; 2],
}

/// The first and the largest total energy (kinetic + strain) in a solver's diagnostics history
/// (a list of records with `kinetic_energy` and `strain_energy`); NaN where it has none.
fn energy_range(diagnostics: &serde_json::Value) -> [f64; 2] {
    let energies: Vec<f64> = diagnostics
        .as_array()
        .map(|records| {
            records
                .iter()
                .filter_map(|r| {
                    Some(r.get("kinetic_energy")?.as_f64()? + r.get("strain_energy")?.as_f64()?)
                })
                .collect()
        })
        .unwrap_or_default();
    match energies.first() {
        None => [f64::NAN; 2],
        // A non-finite record makes the largest non-finite (unstable).
        Some(&first) => [
            first,
            energies
                .iter()
                .fold(first, |m, &e| if e.is_nan() { f64::NAN } else { m.max(e) }),
        ],
    }
}

/// Analysis of one measure for one variant.
#[derive(Clone, Debug, Serialize)]
pub struct MeasureAnalysis {
    /// Measure or functional name.
    pub measure: String,
    /// Pairwise observed orders.
    pub pairwise: Vec<f64>,
    /// Least-squares order over the finest three (or fewer) levels.
    pub fitted: f64,
    /// Words for the report.
    pub description: String,
    /// GCI, for functionals.
    pub gci: Option<Gci>,
}

/// Results of one variant.
#[derive(Clone, Debug, Serialize)]
pub struct VariantResult {
    /// Variant name.
    pub name: String,
    /// Solver name.
    pub solver: String,
    /// Levels, coarse to fine.
    pub levels: Vec<LevelResult>,
    /// Analyses.
    pub analyses: Vec<MeasureAnalysis>,
}

/// A gate's outcome.
#[derive(Clone, Debug, Serialize)]
pub struct GateResult {
    /// Measure.
    pub measure: String,
    /// Variant.
    pub variant: String,
    /// Expected order from the analysis.
    pub expected_order: f64,
    /// Reason for the expectation.
    pub reason: String,
    /// Order tolerance in force.
    pub tolerance: f64,
    /// The order checked: expected − tolerance.
    pub threshold: f64,
    /// Observed (fitted) order.
    pub observed_order: f64,
    /// Pairwise orders over the fitted levels.
    pub pairwise: Vec<f64>,
    /// Finest level's relative error.
    pub finest_error: f64,
    /// Limit on the finest relative error, with its outside source.
    pub max_error: Option<(f64, String)>,
    /// Why the gate is a known failure, if it is.
    pub known_failure: Option<String>,
    /// Verdict.
    pub verdict: Verdict,
    /// Why.
    pub detail: String,
}

/// A 1D snapshot: time and rows [x, σ, σ exact, ρ, ρ exact].
pub type Snapshot1d = (f64, Vec<[f64; 5]>);

/// Everything a case produced.
#[derive(Clone, Debug, Serialize)]
pub struct CaseResult {
    /// Case name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Study kind.
    pub study: StudyKind,
    /// Variants.
    pub variants: Vec<VariantResult>,
    /// Gates.
    pub gates: Vec<GateResult>,
    /// Reference values of the functionals, with their source.
    pub functional_references: BTreeMap<String, (f64, String)>,
    /// Profiles at the end time on the finest level of each variant (x, numeric, exact) for the
    /// first measured field, in 1D.
    pub profiles: BTreeMap<String, Vec<[f64; 3]>>,
    /// History (t, displacement) of the first functional's probe on the finest level of each
    /// variant, thinned to at most 2000 points.
    pub histories: BTreeMap<String, Vec<[f64; 2]>>,
    /// The reference static displacement of that probe, when the first functional is a mean
    /// displacement (the histories oscillate about it, up to twice it under a sudden load).
    pub history_reference: Option<f64>,
    /// 2D: the markers (x, y, von Mises) of the finest level of each variant near half the run,
    /// with the time.
    pub shapes: BTreeMap<String, (f64, Vec<[f64; 3]>)>,
    /// A reference deflection curve (x, y) to draw over the shapes (the cantilever: the
    /// Euler–Bernoulli self-weight shape scaled to twice the FE static tip deflection).
    pub shape_reference: Vec<[f64; 2]>,
    /// 1D: stress and density along the bar, numeric and exact, at several times (finest level
    /// of each variant): (t, [x, σ, σ exact, ρ, ρ exact]).
    pub snapshots: BTreeMap<String, Vec<Snapshot1d>>,
    /// Wall time of the whole case (s).
    pub run_time: f64,
    /// Last good states of diverged levels: (file name, `{ error, last_good_state }`), written
    /// beside `results.json` (not inside it).
    /// Levels not run because the user interrupted (`variant xR`).
    pub missing_levels: Vec<String>,
    #[serde(skip)]
    pub last_good: Vec<(String, serde_json::Value)>,
    /// The "paper vs improved" section, when the case names the two variants.
    pub comparison: Option<crate::compare::ComparisonResult>,
    /// Runs on several ranks against the single process.
    pub decomposition: Vec<crate::decomposition::DecompositionRow>,
}

/// What a level gives the plots besides its numbers.
struct LevelExtras {
    /// 1D profile at the end (x, numeric, exact).
    profile: Vec<[f64; 3]>,
    /// First functional's probe history (t, displacement).
    history: Vec<[f64; 2]>,
    /// 2D: time and the markers (x, y, von Mises) at the output time nearest half the run.
    shape: Option<(f64, Vec<[f64; 3]>)>,
    /// 1D: (t, [x, σ, σ exact, ρ, ρ exact]) at a quarter, half, three quarters and the end, in
    /// the cells with φ ≥ MIN_FRACTION.
    snapshots: Vec<Snapshot1d>,
    /// The last good state after a divergence.
    last_good: Option<serde_json::Value>,
}

/// The scene of one level of one variant.
pub fn level_scene(
    case: &Case,
    variant: &crate::case::Variant,
    refinement: u32,
) -> Result<Scene, String> {
    let mut v = serde_json::to_value(&case.scene).map_err(|e| e.to_string())?;
    let finest = *case.study.refinements.last().unwrap_or(&1);
    let (cell_factor, dt) = match case.study.kind {
        StudyKind::Space => (refinement, None),
        StudyKind::Time => (finest, case.study.dt.map(|d| d / refinement as f64)),
        StudyKind::Both => (refinement, case.study.dt.map(|d| d / refinement as f64)),
    };
    if let Some(cells) = v
        .pointer_mut("/domain/cells")
        .and_then(|c| c.as_array_mut())
    {
        for c in cells.iter_mut() {
            *c = serde_json::Value::from(c.as_u64().unwrap_or(1) * cell_factor as u64);
        }
    }
    let scheme = v
        .as_object_mut()
        .ok_or("scene is not an object")?
        .entry("scheme")
        .or_insert(serde_json::json!({}));
    let obj = scheme
        .as_object_mut()
        .ok_or("scene.scheme is not an object")?;
    for (k, val) in &variant.scheme {
        obj.insert(k.clone(), val.clone());
    }
    if let Some(dt) = dt {
        obj.insert("dt".into(), serde_json::Value::from(dt));
        // A time study fixes Δt: the CFL bound must not cut in below it.
        obj.insert("cfl".into(), serde_json::Value::from(1.0));
    }
    Scene::from_json(&v.to_string()).map_err(|e| format!("variant {}: {e}", variant.name))
}

/// Absolute errors by (field, norm), and the magnitude of the exact field by field.
type FieldErrors = (BTreeMap<(Field, Norm), f64>, BTreeMap<Field, f64>);

/// Relative field errors of a solver's samples against a reference at time t.
fn field_errors<const D: usize>(
    exact: &dyn ExactSolution<D>,
    samples: &[Sample],
    points: &[PointSample],
    periods: &[Option<f64>; 3],
    t: f64,
    measures: &[Measure],
) -> FieldErrors {
    let mut out = BTreeMap::new();
    let mut scales = BTreeMap::new();
    let rho0 = exact.material().rho0;
    let cells: Vec<&Sample> = samples.iter().filter(|s| s.phi >= MIN_FRACTION).collect();
    let x_of = |x: &[f64; 3]| -> [f64; D] { std::array::from_fn(|i| x[i]) };
    let fields: Vec<Field> = {
        let mut f: Vec<Field> = measures.iter().map(|m| m.field).collect();
        f.sort();
        f.dedup();
        f
    };
    for field in fields {
        // (error, magnitude of the exact deviation, weight) per sample.
        let rows: Vec<(f64, f64, f64)> = match field {
            Field::Displacement => points
                .iter()
                .map(|p| {
                    let e = exact.state_at_reference(&x_of(&p.X), t);
                    let mut err2 = 0.0;
                    let mut mag2 = 0.0;
                    for d in 0..D {
                        let mut diff = p.x[d] - e.x[d];
                        if let Some(l) = periods[d] {
                            diff -= l * (diff / l).round();
                        }
                        err2 += diff * diff;
                        mag2 += (e.x[d] - e.X[d]).powi(2);
                    }
                    (err2.sqrt(), mag2.sqrt(), p.weight)
                })
                .collect(),
            _ => cells
                .iter()
                .map(|s| {
                    let e = exact.state(&x_of(&s.x), t);
                    let (err, mag) = match field {
                        Field::Velocity => {
                            let err2: f64 = (0..D).map(|d| (s.v[d] - e.v[d]).powi(2)).sum();
                            let mag2: f64 = (0..D).map(|d| e.v[d].powi(2)).sum();
                            (err2.sqrt(), mag2.sqrt())
                        }
                        Field::Stress => {
                            let mut err2 = 0.0;
                            let mut mag2 = 0.0;
                            for i in 0..D {
                                for j in 0..D {
                                    err2 += (s.sigma[i][j] - e.sigma[i][j]).powi(2);
                                    mag2 += e.sigma[i][j].powi(2);
                                }
                            }
                            (err2.sqrt(), mag2.sqrt())
                        }
                        Field::Density => ((s.rho - e.rho).abs(), (e.rho - rho0).abs()),
                        Field::Displacement => unreachable!("handled above"),
                    };
                    (err, mag, s.weight)
                })
                .collect(),
        };
        // The magnitude of the exact field (density: its deviation from ρ0); the caller divides
        // by the largest magnitude over the run, so a field that passes through zero at the end
        // time is not divided by zero.
        scales.insert(field, rows.iter().map(|r| r.1).fold(0.0, f64::max));
        let wsum: f64 = rows.iter().map(|r| r.2).sum();
        let l1 = rows.iter().map(|r| r.0 * r.2).sum::<f64>() / wsum;
        let l2 = (rows.iter().map(|r| r.0 * r.0 * r.2).sum::<f64>() / wsum).sqrt();
        let linf = rows.iter().map(|r| r.0).fold(0.0, f64::max);
        let nan = rows.is_empty();
        for (norm, v) in [(Norm::L1, l1), (Norm::L2, l2), (Norm::Linf, linf)] {
            out.insert((field, norm), if nan { f64::NAN } else { v });
        }
    }
    (out, scales)
}

pub(crate) fn peak_memory() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace()
        .nth(1)?
        .parse::<u64>()
        .ok()
        .map(|kb| kb * 1024)
}

pub(crate) fn reset_peak_memory() {
    // Linux ≥ 4.0: writing 5 resets the peak resident set size of the process.
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// A level that takes more than this many times the steps its first output interval's pace
/// predicts is stopped as diverged: its stable time step collapsed (a slowly growing
/// instability would otherwise run for hours). Generous: a compression to J = 0.5 raises the
/// wave speed, and so the steps per interval, by well under this.
pub const STEP_BUDGET_FACTOR: u64 = 8;

/// Runs one level; never panics on a failing run, the error is recorded.
#[allow(clippy::too_many_arguments)]
fn run_level<const D: usize>(
    case: &Case,
    cancel: &AtomicBool,
    solver: &mut dyn Solver,
    exact: Option<&dyn ExactSolution<D>>,
    scene: &Scene,
    refinement: u32,
    progress: &mut dyn FnMut(f64),
) -> (LevelResult, LevelExtras) {
    let measures: Vec<(String, Measure)> = case
        .measures
        .iter()
        .map(|m| (m.clone(), Measure::parse(m).expect("validated")))
        .collect();
    let parsed: Vec<Measure> = measures.iter().map(|m| m.1).collect();
    let periods: [Option<f64>; 3] = std::array::from_fn(|d| {
        let periodic = match d {
            0 => matches!(
                scene.boundaries.x_min,
                Some(mpfv_solver::scene::BoundarySpec::Periodic)
            ),
            1 => matches!(
                scene.boundaries.y_min,
                Some(mpfv_solver::scene::BoundarySpec::Periodic)
            ),
            _ => matches!(
                scene.boundaries.z_min,
                Some(mpfv_solver::scene::BoundarySpec::Periodic)
            ),
        };
        (periodic && d < D).then(|| scene.domain.max[d] - scene.domain.min[d])
    });
    let t_end = scene.end_time;
    let h = (scene.domain.max[0] - scene.domain.min[0]) / scene.domain.cells[0] as f64;
    let n_out = case.time_samples.max(1);
    // Probes are read after every step (the solver's own steps: the study stays at fixed CFL).
    let has_probes = !case.functionals.is_empty();
    let targets: Vec<f64> = (1..=n_out)
        .map(|k| t_end * k as f64 / n_out as f64)
        .collect();
    let mut time_errors: Vec<(f64, FieldErrors)> = Vec::new();
    // (t, displacement at probe, at probe2 or NaN) per functional.
    let mut probes: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); case.functionals.len()];
    let record_probes = |solver: &dyn Solver, probes: &mut Vec<Vec<(f64, f64, f64)>>| {
        for (k, f) in case.functionals.iter().enumerate() {
            let r: [f64; 3] = std::array::from_fn(|d| f.probe.get(d).copied().unwrap_or(0.0));
            let u2 = match &f.probe2 {
                Some(p2) => {
                    let r2: [f64; 3] = std::array::from_fn(|d| p2.get(d).copied().unwrap_or(0.0));
                    solver.probe_displacement(&r2)[f.component]
                }
                None => f64::NAN,
            };
            probes[k].push((
                solver.time(),
                solver.probe_displacement(&r)[f.component],
                u2,
            ));
        }
    };
    record_probes(&*solver, &mut probes);
    reset_peak_memory();
    let start = Instant::now();
    let mut error = None;
    let mut last_good = None;
    let mut shape: Option<(f64, Vec<[f64; 3]>)> = None;
    let mut snapshots: Vec<Snapshot1d> = Vec::new();
    let out_every = t_end / n_out as f64;
    let mut interrupted = false;
    let mut budget: Option<u64> = None;
    for (k, &t) in targets.iter().enumerate() {
        // Step by step (the solver's own steps): probes are read after each, and an interrupt
        // is seen within one step.
        let advanced = loop {
            if cancel.load(Ordering::Relaxed) {
                break Err(None);
            }
            if budget.is_some_and(|b| solver.steps() > b) {
                break Err(Some(crate::solver::RunError {
                    kind: "time_step_collapse".into(),
                    message: format!(
                        "t = {:.4e} s: more than {} steps, {STEP_BUDGET_FACTOR}x the pace of the first output interval (the stable time step collapsed: an instability)",
                        solver.time(),
                        budget.unwrap_or(0)
                    ),
                }));
            }
            match solver.step_toward(t, progress) {
                Ok(true) if has_probes => record_probes(&*solver, &mut probes),
                Ok(true) => {}
                Ok(false) => break Ok(()),
                Err(e) => break Err(Some(e)),
            }
        };
        if k == 0 {
            budget = Some(STEP_BUDGET_FACTOR * solver.steps().max(1) * n_out as u64 + 1000);
        }
        match advanced {
            Ok(()) => {}
            Err(Some(e)) => {
                error = Some(e.to_string());
                last_good = solver.last_good_state();
                break;
            }
            Err(None) => {
                error = Some(format!(
                    "interrupted by the user at t = {:.4e} s, step {}",
                    solver.time(),
                    solver.steps()
                ));
                interrupted = true;
                break;
            }
        }
        if let (1, Some(exact)) = (D, exact) {
            let k = (t / out_every).round() as usize;
            if n_out >= 4 && k.is_multiple_of(n_out / 4) {
                // The cells the norms measure (interface mixtures φρ̄ left out, as there).
                let rows = solver
                    .field_samples()
                    .iter()
                    .filter(|s| s.phi >= MIN_FRACTION)
                    .map(|s| {
                        let e = exact.state(&std::array::from_fn(|i| s.x[i]), solver.time());
                        [s.x[0], s.sigma[0][0], e.sigma[0][0], s.rho, e.rho]
                    })
                    .collect();
                snapshots.push((solver.time(), rows));
            }
        }
        if D == 2 && shape.is_none() && t >= 0.5 * t_end * (1.0 - 1e-9) {
            let pts = solver
                .point_samples()
                .iter()
                .map(|p| [p.x[0], p.x[1], p.von_mises])
                .collect();
            shape = Some((solver.time(), pts));
        }
        let k = (t / out_every).round();
        if let (Some(exact), true) = (
            exact,
            (t - k * out_every).abs() < 1e-9 * t_end && !parsed.is_empty(),
        ) {
            time_errors.push((
                t,
                field_errors::<D>(
                    exact,
                    &solver.field_samples(),
                    &solver.point_samples(),
                    &periods,
                    t,
                    &parsed,
                ),
            ));
        }
    }
    let run_time = start.elapsed().as_secs_f64();
    let mut errors = BTreeMap::new();
    if error.is_none() {
        // Relative errors: divided by the largest magnitude of the exact field over the run
        // (density: of ρ − ρ0, or ρ0 itself when the exact density is uniform).
        let rho0 = exact.map(|e| e.material().rho0).unwrap_or(1.0);
        let scale = |f: Field| {
            let s = time_errors
                .iter()
                .filter_map(|(_, (_, sc))| sc.get(&f).copied())
                .fold(0.0, f64::max);
            if f == Field::Density && s < 1e-9 * rho0 {
                rho0
            } else if s > 0.0 {
                s
            } else {
                1.0
            }
        };
        for (name, m) in &measures {
            let value = if m.time_integrated {
                // RMS over the output times (trapezoid with the t = 0 error taken as zero).
                let mut acc = 0.0;
                let mut prev = (0.0, 0.0);
                for (t, (e, _)) in &time_errors {
                    let v = e.get(&(m.field, m.norm)).copied().unwrap_or(f64::NAN) / scale(m.field);
                    acc += 0.5 * (prev.1 * prev.1 + v * v) * (t - prev.0);
                    prev = (*t, v);
                }
                (acc / t_end).sqrt()
            } else {
                time_errors
                    .last()
                    .and_then(|(_, (e, _))| e.get(&(m.field, m.norm)).copied())
                    .unwrap_or(f64::NAN)
                    / scale(m.field)
            };
            errors.insert(name.clone(), value);
        }
    }
    let mut functionals = BTreeMap::new();
    if error.is_none() {
        for (k, f) in case.functionals.iter().enumerate() {
            let distance = f.probe2.as_ref().map_or(f64::NAN, |p2| {
                p2.iter()
                    .zip(&f.probe)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    .sqrt()
            });
            functionals.insert(
                f.name.clone(),
                functional_value(f.kind, &probes[k], distance),
            );
        }
    }
    // Profile (1D): first field measure at the end time.
    let mut profile = Vec::new();
    if let (true, true, Some(exact)) = (D == 1, error.is_none(), exact) {
        if let Some(m) = parsed.iter().find(|m| m.field != Field::Displacement) {
            for s in solver.field_samples() {
                let e = exact.state(&std::array::from_fn(|i| s.x[i]), solver.time());
                let (num, ex) = match m.field {
                    Field::Velocity => (s.v[0], e.v[0]),
                    Field::Stress => (s.sigma[0][0], e.sigma[0][0]),
                    _ => (s.rho, e.rho),
                };
                profile.push([s.x[0], num, ex]);
            }
        }
    }
    let steps = solver.steps();
    let level = LevelResult {
        refinement,
        h,
        dt: if steps > 0 {
            solver.time() / steps as f64
        } else {
            f64::NAN
        },
        steps,
        errors,
        functionals,
        run_time,
        peak_memory: peak_memory(),
        size: (solver.field_samples().len(), solver.point_samples().len()),
        diverged: error.is_some() && !interrupted,
        last_good_file: None,
        interrupted,
        error,
        energy: energy_range(&solver.diagnostics()),
    };
    let history: Vec<[f64; 2]> = match probes.first() {
        Some(h) if !h.is_empty() => {
            let every = h.len().div_ceil(2000);
            h.iter()
                .enumerate()
                .filter(|(i, _)| i % every == 0 || *i + 1 == h.len())
                .map(|(_, p)| [p.0, p.1])
                .collect()
        }
        _ => Vec::new(),
    };
    (
        level,
        LevelExtras {
            profile,
            history,
            shape,
            snapshots,
            last_good,
        },
    )
}

/// The exact solution for the field measures; none when the case measures only functionals
/// against a computed reference (the cantilever).
fn exact_for<const D: usize>(
    case: &Case,
    scene: &Scene,
) -> Result<Option<crate::fields::Exact<D>>, String> {
    if case.measures.is_empty() {
        Ok(None)
    } else {
        solution::<D>(&case.reference, scene).map(Some)
    }
}

/// Trapezoid time mean of u(t).
fn time_mean(t: &[f64], u: &[f64]) -> f64 {
    t.windows(2)
        .zip(u.windows(2))
        .map(|(tw, uw)| 0.5 * (uw[0] + uw[1]) * (tw[1] - tw[0]))
        .sum::<f64>()
        / (t[t.len() - 1] - t[0])
}

/// Times at which `u` crosses its own time mean upwards, linearly interpolated.
fn up_crossings(t: &[f64], u: &[f64]) -> Vec<f64> {
    let mean = time_mean(t, u);
    (1..t.len())
        .filter(|&i| u[i - 1] < mean && u[i] >= mean)
        .map(|i| t[i - 1] + (mean - u[i - 1]) / (u[i] - u[i - 1]) * (t[i] - t[i - 1]))
        .collect()
}

/// Mean of the probe history (trapezoid); the period from crossings of the mean; the wave speed
/// `distance / lag` from each up-crossing at the first probe to the next at the second.
fn functional_value(kind: FunctionalKind, history: &[(f64, f64, f64)], distance: f64) -> f64 {
    if history.len() < 2 {
        return f64::NAN;
    }
    let t: Vec<f64> = history.iter().map(|h| h.0).collect();
    let u: Vec<f64> = history.iter().map(|h| h.1).collect();
    let mean = time_mean(&t, &u);
    match kind {
        FunctionalKind::MeanDisplacement => mean,
        FunctionalKind::Period => {
            let crossings: Vec<f64> = history
                .windows(2)
                .filter(|w| (w[0].1 - mean) * (w[1].1 - mean) < 0.0)
                .map(|w| w[0].0 + (mean - w[0].1) / (w[1].1 - w[0].1) * (w[1].0 - w[0].0))
                .collect();
            if crossings.len() < 2 {
                return f64::NAN;
            }
            2.0 * (crossings.last().unwrap() - crossings[0]) / (crossings.len() - 1) as f64
        }
        FunctionalKind::PeriodFit | FunctionalKind::CentreFit => {
            match crate::oscillation::fit_damped_sinusoid(&t, &u) {
                Some(f) if f.periods >= crate::oscillation::MIN_PERIODS => {
                    if kind == FunctionalKind::PeriodFit {
                        f.period
                    } else {
                        f.centre
                    }
                }
                _ => f64::NAN,
            }
        }
        FunctionalKind::FinalDisplacement => {
            let (t_end, u_end) = (t[t.len() - 1], u[u.len() - 1]);
            let from = t[0] + 0.8 * (t_end - t[0]);
            let still = t
                .iter()
                .zip(&u)
                .filter(|(ti, _)| **ti >= from)
                .all(|(_, ui)| (ui - u_end).abs() <= crate::case::SETTLED_TOL * u_end.abs());
            if still {
                u_end
            } else {
                f64::NAN
            }
        }
        FunctionalKind::WaveSpeed => {
            let u2: Vec<f64> = history.iter().map(|h| h.2).collect();
            if !distance.is_finite() || u2.iter().any(|x| !x.is_finite()) {
                return f64::NAN;
            }
            let (c1, c2) = (up_crossings(&t, &u), up_crossings(&t, &u2));
            let lags: Vec<f64> = c1
                .iter()
                .filter_map(|a| c2.iter().find(|&&b| b > *a).map(|b| b - a))
                .collect();
            if lags.is_empty() {
                return f64::NAN;
            }
            distance / (lags.iter().sum::<f64>() / lags.len() as f64)
        }
    }
}

/// Runs a case. `quick` runs the quick levels and variants; `progress(message, fraction)` is
/// called as it goes; `on_level` after every finished level (to write results incrementally).
pub fn run_case(
    case: &Case,
    quick: bool,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&str, f64),
    on_level: &mut dyn FnMut(&CaseResult),
) -> CaseResult {
    match case.scene.dimension {
        1 => run_case_d::<1>(case, quick, cancel, progress, on_level),
        2 => run_case_d::<2>(case, quick, cancel, progress, on_level),
        _ => run_case_d::<3>(case, quick, cancel, progress, on_level),
    }
}

fn run_case_d<const D: usize>(
    case: &Case,
    quick: bool,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&str, f64),
    on_level: &mut dyn FnMut(&CaseResult),
) -> CaseResult {
    let start = Instant::now();
    let refinements = case.study.levels(quick);
    let variants: Vec<&crate::case::Variant> =
        case.variants.iter().filter(|v| !quick || v.quick).collect();
    let functional_references = functional_reference(case);
    let history_reference = case
        .functionals
        .first()
        .filter(|f| f.kind == FunctionalKind::MeanDisplacement)
        .and_then(|f| functional_references.get(&f.name))
        .map(|r| r.0);
    let shape_reference = crate::references::deflection_curve(case, &functional_references, 2.0);
    let mut result = CaseResult {
        name: case.name.clone(),
        description: case.description.clone(),
        study: case.study.kind,
        variants: Vec::new(),
        gates: Vec::new(),
        functional_references,
        profiles: BTreeMap::new(),
        histories: BTreeMap::new(),
        history_reference,
        shapes: BTreeMap::new(),
        shape_reference,
        snapshots: BTreeMap::new(),
        run_time: 0.0,
        missing_levels: Vec::new(),
        last_good: Vec::new(),
        comparison: None,
        decomposition: Vec::new(),
    };
    let total = (variants.len() * refinements.len()) as f64;
    let mut done = 0.0;
    for variant in &variants {
        let mut vr = VariantResult {
            name: variant.name.clone(),
            solver: format!("{:?}", variant.solver),
            levels: Vec::new(),
            analyses: Vec::new(),
        };
        for &r in &refinements {
            if cancel.load(Ordering::Relaxed) {
                result.missing_levels.push(format!("{} x{r}", variant.name));
                continue;
            }
            let label = format!("{} / {} / x{r}", case.name, variant.name);
            let fail = |msg: String| LevelResult {
                refinement: r,
                h: f64::NAN,
                dt: f64::NAN,
                steps: 0,
                errors: BTreeMap::new(),
                functionals: BTreeMap::new(),
                run_time: 0.0,
                peak_memory: None,
                size: (0, 0),
                error: Some(msg),
                diverged: false,
                last_good_file: None,
                interrupted: false,
                energy: [f64::NAN; 2],
            };
            let level = match level_scene(case, variant, r) {
                Err(e) => fail(e),
                Ok(scene) => match (build(variant.solver, &scene), exact_for::<D>(case, &scene)) {
                    (Err(e), _) => fail(e.to_string()),
                    (_, Err(e)) => fail(format!("reference: {e}")),
                    (Ok(mut solver), Ok(exact)) => {
                        let t_end = scene.end_time;
                        let mut cb = |t: f64| progress(&label, (done + t / t_end) / total);
                        let (level, extras) = run_level::<D>(
                            case,
                            cancel,
                            solver.as_mut(),
                            exact.as_deref(),
                            &scene,
                            r,
                            &mut cb,
                        );
                        if !extras.profile.is_empty() {
                            result.profiles.insert(variant.name.clone(), extras.profile);
                        }
                        if !extras.history.is_empty() {
                            result
                                .histories
                                .insert(variant.name.clone(), extras.history);
                        }
                        if let Some(shape) = extras.shape {
                            result.shapes.insert(variant.name.clone(), shape);
                        }
                        if !extras.snapshots.is_empty() {
                            result
                                .snapshots
                                .insert(variant.name.clone(), extras.snapshots);
                        }
                        let mut level = level;
                        if let Some(state) = extras.last_good {
                            let file = format!("diverged_{}_x{r}.json", variant.name);
                            result.last_good.push((
                                file.clone(),
                                serde_json::json!({ "error": level.error, "last_good_state": state }),
                            ));
                            level.last_good_file = Some(file);
                        }
                        level
                    }
                },
            };
            vr.levels.push(level);
            done += 1.0;
            progress(&label, done / total);
            let mut snapshot = result.clone();
            snapshot.variants.push(vr.clone());
            on_level(&snapshot);
        }
        vr.analyses = analyse(case, &vr, &result.functional_references);
        result.variants.push(vr);
    }
    result.gates = gates(case, &result);
    result.comparison = comparison::<D>(case, &result, &variants, cancel, progress);
    result.decomposition =
        crate::decomposition::check::<D>(case, quick, &refinements, cancel, &mut |label| {
            progress(label, 1.0)
        });
    result.run_time = start.elapsed().as_secs_f64();
    result
}

/// The "paper vs improved" section: orders, errors and run times from the study, and the
/// largest stable C of both variants on the coarsest level (not for time studies, whose Δt is
/// fixed). None when the case names no comparison or either variant was not run.
fn comparison<const D: usize>(
    case: &Case,
    result: &CaseResult,
    variants: &[&crate::case::Variant],
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&str, f64),
) -> Option<crate::compare::ComparisonResult> {
    let spec = case.comparison.as_ref()?;
    let index = |name: &str| result.variants.iter().position(|v| v.name == name);
    let (p, i) = (index(&spec.paper)?, index(&spec.improved)?);
    let measures = crate::compare::measures(case, result, p, i);
    let first = case
        .measures
        .first()
        .cloned()
        .or_else(|| case.functionals.first().map(|f| f.name.clone()))?;
    let r0 = *case.study.refinements.first()?;
    let mut limit = |k: usize| -> Option<crate::compare::CflLimit> {
        let variant = *variants
            .iter()
            .find(|v| v.name == result.variants[k].name)?;
        let base = result.variants[k]
            .levels
            .first()
            .filter(|l| l.error.is_none())
            .filter(|l| l.run_time <= crate::compare::MAX_BISECTION_LEVEL_TIME)?;
        let label = format!("{} / {} / largest stable C", case.name, variant.name);
        let own_cfl = level_scene(case, variant, r0).ok()?.scheme.cfl;
        let mut run = |c: f64| -> Option<LevelResult> {
            progress(&label, 1.0);
            let mut v = variant.clone();
            v.scheme.insert("cfl".into(), serde_json::Value::from(c));
            let scene = level_scene(case, &v, r0).ok()?;
            let mut solver = build(v.solver, &scene).ok()?;
            let exact = exact_for::<D>(case, &scene).ok()?;
            // An unstable run's speed grows and its CFL step shrinks: stop it once it has taken
            // four times the steps a stable run at this C takes.
            let budget = (4.0 * base.steps as f64 * own_cfl / c) as u64 + 100;
            let stop = AtomicBool::new(false);
            let mut steps = 0u64;
            let (mut level, _) = run_level::<D>(
                case,
                &stop,
                solver.as_mut(),
                exact.as_deref(),
                &scene,
                r0,
                &mut |_| {
                    steps += 1;
                    if steps > budget || cancel.load(Ordering::Relaxed) {
                        stop.store(true, Ordering::Relaxed);
                    }
                },
            );
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            if level.interrupted {
                level.error = Some(format!(
                    "the time step collapsed: more than {budget} steps, four times a stable run's"
                ));
            }
            Some(level)
        };
        let reference = result.functional_references.get(&first).map(|r| r.0);
        let rel = |v: f64| match reference {
            Some(r) => ((v - r) / r).abs(),
            None => v,
        };
        let b = &case.scene.boundaries;
        let forced = case.scene.body_force.is_some()
            || [&b.x_min, &b.x_max, &b.y_min, &b.y_max, &b.z_min, &b.z_max]
                .iter()
                .any(|f| matches!(f, Some(mpfv_solver::scene::BoundarySpec::Prescribed(_))));
        let mut limit =
            crate::compare::cfl_limit(variant, base, forced, &first, &rel, cancel, &mut run);
        limit.predicted = level_scene(case, variant, r0)
            .ok()
            .and_then(|s| crate::compare::von_neumann_prediction(&s));
        Some(limit)
    };
    let cfl = if case.study.kind == StudyKind::Time {
        None
    } else {
        match (limit(p), limit(i)) {
            (Some(a), Some(b)) => Some([a, b]),
            _ => None,
        }
    };
    Some(crate::compare::ComparisonResult {
        variants: [spec.paper.clone(), spec.improved.clone()],
        options: spec
            .options
            .iter()
            .filter(|o| index(o).is_some())
            .cloned()
            .collect(),
        measures,
        cfl,
        cfl_criterion: crate::compare::cfl_criterion(&first),
    })
}

/// Series (h, value) of a measure or functional over the levels that succeeded.
pub fn series(v: &VariantResult, kind: StudyKind, measure: &str) -> (Vec<f64>, Vec<f64>) {
    v.levels
        .iter()
        .filter(|l| l.error.is_none())
        .filter_map(|l| {
            // A time study refines Δt at a fixed mesh: orders are against Δt.
            let x = match kind {
                StudyKind::Time => l.dt,
                StudyKind::Space | StudyKind::Both => l.h,
            };
            l.errors
                .get(measure)
                .or(l.functionals.get(measure))
                .map(|e| (x, *e))
        })
        .filter(|(_, e)| e.is_finite())
        .unzip()
}

fn functional_error(case: &CaseResult, name: &str, values: &[f64]) -> Option<Vec<f64>> {
    let (reference, _) = case.functional_references.get(name)?;
    Some(
        values
            .iter()
            .map(|v| ((v - reference) / reference).abs())
            .collect(),
    )
}

fn analyse(
    case: &Case,
    v: &VariantResult,
    references: &BTreeMap<String, (f64, String)>,
) -> Vec<MeasureAnalysis> {
    let mut out = Vec::new();
    for m in &case.measures {
        let (h, e) = series(v, case.study.kind, m);
        if e.len() < 2 {
            continue;
        }
        out.push(MeasureAnalysis {
            measure: m.clone(),
            pairwise: pairwise_orders(&h, &e),
            fitted: fitted_order(&h, &e, 3),
            description: describe_convergence(&h, &e),
            gci: None,
        });
    }
    for f in &case.functionals {
        let (h, vals) = series(v, case.study.kind, &f.name);
        if vals.len() < 2 {
            continue;
        }
        let g = gci(&vals, &h);
        let (pairwise, fitted, description) = match g {
            Some(g) => (
                Vec::new(),
                g.order,
                format!(
                    "GCI order {:.2}, extrapolated {:.5e}, GCI_fine {:.2}% (asymptotic ratio {:.3}){}",
                    g.order,
                    g.extrapolated,
                    100.0 * g.gci_fine,
                    g.asymptotic_ratio,
                    references
                        .get(&f.name)
                        .map(|(r, _)| gci_band_note(*r, *vals.last().unwrap(), &g))
                        .unwrap_or_default()
                ),
            ),
            None => (Vec::new(), f64::NAN, "GCI needs three levels".into()),
        };
        out.push(MeasureAnalysis {
            measure: f.name.clone(),
            pairwise,
            fitted,
            description,
            gci: g,
        });
    }
    out
}

/// Whether the reference lies in the fine level's GCI band `f1 (1 ± GCI_fine)`: the band that,
/// by Roache's construction, holds the mesh-converged value; a reference outside it means the
/// levels do not converge toward it (or not yet at the observed order).
fn gci_band_note(reference: f64, finest: f64, g: &crate::analysis::Gci) -> String {
    let half = g.gci_fine * finest.abs();
    let off = (reference - finest).abs();
    format!(
        "; the reference {reference:.5e} is {} the fine band {finest:.5e} ± {half:.2e} (|reference − finest| = {off:.2e})",
        if off <= half { "inside" } else { "OUTSIDE" }
    )
}

/// The verdict of every gate of the case (gate policy: [`crate::case::Gate`]).
fn gates(case: &Case, result: &CaseResult) -> Vec<GateResult> {
    case.gates
        .iter()
        .map(|g| {
            let mut out = GateResult {
                measure: g.measure.clone(),
                variant: g.variant.clone(),
                expected_order: g.expected_order,
                reason: g.reason.clone(),
                tolerance: g.order_tolerance(),
                threshold: g.threshold(),
                observed_order: f64::NAN,
                pairwise: Vec::new(),
                finest_error: f64::NAN,
                max_error: g
                    .max_error
                    .map(|m| (m, g.max_error_source.clone().unwrap_or_default())),
                known_failure: g.known_failure.clone(),
                verdict: Verdict::NotRun,
                detail: String::new(),
            };
            let (verdict, detail) = gate_check(case, result, g, &mut out);
            out.verdict = match g.known_failure {
                Some(_) => verdict.as_known_failure(),
                None => verdict,
            };
            out.detail = detail;
            out
        })
        .collect()
}

/// The unmarked verdict of one gate and why; fills the observed numbers into `out`.
fn gate_check(
    case: &Case,
    result: &CaseResult,
    g: &crate::case::Gate,
    out: &mut GateResult,
) -> (Verdict, String) {
    let Some(v) = result.variants.iter().find(|v| v.name == g.variant) else {
        return (Verdict::NotRun, "the variant did not run".into());
    };
    if v.levels.iter().any(|l| l.interrupted)
        || result
            .missing_levels
            .iter()
            .any(|m| m.starts_with(&format!("{} x", g.variant)))
    {
        return (
            Verdict::NotRun,
            "not run: interrupted by the user before its levels finished".into(),
        );
    }
    if let Some(l) = v.levels.iter().find(|l| l.error.is_some()) {
        return (
            Verdict::Fail,
            format!(
                "level x{} failed: {}",
                l.refinement,
                l.error.clone().unwrap_or_default()
            ),
        );
    }
    let (h, vals) = series(v, case.study.kind, &g.measure);
    let errs = functional_error(result, &g.measure, &vals).unwrap_or(vals.clone());
    if errs.len() < v.levels.len() {
        return (
            Verdict::Fail,
            format!(
                "{} of {} levels have no finite value of {}",
                v.levels.len() - errs.len(),
                v.levels.len(),
                g.measure
            ),
        );
    }
    let (mut verdict, p, order_detail) = order_verdict(
        &h,
        &errs,
        g.fit_levels,
        g.threshold(),
        g.asymptotic_spread(),
    );
    out.observed_order = p;
    // The levels the verdict fitted (at least three where there are three).
    let k = g.fit_levels.max(3).min(h.len());
    if k >= 2 {
        out.pairwise = pairwise_orders(&h[h.len() - k..], &errs[errs.len() - k..]);
    }
    let mut detail = vec![format!(
        "order: {order_detail} (expected {:.2} − tolerance {:.2})",
        g.expected_order,
        g.order_tolerance()
    )];
    let last = errs.last().copied().unwrap_or(f64::NAN);
    out.finest_error = last;
    if let Some(max) = g.max_error {
        let met = last <= max;
        if !met {
            verdict = Verdict::Fail;
        }
        detail.push(format!(
            "finest relative error {last:.3e} {} {max:.3e} ({})",
            if met { "<=" } else { ">" },
            g.max_error_source.as_deref().unwrap_or("")
        ));
    }
    (verdict, detail.join("; "))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A first-order series f = 1 + h: the reference 1 lies in the fine band (half-width
    /// 1.25 × 0.1 / (2 − 1) = 0.125 around 1.1); a reference of 0.5 does not.
    #[test]
    fn gci_band_holds_the_limit_of_a_converging_series() {
        let h = [0.4, 0.2, 0.1];
        let vals: Vec<f64> = h.iter().map(|h| 1.0 + h).collect();
        let g = crate::analysis::gci(&vals, &h).unwrap();
        assert!(gci_band_note(1.0, vals[2], &g).contains(" inside "));
        assert!(gci_band_note(0.5, vals[2], &g).contains(" OUTSIDE "));
    }

    /// Functionals of synthetic probe histories: a sine about an offset, and the same sine
    /// delayed by d/c at a second probe d downstream.
    #[test]
    fn functionals_of_known_histories() {
        let (period, offset, c, d) = (0.2, -0.3, 40.0, 0.25);
        let w = 2.0 * std::f64::consts::PI / period;
        let history: Vec<(f64, f64, f64)> = (0..=4000)
            .map(|k| {
                let t = 0.8 * k as f64 / 4000.0;
                (t, offset + (w * t).sin(), offset + (w * (t - d / c)).sin())
            })
            .collect();
        let mean = functional_value(FunctionalKind::MeanDisplacement, &history, f64::NAN);
        assert!((mean - offset).abs() < 1e-6, "{mean}");
        let p = functional_value(FunctionalKind::Period, &history, f64::NAN);
        assert!((p - period).abs() < 1e-6, "{p}");
        // The fit: over 4 periods (0.8 s) exact; over one period (the first 0.2 s) refused.
        let pf = functional_value(FunctionalKind::PeriodFit, &history, f64::NAN);
        assert!((pf - period).abs() < 1e-8, "{pf}");
        let cf = functional_value(FunctionalKind::CentreFit, &history, f64::NAN);
        assert!((cf - offset).abs() < 1e-8, "{cf}");
        let short: Vec<_> = history.iter().take(1001).copied().collect();
        assert!(functional_value(FunctionalKind::PeriodFit, &short, f64::NAN).is_nan());
        let speed = functional_value(FunctionalKind::WaveSpeed, &history, d);
        assert!((speed - c).abs() < 1e-4 * c, "{speed}");
        // Without a second probe there is no speed.
        let single: Vec<_> = history.iter().map(|h| (h.0, h.1, f64::NAN)).collect();
        assert!(functional_value(FunctionalKind::WaveSpeed, &single, d).is_nan());
    }
}
