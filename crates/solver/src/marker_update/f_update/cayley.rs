//! `f_update: cayley` (the default; our choice, the paper is silent):
//! `F ← (I − ΔtL/2)⁻¹ (I + ΔtL/2) F`, which keeps det F exact under a rigid rotation.

use super::FUpdateKind;
use crate::mesh::Tensor;
use crate::scene::FUpdate;

/// The Cayley transform of the step.
pub struct Cayley;

impl FUpdateKind for Cayley {
    const OPTION: FUpdate = FUpdate::Cayley;

    /// `(I − ΔtL/2)` is invertible for Δt|L| < 2, which the CFL bound guarantees in practice; a
    /// singular matrix yields NaN, caught as non-finite by the marker update.
    #[allow(non_snake_case)]
    #[inline(always)]
    fn step_matrix<const D: usize>(L: &Tensor<D>, dt: f64) -> Tensor<D> {
        let I = Tensor::<D>::identity();
        (I - L * (0.5 * dt))
            .try_inverse()
            .map(|inv| inv * (I + L * (0.5 * dt)))
            .unwrap_or_else(|| Tensor::<D>::from_element(f64::NAN))
    }
}
