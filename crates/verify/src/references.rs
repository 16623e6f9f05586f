//! Reference values of functionals, computed for the exact geometry a case's scene uses (never
//! typed in): the cantilever's static tip deflection and first period from the FE reference of
//! mpfv-analytic, with Euler–Bernoulli and Timoshenko beside them; the wave speed of a 1D elastic
//! wave from the material.

use std::collections::BTreeMap;

use mpfv_analytic::cantilever::{Cantilever, Section};
use mpfv_analytic::compression::SelfWeightColumn;
use mpfv_analytic::fe::{convergence_study, convergence_study_at};
use mpfv_solver::scene::{BodyForceSpec, Shape};

use crate::case::{Case, FunctionalKind};

/// The clamp position of a cantilever case (`reference.params.clamp_x`, default 0).
fn clamp_x(case: &Case) -> f64 {
    case.reference
        .params
        .get("clamp_x")
        .and_then(|v| v.as_f64())
        .unwrap_or(0.0)
}

/// Reference value and a sentence on its source, by functional name.
pub fn functional_reference(case: &Case) -> BTreeMap<String, (f64, String)> {
    let mut out = match case.reference.name.as_str() {
        "elastic_wave_1d" => wave_speed_reference(case),
        "self_weight_column" => column_reference(case),
        "cantilever_self_weight" if !case.functionals.is_empty() => cantilever_reference(case),
        "free_free_bar" => free_free_reference(case),
        _ => BTreeMap::new(),
    };
    out.extend(dissipation_reference(case));
    out
}

/// A bar free at both ends in uniaxial strain (the first body, a box, between slip walls), in
/// its free-free mode `params.mode` (default 1): the exact period `2 L / (m c_p)` with
/// `c_p = sqrt(M / ρ0)` of the body's material at small strain, for the period functionals.
fn free_free_reference(case: &Case) -> BTreeMap<String, (f64, String)> {
    let mut out = BTreeMap::new();
    let mode = case
        .reference
        .params
        .get("mode")
        .and_then(|v| v.as_f64())
        .unwrap_or(1.0);
    let (Ok(m), Some(Shape::Box { min, max })) = (
        crate::fields::scene_material(&case.scene),
        case.scene.bodies.first().map(|b| &b.shape),
    ) else {
        return out;
    };
    let length = max[0] - min[0];
    let c = m.p_wave_speed();
    let period = 2.0 * length / (mode * c);
    for f in case
        .functionals
        .iter()
        .filter(|f| matches!(f.kind, FunctionalKind::Period | FunctionalKind::PeriodFit))
    {
        out.insert(
            f.name.clone(),
            (
                period,
                format!("exact free-free period 2L/(m c_p) = {period:.6e} s (L = {length} m, m = {mode}, c_p = {c:.6e} m/s, uniaxial strain)"),
            ),
        );
    }
    out
}

/// The dissipation functionals' exact values: the material laws are hyperelastic and the walls
/// and clamps do no work, so the exact motion keeps its energy and its amplitude (λ = 0, the
/// whole amplitude kept, no drift). Their gates measure the error absolutely (a reference of 0
/// has no relative error).
fn dissipation_reference(case: &Case) -> BTreeMap<String, (f64, String)> {
    const EXACT: &str = "exact: a hyperelastic body between walls that do no work keeps its energy";
    case.functionals
        .iter()
        .filter_map(|f| {
            let value = match f.kind {
                FunctionalKind::DecayFit | FunctionalKind::DecayPeaks => 0.0,
                FunctionalKind::AmplitudeKept => 1.0,
                FunctionalKind::EnergyDrift => 0.0,
                _ => return None,
            };
            Some((f.name.clone(), (value, format!("{EXACT} ({value})"))))
        })
        .collect()
}

/// The elastic wave's speed functionals: the linear P-wave speed of the scene's material.
fn wave_speed_reference(case: &Case) -> BTreeMap<String, (f64, String)> {
    let mut out = BTreeMap::new();
    if let Ok(m) = crate::fields::scene_material(&case.scene) {
        let c = m.p_wave_speed();
        for f in case
            .functionals
            .iter()
            .filter(|f| f.kind == FunctionalKind::WaveSpeed)
        {
            out.insert(
                f.name.clone(),
                (c, format!("linear P-wave speed sqrt(M/ρ0) = {c:.6e} m/s")),
            );
        }
    }
    out
}

/// The self-weight column of a column case's scene (none when its parameters do not make one).
fn column_of(case: &Case) -> Option<SelfWeightColumn> {
    let d = case.scene.dimension;
    let (p, scene) = (&case.reference.params, &case.scene);
    crate::fields::scene_material(scene)
        .and_then(|m| match d {
            1 => crate::fields::self_weight_column::<1>(p, scene, m),
            2 => crate::fields::self_weight_column::<2>(p, scene, m),
            _ => crate::fields::self_weight_column::<3>(p, scene, m),
        })
        .ok()
}

