//! Step 6's interpolation to a marker: the multilinear stencil of the cell centres, and the
//! marker kernels, one type per `marker_kernel` option ([`MarkerKernelKind`]): `cell_central`,
//! `linear`, `quadratic_bspline`, with their weight gradients. A kernel is chosen once per pass
//! ([`MarkerKernel::dispatch`]), so the loops over markers are compiled per kernel.

mod cell_central;
mod linear;
mod quadratic_bspline;

pub use cell_central::CellCentral;
pub use linear::Linear;
pub use quadratic_bspline::QuadraticBspline;

use crate::mesh::{floor_clamped, Mesh, Tensor, Vector, GHOST};
use crate::scene::MarkerKernel;

/// What a kernel reads of the mesh: the padded velocity with its ghosts (extended into the band
/// for `linear` and `quadratic_bspline`) and, for `cell_central`, its cell gradient.
#[derive(Clone, Copy)]
pub struct MeshVelocity<'a, const D: usize> {
    /// The mesh.
    pub mesh: &'a Mesh<D>,
    /// Velocity, padded.
    pub v: &'a [Vector<D>],
    /// Its cell gradient, padded (read by `cell_central` only).
    pub grad_v: &'a [Tensor<D>],
}

/// One `marker_kernel` option: how a marker reads v and `L = ∇v` from the mesh.
pub trait MarkerKernelKind: Send + Sync + 'static {
    /// The scene option this type is.
    const OPTION: MarkerKernel;

    /// One axis of the kernel stencil at the padded index coordinate `s` (cell centres at
    /// integers) on an axis of `n_pad` cells of width `h`.
    fn axis(s: f64, n_pad: usize, h: f64) -> AxisStencil;

    /// The per-axis stencils of x.
    #[inline(always)]
    fn stencil<const D: usize>(mesh: &Mesh<D>, x: &Vector<D>) -> [AxisStencil; D] {
        std::array::from_fn(|d| Self::axis(index_coordinate(mesh, x, d), mesh.n_pad[d], mesh.h[d]))
    }

    /// The velocity at x; `stencil`: x's stencil where the caller has it.
    #[inline(always)]
    fn velocity<const D: usize>(
        f: &MeshVelocity<'_, D>,
        x: &Vector<D>,
        stencil: Option<&[AxisStencil; D]>,
    ) -> Vector<D> {
        match stencil {
            Some(st) => stencil_velocity_only(st, f.mesh, f.v),
            None => stencil_velocity_only(&Self::stencil(f.mesh, x), f.mesh, f.v),
        }
    }

    /// The velocity and its gradient `L_ij = ∂v_i/∂x_j` at x, L the exact derivative of the
    /// velocity that moves the marker; `stencil`: x's stencil where the caller has it.
    #[inline(always)]
    fn velocity_and_gradient<const D: usize>(
        f: &MeshVelocity<'_, D>,
        x: &Vector<D>,
        stencil: Option<&[AxisStencil; D]>,
    ) -> (Vector<D>, Tensor<D>) {
        match stencil {
            Some(st) => stencil_velocity(st, f.mesh, f.v),
            None => stencil_velocity(&Self::stencil(f.mesh, x), f.mesh, f.v),
        }
    }

    /// The velocity `advection: midpoint` reads at the midpoint of a marker's path.
    #[inline(always)]
    fn advection_velocity<const D: usize>(f: &MeshVelocity<'_, D>, x: &Vector<D>) -> Vector<D> {
        Self::velocity(f, x, None)
    }
}

/// A computation that needs the marker kernel as a type ([`MarkerKernel::dispatch`]).
pub trait WithMarkerKernel {
    /// What the computation returns.
    type Output;
    /// Runs with kernel `K`.
    fn run<K: MarkerKernelKind>(self) -> Self::Output;
}

impl MarkerKernel {
    /// Runs `job` with this kernel's type: the one place the option is matched.
    #[inline]
    pub fn dispatch<W: WithMarkerKernel>(self, job: W) -> W::Output {
        match self {
            MarkerKernel::CellCentral => job.run::<CellCentral>(),
            MarkerKernel::Linear => job.run::<Linear>(),
            MarkerKernel::QuadraticBspline => job.run::<QuadraticBspline>(),
        }
    }
}

/// The padded index coordinate of x on axis d (cell centres at integers), in the global index
/// space shifted by the part's offset (exact: a mesh part's results are bitwise the whole
/// mesh's).
#[inline(always)]
fn index_coordinate<const D: usize>(mesh: &Mesh<D>, x: &Vector<D>, d: usize) -> f64 {
    (x[d] - mesh.origin[d]) / mesh.h[d] - 0.5 + GHOST as f64 - mesh.offset[d] as f64
}

