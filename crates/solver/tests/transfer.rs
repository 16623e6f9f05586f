//! Markers → mesh transfer: IDW reproduces constants exactly and is second-order accurate at cell
//! centres for a symmetric marker lattice; the linear fit (moving least squares) reproduces linear
//! fields exactly on any lattice and stays second order where the IDW average is first order.
use mpfv_solver::markers::Markers;
use mpfv_solver::material::{Material, MaterialModel};
use mpfv_solver::mesh::{Mesh, Tensor, Vector};
use mpfv_solver::scene::{IdwWeight, TransferFit, TransferOptions, VolumeFraction};
use mpfv_solver::transfer::{markers_to_mesh, neighbour_blocks, CellSample, TransferContext};
use mpfv_solver::DensityHandling;
use nalgebra::Matrix3;

fn lattice(
    n: usize,
    ppc: usize,
    field: impl Fn(&Vector<2>) -> f64,
) -> (Mesh<2>, Markers<2>, Vec<Material>) {
    shifted_lattice(n, ppc, [0.0, 0.0], 0.0, field)
}

/// The lattice shifted by `shift` marker spacings and each marker moved by up to `jitter`
/// spacings (a fixed pseudo-random pattern), inside the unit square.
fn shifted_lattice(
    n: usize,
    ppc: usize,
    shift: [f64; 2],
    jitter: f64,
    field: impl Fn(&Vector<2>) -> f64,
) -> (Mesh<2>, Markers<2>, Vec<Material>) {
    let h = 1.0 / n as f64;
    let mesh = Mesh::<2>::new([n, n], Vector::<2>::zeros(), Vector::<2>::from_element(h));
    let mat = Material::new(MaterialModel::NeoHookean, 1e6, 0.3, 1000.0).unwrap();
    let mut m = Markers::<2>::default();
    let s = h / ppc as f64;
    for i in 0..n * ppc {
        for j in 0..n * ppc {
            // A fixed hash of (i, j) in [-1, 1) per axis.
            let hash = |k: usize| {
                let z = (i * 7919 + j * 104_729 + k * 1_299_709) as u64;
                let z = z.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11;
                2.0 * (z as f64 / (1u64 << 53) as f64) - 1.0
            };
            let x = Vector::<2>::new(
                ((i as f64 + 0.5 + shift[0] + jitter * hash(0)) * s).rem_euclid(1.0),
                ((j as f64 + 0.5 + shift[1] + jitter * hash(1)) * s).rem_euclid(1.0),
            );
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
    transfer_with(mesh, m, mats, weight, TransferFit::Constant, true, true)
}

/// The transfer, gathering σ̄ or not (`stress`).
fn transfer_with(
    mesh: &Mesh<2>,
    m: &Markers<2>,
    mats: &[Material],
    weight: IdwWeight,
    fit: TransferFit,
    periodic: bool,
    stress: bool,
) -> Vec<CellSample<2>> {
    let options = TransferOptions {
        weight,
        fit,
        ..Default::default()
    };
    let blocks = neighbour_blocks(mesh, &options);
    let ctx = TransferContext {
        mesh,
        periodic: [periodic, periodic],
        options,
        volume_fraction: VolumeFraction::Volume,
        markers_per_cell: 2,
        blocks: &blocks,
        active: None,
        stress,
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
                mesh.interior_cells()
                    .zip(&out)
                    .map(|(p, s)| (s.rho_bar - f(&mesh.centre_of(p))).abs())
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

/// A linear field on a shifted, jittered lattice (markers not symmetric about any centre, and
/// one-sided at the non-periodic edges): the linear fit reproduces it to round-off in every cell,
/// the IDW average does not (its error there is of order h times the gradient).
#[test]
fn linear_fit_reproduces_linear_fields_on_any_lattice() {
    let f = |x: &Vector<2>| 2.0 + 0.7 * x[0] - 1.3 * x[1];
    let (mesh, m, mats) = shifted_lattice(12, 2, [0.3, -0.2], 0.35, f);
    let fit = transfer_with(
        &mesh,
        &m,
        &mats,
        IdwWeight::Franke,
        TransferFit::Linear,
        false,
        true,
    );
    let avg = transfer_with(
        &mesh,
        &m,
        &mats,
        IdwWeight::Franke,
        TransferFit::Constant,
        false,
        true,
    );
    let mut avg_worst: f64 = 0.0;
    for ((p, s), a) in mesh.interior_cells().zip(&fit).zip(&avg) {
        let exact = f(&mesh.centre_of(p));
        assert!(
            (s.rho_bar - exact).abs() < 1e-12 && (s.sigma_bar[(1, 0)] - exact).abs() < 1e-12,
            "cell {p}: fit {} against {exact}",
            s.rho_bar
        );
        avg_worst = avg_worst.max((a.rho_bar - exact).abs());
    }
    assert!(
        avg_worst > 1e-3,
        "the IDW average was exact too: {avg_worst:e}"
    );
}

/// Leaving σ̄ out of the gather (the step under the adjoint force) leaves every other field of
/// every cell as it was, bit for bit, for both fits, and σ̄ zero.
#[test]
fn gathering_without_stress_changes_only_stress() {
    let f = |x: &Vector<2>| 2.0 + 0.7 * x[0] - 1.3 * x[1];
    let (mesh, m, mats) = shifted_lattice(12, 2, [0.3, -0.2], 0.35, f);
    for fit in [TransferFit::Constant, TransferFit::Linear] {
        let with = transfer_with(&mesh, &m, &mats, IdwWeight::Franke, fit, false, true);
        let without = transfer_with(&mesh, &m, &mats, IdwWeight::Franke, fit, false, false);
        assert!(
            with.iter().any(|s| s.sigma_bar.norm() > 1.0),
            "{fit:?}: σ̄ gathered"
        );
        for (k, (a, b)) in with.iter().zip(&without).enumerate() {
            let bits =
                |s: &CellSample<2>| [s.phi, s.rho_bar, s.rho0_bar, s.c_bar].map(f64::to_bits);
            assert_eq!(
                bits(a),
                bits(b),
                "{fit:?}, cell {k}: a field other than σ̄ changed"
            );
            assert_eq!(a.near, b.near, "{fit:?}, cell {k}: near changed");
            assert_eq!(b.sigma_bar.norm(), 0.0, "{fit:?}, cell {k}: σ̄ left zero");
        }
    }
}

/// A smooth periodic field on a shifted, jittered lattice: the linear fit's error at cell centres
/// falls as h² (observed order 1.8–2.2), the IDW average's only as h (order below 1.3).
#[test]
fn linear_fit_is_second_order_where_idw_is_first() {
    let tau = 2.0 * std::f64::consts::PI;
    // Positive: a density the fit gives as not positive falls back to the average.
    let f =
        |x: &Vector<2>| 2.0 + (tau * x[0]).sin() * (tau * x[1]).cos() + 0.5 * (tau * x[1]).sin();
    let errors = |fit: TransferFit| -> Vec<f64> {
        [16usize, 32, 64]
            .iter()
            .map(|&n| {
                let (mesh, m, mats) = shifted_lattice(n, 2, [0.3, 0.15], 0.0, f);
                let out = transfer_with(&mesh, &m, &mats, IdwWeight::Franke, fit, true, true);
                mesh.interior_cells()
                    .zip(&out)
                    .map(|(p, s)| (s.rho_bar - f(&mesh.centre_of(p))).abs())
                    .fold(0.0, f64::max)
            })
            .collect()
    };
    let (lin, avg) = (errors(TransferFit::Linear), errors(TransferFit::Constant));
    for k in 0..2 {
        let order = (lin[k] / lin[k + 1]).log2();
        assert!(
            (1.8..2.2).contains(&order),
            "linear fit: order {order:.3} from {lin:?}"
        );
        let order = (avg[k] / avg[k + 1]).log2();
        assert!(order < 1.3, "IDW average: order {order:.3} from {avg:?}");
    }
}
