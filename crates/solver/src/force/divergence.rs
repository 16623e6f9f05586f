//! Step 2b, option `stress_force: divergence` (the paper's, §3(1)): the stress divergence by
//! second-order central differences of the transferred cell stress,
//! `(∇·σ)_i ≈ Σ_j (σ_ji[c + e_j] − σ_ji[c − e_j]) / (2 h_j)`.

use super::{CellInputs, StressForceKind};
use crate::flux::PaddedField;
use crate::mesh::{Mesh, Tensor, Vector};

/// The paper's force: the central divergence of the cell stress.
pub struct Divergence;

impl StressForceKind for Divergence {
    const READS_CELL_STRESS: bool = true;
    const MARKER_PASS: bool = false;
    const TRANSPOSES_KERNELS: bool = false;

    #[inline(always)]
    fn at<const D: usize, V: PaddedField<Vector<D>> + ?Sized>(
        cell: &CellInputs<'_, D>,
        p: usize,
        _v: &V,
    ) -> Vector<D> {
        stress_divergence(cell.mesh, p, cell.sigma)
    }
}

/// Central-difference divergence of the padded stress field at padded cell `p`.
#[inline]
pub fn stress_divergence<const D: usize>(
    mesh: &Mesh<D>,
    p: usize,
    sigma: &[Tensor<D>],
) -> Vector<D> {
    let mut div = Vector::<D>::zeros();
    for j in 0..D {
        let s = mesh.stride[j];
        let inv_2h = 0.5 / mesh.h[j];
        let (hi, lo) = (&sigma[p + s], &sigma[p - s]);
        for i in 0..D {
            div[i] += (hi[(j, i)] - lo[(j, i)]) * inv_2h;
        }
    }
    div
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences are exact for a linear stress field (affine in x), in 2D and 3D.
    #[test]
    fn divergence_of_linear_stress_is_exact() {
        fn check<const D: usize>() {
            let mesh = Mesh::<D>::new(
                [6; D],
                Vector::<D>::from_element(-0.3),
                Vector::<D>::from_fn(|d, _| 0.1 + 0.05 * d as f64),
            );
            // σ_ij(x) = A_ij + Σ_k B_ijk x_k with a symmetric pattern; exact div_i = Σ_j B_jij.
            let a = |i: usize, j: usize| 1.0 + (i + j) as f64;
            let b = |i: usize, j: usize, k: usize| {
                ((i + j) as f64 + 1.0)
                    * (k as f64 + 0.5)
                    * if (i + j + k).is_multiple_of(2) {
                        1.0
                    } else {
                        -2.0
                    }
            };
            let sigma: Vec<Tensor<D>> = (0..mesh.len_pad)
                .map(|p| {
                    let x = mesh.centre_of(p);
                    Tensor::<D>::from_fn(|i, j| {
                        a(i, j) + (0..D).map(|k| b(i, j, k) * x[k]).sum::<f64>()
                    })
                })
                .collect();
            for p in mesh.interior_cells() {
                let div = stress_divergence(&mesh, p, &sigma);
                for i in 0..D {
                    let exact: f64 = (0..D).map(|j| b(j, i, j)).sum();
                    assert!(
                        (div[i] - exact).abs() < 1e-10 * (1.0 + exact.abs()),
                        "D={D} i={i}: {} vs {exact}",
                        div[i]
                    );
                }
            }
        }
        check::<1>();
        check::<2>();
        check::<3>();
    }
}