/// Multilinear interpolation weights: the lower padded corner and the fractions per axis.
#[inline]
fn locate<const D: usize>(mesh: &Mesh<D>, x: &Vector<D>) -> ([usize; D], [f64; D]) {
    let mut base = [0usize; D];
    let mut frac = [0.0; D];
    for d in 0..D {
        let s = index_coordinate(mesh, x, d);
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

/// One axis of a point's kernel stencil: the first padded index, the node count (2 or 3), and
/// the weights and their x-derivatives.
pub type AxisStencil = (usize, usize, [f64; 3], [f64; 3]);

/// What the kernel adjoint reads of one marker, computed once per force evaluation: its kernel
/// stencil, its volume `V_p = J_p V0_p`, and whether it is rigid (inside a region wall). The
/// marker update reads the stencil again where the markers have not moved since.
pub type MarkerStencil<const D: usize> = ([AxisStencil; D], f64, bool);

/// Per-axis stencils of x for a kernel chosen at run time ([`MarkerKernelKind::stencil`]).
pub fn kernel_stencil<const D: usize>(
    kernel: MarkerKernel,
    mesh: &Mesh<D>,
    x: &Vector<D>,
) -> [AxisStencil; D] {
    struct Job<'a, const D: usize>(&'a Mesh<D>, &'a Vector<D>);
    impl<const D: usize> WithMarkerKernel for Job<'_, D> {
        type Output = [AxisStencil; D];
        fn run<K: MarkerKernelKind>(self) -> [AxisStencil; D] {
            K::stencil(self.0, self.1)
        }
    }
    kernel.dispatch(Job(mesh, x))
}

/// Visits the nodes of a stencil in lexicographic order, axis 0 fastest, with each node's
/// padded cell and weight: counted like an odometer (not by dividing a running index by the node
/// counts: integer divisions were most of this loop).
#[inline(always)]
fn for_each_node<const D: usize>(
    st: &[AxisStencil; D],
    mesh: &Mesh<D>,
    mut visit: impl FnMut(usize, &[usize; D], f64),
) {
    let count: usize = st.iter().map(|a| a.1).product();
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
        visit(p, &node, w);
        for d in 0..D {
            node[d] += 1;
            if node[d] < st[d].1 {
                break;
            }
            node[d] = 0;
        }
    }
}

/// The velocity alone at a point from its stencil: [`stencil_velocity`]'s v, the same bits.
#[inline]
pub fn stencil_velocity_only<const D: usize>(
    st: &[AxisStencil; D],
    mesh: &Mesh<D>,
    v: &[Vector<D>],
) -> Vector<D> {
    let mut vel = Vector::<D>::zeros();
    for_each_node(st, mesh, |p, _, w| vel += v[p] * w);
    vel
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

/// Velocity and its gradient `L_ij = ∂v_i/∂x_j` at x from the weights of a kernel chosen at run
/// time (`cell_central` reads as `linear`), L the exact derivative of the velocity.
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
    let (mut vel, mut l) = (Vector::<D>::zeros(), Tensor::<D>::zeros());
    for_each_node(st, mesh, |p, node, w| {
        vel += v[p] * w;
        for j in 0..D {
            let dw = weight_derivative(st, node, j);
            for i in 0..D {
                l[(i, j)] += v[p][i] * dw;
            }
        }
    });
    (vel, l)
}

/// The gradient at x of the kernel weight of the padded cell `cell` (indices per axis), or None
/// when the cell is not in x's stencil: [`kernel_velocity`]'s L transposed, cell by cell (the
/// adjoint force of `stress_force`).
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

    /// The velocity alone has the bits of the velocity with its gradient, for each kernel, at
    /// points over a 2D mesh with a smooth non-affine field; `linear`'s gradient is the
    /// derivative of its velocity (a central difference of it, away from the cell centres).
    #[test]
    fn velocity_alone_is_the_velocity_with_its_gradient() {
        fn check<K: MarkerKernelKind>() {
            let mesh = Mesh::<2>::new([6, 5], Vector::<2>::zeros(), Vector::<2>::new(0.1, 0.12));
            let v: Vec<Vector<2>> = (0..mesh.len_pad)
                .map(|p| {
                    let x = mesh.centre_of(p);
                    Vector::<2>::new((3.0 * x[1]).sin(), (2.0 * x[0] + 0.4).cos())
                })
                .collect();
            let f = MeshVelocity {
                mesh: &mesh,
                v: &v,
                grad_v: &[],
            };
            for i in 0..50 {
                let x = Vector::<2>::new(
                    0.6 * (i as f64 * 0.618_034).fract(),
                    0.6 * (i as f64 * 0.414_214).fract(),
                );
                let alone = K::velocity(&f, &x, None);
                let (with, l) = K::velocity_and_gradient(&f, &x, None);
                let st = K::stencil(&mesh, &x);
                assert_eq!(alone.map(f64::to_bits), with.map(f64::to_bits), "{x:?}");
                assert_eq!(
                    K::velocity(&f, &x, Some(&st)).map(f64::to_bits),
                    alone.map(f64::to_bits)
                );
                let e = 1e-6;
                for j in 0..2 {
                    let mut xp = x;
                    let mut xm = x;
                    xp[j] += e;
                    xm[j] -= e;
                    let fd = (K::velocity(&f, &xp, None) - K::velocity(&f, &xm, None)) / (2.0 * e);
                    if K::stencil(&mesh, &xp)[j].0 == K::stencil(&mesh, &xm)[j].0 {
                        for c in 0..2 {
                            assert!((fd[c] - l[(c, j)]).abs() < 1e-6, "{x:?} {j} {c}");
                        }
                    }
                }
            }
        }
        check::<Linear>();
        check::<QuadraticBspline>();
    }
}
