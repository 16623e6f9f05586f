//! Step 6, markers (DESIGN.md §3.6; paper §3(2)): velocity and velocity gradient interpolated to
//! the markers, deformation gradient and position advanced, then `J`, `ρ = ρ0/J`, `σ(F)`.
//!
//! - Interpolation: multilinear from cell centres; `L = ∇v` from central differences at cell
//!   centres, `L_ij = ∂v_i/∂x_j` (our choice, DESIGN.md §3.6).
//! - `dF/dt = L F`: Cayley `F ← (I − ΔtL/2)⁻¹ (I + ΔtL/2) F` (default) or explicit Euler
//!   `F ← (I + ΔtL) F`.
//! - Position: Euler `x ← x + Δt v^{n+1}(x)` or midpoint `x ← x + Δt v^{n+1}(x + ½Δt v^{n+1}(x))`.

use nalgebra::Matrix3;
use rayon::prelude::*;

use crate::error::SolverError;
use crate::extension::{extend_field, SOLID};
use crate::markers::{derived_state, embed, Markers};
use crate::material::{Material, SVK_MIN_STRETCH_SQUARED};
use crate::mesh::{Mesh, Tensor, Vector, GHOST};
use crate::scene::{DensityHandling, FUpdate, MarkerAdvection, ValidShape};

/// Velocity gradient `L_ij = ∂v_i/∂x_j` at cell centres: central differences
/// `(v_i[c+e_j] − v_i[c−e_j]) / (2h_j)` where both neighbours carry a velocity of the solid
/// (`SOLID` cells, or ghosts, which hold the boundary values), one-sided differences towards the
/// solid at a free surface, computed in `SOLID` cells and extended into the void band by
/// `extension::extend_field`; zero elsewhere (DESIGN.md §3.6, our choice at the surface).
///
/// Why one-sided at the surface: the band's velocity is a constant extension (∂v/∂n = 0 beyond
/// the surface), so a central difference across the surface saw half the normal gradient. In
/// bending that was a spurious shear rate at the top and bottom fibres, and a cantilever came out
/// 6.6 times too stiff. Extending the gradient itself gives markers near the surface the solid's
/// gradient while the velocity extension (and so the momentum update) stays constant and stable.
pub fn velocity_gradient<const D: usize>(
    mesh: &Mesh<D>,
    v: &[Vector<D>],
    status: &[u8],
    is_ghost: &[bool],
    out: &mut [Tensor<D>],
    set: &mut Vec<bool>,
) {
    let carries = |q: usize| status[q] == SOLID || is_ghost[q];
    out.par_iter_mut().enumerate().for_each(|(p, l)| {
        *l = Tensor::<D>::zeros();
        if is_ghost[p] || status[p] != SOLID {
            return;
        }
        for j in 0..D {
            let s = mesh.stride[j];
            let (lo, hi) = (p - s, p + s);
            let (a, b, scale) = match (carries(lo), carries(hi)) {
                (true, true) => (lo, hi, 0.5 / mesh.h[j]),
                (false, true) => (p, hi, 1.0 / mesh.h[j]),
                (true, false) => (lo, p, 1.0 / mesh.h[j]),
                (false, false) => continue,
            };
            for i in 0..D {
                l[(i, j)] = (v[b][i] - v[a][i]) * scale;
            }
        }
    });
    extend_field(mesh, status, out, set, Tensor::<D>::zeros());
    // Ghost layers (all but the outermost): central differences of the boundary values, so that
    // markers next to a domain face interpolate a gradient on both sides.
    out.par_iter_mut().enumerate().for_each(|(p, l)| {
        if !is_ghost[p] {
            return;
        }
        if mesh.in_outer_layer(p) {
            *l = Tensor::<D>::zeros();
            return;
        }
        *l = Tensor::<D>::from_fn(|i, j| {
            let s = mesh.stride[j];
            (v[p + s][i] - v[p - s][i]) * (0.5 / mesh.h[j])
        });
    });
}

/// Multilinear interpolation weights: the lower padded corner and the fractions per axis.
#[inline]
fn locate<const D: usize>(mesh: &Mesh<D>, x: &Vector<D>) -> ([usize; D], [f64; D]) {
    let mut base = [0usize; D];
    let mut frac = [0.0; D];
    for d in 0..D {
        let s = (x[d] - mesh.origin[d]) / mesh.h[d] - 0.5 + GHOST as f64;
        let i = s.floor().clamp(1.0, (mesh.n_pad[d] - 3) as f64);
        base[d] = i as usize;
        frac[d] = (s - i).clamp(0.0, 1.0);
    }
    (base, frac)
}

