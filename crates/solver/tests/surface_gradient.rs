//! At a free surface the marker velocity gradient must be the solid's: for a rigid rotation cut by
//! a free surface, with the velocity extended into the void band as the scheme does, the gradient
//! at every solid and band cell is the exact rotation rate. (Central differences across the
//! surface read the constant extension and halve ∂v_x/∂y there: a spurious shear rate that makes
//! a cantilever stiffer; docs/decisions.md.)
use mpfv_solver::active::ActiveCells;
use mpfv_solver::boundary::{mirror_velocity, GhostMap, PeriodicGhosts};
use mpfv_solver::extension::{
    classify_band, extend_velocity, extrapolate_band, CellStatus, ExtensionScratch, BAND_LAYERS,
};
use mpfv_solver::marker_update::velocity_gradient;
use mpfv_solver::mesh::{Mesh, Tensor, Vector, GHOST};
use mpfv_solver::scene::Face;

#[test]
fn rigid_rotation_gradient_is_exact_up_to_the_surface() {
    let mesh = Mesh::<2>::new(
        [20, 20],
        Vector::<2>::zeros(),
        Vector::<2>::from_element(0.05),
    );
    let omega = 1.7;
    let mut status = vec![CellStatus::Void; mesh.len_pad];
    let mut is_ghost = vec![true; mesh.len_pad];
    let mut v = vec![Vector::<2>::zeros(); mesh.len_pad];
    for p in mesh.interior_cells() {
        is_ghost[p] = false;
        let x = mesh.centre_of(p);
        // Solid below y = 0.5 (and away from the domain faces), one thin cell above it.
        if x[1] < 0.5 && x[0] > 0.2 && x[0] < 0.8 && x[1] > 0.2 {
            status[p] = CellStatus::Solid;
            v[p] = Vector::<2>::new(-omega * x[1], omega * x[0]);
        } else if (0.5..0.55).contains(&x[1]) && x[0] > 0.2 && x[0] < 0.8 {
            status[p] = CellStatus::Occupied;
        }
    }
    extend_in_box(&mesh, &mut status, &mut v);
    let faces = [[Face::Slip, Face::Slip], [Face::Slip, Face::Slip]];
    let grad = gradient(
        &mesh,
        &v,
        &status,
        &is_ghost,
        &GhostMap::new(&mesh, &faces),
        &faces,
    );
    let exact = Tensor::<2>::new(0.0, -omega, omega, 0.0);
    let mut checked = 0;
    for p in mesh.interior_cells() {
        if status[p] == CellStatus::Solid || status[p] == CellStatus::Extend {
            assert!(
                (grad[p] - exact).norm() < 1e-12,
                "cell {:?} status {:?}: {:?}",
                mesh.centre_of(p),
                status[p],
                grad[p]
            );
            checked += 1;
        }
    }
    assert!(checked > 100);
}

/// A body's cells: `Solid` with the velocity `at(x)` gives at their centres, `Void` elsewhere;
/// the ghost flags.
fn body(
    mesh: &Mesh<2>,
    at: impl Fn(Vector<2>) -> Option<Vector<2>>,
) -> (Vec<CellStatus>, Vec<bool>, Vec<Vector<2>>) {
    let mut status = vec![CellStatus::Void; mesh.len_pad];
    let mut is_ghost = vec![true; mesh.len_pad];
    let mut v = vec![Vector::<2>::zeros(); mesh.len_pad];
    for p in mesh.interior_cells() {
        is_ghost[p] = false;
        if let Some(u) = at(mesh.centre_of(p)) {
            status[p] = CellStatus::Solid;
            v[p] = u;
        }
    }
    (status, is_ghost, v)
}

