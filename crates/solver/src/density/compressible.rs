//! `density: compressible`, the paper's proposal (§3(1)): conservative mass and momentum on the
//! mesh, the mesh density only recovering `v = (ρv)^{n+1} / ρ*`; the next step's density comes
//! from the markers, `ρ = ρ0 / J`.

use super::DensityRule;
use crate::mesh::Vector;

/// The paper's density handling.
pub struct Compressible;

impl DensityRule for Compressible {
    const CONSERVATIVE: bool = true;
    const CARRIES_DENSITY: bool = false;
    const MESH_DENSITY_OF_MARKERS: bool = true;
    type History<const D: usize> = (f64, Vector<D>);
}
