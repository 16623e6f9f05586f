//! Runs a case: every variant on every level, errors against the reference, functionals, then
//! orders, GCI and gate verdicts. A level that diverges or errors is recorded with its error and
//! the study goes on.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::Serialize;

use crate::analysis::{Gci, Verdict};
use crate::case::{level_scene, Case, FunctionalKind, StudyKind, Variant};
use crate::references::functional_reference;
use crate::solver::build;

pub mod comparison;
mod functionals;
mod gates;
mod level;
mod norms;
pub mod resume;

pub(crate) use gates::functional_error_of;
pub(crate) use level::run_level;
use level::LevelExtras;
pub use level::STEP_BUDGET_FACTOR;
pub use level::{peak_memory, reset_peak_memory};
pub(crate) use norms::exact_for;

/// Interface cells (φ below this) are left out of field norms: their mixture values ρ = φρ̄,
/// σ = φσ̄ are not the solid's, so they measure the smeared surface, not the scheme's accuracy.
pub const MIN_FRACTION: f64 = 0.99;

/// One run of one variant on one level.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct LevelResult {
    /// Refinement factor.
    pub refinement: u32,
    /// Cell size along x (m).
    #[serde(deserialize_with = "resume::f64_or_nan")]
    pub h: f64,
    /// Mean time step (s).
    #[serde(deserialize_with = "resume::f64_or_nan")]
    pub dt: f64,
    /// Steps.
    pub steps: u64,
    /// Relative errors by measure name.
    #[serde(deserialize_with = "resume::map_or_nan")]
    pub errors: BTreeMap<String, f64>,
    /// Functionals by name.
    #[serde(deserialize_with = "resume::map_or_nan")]
    pub functionals: BTreeMap<String, f64>,
    /// The reference of a displacement functional at the material point its probe read (the
    /// marker nearest the nominal point; [`crate::references::probe_references`]), by name,
    /// where the reference is a field; its errors are against this value, not the case's.
    #[serde(
        default,
        skip_serializing_if = "BTreeMap::is_empty",
        deserialize_with = "resume::map_or_nan"
    )]
    pub probe_references: BTreeMap<String, f64>,
    /// Wall time (s).
    #[serde(deserialize_with = "resume::f64_or_nan")]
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
    #[serde(deserialize_with = "resume::pair_or_nan")]
    pub energy: [f64; 2],
    /// The worst value of each invariant the solver watched (`mpfv_solver::watchdog::Worst`:
    /// marker mass budget, mesh/marker mass gap, energy growth, J range), if it watches any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub invariants: Option<serde_json::Value>,
    /// The run's identity for `--resume` (scene, solver, code; [`resume::level_key`]); absent
    /// with uncommitted changes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub key: Option<String>,
    /// Taken from an earlier run's results by `--resume`, not run now.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub reused: bool,
}

/// (t, kinetic + strain + potential, kinetic) of every record of a solver's diagnostics history
/// (records without a potential count it as 0: the solver has no body force).
pub(crate) fn energy_records(diagnostics: &serde_json::Value) -> Vec<[f64; 3]> {
    diagnostics
        .as_array()
        .map(|records| {
            records
                .iter()
                .filter_map(|r| {
                    let (k, w) = (
                        r.get("kinetic_energy")?.as_f64()?,
                        r.get("strain_energy")?.as_f64()?,
                    );
                    // serde writes NaN as null: a body-force field's potential stays NaN.
                    let p = match r.get("potential_energy") {
                        None => 0.0,
                        Some(v) => v.as_f64().unwrap_or(f64::NAN),
                    };
                    Some([r.get("time")?.as_f64()?, k + w + p, k])
                })
                .collect()
        })
        .unwrap_or_default()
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
    /// Solver name, as case files give it (`eulerian_marker`, `lagrangian1d` or a registered one).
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
    /// An exact gate: every level within `max_error`, no order fitted.
    #[serde(default)]
    pub exact: bool,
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
    /// Where it came from ([`crate::provenance::line`]: commit, changes, command, date, cores).
    pub provenance: String,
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
    /// The total energy's change over the largest kinetic energy, (t, (E − E(0)) / K_max), on
    /// the finest level of each variant, when the case measures an energy drift.
    #[serde(default)]
    pub energies: BTreeMap<String, Vec<[f64; 2]>>,
    /// The same histories with every sample, for the figure's CSV (not in the results file).
    #[serde(skip)]
    pub histories_full: BTreeMap<String, Vec<[f64; 2]>>,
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
    /// Levels not run because the user interrupted (`variant xR`).
    pub missing_levels: Vec<String>,
    /// Last good states of diverged levels: (file name, `{ error, last_good_state }`), written
    /// beside `results.json` (not inside it).
    #[serde(skip)]
    pub last_good: Vec<(String, serde_json::Value)>,
    /// The "paper vs recommended" section, when the case names the two variants.
    pub comparison: Option<comparison::ComparisonResult>,
    /// Runs on several ranks against the single process.
    pub decomposition: Vec<crate::decomposition::DecompositionRow>,
}

