//! Step 4, density handling (docs/design.md §3.4): how the new velocity is recovered from the
//! updated conserved variables, and what the mesh density is at the start of the next step.

use crate::mesh::Vector;
use crate::scene::DensityHandling;
use crate::transfer::CellSample;

/// The mesh density ρ^n used at the start of a step.
///
/// - `compressible`, `nonconservative`, `velocity_form`: `φ ρ̄` from the markers (ρ = ρ0/J).
/// - `incompressible`: `φ ρ̄0`, the reference density.
/// - `mesh_density`: the density carried on the mesh from the previous step (`carried`); the
///   markers set it only at t = 0.
#[inline]
pub fn start_density<const D: usize>(
    handling: DensityHandling,
    s: &CellSample<D>,
    carried: f64,
) -> f64 {
    match handling {
        DensityHandling::Compressible
        | DensityHandling::Nonconservative
        | DensityHandling::VelocityForm => s.phi * s.rho_bar,
        DensityHandling::Incompressible => s.phi * s.rho0_bar,
        DensityHandling::MeshDensity => carried,
    }
}

/// The new velocity from the updated momentum `m* = (ρv)^{n+1}` and the updated mesh density
/// `ρ* = ρ^{n+1}` (mesh mass equation), given the start density `ρ^n`:
///
/// - `compressible`: `v = m*/ρ*` (the mesh density only recovers v; paper §3(1));
/// - `nonconservative`: `v = m*/ρ^n` (density change within the step neglected, ref. [5]);
/// - `velocity_form`: `v = m*/ρ^n` with `m*` built from the convective momentum residual
///   ([`convective_residual`]);
/// - `incompressible`: `v = m*/ρ^n` with `ρ^n = φ ρ0`;
/// - `mesh_density`: `v = m*/ρ*`.
#[inline]
pub fn recover_velocity<const D: usize>(
    handling: DensityHandling,
    rho_n: f64,
    rho_star: f64,
    m_star: &Vector<D>,
) -> Vector<D> {
    if handling.is_conservative() {
        m_star / rho_star
    } else {
        m_star / rho_n
    }
}

/// The momentum residual a handling integrates: for `velocity_form` the convective form
/// `R_m − v R_ρ` (so `ρ(v·∇)v = ∇·(ρv⊗v) − v∇·(ρv)` from the same fluxes), else `R_m` as it is.
#[inline]
pub fn convective_residual<const D: usize>(
    handling: DensityHandling,
    v: &Vector<D>,
    r_mass: f64,
    r_momentum: &Vector<D>,
) -> Vector<D> {
    if handling == DensityHandling::VelocityForm {
        r_momentum - v * r_mass
    } else {
        *r_momentum
    }
}
