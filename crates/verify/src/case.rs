//! Case files (`verification/*.json`): a scene template, a reference, a refinement study, the
//! variants to compare, what to measure, and gates. See `verification/README.md`.

use mpfv_solver::scene::{NamedField, Scene};
use serde::{Deserialize, Serialize};

use crate::solver::SolverKind;

/// A verification case.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Unique name (also the report folder).
    pub name: String,
    /// What the case shows, in a sentence or two.
    pub description: String,
    /// Scene template; the study overrides `domain.cells` (and `scheme.dt` for time studies).
    pub scene: Scene,
    /// The exact or reference solution the errors are measured against.
    pub reference: NamedField,
    /// Refinement study.
    pub study: Study,
    /// Variants compared (density handling first); default: the five density handlings.
    #[serde(default)]
    pub variants: Vec<Variant>,
    /// Field error measures, e.g. `velocity_l2`, `stress_linf`, `density_l1`, `displacement_l2`,
    /// with an optional `_time` suffix for the time-integrated norm.
    #[serde(default)]
    pub measures: Vec<String>,
    /// Scalar functionals.
    #[serde(default)]
    pub functionals: Vec<FunctionalSpec>,
    /// Gates.
    #[serde(default)]
    pub gates: Vec<Gate>,
    /// Part of the CI-sized suite (`--quick`).
    #[serde(default)]
    pub quick: bool,
    /// Output samples over the run for time-integrated norms (default 8).
    #[serde(default = "default_samples")]
    pub time_samples: usize,
    /// The paper's scheme against the improved options, side by side in the report.
    #[serde(default)]
    pub comparison: Option<Comparison>,
    /// Runs on several ranks against the single process (see [`crate::decomposition`]).
    #[serde(default)]
    pub decomposition: Option<crate::decomposition::DecompositionSpec>,
}

/// Two of the case's variants compared in the report's "paper vs improved" section:
/// convergence, observed orders, error against run time and the largest stable Courant number.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Comparison {
    /// The paper's scheme (a variant with the default options).
    pub paper: String,
    /// The improved options together.
    pub improved: String,
    /// Variants that add one option each to the paper's scheme, shown beside both so that the
    /// report attributes each gain or loss.
    #[serde(default)]
    pub options: Vec<String>,
}

fn default_samples() -> usize {
    8
}

/// Kind of refinement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyKind {
    /// Cells × r at fixed CFL.
    Space,
    /// Fixed (finest) mesh, Δt / r.
    Time,
    /// Cells × r and Δt / r together.
    Both,
}

/// A refinement study.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    /// Kind.
    pub kind: StudyKind,
    /// Refinement factors relative to the template (ascending), e.g. `[1, 2, 4, 8]`.
    pub refinements: Vec<u32>,
    /// How many of the coarsest levels the quick suite runs (default all).
    #[serde(default)]
    pub quick_levels: Option<usize>,
    /// Base time step for `time` and `both` studies (s).
    #[serde(default)]
    pub dt: Option<f64>,
}

impl Study {
    /// The refinements run: all of them, or under `--quick` the `quick_levels` coarsest (at
    /// least two).
    pub fn levels(&self, quick: bool) -> Vec<u32> {
        let n = if quick {
            self.quick_levels.unwrap_or(self.refinements.len())
        } else {
            self.refinements.len()
        };
        self.refinements.iter().copied().take(n.max(2)).collect()
    }
}

/// One variant: a name, a solver, and scheme overrides merged into the scene's `scheme`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// Name in reports.
    pub name: String,
    /// Solver (default the Eulerian marker scheme).
    #[serde(default)]
    pub solver: SolverKind,
    /// Scheme overrides, e.g. `{"density": "nonconservative"}`.
    #[serde(default)]
    pub scheme: serde_json::Map<String, serde_json::Value>,
    /// Run in the quick suite (default true).
    #[serde(default = "yes")]
    pub quick: bool,
}

fn yes() -> bool {
    true
}