/// The column's final displacements along its axis: the exact top displacement.
fn column_reference(case: &Case) -> BTreeMap<String, (f64, String)> {
    let mut out = BTreeMap::new();
    // The exact top displacement of the column, for final displacements along its axis.
    if let Some(c) = column_of(case) {
        for f in case
            .functionals
            .iter()
            .filter(|f| f.kind == FunctionalKind::FinalDisplacement && f.component == c.axis)
        {
            let u = c.top_displacement();
            out.insert(
                f.name.clone(),
                (
                    u,
                    format!(
                        "exact static top displacement {u:.6e} m (uniaxial strain under self-weight, finite strain)"
                    ),
                ),
            );
        }
    }
    out
}

/// A cantilever case's beam (the first body, a box from the clamp), its gravity along −y and its
/// frame: the clamp's x and the mid-plane's y.
fn cantilever_beam(case: &Case) -> Option<(Cantilever, f64, [f64; 2])> {
    let scene = &case.scene;
    let clamp_x = clamp_x(case);
    let Shape::Box { min, max } = &scene.bodies[0].shape else {
        return None;
    };
    if min.len() < 2 {
        return None;
    }
    let (length, height) = (max[0] - clamp_x, max[1] - min[1]);
    let g = match &scene.body_force {
        Some(BodyForceSpec::Gravity(g)) if g.len() >= 2 => -g[1],
        _ => return None,
    };
    let m = &scene.bodies[0].material;
    let beam = Cantilever {
        length,
        height,
        width: 1.0,
        youngs_modulus: m.youngs_modulus,
        poisson_ratio: m.nu,
        rho0: m.rho0,
        section: if scene.dimension == 2 {
            Section::PlaneStrain
        } else {
            Section::ThreeD
        },
    };
    Some((beam, g, [clamp_x, 0.5 * (min[1] + max[1])]))
}

/// The cantilever's functionals: the FE reference (Euler–Bernoulli and Timoshenko beside it),
/// or the beam theories when the FE solve fails.
fn cantilever_reference(case: &Case) -> BTreeMap<String, (f64, String)> {
    let mut out = BTreeMap::new();
    let Some((beam, g, _)) = cantilever_beam(case) else {
        return out;
    };
    let eb = beam.self_weight_tip_deflection(g);
    let timo = beam.timoshenko_self_weight(g);
    let f_eb = beam.natural_frequency(1);
    let fe = convergence_study(&beam, 2, 0.0, g, true).ok();
    for f in &case.functionals {
        let value = match (f.kind, &fe) {
            (FunctionalKind::MeanDisplacement | FunctionalKind::CentreFit | FunctionalKind::FinalDisplacement, Some(s)) => (
                -s.extrapolated_tip,
                format!(
                    "FE (Q9 plane strain, Richardson over 3 meshes, order {:.2}) tip deflection {:.5e} m; Euler-Bernoulli {:.5e} m, Timoshenko {:.5e} m",
                    s.order, s.extrapolated_tip, eb, timo
                ),
            ),
            (FunctionalKind::Period | FunctionalKind::PeriodFit, Some(s)) => {
                let f_fe = s.extrapolated_frequency.unwrap_or(f64::NAN);
                (1.0 / f_fe, format!("FE first period {:.5e} s; Euler-Bernoulli {:.5e} s", 1.0 / f_fe, 1.0 / f_eb))
            }
            (FunctionalKind::MeanDisplacement | FunctionalKind::CentreFit | FunctionalKind::FinalDisplacement, None) => {
                (-timo, "Timoshenko (FE failed)".into())
            }
            (FunctionalKind::Period | FunctionalKind::PeriodFit, None) => {
                (1.0 / f_eb, "Euler-Bernoulli (FE failed)".into())
            }
            (FunctionalKind::WaveSpeed, _) => continue,
            // Exact for any elastic body ([`dissipation_reference`]).
            (
                FunctionalKind::DecayFit
                | FunctionalKind::DecayPeaks
                | FunctionalKind::AmplitudeKept
                | FunctionalKind::EnergyDrift,
                _,
            ) => continue,
        };
        out.insert(f.name.clone(), value);
    }
    out
}

/// For a cantilever case: the Euler–Bernoulli self-weight deflection shape
/// `w(ξ) = ξ²(6 − 4ξ + ξ²)/3` (ξ from the clamp), scaled so that its tip is `scale` times the FE
/// static tip deflection (from `refs`, [`functional_reference`]), as (x, y) points along the beam
/// axis; empty for other cases.
pub fn deflection_curve(
    case: &Case,
    refs: &BTreeMap<String, (f64, String)>,
    scale: f64,
) -> Vec<[f64; 2]> {
    let Some(tip) = case
        .functionals
        .iter()
        .find(|f| f.kind == FunctionalKind::MeanDisplacement)
        .and_then(|f| refs.get(&f.name))
        .map(|r| r.0)
    else {
        return Vec::new();
    };
    let clamp_x = clamp_x(case);
    let Shape::Box { min, max } = &case.scene.bodies[0].shape else {
        return Vec::new();
    };
    if min.len() < 2 {
        return Vec::new();
    }
    let (length, axis_y) = (max[0] - clamp_x, 0.5 * (min[1] + max[1]));
    (0..=100)
        .map(|k| {
            let xi = k as f64 / 100.0;
            let w = xi * xi * (6.0 - 4.0 * xi + xi * xi) / 3.0;
            [clamp_x + xi * length, axis_y + scale * tip * w]
        })
        .collect()
}

