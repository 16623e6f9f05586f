//! `marker_kernel: linear`: multilinear hats on the cell centres for v, and L their exact
//! gradient (MPM's `Σ v_i ∇N_i`), so two markers change their separation as their F says; L
//! jumps where a marker crosses a cell centre (MPM's cell-crossing error).

use super::{AxisStencil, MarkerKernelKind, MeshVelocity, Stencil};
use crate::mesh::{floor_clamped, Vector};
use crate::scene::MarkerKernel;

/// Multilinear hats and their gradient.
pub struct Linear;

impl MarkerKernelKind for Linear {
    const OPTION: MarkerKernel = MarkerKernel::Linear;

    /// The lower centre i of the cell pair around s, weights `1 − f`, `f` (f = s − i).
    #[inline(always)]
    fn axis(s: f64, n_pad: usize, h: f64) -> AxisStencil {
        let i = floor_clamped(s, 1.0, (n_pad - 3) as f64);
        let f = (s - i).clamp(0.0, 1.0);
        (i as usize, 2, [1.0 - f, f, 0.0], [-1.0 / h, 1.0 / h, 0.0])
    }

    /// The multilinear interpolation (the same weights, summed as [`Stencil`] sums them).
    #[inline(always)]
    fn advection_velocity<const D: usize>(f: &MeshVelocity<'_, D>, x: &Vector<D>) -> Vector<D> {
        Stencil::at(f.mesh, x).apply::<D, _>(f.v)
    }
}
