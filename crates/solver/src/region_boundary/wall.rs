//! `region_boundary: wall` (ours): the region's surface is a no-slip wall between cells. The
//! region cells within two layers of a free solid cell take its image across the region's face
//! (velocity `2 v_r − v`, stress even, as a `no_slip` domain face does), the adjoint force
//! closes at that face, and the markers inside move rigidly with the region (`L = 0`), so the
//! clamp acts at the region's face.

use super::RegionBoundaryKind;

/// The region's surface as a wall.
pub struct Wall;

impl RegionBoundaryKind for Wall {
    const WALL: bool = true;
    const RIGID_MARKERS: bool = true;
}
