//! The suite's checks of scene files (issue 24), run with every whole-suite run and gated with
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

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use mpfv_solver::{with_sim, AnySimulation, Scene};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::fields::AnalyticFields;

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
        match scene_files(&examples) {
            Ok(files) => {
                for f in files {
                    out.examples.push(example(&examples, &f));
                }
            }
            Err(e) => out.errors.push(e),
        }
    }
    let refused = cases_dir.join("input_checks").join("refused.json");
    if refused.is_file() {
        out.refused_file = Some(refused.display().to_string());
        match load_refused(&refused) {
            Ok((bases, checks)) => {
                for (i, c) in checks.iter().enumerate() {
                    match refused_row(&bases, c) {
                        Ok(row) => out.refused.push(row),
                        Err(e) => out
                            .errors
                            .push(format!("{}: checks[{i}]: {e}", refused.display())),
                    }
                }
            }
            Err(e) => out.errors.push(e),
        }
    }
    out
}

/// Every `*.json` below `dir`, sorted.
fn scene_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        let entries = std::fs::read_dir(&d).map_err(|e| format!("{}: {e}", d.display()))?;
        for e in entries {
            let p = e.map_err(|e| format!("{}: {e}", d.display()))?.path();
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
fn example(dir: &Path, file: &Path) -> ExampleRow {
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
        Ok(Err(e)) => vec![e],
        Err(p) => vec![format!("panicked: {}", panic_text(&p))],
    };
    row.passed = problems.is_empty();
    row.detail = problems.join("; ");
    row
}

/// The example check's body: the failed assertions (an error when it did not load or run).
fn step_example(file: &Path, row: &mut ExampleRow) -> Result<Vec<String>, String> {
    let scene = crate::run::load_scene(file)?;
    let mut sim = AnySimulation::new(&scene, &AnalyticFields).map_err(|e| e.to_string())?;
    row.dimension = sim.dimension();
    (row.cells, row.markers) = sim.sizes();
    let start = with_sim!(&sim, s => s.diagnostics_now(0.0));
    while sim.steps() < EXAMPLE_STEPS {
        match sim.step_toward(scene.end_time, &mut |_| {}) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(format!("step {}: {e}", sim.steps() + 1)),
        }
    }
    row.steps = sim.steps();
    let now = with_sim!(&sim, s => s.diagnostics_now(0.0));
    let expected = start.marker_mass + now.inflow_mass - now.outflow_mass;
    row.mass_balance = (now.marker_mass - expected).abs() / start.marker_mass;
    row.min_j = now.min_j;
    let estimate = with_sim!(&sim, s => mpfv_solver::memory::estimate(s.scene()).0);
    row.memory_ratio = sim.memory().total() as f64 / estimate;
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
            sim.memory().total()
        ));
    }
    Ok(problems)
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "(no message)".into())
}

/// The refused-input file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RefusedFile {
    #[allow(dead_code)]
    about: String,
    bases: serde_json::Map<String, Value>,
    checks: Vec<RefusedCheck>,
}

/// One refused input: raw `text`, or a `base` with edits.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RefusedCheck {
    #[serde(default)]
    text: Option<String>,
    #[serde(default)]
    base: Option<String>,
    #[serde(default)]
    set: serde_json::Map<String, Value>,
    #[serde(default)]
    remove: Vec<String>,
    #[serde(default)]
    replace: Option<(String, String)>,
    #[serde(default)]
    append: Option<String>,
    path: String,
    message: String,
}

/// Reads the file, and checks that every base loads.
fn load_refused(
    file: &Path,
) -> Result<(serde_json::Map<String, Value>, Vec<RefusedCheck>), String> {
    let text = crate::read_text(file)?;
    let f: RefusedFile =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", file.display()))?;
    for (name, base) in &f.bases {
        if let Err(e) = load(&base.to_string()) {
            return Err(format!(
                "{}: bases.{name} does not load, so its edits test nothing: {e}",
                file.display()
            ));
        }
    }
    Ok((f.bases, f.checks))
}

