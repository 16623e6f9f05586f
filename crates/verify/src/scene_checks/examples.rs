//! The example-scene check: load, build, step, and the assertions after the steps.

use crate::error::At;
use crate::Error;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use mpfv_solver::{with_sim, AnySimulation};

use super::{panic_text, ExampleRow, EXAMPLE_STEPS, MASS_BALANCE_TOLERANCE};
use crate::fields::AnalyticFields;

/// Every `*.json` below `dir`, sorted.
pub(super) fn scene_files(dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        let entries = std::fs::read_dir(&d).at(&d)?;
        for e in entries {
            let p = e.at(&d)?.path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|x| x == "json") {
                out.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Loads, builds and steps one example scene.
pub(super) fn example(dir: &Path, file: &Path) -> ExampleRow {
    let mut row = ExampleRow {
        file: file.strip_prefix(dir).unwrap_or(file).display().to_string(),
        dimension: 0,
        cells: 0,
        markers: 0,
        steps: 0,
        mass_balance: f64::NAN,
        min_j: f64::NAN,
        memory_ratio: f64::NAN,
        passed: false,
        detail: String::new(),
    };
    let outcome = catch_unwind(AssertUnwindSafe(|| step_example(file, &mut row)));
    let problems = match outcome {
        Ok(Ok(problems)) => problems,
        Ok(Err(e)) => vec![e.to_string()],
        Err(p) => vec![format!("panicked: {}", panic_text(&p))],
    };
    row.passed = problems.is_empty();
    row.detail = problems.join("; ");
    row
}

/// The example check's body: the failed assertions (an error when it did not load or run).
fn step_example(file: &Path, row: &mut ExampleRow) -> Result<Vec<String>, Error> {
    let scene = crate::run::load_scene(file)?;
    let mut sim = AnySimulation::new(&scene, &AnalyticFields)?;
    row.dimension = sim.dimension();
    (row.cells, row.markers) = sim.sizes();
    let start = with_sim!(&sim, s => s.diagnostics_now(0.0));
    while sim.steps() < EXAMPLE_STEPS {
        match sim.step_toward(scene.end_time, &mut |_| {}) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(Error::Solver(e).context(format!("step {}", sim.steps() + 1))),
        }
    }
    row.steps = sim.steps();
    let now = with_sim!(&sim, s => s.diagnostics_now(0.0));
    let expected = start.marker_mass + now.inflow_mass - now.outflow_mass;
    row.mass_balance = (now.marker_mass - expected).abs() / start.marker_mass;
    row.min_j = now.min_j;
    let estimate = with_sim!(&sim, s => mpfv_solver::memory::estimate(s.scene()).0);
    let held = sim.memory().total();
    row.memory_ratio = held as f64 / estimate;
    let mut problems = Vec::new();
    if row.steps < EXAMPLE_STEPS {
        problems.push(format!("reached its end time after {} steps", row.steps));
    }
    if row.mass_balance.is_nan() || row.mass_balance > MASS_BALANCE_TOLERANCE {
        problems.push(format!(
            "marker mass {:e} against {:e} (start + seeded − removed): relative error {:.1e} > {MASS_BALANCE_TOLERANCE:e}",
            now.marker_mass, expected, row.mass_balance
        ));
    }
    if !(row.min_j > 0.0 && now.max_j.is_finite()) {
        problems.push(format!("J in [{}, {}]", row.min_j, now.max_j));
    }
    if row.memory_ratio.is_nan() || row.memory_ratio > 1.0 {
        problems.push(format!(
            "holds {:.2}x the memory guard's estimate ({} bytes against {estimate:.3e}): the guard under-estimates",
            row.memory_ratio,
            held
        ));
    }
    Ok(problems)
}
