//! `advection: midpoint`: v and L at x for F, and the position with the velocity at the
//! midpoint, `x ← x + Δt v^{n+1}(x + Δt/2 v^{n+1}(x))`.

use super::MarkerPath;
use crate::marker_update::kernel::{MarkerKernelKind, MeshVelocity};
use crate::mesh::Vector;

/// The midpoint (RK2) position update.
pub struct Midpoint;

impl MarkerPath for Midpoint {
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