/// The reference of each displacement functional at the reference position its probe actually
/// reads (`positions`: functional name → the probed material point's reference position, from
/// [`crate::solver::Solver::probe_position`]), where the reference is a field: the cantilever's FE
/// displacement (2D; its static functionals) and the self-weight column's exact displacement
/// along its axis. The probe is the marker nearest the nominal point, a quarter cell or so off
/// it (at the cantilever's tip, h/4 inside the end: 0.33% less deflection at 10 cells across);
/// measured against the nominal point's value, that offset would be counted as the scheme's
/// error.
pub fn probe_references(
    case: &Case,
    positions: &BTreeMap<String, [f64; 3]>,
) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    let static_kind = |k: FunctionalKind| {
        matches!(
            k,
            FunctionalKind::MeanDisplacement
                | FunctionalKind::CentreFit
                | FunctionalKind::FinalDisplacement
        )
    };
    match case.reference.name.as_str() {
        "cantilever_self_weight" if case.scene.dimension == 2 => {
            let Some((beam, g, [x0, y0])) = cantilever_beam(case) else {
                return out;
            };
            let probed: Vec<(&str, [f64; 2])> = case
                .functionals
                .iter()
                .filter(|f| static_kind(f.kind) && f.component == 1)
                .filter_map(|f| {
                    let p = positions.get(&f.name)?;
                    p.iter()
                        .all(|x| x.is_finite())
                        .then_some((f.name.as_str(), [p[0] - x0, p[1] - y0]))
                })
                .collect();
            if probed.is_empty() {
                return out;
            }
            let points: Vec<[f64; 2]> = probed.iter().map(|p| p.1).collect();
            if let Ok(study) = convergence_study_at(&beam, 2, 0.0, g, &points) {
                for ((name, _), s) in probed.iter().zip(study) {
                    out.insert(name.to_string(), -s.extrapolated);
                }
            }
        }
        "self_weight_column" => {
            let Some(c) = column_of(case) else {
                return out;
            };
            for f in case
                .functionals
                .iter()
                .filter(|f| f.kind == FunctionalKind::FinalDisplacement && f.component == c.axis)
            {
                if let Some(p) = positions.get(&f.name).filter(|p| p[c.axis].is_finite()) {
                    let x = p[c.axis];
                    out.insert(f.name.clone(), c.position(x) - x);
                }
            }
        }
        _ => {}
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(file: &str) -> Case {
        let path = format!("{}/../../verification/{file}", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).expect("case file");
        crate::load_case(file, &text).expect("case")
    }

    /// The cantilever's tip probe reads the marker a quarter cell inside the end: its reference is
    /// FE's displacement there, which is the nominal tip's less the tip slope times the offset
    /// (`q L³/(6 E'I)`, Euler–Bernoulli's, within 3%); at the nominal point it is the case's.
    #[test]
    fn cantilever_probe_reference_is_fe_at_the_probed_point() {
        let c = case("cantilever_2d_bspline_static.json");
        let nominal = functional_reference(&c)["tip_static"].0;
        let s = 0.0025;
        let at = |p: [f64; 3]| {
            let positions = [("tip_static".to_string(), p)].into_iter().collect();
            probe_references(&c, &positions)["tip_static"]
        };
        assert!((at([1.0, 0.0, 0.0]) / nominal - 1.0).abs() < 1e-6);
        let off = at([1.0 - s, -s, 0.0]);
        let (beam, g, _) = cantilever_beam(&c).unwrap();
        let slope =
            beam.self_weight_load(g) * beam.length.powi(3) / (6.0 * beam.bending_stiffness());
        let drop = (nominal - off) / s;
        assert!(off > nominal, "{off} {nominal}");
        assert!((drop / -slope - 1.0).abs() < 0.03, "{drop} vs {slope}");
    }

    /// The column's probe reference is the exact displacement of the probed material point:
    /// at the top the case's, below it smaller by the stretch integrated over the offset.
    #[test]
    fn column_probe_reference_is_the_exact_displacement_there() {
        let c = case("column_1d.json");
        let name = c.functionals[0].name.clone();
        let top = functional_reference(&c)[&name].0;
        let col = column_of(&c).unwrap();
        let x_top = col.base + col.height;
        let at = |x: f64| {
            let mut p = [0.0; 3];
            p[col.axis] = x;
            probe_references(&c, &[(name.clone(), p)].into_iter().collect())[&name]
        };
        assert!((at(x_top) - top).abs() <= 1e-15 * top.abs());
        let below = at(x_top - 0.01 * col.height);
        assert!(
            below.abs() < top.abs() && below.abs() > 0.9 * top.abs(),
            "{below} {top}"
        );
    }
}
