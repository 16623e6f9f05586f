//! How a fixed-velocity region (a clamp) meets the body's free cells (option `region_boundary`):
//! one type per option in its own file, named by the registry below. The option decides the
//! set-up (which region cells take an image, whether the region's markers move rigidly, whether
//! the adjoint force closes at the region's faces), so the rest of the solver asks it through
//! [`RegionBoundary::traits`], matched here alone.

use serde::{Deserialize, Serialize};

// Declared here rather than by the registry so that cargo-mutants, which does not follow
// modules a macro declares, samples them (scripts/mutants).
pub mod cells;
pub mod wall;

/// One way a region meets the body.
pub trait RegionBoundaryKind: 'static {
    /// Whether the region's surface is a no-slip wall between cells: the region cells beside a
    /// free solid cell take its image across the region's face (`boundary.rs`, `RegionCells`),
    /// and the adjoint force closes there (`force/adjoint/mod.rs`, `RegionWalls`).
    const WALL: bool;
    /// Whether the markers inside the region move rigidly with it (`L = 0`, F kept) rather than
    /// strain with the interpolated mesh gradient.
    const RIGID_MARKERS: bool;
}

/// A region boundary's constants, for the set-up.
#[derive(Clone, Copy, Debug)]
pub struct RegionBoundaryTraits {
    /// [`RegionBoundaryKind::WALL`].
    pub wall: bool,
    /// [`RegionBoundaryKind::RIGID_MARKERS`].
    pub rigid_markers: bool,
}

impl RegionBoundaryTraits {
    fn of<K: RegionBoundaryKind>() -> Self {
        Self {
            wall: K::WALL,
            rigid_markers: K::RIGID_MARKERS,
        }
    }
}

/// The registry: each line a variant of [`RegionBoundary`] (its scene name the variant's in
/// snake case, which is also its module's name) and the file (module, declared above) and type
/// that implement it.
macro_rules! region_boundaries {
    ($( $(#[$meta:meta])* $variant:ident => $module:ident :: $ty:ident ),+ $(,)?) => {
        /// How a fixed-velocity region (a clamp) meets the body's free cells (option
        /// `region_boundary`).
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum RegionBoundary {
            $( $(#[$meta])* $variant, )+
        }

        impl RegionBoundary {
            /// Every region boundary, in the registry's order.
            pub const ALL: &'static [RegionBoundary] = &[$( RegionBoundary::$variant ),+];

            /// The option's constants: the one place it is matched.
            pub fn traits(self) -> RegionBoundaryTraits {
                match self {
                    $( RegionBoundary::$variant => RegionBoundaryTraits::of::<$module::$ty>(), )+
                }
            }

            /// The snake_case name used in scenes and reports.
            pub fn name(self) -> &'static str {
                match self {
                    $( RegionBoundary::$variant => stringify!($module), )+
                }
            }
        }
    };
}

region_boundaries! {
    /// Every cell whose centre lies in the region takes its velocity; the markers inside keep
    /// the region's velocity but strain with the interpolated mesh gradient, so the clamp acts
    /// about a cell inside the region (default; the paper is silent on clamps).
    #[default]
    Cells => cells::Cells,
    /// The region's surface is a no-slip wall between cells: the region cells within two
    /// layers of a free solid cell take its image across the region's face (velocity
    /// `2 v_r − v`, stress even, as a `no_slip` domain face does), and the markers inside move
    /// rigidly with the region (`L = 0`), so the clamp acts at the region's face (our addition).
    Wall => wall::Wall,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names are the scene's (serde's) names, and each option's constants are its
    /// documented ones.
    #[test]
    fn names_and_constants() {
        for &b in RegionBoundary::ALL {
            let serde = serde_json::to_value(b).unwrap();
            assert_eq!(serde.as_str(), Some(b.name()));
            let t = b.traits();
            assert_eq!(t.wall, b == RegionBoundary::Wall);
            assert_eq!(t.rigid_markers, b == RegionBoundary::Wall);
        }
    }
}
