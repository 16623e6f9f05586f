//! `density: incompressible`: the density held at ρ0 on the mesh and on the markers (the stress
//! still from F); the velocity divides the momentum by `ρ^n = φ ρ̄0`.

use super::DensityRule;
use crate::mesh::Vector;
use crate::transfer::CellSample;

/// The reference density everywhere.
pub struct Incompressible;

impl DensityRule for Incompressible {
    const CONSERVATIVE: bool = false;
    const CARRIES_DENSITY: bool = false;
    const MESH_DENSITY_OF_MARKERS: bool = false;
    type History<const D: usize> = Vector<D>;

    #[inline(always)]
    fn marker_density(rho0: f64, _j: f64) -> f64 {
        rho0
    }

    /// `φ ρ̄0`, the markers' reference density averaged into the cell.
    #[inline(always)]
    fn start_density<const D: usize>(s: &CellSample<D>, _carried: f64) -> f64 {
        s.phi * s.rho0_bar
    }
}
