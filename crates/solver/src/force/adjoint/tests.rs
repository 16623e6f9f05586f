//! The adjoint force against the hand-written divergence, its identity with the kernels' transpose
//! and its wall clamp.

use super::*;
use crate::active::ActiveCells;
use crate::boundary::{mirror_velocity, GhostMap};
use crate::extension::{classify_band, CellStatus};
use crate::marker_update::{interpolate, kernel_stencil, kernel_velocity, velocity_gradient};
use crate::material::{Material, MaterialModel};
use crate::scene::DensityHandling;
use crate::scene::Face;
use nalgebra::Matrix3;

/// A small deterministic pseudo-random sequence in [−1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// The defining identity: for any velocity field and any marker stresses,
/// `Σ_c f_c · v_c = −Σ_p V_p σ_p : L_p(v)` with `L_p` exactly as the markers get it
/// (gradient, surface one-sided, band extension, ghosts, multilinear interpolation). A body
/// touching a no-slip wall and a periodic pair of faces, markers jittered, status from a
/// threshold so that the body has Solid, Extend and Void cells around it. With `across`,
/// the body lies across the periodic faces instead of between them (its band continues
/// through them).
///
/// With `wall`, a fixed-velocity region (v = 0) over the body's first two cell columns with
/// `region_boundary: wall`: its cells image the free side, its markers are rigid, and the
/// identity holds over the free cells.
fn check_identity<const D: usize>(
    faces: [[Face<D>; 2]; D],
    wall: bool,
    gradient: MarkerKernel,
    across: bool,
) {
    let n = [9usize; D];
    let mesh = Mesh::<D>::new(n, Vector::<D>::zeros(), Vector::<D>::from_element(0.1));
    let mat = Material::new(MaterialModel::NeoHookean, 1e6, 0.3, 1000.0).unwrap();
    let mut rng = Lcg(7);
    let mut markers = Markers::<D>::default();
    // A body over cells [0, 5) on axis 0 (touching the x_min face) and [2, 6) on the others,
    // two markers per cell per axis, jittered by up to 20% of their spacing.
    let per = 2usize;
    let mut count = [0usize; D];
    for d in 0..D {
        count[d] = per * if d == 0 { 5 } else { 4 };
    }
    let total: usize = count.iter().product();
    for k in 0..total {
        let mut rem = k;
        let mut x = Vector::<D>::zeros();
        for d in 0..D {
            let i = rem % count[d];
            rem /= count[d];
            let periodic = matches!(faces[d][0], Face::Periodic);
            let start = match d {
                0 => 0.0,
                _ if across && periodic => 0.65,
                _ => 0.2,
            };
            x[d] = start + (i as f64 + 0.5 + 0.2 * rng.next()) * 0.1 / per as f64;
            if x[d] >= 0.9 {
                x[d] -= 0.9;
            }
        }
        markers.push(
            x,
            x,
            Matrix3::identity(),
            (0.1f64 / per as f64).powi(D as i32),
            0,
            &mat,
            DensityHandling::Compressible,
        );
    }
    for p in 0..markers.len() {
        markers.F[p] = Matrix3::from_fn(|i, j| f64::from(u8::from(i == j)) + 0.05 * rng.next());
        let a = Tensor::<D>::from_fn(|_, _| rng.next());
        markers.sigma[p] = (a + a.transpose()) * 1e3;
    }
    markers.sort_by_cell(&mesh);
    // Status: cells holding markers are Solid or Occupied (alternating, to exercise thin
    // cells), then the band.
    let mut status = vec![CellStatus::Void; mesh.len_pad];
    let mut is_ghost = vec![true; mesh.len_pad];
    for (k, p) in mesh.interior_cells().enumerate() {
        is_ghost[p] = false;
        if markers.cell_start[k + 1] > markers.cell_start[k] {
            status[p] = if k % 7 == 3 {
                CellStatus::Occupied
            } else {
                CellStatus::Solid
            };
        }
    }
    let ghosts = GhostMap::new(&mesh, &faces);
    ghosts.fill(
        &mesh,
        &faces,
        &mut status,
        |_, _, _| CellStatus::Void,
        |_, _| CellStatus::Void,
    );
    let periodic = ghosts.periodic(&faces);
    let mut scratch = Vec::new();
    classify_band(
        &mesh,
        &ActiveCells::default(),
        &periodic,
        crate::extension::BAND_LAYERS,
        &mut status,
        &mut scratch,
    );
    assert!(status.contains(&CellStatus::Extend) && status.contains(&CellStatus::Solid));

    let mut v = vec![Vector::<D>::zeros(); mesh.len_pad];
    for p in mesh.interior_cells() {
        v[p] = Vector::<D>::from_fn(|_, _| rng.next());
    }
    let mut lo = Vector::<D>::from_element(-1.0);
    lo[0] = -0.05;
    let mut hi = Vector::<D>::from_element(2.0);
    hi[0] = 0.2;
    let regions = if wall {
        vec![(ValidShape::Box { min: lo, max: hi }, Vector::<D>::zeros())]
    } else {
        Vec::new()
    };
    let cells = RegionCells::new(&mesh, &regions, true);
    assert_eq!(cells.mirrors.is_empty(), !wall);
    let in_region = |x: &Vector<D>| regions.iter().any(|(sh, _)| sh.contains(x));
    // The forward map: the step's velocity as the markers see it, then the stress power.
    let forward = |v: &mut Vec<Vector<D>>| -> f64 {
        for (p, vr) in &cells.cells {
            v[*p] = *vr;
        }
        cells.mirror_velocity(v, |q| status[q] == CellStatus::Solid);
        let mut set = crate::extension::ExtensionScratch::default();
        if gradient != MarkerKernel::CellCentral {
            // The markers read the band too: extend as the step does, fill the ghosts,
            // extrapolate next to the solid and fill the ghosts of that.
            crate::extension::extend_velocity(&mesh, &periodic, &status, v, &mut set);
            ghosts.fill(&mesh, &faces, v, mirror_velocity, |_, _| unreachable!());
            let mut out = Vec::new();
            crate::extension::extrapolate_band(&mesh, &status, &is_ghost, v, &mut out);
            *v = out;
        }
        ghosts.fill(&mesh, &faces, v, mirror_velocity, |_, _| unreachable!());
        let mut grad = vec![Tensor::<D>::zeros(); mesh.len_pad];
        velocity_gradient(&mesh, v, &status, &is_ghost, &periodic, &mut grad, &mut set);
        (0..markers.len())
            .map(|p| {
                if in_region(&markers.x[p]) {
                    return 0.0;
                }
                let l = match gradient {
                    MarkerKernel::CellCentral => interpolate(&mesh, &grad, &markers.x[p]),
                    k => kernel_velocity(k, &mesh, v, &markers.x[p]).1,
                };
                let vp = markers.F[p].determinant() * markers.V0[p];
                vp * markers.sigma[p].component_mul(&l).sum()
            })
            .sum()
    };
    let v_free = v.clone();
    let power = forward(&mut v);

    let mut f = vec![Vector::<D>::zeros(); mesh.len_pad];
    let mut s = AdjointScratch::default();
    let inputs = MarkerInputs {
        kernel: gradient,
        mesh: &mesh,
        markers: &markers,
        status: &status,
        is_ghost: &is_ghost,
        ghosts: &ghosts,
        periodic: &periodic,
        faces: &faces,
        walls: wall.then_some(RegionWalls {
            shapes: &regions,
            cells: &cells,
        }),
    };
    adjoint_force(&inputs, &mut s, &mut f);
    if gradient != MarkerKernel::CellCentral {
        scatter_is_the_gather(&mesh, &markers, gradient, &in_region);
    }
    let fixed: Vec<usize> = cells.cells.iter().map(|c| c.0).collect();
    let work: f64 = mesh
        .interior_cells()
        .filter(|p| !fixed.contains(p))
        .map(|p| f[p].dot(&v[p]))
        .sum();
    for p in 0..mesh.len_pad {
        if is_ghost[p] {
            assert_eq!(f[p], Vector::<D>::zeros(), "ghost {p} kept a force");
        }
    }
    assert!(power.abs() > 1.0, "vacuous test: power {power}");
    if (work + power).abs() >= 1e-12 * power.abs() {
        // Name the cells whose force is not −∂P/∂v (P is linear in v: a unit step is exact).
        for p in mesh.interior_cells().filter(|p| !fixed.contains(p)) {
            for i in 0..D {
                let mut vp = v_free.clone();
                vp[p][i] += 1.0;
                let g = forward(&mut vp) - power;
                if (g + f[p][i]).abs() > 1e-9 * power.abs() {
                    eprintln!(
                        "cell {:?} status {:?} component {i}: f {:.6e}, −∂P/∂v {:.6e}",
                        mesh.unravel(p),
                        status[p],
                        f[p][i],
                        -g
                    );
                }
            }
        }
    }
    assert!(
        (work + power).abs() < 1e-12 * power.abs(),
        "Σ f·v = {work} but −P = {}",
        -power
    );
}

