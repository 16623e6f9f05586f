//! `advection: euler` (the default): v and L at x, `x ← x + Δt v^{n+1}(x)`.

use super::MarkerPath;
use crate::marker_update::kernel::{AxisStencil, MarkerKernelKind, MeshVelocity};
use crate::mesh::{Tensor, Vector};

/// The forward Euler position update.
pub struct Euler;

impl MarkerPath for Euler {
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
        _f: &MeshVelocity<'_, D>,
        x: &Vector<D>,
        v: &Vector<D>,
        dt: f64,
    ) -> Vector<D> {
        *x + v * dt
    }
}
