//! "Paper vs recommended": two variants of a case side by side. Observed orders and
//! finest errors per measure, error against run time (is the recommended scheme at least as fast to
//! every error below [`SPEED_ERRORS_BELOW`]?), and the largest stable Courant number of each on
//! the coarsest level, by bisection.
//!
//! Stability, one definition for the whole harness ([`energy_stable`], used here and by the
//! stress study `cfl_sweep`): a run at Courant number C is stable when it reaches its end time
//! without a solver error (non-finite value, J ≤ 0, speed runaway, ...) and its total energy
//! (kinetic + strain, + gravity potential where the study tracks it) never exceeds the reference
//! energy by more than [`ENERGY_GROWTH_TOL`]. The reference is the energy the exact motion
//! keeps: its initial value where no body force and no prescribed face does work on the body
//! (the exact energy is then constant, or falls across a shock), else (manufactured sources,
//! gravity, prescribed inflow) the largest energy of the same level at the case's own C. The von
//! Neumann prediction is reported beside it.

use std::sync::atomic::AtomicBool;

use crate::case::{Case, Variant};
use crate::study::{level_error, CaseResult, LevelResult, VariantResult};

pub use crate::study::comparison::{
    CflLimit, CflRun, ComparisonResult, Faster, MeasureComparison, SpeedPoint, TimeToError,
};

mod run;
pub use run::comparison;

/// Errors below this (relative) are where the recommended scheme must be at least as fast.
pub const SPEED_ERRORS_BELOW: f64 = 1e-3;
/// A run is stable while its total energy stays within this fraction above the reference
/// energy (see the module docs): 1%, the growth an instability passes within a few e-foldings
/// while a stable run's discretisation error in the energy stays below it on the suite's levels.
pub const ENERGY_GROWTH_TOL: f64 = 0.01;

/// The von Neumann prediction of the largest stable C for a scene
/// ([`crate::analysis::von_neumann`]): the linearised AB2 step with central stress differences and
/// the Rusanov damping of the scene's speed option, P and S branches in 2D. None where the
/// analysis does not apply (3D, the `verlet` integrator).
pub fn von_neumann_prediction(scene: &mpfv_solver::Scene) -> Option<f64> {
    use crate::analysis::von_neumann::{max_stable_courant, Operator};
    use mpfv_solver::scene::{RusanovSpeed, TimeIntegrator};
    let scheme = scene.scheme.resolve();
    if scene.dimension > 2 || scheme.time_integrator != TimeIntegrator::Ab2 {
        return None;
    }
    let nu = scene.bodies.first()?.material.nu;
    let op = Operator {
        dimension: scene.dimension,
        kappa: match scheme.rusanov_speed {
            RusanovSpeed::Advective => 0.0,
            // The interior of a filled body, where both speeds add the sound speed.
            RusanovSpeed::AdvectivePlusSound | RusanovSpeed::AdvectivePlusSoundInside => 1.0,
        },
        shear_ratio: ((1.0 - 2.0 * nu) / (2.0 * (1.0 - nu))).sqrt(),
    };
    Some(max_stable_courant(&op, 1e-6, 3.0))
}

/// The one stability test: no solver error, and the largest total energy at most
/// `1 + ENERGY_GROWTH_TOL` times `reference`.
pub fn energy_stable(failed: bool, max_energy: f64, reference: f64) -> bool {
    !failed
        && max_energy.is_finite()
        && reference.is_finite()
        && max_energy <= (1.0 + ENERGY_GROWTH_TOL) * reference
}
/// The bisection bracket for the largest stable C: its lower end.
pub const C_LO: f64 = 0.05;
/// Its upper end.
pub const C_HI: f64 = 2.0;
/// Bisection steps.
const BISECTIONS: usize = 6;
/// The bisection runs only where the coarsest level took at most this long (s) at the case's C:
/// its runs at small C take up to C_own / C_LO times as long.
pub const MAX_BISECTION_LEVEL_TIME: f64 = 2.0;

