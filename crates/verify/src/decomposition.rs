//! Distributed runs against the single process, case by case: a case that names rank
//! counts under `decomposition` runs each of its marker-scheme variants (those of the quick suite
//! under `--quick`) at the coarsest of its levels that splits into that many parts, once on one
//! process and once on that many ranks — threads exchanging over channels
//! ([`mpfv_solver::distributed::ThreadComm`]), the driver MPI runs without the MPI library — and
//! compares the final state (every cell's velocity, every marker's full state) and the
//! diagnostics at every output time.
//!
//! What must hold comes from the driver's design (`mpfv_solver::distributed`), not from a run:
//! where no periodic axis is cut the owned cells do the whole mesh's arithmetic, so the state is
//! the same bytes, and the diagnostics, sums over the ranks' cells added in rank order, agree to
//! [`SUM_TOLERANCE`]; where a periodic axis is cut the halo sits a period away from the cells
//! it copies and markers crossing the face arrive in another order, so state and diagnostics
//! agree to [`PERIODIC_TOLERANCE`] (a one-ulp change of the initial state amplified over a run,
//! the bound `scripts/mpi-check` uses). A failing comparison fails `--gate`.

use crate::error::Context;
use crate::Error;
use mpfv_solver::distributed::{self, state_image, Decomposition};
use mpfv_solver::scene::Face;
use mpfv_solver::{Scene, Simulation, ValidScene};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::analysis::Verdict;
use crate::case::{Case, Variant};
use crate::fields::AnalyticFields;
use crate::solver::SolverKind;

/// Sums over the cells of the ranks, added in rank order instead of the whole mesh's chunks.
pub const SUM_TOLERANCE: f64 = 1e-12;
/// A cut periodic axis: rounding, amplified like a one-ulp change of the initial state.
pub const PERIODIC_TOLERANCE: f64 = 1e-10;

pub use crate::case::{DecompositionSpec, MAX_RANKS};

/// One variant on one rank count against the single process.
#[derive(Clone, Debug, Serialize)]
pub struct DecompositionRow {
    /// Variant.
    pub variant: String,
    /// The level's refinement.
    pub refinement: u32,
    /// Cells per axis of the level.
    pub cells: Vec<usize>,
    /// Ranks.
    pub ranks: usize,
    /// Ranks along each axis.
    pub dims: Vec<usize>,
    /// Halo depth (cells).
    pub halo: usize,
    /// A periodic axis is cut (agreement to rounding instead of bitwise).
    pub periodic_cut: bool,
    /// Steps of the single-process run.
    pub steps: u64,
    /// Largest relative difference of the final state; 0 when the same bytes.
    pub state_difference: f64,
    /// Largest relative difference of the diagnostics (see
    /// [`mpfv_solver::distributed::diagnostics_difference`]).
    pub diagnostics_difference: f64,
    /// Why the comparison could not be made (a run stopped, the histories differ in rows).
    pub error: Option<String>,
    /// Whether it holds: pass, FAIL, or with a known failure, known failure or UNEXPECTED PASS.
    pub verdict: Verdict,
    /// The case file's reason when this variant is a known failure.
    pub known_failure: Option<String>,
    /// What was required, in words.
    pub requirement: String,
    /// Wall time of both runs (s).
    pub run_time: f64,
}

/// The coarsest of `refinements` whose scene for `variant` splits into `ranks` parts, with its
/// validated scene and decomposition; an error naming the finest level's reason when none does.
pub fn level_for<const D: usize>(
    case: &Case,
    variant: &Variant,
    refinements: &[u32],
    ranks: usize,
) -> Result<(u32, ValidScene<D>, Decomposition<D>), Error> {
    let mut last = String::from("no level");
    for &r in refinements {
        let scene: Scene = crate::case::level_scene(case, variant, r)?;
        let valid = scene
            .validate::<D>(&AnalyticFields)
            .context(format!("variant {}", variant.name))?;
        let periodic: [bool; D] =
            std::array::from_fn(|a| matches!(valid.faces[a][0], Face::Periodic));
        let halo = distributed::halo_depth(&valid);
        match Decomposition::new(valid.cells, periodic, ranks, halo) {
            Ok(layout) => return Ok((r, valid, layout)),
            Err(e) => last = format!("x{r}: {e}"),
        }
    }
    Err(Error::Input(format!(
        "variant {}: no level splits into {ranks} ranks ({last})",
        variant.name
    )))
}

