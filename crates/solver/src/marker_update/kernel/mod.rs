//! Step 6's interpolation to a marker: the multilinear stencil of the cell centres and the marker
//! kernels' stencils (linear, quadratic B-spline) with their weight gradients.

use crate::mesh::{floor_clamped, round_clamped, Mesh, Tensor, Vector, GHOST};
use crate::scene::MarkerKernel;

/// Multilinear interpolation weights: the lower padded corner and the fractions per axis.
#[inline]
fn locate<const D: usize>(mesh: &Mesh<D>, x: &Vector<D>) -> ([usize; D], [f64; D]) {
    let mut base = [0usize; D];
    let mut frac = [0.0; D];
    for d in 0..D {
        // Global index space, then the part's offset (exact: the mesh-part results are bitwise
        // the whole mesh's).
        let s = (x[d] - mesh.origin[d]) / mesh.h[d] - 0.5 + GHOST as f64 - mesh.offset[d] as f64;
        let i = floor_clamped(s, 1.0, (mesh.n_pad[d] - 3) as f64);
        base[d] = i as usize;
        frac[d] = (s - i).clamp(0.0, 1.0);
    }
    (base, frac)
}

/// The 2^D cells and multilinear weights of a point (the first `1 << D` entries are used), so
/// that several fields interpolate at one point with one search.
#[derive(Clone, Copy, Debug)]
pub struct Stencil {
    cells: [usize; 8],
    weights: [f64; 8],
}

impl Stencil {
    /// The stencil of x on the padded mesh.
    #[inline(always)]
    pub fn at<const D: usize>(mesh: &Mesh<D>, x: &Vector<D>) -> Self {
        let (base, frac) = locate(mesh, x);
        let p0 = mesh.ravel(base);
        let mut st = Stencil {
            cells: [p0; 8],
            weights: [0.0; 8],
        };
        for corner in 0..(1usize << D) {
            let mut w = 1.0;
            let mut p = p0;
            for d in 0..D {
                if corner >> d & 1 == 1 {
                    w *= frac[d];
                    p += mesh.stride[d];
                } else {
                    w *= 1.0 - frac[d];
                }
            }
            st.cells[corner] = p;
            st.weights[corner] = w;
        }
        st
    }

    /// The interpolated value of a padded cell-centred field.
    #[inline]
    pub fn apply<const D: usize, T>(&self, field: &[T]) -> T
    where
        T: Copy + std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>,
    {
        let mut acc = field[self.cells[0]] * self.weights[0];
        for corner in 1..(1usize << D) {
            acc = acc + field[self.cells[corner]] * self.weights[corner];
        }
        acc
    }
}