/// A scalar functional measured from a probe's displacement history.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FunctionalSpec {
    /// Name in reports.
    pub name: String,
    /// What to compute.
    pub kind: FunctionalKind,
    /// Reference position of the probe (m).
    pub probe: Vec<f64>,
    /// Displacement component (0 = x).
    pub component: usize,
    /// Second probe, downstream of `probe` (`wave_speed` only).
    #[serde(default)]
    pub probe2: Option<Vec<f64>>,
}

/// Functional kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FunctionalKind {
    /// Time average of the probe displacement over the whole run (the static deflection of an
    /// undamped oscillation about it, when the run covers whole periods).
    MeanDisplacement,
    /// Period from the mean spacing of up-crossings of the mean.
    Period,
    /// Wave speed: the distance between `probe` and `probe2` over the mean lag from each
    /// up-crossing of the mean at `probe` to the next one at `probe2`.
    WaveSpeed,
    /// Period of a least-squares damped-sinusoid fit over the whole history
    /// ([`crate::oscillation`]); NaN unless the history spans at least
    /// [`crate::oscillation::MIN_PERIODS`] of its own fitted periods.
    PeriodFit,
    /// Centre of the same fit: the position the oscillation is about (the static deflection
    /// under a suddenly applied load), unbiased by where the run ends.
    CentreFit,
    /// The probe displacement at the end of the run: the static state of a damped run
    /// (`scheme.damping`) that has settled; NaN unless it has (over the last fifth of the run the
    /// displacement stays within [`SETTLED_TOL`] of its final value, relative to it).
    FinalDisplacement,
}

/// How still a damped run's last fifth must be for its end to count as its static state.
pub const SETTLED_TOL: f64 = 1e-3;

/// The order tolerance every gate uses unless it states its own (with a reason): the checked
/// threshold is `expected_order − ORDER_TOLERANCE`. 0.2 is the spread of observed orders we
/// accept from a least-squares fit over three levels of a smooth solution in its asymptotic
/// range (the leading error term's neighbours shift a fitted order by O(h) relative, ~0.1 on
/// these meshes, and the fit over three levels halves the effect of one noisy level).
pub const ORDER_TOLERANCE: f64 = 0.2;

/// A gate on the study's results (gate policy: `verification/README.md`).
///
/// The order check is always made: the least-squares order over the finest `fit_levels` must be
/// at least `expected_order − tolerance`. `max_error` adds a limit on the finest level's
/// relative error, which must come from outside this code (`max_error_source`). A gate the code
/// does not meet today carries `known_failure` with its reason: it is reported as a known
/// failure, does not fail `--gate`, fails `--strict`, and a known failure that passes is
/// reported as an unexpected pass.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gate {
    /// A measure name or functional name.
    pub measure: String,
    /// Variant the gate applies to.
    pub variant: String,
    /// Order expected from the analysis of the scheme.
    pub expected_order: f64,
    /// Why that order is expected (the analysis).
    pub reason: String,
    /// Levels in the fit (default 3; the quick suite uses what it has).
    #[serde(default = "three")]
    pub fit_levels: usize,
    /// A tolerance other than [`ORDER_TOLERANCE`]; needs `tolerance_reason`.
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// Why this gate needs its own tolerance.
    #[serde(default)]
    pub tolerance_reason: Option<String>,
    /// Largest allowed relative error (or relative functional error) on the finest level.
    #[serde(default)]
    pub max_error: Option<f64>,
    /// Where `max_error` comes from: a peer's figure, a paper, the physics. Required with it.
    #[serde(default)]
    pub max_error_source: Option<String>,
    /// The code does not meet this gate today: why (known failure, xfail).
    #[serde(default)]
    pub known_failure: Option<String>,
}

impl Gate {
    /// The order tolerance in force.
    pub fn order_tolerance(&self) -> f64 {
        self.tolerance.unwrap_or(ORDER_TOLERANCE)
    }

    /// The order the gate checks: expected − tolerance.
    pub fn threshold(&self) -> f64 {
        self.expected_order - self.order_tolerance()
    }

