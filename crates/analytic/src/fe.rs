//! Finite-element reference for the cantilever (2D Q9 here; 3D H27 in [`solve_cantilever_3d`]): linear elasticity (plane strain or plane
//! stress) on biquadratic 9-node quadrilaterals (Q9, 3×3 Gauss), clamped at x = 0, assembled
//! in a symmetric band (nodes numbered along the beam) and solved by banded Cholesky
//! ([`crate::banded`]); the first natural frequency by inverse
//! iteration on `K φ = ω² M φ` with the consistent mass matrix.
//!
//! Our choice of element: Q9 does not shear-lock in bending, so the tip deflection converges at
//! a usable rate on a few elements through the height (bilinear Q4 would need far more).
//! Loads: a tip load P (per unit width) as a uniform shear traction P/H on the end x = L, and/or
//! self-weight ρ g per unit volume. The clamp fixes both displacement components on x = 0, which
//! makes the corners singular; the observed order is measured, not assumed.

use crate::banded::{Cholesky, SymBand};
use crate::cantilever::{Cantilever, Section};

/// A Q9 mesh of the beam `[0, L] × [−H/2, H/2]` with `nx × ny` elements.
#[derive(Clone, Copy, Debug)]
pub struct BeamMesh {
    /// Elements along the length.
    pub nx: usize,
    /// Elements through the height.
    pub ny: usize,
}

/// Results of one FE solve.
#[derive(Clone, Copy, Debug)]
pub struct FeResult {
    /// Mesh.
    pub mesh: BeamMesh,
    /// Degrees of freedom.
    pub dofs: usize,
    /// Downward displacement of the tip mid-node (x = L, y = 0) (m).
    pub tip_deflection: f64,
    /// First natural frequency (Hz), when requested.
    pub first_frequency: Option<f64>,
}