/// One axis of a point's kernel stencil ([`AxisStencil`]).
#[inline]
fn axis_stencil(kernel: MarkerKernel, s: f64, n_pad: usize, h: f64) -> AxisStencil {
    match kernel {
        MarkerKernel::QuadraticBspline => {
            // Nearest centre i, ξ ∈ [−½, ½]: weights ½(½ − ξ)², ¾ − ξ², ½(½ + ξ)².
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
        _ => {
            let i = floor_clamped(s, 1.0, (n_pad - 3) as f64);
            let f = (s - i).clamp(0.0, 1.0);
            (i as usize, 2, [1.0 - f, f, 0.0], [-1.0 / h, 1.0 / h, 0.0])
        }
    }
}

/// One axis of a point's kernel stencil: the first padded index, the node count (2 or 3), and
/// the weights and their x-derivatives.
pub type AxisStencil = (usize, usize, [f64; 3], [f64; 3]);

/// What the kernel adjoint reads of one marker, computed once per force evaluation: its kernel
/// stencil, its volume `V_p = J_p V0_p`, and whether it is rigid (inside a region wall). The
/// marker update reads the stencil again where the markers have not moved since.
pub type MarkerStencil<const D: usize> = ([AxisStencil; D], f64, bool);

/// Per-axis stencils of x for a kernel (`locate`'s index space).
#[inline]
pub fn kernel_stencil<const D: usize>(
    kernel: MarkerKernel,
    mesh: &Mesh<D>,
    x: &Vector<D>,
) -> [AxisStencil; D] {
    std::array::from_fn(|d| {
        let s = (x[d] - mesh.origin[d]) / mesh.h[d] - 0.5 + GHOST as f64 - mesh.offset[d] as f64;
        axis_stencil(kernel, s, mesh.n_pad[d], mesh.h[d])
    })
}

/// The x_j-derivative of a tensor-product weight at stencil node `node`.
#[inline]
fn weight_derivative<const D: usize>(st: &[AxisStencil; D], node: &[usize; D], j: usize) -> f64 {
    (0..D)
        .map(|d| {
            if d == j {
                st[d].3[node[d]]
            } else {
                st[d].2[node[d]]
            }
        })
        .product()
}

/// Velocity and its gradient `L_ij = ∂v_i/∂x_j` at x from a kernel's weights (`linear`:
/// multilinear; `quadratic_bspline`), so that L is the exact derivative of the velocity that
/// moves the marker.
#[inline]
pub fn kernel_velocity<const D: usize>(
    kernel: MarkerKernel,
    mesh: &Mesh<D>,
    v: &[Vector<D>],
    x: &Vector<D>,
) -> (Vector<D>, Tensor<D>) {
    stencil_velocity(&kernel_stencil(kernel, mesh, x), mesh, v)
}

/// [`kernel_velocity`] from the point's stencil ([`kernel_stencil`]).
#[inline]
pub fn stencil_velocity<const D: usize>(
    st: &[AxisStencil; D],
    mesh: &Mesh<D>,
    v: &[Vector<D>],
) -> (Vector<D>, Tensor<D>) {
    let count: usize = st.iter().map(|a| a.1).product();
    let (mut vel, mut l) = (Vector::<D>::zeros(), Tensor::<D>::zeros());
    // The nodes in lexicographic order, axis 0 fastest, counted like an odometer (not by
    // dividing a running index by the node counts: integer divisions were most of this loop).
    let mut node = [0usize; D];
    for _ in 0..count {
        let mut p = 0usize;
        for d in 0..D {
            p += (st[d].0 + node[d]) * mesh.stride[d];
        }
        let mut w = 1.0;
        for d in 0..D {
            w *= st[d].2[node[d]];
        }
        vel += v[p] * w;
        for j in 0..D {
            let dw = weight_derivative(st, &node, j);
            for i in 0..D {
                l[(i, j)] += v[p][i] * dw;
            }
        }
        for d in 0..D {
            node[d] += 1;
            if node[d] < st[d].1 {
                break;
            }
            node[d] = 0;
        }
    }
    (vel, l)
}

/// The gradient at x of the kernel weight of the padded cell `cell` (indices per axis), or None
/// when the cell is not in x's stencil: [`kernel_velocity`]'s L transposed, cell by cell (the
/// adjoint force of `stress_force`).
#[inline]
pub fn kernel_weight_gradient<const D: usize>(
    kernel: MarkerKernel,
    mesh: &Mesh<D>,
    x: &Vector<D>,
    cell: [usize; D],
) -> Option<Vector<D>> {
    stencil_weight_gradient(&kernel_stencil(kernel, mesh, x), cell)
}

/// [`kernel_weight_gradient`] from the point's stencil ([`kernel_stencil`]), for a caller that
/// visits one point from several cells.
#[inline]
pub fn stencil_weight_gradient<const D: usize>(
    st: &[AxisStencil; D],
    cell: [usize; D],
) -> Option<Vector<D>> {
    let mut node = [0usize; D];
    for d in 0..D {
        if cell[d] < st[d].0 || cell[d] >= st[d].0 + st[d].1 {
            return None;
        }
        node[d] = cell[d] - st[d].0;
    }
    Some(stencil_node_gradient(st, &node))
}

/// The gradient of the kernel weight of stencil node `node` (per axis, `0..count`).
#[inline(always)]
pub fn stencil_node_gradient<const D: usize>(
    st: &[AxisStencil; D],
    node: &[usize; D],
) -> Vector<D> {
    Vector::<D>::from_fn(|j, _| weight_derivative(st, node, j))
}

/// Multilinear interpolation of a padded cell-centred field at x.
#[inline]
pub fn interpolate<const D: usize, T>(mesh: &Mesh<D>, field: &[T], x: &Vector<D>) -> T
where
    T: Copy + std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>,
{
    Stencil::at(mesh, x).apply::<D, T>(field)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Multilinear interpolation reproduces an affine field exactly.
    #[test]
    fn interpolation_is_exact_for_affine_fields() {
        let mesh = Mesh::<2>::new(
            [5, 4],
            Vector::<2>::new(0.0, -1.0),
            Vector::<2>::new(0.2, 0.5),
        );
        let f: Vec<f64> = (0..mesh.len_pad)
            .map(|p| {
                let x = mesh.centre_of(p);
                1.0 + 2.0 * x[0] - 3.0 * x[1]
            })
            .collect();
        for x in [
            Vector::<2>::new(0.01, -0.99),
            Vector::<2>::new(0.55, 0.3),
            Vector::<2>::new(0.999, 0.999),
        ] {
            let exact = 1.0 + 2.0 * x[0] - 3.0 * x[1];
            assert!((interpolate(&mesh, &f, &x) - exact).abs() < 1e-12);
        }
    }
}