    /// Pairwise orders within the fit that differ by more than this mean the levels are not yet
    /// in one asymptotic regime: the gate is inconclusive, not pass. Twice the tolerance: two
    /// pairwise orders each within the tolerance of one true order differ by at most that.
    pub fn asymptotic_spread(&self) -> f64 {
        2.0 * self.order_tolerance()
    }
}

fn three() -> usize {
    3
}

/// A case file that failed to parse or validate.
#[derive(Clone, Debug, thiserror::Error)]
#[error("{file}: {path}: {message}")]
pub struct CaseError {
    /// File.
    pub file: String,
    /// JSON path.
    pub path: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

/// A parsed measure name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Measure {
    /// velocity, stress, density, displacement.
    pub field: Field,
    /// l1, l2, linf.
    pub norm: Norm,
    /// Time-integrated over the run (else at the end time).
    pub time_integrated: bool,
}

/// Measured field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Field {
    /// Velocity at cells.
    Velocity,
    /// Stress at cells.
    Stress,
    /// Density at cells.
    Density,
    /// Displacement at markers.
    Displacement,
}

/// Norm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Norm {
    /// Σ w |e| / Σ w.
    L1,
    /// sqrt(Σ w e² / Σ w).
    L2,
    /// max |e|.
    Linf,
}

impl Measure {
    /// Parses `velocity_l2`, `stress_linf_time`, ...
    pub fn parse(s: &str) -> Result<Measure, String> {
        let (base, time_integrated) = match s.strip_suffix("_time") {
            Some(b) => (b, true),
            None => (s, false),
        };
        let (field, norm) = base
            .rsplit_once('_')
            .ok_or_else(|| format!("'{s}' is not FIELD_NORM[_time]"))?;
        let field = match field {
            "velocity" => Field::Velocity,
            "stress" => Field::Stress,
            "density" => Field::Density,
            "displacement" => Field::Displacement,
            f => {
                return Err(format!(
                    "field '{f}' is not one of velocity, stress, density, displacement"
                ))
            }
        };
        let norm = match norm {
            "l1" => Norm::L1,
            "l2" => Norm::L2,
            "linf" => Norm::Linf,
            n => return Err(format!("norm '{n}' is not one of l1, l2, linf")),
        };
        Ok(Measure {
            field,
            norm,
            time_integrated,
        })
    }
}