/// Loads scene text as `cargo xtask run` does: parse, validate for its dimension, build.
fn load(text: &str) -> Result<(), String> {
    let scene = Scene::from_json(text).map_err(|e| e.to_string())?;
    AnySimulation::new(&scene, &AnalyticFields)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// Builds one refused input and loads it; an error means the check itself is malformed.
fn refused_row(
    bases: &serde_json::Map<String, Value>,
    c: &RefusedCheck,
) -> Result<RefusedRow, String> {
    let (text, input) = match (&c.text, &c.base) {
        (Some(t), None) => (t.clone(), format!("the text {:?}", t)),
        (None, Some(b)) => {
            let mut v = bases
                .get(b)
                .ok_or_else(|| format!("base '{b}' is not one of the file's bases"))?
                .clone();
            let mut words = Vec::new();
            for (path, value) in &c.set {
                *slot(&mut v, path, true)? = value.clone();
                words.push(format!("set {path} = {value}"));
            }
            for path in &c.remove {
                remove(&mut v, path)?;
                words.push(format!("remove {path}"));
            }
            let mut text = v.to_string();
            if let Some((from, to)) = &c.replace {
                if !text.contains(from.as_str()) {
                    return Err(format!(
                        "replace: '{from}' is not in the base's text {text}"
                    ));
                }
                text = text.replacen(from.as_str(), to, 1);
                words.push(format!("replace {from} by {to}"));
            }
            if let Some(tail) = &c.append {
                text.push_str(tail);
                words.push(format!("append {tail:?}"));
            }
            if words.is_empty() {
                return Err("a check on a base needs set, remove, replace or append".into());
            }
            (text, format!("{} on {b}", words.join(", ")))
        }
        _ => return Err("give either text or base, not both or neither".into()),
    };
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        Scene::from_json(&text)
            .map_err(|e| (e.path, e.message))
            .and_then(|s| {
                AnySimulation::new(&s, &AnalyticFields)
                    .map(|_| ())
                    .map_err(|e| (e.path, e.message))
            })
    }));
    let (got, passed) = match outcome {
        Ok(Ok(())) => ("accepted".to_string(), false),
        Ok(Err((path, message))) => (
            format!("{path}: {message}"),
            path == c.path && message.contains(c.message.as_str()),
        ),
        Err(p) => (format!("panicked: {}", panic_text(&p)), false),
    };
    Ok(RefusedRow {
        input,
        path: c.path.clone(),
        message: c.message.clone(),
        got,
        passed,
    })
}

/// One step of a path: a key or an index.
enum Step {
    Key(String),
    Index(usize),
}

/// `bodies[0].material.nu` as steps.
fn steps(path: &str) -> Result<Vec<Step>, String> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty() {
            return Err(format!("path '{path}': empty key"));
        }
        out.push(Step::Key(key.to_string()));
        while let Some(r) = rest.strip_prefix('[') {
            let (n, tail) = r
                .split_once(']')
                .ok_or_else(|| format!("path '{path}': '[' without ']'"))?;
            out.push(Step::Index(
                n.parse()
                    .map_err(|_| format!("path '{path}': '{n}' is not an index"))?,
            ));
            rest = tail;
        }
        if !rest.is_empty() {
            return Err(format!("path '{path}': '{rest}' after an index"));
        }
    }
    Ok(out)
}

