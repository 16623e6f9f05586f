//! VTK output for ParaView: cell fields as XML image data (`.vti`), markers as XML poly data
//! (`.vtp`), and one `.pvd` time series for each (written with `vtkio`, read back in the tests).
//!
//! Cell fields: `density` (kg/m³), `velocity` (m/s), `stress` (Pa, the D×D block the mesh
//! carries, embedded in 3×3), `von_mises` (Pa, of that block: in 2D plane strain the
//! out-of-plane σ_zz is not on the mesh and is not included), `volume_fraction`, `J`
//! (ρ̄0/ρ̄ of the IDW averages; NaN where no marker is near), `solid` (1 where φ ≥ the void
//! fraction). Marker fields: `J`, `stress` (Pa, full 3×3 Cauchy stress from the marker's F),
//! `von_mises` (Pa, of the full stress), `displacement` (m, x − X). In 1D and 2D the markers sit
//! in the z = 0 plane (and y = 0 line) and the cells are one cell thick in the missing axes.

use crate::error::At;
use crate::Error;
use std::path::{Path, PathBuf};

use mpfv_solver::markers::embed;
use mpfv_solver::{AnySimulation, Simulation};
use nalgebra::Matrix3;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataSet, Extent, IOBuffer, ImageDataPiece, Piece,
    PolyDataPiece, Version, VertexNumbers, Vtk,
};

use crate::files::write_atomic;

/// Von Mises stress of a 3×3 Cauchy stress.
pub fn von_mises(s: &Matrix3<f64>) -> f64 {
    let dev = s - Matrix3::identity() * (s.trace() / 3.0);
    (1.5 * dev.component_mul(&dev).sum()).sqrt()
}

fn pad3<const D: usize>(v: &nalgebra::SVector<f64, D>) -> [f64; 3] {
    let mut out = [0.0; 3];
    for d in 0..D {
        out[d] = v[d];
    }
    out
}

fn tensor9(m: &Matrix3<f64>, out: &mut Vec<f64>) {
    for i in 0..3 {
        for j in 0..3 {
            out.push(m[(i, j)]);
        }
    }
}

fn vtk_file(title: String, data: DataSet) -> Vtk {
    Vtk {
        version: Version::new_xml(1, 0),
        title,
        byte_order: ByteOrder::LittleEndian,
        data,
        file_path: None,
    }
}

/// The cell fields of `sim` as VTK image data.
pub fn cells_dataset<const D: usize>(sim: &Simulation<D>) -> DataSet {
    let f = sim.cell_fields();
    let mesh = sim.mesh();
    let n = f.x.len();
    let mut velocity = Vec::with_capacity(3 * n);
    let mut stress = Vec::with_capacity(9 * n);
    let mut vm = Vec::with_capacity(n);
    for k in 0..n {
        velocity.extend_from_slice(&pad3(&f.v[k]));
        let s = embed(&f.sigma[k]);
        tensor9(&s, &mut stress);
        vm.push(von_mises(&s));
    }
    let mut cells = [1i32; 3];
    let mut origin = [0f32; 3];
    let mut spacing = [1f32; 3];
    for d in 0..D {
        cells[d] = mesh.n[d] as i32;
        origin[d] = mesh.origin[d] as f32;
        spacing[d] = mesh.h[d] as f32;
    }
    // Points span the cell corners. A missing axis is one cell thick (spacing h of the first
    // axis): readers, vtkio's among them, count cells as the product of the extents' widths.
    for d in D..3 {
        spacing[d] = mesh.h[0] as f32;
    }
    let extent = Extent::Ranges(std::array::from_fn(|d| 0..=cells[d]));
    let data = Attributes {
        point: vec![],
        cell: vec![
            Attribute::scalars("density", 1).with_data(f.rho.clone()),
            Attribute::vectors("velocity").with_data(velocity),
            Attribute::tensors("stress").with_data(stress),
            Attribute::scalars("von_mises", 1).with_data(vm),
            Attribute::scalars("volume_fraction", 1).with_data(f.phi.clone()),
            Attribute::scalars("J", 1).with_data(f.j.clone()),
            Attribute::scalars("solid", 1).with_data(
                f.solid
                    .iter()
                    .map(|&s| if s { 1.0 } else { 0.0 })
                    .collect::<Vec<f64>>(),
            ),
        ],
    };
    DataSet::ImageData {
        extent: extent.clone(),
        origin,
        spacing,
        meta: None,
        pieces: vec![Piece::Inline(Box::new(ImageDataPiece { extent, data }))],
    }
}

