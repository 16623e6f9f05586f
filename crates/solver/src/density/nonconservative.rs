//! `density: nonconservative`, the earlier paper's first reading (ref. [5]): the conservative
//! momentum update with the density change within a step neglected,
//! `v^{n+1} = (ρv)^{n+1} / ρ^n`, ρ^n from the markers. Where the density changes this keeps an
//! O(1) term `v ∂ρ/∂t / ρ` in the acceleration.

use super::DensityRule;
use crate::mesh::Vector;

/// Momentum divided by the start density.
pub struct Nonconservative;

impl DensityRule for Nonconservative {
    const CONSERVATIVE: bool = false;
    const CARRIES_DENSITY: bool = false;
    const MESH_DENSITY_OF_MARKERS: bool = true;
    type History<const D: usize> = Vector<D>;
}
