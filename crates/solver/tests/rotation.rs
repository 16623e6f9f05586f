//! A rigidly rotating 2D disc, v = ω(−y, x): the marker kinematics (central ∇v at centres,
//! multilinear interpolation, F update, ρ = ρ0/J) keep ρ = ρ0 to round-off with the Cayley update
//! and drift with the explicit Euler update.
//!
//! The velocity field is held rigid here: a free elastic disc spinning under the full scheme is
//! not stress-free (it needs centripetal tension and expands slightly), so only a prescribed rigid
//! motion isolates the property of the F update.
use mpfv_solver::boundary::PeriodicGhosts;
use mpfv_solver::extension::ExtensionScratch;
use mpfv_solver::marker_update::{update_markers, velocity_gradient, MarkerUpdateInput};
use mpfv_solver::markers::Markers;
use mpfv_solver::material::{Material, MaterialModel};
use mpfv_solver::mesh::{Mesh, Tensor, Vector};
use mpfv_solver::scene::{DensityHandling, FUpdate, MarkerAdvection};
use nalgebra::Matrix3;

fn spin(f_update: FUpdate) -> (f64, f64) {
    let n = 40;
    let h = 2.0 / n as f64;
    let mesh = Mesh::<2>::new(
        [n, n],
        Vector::<2>::from_element(-1.0),
        Vector::<2>::from_element(h),
    );
    let omega = 2.0;
    let v: Vec<Vector<2>> = (0..mesh.len_pad)
        .map(|p| {
            let x = mesh.centre_of(p);
            Vector::<2>::new(-omega * x[1], omega * x[0])
        })
        .collect();
    let mut grad = vec![Tensor::<2>::zeros(); mesh.len_pad];
    let status = vec![mpfv_solver::extension::CellStatus::Solid; mesh.len_pad];
    let mut is_ghost = vec![true; mesh.len_pad];
    for p in mesh.interior_cells() {
        is_ghost[p] = false;
    }
    velocity_gradient(
        &mesh,
        &v,
        &status,
        &is_ghost,
        &PeriodicGhosts::default(),
        &mut grad,
        &mut ExtensionScratch::default(),
    );
    let mat = Material::new(MaterialModel::NeoHookean, 1e6, 0.3, 1000.0).unwrap();
    let mut m = Markers::<2>::default();
    let s = h / 2.0;
    for i in 0..(2 * n) {
        for j in 0..(2 * n) {
            let x = Vector::<2>::new(-1.0 + (i as f64 + 0.5) * s, -1.0 + (j as f64 + 0.5) * s);
            if x.norm() < 0.5 {
                m.push(
                    x,
                    x,
                    Matrix3::identity(),
                    s * s,
                    0,
                    &mat,
                    DensityHandling::Compressible,
                );
            }
        }
    }
    let mats = [mat];
    // CFL 0.3 on the fastest marker (r = 0.5, |v| = ω r).
    let dt = 0.3 * h / (omega * 0.5);
    // Two full turns.
    let steps = (2.0 * 2.0 * std::f64::consts::PI / omega / dt).round() as u64;
    for k in 0..steps {
        let input = MarkerUpdateInput {
            mesh: &mesh,
            v: &v,
            grad_v: &grad,
            marker_kernel: mpfv_solver::scene::MarkerKernel::CellCentral,
            stencils: None,
            materials: &mats,
            regions: &[],
            dt,
            f_update,
            advection: MarkerAdvection::Midpoint,
            midpoint_path: false,
            rigid_regions: false,
            marker_density: DensityHandling::Compressible.traits().marker_density,
            step: k,
            time: k as f64 * dt,
            owned: None,
        };
        update_markers(&input, &mut m).unwrap();
    }
    let dev = m
        .rho
        .iter()
        .map(|r| (r / 1000.0 - 1.0).abs())
        .fold(0.0, f64::max);
    let j_dev =
        m.F.iter()
            .map(|f| (f.determinant() - 1.0).abs())
            .fold(0.0, f64::max);
    (dev, j_dev)
}

#[test]
fn rotating_disc_keeps_density_with_cayley_and_drifts_with_euler() {
    let (cayley_rho, cayley_j) = spin(FUpdate::Cayley);
    let (euler_rho, _) = spin(FUpdate::ExplicitEuler);
    assert!(
        cayley_rho < 1e-11 && cayley_j < 1e-11,
        "Cayley: |ρ/ρ0 − 1| = {cayley_rho:.3e}, |J − 1| = {cayley_j:.3e}"
    );
    // Euler: det grows by (1 + ω²Δt²) per step: (1 + 0.06²)^419 − 1 ≈ 3.5 over two turns.
    assert!(
        euler_rho > 1e-3,
        "Euler drift {euler_rho:.3e} should be visible"
    );
}
