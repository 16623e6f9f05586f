//! The suite's checks of scene files, run with every whole-suite run and gated with
//! its cases:
//!
//! - **Example scenes**: every `*.json` under `<cases>/scenes/` (the scenes the README tells users
//!   to run) loads as `cargo xtask run` loads it, builds, and takes [`EXAMPLE_STEPS`] steps; after
//!   them the marker mass balances exactly (start + seeded − removed, to rounding), every marker
//!   has J > 0, and the heap the simulation holds is within the memory guard's estimate (the
//!   bound `mpfv_solver::memory` refuses scenes by, documented as an upper bound).
//! - **Refused inputs**: every check of `<cases>/input_checks/refused.json` edits a valid base
//!   scene (or gives raw text) into one the format forbids, and must get an error at the JSON
//!   path of the edit whose message contains the file's expected words (what is wrong and what is
//!   allowed). The bases themselves must load.
//!
//! A suite folder without these files reports the check as absent (a user's own suite); the
//! built-in suite has both, and a test checks that they are found.

use std::path::Path;

use serde::Serialize;

mod examples;
mod refused;

/// Steps each example scene takes.
pub const EXAMPLE_STEPS: u64 = 3;

/// Largest relative error of the marker mass balance after the steps: a few roundings of a sum
/// over the markers.
pub const MASS_BALANCE_TOLERANCE: f64 = 1e-12;

/// The results of both checks.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SceneChecks {
    /// The example scenes' folder (absent: none checked).
    pub examples_dir: Option<String>,
    /// One row per example scene, in file-name order.
    pub examples: Vec<ExampleRow>,
    /// The refused-input file (absent: none checked).
    pub refused_file: Option<String>,
    /// One row per refused input, in file order.
    pub refused: Vec<RefusedRow>,
    /// A file of either check that could not be read or is malformed: fails the gate.
    pub errors: Vec<String>,
}

/// One example scene.
#[derive(Clone, Debug, Serialize)]
pub struct ExampleRow {
    /// Scene file, relative to the example folder.
    pub file: String,
    /// Dimension, cells and markers (0 when it did not build).
    pub dimension: usize,
    /// Cells.
    pub cells: usize,
    /// Markers at the start.
    pub markers: usize,
    /// Steps taken.
    pub steps: u64,
    /// Relative error of the marker mass balance after the steps.
    pub mass_balance: f64,
    /// Smallest J over the markers after the steps.
    pub min_j: f64,
    /// Heap bytes held after the steps over the memory guard's estimate.
    pub memory_ratio: f64,
    /// Every assertion held.
    pub passed: bool,
    /// What failed (empty when passed).
    pub detail: String,
}

/// One refused input.
#[derive(Clone, Debug, Serialize)]
pub struct RefusedRow {
    /// The edit, in words (`set bodies[0].material.nu = 0.5 on block_2d`).
    pub input: String,
    /// The JSON path the error must name.
    pub path: String,
    /// Words the message must contain.
    pub message: String,
    /// The error the input got (or what happened instead).
    pub got: String,
    /// Refused at the expected path with the expected words.
    pub passed: bool,
}

impl SceneChecks {
    /// Whether any row failed or a file was bad.
    pub fn failures(&self) -> Vec<String> {
        let mut out = self.errors.clone();
        for r in self.examples.iter().filter(|r| !r.passed) {
            out.push(format!("example scene {}: {}", r.file, r.detail));
        }
        for r in self.refused.iter().filter(|r| !r.passed) {
            out.push(format!(
                "refused input ({}): expected an error at {} containing \"{}\", got: {}",
                r.input, r.path, r.message, r.got
            ));
        }
        out
    }

