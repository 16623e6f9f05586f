//! `cargo xtask compare-runs`: whether two runs of one scene agree (diagnostics, state images).

use std::path::Path;

use crate::error::At;
use crate::Error;

/// `d <= tolerance`, false for NaN.
fn within(d: f64, tolerance: f64) -> bool {
    d.partial_cmp(&tolerance)
        .is_some_and(|o| o != std::cmp::Ordering::Greater)
}

/// `cargo xtask compare-runs`: whether two runs of one scene (say on one process and under
/// `mpirun`) agree. The diagnostics must have the same rows (steps, marker counts) and every
/// value the same to `tolerance` relative to the largest magnitude of its column; the state
/// images (when given) must be the same bytes with `bitwise`, else the same to `tolerance`.
/// Columns of one kind share their scale (the energies, the masses, the momentum components,
/// the Jacobians), so that a strain energy of 1e-30 J in a rigid translation is measured against
/// the kinetic energy, not against itself.
/// Returns what was found, or an error naming the first disagreement.
pub fn compare_runs(
    a: &Path,
    b: &Path,
    states: Option<(&Path, &Path)>,
    tolerance: f64,
    bitwise: bool,
) -> Result<String, Error> {
    let (ra, rb) = (diagnostics_rows(a)?, diagnostics_rows(b)?);
    if ra.len() != rb.len() {
        return Err(Error::Mismatch(format!(
            "{} has {} output rows, {} has {}",
            a.display(),
            ra.len(),
            b.display(),
            rb.len()
        )));
    }
    let (fa, fb): (Vec<_>, Vec<_>) = (
        ra.iter().map(flatten_row).collect(),
        rb.iter().map(flatten_row).collect(),
    );
    let worst = compare_columns(&fa, &fb, b, tolerance)?;
    let mut found = if worst.0 == 0.0 {
        format!("diagnostics: {} rows, identical", ra.len())
    } else {
        format!(
            "diagnostics: {} rows, the same to {:.1e} (largest in {}; tolerance {tolerance:e})",
            ra.len(),
            worst.0,
            worst.1
        )
    };
    if let Some((sa, sb)) = states {
        found += &compare_states(sa, sb, tolerance, bitwise)?;
    }
    Ok(found)
}

/// The diagnostics rows of a run's results file; an error if the run failed.
fn diagnostics_rows(p: &Path) -> Result<Vec<serde_json::Value>, Error> {
    let text = std::fs::read_to_string(p).at(p)?;
    let v: serde_json::Value = serde_json::from_str(&text).at(p)?;
    if let Some(e) = v["error"].as_str() {
        return Err(Error::Input(format!(
            "{}: the run failed: {e}",
            p.display()
        )));
    }
    v["diagnostics"].as_array().cloned().ok_or_else(|| {
        Error::Input(format!(
            "{}: no diagnostics (not a run's results)",
            p.display()
        ))
    })
}

/// Every numeric entry of a diagnostics row (momentum components separately), by column.
fn flatten_row(row: &serde_json::Value) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    if let Some(m) = row.as_object() {
        for (k, v) in m {
            match v {
                serde_json::Value::Array(xs) => out.extend(
                    xs.iter()
                        .enumerate()
                        .map(|(i, x)| (format!("{k}[{i}]"), x.as_f64().unwrap_or(f64::NAN))),
                ),
                v => out.push((k.clone(), v.as_f64().unwrap_or(f64::NAN))),
            }
        }
    }
    out
}

/// The kind of a diagnostics column: columns of one kind share their scale.
fn column_kind(name: &str) -> String {
    match name {
        "kinetic_energy" | "strain_energy" => "energy".into(),
        "marker_mass" | "mesh_mass" | "inflow_mass" | "outflow_mass" => "mass".into(),
        "min_j" | "max_j" => "j".into(),
        n if n.starts_with("momentum[") => "momentum".into(),
        n => n.into(),
    }
}

/// Every column of `fa` against `fb` (the file `b`) to `tolerance` relative to its kind's
/// largest magnitude; step and marker counts exactly. The largest difference and its column.
fn compare_columns(
    fa: &[Vec<(String, f64)>],
    fb: &[Vec<(String, f64)>],
    b: &Path,
    tolerance: f64,
) -> Result<(f64, String), Error> {
    let mut worst = (0.0_f64, String::new());
    let columns = fa.first().map(Vec::len).unwrap_or(0);
    let scale_of = |k: &str| {
        fa.iter()
            .chain(fb)
            .flat_map(|r| {
                r.iter()
                    .filter(|e| column_kind(&e.0) == k)
                    .map(|e| e.1.abs())
            })
            .fold(0.0, f64::max)
            .max(1e-300)
    };
    for c in 0..columns {
        let scale = fa
            .first()
            .map(|r| scale_of(&column_kind(&r[c].0)))
            .unwrap_or(1.0);
        for (row, (x, y)) in fa.iter().zip(fb).enumerate() {
            let (name, p) = &x[c];
            let q = y.get(c).filter(|e| &e.0 == name).map(|e| e.1);
            let Some(q) = q else {
                return Err(Error::Mismatch(format!(
                    "row {row}: {name} is missing in {}",
                    b.display()
                )));
            };
            let exact = matches!(name.as_str(), "step" | "markers");
            let d = if p == &q { 0.0 } else { (p - q).abs() / scale };
            if (exact && p != &q) || !within(d, tolerance) {
                return Err(Error::Mismatch(format!(
                    "row {row} (step {}): {name} is {p:e} against {q:e} (relative {d:.2e}, \
                     tolerance {tolerance:e})",
                    x.iter()
                        .find(|e| e.0 == "step")
                        .map(|e| e.1)
                        .unwrap_or(f64::NAN)
                )));
            }
            if d > worst.0 {
                worst = (d, name.clone());
            }
        }
    }
    Ok(worst)
}

/// The two state images: the same bytes, or (unless `bitwise`) the same to `tolerance`.
fn compare_states(sa: &Path, sb: &Path, tolerance: f64, bitwise: bool) -> Result<String, Error> {
    let read = |p: &Path| std::fs::read(p).at(p);
    let diff = mpfv_solver::distributed::image_difference(&read(sa)?, &read(sb)?).map_err(|e| {
        Error::Distributed(format!("{} against {}: {e}", sa.display(), sb.display()))
    })?;
    match diff {
        None => Ok("; state: identical bytes".into()),
        Some(d) if bitwise => Err(Error::Mismatch(format!(
            "state: {} and {} differ (largest relative difference {d:.2e}), bitwise \
             required",
            sa.display(),
            sb.display()
        ))),
        Some(d) if !within(d, tolerance) => Err(Error::Mismatch(format!(
            "state: {} and {} differ by {d:.2e} relative (tolerance {tolerance:e})",
            sa.display(),
            sb.display()
        ))),
        Some(d) => Ok(format!("; state: the same to {d:.1e} (not bitwise)")),
    }
}