/// The value at `path`; with `create`, missing keys are added (objects on the way).
fn slot<'a>(v: &'a mut Value, path: &str, create: bool) -> Result<&'a mut Value, String> {
    let mut at = v;
    for s in steps(path)? {
        at = match s {
            Step::Key(k) => {
                if at.is_null() && create {
                    *at = Value::Object(Default::default());
                }
                let obj = at
                    .as_object_mut()
                    .ok_or_else(|| format!("path '{path}': '{k}' is not in an object"))?;
                if !obj.contains_key(&k) && !create {
                    return Err(format!("path '{path}': no key '{k}' in the base"));
                }
                obj.entry(k).or_insert(Value::Null)
            }
            Step::Index(i) => {
                let arr = at
                    .as_array_mut()
                    .ok_or_else(|| format!("path '{path}': [{i}] is not in an array"))?;
                let n = arr.len();
                arr.get_mut(i).ok_or_else(|| {
                    format!("path '{path}': [{i}] is past the array's {n} entries")
                })?
            }
        };
    }
    Ok(at)
}

/// Removes the key at `path` (it must exist).
fn remove(v: &mut Value, path: &str) -> Result<(), String> {
    let (parent, key) = match path.rsplit_once('.') {
        Some((p, k)) => (Some(p), k),
        None => (None, path),
    };
    let obj = match parent {
        Some(p) => slot(v, p, false)?,
        None => v,
    }
    .as_object_mut()
    .ok_or_else(|| format!("remove '{path}': the parent is not an object"))?;
    obj.remove(key)
        .map(|_| ())
        .ok_or_else(|| format!("remove '{path}': no such key in the base"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_edit_the_value_they_name() {
        let mut v: Value = serde_json::json!({"a": [{"b": 1}, {"b": 2}]});
        *slot(&mut v, "a[1].b", false).unwrap() = Value::from(5);
        *slot(&mut v, "a[0].c.d", true).unwrap() = Value::from(7);
        assert_eq!(
            v,
            serde_json::json!({"a": [{"b": 1, "c": {"d": 7}}, {"b": 5}]})
        );
        remove(&mut v, "a[0].b").unwrap();
        assert_eq!(v, serde_json::json!({"a": [{"c": {"d": 7}}, {"b": 5}]}));
        assert!(slot(&mut v, "a[2].b", true)
            .unwrap_err()
            .contains("past the array"));
        assert!(slot(&mut v, "a[0].x", false)
            .unwrap_err()
            .contains("no key 'x'"));
        assert!(remove(&mut v, "a[1].zz")
            .unwrap_err()
            .contains("no such key"));
        assert!(steps("a[x]").is_err() && steps("a..b").is_err() && steps("a[0").is_err());
    }

    /// A negative control: an input the format accepts is reported as not refused, and an
    /// error at another path fails too.
    #[test]
    fn an_accepted_input_or_a_wrong_path_fails_the_check() {
        let mut bases = serde_json::Map::new();
        bases.insert(
            "b".into(),
            serde_json::json!({
                "dimension": 1,
                "domain": { "min": [0.0], "max": [1.0], "cells": [8] },
                "boundaries": { "x_min": "no_slip", "x_max": "traction_free" },
                "bodies": [{ "shape": { "box": { "min": [0.0], "max": [1.0] } },
                             "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 } }],
                "end_time": 0.001
            }),
        );
        let check = |set: Value, path: &str| RefusedCheck {
            text: None,
            base: Some("b".into()),
            set: set.as_object().unwrap().clone(),
            remove: vec![],
            replace: None,
            append: None,
            path: path.into(),
            message: "is not in".into(),
        };
        let accepted = refused_row(
            &bases,
            &check(
                serde_json::json!({"bodies[0].material.nu": 0.2}),
                "bodies[0].material.nu",
            ),
        )
        .unwrap();
        assert!(
            !accepted.passed && accepted.got == "accepted",
            "{accepted:?}"
        );
        let wrong = refused_row(
            &bases,
            &check(
                serde_json::json!({"bodies[0].material.nu": 0.7}),
                "bodies[0].material.E",
            ),
        )
        .unwrap();
        assert!(!wrong.passed, "{wrong:?}");
        let right = refused_row(
            &bases,
            &check(
                serde_json::json!({"bodies[0].material.nu": 0.7}),
                "bodies[0].material.nu",
            ),
        )
        .unwrap();
        assert!(right.passed, "{right:?}");
    }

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
