//! Step 6, markers (docs/design.md §3, step 6; paper §3(2)): velocity and velocity gradient
//! interpolated to the markers, deformation gradient and position advanced, then `J`,
//! `ρ = ρ0/J`, `σ(F)`. Each option kind is a trait with one type per option in its own file,
//! matched once per update ([`update_markers`]):
//!
//! - `kernel/`: where v and `L_ij = ∂v_i/∂x_j` come from: `cell_central` (the default; v
//!   multilinear, L the interpolated central differences of `gradient.rs`, our choice), `linear`
//!   and `quadratic_bspline` (L the exact gradient of the kernel's v).
//! - `f_update/`: `dF/dt = L F` by Cayley `F ← (I − ΔtL/2)⁻¹ (I + ΔtL/2) F` (the default) or
//!   explicit Euler `F ← (I + ΔtL) F`.
//! - `path/`: the position, Euler `x ← x + Δt v^{n+1}(x)` (the default) or midpoint
//!   `x ← x + Δt v^{n+1}(x + ½Δt v^{n+1}(x))`, and the `verlet` drift, which reads v and L at
//!   the path's midpoint.

mod f_update;
mod gradient;
mod kernel;
mod path;

pub use f_update::{update_F_block, Cayley, ExplicitEuler, FUpdateKind, WithFUpdate};
pub use gradient::velocity_gradient;
pub use kernel::{
    interpolate, kernel_stencil, kernel_velocity, kernel_weight_gradient, stencil_node_gradient,
    stencil_velocity, stencil_velocity_only, stencil_weight_gradient, AxisStencil, CellCentral,
    Linear, MarkerKernelKind, MarkerStencil, MeshVelocity, QuadraticBspline, Stencil,
    WithMarkerKernel,
};
pub use path::{Euler, MarkerPath, Midpoint, MidpointPath, WithMarkerPath};

use std::marker::PhantomData;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Matrix3;
use rayon::prelude::*;

use crate::error::SolverError;
use crate::markers::{derived_state, Markers};
use crate::material::{Material, SVK_MIN_STRETCH_SQUARED};
use crate::mesh::{Mesh, Tensor, Vector};
use crate::scene::{FUpdate, MarkerAdvection, MarkerKernel, ValidShape};

/// Everything the marker update reads.
pub struct MarkerUpdateInput<'a, const D: usize> {
    /// Mesh.
    pub mesh: &'a Mesh<D>,
    /// New velocity v^{n+1}, padded, ghosts filled.
    pub v: &'a [Vector<D>],
    /// Its central gradient, padded (read with `marker_kernel: cell_central`).
    pub grad_v: &'a [Tensor<D>],
    /// Where the markers' L comes from.
    pub marker_kernel: MarkerKernel,
    /// With a kernel: each marker's stencil at its current position, where the adjoint force
    /// has just computed them (the same values [`kernel_stencil`] gives), or `None`.
    pub stencils: Option<&'a [MarkerStencil<D>]>,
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
    /// Take v and L at the midpoint of the marker's path, `x + Δt/2 v(x)`, for both the position
    /// and F (the `verlet` integrator's drift with the half-step velocity; overrides `advection`).
    pub midpoint_path: bool,
    /// `region_boundary: wall`: markers inside a fixed-velocity region move rigidly with it
    /// (`L = 0`, F kept).
    pub rigid_regions: bool,
    /// The density handling's marker density from ρ0 and J
    /// ([`crate::density::DensityRule::marker_density`]: `incompressible` keeps ρ = ρ0).
    pub marker_density: fn(f64, f64) -> f64,
    /// Step number and start time, for error reports.
    pub step: u64,
    /// Time at the start of the step (s).
    pub time: f64,
    /// For a part of a decomposed mesh: which compact cells the part owns. Only the markers in
    /// owned cells (by `Markers::cell`, the last sort's) count towards the signal speed and can
    /// fail the step; the others are the neighbours' copies, replaced after the step.
    pub owned: Option<&'a [bool]>,
}