/// (run time, relative error) of the successful levels, coarse to fine (a functional's error
/// against `reference`, the case's, where its level has none of its own:
/// [`crate::study::level_error`]).
pub(crate) fn work(v: &VariantResult, measure: &str, reference: Option<f64>) -> Vec<(f64, f64)> {
    v.levels
        .iter()
        .filter(|l| l.error.is_none())
        .filter_map(|l| Some((l.run_time, level_error(l, measure, reference)?)))
        .filter(|(_, e)| e.is_finite())
        .collect()
}

/// Run time to reach `error` from (time, error) points, coarse to fine.
fn time_to(points: &[(f64, f64)], error: f64) -> Option<(f64, TimeToError)> {
    let ok: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .collect();
    let first = ok.first()?;
    if error >= first.1 {
        return Some((first.0, TimeToError::AtMost));
    }
    let loglog = |a: (f64, f64), b: (f64, f64)| {
        let s = (b.0.ln() - a.0.ln()) / (b.1.ln() - a.1.ln());
        (a.0.ln() + s * (error.ln() - a.1.ln())).exp()
    };
    for w in ok.windows(2) {
        if error >= w[1].1 && error <= w[0].1 {
            return Some((loglog(w[0], w[1]), TimeToError::Interpolated));
        }
    }
    let n = ok.len();
    if n < 2 || ok[n - 1].1 >= ok[n - 2].1 {
        return None; // not converging: no extrapolation
    }
    Some((loglog(ok[n - 2], ok[n - 1]), TimeToError::Extrapolated))
}

/// Orders, finest errors and the run-time comparison for every measure of the case.
pub fn measures(
    case: &Case,
    result: &CaseResult,
    paper: usize,
    recommended: usize,
) -> Vec<MeasureComparison> {
    let names = case
        .measures
        .iter()
        .cloned()
        .chain(case.functionals.iter().map(|f| f.name.clone()));
    let (p, i) = (&result.variants[paper], &result.variants[recommended]);
    names
        .map(|m| {
            let reference = result.functional_references.get(&m).map(|r| r.0);
            let order = |v: &VariantResult| {
                v.analyses
                    .iter()
                    .find(|a| a.measure == m)
                    .map(|a| a.fitted)
                    .unwrap_or(f64::NAN)
            };
            let (wp, wi) = (work(p, &m, reference), work(i, &m, reference));
            let finest = |w: &[(f64, f64)]| w.last().map(|x| x.1).unwrap_or(f64::NAN);
            let mut targets: Vec<f64> = wp
                .iter()
                .chain(&wi)
                .map(|x| x.1)
                .filter(|&e| e < SPEED_ERRORS_BELOW)
                .collect();
            targets.sort_by(|a, b| b.total_cmp(a));
            targets.dedup();
            let speed = targets
                .into_iter()
                .filter_map(|e| {
                    Some(SpeedPoint {
                        error: e,
                        times: [time_to(&wp, e)?, time_to(&wi, e)?],
                    })
                })
                .collect();
            MeasureComparison {
                measure: m.clone(),
                orders: [order(p), order(i)],
                finest_errors: [finest(&wp), finest(&wi)],
                speed,
            }
        })
        .collect()
}