/// The marker-scheme variants a decomposition check runs: those it names, or all.
pub fn checked_variants(case: &Case, suite: crate::case::Suite) -> Vec<&Variant> {
    let named = case
        .decomposition
        .as_ref()
        .and_then(|d| d.variants.as_ref());
    case.variants
        .iter()
        .filter(|v| v.solver == SolverKind::EulerianMarker && v.in_suite(suite))
        .filter(|v| named.is_none_or(|n| n.contains(&v.name)))
        .collect()
}

/// Runs the case's decomposition checks (none when it names no rank counts).
pub fn check<const D: usize>(
    case: &Case,
    suite: crate::case::Suite,
    refinements: &[u32],
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&str),
) -> Vec<DecompositionRow> {
    let Some(spec) = &case.decomposition else {
        return Vec::new();
    };
    let mut rows = Vec::new();
    for variant in checked_variants(case, suite) {
        for &ranks in &spec.ranks {
            if cancel.load(Ordering::Relaxed) {
                return rows;
            }
            progress(&format!(
                "{} / {} on {ranks} ranks",
                case.name, variant.name
            ));
            let mut row = compare::<D>(case, variant, refinements, ranks);
            if let Some(why) = spec.known_failures.get(&variant.name) {
                row.verdict = match row.verdict {
                    Verdict::Pass => Verdict::UnexpectedPass,
                    _ => Verdict::KnownFailure,
                };
                row.known_failure = Some(why.clone());
            }
            rows.push(row);
        }
    }
    rows
}

fn compare<const D: usize>(
    case: &Case,
    variant: &Variant,
    refinements: &[u32],
    ranks: usize,
) -> DecompositionRow {
    let start = Instant::now();
    let mut row = DecompositionRow {
        variant: variant.name.clone(),
        refinement: 0,
        cells: Vec::new(),
        ranks,
        dims: Vec::new(),
        halo: 0,
        periodic_cut: false,
        steps: 0,
        state_difference: f64::NAN,
        diagnostics_difference: f64::NAN,
        error: None,
        verdict: Verdict::Fail,
        known_failure: None,
        requirement: String::new(),
        run_time: 0.0,
    };
    let outcome = (|| -> Result<(), Error> {
        let (r, valid, layout) = level_for::<D>(case, variant, refinements, ranks)?;
        row.refinement = r;
        row.cells = valid.cells.to_vec();
        row.dims = layout.dims.to_vec();
        row.halo = layout.halo;
        row.periodic_cut =
            (0..D).any(|a| layout.dims[a] > 1 && matches!(valid.faces[a][0], Face::Periodic));
        row.requirement = if row.periodic_cut {
            format!("state and diagnostics to {PERIODIC_TOLERANCE:.0e} (a periodic axis is cut)")
        } else {
            format!("state bitwise, diagnostics to {SUM_TOLERANCE:.0e}")
        };
        let mut sim = Simulation::new(valid.clone());
        sim.run(&mut |_| {})
            .context("the single-process run stopped")?;
        row.steps = sim.history().last().map(|d| d.step).unwrap_or(0);
        let (image, history, _) = distributed::run_on_threads(&valid, ranks, None)
            .map_err(|e| Error::Distributed(format!("the run on {ranks} ranks: {e}")))?;
        row.state_difference =
            distributed::image_difference(&state_image(&sim), &image)?.unwrap_or(0.0);
        row.diagnostics_difference = distributed::diagnostics_difference(sim.history(), &history)?;
        Ok(())
    })();
    row.run_time = start.elapsed().as_secs_f64();
    match outcome {
        Err(e) => row.error = Some(e.to_string()),
        Ok(()) => {
            let holds = if row.periodic_cut {
                row.state_difference <= PERIODIC_TOLERANCE
                    && row.diagnostics_difference <= PERIODIC_TOLERANCE
            } else {
                row.state_difference == 0.0 && row.diagnostics_difference <= SUM_TOLERANCE
            };
            if holds {
                row.verdict = Verdict::Pass;
            }
        }
    }
    row
}