/// Why one marker's update failed (the error itself is built afterwards, for the first one).
#[derive(Clone, Copy, Debug)]
enum Failure {
    NonFinite(&'static str),
    NonPositiveJacobian(f64),
    Hyperbolicity(f64),
}

/// A marker's new state: x, F, J, ρ, σ, c and its signal speed |v| + c.
type NewState<const D: usize> = (Vector<D>, Matrix3<f64>, f64, f64, Tensor<D>, f64, f64);

/// One marker's update from x and F (unchanged on failure), with the kernel `K`, the F update
/// `U` and the path rule `P` as types.
#[allow(non_snake_case)]
#[inline(always)]
fn update_one<const D: usize, K: MarkerKernelKind, U: FUpdateKind, P: MarkerPath>(
    inp: &MarkerUpdateInput<'_, D>,
    mat: &Material,
    x: &Vector<D>,
    F: &Matrix3<f64>,
    stencil: Option<&[AxisStencil; D]>,
) -> Result<NewState<D>, Failure> {
    let f = MeshVelocity {
        mesh: inp.mesh,
        v: inp.v,
        grad_v: inp.grad_v,
    };
    let region = inp.regions.iter().find(|(s, _)| s.contains(x));
    // Clamped markers keep their place: they move with the region's velocity. With
    // `region_boundary: cells` they strain with the mesh gradient at x (zero inside the clamp,
    // whose cells all have the imposed velocity; non-zero only at its edge): with L = 0 there
    // and no wall image, the root of a cantilever faced a spurious stress jump that drove it
    // unstable. With `wall` the region cells image the free side, and the markers inside are
    // rigid (L = 0).
    let (v, L, x_new) = match region {
        None => {
            let (v, L) = P::sample::<D, K>(&f, x, stencil, inp.dt);
            (v, L, P::position::<D, K>(&f, x, &v, inp.dt))
        }
        Some((_, vr)) => {
            let L = if inp.rigid_regions {
                Tensor::<D>::zeros()
            } else {
                K::velocity_and_gradient(&f, x, stencil).1
            };
            (*vr, L, *x + vr * inp.dt)
        }
    };
    let F_new = update_F_block::<D, U>(&L, F, inp.dt);
    if !F_new.iter().all(|f| f.is_finite()) {
        return Err(Failure::NonFinite("deformation gradient F"));
    }
    if !x_new.iter().all(|f| f.is_finite()) {
        return Err(Failure::NonFinite("position x"));
    }
    let J = F_new.determinant();
    if J <= 0.0 {
        return Err(Failure::NonPositiveJacobian(J));
    }
    if let Some(c_min) = mat.hyperbolicity_margin(&F_new) {
        if c_min < SVK_MIN_STRETCH_SQUARED {
            return Err(Failure::Hyperbolicity(c_min));
        }
    }
    let (r, s, cp) = derived_state::<D>(&F_new, J, mat, inp.marker_density);
    if !(r.is_finite() && cp.is_finite() && s.iter().all(|v| v.is_finite())) {
        return Err(Failure::NonFinite("stress or density"));
    }
    Ok((x_new, F_new, J, r, s, cp, v.norm() + cp))
}

/// Advances every marker. Returns the largest signal speed `max_p(|v_p| + c_p)` for the next
/// time step, or the first failure (lowest marker index, so the report is deterministic).
pub fn update_markers<const D: usize>(
    input: &MarkerUpdateInput<'_, D>,
    m: &mut Markers<D>,
) -> Result<f64, SolverError> {
    input.marker_kernel.dispatch(ByKernel { inp: input, m })
}

/// [`update_markers`] on its way to the types: the kernel next.
struct ByKernel<'a, 'b, const D: usize> {
    inp: &'a MarkerUpdateInput<'b, D>,
    m: &'a mut Markers<D>,
}

impl<const D: usize> WithMarkerKernel for ByKernel<'_, '_, D> {
    type Output = Result<f64, SolverError>;
    fn run<K: MarkerKernelKind>(self) -> Self::Output {
        let f_update = self.inp.f_update;
        f_update.dispatch(ByUpdate::<D, K> {
            inp: self.inp,
            m: self.m,
            kernel: PhantomData,
        })
    }
}

/// [`update_markers`] with its kernel: the F update next.
struct ByUpdate<'a, 'b, const D: usize, K> {
    inp: &'a MarkerUpdateInput<'b, D>,
    m: &'a mut Markers<D>,
    kernel: PhantomData<fn() -> K>,
}

impl<const D: usize, K: MarkerKernelKind> WithFUpdate for ByUpdate<'_, '_, D, K> {
    type Output = Result<f64, SolverError>;
    fn run<U: FUpdateKind>(self) -> Self::Output {
        let (advection, midpoint_path) = (self.inp.advection, self.inp.midpoint_path);
        path::dispatch(
            advection,
            midpoint_path,
            ByPath::<D, K, U> {
                inp: self.inp,
                m: self.m,
                kinds: PhantomData,
            },
        )
    }
}

/// [`update_markers`] with its kernel and F update: the path rule next.
struct ByPath<'a, 'b, const D: usize, K, U> {
    inp: &'a MarkerUpdateInput<'b, D>,
    m: &'a mut Markers<D>,
    kinds: PhantomData<fn() -> (K, U)>,
}

impl<const D: usize, K: MarkerKernelKind, U: FUpdateKind> WithMarkerPath
    for ByPath<'_, '_, D, K, U>
{
    type Output = Result<f64, SolverError>;
    fn run<P: MarkerPath>(self) -> Self::Output {
        update_typed::<D, K, U, P>(self.inp, self.m)
    }
}

/// [`update_markers`] with every option a type.
#[allow(non_snake_case)]
fn update_typed<const D: usize, K: MarkerKernelKind, U: FUpdateKind, P: MarkerPath>(
    inp: &MarkerUpdateInput<'_, D>,
    m: &mut Markers<D>,
) -> Result<f64, SolverError> {
    let Markers {
        x,
        F,
        V0,
        volume,
        rho,
        sigma,
        c,
        material,
        cell,
        ..
    } = m;
    let (material, V0, cell) = (&*material, &*V0, &*cell);
    let owned = |i: usize| inp.owned.is_none_or(|o| o[cell[i] as usize]);
    let first_failure = AtomicUsize::new(usize::MAX);
    let speed = x
        .par_iter_mut()
        .zip(F.par_iter_mut())
        .zip(rho.par_iter_mut())
        .zip(sigma.par_iter_mut())
        .zip(c.par_iter_mut())
        .zip(volume.par_iter_mut())
        .enumerate()
        .map(|(i, (((((x, F), rho), sigma), c), vol))| {
            let mat = &inp.materials[material[i] as usize];
            let stencil = inp.stencils.map(|s| &s[i].0);
            match update_one::<D, K, U, P>(inp, mat, x, F, stencil) {
                Ok((x_new, F_new, J, r, s, cp, speed)) => {
                    *x = x_new;
                    *F = F_new;
                    *vol = J * V0[i];
                    *rho = r;
                    *sigma = s;
                    *c = cp;
                    if owned(i) {
                        speed
                    } else {
                        0.0
                    }
                }
                Err(_) => {
                    if owned(i) {
                        first_failure.fetch_min(i, Ordering::Relaxed);
                    }
                    0.0
                }
            }
        })
        .reduce(|| 0.0, f64::max);
    let i = first_failure.into_inner();
    if i == usize::MAX {
        return Ok(speed);
    }
    // The failed marker kept its state: evaluate it again for the report.
    let mat = &inp.materials[material[i] as usize];
    let stencil = inp.stencils.map(|s| &s[i].0);
    let failure = update_one::<D, K, U, P>(inp, mat, &x[i], &F[i], stencil)
        .expect_err("the marker failed on the same input");
    let position = x[i].iter().copied().collect();
    Err(failure.into_error(inp.step, inp.time, i, position))
}

impl Failure {
    /// The solver error for marker `marker` at `position` failing this way in step `step` at
    /// time `time`.
    fn into_error(self, step: u64, time: f64, marker: usize, position: Vec<f64>) -> SolverError {
        match self {
            Failure::NonFinite(field) => SolverError::NonFiniteMarker {
                step,
                time,
                field,
                marker,
                position,
            },
            Failure::NonPositiveJacobian(j) => SolverError::NonPositiveJacobian {
                step,
                time,
                marker,
                position,
                j,
            },
            Failure::Hyperbolicity(c_min) => SolverError::LossOfHyperbolicity {
                step,
                time,
                marker,
                position,
                c_min,
            },
        }
    }
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::*;
    use crate::markers::embed;

