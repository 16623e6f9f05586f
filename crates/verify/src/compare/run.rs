//! The "paper vs recommended" section of a case: orders, errors and run times from the study, and
//! the largest stable C of both variants on the coarsest level.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::case::level_scene;
use crate::case::{Case, StudyKind, Variant};
use crate::solver::build;
use crate::study::{exact_for, run_level, CaseResult, LevelResult};

/// The section; none when the case names no comparison or either variant was not run. The
/// largest stable C is not searched for time studies, whose Δt is fixed.
pub fn comparison<const D: usize>(
    case: &Case,
    result: &CaseResult,
    variants: &[&Variant],
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&str, f64),
) -> Option<super::ComparisonResult> {
    let spec = case.comparison.as_ref()?;
    let index = |name: &str| result.variants.iter().position(|v| v.name == name);
    let (p, i) = (index(&spec.paper)?, index(&spec.recommended)?);
    let measures = super::measures(case, result, p, i);
    let first = first_measure(case)?;
    case.study.refinements.first()?;
    let cfl = if case.study.kind == StudyKind::Time {
        None
    } else {
        let mut limit = |k| cfl_limit::<D>(case, result, variants, k, &first, cancel, progress);
        match (limit(p), limit(i)) {
            (Some(a), Some(b)) => Some([a, b]),
            _ => None,
        }
    };
    Some(super::ComparisonResult {
        variants: [spec.paper.clone(), spec.recommended.clone()],
        options: spec
            .options
            .iter()
            .filter(|o| index(o).is_some())
            .cloned()
            .collect(),
        measures,
        cfl,
        cfl_criterion: super::cfl_criterion(&first),
    })
}

/// The measure the stability search judges by: the first field measure, or else the first
/// functional.
fn first_measure(case: &Case) -> Option<String> {
    case.measures
        .first()
        .cloned()
        .or_else(|| case.functionals.first().map(|f| f.name.clone()))
}

/// The largest stable C of the study's variant `k` on the coarsest level (none when that level
/// failed, takes too long to bisect, or the user interrupted).
#[allow(clippy::too_many_arguments)]
fn cfl_limit<const D: usize>(
    case: &Case,
    result: &CaseResult,
    variants: &[&Variant],
    k: usize,
    first: &str,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(&str, f64),
) -> Option<super::CflLimit> {
    let variant = *variants
        .iter()
        .find(|v| v.name == result.variants[k].name)?;
    let base = result.variants[k]
        .levels
        .first()
        .filter(|l| l.error.is_none())
        .filter(|l| l.run_time <= super::MAX_BISECTION_LEVEL_TIME)?;
    // The coarsest level that ran (the first of the study, unless `--levels` left it out).
    let r0 = base.refinement;
    let label = format!("{} / {} / largest stable C", case.name, variant.name);
    let own_cfl = level_scene(case, variant, r0).ok()?.scheme.resolve().cfl;
    let mut run = |c: f64| -> Option<LevelResult> {
        progress(&label, 1.0);
        run_at_cfl::<D>(case, variant, r0, c, base.steps, own_cfl, cancel)
    };
    let reference = result.functional_references.get(first).map(|r| r.0);
    let b = &case.scene.boundaries;
    let forced = case.scene.body_force.is_some()
        || [&b.x_min, &b.x_max, &b.y_min, &b.y_max, &b.z_min, &b.z_max]
            .iter()
            .any(|f| matches!(f, Some(mpfv_solver::scene::BoundarySpec::Prescribed(_))));
    let mut limit = super::cfl_limit(variant, base, forced, first, reference, cancel, &mut run);
    limit.predicted = level_scene(case, variant, r0)
        .ok()
        .and_then(|s| super::von_neumann_prediction(&s));
    Some(limit)
}

/// One run of `variant` on level `r0` at C = `c`. An unstable run's speed grows and its CFL
/// step shrinks: it is stopped once it has taken four times the steps a stable run at this C
/// takes (`base_steps` at the variant's own C).
fn run_at_cfl<const D: usize>(
    case: &Case,
    variant: &Variant,
    r0: u32,
    c: f64,
    base_steps: u64,
    own_cfl: f64,
    cancel: &AtomicBool,
) -> Option<LevelResult> {
    let mut v = variant.clone();
    v.scheme.insert("cfl".into(), serde_json::Value::from(c));
    let scene = level_scene(case, &v, r0).ok()?;
    let mut solver = build(&v.solver, &scene).ok()?;
    let exact = exact_for::<D>(case, &scene).ok()?;
    let budget = (4.0 * base_steps as f64 * own_cfl / c) as u64 + 100;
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
}