/// The row of the index table (and the README's): what was found in the "observed" column
/// (the same bytes, within the tolerance, or that it differs), what was required in "checked".
pub fn table_row(case: &str, r: &DecompositionRow) -> [String; 8] {
    let tolerance = if r.periodic_cut {
        PERIODIC_TOLERANCE
    } else {
        SUM_TOLERANCE
    };
    let observed = match &r.error {
        Some(e) => format!("error: {e}"),
        None if r.state_difference == 0.0 && r.diagnostics_difference <= tolerance => {
            "same bytes".into()
        }
        None if r.state_difference <= tolerance
            && r.diagnostics_difference <= tolerance
            && r.periodic_cut =>
        {
            format!("within {tolerance:.0e}")
        }
        // The sizes are in the report's section: rounding-level values are not for the README.
        None => "differs".into(),
    };
    [
        case.to_string(),
        r.variant.clone(),
        format!("{} ranks {:?} vs 1", r.ranks, r.dims),
        observed,
        if r.periodic_cut {
            format!("within {PERIODIC_TOLERANCE:.0e}")
        } else {
            "same bytes".into()
        },
        r.requirement.clone(),
        r.verdict.word().into(),
        format!("{:.1} s", r.run_time),
    ]
}

/// What was found, with the sizes: the error, or the state's and diagnostics' differences.
pub fn detail(r: &DecompositionRow) -> String {
    match &r.error {
        Some(e) => format!("error: {e}"),
        None => format!(
            "state {:.1e}, diagnostics {:.1e}; required: {}",
            r.state_difference, r.diagnostics_difference, r.requirement
        ),
    }
}

/// The report's section (empty without rows).
pub fn markdown(rows: &[DecompositionRow]) -> String {
    if rows.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\n### Distributed runs against the single process\n\n\
         Each variant at its coarsest level that splits into the parts, run on one process and on \
         thread ranks exchanging halos (the MPI driver without MPI): the final state of every cell \
         and marker, and the diagnostics at every output.\n\n\
         | variant | level | cells | ranks (grid) | halo | steps | state diff | diagnostics diff | required | verdict |\n\
         |---|---:|---|---|---:|---:|---:|---:|---|---|\n",
    );
    for r in rows {
        let verdict = match (&r.error, &r.known_failure) {
            (Some(e), _) => format!("{}: {e}", r.verdict.word()),
            (None, Some(k)) => format!("{}: {k}", r.verdict.word()),
            (None, None) => r.verdict.word().into(),
        };
        s += &format!(
            "| {} | x{} | {:?} | {} ({:?}) | {} | {} | {:.1e} | {:.1e} | {} | {} |\n",
            r.variant,
            r.refinement,
            r.cells,
            r.ranks,
            r.dims,
            r.halo,
            r.steps,
            r.state_difference,
            r.diagnostics_difference,
            r.requirement,
            verdict
        );
    }
    s
}

