//! The refused-input check: the file of edits, building each input, and loading it.

use crate::error::At;
use crate::Error;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use mpfv_solver::{AnySimulation, Scene, SceneError};
use serde::Deserialize;
use serde_json::Value;

use super::{panic_text, RefusedRow};
use crate::fields::AnalyticFields;

/// The refused-input file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RefusedFile {
    #[allow(dead_code)]
    about: String,
    bases: serde_json::Map<String, Value>,
    checks: Vec<RefusedCheck>,
}

/// One refused input: raw `text`, or a `base` with edits.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RefusedCheck {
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
pub(super) fn load(
    file: &Path,
) -> Result<(serde_json::Map<String, Value>, Vec<RefusedCheck>), Error> {
    let text = crate::read_text(file)?;
    let f: RefusedFile = serde_json::from_str(&text).at(file)?;
    for (name, base) in &f.bases {
        if let Err(e) = load_text(&base.to_string()) {
            return Err(Error::Input(format!(
                "{}: bases.{name} does not load, so its edits test nothing: {e}",
                file.display()
            )));
        }
    }
    Ok((f.bases, f.checks))
}

/// Loads scene text as `cargo xtask run` does: parse, validate for its dimension, build.
fn load_text(text: &str) -> Result<(), SceneError> {
    let scene = Scene::from_json(text)?;
    AnySimulation::new(&scene, &AnalyticFields).map(|_| ())
}

/// Builds one refused input and loads it; an error means the check itself is malformed.
pub(super) fn row(
    bases: &serde_json::Map<String, Value>,
    c: &RefusedCheck,
) -> Result<RefusedRow, Error> {
    let (text, input) = match (&c.text, &c.base) {
        (Some(t), None) => (t.clone(), format!("the text {:?}", t)),
        (None, Some(b)) => {
            let mut v = bases
                .get(b)
                .ok_or_else(|| Error::Input(format!("base '{b}' is not one of the file's bases")))?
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
                    return Err(Error::Input(format!(
                        "replace: '{from}' is not in the base's text {text}"
                    )));
                }
                text = text.replacen(from.as_str(), to, 1);
                words.push(format!("replace {from} by {to}"));
            }
            if let Some(tail) = &c.append {
                text.push_str(tail);
                words.push(format!("append {tail:?}"));
            }
            if words.is_empty() {
                return Err(Error::Input(
                    "a check on a base needs set, remove, replace or append".into(),
                ));
            }
            (text, format!("{} on {b}", words.join(", ")))
        }
        _ => {
            return Err(Error::Input(
                "give either text or base, not both or neither".into(),
            ))
        }
    };
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        load_text(&text).map_err(|e| (e.path, e.message))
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
fn steps(path: &str) -> Result<Vec<Step>, Error> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty() {
            return Err(Error::Input(format!("path '{path}': empty key")));
        }
        out.push(Step::Key(key.to_string()));
        while let Some(r) = rest.strip_prefix('[') {
            let (n, tail) = r
                .split_once(']')
                .ok_or_else(|| Error::Input(format!("path '{path}': '[' without ']'")))?;
            out.push(Step::Index(n.parse().map_err(|_| {
                Error::Input(format!("path '{path}': '{n}' is not an index"))
            })?));
            rest = tail;
        }
        if !rest.is_empty() {
            return Err(Error::Input(format!(
                "path '{path}': '{rest}' after an index"
            )));
        }
    }
    Ok(out)
}

/// The value at `path`; with `create`, missing keys are added (objects on the way).
fn slot<'a>(v: &'a mut Value, path: &str, create: bool) -> Result<&'a mut Value, Error> {
    let mut at = v;
    for s in steps(path)? {
        at = match s {
            Step::Key(k) => {
                if at.is_null() && create {
                    *at = Value::Object(Default::default());
                }
                let obj = at.as_object_mut().ok_or_else(|| {
                    Error::Input(format!("path '{path}': '{k}' is not in an object"))
                })?;
                if !obj.contains_key(&k) && !create {
                    return Err(Error::Input(format!(
                        "path '{path}': no key '{k}' in the base"
                    )));
                }
                obj.entry(k).or_insert(Value::Null)
            }
            Step::Index(i) => {
                let arr = at.as_array_mut().ok_or_else(|| {
                    Error::Input(format!("path '{path}': [{i}] is not in an array"))
                })?;
                let n = arr.len();
                arr.get_mut(i).ok_or_else(|| {
                    Error::Input(format!(
                        "path '{path}': [{i}] is past the array's {n} entries"
                    ))
                })?
            }
        };
    }
    Ok(at)
}

/// Removes the key at `path` (it must exist).
fn remove(v: &mut Value, path: &str) -> Result<(), Error> {
    let (parent, key) = match path.rsplit_once('.') {
        Some((p, k)) => (Some(p), k),
        None => (None, path),
    };
    let obj = match parent {
        Some(p) => slot(v, p, false)?,
        None => v,
    }
    .as_object_mut()
    .ok_or_else(|| Error::Input(format!("remove '{path}': the parent is not an object")))?;
    obj.remove(key)
        .map(|_| ())
        .ok_or_else(|| Error::Input(format!("remove '{path}': no such key in the base")))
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
            .to_string()
            .contains("past the array"));
        assert!(slot(&mut v, "a[0].x", false)
            .unwrap_err()
            .to_string()
            .contains("no key 'x'"));
        assert!(remove(&mut v, "a[1].zz")
            .unwrap_err()
            .to_string()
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
        let accepted = row(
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
        let wrong = row(
            &bases,
            &check(
                serde_json::json!({"bodies[0].material.nu": 0.7}),
                "bodies[0].material.E",
            ),
        )
        .unwrap();
        assert!(!wrong.passed, "{wrong:?}");
        let right = row(
            &bases,
            &check(
                serde_json::json!({"bodies[0].material.nu": 0.7}),
                "bodies[0].material.nu",
            ),
        )
        .unwrap();
        assert!(right.passed, "{right:?}");
    }
}
