//! A case's scene at one level of its study, for one variant: the template with the cells
//! refined (a space study), the time step refined (a time study) or both, and the variant's
//! scheme options merged in.

use crate::error::Context;
use crate::Error;
use mpfv_solver::scene::Scene;

use super::{Case, StudyKind, Variant};

/// The scene of one level of one variant.
pub fn level_scene(case: &Case, variant: &Variant, refinement: u32) -> Result<Scene, Error> {
    let mut v = serde_json::to_value(&case.scene)
        .map_err(|e| Error::Input(format!("case {}: the scene: {e}", case.name)))?;
    let finest = *case.study.refinements.last().unwrap_or(&1);
    let (cell_factor, dt) = match case.study.kind {
        StudyKind::Space => (refinement, None),
        StudyKind::Time => (finest, case.study.dt.map(|d| d / refinement as f64)),
        StudyKind::Both => (refinement, case.study.dt.map(|d| d / refinement as f64)),
    };
    if let Some(cells) = v
        .pointer_mut("/domain/cells")
        .and_then(|c| c.as_array_mut())
    {
        for c in cells.iter_mut() {
            *c = serde_json::Value::from(c.as_u64().unwrap_or(1) * cell_factor as u64);
        }
    }
    let scheme = v
        .as_object_mut()
        .ok_or_else(|| Error::Input("scene is not an object".into()))?
        .entry("scheme")
        .or_insert(serde_json::json!({}));
    let obj = scheme
        .as_object_mut()
        .ok_or_else(|| Error::Input("scene.scheme is not an object".into()))?;
    for (k, val) in &variant.scheme {
        obj.insert(k.clone(), val.clone());
    }
    if let Some(dt) = dt {
        obj.insert("dt".into(), serde_json::Value::from(dt));
        // A time study fixes Δt: the CFL bound must not cut in below it.
        obj.insert("cfl".into(), serde_json::Value::from(1.0));
    }
    Scene::from_json(&v.to_string()).context(format!("variant {}", variant.name))
}