/// A case's study: every variant on every level, the analyses, the gates and the decomposition
/// check (the comparison is added by [`crate::run_case`]); with the variants it ran. `quick` runs
/// the quick levels and variants; `progress(message, fraction)` is called as it goes; `on_level`
/// after every finished level (to write results incrementally).
pub(crate) fn run_study<'a, const D: usize>(
    case: &'a Case,
    suite: crate::case::Suite,
    previous: &resume::Previous,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&str, f64),
    on_level: &mut dyn FnMut(&CaseResult),
) -> (CaseResult, Vec<&'a Variant>) {
    let refinements = case.study.levels(suite);
    let variants: Vec<&Variant> = case.variants.iter().filter(|v| v.in_suite(suite)).collect();
    let mut result = empty_result(case);
    let total = (variants.len() * refinements.len()) as f64;
    let mut done = 0.0;
    for variant in &variants {
        let mut vr = VariantResult {
            name: variant.name.clone(),
            solver: variant.solver.name().to_string(),
            levels: Vec::new(),
            analyses: Vec::new(),
        };
        for &r in &refinements {
            if cancel.load(Ordering::Relaxed) {
                result.missing_levels.push(format!("{} x{r}", variant.name));
                continue;
            }
            let label = format!("{} / {} / x{r}", case.name, variant.name);
            let key = resume::level_key(case, variant, r);
            let level = match previous.level(&variant.name, r, &key) {
                Some(mut level) => {
                    level.reused = true;
                    if Some(&r) == refinements.last() {
                        previous.restore_extras(&variant.name, &mut result);
                    }
                    level
                }
                None => {
                    let mut cb = |f: f64| progress(&label, (done + f) / total);
                    let mut level =
                        run_one_level::<D>(case, variant, r, cancel, &mut result, &mut cb);
                    level.key = key;
                    level
                }
            };
            vr.levels.push(level);
            done += 1.0;
            progress(&label, done / total);
            let mut snapshot = result.clone();
            snapshot.variants.push(vr.clone());
            on_level(&snapshot);
        }
        vr.analyses = gates::analyse(case, &vr, &result.functional_references);
        result.variants.push(vr);
    }
    result.gates = gates::gates(case, &result);
    result.decomposition =
        crate::decomposition::check::<D>(case, suite, &refinements, cancel, &mut |label| {
            progress(label, 1.0)
        });
    (result, variants)
}

/// A case's result before any level ran: its references, no variants.
fn empty_result(case: &Case) -> CaseResult {
    let functional_references = functional_reference(case);
    let history_reference = case
        .functionals
        .first()
        .filter(|f| f.kind == FunctionalKind::MeanDisplacement)
        .and_then(|f| functional_references.get(&f.name))
        .map(|r| r.0);
    let shape_reference = crate::references::deflection_curve(case, &functional_references, 2.0);
    CaseResult {
        name: case.name.clone(),
        description: case.description.clone(),
        provenance: crate::provenance::line().to_string(),
        study: case.study.kind,
        variants: Vec::new(),
        gates: Vec::new(),
        functional_references,
        profiles: BTreeMap::new(),
        histories: BTreeMap::new(),
        histories_full: BTreeMap::new(),
        energies: BTreeMap::new(),
        history_reference,
        shapes: BTreeMap::new(),
        shape_reference,
        snapshots: BTreeMap::new(),
        run_time: 0.0,
        missing_levels: Vec::new(),
        last_good: Vec::new(),
        comparison: None,
        decomposition: Vec::new(),
    }
}

/// A level that did not start, with why.
fn failed_level(refinement: u32, msg: String) -> LevelResult {
    LevelResult {
        refinement,
        h: f64::NAN,
        dt: f64::NAN,
        steps: 0,
        errors: BTreeMap::new(),
        functionals: BTreeMap::new(),
        probe_references: BTreeMap::new(),
        run_time: 0.0,
        peak_memory: None,
        size: (0, 0),
        error: Some(msg),
        diverged: false,
        last_good_file: None,
        interrupted: false,
        energy: [f64::NAN; 2],
        invariants: None,
        key: None,
        reused: false,
    }
}

/// Builds and runs level `r` of `variant`; keeps its plots' data (and a diverged run's last good
/// state) in `result`. `progress` gets the fraction of the level's end time reached.
fn run_one_level<const D: usize>(
    case: &Case,
    variant: &Variant,
    r: u32,
    cancel: &AtomicBool,
    result: &mut CaseResult,
    progress: &mut dyn FnMut(f64),
) -> LevelResult {
    let scene = match level_scene(case, variant, r) {
        Err(e) => return failed_level(r, e.to_string()),
        Ok(scene) => scene,
    };
    let (mut solver, exact) = match (build(&variant.solver, &scene), exact_for::<D>(case, &scene)) {
        (Err(e), _) => return failed_level(r, e.to_string()),
        (_, Err(e)) => return failed_level(r, format!("reference: {e}")),
        (Ok(solver), Ok(exact)) => (solver, exact),
    };
    let t_end = scene.end_time;
    let mut cb = |t: f64| progress(t / t_end);
    let (mut level, extras) = run_level::<D>(
        case,
        cancel,
        solver.as_mut(),
        exact.as_deref(),
        &scene,
        r,
        &mut cb,
    );
    let name = &variant.name;
    if let Some(file) = keep_extras(result, name, r, &level, extras) {
        level.last_good_file = Some(file);
    }
    level
}

