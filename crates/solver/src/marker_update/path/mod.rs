//! Where a free marker (outside the fixed-velocity regions) reads v and L, and how it moves:
//! one type per rule ([`MarkerPath`]). `advection: euler` and `advection: midpoint` are the
//! scene's position options under AB2; under `verlet` the drift reads both v and L at the
//! midpoint of the path, whatever the advection option.

mod euler;
mod midpoint;
mod midpoint_path;

pub use euler::Euler;
pub use midpoint::Midpoint;
pub use midpoint_path::MidpointPath;

use super::kernel::{AxisStencil, MarkerKernelKind, MeshVelocity};
use crate::mesh::{Tensor, Vector};
use crate::scene::MarkerAdvection;

/// One rule for a free marker's v, L and new position over a step of Δt.
pub trait MarkerPath: Send + Sync + 'static {
    /// v and L for the marker at x (`stencil`: x's kernel stencil where the caller has it); by
    /// default both at x.
    #[inline(always)]
    fn sample<const D: usize, K: MarkerKernelKind>(
        f: &MeshVelocity<'_, D>,
        x: &Vector<D>,
        stencil: Option<&[AxisStencil; D]>,
        _dt: f64,
    ) -> (Vector<D>, Tensor<D>) {
        K::velocity_and_gradient(f, x, stencil)
    }

    /// The new position of the marker at x that [`MarkerPath::sample`] gave velocity v; by
    /// default `x + Δt v`.
    #[inline(always)]
    fn position<const D: usize, K: MarkerKernelKind>(
        _f: &MeshVelocity<'_, D>,
        x: &Vector<D>,
        v: &Vector<D>,
        dt: f64,
    ) -> Vector<D> {
        *x + v * dt
    }
}

/// A computation that needs the path rule as a type ([`dispatch`]).
pub trait WithMarkerPath {
    /// What the computation returns.
    type Output;
    /// Runs with rule `P`.
    fn run<P: MarkerPath>(self) -> Self::Output;
}

/// Runs `job` with the rule of `advection`, or of the `verlet` drift (`midpoint_path`): the one
/// place these are matched.
#[inline]
pub fn dispatch<W: WithMarkerPath>(
    advection: MarkerAdvection,
    midpoint_path: bool,
    job: W,
) -> W::Output {
    match (midpoint_path, advection) {
        (true, _) => job.run::<MidpointPath>(),
        (false, MarkerAdvection::Euler) => job.run::<Euler>(),
        (false, MarkerAdvection::Midpoint) => job.run::<Midpoint>(),
    }
}
