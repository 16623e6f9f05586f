//! `marker_kernel: cell_central` (the default): v multilinear from the cell centres, and L the
//! multilinear interpolation of the cells' central differences (`marker_update::velocity_gradient`,
//! one-sided at a free surface), so the odd-even mode moves a marker without straining it.

use super::{linear, MarkerKernelKind, MeshVelocity, Stencil};
use crate::mesh::{Tensor, Vector};
use crate::scene::MarkerKernel;

/// The cell-centred gradient, read at the marker.
pub struct CellCentral;

impl MarkerKernelKind for CellCentral {
    const OPTION: MarkerKernel = MarkerKernel::CellCentral;

    /// The multilinear hat's stencil, which is what moves the marker (read only by the runtime
    /// helpers such as `kernel_stencil`: the update itself uses [`Stencil`]).
    #[inline(always)]
    fn axis(s: f64, n_pad: usize, h: f64) -> super::AxisStencil {
        linear::Linear::axis(s, n_pad, h)
    }

    #[inline(always)]
    fn velocity<const D: usize>(
        f: &MeshVelocity<'_, D>,
        x: &Vector<D>,
        _stencil: Option<&[super::AxisStencil; D]>,
    ) -> Vector<D> {
        Stencil::at(f.mesh, x).apply::<D, _>(f.v)
    }

    #[inline(always)]
    fn velocity_and_gradient<const D: usize>(
        f: &MeshVelocity<'_, D>,
        x: &Vector<D>,
        _stencil: Option<&[super::AxisStencil; D]>,
    ) -> (Vector<D>, Tensor<D>) {
        let at = Stencil::at(f.mesh, x);
        (at.apply::<D, _>(f.v), at.apply::<D, _>(f.grad_v))
    }

    #[inline(always)]
    fn advection_velocity<const D: usize>(f: &MeshVelocity<'_, D>, x: &Vector<D>) -> Vector<D> {
        Stencil::at(f.mesh, x).apply::<D, _>(f.v)
    }
}