/// The kernel scatter gives the bits of a gather over the 3^D cells around each cell (markers
/// ascending), whatever the thread count and so the band size.
fn scatter_is_the_gather<const D: usize>(
    mesh: &Mesh<D>,
    markers: &Markers<D>,
    kernel: MarkerKernel,
    rigid: &dyn Fn(&Vector<D>) -> bool,
) {
    let stencils: Vec<MarkerStencil<D>> = (0..markers.len())
        .map(|p| {
            let x = &markers.x[p];
            let vp = markers.F[p].determinant() * markers.V0[p];
            (kernel_stencil(kernel, mesh, x), vp, rigid(x))
        })
        .collect();
    let gather: Vec<Vector<D>> = (0..mesh.len_pad)
        .map(|q| {
            let idx = mesh.unravel(q);
            let mut acc = Vector::<D>::zeros();
            for_markers_around(mesh, markers, idx, |p| {
                let (st, vp, rigid) = &stencils[p];
                if !*rigid {
                    if let Some(g) = crate::marker_update::stencil_weight_gradient(st, idx) {
                        acc -= markers.sigma[p] * g * *vp;
                    }
                }
            });
            acc
        })
        .collect();
    assert!(gather.iter().any(|g| g.norm() > 0.0));
    for threads in [1, 2, 3, 5] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut f = vec![Vector::<D>::from_element(f64::NAN); mesh.len_pad];
        pool.install(|| kernel_scatter(mesh, markers, &stencils, &mut f));
        for q in 0..mesh.len_pad {
            for i in 0..D {
                assert_eq!(
                    f[q][i].to_bits(),
                    gather[q][i].to_bits(),
                    "{D}D, {threads} threads, cell {:?}",
                    mesh.unravel(q)
                );
            }
        }
    }
}

