//! State images (every cell's velocity and every marker's state, in global order: the same bytes
//! for the same results on any number of ranks) and the differences between two runs.

use super::wire::put_marker;
use super::*;

/// A simulation's owned state as records: per owned cell its global compact index and velocity,
/// per marker in an owned cell (by position) its global cell and state, in list order.
pub(super) fn local_records<const D: usize>(sim: &Simulation<D>) -> Vec<u8> {
    let (mesh, m) = (sim.mesh(), sim.markers());
    let v = sim.cell_velocities();
    let mut w = Wire::default();
    let cells: Vec<usize> = (0..mesh.num_cells())
        .filter(|&k| sim.owns_cell(k))
        .collect();
    w.put(cells.len() as f64);
    for &k in &cells {
        w.put(mesh.global_compact(unravel_compact(mesh, k)) as f64);
        w.put_all(v[k].iter());
    }
    for i in 0..m.len() {
        let k = mesh.compact(mesh.cell_of(&m.x[i]));
        if sim.owns_cell(k) {
            w.put(mesh.global_compact(unravel_compact(mesh, k)) as f64);
            put_marker(m, i, &m.x[i], &mut w);
        }
    }
    w.0
}

/// The state image from every rank's records: a text header line, then every cell's velocity
/// (global compact order) and every marker's state (by reference position X), little-endian
/// `f64`s.
pub(super) fn assemble_image<const D: usize>(
    sim: &Simulation<D>,
    global_n: [usize; D],
    parts: &[Vec<u8>],
) -> Vec<u8> {
    let total: usize = global_n.iter().product();
    let mut v = vec![0.0; total * D];
    let mut markers: Vec<(usize, usize, usize, Vec<f64>)> = Vec::new();
    let rl = record_values(D);
    for (rank, bytes) in parts.iter().enumerate() {
        let mut r = WireReader::new(bytes);
        let nc = r.get() as usize;
        for _ in 0..nc {
            let g = r.get() as usize;
            r.get_into(v[g * D..(g + 1) * D].iter_mut());
        }
        let mut i = 0;
        while !r.done() {
            let g = r.get() as usize;
            let rec: Vec<f64> = (0..rl).map(|_| r.get()).collect();
            markers.push((g, rank, i, rec));
            i += 1;
        }
    }
    // By reference position (a marker's label: unique, and the same in every run of the scene),
    // slowest axis first: the order of the list, which the runs share only where the results
    // are bitwise, does not enter the image.
    let label = |rec: &[f64]| -> [f64; D] { std::array::from_fn(|d| rec[D + D - 1 - d]) };
    markers.sort_by(|a, b| {
        let (la, lb) = (label(&a.3), label(&b.3));
        (0..D)
            .map(|d| la[d].total_cmp(&lb[d]))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then((a.0, a.1, a.2).cmp(&(b.0, b.1, b.2)))
    });
    let mut out = format!(
        "mpfv-state 1 dimension {D} cells {global_n:?} markers {} step {} time {:?}\n",
        markers.len(),
        sim.steps(),
        sim.time()
    )
    .into_bytes();
    let mut w = Wire::default();
    w.put_all(v.iter());
    for (_, _, _, rec) in &markers {
        w.put_all(rec.iter());
    }
    out.extend_from_slice(&w.0);
    out
}

/// The state image of a single-process run: the same bytes as
/// [`DistributedSimulation::state_image`] of the same run on any number of ranks when the
/// results are bitwise the same.
pub fn state_image<const D: usize>(sim: &Simulation<D>) -> Vec<u8> {
    assemble_image(sim, sim.mesh().n, &[local_records(sim)])
}

/// How two state images differ: `Ok(None)` when they are the same bytes, else the largest
/// difference of a value relative to the largest magnitude in its image (positions, velocities
/// and stresses alike); an error when they do not describe the same run (header: sizes, step,
/// time).
pub fn image_difference(a: &[u8], b: &[u8]) -> Result<Option<f64>, DistributedError> {
    fn split(image: &[u8]) -> Result<(&str, &[u8]), DistributedError> {
        let end = image
            .iter()
            .position(|&c| c == b'\n')
            .ok_or(DistributedError::NotAnImage("no header line"))?;
        let header = std::str::from_utf8(&image[..end])
            .map_err(|_| DistributedError::NotAnImage("the header is not text"))?;
        if !header.starts_with("mpfv-state ") {
            return Err(DistributedError::NotAnImage("no 'mpfv-state' header"));
        }
        if !(image.len() - end - 1).is_multiple_of(8) {
            return Err(DistributedError::NotAnImage("not whole 8-byte values"));
        }
        Ok((header, &image[end + 1..]))
    }
    let ((ha, va), (hb, vb)) = (split(a)?, split(b)?);
    if ha != hb {
        return Err(DistributedError::DifferentRuns(ha.into(), hb.into()));
    }
    if va == vb {
        return Ok(None);
    }
    let values = |v: &[u8]| -> Vec<f64> {
        v.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect()
    };
    let (xa, xb) = (values(va), values(vb));
    let scale = xa.iter().fold(0.0_f64, |m, x| m.max(x.abs())).max(1e-300);
    Ok(Some(
        xa.iter()
            .zip(&xb)
            .map(|(x, y)| if x == y { 0.0 } else { (x - y).abs() / scale })
            .fold(
                0.0,
                |m: f64, d| if d.is_nan() { f64::INFINITY } else { m.max(d) },
            ),
    ))
}

