//! The `verlet` drift: v and L both at the midpoint of the path, `x_m = x + Δt/2 v^{n+½}(x)`,
//! then `x ← x + Δt v^{n+½}(x_m)` and F with `L(x_m)` (`scene::TimeIntegrator::Verlet`).

use super::MarkerPath;
use crate::marker_update::kernel::{AxisStencil, MarkerKernelKind, MeshVelocity};
use crate::mesh::{Tensor, Vector};

/// The drift along the path's midpoint.
pub struct MidpointPath;

impl MarkerPath for MidpointPath {
    #[inline(always)]
    fn sample<const D: usize, K: MarkerKernelKind>(
        f: &MeshVelocity<'_, D>,
        x: &Vector<D>,
        stencil: Option<&[AxisStencil; D]>,
        dt: f64,
    ) -> (Vector<D>, Tensor<D>) {
        let mid = *x + K::velocity(f, x, stencil) * (0.5 * dt);
        K::velocity_and_gradient(f, &mid, None)
    }
}
