//! `density: velocity_form`, the earlier paper's second reading (ref. [5]): the velocity form
//! `ρ^n (v^{n+1} − v^n)/Δt = −ρ(v·∇)v + ∇·σ + ρb`, its convective term from the same Rusanov
//! fluxes, `ρ(v·∇)v = ∇·(ρv⊗v) − v ∇·(ρv)`. No mesh mass equation; ρ^n from the markers.

use super::DensityRule;
use crate::mesh::Vector;

/// The velocity form of the momentum equation.
pub struct VelocityForm;

impl DensityRule for VelocityForm {
    const CONSERVATIVE: bool = false;
    const CARRIES_DENSITY: bool = false;
    const MESH_DENSITY_OF_MARKERS: bool = true;
    type History<const D: usize> = Vector<D>;

    /// The convective form `R_m − v R_ρ`.
    #[inline(always)]
    fn momentum_residual<const D: usize>(v: &Vector<D>, r_mass: f64, r_m: &Vector<D>) -> Vector<D> {
        r_m - v * r_mass
    }
}