/// How two runs' diagnostics differ: the largest difference relative to the scale of its kind
/// over both histories (the energies share one scale, as do the masses; the momentum components
/// share the largest of their magnitudes and of the mass times the largest speed; Δt, the J
/// range and the largest speed are each their own), 0 when they are the same values; an error
/// when they are not the same rows (output steps and marker counts).
pub fn diagnostics_difference(
    a: &[Diagnostics],
    b: &[Diagnostics],
) -> Result<f64, DistributedError> {
    if a.len() != b.len() {
        return Err(DistributedError::RowCount(a.len(), b.len()));
    }
    for (x, y) in a.iter().zip(b) {
        if (x.step, x.markers) != (y.step, y.markers) {
            return Err(DistributedError::Rows(x.step, x.markers, y.step, y.markers));
        }
    }
    // (values, the smallest scale of their kind): momentum is measured against the total
    // mass times the largest speed (it is zero to rounding in a standing or manufactured motion).
    type Kind = fn(&Diagnostics) -> (Vec<f64>, f64);
    let kinds: [Kind; 7] = [
        |d| {
            (
                vec![d.kinetic_energy, d.strain_energy, d.potential_energy],
                0.0,
            )
        },
        |d| {
            (
                vec![d.marker_mass, d.mesh_mass, d.inflow_mass, d.outflow_mass],
                0.0,
            )
        },
        |d| {
            (
                d.momentum.clone(),
                d.marker_mass.max(d.mesh_mass) * d.max_speed,
            )
        },
        |d| (vec![d.dt], 0.0),
        |d| (vec![d.min_j, d.max_j], 0.0),
        |d| (vec![d.max_speed], 0.0),
        |d| (vec![d.time], 0.0),
    ];
    let mut worst = 0.0_f64;
    for kind in kinds {
        let (mut va, mut vb, mut scale) = (Vec::new(), Vec::new(), f64::MIN_POSITIVE);
        for (x, y) in a.iter().zip(b) {
            let ((p, sp), (q, sq)) = (kind(x), kind(y));
            scale = scale.max(sp).max(sq);
            va.extend(p);
            vb.extend(q);
        }
        scale = va.iter().chain(&vb).fold(scale, |m, x| m.max(x.abs()));
        for (p, q) in va.iter().zip(&vb) {
            if p.to_bits() != q.to_bits() {
                let d = (p - q).abs() / scale;
                worst = worst.max(if d.is_nan() { f64::INFINITY } else { d });
            }
        }
    }
    Ok(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The value counts the communication model uses are what the packers write, for every
    /// dimension, both integrators and every density handling.
    #[test]
    fn value_counts_match_the_packers() {
        fn check<const D: usize>() {
            for scheme in [
                r#"{}"#,
                r#"{"density": "nonconservative"}"#,
                r#"{"density": "mesh_density"}"#,
                r#"{"time_integrator": "verlet"}"#,
            ] {
                let j = format!(
                    r#"{{"dimension": {D}, "domain": {{"min": {min:?}, "max": {max:?}, "cells": {n:?}}},
                       "bodies": [{{"shape": {{"box": {{"min": {min:?}, "max": {max:?}}}}},
                                    "material": {{"E": 1e6, "nu": 0.3, "rho0": 1000.0}}}}],
                       "boundaries": {faces}, "scheme": {scheme}, "end_time": 0.01}}"#,
                    faces = serde_json::json!(["x", "y", "z"][..D]
                        .iter()
                        .flat_map(|a| [(format!("{a}_min"), "slip"), (format!("{a}_max"), "slip")])
                        .collect::<std::collections::BTreeMap<_, _>>()),
                    min = vec![0.0; D],
                    max = vec![1.0; D],
                    n = vec![4; D]
                );
                let scene = crate::Scene::from_json(&j).unwrap();
                let sim = Simulation::new(scene.validate::<D>(&crate::NoFields).unwrap());
                let mut w = Wire::default();
                sim.pack_cell(0, &mut |x| w.put(x));
                assert_eq!(
                    w.0.len(),
                    8 * cell_values(D, &sim.scene().scheme),
                    "{D}D {scheme}"
                );
                let mut w = Wire::default();
                put_marker(sim.markers(), 0, &sim.markers().x[0], &mut w);
                assert_eq!(w.0.len(), 8 * record_values(D), "{D}D");
            }
        }
        check::<1>();
        check::<2>();
        check::<3>();
    }
}
