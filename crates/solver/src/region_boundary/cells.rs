//! `region_boundary: cells` (default; the paper is silent on clamps): every cell whose centre
//! lies in the region takes the region's velocity, and the markers inside keep that velocity but
//! strain with the interpolated mesh gradient, so the clamp acts about a cell inside the region.

use super::RegionBoundaryKind;

/// The region as the cells whose centres it holds.
pub struct Cells;

impl RegionBoundaryKind for Cells {
    const WALL: bool = false;
    const RIGID_MARKERS: bool = false;
}
