//! The option-by-case coverage matrix: for every choice a user makes in a scene (dimension,
//! material model, boundary kind, body force, and every value of every enumerated scheme
//! option) and every case of a suite, whether a gated variant of that case runs with that
//! choice. An empty row is a choice no gate checks.
//!
//! The rows come from the scene types themselves: the values of an enumerated option are read
//! from serde's own list (the message it gives for an unknown value), so a new option value
//! appears as a row, empty until a case covers it.

pub mod lines;

use std::collections::BTreeMap;

use mpfv_solver::scene::{BodyForceSpec, BoundarySpec, SchemeOptions};
use mpfv_solver::MaterialModel;
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::case::level_scene;
use crate::case::Case;

/// One cell of the matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Cover {
    /// No variant of the case uses the choice.
    None,
    /// A variant uses it, but none of its gates is on such a variant.
    Ungated,
    /// A gated variant uses it.
    Gated,
}

/// The matrix: rows (choice names, in a fixed order) × columns (case names).
#[derive(Clone, Debug, Serialize)]
pub struct Matrix {
    /// Case names.
    pub cases: Vec<String>,
    /// (choice, one cell per case).
    pub rows: Vec<(String, Vec<Cover>)>,
}

impl Matrix {
    /// Rows with no gated cell.
    pub fn empty_rows(&self) -> Vec<&str> {
        self.rows
            .iter()
            .filter(|(_, cells)| !cells.contains(&Cover::Gated))
            .map(|(r, _)| r.as_str())
            .collect()
    }

    /// The matrix as a Markdown table (✓ gated, · run but not gated, blank not run), then the
    /// rows with no gated cell.
    pub fn markdown(&self) -> String {
        let mut out = format!("| choice | {} |\n|---|", self.cases.join(" | "));
        out.push_str(&"---|".repeat(self.cases.len()));
        out.push('\n');
        for (row, cells) in &self.rows {
            let marks: Vec<&str> = cells
                .iter()
                .map(|c| match c {
                    Cover::Gated => "✓",
                    Cover::Ungated => "·",
                    Cover::None => "",
                })
                .collect();
            out.push_str(&format!("| `{row}` | {} |\n", marks.join(" | ")));
        }
        let empty = self.empty_rows();
        out.push_str(&format!(
            "\n✓ a gated variant runs with the choice, · a variant runs with it but no gate checks it. Choices no gate checks ({}): {}\n",
            empty.len(),
            if empty.is_empty() {
                "none".to_string()
            } else {
                empty.iter().map(|r| format!("`{r}`")).collect::<Vec<_>>().join(", ")
            }
        ));
        out
    }
}

/// The values serde accepts for an enumerated type, from its "unknown variant" message.
fn values_of<T: DeserializeOwned>() -> Vec<String> {
    match serde_json::from_str::<T>("\"__probe__\"") {
        Err(e) => expected_values(&e.to_string()),
        Ok(_) => Vec::new(),
    }
}

