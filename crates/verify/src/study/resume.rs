//! `--resume`: a level that finished in an earlier run is taken from its `results.json` instead
//! of being run again, when it is the same run — the same level scene (the case's template with
//! the variant's options and the level's cells and Δt), the same solver, and the same code (the
//! commit, with no uncommitted changes). Each level carries that identity as `key`, a 64-bit
//! FNV-1a hash written in hex; a level without a key, with another key, or that stopped or was
//! interrupted runs again. With uncommitted changes there is no code identity, and nothing is
//! reused.

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer};

use super::{CaseResult, LevelResult};
use crate::case::{level_scene, Case, Variant};

/// FNV-1a, 64 bits: a stable hash (the standard library's may change between releases).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The code identity: the commit, when the work tree has no uncommitted changes.
fn code_id() -> Option<String> {
    static ID: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    ID.get_or_init(|| match crate::dirty() {
        Some(false) => crate::commit().map(|c| format!("{} {c}", env!("CARGO_PKG_VERSION"))),
        _ => None,
    })
    .clone()
}

/// The identity of one level of one variant (see the module doc); `None` without a code
/// identity or when the scene cannot be built.
pub fn level_key(case: &Case, variant: &Variant, r: u32) -> Option<String> {
    let code = code_id()?;
    let scene = serde_json::to_string(&level_scene(case, variant, r).ok()?).ok()?;
    let text = format!("{code}\n{}\n{scene}", variant.solver.name());
    Some(format!("{:016x}", fnv1a(text.as_bytes())))
}

/// What an earlier run left: each variant's finished levels by refinement, and its plot data.
#[derive(Clone, Debug, Default)]
pub struct Previous {
    levels: BTreeMap<(String, u32), LevelResult>,
    extras: serde_json::Value,
}

impl Previous {
    /// Reads `results.json` (as [`crate::report::write_results`] writes it); an unreadable or
    /// absent file gives nothing to reuse.
    pub fn read(path: &std::path::Path) -> Self {
        let Ok(text) = std::fs::read_to_string(path) else {
            return Self::default();
        };
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
            return Self::default();
        };
        let mut levels = BTreeMap::new();
        for variant in v["variants"].as_array().into_iter().flatten() {
            let name = variant["name"].as_str().unwrap_or_default().to_string();
            for l in variant["levels"].as_array().into_iter().flatten() {
                if let Ok(level) = LevelResult::deserialize(l) {
                    levels.insert((name.clone(), level.refinement), level);
                }
            }
        }
        Self { levels, extras: v }
    }

    /// The earlier level of `variant` at refinement `r` if it is the same run (`key`) and
    /// finished.
    pub fn level(&self, variant: &str, r: u32, key: &Option<String>) -> Option<LevelResult> {
        let key = key.as_ref()?;
        self.levels
            .get(&(variant.to_string(), r))
            .filter(|l| l.key.as_ref() == Some(key) && l.error.is_none() && !l.interrupted)
            .cloned()
    }

    /// Copies the earlier run's plot data of `variant` (its finest level's profile, history,
    /// energy, shape and snapshots) into `result`: the full-resolution history is not kept, so the CSV
    /// of a reused history has the thinned one.
    pub fn restore_extras(&self, variant: &str, result: &mut CaseResult) {
        let get = |field: &str| self.extras[field].get(variant).cloned();
        if let Some(p) = get("profiles").and_then(|v| serde_json::from_value(v).ok()) {
            result.profiles.insert(variant.to_string(), p);
        }
        if let Some(h) = get("histories").and_then(|v| serde_json::from_value(v).ok()) {
            result.histories.insert(variant.to_string(), h);
        }
        if let Some(e) = get("energies").and_then(|v| serde_json::from_value(v).ok()) {
            result.energies.insert(variant.to_string(), e);
        }
        if let Some(s) = get("shapes").and_then(|v| serde_json::from_value(v).ok()) {
            result.shapes.insert(variant.to_string(), s);
        }
        if let Some(s) = get("snapshots").and_then(|v| serde_json::from_value(v).ok()) {
            result.snapshots.insert(variant.to_string(), s);
        }
    }
}

/// An `f64` the results file holds as a number or as `null` (serde_json writes NaN so).
pub(crate) fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// A map of such numbers.
pub(crate) fn map_or_nan<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<BTreeMap<String, f64>, D::Error> {
    Ok(BTreeMap::<String, Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
        .collect())
}

/// A pair of such numbers.
pub(crate) fn pair_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let [a, b] = <[Option<f64>; 2]>::deserialize(d)?;
    Ok([a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_is_the_published_function() {
        // Test vectors of the FNV-1a 64-bit hash.
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a(b"foobar"), 0x8594_4171_f739_67e8);
    }
}