/// The largest stable C of `variant` on the coarsest level, given that level's result at the
/// case's own C, by bisection in [C_LO, C_HI] with [`energy_stable`] (`forced`: a body force or a
/// prescribed face does work, so the reference energy is the base run's largest, else its first);
/// `run` runs the level at a C; a functional's error is against `reference` where the level has
/// no reference of its own ([`crate::study::level_error`]; reported).
#[allow(clippy::too_many_arguments)]
pub fn cfl_limit(
    variant: &Variant,
    base: &LevelResult,
    forced: bool,
    first_measure: &str,
    reference: Option<f64>,
    cancel: &AtomicBool,
    run: &mut dyn FnMut(f64) -> Option<LevelResult>,
) -> CflLimit {
    let error_of = |l: &LevelResult| level_error(l, first_measure, reference);
    let reference = if forced {
        base.energy[1]
    } else {
        base.energy[0]
    };
    let mut runs = Vec::new();
    let mut probe = |c: f64, runs: &mut Vec<CflRun>| -> Option<bool> {
        if cancel.load(std::sync::atomic::Ordering::Relaxed) {
            return None;
        }
        let level = run(c)?;
        let error = error_of(&level).unwrap_or(f64::NAN);
        let stable = energy_stable(level.error.is_some(), level.energy[1], reference);
        runs.push(CflRun {
            cfl: c,
            error,
            energy_ratio: level.energy[1] / reference,
            failure: level.error.clone(),
            stable,
        });
        Some(stable)
    };
    let (max_stable, min_unstable) = bisect_stable_c(BISECTIONS, |c| probe(c, &mut runs));
    CflLimit {
        variant: variant.name.clone(),
        predicted: None,
        max_stable,
        min_unstable,
        runs,
    }
}

/// The largest stable Courant number in [C_LO, C_HI] by bisection: `probe(c)` runs at `c` and
/// says whether it was stable, or `None` to stop (what was found so far stands). C_HI first
/// (stable: done, no unstable C known), then `iters` bisection steps, then C_LO if no stable C
/// was found. Returns (largest stable C found, smallest unstable C tried).
pub fn bisect_stable_c(
    iters: usize,
    mut probe: impl FnMut(f64) -> Option<bool>,
) -> (Option<f64>, Option<f64>) {
    match probe(C_HI) {
        None => (None, None),
        Some(true) => (Some(C_HI), None),
        Some(false) => {
            let (mut lo, mut hi) = (C_LO, C_HI);
            let mut found = None;
            for _ in 0..iters {
                let mid = 0.5 * (lo + hi);
                match probe(mid) {
                    None => break,
                    Some(true) => {
                        lo = mid;
                        found = Some(mid);
                    }
                    Some(false) => hi = mid,
                }
            }
            if found.is_none() && probe(C_LO) == Some(true) {
                found = Some(C_LO);
            }
            (found, Some(hi))
        }
    }
}

/// The criterion as the report states it.
pub fn cfl_criterion(first_measure: &str) -> String {
    format!(
        "largest stable Courant number on the coarsest level, by bisection in [{C_LO}, {C_HI}] ({BISECTIONS} steps): stable = runs to the end time without a solver error and its total energy never more than {:.0}% above the reference energy (the first sample; where a body force or a prescribed face does work, the largest energy of the run at the case's own C); the {first_measure} error at each C is listed",
        100.0 * ENERGY_GROWTH_TOL
    )
}

