//! Reading a scene from JSON: errors name the JSON path and say what is allowed.

use super::*;

/// A scene that failed to parse or validate: the JSON path and what is wrong / allowed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct SceneError {
    /// JSON path of the offending value (`bodies[0].material.nu`), or `(file)`.
    pub path: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl SceneError {
    /// An error at `path`.
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            message: message.into(),
        }
    }
}

impl Scene {
    /// Parses a scene from JSON text; errors name the JSON path (via serde_path_to_error).
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        if text.trim().is_empty() {
            return Err(SceneError::new(
                "(file)",
                "empty input; a scene is a JSON object",
            ));
        }
        if !text.trim_start().starts_with('{') {
            return Err(SceneError::new(
                "(file)",
                "a scene is a JSON object `{ ... }`; this text does not start with `{`",
            ));
        }
        let de = &mut serde_json::Deserializer::from_str(text);
        let scene = serde_path_to_error::deserialize(&mut *de).map_err(|e| {
            let path = match e.path().to_string().as_str() {
                "." => "(root)".to_string(),
                "?" => "(file)".to_string(),
                p => p.trim_end_matches(".?").to_string(),
            };
            let inner = e.into_inner();
            SceneError::new(path, json_message(text, &inner))
        })?;
        de.end()
            .map_err(|e| SceneError::new("(file)", trailing_message(&e)))?;
        Ok(scene)
    }
}

/// What follows a complete JSON object, as an error: a file holds one scene (or case) and
/// nothing after it, not even a second object.
pub fn trailing_message(e: &serde_json::Error) -> String {
    format!(
        "text after the JSON object at line {} column {}; a file holds exactly one object (remove what follows the closing `}}`)",
        e.line(),
        e.column()
    )
}

/// serde_json's message, with the one case it words badly made plain: JSON has no NaN or
/// infinity, so `NaN`, `Infinity` and `-Infinity` are "expected value" errors.
pub fn json_message(text: &str, e: &serde_json::Error) -> String {
    let msg = e.to_string();
    let at = format!("at line {} column {}", e.line(), e.column());
    if msg.starts_with("number out of range") {
        return format!("a number out of the range of a 64-bit float (|x| < 1.8e308); write a finite number {at}");
    }
    if let Some(rest) = msg.strip_prefix("invalid value: integer `") {
        if let Some((value, expected)) = rest.split_once("`, expected ") {
            if value.starts_with('-') && expected.starts_with('u') {
                return format!(
                    "{value} is negative; expected a whole number ≥ 0 ({}) {at}",
                    expected.split(' ').next().unwrap_or(expected)
                );
            }
        }
    }
    if msg.starts_with("invalid type: string") && msg.contains("expected f64") {
        return format!("{}; a number is written without quotes, and JSON has no NaN or infinity: write a finite number", msg);
    }
    if e.is_syntax() && msg.starts_with("expected value") {
        let line = text.lines().nth(e.line().saturating_sub(1)).unwrap_or("");
        let at = line.get(e.column().saturating_sub(1)..).unwrap_or("");
        for bad in ["NaN", "Infinity", "-Infinity", "inf", "nan"] {
            if at.trim_start().starts_with(bad) {
                return format!(
                    "`{bad}` is not a JSON number (JSON has no NaN or infinity; write a finite number) at line {} column {}",
                    e.line(),
                    e.column()
                );
            }
        }
    }
    msg
}