/// Keeps a level's plot data in `result` under the variant's name (a later, finer level
/// replaces a coarser one's); returns the file the last good state of a diverged run goes to.
fn keep_extras(
    result: &mut CaseResult,
    name: &str,
    r: u32,
    level: &LevelResult,
    extras: LevelExtras,
) -> Option<String> {
    if !extras.profile.is_empty() {
        result.profiles.insert(name.to_string(), extras.profile);
    }
    if !extras.history.is_empty() {
        result.histories.insert(name.to_string(), extras.history);
        result
            .histories_full
            .insert(name.to_string(), extras.history_full);
    }
    if !extras.energy.is_empty() {
        result.energies.insert(name.to_string(), extras.energy);
    }
    if let Some(shape) = extras.shape {
        result.shapes.insert(name.to_string(), shape);
    }
    if !extras.snapshots.is_empty() {
        result.snapshots.insert(name.to_string(), extras.snapshots);
    }
    let state = extras.last_good?;
    let file = format!("diverged_{name}_x{r}.json");
    result.last_good.push((
        file.clone(),
        serde_json::json!({ "error": level.error, "last_good_state": state }),
    ));
    Some(file)
}

impl CaseResult {
    /// The measures after the first (the first is `convergence`; each other has its own
    /// `convergence_<measure>` chart).
    pub fn other_measures(&self) -> Vec<String> {
        self.variants
            .first()
            .map(|v| {
                v.analyses
                    .iter()
                    .skip(1)
                    .map(|a| a.measure.clone())
                    .collect()
            })
            .unwrap_or_default()
    }

    /// Series (h, value) of a measure or functional of variant number `variant` (see
    /// [`series`]).
    pub fn measure_series(&self, variant: usize, measure: &str) -> (Vec<f64>, Vec<f64>) {
        series(&self.variants[variant], self.study, measure)
    }

    /// Series (h or Δt, error) of a measure, or of a functional against its reference
    /// ([`error_series`]).
    pub fn error_series(&self, variant: usize, measure: &str) -> (Vec<f64>, Vec<f64>) {
        let reference = self.functional_references.get(measure).map(|r| r.0);
        error_series(&self.variants[variant], self.study, measure, reference)
    }
}

/// Series (h or Δt, error) over the levels that succeeded: a measure's error, or a functional's
/// error against the reference at its level's probed material point
/// ([`LevelResult::probe_references`]), else against `reference` (the case's), else its value.
pub fn error_series(
    v: &VariantResult,
    kind: StudyKind,
    measure: &str,
    reference: Option<f64>,
) -> (Vec<f64>, Vec<f64>) {
    over_levels(v, kind, |l| level_error(l, measure, reference))
}

/// (h or Δt, `value(level)`) over the levels that succeeded and have a finite value.
fn over_levels(
    v: &VariantResult,
    kind: StudyKind,
    value: impl Fn(&LevelResult) -> Option<f64>,
) -> (Vec<f64>, Vec<f64>) {
    v.levels
        .iter()
        .filter(|l| l.error.is_none())
        .filter_map(|l| {
            // A time study refines Δt at a fixed mesh: orders are against Δt.
            let x = match kind {
                StudyKind::Time => l.dt,
                StudyKind::Space | StudyKind::Both => l.h,
            };
            value(l).map(|e| (x, e))
        })
        .filter(|(_, e)| e.is_finite())
        .unzip()
}

/// A level's error of a measure, or of a functional against the reference at its probed
/// material point ([`LevelResult::probe_references`]), else against `reference` (the case's);
/// a functional without either gives its value. None when the level has no such value.
pub fn level_error(l: &LevelResult, measure: &str, reference: Option<f64>) -> Option<f64> {
    if let Some(e) = l.errors.get(measure) {
        return Some(*e);
    }
    let value = *l.functionals.get(measure)?;
    let r = l.probe_references.get(measure).copied().or(reference);
    Some(r.map_or(value, |r| functional_error_of(value, r)))
}

/// Series (h, value) of a measure or functional over the levels that succeeded.
pub fn series(v: &VariantResult, kind: StudyKind, measure: &str) -> (Vec<f64>, Vec<f64>) {
    over_levels(v, kind, |l| {
        l.errors
            .get(measure)
            .or(l.functionals.get(measure))
            .copied()
    })
}