/// Multilinear interpolation of a padded cell-centred field at x.
#[inline]
pub fn interpolate<const D: usize, T>(mesh: &Mesh<D>, field: &[T], x: &Vector<D>) -> T
where
    T: Copy + std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>,
{
    let (base, frac) = locate(mesh, x);
    let p0 = mesh.ravel(base);
    let mut acc: Option<T> = None;
    for corner in 0..(1usize << D) {
        let mut w = 1.0;
        let mut p = p0;
        for d in 0..D {
            if corner >> d & 1 == 1 {
                w *= frac[d];
                p += mesh.stride[d];
            } else {
                w *= 1.0 - frac[d];
            }
        }
        let term = field[p] * w;
        acc = Some(match acc {
            Some(a) => a + term,
            None => term,
        });
    }
    acc.expect("2^D >= 1 corners")
}

/// Everything the marker update reads.
pub struct MarkerUpdateInput<'a, const D: usize> {
    /// Mesh.
    pub mesh: &'a Mesh<D>,
    /// New velocity v^{n+1}, padded, ghosts filled.
    pub v: &'a [Vector<D>],
    /// Its central gradient, padded.
    pub grad_v: &'a [Tensor<D>],
    /// Materials by index.
    pub materials: &'a [Material],
    /// Fixed-velocity regions.
    pub regions: &'a [(ValidShape<D>, Vector<D>)],
    /// Step Δt (s).
    pub dt: f64,
    /// F update.
    pub f_update: FUpdate,
    /// Position update.
    pub advection: MarkerAdvection,
    /// Density handling (incompressible keeps ρ = ρ0).
    pub density: DensityHandling,
    /// Step number and start time, for error reports.
    pub step: u64,
    /// Time at the start of the step (s).
    pub time: f64,
}

/// The new F from `dF/dt = L F` over Δt.
#[allow(non_snake_case)]
#[inline]
pub fn update_F(method: FUpdate, L: &Matrix3<f64>, F: &Matrix3<f64>, dt: f64) -> Matrix3<f64> {
    let I = Matrix3::identity();
    match method {
        FUpdate::ExplicitEuler => (I + L * dt) * F,
        FUpdate::Cayley => {
            let A = I - L * (0.5 * dt);
            let B = (I + L * (0.5 * dt)) * F;
            // (I − ΔtL/2) is invertible for Δt|L| < 2, which the CFL bound guarantees in practice;
            // a singular matrix yields NaN and is caught as non-finite below.
            A.lu()
                .solve(&B)
                .unwrap_or_else(|| Matrix3::from_element(f64::NAN))
        }
    }
}