/// The band as the step makes it on a mesh with ghosts: the status's and the velocity's ghosts
/// filled, the band classified, the velocity extended into it, its ghosts filled again.
fn extend_across_faces(
    mesh: &Mesh<2>,
    faces: &[[Face<2>; 2]; 2],
    ghosts: &GhostMap,
    status: &mut [CellStatus],
    v: &mut [Vector<2>],
) {
    ghosts.fill(mesh, faces, status, |_, _, s| s, |_, _| CellStatus::Void);
    ghosts.fill(mesh, faces, v, mirror_velocity, |_, _| unreachable!());
    let periodic = ghosts.periodic(faces);
    classify_band(
        mesh,
        &ActiveCells::default(),
        &periodic,
        BAND_LAYERS,
        status,
        &mut Vec::new(),
    );
    extend_velocity(mesh, &periodic, status, v, &mut ExtensionScratch::default());
    ghosts.fill(mesh, faces, v, mirror_velocity, |_, _| unreachable!());
}

/// The band's classification and the extension of `v` into it as the step does them, on a mesh
/// without periodic faces; the extension's scratch, for what it holds.
fn extend_in_box(
    mesh: &Mesh<2>,
    status: &mut [CellStatus],
    v: &mut [Vector<2>],
) -> ExtensionScratch {
    let none = PeriodicGhosts::default();
    classify_band(
        mesh,
        &ActiveCells::default(),
        &none,
        BAND_LAYERS,
        status,
        &mut Vec::new(),
    );
    let mut set = ExtensionScratch::default();
    extend_velocity(mesh, &none, status, v, &mut set);
    set
}

/// The cell-centre velocity gradient as the step computes it.
fn gradient(
    mesh: &Mesh<2>,
    v: &[Vector<2>],
    status: &[CellStatus],
    is_ghost: &[bool],
    ghosts: &GhostMap,
    faces: &[[Face<2>; 2]; 2],
) -> Vec<Tensor<2>> {
    let mut grad = vec![Tensor::<2>::zeros(); mesh.len_pad];
    let mut set = ExtensionScratch::default();
    velocity_gradient(
        mesh,
        v,
        status,
        is_ghost,
        &ghosts.periodic(faces),
        &mut grad,
        &mut set,
    );
    grad
}

/// The unit square at 16 × 16 cells, periodic on both axes, with its ghost map.
fn periodic_unit_square() -> (Mesh<2>, [[Face<2>; 2]; 2], GhostMap) {
    let mesh = Mesh::<2>::new(
        [16, 16],
        Vector::<2>::zeros(),
        Vector::<2>::from_element(1.0 / 16.0),
    );
    let faces = [
        [Face::Periodic, Face::Periodic],
        [Face::Periodic, Face::Periodic],
    ];
    let ghosts = GhostMap::new(&mesh, &faces);
    (mesh, faces, ghosts)
}

/// A body in uniform motion across a periodic face, its top near the periodic y face: the
/// gradient is zero in every cell, the ghosts included. (The ghosts once took central
/// differences of the ghost velocities, which read the band's edge against unreached void as a
/// jump: markers near the face and the body's top strained in free flight,
/// verification/translation_2d.json.) The ghosts of a periodic face are their partners.
#[test]
fn uniform_motion_across_periodic_faces_has_no_gradient() {
    let (mesh, faces, ghosts) = periodic_unit_square();
    // A disc of radius 0.25 centred on the x = 1 face (so it straddles it), its top at y = 0.9,
    // one cell and a half below the y = 1 face.
    let (mut status, is_ghost, mut v) = body(&mesh, |x| {
        let dx = (x[0] - 1.0).abs().min(x[0]);
        (dx * dx + (x[1] - 0.65).powi(2) < 0.25 * 0.25).then(|| Vector::<2>::new(2.0, 1.0))
    });
    extend_across_faces(&mesh, &faces, &ghosts, &mut status, &mut v);
    let grad = gradient(&mesh, &v, &status, &is_ghost, &ghosts, &faces);
    let mut ghosts_checked = 0;
    for (p, g) in grad.iter().enumerate() {
        let idx = mesh.unravel(p);
        let ghost = (0..2).any(|a| idx[a] < GHOST || idx[a] >= mesh.n[a] + GHOST);
        ghosts_checked += usize::from(ghost);
        assert!(
            g.norm() == 0.0,
            "cell {idx:?} ({}, status {:?}): {g:?}",
            if ghost { "ghost" } else { "interior" },
            status[p]
        );
    }
    assert!(ghosts_checked > 0);
}

