//! VTK output read back with vtkio's reader: every array is there, has the right length, and
//! holds exactly the values the simulation has (binary f64 round trip); the `.pvd` lists every
//! frame in time order and names files that exist.

use mpfv_solver::{AnySimulation, NoFields, Scene};
use mpfv_verify::vtk::VtkSeries;
use vtkio::model::{Attribute, DataSet, IOBuffer, Piece, Vtk};

const SCENE: &str = r#"{
  "dimension": 2,
  "domain": { "min": [0.0, 0.0], "max": [1.0, 0.5], "cells": [12, 6] },
  "boundaries": { "x_min": "no_slip", "x_max": "no_slip", "y_min": "no_slip", "y_max": "no_slip" },
  "bodies": [ { "shape": { "box": { "min": [0.25, 0.125], "max": [0.75, 0.375] } },
      "material": { "model": "neo_hookean", "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 },
      "velocity": [0.5, -0.25] } ],
  "body_force": { "gravity": [0.0, -9.81] },
  "end_time": 0.002
}"#;

fn arrays(attrs: &[Attribute]) -> Vec<(String, Vec<f64>)> {
    attrs
        .iter()
        .map(|a| match a {
            Attribute::DataArray(d) => match &d.data {
                IOBuffer::F64(v) => (d.name.clone(), v.clone()),
                other => panic!("{}: expected f64 data, got {other:?}", d.name),
            },
            Attribute::Field { name, .. } => panic!("unexpected field data {name}"),
        })
        .collect()
}

fn get<'a>(a: &'a [(String, Vec<f64>)], name: &str) -> &'a [f64] {
    &a.iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("array {name} missing"))
        .1
}

#[test]
fn frames_read_back_with_the_simulation_values() {
    let dir = std::env::temp_dir().join(format!("mpfv-vtk-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scene = Scene::from_json(SCENE).unwrap();
    let mut sim = AnySimulation::new(&scene, &NoFields).unwrap();
    let mut series = VtkSeries::new(&dir, "box").unwrap();
    series.write(&sim).unwrap();
    for t in [0.001, 0.002] {
        sim.advance_to(t, &mut |_| {}).unwrap();
        series.write(&sim).unwrap();
    }
    let AnySimulation::D2(s) = &sim else {
        unreachable!()
    };
    let fields = s.cell_fields();
    let markers = s.markers();

    // The last frame: cells.
    let cells = Vtk::import(dir.join("box_cells_00002.vti")).unwrap();
    let DataSet::ImageData {
        pieces, spacing, ..
    } = cells.data
    else {
        panic!("cells are not image data")
    };
    assert!((spacing[0] as f64 - 1.0 / 12.0).abs() < 1e-7);
    let Piece::Inline(piece) = &pieces[0] else {
        panic!("piece not inline")
    };
    let a = arrays(&piece.data.cell);
    let n = 12 * 6;
    assert_eq!(get(&a, "density"), fields.rho.as_slice());
    assert_eq!(get(&a, "volume_fraction"), fields.phi.as_slice());
    assert_eq!(get(&a, "velocity").len(), 3 * n);
    assert_eq!(get(&a, "stress").len(), 9 * n);
    assert_eq!(get(&a, "von_mises").len(), n);
    for k in 0..n {
        assert_eq!(get(&a, "velocity")[3 * k], fields.v[k][0]);
        assert_eq!(get(&a, "velocity")[3 * k + 1], fields.v[k][1]);
        assert_eq!(get(&a, "stress")[9 * k + 1], fields.sigma[k][(0, 1)]);
        let j = get(&a, "J")[k];
        assert!(j.is_nan() && fields.j[k].is_nan() || j == fields.j[k]);
    }
    // The body moved right and down: a solid cell has the body's velocity sign.
    let solid = get(&a, "solid");
    assert!(solid.contains(&1.0) && solid.contains(&0.0));

    // Markers.
    let m = Vtk::import(dir.join("box_markers_00002.vtp")).unwrap();
    let DataSet::PolyData { pieces, .. } = m.data else {
        panic!("markers are not poly data")
    };
    let Piece::Inline(piece) = &pieces[0] else {
        panic!("piece not inline")
    };
    let IOBuffer::F64(points) = &piece.points else {
        panic!("points not f64")
    };
    assert_eq!(points.len(), 3 * markers.len());
    let a = arrays(&piece.data.point);
    for i in [0, markers.len() / 2, markers.len() - 1] {
        assert_eq!(points[3 * i], markers.x[i][0]);
        assert_eq!(points[3 * i + 2], 0.0);
        assert_eq!(get(&a, "J")[i], markers.F[i].determinant());
        let d = markers.x[i] - markers.X[i];
        assert_eq!(get(&a, "displacement")[3 * i + 1], d[1]);
        assert!(d[0] > 0.0 && d[1] < 0.0, "marker {i} moved by {d:?}");
    }

    // Time series: three frames in order, files present.
    let (pc, pm) = series.pvd_paths();
    for pvd in [pc, pm] {
        let text = std::fs::read_to_string(&pvd).unwrap();
        let files: Vec<&str> = text
            .lines()
            .filter_map(|l| l.split("file=\"").nth(1))
            .map(|r| r.trim_end_matches("\"/>"))
            .collect();
        let times: Vec<f64> = text
            .lines()
            .filter_map(|l| l.split("timestep=\"").nth(1))
            .map(|r| r.split('"').next().unwrap().parse().unwrap())
            .collect();
        assert_eq!(files.len(), 3, "{text}");
        assert_eq!(times, vec![0.0, 0.001, 0.002]);
        for f in files {
            assert!(dir.join(f).is_file(), "{f} missing");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