    /// The full 3×3 update of `dF/dt = L F`, written out as the reference.
    fn full_update(method: FUpdate, L: &Matrix3<f64>, F: &Matrix3<f64>, dt: f64) -> Matrix3<f64> {
        let I = Matrix3::identity();
        match method {
            FUpdate::ExplicitEuler => (I + L * dt) * F,
            FUpdate::Cayley => {
                (I - L * (0.5 * dt)).try_inverse().expect("invertible") * ((I + L * (0.5 * dt)) * F)
            }
        }
    }

    /// `F_p` after n steps of a constant L with update `U`.
    fn repeat<U: FUpdateKind>(L: &Matrix3<f64>, dt: f64, n: usize) -> Matrix3<f64> {
        (0..n).fold(Matrix3::identity(), |F, _| {
            update_F_block::<3, U>(L, &F, dt)
        })
    }

    /// The D×D block update agrees with the full 3×3 one on the embedded gradient, for a general
    /// (not block-structured) F, in 1D, 2D and 3D, with both methods.
    #[test]
    fn block_update_matches_full_update() {
        fn check<const D: usize, U: FUpdateKind>() {
            let L = Tensor::<D>::from_fn(|i, j| 0.3 * (i as f64 + 1.0) - 0.7 * j as f64 + 0.11);
            let F = Matrix3::new(1.1, 0.2, -0.1, 0.05, 0.9, 0.3, -0.2, 0.1, 1.2);
            let block = update_F_block::<D, U>(&L, &F, 0.05);
            let full = full_update(U::OPTION, &embed(&L), &F, 0.05);
            assert!(
                (block - full).norm() < 1e-14,
                "{D}D {:?}: {block} vs {full}",
                U::OPTION
            );
        }
        check::<1, Cayley>();
        check::<2, Cayley>();
        check::<3, Cayley>();
        check::<1, ExplicitEuler>();
        check::<2, ExplicitEuler>();
        check::<3, ExplicitEuler>();
    }

