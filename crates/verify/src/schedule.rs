//! Running a suite's cases side by side: how many at once, in which order, and on how many
//! solver threads each.
//!
//! A suite is many runs of very different sizes, and a small run does not keep two cores busy
//! inside its step (a 1D wave of 64 cells has too little work per parallel loop). So the cases
//! are shared among `jobs` workers, each running one case at a time in its own rayon pool,
//! the largest case first so that the last to finish are the small ones. The solver gives the
//! same bits on any thread count, so every result is the same as a run one case at a time; only
//! the wall times differ (each run has fewer threads, and a neighbour on the machine).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use crate::case::{Case, StudyKind};
use crate::Error;

/// How a suite shares the machine: `jobs` cases at once, each on `threads` solver threads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plan {
    /// Cases run side by side.
    pub jobs: usize,
    /// Solver threads per case.
    pub threads: usize,
}

/// The plan for `--jobs jobs --threads threads` (0: automatic) on a machine of `cores`:
/// automatic jobs fill the cores with cases of the given thread count (one thread each when
/// neither is given); automatic threads share the cores among the jobs.
pub fn plan(jobs: usize, threads: usize, cores: usize, cases: usize) -> Plan {
    let cores = cores.max(1);
    let (jobs, threads) = match (jobs, threads) {
        (0, 0) => (cores, 1),
        (0, t) => ((cores / t).max(1), t),
        (j, 0) => (j, (cores / j).max(1)),
        (j, t) => (j, t),
    };
    Plan {
        jobs: jobs.min(cases.max(1)),
        threads,
    }
}

/// An estimate of a case's cost (cell-steps over its levels and variants), to start the
/// largest first. Steps: end time over Δt, with Δt = CFL·h/c (c the fastest body's P-wave
/// speed at rest) or the study's fixed Δt. Only the order of the estimates matters.
pub fn estimated_work(case: &Case, suite: crate::case::Suite) -> f64 {
    let scene = &case.scene;
    let c = scene
        .bodies
        .iter()
        .map(|b| {
            // The speed at rest is the small-strain one for every model.
            let m = &b.material;
            mpfv_analytic::Elastic::from_e_nu(
                mpfv_analytic::Model::Hookean,
                m.youngs_modulus,
                m.nu,
                m.rho0,
            )
            .p_wave_speed()
        })
        .filter(|c| c.is_finite())
        .fold(0.0_f64, f64::max)
        .max(1e-12);
    let h = (0..scene.dimension)
        .filter_map(|d| {
            let n = *scene.domain.cells.get(d)? as f64;
            Some((scene.domain.max.get(d)? - scene.domain.min.get(d)?) / n.max(1.0))
        })
        .fold(f64::INFINITY, f64::min);
    let cells: f64 = scene.domain.cells.iter().map(|&n| n as f64).product();
    let variants = case.variants.iter().filter(|v| v.in_suite(suite)).count() as f64;
    let finest = *case.study.refinements.last().unwrap_or(&1) as f64;
    let levels: f64 = case
        .study
        .levels(suite)
        .iter()
        .map(|&r| {
            let r = r as f64;
            let (space, time) = match case.study.kind {
                StudyKind::Space => (r, 1.0),
                StudyKind::Time => (finest, r),
                StudyKind::Both => (r, r),
            };
            let dt = match case.study.dt.or(scene.scheme.dt) {
                Some(dt) => dt / time,
                None => scene.scheme.resolve().cfl * h / space / c,
            };
            cells * space.powi(scene.dimension as i32) * scene.end_time / dt
        })
        .sum();
    variants.max(1.0) * levels
}

/// The order in which the cases start: largest estimate first, ties in suite order.
pub fn order(cases: &[&Case], suite: crate::case::Suite) -> Vec<usize> {
    let work: Vec<f64> = cases.iter().map(|c| estimated_work(c, suite)).collect();
    let mut idx: Vec<usize> = (0..cases.len()).collect();
    idx.sort_by(|&a, &b| work[b].total_cmp(&work[a]).then(a.cmp(&b)));
    idx
}

/// Runs `run(i)` for every `i` of `order` on `jobs` workers, each taking the next index when
/// it is free, and stops taking new ones once `cancel` is set. `run` gets the worker's number.
/// The first error stops the workers from taking more and is returned.
pub fn run_ordered(
    order: &[usize],
    jobs: usize,
    cancel: &AtomicBool,
    run: &(dyn Fn(usize, usize) -> Result<(), Error> + Sync),
) -> Result<(), Error> {
    let next = Mutex::new(0usize);
    let failed = AtomicBool::new(false);
    let first_error: Mutex<Option<Error>> = Mutex::new(None);
    std::thread::scope(|s| {
        for worker in 0..jobs.max(1) {
            let (next, failed, first_error) = (&next, &failed, &first_error);
            s.spawn(move || loop {
                if cancel.load(Ordering::Relaxed) || failed.load(Ordering::Relaxed) {
                    return;
                }
                let k = {
                    let mut n = next.lock().unwrap_or_else(|p| p.into_inner());
                    let k = *n;
                    *n += 1;
                    k
                };
                let Some(&i) = order.get(k) else {
                    return;
                };
                if let Err(e) = run(worker, i) {
                    failed.store(true, Ordering::Relaxed);
                    first_error
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .get_or_insert(e);
                    return;
                }
            });
        }
    });
    match first_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn automatic_plans_fill_the_cores() {
        // (jobs, threads, cores, cases) → (jobs, threads); never more workers than cases.
        for ((j, t, cores, cases), (jobs, threads)) in [
            ((0, 0, 2, 10), (2, 1)),
            ((0, 2, 2, 10), (1, 2)),
            ((1, 0, 2, 10), (1, 2)),
            ((3, 1, 2, 10), (3, 1)),
            ((0, 0, 8, 1), (1, 1)),
        ] {
            assert_eq!(plan(j, t, cores, cases), Plan { jobs, threads });
        }
    }

    #[test]
    fn every_index_runs_once_and_an_error_stops_the_rest() {
        let never = AtomicBool::new(false);
        let seen = Mutex::new(Vec::new());
        run_ordered(&[3, 1, 0, 2], 2, &never, &|_, i| {
            seen.lock().unwrap().push(i);
            Ok(())
        })
        .unwrap();
        let mut s = seen.into_inner().unwrap();
        s.sort();
        assert_eq!(s, vec![0, 1, 2, 3]);

        let count = Mutex::new(0);
        let r = run_ordered(&[0, 1, 2, 3, 4, 5], 1, &never, &|_, i| {
            *count.lock().unwrap() += 1;
            if i == 1 {
                Err(Error::Input("stop".into()))
            } else {
                Ok(())
            }
        });
        assert!(matches!(r, Err(Error::Input(m)) if m == "stop"));
        assert_eq!(*count.lock().unwrap(), 2);
    }

    #[test]
    fn a_set_cancel_starts_nothing() {
        let cancel = AtomicBool::new(true);
        run_ordered(&[0, 1], 2, &cancel, &|_, _| panic!("nothing should run")).unwrap();
    }
}