impl Case {
    /// Parses and validates a case file's text.
    pub fn from_json(file: &str, text: &str) -> Result<Case, CaseError> {
        let err = |path: &str, message: String| CaseError {
            file: file.into(),
            path: path.into(),
            message,
        };
        if text.trim().is_empty() {
            return Err(err("(file)", "empty; a case is a JSON object".into()));
        }
        if !text.trim_start().starts_with('{') {
            return Err(err(
                "(file)",
                "a case is a JSON object `{ ... }`; this text does not start with `{`".into(),
            ));
        }
        let de = &mut serde_json::Deserializer::from_str(text);
        let mut case: Case = serde_path_to_error::deserialize(&mut *de).map_err(|e| {
            let path = match e.path().to_string().as_str() {
                "." => "(root)".to_string(),
                "?" => "(file)".to_string(),
                p => p.trim_end_matches(".?").to_string(),
            };
            err(&path, mpfv_solver::scene::json_message(text, e.inner()))
        })?;
        de.end()
            .map_err(|e| err("(file)", mpfv_solver::scene::trailing_message(&e)))?;
        if case.variants.is_empty() {
            case.variants = mpfv_solver::DensityHandling::ALL
                .iter()
                .map(|d| Variant {
                    name: d.name().into(),
                    solver: SolverKind::EulerianMarker,
                    scheme: [("density".to_string(), serde_json::Value::from(d.name()))]
                        .into_iter()
                        .collect(),
                    quick: true,
                })
                .collect();
        }
        if case.name.is_empty()
            || !case
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(err(
                "name",
                format!(
                    "'{}' must be non-empty ASCII letters, digits, _ or -",
                    case.name
                ),
            ));
        }
        let r = &case.study.refinements;
        if r.len() < 2 || r.windows(2).any(|w| w[1] <= w[0]) || r[0] == 0 {
            return Err(err(
                "study.refinements",
                format!("{r:?} must be at least two ascending positive factors"),
            ));
        }
        if let Some(q) = case.study.quick_levels {
            if q < 2 || q > r.len() {
                return Err(err(
                    "study.quick_levels",
                    format!(
                        "{q} is not in [2, {}] (at least two levels, at most the {} refinements)",
                        r.len(),
                        r.len()
                    ),
                ));
            }
        }
        if matches!(case.study.kind, StudyKind::Time | StudyKind::Both)
            && case.study.dt.is_none_or(|d| d.is_nan() || d <= 0.0)
        {
            return Err(err(
                "study.dt",
                "a time or both study needs a positive base dt".into(),
            ));
        }
        for (i, m) in case.measures.iter().enumerate() {
            Measure::parse(m).map_err(|e| err(&format!("measures[{i}]"), e))?;
        }
        for (i, f) in case.functionals.iter().enumerate() {
            if f.probe.len() != case.scene.dimension {
                return Err(err(
                    &format!("functionals[{i}].probe"),
                    format!(
                        "has {} entries; the scene is {}D",
                        f.probe.len(),
                        case.scene.dimension
                    ),
                ));
            }
            match (&f.probe2, f.kind) {
                (None, FunctionalKind::WaveSpeed) => {
                    return Err(err(
                        &format!("functionals[{i}].probe2"),
                        "missing: a wave_speed functional needs a second probe".into(),
                    ))
                }
                (Some(p2), FunctionalKind::WaveSpeed) if p2.len() != case.scene.dimension => {
                    return Err(err(
                        &format!("functionals[{i}].probe2"),
                        format!(
                            "has {} entries; the scene is {}D",
                            p2.len(),
                            case.scene.dimension
                        ),
                    ))
                }
                (
                    Some(_),
                    FunctionalKind::MeanDisplacement
                    | FunctionalKind::Period
                    | FunctionalKind::PeriodFit
                    | FunctionalKind::CentreFit
                    | FunctionalKind::FinalDisplacement,
                ) => {
                    return Err(err(
                        &format!("functionals[{i}].probe2"),
                        "is only used by wave_speed".into(),
                    ))
                }
                _ => {}
            }
            if f.component >= case.scene.dimension {
                return Err(err(
                    &format!("functionals[{i}].component"),
                    format!(
                        "{} is not below the dimension {}",
                        f.component, case.scene.dimension
                    ),
                ));
            }
        }
        for (i, g) in case.gates.iter().enumerate() {
            let known = case.measures.contains(&g.measure)
                || case.functionals.iter().any(|f| f.name == g.measure);
            if !known {
                return Err(err(
                    &format!("gates[{i}].measure"),
                    format!(
                        "'{}' is not one of the case's measures or functionals",
                        g.measure
                    ),
                ));
            }
            match case.variants.iter().find(|v| v.name == g.variant) {
                None => {
                    return Err(err(
                        &format!("gates[{i}].variant"),
                        format!("'{}' is not one of the case's variants", g.variant),
                    ))
                }
                Some(v) if case.quick && !v.quick => {
                    return Err(err(
                        &format!("gates[{i}].variant"),
                        format!("'{}' does not run in the quick suite, which runs this case and would report the gate as not run; make the variant quick or the case full-suite only", g.variant),
                    ))
                }
                Some(_) => {}
            }
            let path = |k: &str| format!("gates[{i}].{k}");
            if !g.expected_order.is_finite() || g.expected_order <= 0.0 {
                return Err(err(
                    &path("expected_order"),
                    format!("{} must be a positive order", g.expected_order),
                ));
            }
            if g.reason.trim().is_empty() {
                return Err(err(
                    &path("reason"),
                    "empty: say why the analysis expects this order".into(),
                ));
            }
            if g.fit_levels < 2 {
                return Err(err(
                    &path("fit_levels"),
                    format!("{} is below 2 (a fit needs two levels)", g.fit_levels),
                ));
            }
            match (g.tolerance, &g.tolerance_reason) {
                (Some(t), _) if !(t.is_finite() && t > 0.0 && t < g.expected_order) => {
                    return Err(err(
                        &path("tolerance"),
                        format!("{t} is not in (0, expected_order = {})", g.expected_order),
                    ))
                }
                (Some(_), None) => {
                    return Err(err(
                        &path("tolerance_reason"),
                        format!("missing: a tolerance other than the suite's {ORDER_TOLERANCE} needs its reason"),
                    ))
                }
                (None, Some(_)) => {
                    return Err(err(
                        &path("tolerance_reason"),
                        "given without a tolerance".into(),
                    ))
                }
                _ => {}
            }
            match (g.max_error, &g.max_error_source) {
                (Some(m), _) if !(m.is_finite() && m > 0.0) => {
                    return Err(err(
                        &path("max_error"),
                        format!("{m} must be a positive relative error"),
                    ))
                }
                (Some(_), None) => {
                    return Err(err(
                        &path("max_error_source"),
                        "missing: a max_error must come from an outside reference (a peer, a paper, the physics), named here".into(),
                    ))
                }
                (None, Some(_)) => {
                    return Err(err(
                        &path("max_error_source"),
                        "given without a max_error".into(),
                    ))
                }
                _ => {}
            }
            if g.known_failure
                .as_ref()
                .is_some_and(|r| r.trim().is_empty())
            {
                return Err(err(
                    &path("known_failure"),
                    "empty: a known failure needs its reason".into(),
                ));
            }
            let duplicate = case.gates[..i]
                .iter()
                .any(|o| o.measure == g.measure && o.variant == g.variant);
            if duplicate {
                return Err(err(
                    &format!("gates[{i}]"),
                    format!(
                        "a second gate on {} / {}; one gate per variant and measure",
                        g.variant, g.measure
                    ),
                ));
            }
        }
        if let Some(c) = &case.comparison {
            let keys = [
                ("paper".to_string(), &c.paper),
                ("improved".to_string(), &c.improved),
            ];
            let options = c
                .options
                .iter()
                .enumerate()
                .map(|(k, o)| (format!("options[{k}]"), o));
            for (key, name) in keys.into_iter().chain(options) {
                let v = case
                    .variants
                    .iter()
                    .find(|v| &v.name == name)
                    .ok_or_else(|| {
                        err(
                            &format!("comparison.{key}"),
                            format!("'{name}' is not one of the case's variants"),
                        )
                    })?;
                if v.solver != SolverKind::EulerianMarker {
                    return Err(err(
                        &format!("comparison.{key}"),
                        format!("'{name}' is not a variant of the marker scheme"),
                    ));
                }
            }
        }
        // The scene template itself must validate (with the analytic names resolved), and so
        // must every variant's scene at the coarsest level.
        crate::solver::build(SolverKind::EulerianMarker, &case.scene)
            .map(|_| ())
            .map_err(|e| err("scene", e.message))?;
        for (i, v) in case.variants.iter().enumerate() {
            let scene = crate::study::level_scene(&case, v, r[0])
                .map_err(|e| err(&format!("variants[{i}].scheme"), e))?;
            crate::solver::build(v.solver, &scene)
                .map_err(|e| err(&format!("variants[{i}]"), e.message))?;
        }
        // Field measures need the reference as an exact solution.
        if !case.measures.is_empty() {
            let known = match case.scene.dimension {
                1 => crate::fields::solution::<1>(&case.reference, &case.scene).map(|_| ()),
                2 => crate::fields::solution::<2>(&case.reference, &case.scene).map(|_| ()),
                _ => crate::fields::solution::<3>(&case.reference, &case.scene).map(|_| ()),
            };
            known.map_err(|e| err("reference", e))?;
        }
        crate::decomposition::validate(&case).map_err(|(path, message)| err(&path, message))?;
        Ok(case)
    }
}