/// The band's linear extrapolation (what the marker kernels read) reproduces a linear velocity
/// field in every band cell beside two solid cells in a row, on both sides of a body and along
/// both axes; the band cells beside no such pair keep the constant extension. A uniform motion
/// (`translation_2d`) cannot tell the extrapolation from the constant extension; this can.
#[test]
fn band_extrapolation_reproduces_a_linear_field() {
    let mesh = Mesh::<2>::new(
        [20, 20],
        Vector::<2>::zeros(),
        Vector::<2>::from_element(0.05),
    );
    let linear = |x: Vector<2>| {
        Vector::<2>::new(
            0.3 + 1.7 * x[0] - 2.1 * x[1],
            -0.4 + 0.9 * x[0] + 1.3 * x[1],
        )
    };
    // A disc of radius 0.3 in the middle of the box: band cells on every side of it.
    let (mut status, is_ghost, mut v) = body(&mesh, |x| {
        ((x - Vector::<2>::new(0.5, 0.5)).norm() < 0.3).then(|| linear(x))
    });
    extend_in_box(&mesh, &mut status, &mut v);
    let mut out = Vec::new();
    extrapolate_band(&mesh, &status, &is_ghost, &v, &mut out);
    let solid = |q: usize| status[q] == CellStatus::Solid;
    let (mut replaced, mut sides) = (0, [[0usize; 2]; 2]);
    for p in mesh.interior_cells() {
        if status[p] != CellStatus::Extend {
            continue;
        }
        let mut paired = false;
        for a in 0..2 {
            let s = mesh.stride[a];
            if solid(p - s) && solid(p - 2 * s) {
                sides[a][0] += 1;
                paired = true;
            }
            if solid(p + s) && solid(p + 2 * s) {
                sides[a][1] += 1;
                paired = true;
            }
        }
        if paired {
            let exact = linear(mesh.centre_of(p));
            assert!(
                (out[p] - exact).norm() < 1e-12,
                "band cell {:?}: {:?} against the linear field's {:?}",
                mesh.centre_of(p),
                out[p],
                exact
            );
            replaced += 1;
        } else {
            assert_eq!(
                out[p], v[p],
                "a band cell beside no pair keeps its extension"
            );
        }
    }
    assert!(replaced > 20, "{replaced}");
    assert!(sides.iter().flatten().all(|&k| k > 3), "{sides:?}");
}

/// A band cell whose only solid neighbour lies across a periodic face (a ghost copy of the
/// body's cell on the other side) takes that cell's value: the ghosts beyond both faces seed
/// the band's growth. A body on the x_min face with a velocity varying along y, its band on the
/// x_max side.
#[test]
fn band_cells_across_a_periodic_face_take_the_body_beyond_it() {
    let (mesh, faces, ghosts) = periodic_unit_square();
    let mut status = vec![CellStatus::Void; mesh.len_pad];
    let mut v = vec![Vector::<2>::zeros(); mesh.len_pad];
    let cell = |i: usize, j: usize| (j + GHOST) * mesh.n_pad[0] + i + GHOST;
    for j in 4..12 {
        status[cell(0, j)] = CellStatus::Solid;
        v[cell(0, j)] = Vector::<2>::new(1.0 + j as f64, -0.5 * j as f64);
    }
    extend_across_faces(&mesh, &faces, &ghosts, &mut status, &mut v);
    let last = mesh.n[0] - 1;
    for j in 5..11 {
        let p = cell(last, j);
        assert_eq!(status[p], CellStatus::Extend, "row {j}");
        assert_eq!(v[p], v[cell(0, j)], "row {j}: the band beyond x_max");
    }
}