/// `C` as the report writes it, with the von Neumann prediction beside it.
pub fn fmt_cfl(limit: &CflLimit) -> String {
    let measured = match (limit.max_stable, limit.min_unstable) {
        (Some(c), None) => format!(">= {c:.2} (the top of the bracket)"),
        (Some(c), Some(u)) => format!("{c:.2} (unstable at {u:.2})"),
        (None, Some(u)) => format!("< {C_LO} (unstable at {u:.2})"),
        (None, None) => "not measured (interrupted)".into(),
    };
    match limit.predicted {
        Some(p) => format!("{measured}, von Neumann {p:.2}"),
        None => format!("{measured}, von Neumann – (the analysis is of AB2 in 1D/2D)"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Levels at errors 1e-2, 2.5e-3, 6.25e-4 (order 2) taking 1, 8, 64 s (time ∝ h⁻³, as in
    /// 2D): log t is linear in log e with slope −1.5.
    fn levels() -> Vec<(f64, f64)> {
        vec![(1.0, 1e-2), (8.0, 2.5e-3), (64.0, 6.25e-4)]
    }

    #[test]
    fn time_to_error_interpolates_extrapolates_and_bounds() {
        let p = levels();
        let (t, how) = time_to(&p, 5e-3).unwrap();
        assert_eq!(how, TimeToError::Interpolated);
        // Slope −1.5 in log–log: half the error, 2^1.5 the time.
        assert!((t - 2f64.powf(1.5)).abs() < 1e-9, "{t}");
        let (t, how) = time_to(&p, 6.25e-4 / 4.0).unwrap();
        assert_eq!(how, TimeToError::Extrapolated);
        assert!((t - 64.0 * 8.0).abs() < 1e-6, "{t}");
        assert_eq!(time_to(&p, 0.1).unwrap(), (1.0, TimeToError::AtMost));
        // Not converging at the fine end: no extrapolation.
        assert!(time_to(&[(1.0, 1e-2), (8.0, 2e-2)], 1e-3).is_none());
    }

    #[test]
    fn verdicts_respect_upper_bounds() {
        let point = |paper: (f64, TimeToError), recommended: (f64, TimeToError)| SpeedPoint {
            error: 1e-4,
            times: [paper, recommended],
        };
        use TimeToError::*;
        let cases = [
            ((2.0, Interpolated), (1.0, Extrapolated), Faster::Yes),
            ((1.0, Interpolated), (2.0, Interpolated), Faster::No),
            // The recommended time is at most 2 s: it may still beat the paper's 1 s.
            ((1.0, Interpolated), (2.0, AtMost), Faster::Inconclusive),
            ((3.0, Interpolated), (2.0, AtMost), Faster::Yes),
            // The paper's time is at most 1 s: 2 s is slower for sure.
            ((1.0, AtMost), (2.0, Interpolated), Faster::No),
            ((1.0, AtMost), (0.5, AtMost), Faster::Inconclusive),
        ];
        for (paper, recommended, expected) in cases {
            assert_eq!(
                point(paper, recommended).faster(),
                expected,
                "{paper:?} {recommended:?}"
            );
        }
    }

    fn level(error: f64, energy: f64, failure: Option<&str>) -> LevelResult {
        LevelResult {
            energy: [1.0, energy],
            invariants: None,
            refinement: 1,
            h: 0.1,
            dt: 0.01,
            steps: 10,
            errors: [("velocity_l2".to_string(), error)].into_iter().collect(),
            functionals: Default::default(),
            probe_references: Default::default(),
            run_time: 0.0,
            peak_memory: None,
            size: (10, 20),
            error: failure.map(str::to_string),
            diverged: failure.is_some(),
            last_good_file: None,
            interrupted: false,
            key: None,
            reused: false,
        }
    }

    /// A scheme stable up to C = 0.8 (energy within 0.5% there, 10x above): the bisection
    /// brackets it within the bracket's resolution, and a failing run counts as unstable.
    #[test]
    fn bisection_brackets_the_stability_limit() {
        let variant = Variant {
            name: "x".into(),
            solver: Default::default(),
            scheme: Default::default(),
            quick: true,
            full_only: false,
        };
        let cancel = AtomicBool::new(false);
        let limit = cfl_limit(
            &variant,
            &level(1e-3, 1.0, None),
            false,
            "velocity_l2",
            None,
            &cancel,
            &mut |c| {
                Some(if c <= 0.8 {
                    level(1e-3 * (1.0 + c), 1.005, None)
                } else if c < 1.5 {
                    level(1e3, 10.0, None)
                } else {
                    level(f64::NAN, f64::NAN, Some("J <= 0"))
                })
            },
        );
        let (lo, hi) = (limit.max_stable.unwrap(), limit.min_unstable.unwrap());
        assert!(
            lo <= 0.8
                && hi > 0.8
                && hi - lo <= (C_HI - C_LO) / 2f64.powi(BISECTIONS as i32) + 1e-12
        );
        assert!(!limit.runs[0].stable && limit.runs[0].failure.is_some());
    }
}