/// Validates a case's `decomposition` (called when the case file is read).
pub fn validate(case: &Case) -> Result<(), (String, String)> {
    let Some(spec) = &case.decomposition else {
        return Ok(());
    };
    if spec.ranks.is_empty() {
        return Err((
            "decomposition.ranks".into(),
            "empty: name the rank counts to check (2 to 8)".into(),
        ));
    }
    for (i, &n) in spec.ranks.iter().enumerate() {
        if !(2..=MAX_RANKS).contains(&n) {
            return Err((
                format!("decomposition.ranks[{i}]"),
                format!("{n} is not from 2 to {MAX_RANKS}"),
            ));
        }
    }
    for (i, name) in spec.variants.iter().flatten().enumerate() {
        let known = case
            .variants
            .iter()
            .any(|v| &v.name == name && v.solver == SolverKind::EulerianMarker);
        if !known {
            return Err((
                format!("decomposition.variants[{i}]"),
                format!("'{name}' is not one of the case's variants of the marker scheme"),
            ));
        }
    }
    for (name, why) in &spec.known_failures {
        let path = format!("decomposition.known_failures.{name}");
        if !checked_variants(case, crate::case::Suite::Full)
            .iter()
            .any(|v| &v.name == name)
        {
            return Err((
                path,
                "not one of the case's variants of the marker scheme".into(),
            ));
        }
        if why.trim().is_empty() {
            return Err((path, "empty: a known failure needs its reason".into()));
        }
    }
    if checked_variants(case, crate::case::Suite::Full).is_empty() {
        return Err((
            "decomposition".into(),
            "the case has no variant of the marker scheme to run on several ranks".into(),
        ));
    }
    // The quick suite runs the coarsest levels: the check must find a level among them.
    let refinements = case.study.levels(if case.quick {
        crate::case::Suite::Quick
    } else {
        crate::case::Suite::Default
    });
    for v in checked_variants(case, crate::case::Suite::Full) {
        for &n in &spec.ranks {
            let found = match case.scene.dimension {
                1 => level_for::<1>(case, v, &refinements, n).map(|_| ()),
                2 => level_for::<2>(case, v, &refinements, n).map(|_| ()),
                _ => level_for::<3>(case, v, &refinements, n).map(|_| ()),
            };
            found.map_err(|e| ("decomposition.ranks".to_string(), e.to_string()))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::case::Case;

    fn with_decomposition(spec: serde_json::Value) -> Result<Case, crate::case::CaseError> {
        with_decomposition_on(spec, None)
    }

    /// The wall impact case with `spec` as its decomposition, on `cells` cells at its first
    /// level when given.
    fn with_decomposition_on(
        spec: serde_json::Value,
        cells: Option<usize>,
    ) -> Result<Case, crate::case::CaseError> {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../verification/wall_impact_1d.json"
        ))
        .expect("case file");
        let mut j: serde_json::Value = serde_json::from_str(&text).expect("JSON");
        j["decomposition"] = spec;
        if let Some(n) = cells {
            j["scene"]["domain"]["cells"] = serde_json::json!([n]);
        }
        crate::load_case("wall_impact_1d.json", &j.to_string())
    }

    #[test]
    fn bad_decompositions_are_refused_with_what_is_allowed() {
        assert!(with_decomposition(serde_json::json!({ "ranks": [2] })).is_ok());
        let cases = [
            (
                serde_json::json!({ "ranks": [] }),
                "decomposition.ranks",
                "empty",
            ),
            (
                serde_json::json!({ "ranks": [1] }),
                "decomposition.ranks[0]",
                "from 2 to 8",
            ),
            (
                serde_json::json!({ "ranks": [2], "variants": ["nope"] }),
                "decomposition.variants[0]",
                "'nope'",
            ),
            (
                serde_json::json!({ "ranks": [2], "known_failures": { "nope": "x" } }),
                "decomposition.known_failures.nope",
                "not one of",
            ),
            (
                serde_json::json!({ "ranks": [2], "known_failures": { "compressible": " " } }),
                "decomposition.known_failures.compressible",
                "needs its reason",
            ),
            (
                serde_json::json!({ "ranks": [64] }),
                "decomposition.ranks[0]",
                "from 2 to 8",
            ),
            (
                serde_json::json!({ "ranks": [2], "halo": 3 }),
                "decomposition",
                "unknown field",
            ),
        ];
        for (spec, path, words) in cases {
            let e = with_decomposition(spec.clone())
                .expect_err(&spec.to_string())
                .to_string();
            assert!(e.contains(path) && e.contains(words), "{spec}: {e}");
        }
    }

    #[test]
    fn a_mesh_too_small_for_the_ranks_is_refused_at_load() {
        // 8 ranks along quick levels of 4, 8 and 16 cells leave at most 2 cells per part, under
        // the halo of 3; the case's own levels (32, 64, 128 cells) split.
        let spec = serde_json::json!({ "ranks": [8] });
        let e = with_decomposition_on(spec.clone(), Some(4))
            .expect_err("too small")
            .to_string();
        assert!(e.contains("no level splits into 8 ranks"), "{e}");
        assert!(with_decomposition(spec).is_ok());
    }
}