/// The markers of `sim` as VTK poly data (one vertex per marker).
#[allow(non_snake_case)]
pub fn markers_dataset<const D: usize>(sim: &Simulation<D>) -> DataSet {
    let m = sim.markers();
    let n = m.len();
    let mut points = Vec::with_capacity(3 * n);
    let mut j = Vec::with_capacity(n);
    let mut stress = Vec::with_capacity(9 * n);
    let mut vm = Vec::with_capacity(n);
    let mut disp = Vec::with_capacity(3 * n);
    for i in 0..n {
        points.extend_from_slice(&pad3(&m.x[i]));
        let F = m.F[i];
        j.push(F.determinant());
        let s = sim.materials()[m.material[i] as usize].cauchy_stress(&F);
        tensor9(&s, &mut stress);
        vm.push(von_mises(&s));
        disp.extend_from_slice(&pad3(&(m.x[i] - m.X[i])));
    }
    let mut vertices = Vec::with_capacity(2 * n);
    for i in 0..n as u32 {
        vertices.extend_from_slice(&[1, i]);
    }
    DataSet::inline(PolyDataPiece {
        points: IOBuffer::F64(points),
        verts: Some(VertexNumbers::Legacy {
            num_cells: n as u32,
            vertices,
        }),
        lines: None,
        polys: None,
        strips: None,
        data: Attributes {
            point: vec![
                Attribute::scalars("J", 1).with_data(j),
                Attribute::tensors("stress").with_data(stress),
                Attribute::scalars("von_mises", 1).with_data(vm),
                Attribute::vectors("displacement").with_data(disp),
            ],
            cell: vec![],
        },
    })
}

/// A VTK time series in one folder: `<name>_cells_NNNNN.vti`, `<name>_markers_NNNNN.vtp`,
/// `<name>_cells.pvd`, `<name>_markers.pvd` (the `.pvd` files are rewritten, atomically, after
/// every frame, so an interrupted run leaves a readable series of the frames it wrote).
pub struct VtkSeries {
    dir: PathBuf,
    name: String,
    frames: Vec<(f64, String, String)>,
}

impl VtkSeries {
    /// A series in `dir` (created if missing).
    pub fn new(dir: &Path, name: &str) -> Result<Self, Error> {
        std::fs::create_dir_all(dir).at(dir)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            name: name.to_string(),
            frames: Vec::new(),
        })
    }

    /// The `.pvd` files of the series (cells, markers).
    pub fn pvd_paths(&self) -> (PathBuf, PathBuf) {
        (
            self.dir.join(format!("{}_cells.pvd", self.name)),
            self.dir.join(format!("{}_markers.pvd", self.name)),
        )
    }

    /// Writes the current state of `sim` as the next frame.
    pub fn write(&mut self, sim: &AnySimulation) -> Result<(), Error> {
        let k = self.frames.len();
        let cells = format!("{}_cells_{k:05}.vti", self.name);
        let markers = format!("{}_markers_{k:05}.vtp", self.name);
        let (dc, dm) = mpfv_solver::with_sim!(sim, s => (cells_dataset(s), markers_dataset(s)));
        let time = sim.time();
        for (file, data) in [(&cells, dc), (&markers, dm)] {
            let path = self.dir.join(file);
            crate::files::write_via_temp(&path, |tmp| {
                vtk_file(format!("mpfv t = {time:e} s"), data)
                    .export(tmp)
                    .map_err(|e| std::io::Error::other(e.to_string()))
            })
            .at(&path)?;
        }
        self.frames.push((time, cells, markers));
        let (pc, pm) = self.pvd_paths();
        write_atomic(&pc, self.pvd(|f| &f.1).as_bytes()).at(&pc)?;
        write_atomic(&pm, self.pvd(|f| &f.2).as_bytes()).at(&pm)?;
        Ok(())
    }

    fn pvd(&self, file: impl Fn(&(f64, String, String)) -> &String) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for f in &self.frames {
            s.push_str(&format!(
                "    <DataSet timestep=\"{:e}\" part=\"0\" file=\"{}\"/>\n",
                f.0,
                file(f)
            ));
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn von_mises_of_uniaxial_and_hydrostatic_stress() {
        let uni = Matrix3::new(2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        assert!((von_mises(&uni) - 2.0).abs() < 1e-14);
        assert!(von_mises(&(Matrix3::identity() * 5.0)).abs() < 1e-14);
        // Pure shear τ: √3 τ.
        let shear = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        assert!((von_mises(&shear) - 3f64.sqrt()).abs() < 1e-14);
    }
}