/// Advances every marker. Returns the largest signal speed `max_p(|v_p| + c_p)` for the next
/// time step, or the first failure (lowest marker index, so the report is deterministic).
#[allow(non_snake_case)]
pub fn update_markers<const D: usize>(
    input: &MarkerUpdateInput<'_, D>,
    m: &mut Markers<D>,
) -> Result<f64, SolverError> {
    let inp = input;
    let Markers {
        x,
        F,
        rho,
        sigma,
        c,
        material,
        ..
    } = m;
    let material = &*material;
    let (first_error, speed) = x
        .par_iter_mut()
        .zip(F.par_iter_mut())
        .zip(rho.par_iter_mut())
        .zip(sigma.par_iter_mut())
        .zip(c.par_iter_mut())
        .enumerate()
        .map(|(i, ((((x, F), rho), sigma), c))| {
            let mat = &inp.materials[material[i] as usize];
            let region = inp.regions.iter().find(|(s, _)| s.contains(x));
            let (v, L) = match region {
                // Clamped markers keep their place but strain with the mesh gradient (zero inside
                // the clamp, whose cells all have the imposed velocity; non-zero only at its edge).
                // With L = 0 they stayed stress-free, and the root of a cantilever, where the
                // bending stress is largest, faced a spurious stress jump that drove it unstable.
                Some((_, v)) => (*v, interpolate(inp.mesh, inp.grad_v, x)),
                None => (
                    interpolate(inp.mesh, inp.v, x),
                    interpolate(inp.mesh, inp.grad_v, x),
                ),
            };
            let F_new = update_F(inp.f_update, &embed(&L), F, inp.dt);
            let x_new = match (inp.advection, region) {
                (_, Some(_)) | (MarkerAdvection::Euler, None) => *x + v * inp.dt,
                (MarkerAdvection::Midpoint, None) => {
                    let mid = *x + v * (0.5 * inp.dt);
                    *x + interpolate(inp.mesh, inp.v, &mid) * inp.dt
                }
            };
            let pos = || x.iter().copied().collect::<Vec<f64>>();
            let fail = |field: &'static str| SolverError::NonFiniteMarker {
                step: inp.step,
                time: inp.time,
                field,
                marker: i,
                position: pos(),
            };
            if !F_new.iter().all(|f| f.is_finite()) {
                return (Some((i, fail("deformation gradient F"))), 0.0);
            }
            if !x_new.iter().all(|f| f.is_finite()) {
                return (Some((i, fail("position x"))), 0.0);
            }
            let J = F_new.determinant();
            if J <= 0.0 {
                return (
                    Some((
                        i,
                        SolverError::NonPositiveJacobian {
                            step: inp.step,
                            time: inp.time,
                            marker: i,
                            position: pos(),
                            j: J,
                        },
                    )),
                    0.0,
                );
            }
            if let Some(c_min) = mat.hyperbolicity_margin(&F_new) {
                if c_min < SVK_MIN_STRETCH_SQUARED {
                    return (
                        Some((
                            i,
                            SolverError::LossOfHyperbolicity {
                                step: inp.step,
                                time: inp.time,
                                marker: i,
                                position: pos(),
                                c_min,
                            },
                        )),
                        0.0,
                    );
                }
            }
            let (r, s, cp) = derived_state::<D>(&F_new, mat, inp.density);
            if !(r.is_finite() && cp.is_finite() && s.iter().all(|v| v.is_finite())) {
                return (Some((i, fail("stress or density"))), 0.0);
            }
            *x = x_new;
            *F = F_new;
            *rho = r;
            *sigma = s;
            *c = cp;
            (None, v.norm() + cp)
        })
        .reduce(
            || (None, 0.0),
            |(ea, sa), (eb, sb)| {
                let e = match (ea, eb) {
                    (Some(a), Some(b)) => Some(if a.0 <= b.0 { a } else { b }),
                    (a, b) => a.or(b),
                };
                (e, sa.max(sb))
            },
        );
    match first_error {
        Some((_, e)) => Err(e),
        None => Ok(speed),
    }
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::*;

    /// Cayley keeps det F = 1 to round-off under a rigid spin; Euler grows it by (1 + ω²Δt²) per step.
    #[test]
    fn cayley_preserves_det_under_rotation_and_euler_does_not() {
        let w = 3.0;
        let L = Matrix3::new(0.0, -w, 0.0, w, 0.0, 0.0, 0.0, 0.0, 0.0);
        let dt = 0.01;
        let mut Fc = Matrix3::identity();
        let mut Fe = Matrix3::identity();
        for _ in 0..1000 {
            Fc = update_F(FUpdate::Cayley, &L, &Fc, dt);
            Fe = update_F(FUpdate::ExplicitEuler, &L, &Fe, dt);
        }
        assert!(
            (Fc.determinant() - 1.0).abs() < 1e-12,
            "{}",
            Fc.determinant()
        );
        let expected = (1.0 + (w * dt).powi(2)).powi(1000);
        assert!((Fe.determinant() - expected).abs() < 1e-9 * expected);
        assert!(Fe.determinant() > 1.09);
    }

    /// Multilinear interpolation reproduces an affine field exactly.
    #[test]
    fn interpolation_is_exact_for_affine_fields() {
        let mesh = Mesh::<2>::new(
            [5, 4],
            Vector::<2>::new(0.0, -1.0),
            Vector::<2>::new(0.2, 0.5),
        );
        let f: Vec<f64> = (0..mesh.len_pad)
            .map(|p| {
                let x = mesh.centre_of(p);
                1.0 + 2.0 * x[0] - 3.0 * x[1]
            })
            .collect();
        for x in [
            Vector::<2>::new(0.01, -0.99),
            Vector::<2>::new(0.55, 0.3),
            Vector::<2>::new(0.999, 0.999),
        ] {
            let exact = 1.0 + 2.0 * x[0] - 3.0 * x[1];
            assert!((interpolate(&mesh, &f, &x) - exact).abs() < 1e-12);
        }
    }
}
