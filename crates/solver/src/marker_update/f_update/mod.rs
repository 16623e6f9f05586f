//! `dF/dt = L F` over one step, one type per `f_update` option ([`FUpdateKind`]): `cayley`,
//! `explicit_euler`. Both are `F ← M F` with a step matrix M that is the identity outside the
//! D×D block of a D-dimensional run, so only the first D rows of F change.

mod cayley;
mod explicit_euler;

pub use cayley::Cayley;
pub use explicit_euler::ExplicitEuler;

use nalgebra::Matrix3;

use crate::mesh::Tensor;
use crate::scene::FUpdate;

/// One `f_update` option: the step matrix M of `F ← M F`.
pub trait FUpdateKind: Send + Sync + 'static {
    /// The scene option this type is.
    const OPTION: FUpdate;
    /// M for the velocity gradient L (its D×D block) over Δt; NaN where M does not exist.
    #[allow(non_snake_case)]
    fn step_matrix<const D: usize>(L: &Tensor<D>, dt: f64) -> Tensor<D>;
}

/// A computation that needs the F update as a type ([`FUpdate::dispatch`]).
pub trait WithFUpdate {
    /// What the computation returns.
    type Output;
    /// Runs with F update `U`.
    fn run<U: FUpdateKind>(self) -> Self::Output;
}

impl FUpdate {
    /// Runs `job` with this update's type: the one place the option is matched.
    #[inline]
    pub fn dispatch<W: WithFUpdate>(self, job: W) -> W::Output {
        match self {
            FUpdate::Cayley => job.run::<Cayley>(),
            FUpdate::ExplicitEuler => job.run::<ExplicitEuler>(),
        }
    }
}

/// `F ← M F` for a velocity gradient with only its D×D block non-zero (the embedded L of a
/// D-dimensional run), at a D×D inverse's cost.
#[allow(non_snake_case)]
#[inline(always)]
pub fn update_F_block<const D: usize, U: FUpdateKind>(
    L: &Tensor<D>,
    F: &Matrix3<f64>,
    dt: f64,
) -> Matrix3<f64> {
    let M = U::step_matrix(L, dt);
    let mut out = *F;
    for i in 0..D {
        for j in 0..3 {
            let mut acc = 0.0;
            for k in 0..D {
                acc += M[(i, k)] * F[(k, j)];
            }
            out[(i, j)] = acc;
        }
    }
    out
}
