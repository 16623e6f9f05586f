//! `f_update: explicit_euler`: `F ← (I + ΔtL) F`, the literal reading of `dF/dt = L F`.

use super::FUpdateKind;
use crate::mesh::Tensor;
use crate::scene::FUpdate;

/// The forward Euler step.
pub struct ExplicitEuler;

impl FUpdateKind for ExplicitEuler {
    const OPTION: FUpdate = FUpdate::ExplicitEuler;

    #[allow(non_snake_case)]
    #[inline(always)]
    fn step_matrix<const D: usize>(L: &Tensor<D>, dt: f64) -> Tensor<D> {
        Tensor::<D>::identity() + L * dt
    }
}
