//! Which cells a simulation owns: all of them for a whole mesh; for a part of a decomposed mesh
//! (`crate::distributed`) its box, the rest being halo (the neighbours' copy). Only owned cells
//! and the markers in them count in the signal speed, the mass through the faces, the checks and
//! the diagnostics.

/// The cells a simulation owns, and the faces where its part is cut from the whole mesh.
#[derive(Clone, Debug)]
pub(crate) struct Partition<const D: usize> {
    /// Per compact cell, whether it is owned (`None`: the whole mesh, every cell).
    owned: Option<Vec<bool>>,
    /// Faces that cut the whole mesh (halo edges): markers leave through them uncounted.
    cuts: [[bool; 2]; D],
}

impl<const D: usize> Partition<D> {
    /// The whole mesh (`owned` `None`, no cut), or a part owning the cells `owned` marks, cut
    /// from the whole mesh at the faces `cuts` marks.
    pub(crate) fn new(owned: Option<Vec<bool>>, cuts: [[bool; 2]; D]) -> Self {
        Self { owned, cuts }
    }

    /// Whether this is a part of a decomposed mesh.
    #[inline]
    pub(crate) fn is_part(&self) -> bool {
        self.owned.is_some()
    }

    /// Whether compact cell `k` is owned (always, for a whole mesh).
    #[inline]
    pub(crate) fn owns(&self, k: usize) -> bool {
        self.owned.as_ref().is_none_or(|o| o[k])
    }

    /// Whether face `side` (0 low, 1 high) of axis `a` is a cut (a halo edge).
    #[inline]
    pub(crate) fn is_cut(&self, a: usize, side: usize) -> bool {
        self.cuts[a][side]
    }

    /// The owned-cell mask, for kernels that take one (`None` for a whole mesh).
    pub(crate) fn owned_mask(&self) -> Option<&[bool]> {
        self.owned.as_deref()
    }
}

#[cfg(test)]
mod tests {
    use super::Partition;

    #[test]
    fn a_whole_mesh_owns_every_cell_and_a_part_only_its_own() {
        let whole = Partition::<2>::new(None, [[false; 2]; 2]);
        assert!(
            !whole.is_part() && whole.owns(0) && whole.owns(99) && whole.owned_mask().is_none()
        );
        let part = Partition::<2>::new(Some(vec![false, true, true]), [[false, true], [false; 2]]);
        assert!(part.is_part() && !part.owns(0) && part.owns(2));
        assert!(part.is_cut(0, 1) && !part.is_cut(0, 0) && !part.is_cut(1, 1));
        assert_eq!(part.owned_mask(), Some(&[false, true, true][..]));
    }
}