    /// Cayley keeps det F = 1 to round-off under a rigid spin; Euler grows it by (1 + ω²Δt²) per step.
    #[test]
    fn cayley_preserves_det_under_rotation_and_euler_does_not() {
        let w = 3.0;
        let L = Matrix3::new(0.0, -w, 0.0, w, 0.0, 0.0, 0.0, 0.0, 0.0);
        let dt = 0.01;
        let Fc = repeat::<Cayley>(&L, dt, 1000);
        let Fe = repeat::<ExplicitEuler>(&L, dt, 1000);
        assert!(
            (Fc.determinant() - 1.0).abs() < 1e-12,
            "{}",
            Fc.determinant()
        );
        let expected = (1.0 + (w * dt).powi(2)).powi(1000);
        assert!((Fe.determinant() - expected).abs() < 1e-9 * expected);
        assert!(Fe.determinant() > 1.09);
    }

    /// Each dispatch reaches the type of its option: the kernels, the F updates, the path rules.
    #[test]
    fn dispatch_reaches_the_option_type() {
        struct Kernel;
        impl WithMarkerKernel for Kernel {
            type Output = MarkerKernel;
            fn run<K: MarkerKernelKind>(self) -> MarkerKernel {
                K::OPTION
            }
        }
        for k in [
            MarkerKernel::CellCentral,
            MarkerKernel::Linear,
            MarkerKernel::QuadraticBspline,
        ] {
            assert_eq!(k.dispatch(Kernel), k);
        }
        struct Update;
        impl WithFUpdate for Update {
            type Output = FUpdate;
            fn run<U: FUpdateKind>(self) -> FUpdate {
                U::OPTION
            }
        }
        for u in [FUpdate::Cayley, FUpdate::ExplicitEuler] {
            assert_eq!(u.dispatch(Update), u);
        }
        struct Path;
        impl WithMarkerPath for Path {
            type Output = &'static str;
            fn run<P: MarkerPath>(self) -> &'static str {
                std::any::type_name::<P>().rsplit("::").next().unwrap()
            }
        }
        use MarkerAdvection::{Euler as E, Midpoint as M};
        assert_eq!(path::dispatch(E, false, Path), "Euler");
        assert_eq!(path::dispatch(M, false, Path), "Midpoint");
        assert_eq!(path::dispatch(E, true, Path), "MidpointPath");
        assert_eq!(path::dispatch(M, true, Path), "MidpointPath");
    }
}