/// A body in the corner of a periodic square has the whole band of the periodic body: every
/// cell within two face steps of a solid cell, counted around the torus, is in the band and takes
/// the body's uniform velocity, also the cells beyond both faces at once. (The band's layers once
/// read the periodic ghosts only as they were before the band grew, so a cell reached only
/// through band cells beyond the faces was left out, and a kernel's 3^D stencil read zero
/// velocity there: the free flight strained in 3D where a ball crosses an edge,
/// docs/verification-power.md.)
#[test]
fn band_across_a_periodic_corner_is_the_periodic_bodys() {
    let (mesh, faces, ghosts) = periodic_unit_square();
    let u = Vector::<2>::new(2.0, 1.0);
    // Two by two cells in the top right corner: the cell beyond both faces (the bottom left
    // corner cell) is two face steps from the corner's solid cell, only through band cells.
    let (mut status, _, mut v) = body(&mesh, |x| (x[0] > 0.85 && x[1] > 0.85).then_some(u));
    let solid: Vec<[usize; 2]> = mesh
        .interior_cells()
        .filter(|&p| status[p] == CellStatus::Solid)
        .map(|p| mesh.unravel(p))
        .collect();
    extend_across_faces(&mesh, &faces, &ghosts, &mut status, &mut v);
    let n = mesh.n[0];
    let steps = |a: usize, b: usize| {
        let d = a.abs_diff(b);
        d.min(n - d)
    };
    let mut checked = 0;
    for p in mesh.interior_cells() {
        let idx = mesh.unravel(p);
        let near = solid
            .iter()
            .any(|s| steps(s[0], idx[0]) + steps(s[1], idx[1]) <= 2);
        if near {
            assert_ne!(status[p], CellStatus::Void, "cell {idx:?}");
            assert_eq!(v[p], u, "cell {idx:?}, status {:?}", status[p]);
            checked += 1;
        }
    }
    assert!(
        checked > solid.len(),
        "{checked} cells for {} solid",
        solid.len()
    );
}

/// The memory report's shares (`Simulation::memory`) are at least what the structures must
/// hold: a ghost map one entry (a destination, a source and an axis) per ghost cell, the
/// extension's scratch a layer (u16) per padded cell and an index per band cell once an
/// extension has run.
#[test]
fn memory_shares_cover_what_the_structures_hold() {
    let mesh = Mesh::<2>::new(
        [64, 64],
        Vector::<2>::zeros(),
        Vector::<2>::from_element(1.0 / 64.0),
    );
    let faces = [[Face::Slip, Face::Slip], [Face::Slip, Face::Slip]];
    let ghosts = GhostMap::new(&mesh, &faces);
    let ghost_cells = mesh.len_pad - mesh.num_cells();
    assert!(ghosts.heap_bytes() >= ghost_cells * 3 * std::mem::size_of::<usize>());
    let mut status = vec![CellStatus::Void; mesh.len_pad];
    let mut v = vec![Vector::<2>::zeros(); mesh.len_pad];
    for p in mesh.interior_cells() {
        let x = mesh.centre_of(p);
        if (x - Vector::<2>::new(0.5, 0.5)).norm() < 0.1 {
            status[p] = CellStatus::Solid;
            v[p] = Vector::<2>::new(1.0, 0.0);
        }
    }
    let set = extend_in_box(&mesh, &mut status, &mut v);
    let band = status.iter().filter(|s| **s == CellStatus::Extend).count();
    assert!(band > 10);
    assert!(
        set.heap_bytes()
            >= 2 * mesh.len_pad + band * std::mem::size_of::<usize>() + set.active.heap_bytes()
    );
}