/// Why the FE reference failed.
#[derive(Clone, Debug, thiserror::Error)]
pub enum FeError {
    /// The stiffness matrix could not be factorised.
    #[error("Cholesky factorisation failed: {0}")]
    Factorisation(String),
    /// The mesh or section is not supported.
    #[error("{0}")]
    Unsupported(&'static str),
}

/// 1D quadratic Lagrange shape functions on [−1, 1] at nodes −1, 0, 1, and their derivatives.
fn quad1d(s: f64) -> ([f64; 3], [f64; 3]) {
    (
        [0.5 * s * (s - 1.0), 1.0 - s * s, 0.5 * s * (s + 1.0)],
        [s - 0.5, -2.0 * s, s + 0.5],
    )
}

const GAUSS3: [(f64, f64); 3] = [
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.0, 8.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

/// One assembled and solved Q9 system: the matrices, the free dofs' displacements and the node
/// layout, for [`solve_cantilever`] and [`solve_cantilever_at`].
struct Solved {
    kmat: SymBand,
    llt: Cholesky,
    m_trip: Vec<(usize, usize, f64)>,
    u: Vec<f64>,
    dof: Vec<usize>,
    nfree: usize,
    px: usize,
    h: [f64; 2],
}

impl Solved {
    /// The displacement (x, y components, m) at `(x, y)` in the beam's frame (`x ∈ [0, L]`,
    /// `y ∈ [−H/2, H/2]`), by the Q9 shape functions of the element holding it (points outside
    /// the beam are taken to its nearest element, i.e. extrapolated).
    fn displacement_at(&self, beam: &Cantilever, mesh: BeamMesh, point: [f64; 2]) -> [f64; 2] {
        let local = [point[0], point[1] + 0.5 * beam.height];
        let n = [mesh.nx, mesh.ny];
        let mut e = [0usize; 2];
        let mut shape = [[0.0; 3]; 2];
        for a in 0..2 {
            let c = (local[a] / self.h[a]).floor().clamp(0.0, (n[a] - 1) as f64);
            e[a] = c as usize;
            let s = 2.0 * (local[a] / self.h[a] - c) - 1.0;
            shape[a] = quad1d(s).0;
        }
        let mut out = [0.0; 2];
        for (j, wy) in shape[1].iter().enumerate() {
            for (i, wx) in shape[0].iter().enumerate() {
                let node = (2 * e[1] + j) * self.px + 2 * e[0] + i;
                for (c, o) in out.iter_mut().enumerate() {
                    let d = self.dof[2 * node + c];
                    if d != usize::MAX {
                        *o += wx * wy * self.u[d];
                    }
                }
            }
        }
        out
    }
}

/// Assembles the Q9 system of the cantilever under tip load `p` and gravity `g` and solves it.
fn assemble_and_solve(
    beam: &Cantilever,
    mesh: BeamMesh,
    p: f64,
    g: f64,
) -> Result<Solved, FeError> {
    let dmat = elasticity_2d(beam)?;
    let (nx, ny) = (mesh.nx, mesh.ny);
    let (px, py) = (2 * nx + 1, 2 * ny + 1);
    let (hx, hy) = (beam.length / nx as f64, beam.height / ny as f64);
    let node = |i: usize, j: usize| j * px + i;
    // Free-dof numbering, along the beam (cross-section by cross-section, so the matrices are
    // banded): nodes at x = 0 (i = 0) are clamped.
    let mut dof = vec![usize::MAX; 2 * px * py];
    let mut nfree = 0;
    for i in 1..px {
        for j in 0..py {
            for c in 0..2 {
                dof[2 * node(i, j) + c] = nfree;
                nfree += 1;
            }
        }
    }
    let mut k_trip: Vec<(usize, usize, f64)> = Vec::with_capacity(nx * ny * 18 * 18);
    let mut m_trip: Vec<(usize, usize, f64)> = Vec::new();
    let mut f = vec![0.0; nfree];
    for ey in 0..ny {
        for ex in 0..nx {
            let nodes: Vec<usize> = (0..9)
                .map(|a| node(2 * ex + a % 3, 2 * ey + a / 3))
                .collect();
            let (ke, me, fe_) = q9_element(&dmat, hx, hy, beam.rho0, g);
            scatter_q9(
                &dof,
                &nodes,
                (&ke, &me, &fe_),
                &mut k_trip,
                &mut m_trip,
                &mut f,
            );
        }
    }
    // Tip load: uniform traction −P/H on x = L, consistent weights (1, 4, 1) h/6 per edge.
    for ey in 0..ny {
        for (k, w) in [(0, 1.0), (1, 4.0), (2, 1.0)] {
            let d = dof[2 * node(px - 1, 2 * ey + k) + 1];
            f[d] += -p / beam.height * hy * w / 6.0;
        }
    }
    let kmat = band_of(nfree, &k_trip);
    let llt = kmat
        .clone()
        .cholesky()
        .map_err(|e| FeError::Factorisation(e.to_string()))?;
    let u = llt.solve(&f);
    Ok(Solved {
        kmat,
        llt,
        m_trip,
        u,
        dof,
        nfree,
        px,
        h: [hx, hy],
    })
}

/// Linear FE solve of the cantilever under tip load `p` (N per unit width, down) and gravity `g`
/// (m/s², down), optionally with the first natural frequency.
pub fn solve_cantilever(
    beam: &Cantilever,
    mesh: BeamMesh,
    p: f64,
    g: f64,
    frequency: bool,
) -> Result<FeResult, FeError> {
    let s = assemble_and_solve(beam, mesh, p, g)?;
    let tip = s.dof[2 * (mesh.ny * s.px + s.px - 1) + 1];
    let tip_deflection = -s.u[tip];
    let first_frequency = if frequency {
        Some(first_frequency(
            &s.kmat,
            &s.llt,
            &band_of(s.nfree, &s.m_trip),
            s.nfree,
        ))
    } else {
        None
    };
    Ok(FeResult {
        mesh,
        dofs: s.nfree,
        tip_deflection,
        first_frequency,
    })
}

/// The downward displacement (m) at each of `points` (`[x, y]` in the beam's frame, `x` from the
/// clamp, `y` from the mid-plane) of one FE solve: what a material point of the body at that
/// reference position does, for comparing a probe that sits off the nominal tip.
pub fn solve_cantilever_at(
    beam: &Cantilever,
    mesh: BeamMesh,
    p: f64,
    g: f64,
    points: &[[f64; 2]],
) -> Result<Vec<f64>, FeError> {
    let s = assemble_and_solve(beam, mesh, p, g)?;
    Ok(points
        .iter()
        .map(|&q| -s.displacement_at(beam, mesh, q)[1])
        .collect())
}

/// Adds one Q9 element's stiffness, mass (per component) and gravity load (vertical) to the free
/// dofs' triplets and load vector; clamped dofs (`usize::MAX`) are left out.
fn scatter_q9(
    dof: &[usize],
    nodes: &[usize],
    (ke, me, fe_): (&[[f64; 18]; 18], &[[f64; 9]; 9], &[f64; 9]),
    k_trip: &mut Vec<(usize, usize, f64)>,
    m_trip: &mut Vec<(usize, usize, f64)>,
    f: &mut [f64],
) {
    for a in 0..9 {
        let fa = dof[2 * nodes[a] + 1];
        if fa != usize::MAX {
            f[fa] += fe_[a];
        }
        for b in 0..9 {
            for ca in 0..2 {
                let ra = dof[2 * nodes[a] + ca];
                if ra == usize::MAX {
                    continue;
                }
                for cb in 0..2 {
                    let rb = dof[2 * nodes[b] + cb];
                    if rb == usize::MAX {
                        continue;
                    }
                    k_trip.push((ra, rb, ke[2 * a + ca][2 * b + cb]));
                    if ca == cb {
                        m_trip.push((ra, rb, me[a][b]));
                    }
                }
            }
        }
    }
}

/// The 2D elasticity matrix (Voigt: xx, yy, xy) of the beam's section.
fn elasticity_2d(beam: &Cantilever) -> Result<[[f64; 3]; 3], FeError> {
    let (e, nu) = (beam.youngs_modulus, beam.poisson_ratio);
    Ok(match beam.section {
        Section::PlaneStrain => {
            let (l, m) = (
                e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
                e / (2.0 * (1.0 + nu)),
            );
            [[l + 2.0 * m, l, 0.0], [l, l + 2.0 * m, 0.0], [0.0, 0.0, m]]
        }
        Section::PlaneStress => {
            let c = e / (1.0 - nu * nu);
            [
                [c, c * nu, 0.0],
                [c * nu, c, 0.0],
                [0.0, 0.0, c * (1.0 - nu) / 2.0],
            ]
        }
        Section::ThreeD => {
            return Err(FeError::Unsupported(
                "the FE reference is 2D (plane strain or plane stress)",
            ))
        }
    })
}

/// The stiffness, consistent mass and gravity load of one Q9 element of `hx` × `hy` (3×3 Gauss).
#[allow(clippy::type_complexity)]
fn q9_element(
    dmat: &[[f64; 3]; 3],
    hx: f64,
    hy: f64,
    rho0: f64,
    g: f64,
) -> ([[f64; 18]; 18], [[f64; 9]; 9], [f64; 9]) {
    let jac = hx * hy / 4.0;
    let mut ke = [[0.0; 18]; 18];
    let mut me = [[0.0; 9]; 9];
    let mut fe_ = [0.0; 9];
    for &(s, ws) in &GAUSS3 {
        for &(t, wt) in &GAUSS3 {
            let (ns, dns) = quad1d(s);
            let (nt, dnt) = quad1d(t);
            let w = ws * wt * jac;
            let mut n = [0.0; 9];
            let mut dx = [0.0; 9];
            let mut dy = [0.0; 9];
            for a in 0..9 {
                let (ia, ja) = (a % 3, a / 3);
                n[a] = ns[ia] * nt[ja];
                dx[a] = dns[ia] * nt[ja] * 2.0 / hx;
                dy[a] = ns[ia] * dnt[ja] * 2.0 / hy;
            }
            for a in 0..9 {
                let ba = [[dx[a], 0.0], [0.0, dy[a]], [dy[a], dx[a]]];
                for b in 0..9 {
                    let bb = [[dx[b], 0.0], [0.0, dy[b]], [dy[b], dx[b]]];
                    for ca in 0..2 {
                        for cb in 0..2 {
                            let mut v = 0.0;
                            for r in 0..3 {
                                for s2 in 0..3 {
                                    v += ba[r][ca] * dmat[r][s2] * bb[s2][cb];
                                }
                            }
                            ke[2 * a + ca][2 * b + cb] += v * w;
                        }
                    }
                    me[a][b] += rho0 * n[a] * n[b] * w;
                }
                fe_[a] += -rho0 * g * n[a] * w;
            }
        }
    }
    (ke, me, fe_)
}

/// The first natural frequency (Hz): inverse iteration from the static self-weight shape (close
/// to mode 1) with the factorised stiffness.
fn first_frequency(kmat: &SymBand, llt: &Cholesky, mmat: &SymBand, nfree: usize) -> f64 {
    // Inverse iteration from the static self-weight shape (close to mode 1).
    let mut x: Vec<f64> = (0..nfree)
        .map(|i| if i % 2 == 1 { 1.0 } else { 0.0 })
        .collect();
    let mut lambda = 0.0;
    for _ in 0..200 {
        let mx = mmat.mul(&x);
        let y = llt.solve(&mx);
        let ky = kmat.mul(&y);
        let my = mmat.mul(&y);
        let (num, den) = (dot(&y, &ky), dot(&y, &my));
        let new = num / den;
        let norm = den.sqrt();
        x = y.iter().map(|v| v / norm).collect();
        if (new - lambda).abs() < 1e-14 * new {
            lambda = new;
            break;
        }
        lambda = new;
    }
    lambda.sqrt() / (2.0 * std::f64::consts::PI)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The symmetric band matrix of assembled `(row, column, value)` entries (both triangles given;
/// the lower one is kept).
fn band_of(n: usize, entries: &[(usize, usize, f64)]) -> SymBand {
    let b = SymBand::bandwidth_of(entries.iter().map(|e| (e.0, e.1)));
    let mut m = SymBand::zeros(n, b);
    for &(i, j, v) in entries {
        if j <= i {
            m.add_lower(i, j, v);
        }
    }
    m
}

/// A mesh-convergence study on `ny = n0, 2 n0, 4 n0` elements through the height (aspect ratio
/// one): the three results, the observed order `p = log2((q1 − q2)/(q2 − q3))` of the tip
/// deflection, and its Richardson extrapolation `q3 + (q3 − q2)/(2^p − 1)`.
#[derive(Clone, Debug)]
pub struct FeStudy {
    /// The three solves, coarse to fine.
    pub levels: Vec<FeResult>,
    /// Observed order of the tip deflection.
    pub order: f64,
    /// Richardson-extrapolated tip deflection (m).
    pub extrapolated_tip: f64,
    /// Richardson-extrapolated first frequency (Hz), when computed (with the same order formula
    /// applied to the frequencies).
    pub extrapolated_frequency: Option<f64>,
}

/// Runs the three-level study; `n0` elements through the height on the coarsest.
pub fn convergence_study(
    beam: &Cantilever,
    n0: usize,
    p: f64,
    g: f64,
    frequency: bool,
) -> Result<FeStudy, FeError> {
    let aspect = (beam.length / beam.height).round().max(1.0) as usize;
    let levels: Vec<FeResult> = [1, 2, 4]
        .iter()
        .map(|&k| {
            solve_cantilever(
                beam,
                BeamMesh {
                    nx: aspect * n0 * k,
                    ny: n0 * k,
                },
                p,
                g,
                frequency,
            )
        })
        .collect::<Result<_, _>>()?;
    let rich = |q: [f64; 3]| {
        let order = ((q[0] - q[1]) / (q[1] - q[2])).abs().log2();
        (order, q[2] + (q[2] - q[1]) / (2f64.powf(order) - 1.0))
    };
    let (order, extrapolated_tip) = rich([
        levels[0].tip_deflection,
        levels[1].tip_deflection,
        levels[2].tip_deflection,
    ]);
    let extrapolated_frequency = if frequency {
        let q = [
            levels[0].first_frequency,
            levels[1].first_frequency,
            levels[2].first_frequency,
        ]
        .map(|f| f.unwrap_or(f64::NAN));
        Some(rich(q).1)
    } else {
        None
    };
    Ok(FeStudy {
        levels,
        order,
        extrapolated_tip,
        extrapolated_frequency,
    })
}

/// A point's mesh-convergence study ([`convergence_study_at`]).
#[derive(Clone, Copy, Debug)]
pub struct PointStudy {
    /// Downward displacement (m) on the three meshes, coarse to fine.
    pub values: [f64; 3],
    /// Observed order `log2((q1 − q2)/(q2 − q3))`.
    pub order: f64,
    /// Richardson extrapolation with that order; the finest value when the order is not
    /// above 0.5 (differences at round-off or of changing sign).
    pub extrapolated: f64,
}

/// The three-level study of [`convergence_study`] for the downward displacement at each of
/// `points` (the beam's frame of [`solve_cantilever_at`]).
pub fn convergence_study_at(
    beam: &Cantilever,
    n0: usize,
    p: f64,
    g: f64,
    points: &[[f64; 2]],
) -> Result<Vec<PointStudy>, FeError> {
    let aspect = (beam.length / beam.height).round().max(1.0) as usize;
    let levels: Vec<Vec<f64>> = [1, 2, 4]
        .iter()
        .map(|&k| {
            let mesh = BeamMesh {
                nx: aspect * n0 * k,
                ny: n0 * k,
            };
            solve_cantilever_at(beam, mesh, p, g, points)
        })
        .collect::<Result<_, _>>()?;
    Ok((0..points.len())
        .map(|i| {
            let q = [levels[0][i], levels[1][i], levels[2][i]];
            let order = ((q[0] - q[1]) / (q[1] - q[2])).abs().log2();
            let extrapolated = if order.is_finite() && order > 0.5 {
                q[2] + (q[2] - q[1]) / (2f64.powf(order) - 1.0)
            } else {
                q[2]
            };
            PointStudy {
                values: q,
                order,
                extrapolated,
            }
        })
        .collect())
}

/// A 27-node triquadratic hexahedral (H27) mesh of the 3D beam `[0, L] × [−H/2, H/2] × [−b/2, b/2]`.
#[derive(Clone, Copy, Debug)]
pub struct BeamMesh3d {
    /// Elements along the length.
    pub nx: usize,
    /// Elements through the height.
    pub ny: usize,
    /// Elements across the width.
    pub nz: usize,
}

/// The 3D isotropic elasticity matrix, Voigt order xx, yy, zz, xy, yz, zx (engineering shear
/// strains).
fn elasticity_3d(beam: &Cantilever) -> [[f64; 6]; 6] {
    let (e, nu) = (beam.youngs_modulus, beam.poisson_ratio);
    let (l, m) = (
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
        e / (2.0 * (1.0 + nu)),
    );
    let mut dmat = [[0.0; 6]; 6];
    for i in 0..3 {
        for j in 0..3 {
            dmat[i][j] = if i == j { l + 2.0 * m } else { l };
        }
        dmat[3 + i][3 + i] = m;
    }
    dmat
}

/// The stiffness and gravity load of one H27 element of sides `h` (3×3×3 Gauss).
fn h27_element(
    dmat: &[[f64; 6]; 6],
    h: &[f64; 3],
    rho0: f64,
    g: f64,
) -> (Vec<[f64; 81]>, [f64; 27]) {
    let jac = h[0] * h[1] * h[2] / 8.0;
    let mut ke = vec![[0.0; 81]; 81];
    let mut fe_ = [0.0; 27];
    for &(r, wr) in &GAUSS3 {
        for &(s, ws) in &GAUSS3 {
            for &(t, wt) in &GAUSS3 {
                let (nr, dr) = quad1d(r);
                let (ns, ds) = quad1d(s);
                let (nt, dt) = quad1d(t);
                let w = wr * ws * wt * jac;
                let mut n = [0.0; 27];
                let mut grad = [[0.0; 3]; 27];
                for a in 0..27 {
                    let (ia, ja, ka) = (a % 3, (a / 3) % 3, a / 9);
                    n[a] = nr[ia] * ns[ja] * nt[ka];
                    grad[a] = [
                        dr[ia] * ns[ja] * nt[ka] * 2.0 / h[0],
                        nr[ia] * ds[ja] * nt[ka] * 2.0 / h[1],
                        nr[ia] * ns[ja] * dt[ka] * 2.0 / h[2],
                    ];
                }
                // B (6×3) per node.
                let bmat = |a: usize| -> [[f64; 3]; 6] {
                    let [gx, gy, gz] = grad[a];
                    [
                        [gx, 0.0, 0.0],
                        [0.0, gy, 0.0],
                        [0.0, 0.0, gz],
                        [gy, gx, 0.0],
                        [0.0, gz, gy],
                        [gz, 0.0, gx],
                    ]
                };
                for a in 0..27 {
                    let ba = bmat(a);
                    let mut db = [[0.0; 3]; 6];
                    for r6 in 0..6 {
                        for c in 0..3 {
                            db[r6][c] = (0..6).map(|q| dmat[r6][q] * ba[q][c]).sum();
                        }
                    }
                    for b in 0..27 {
                        let bb = bmat(b);
                        for ca in 0..3 {
                            for cb in 0..3 {
                                let v: f64 = (0..6).map(|q| bb[q][cb] * db[q][ca]).sum();
                                ke[3 * a + ca][3 * b + cb] += v * w;
                            }
                        }
                    }
                    fe_[a] += -rho0 * g * n[a] * w;
                }
            }
        }
    }
    (ke, fe_)
}

/// Adds one H27 element's stiffness and gravity load (vertical) to the free dofs' triplets and
/// load vector; clamped dofs (`usize::MAX`) are left out.
fn scatter_h27(
    dof: &[usize],
    nodes: &[usize],
    ke: &[[f64; 81]],
    fe_: &[f64; 27],
    trip: &mut Vec<(usize, usize, f64)>,
    f: &mut [f64],
) {
    for a in 0..27 {
        let fa = dof[3 * nodes[a] + 1];
        if fa != usize::MAX {
            f[fa] += fe_[a];
        }
        for ca in 0..3 {
            let ra = dof[3 * nodes[a] + ca];
            if ra == usize::MAX {
                continue;
            }
            for b in 0..27 {
                for cb in 0..3 {
                    let rb = dof[3 * nodes[b] + cb];
                    if rb != usize::MAX {
                        trip.push((ra, rb, ke[3 * a + ca][3 * b + cb]));
                    }
                }
            }
        }
    }
}

/// Linear 3D FE solve of the cantilever (section `ThreeD`, width b) on H27 elements with 3×3×3
/// Gauss points, clamped on x = 0, under a tip load `p` (N, total, as a uniform shear traction on
/// the end face) and gravity `g` (down). Returns the downward displacement of the tip centre node.
pub fn solve_cantilever_3d(
    beam: &Cantilever,
    mesh: BeamMesh3d,
    p: f64,
    g: f64,
) -> Result<f64, FeError> {
    let dmat = elasticity_3d(beam);
    let (nx, ny, nz) = (mesh.nx, mesh.ny, mesh.nz);
    let (px, py, pz) = (2 * nx + 1, 2 * ny + 1, 2 * nz + 1);
    let h = [
        beam.length / nx as f64,
        beam.height / ny as f64,
        beam.width / nz as f64,
    ];
    let node = |i: usize, j: usize, k: usize| (k * py + j) * px + i;
    // Along the beam, cross-section by cross-section (banded matrices); x = 0 is clamped.
    let mut dof = vec![usize::MAX; 3 * px * py * pz];
    let mut nfree = 0;
    for i in 1..px {
        for k in 0..pz {
            for j in 0..py {
                for c in 0..3 {
                    dof[3 * node(i, j, k) + c] = nfree;
                    nfree += 1;
                }
            }
        }
    }
    let mut trip: Vec<(usize, usize, f64)> = Vec::with_capacity(nx * ny * nz * 81 * 81);
    let mut f = vec![0.0; nfree];
    for ez in 0..nz {
        for ey in 0..ny {
            for ex in 0..nx {
                let nodes: Vec<usize> = (0..27)
                    .map(|a| node(2 * ex + a % 3, 2 * ey + (a / 3) % 3, 2 * ez + a / 9))
                    .collect();
                let (ke, fe_) = h27_element(&dmat, &h, beam.rho0, g);
                scatter_h27(&dof, &nodes, &ke, &fe_, &mut trip, &mut f);
            }
        }
    }
    // Tip load: uniform traction −P/(H b) on x = L with the consistent 2D weights (1,4,1)⊗(1,4,1)/36.
    let w1 = [1.0, 4.0, 1.0];
    for ez in 0..nz {
        for ey in 0..ny {
            for (kj, wj) in w1.iter().enumerate() {
                for (kk, wk) in w1.iter().enumerate() {
                    let d = dof[3 * node(px - 1, 2 * ey + kj, 2 * ez + kk) + 1];
                    f[d] += -p / (beam.height * beam.width) * h[1] * h[2] * wj * wk / 36.0;
                }
            }
        }
    }
    let llt = band_of(nfree, &trip)
        .cholesky()
        .map_err(|e| FeError::Factorisation(e.to_string()))?;
    let u = llt.solve(&f);
    Ok(-u[dof[3 * node(px - 1, ny, nz) + 1]])
}