/// The names in serde's "unknown variant `x`, expected one of `a`, `b`" (or "`a` or `b`").
fn expected_values(msg: &str) -> Vec<String> {
    let Some((_, list)) = msg.split_once("expected ") else {
        return Vec::new();
    };
    let list = list.split(" at line").next().unwrap_or(list);
    list.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// Every choice row, in order: dimension, material models, boundary kinds, body force, then
/// `scheme.<option> = <value>` for every enumerated scheme option (nested ones by path).
pub fn choice_rows() -> Vec<String> {
    let mut rows: Vec<String> = (1..=3).map(|d| format!("dimension = {d}")).collect();
    rows.extend(
        values_of::<MaterialModel>()
            .into_iter()
            .map(|m| format!("material = {m}")),
    );
    rows.extend(
        values_of::<BoundarySpec>()
            .into_iter()
            .map(|b| format!("boundary = {b}")),
    );
    rows.push("body_force = none".into());
    rows.extend(
        values_of::<BodyForceSpec>()
            .into_iter()
            .map(|b| format!("body_force = {b}")),
    );
    rows.extend(
        mpfv_solver::scene::Preset::ALL
            .iter()
            .map(|p| format!("scheme.preset = {}", p.name())),
    );
    let defaults = serde_json::to_value(SchemeOptions::default()).unwrap_or_default();
    for (path, value) in flatten("scheme", &defaults) {
        if !value.is_string() {
            continue;
        }
        let values = enum_values(&path);
        rows.extend(values.into_iter().map(|v| format!("{path} = {v}")));
    }
    rows
}

/// The values of the enumerated scheme option at `path` (`scheme.density`,
/// `scheme.transfer.fit`), by probing `SchemeOptions` with an unknown value there.
fn enum_values(path: &str) -> Vec<String> {
    let keys: Vec<&str> = path.split('.').skip(1).collect();
    let mut probe = serde_json::json!({});
    let mut slot = &mut probe;
    for (i, k) in keys.iter().enumerate() {
        slot[*k] = if i + 1 == keys.len() {
            serde_json::json!("\u{1}")
        } else {
            serde_json::json!({})
        };
        slot = &mut slot[*k];
    }
    match serde_json::from_value::<SchemeOptions>(probe) {
        Err(e) => expected_values(&e.to_string()),
        Ok(_) => Vec::new(),
    }
}

/// (path, leaf value) of a JSON object, nested objects by dotted path.
fn flatten(prefix: &str, v: &serde_json::Value) -> Vec<(String, serde_json::Value)> {
    match v.as_object() {
        Some(o) => o
            .iter()
            .flat_map(|(k, x)| flatten(&format!("{prefix}.{k}"), x))
            .collect(),
        None => vec![(prefix.to_string(), v.clone())],
    }
}

/// The choices one scene makes (the rows it covers).
fn scene_choices(scene: &mpfv_solver::Scene) -> Vec<String> {
    let mut out = vec![format!("dimension = {}", scene.dimension)];
    for b in &scene.bodies {
        if let Ok(serde_json::Value::String(m)) = serde_json::to_value(b.material.model) {
            out.push(format!("material = {m}"));
        }
    }
    let faces = [
        &scene.boundaries.x_min,
        &scene.boundaries.x_max,
        &scene.boundaries.y_min,
        &scene.boundaries.y_max,
        &scene.boundaries.z_min,
        &scene.boundaries.z_max,
    ];
    for f in faces.iter().take(2 * scene.dimension).copied().flatten() {
        let name = match serde_json::to_value(f) {
            Ok(serde_json::Value::String(s)) => s,
            Ok(serde_json::Value::Object(o)) => o.keys().next().cloned().unwrap_or_default(),
            _ => continue,
        };
        out.push(format!("boundary = {name}"));
    }
    out.push(match &scene.body_force {
        None => "body_force = none".into(),
        Some(BodyForceSpec::Gravity(_)) => "body_force = gravity".into(),
        Some(BodyForceSpec::Field(_)) => "body_force = field".into(),
    });
    out.push(format!(
        "scheme.preset = {}",
        scene.scheme.preset_in_force().name()
    ));
    let scheme = serde_json::to_value(scene.scheme.resolve()).unwrap_or_default();
    for (path, value) in flatten("scheme", &scheme) {
        // How a region meets the body is a choice only a scene with a region makes.
        if path == "scheme.region_boundary" && scene.regions.is_empty() {
            continue;
        }
        if let Some(s) = value.as_str() {
            out.push(format!("{path} = {s}"));
        }
    }
    out
}

/// The matrix of `cases` (the quick suite's when `quick`: its cases and variants).
pub fn matrix(cases: &[Case], suite: crate::case::Suite) -> Matrix {
    let cases: Vec<&Case> = cases.iter().filter(|c| c.in_suite(suite)).collect();
    let rows = choice_rows();
    let mut cells: BTreeMap<&str, Vec<Cover>> = rows
        .iter()
        .map(|r| (r.as_str(), vec![Cover::None; cases.len()]))
        .collect();
    for (k, case) in cases.iter().enumerate() {
        for v in case.variants.iter().filter(|v| v.in_suite(suite)) {
            if v.solver != crate::solver::SolverKind::EulerianMarker {
                continue;
            }
            let r0 = case.study.refinements[0];
            let Ok(scene) = level_scene(case, v, r0) else {
                continue;
            };
            let gated = case.gates.iter().any(|g| g.variant == v.name);
            let cover = if gated { Cover::Gated } else { Cover::Ungated };
            for choice in scene_choices(&scene) {
                if let Some(row) = cells.get_mut(choice.as_str()) {
                    row[k] = row[k].max(cover);
                }
            }
        }
    }
    Matrix {
        cases: cases.iter().map(|c| c.name.clone()).collect(),
        rows: rows
            .iter()
            .map(|r| (r.clone(), cells[r.as_str()].clone()))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rows name every density handling and both integrators, read from serde.
    #[test]
    fn rows_come_from_the_scene_types() {
        let rows = choice_rows();
        for d in mpfv_solver::DensityHandling::ALL {
            assert!(
                rows.contains(&format!("scheme.density = {}", d.name())),
                "{rows:?}"
            );
        }
        for r in [
            "scheme.time_integrator = ab2",
            "scheme.time_integrator = verlet",
            "boundary = prescribed",
            "body_force = gravity",
            "material = hookean",
        ] {
            assert!(rows.iter().any(|x| x == r), "{r} missing from {rows:?}");
        }
    }
}