    /// The report section (markdown).
    pub fn markdown(&self) -> String {
        let mut out = String::new();
        let passed = |n: usize, all: usize| format!("{n} of {all} pass");
        match &self.examples_dir {
            None => out.push_str("No example scenes in this suite's folder (no `scenes/`).\n\n"),
            Some(dir) => {
                out.push_str(&format!(
                    "**Example scenes** (`{dir}`, loaded as `cargo xtask run` loads them, {EXAMPLE_STEPS} steps each; marker mass balance within {MASS_BALANCE_TOLERANCE:e}, J > 0, heap within the memory guard's estimate): {}.\n\n",
                    passed(self.examples.iter().filter(|r| r.passed).count(), self.examples.len())
                ));
                out.push_str("| scene | D | cells | markers | mass balance | min J | heap / estimate | verdict |\n|---|---|---|---|---|---|---|---|\n");
                for r in &self.examples {
                    out.push_str(&format!(
                        "| {} | {} | {} | {} | {:.1e} | {:.6} | {:.2} | {} |\n",
                        r.file,
                        r.dimension,
                        r.cells,
                        r.markers,
                        r.mass_balance,
                        r.min_j,
                        r.memory_ratio,
                        if r.passed {
                            "pass".to_string()
                        } else {
                            format!("FAIL: {}", r.detail)
                        }
                    ));
                }
                out.push('\n');
            }
        }
        match &self.refused_file {
            None => out.push_str(
                "No refused-input checks in this suite's folder (no `input_checks/refused.json`).\n\n",
            ),
            Some(file) => {
                out.push_str(&format!(
                    "**Refused inputs** (`{file}`: each must be refused with an error at its JSON path saying what is allowed): {}.\n\n",
                    passed(self.refused.iter().filter(|r| r.passed).count(), self.refused.len())
                ));
                out.push_str("| input | error at | got | verdict |\n|---|---|---|---|\n");
                for r in &self.refused {
                    out.push_str(&format!(
                        "| {} | `{}` | {} | {} |\n",
                        md_cell(&r.input),
                        r.path,
                        md_cell(&r.got),
                        if r.passed { "pass" } else { "FAIL" }
                    ));
                }
                out.push('\n');
            }
        }
        for e in &self.errors {
            out.push_str(&format!("- **FAIL**: {e}\n"));
        }
        out
    }
}

/// Text for one markdown table cell: no pipes or newlines.
fn md_cell(t: &str) -> String {
    t.replace('|', "\\|").replace('\n', " ")
}

/// Runs both checks for the suite in `cases_dir`.
pub fn run(cases_dir: &Path) -> SceneChecks {
    let mut out = SceneChecks::default();
    let examples = cases_dir.join("scenes");
    if examples.is_dir() {
        out.examples_dir = Some(examples.display().to_string());
        match examples::scene_files(&examples) {
            Ok(files) => {
                for f in files {
                    out.examples.push(examples::example(&examples, &f));
                }
            }
            Err(e) => out.errors.push(e.to_string()),
        }
    }
    let refused = cases_dir.join("input_checks").join("refused.json");
    if refused.is_file() {
        out.refused_file = Some(refused.display().to_string());
        match refused::load(&refused) {
            Ok((bases, checks)) => {
                for (i, c) in checks.iter().enumerate() {
                    match refused::row(&bases, c) {
                        Ok(row) => out.refused.push(row),
                        Err(e) => out
                            .errors
                            .push(format!("{}: checks[{i}]: {e}", refused.display())),
                    }
                }
            }
            Err(e) => out.errors.push(e.to_string()),
        }
    }
    out
}

/// A panic's message.
pub(crate) fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "(no message)".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in suite's folder has both checks, and they pass.
    #[test]
    fn the_built_in_suite_checks_its_scenes() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../verification");
        let checks = run(&dir);
        assert!(checks.examples.len() >= 10, "{:?}", checks.examples_dir);
        assert!(checks.refused.len() >= 40, "{:?}", checks.refused_file);
        let failures = checks.failures();
        assert!(failures.is_empty(), "{}", failures.join("\n"));
    }
}
