//! `density: mesh_density`, the pure Eulerian baseline: the density advected on the mesh by its
//! mass equation and never reset from the markers, which set it only at t = 0.

use super::DensityRule;
use crate::mesh::Vector;
use crate::transfer::CellSample;

/// The mesh density carried from step to step.
pub struct MeshDensity;

impl DensityRule for MeshDensity {
    const CONSERVATIVE: bool = true;
    const CARRIES_DENSITY: bool = true;
    const MESH_DENSITY_OF_MARKERS: bool = false;
    type History<const D: usize> = (f64, Vector<D>);

    /// The density the mesh carried from the previous step.
    #[inline(always)]
    fn start_density<const D: usize>(_s: &CellSample<D>, carried: f64) -> f64 {
        carried
    }
}