#[test]
fn force_is_the_adjoint_of_the_marker_strain_rate() {
    for (wall, gradient) in [false, true].into_iter().flat_map(|w| {
        [
            (w, MarkerKernel::CellCentral),
            (w, MarkerKernel::Linear),
            (w, MarkerKernel::QuadraticBspline),
        ]
    }) {
        check_identity::<1>([[Face::NoSlip, Face::TractionFree]], wall, gradient, false);
        for across in [false, true] {
            check_identity::<2>(
                [
                    [Face::NoSlip, Face::Outflow],
                    [Face::Periodic, Face::Periodic],
                ],
                wall,
                gradient,
                across,
            );
            check_identity::<3>(
                [
                    [Face::NoSlip, Face::Slip],
                    [Face::Periodic, Face::Periodic],
                    [Face::TractionFree, Face::NoSlip],
                ],
                wall,
                gradient,
                across,
            );
        }
        check_identity::<2>(
            [[Face::Slip, Face::Slip], [Face::NoSlip, Face::NoSlip]],
            wall,
            gradient,
            false,
        );
        // Across two periodic pairs at once: the band continues through an edge.
        check_identity::<3>(
            [
                [Face::NoSlip, Face::Slip],
                [Face::Periodic, Face::Periodic],
                [Face::Periodic, Face::Periodic],
            ],
            wall,
            gradient,
            true,
        );
    }
}
