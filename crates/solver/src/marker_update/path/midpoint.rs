//! `advection: midpoint`: v and L at x for F, and the position with the velocity at the
//! midpoint, `x ← x + Δt v^{n+1}(x + Δt/2 v^{n+1}(x))`.

use super::MarkerPath;
use crate::marker_update::kernel::{AxisStencil, MarkerKernelKind, MeshVelocity};
use crate::mesh::{Tensor, Vector};

/// The midpoint (RK2) position update.
pub struct Midpoint;

impl MarkerPath for Midpoint {
    #[inline(always)]
    fn sample<const D: usize, K: MarkerKernelKind>(
        f: &MeshVelocity<'_, D>,
        x: &Vector<D>,
        stencil: Option<&[AxisStencil; D]>,
        _dt: f64,
    ) -> (Vector<D>, Tensor<D>) {
        K::velocity_and_gradient(f, x, stencil)
    }

    #[inline(always)]
    fn position<const D: usize, K: MarkerKernelKind>(
        f: &MeshVelocity<'_, D>,
        x: &Vector<D>,
        v: &Vector<D>,
        dt: f64,
    ) -> Vector<D> {
        let mid = *x + v * (0.5 * dt);
        *x + K::advection_velocity(f, &mid) * dt
    }
}
