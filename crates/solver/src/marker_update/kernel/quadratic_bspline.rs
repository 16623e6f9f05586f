//! `marker_kernel: quadratic_bspline`: quadratic B-splines centred on the cells for v, and L
//! their exact gradient (as B-spline MPM): consistent like `linear`, with a gradient continuous
//! in x, so a marker crossing a cell centre sees no jump.

use super::{AxisStencil, MarkerKernelKind};
use crate::mesh::round_clamped;
use crate::scene::MarkerKernel;

/// Quadratic B-splines and their gradient.
pub struct QuadraticBspline;

impl MarkerKernelKind for QuadraticBspline {
    const OPTION: MarkerKernel = MarkerKernel::QuadraticBspline;

    /// The nearest centre i, `ξ = s − i ∈ [−½, ½]`: weights `½(½ − ξ)²`, `¾ − ξ²`, `½(½ + ξ)²`
    /// on i − 1, i, i + 1.
    #[inline(always)]
    fn axis(s: f64, n_pad: usize, h: f64) -> AxisStencil {
        let i = round_clamped(s, 1.0, (n_pad - 2) as f64);
        let xi = (s - i).clamp(-0.5, 0.5);
        (
            i as usize - 1,
            3,
            [
                0.5 * (0.5 - xi).powi(2),
                0.75 - xi * xi,
                0.5 * (0.5 + xi).powi(2),
            ],
            [-(0.5 - xi) / h, -2.0 * xi / h, (0.5 + xi) / h],
        )
    }
}
