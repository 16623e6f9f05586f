//! Markers → mesh transfer: IDW reproduces constants exactly and is second-order accurate at cell
//! centres for a symmetric marker lattice.
use mpfv_solver::markers::Markers;
use mpfv_solver::material::{Material, MaterialModel};
use mpfv_solver::mesh::{Mesh, Tensor, Vector};
use mpfv_solver::scene::{IdwWeight, TransferOptions, VolumeFraction};
use mpfv_solver::transfer::{markers_to_mesh, neighbour_blocks, CellSample, TransferContext};
use mpfv_solver::DensityHandling;
use nalgebra::Matrix3;

fn lattice(
    n: usize,
    ppc: usize,
    field: impl Fn(&Vector<2>) -> f64,
) -> (Mesh<2>, Markers<2>, Vec<Material>) {
    let h = 1.0 / n as f64;
    let mesh = Mesh::<2>::new([n, n], Vector::<2>::zeros(), Vector::<2>::from_element(h));
    let mat = Material::new(MaterialModel::NeoHookean, 1e6, 0.3, 1000.0).unwrap();
    let mut m = Markers::<2>::default();
    let s = h / ppc as f64;
    for i in 0..n * ppc {
        for j in 0..n * ppc {
            let x = Vector::<2>::new((i as f64 + 0.5) * s, (j as f64 + 0.5) * s);
            m.push(
                x,
                x,
                Matrix3::identity(),
                s * s,
                0,
                &mat,
                DensityHandling::Compressible,
            );
            let last = m.len() - 1;
            m.rho[last] = field(&x);
            m.sigma[last] = Tensor::<2>::from_element(field(&x));
        }
    }
    m.sort_by_cell(&mesh);
    (mesh, m, vec![mat])
}

fn transfer(
    mesh: &Mesh<2>,
    m: &Markers<2>,
    mats: &[Material],
    weight: IdwWeight,
) -> Vec<CellSample<2>> {
    let options = TransferOptions {
        weight,
        ..Default::default()
    };
    let blocks = neighbour_blocks(mesh, &options);
    let ctx = TransferContext {
        mesh,
        periodic: [true, true],
        options,
        volume_fraction: VolumeFraction::Volume,
        markers_per_cell: 2,
        blocks: &blocks,
    };
    let mut out = vec![CellSample::default(); mesh.num_cells()];
    markers_to_mesh(&ctx, m, mats, &mut out);
    out
}

#[test]
fn idw_of_constant_is_exact_and_volume_fraction_is_one() {
    let (mesh, m, mats) = lattice(8, 2, |_| 3.25);
    for w in [IdwWeight::Franke, IdwWeight::Shepard] {
        for s in transfer(&mesh, &m, &mats, w) {
            assert!((s.rho_bar - 3.25).abs() < 1e-13);
            assert!((s.sigma_bar[(0, 1)] - 3.25).abs() < 1e-13);
            assert!((s.phi - 1.0).abs() < 1e-13, "phi = {}", s.phi);
        }
    }
}

/// Symmetric lattice about each centre: the IDW error of a smooth periodic field at cell centres
/// falls as h² (observed order between 1.8 and 2.2 over three meshes).
#[test]
fn idw_of_symmetric_lattice_is_second_order_at_centres() {
    let tau = 2.0 * std::f64::consts::PI;
    let f = |x: &Vector<2>| (tau * x[0]).sin() * (tau * x[1]).cos() + 0.5 * (tau * x[1]).sin();
    for w in [IdwWeight::Franke, IdwWeight::Shepard] {
        let errs: Vec<f64> = [16usize, 32, 64]
            .iter()
            .map(|&n| {
                let (mesh, m, mats) = lattice(n, 2, f);
                let out = transfer(&mesh, &m, &mats, w);
                mesh.interior
                    .iter()
                    .zip(&out)
                    .map(|(&p, s)| (s.rho_bar - f(&mesh.centre_of(p))).abs())
                    .fold(0.0, f64::max)
            })
            .collect();
        for k in 0..2 {
            let order = (errs[k] / errs[k + 1]).log2();
            assert!(
                (1.8..2.2).contains(&order),
                "{w:?}: order {order:.3} from {:?}",
                errs
            );
        }
    }
}
