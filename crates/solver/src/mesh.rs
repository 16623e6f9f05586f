//! The fixed Cartesian mesh: cell-centred (collocated) storage padded by [`GHOST`] layers of
//! ghost cells on every side, so that every stencil of the scheme reads plain neighbours and the
//! boundary conditions live in one place (`boundary`).

use nalgebra::SVector;

/// Ghost layers per side. Two: the central velocity gradient is needed one layer into the ghosts
/// (for marker interpolation next to a face), and piecewise-linear reconstruction needs two.
pub const GHOST: usize = 2;

/// A uniform Cartesian mesh in D dimensions with ghost padding.
#[derive(Clone, Debug)]
pub struct Mesh<const D: usize> {
    /// Interior cells per axis.
    pub n: [usize; D],
    /// Lower corner of the domain (m).
    pub origin: SVector<f64, D>,
    /// Cell size per axis (m).
    pub h: SVector<f64, D>,
    /// Padded cells per axis, `n + 2 GHOST`.
    pub n_pad: [usize; D],
    /// Strides of the padded storage (axis 0 fastest).
    pub stride: [usize; D],
    /// Total padded cells.
    pub len_pad: usize,
    /// Padded index of every interior cell, in storage order (the compact ordering), 32 bits
    /// (4 bytes a cell less): scene validation caps a mesh at 2^28 cells of at most 65,536 per
    /// axis, so a padded index stays below 1.4·10^9 (read through [`Mesh::padded`]).
    interior: Vec<u32>,
    /// Global index of this mesh's first interior cell per axis: zero for a whole mesh; for a
    /// part of a decomposed mesh (`crate::distributed`), where its box starts (below zero for a
    /// halo across a periodic face). `origin` and `h` stay the whole mesh's, so that every
    /// coordinate is computed from global indices and comes out bitwise the same as on the whole
    /// mesh.
    pub offset: [isize; D],
    /// Interior cells per axis of the whole mesh (`n` for a whole mesh).
    pub global_n: [usize; D],
}

impl<const D: usize> Mesh<D> {
    /// A mesh of `n` cells per axis over `[origin, origin + n h]`.
    pub fn new(n: [usize; D], origin: SVector<f64, D>, h: SVector<f64, D>) -> Self {
        Self::part(n, origin, h, [0; D], n)
    }

    /// The box of `n` cells starting at global cell `offset` of the mesh of `global_n` cells per
    /// axis over `[origin, origin + global_n h]`.
    pub fn part(
        global_n: [usize; D],
        origin: SVector<f64, D>,
        h: SVector<f64, D>,
        offset: [isize; D],
        n: [usize; D],
    ) -> Self {
        let mut n_pad = [0; D];
        let mut stride = [0; D];
        let mut s = 1;
        for d in 0..D {
            n_pad[d] = n[d] + 2 * GHOST;
            stride[d] = s;
            s *= n_pad[d];
        }
        let len_pad = s;
        let total: usize = n.iter().product();
        let mut interior = Vec::with_capacity(total);
        for k in 0..total {
            let mut rem = k;
            let mut p = 0;
            for d in 0..D {
                let i = rem % n[d];
                rem /= n[d];
                p += (i + GHOST) * stride[d];
            }
            interior.push(u32::try_from(p).expect("a validated mesh has under 2^32 padded cells"));
        }
        Self {
            n,
            origin,
            h,
            n_pad,
            stride,
            len_pad,
            interior,
            offset,
            global_n,
        }
    }

    /// Coordinate of the lower face of this mesh's box on axis `d` (m).
    #[inline]
    pub fn face_lo(&self, d: usize) -> f64 {
        self.origin[d] + self.offset[d] as f64 * self.h[d]
    }

    /// Coordinate of the upper face of this mesh's box on axis `d` (m).
    #[inline]
    pub fn face_hi(&self, d: usize) -> f64 {
        self.origin[d] + self.h[d] * (self.offset[d] + self.n[d] as isize) as f64
    }

    /// Global multi-index of this mesh's interior multi-index `idx` (wrapped into the whole
    /// mesh across periodic faces).
    #[inline]
    pub fn global_index(&self, idx: [usize; D]) -> [usize; D] {
        std::array::from_fn(|d| {
            (idx[d] as isize + self.offset[d]).rem_euclid(self.global_n[d] as isize) as usize
        })
    }

    /// Compact index on the whole mesh of this mesh's interior multi-index `idx`.
    #[inline]
    pub fn global_compact(&self, idx: [usize; D]) -> usize {
        let g = self.global_index(idx);
        let (mut k, mut s) = (0, 1);
        for d in 0..D {
            k += g[d] * s;
            s *= self.global_n[d];
        }
        k
    }

    /// Number of interior cells.
    pub fn num_cells(&self) -> usize {
        self.interior.len()
    }

    /// Padded index of compact cell `k`.
    #[inline(always)]
    pub fn padded(&self, k: usize) -> usize {
        self.interior[k] as usize
    }

    /// Padded index of every interior cell, in compact order.
    #[inline]
    pub fn interior_cells(&self) -> impl ExactSizeIterator<Item = usize> + Clone + '_ {
        self.interior.iter().map(|&p| p as usize)
    }

    /// Heap bytes of the compact-to-padded index.
    pub fn index_bytes(&self) -> usize {
        self.interior.capacity() * std::mem::size_of::<u32>()
    }

    /// Cell volume (m^D).
    pub fn cell_volume(&self) -> f64 {
        self.h.iter().product()
    }

    /// Smallest cell size (m).
    pub fn h_min(&self) -> f64 {
        self.h.min()
    }

    /// Largest cell size (m).
    pub fn h_max(&self) -> f64 {
        self.h.max()
    }

    /// Padded multi-index of a padded linear index.
    #[inline]
    pub fn unravel(&self, p: usize) -> [usize; D] {
        let mut out = [0; D];
        let mut rem = p;
        for d in 0..D {
            out[d] = rem % self.n_pad[d];
            rem /= self.n_pad[d];
        }
        out
    }

    /// Padded storage splits into rows of `n_pad[0]` cells along axis 0. For padded row `r`
    /// that holds interior cells, the compact index of its first interior cell (at padded
    /// position `GHOST` in the row); `None` for rows in the ghost layers. Loops over the padded
    /// arrays row by row in parallel (`par_chunks_mut(n_pad[0])`) use it to find the compact
    /// index of each interior cell without a division per cell.
    #[inline]
    pub fn interior_row(&self, r: usize) -> Option<usize> {
        let mut rem = r;
        let mut k = 0;
        let mut s = self.n[0];
        for d in 1..D {
            let j = rem % self.n_pad[d];
            rem /= self.n_pad[d];
            if j < GHOST || j >= self.n[d] + GHOST {
                return None;
            }
            k += (j - GHOST) * s;
            s *= self.n[d];
        }
        Some(k)
    }

    /// Whether padded cell `p` is in the outermost ghost layer (no neighbour beyond it).
    #[inline]
    pub fn in_outer_layer(&self, p: usize) -> bool {
        let idx = self.unravel(p);
        (0..D).any(|d| idx[d] == 0 || idx[d] + 1 == self.n_pad[d])
    }

    /// Padded linear index of a padded multi-index.
    #[inline]
    pub fn ravel(&self, idx: [usize; D]) -> usize {
        (0..D).map(|d| idx[d] * self.stride[d]).sum()
    }

    /// Centre of the cell with padded multi-index `idx` (ghosts included) (m).
    #[inline]
    pub fn centre(&self, idx: [usize; D]) -> SVector<f64, D> {
        let mut x = self.origin;
        for d in 0..D {
            x[d] += ((idx[d] as isize + self.offset[d]) as f64 - GHOST as f64 + 0.5) * self.h[d];
        }
        x
    }

    /// Centre of the cell with padded linear index `p` (m), taken back into the whole mesh
    /// along the axes where `wrap` is set (periodic axes): a part's halo cell beyond a periodic
    /// face gives the centre of the cell it images, with the same arithmetic as that cell's
    /// [`Mesh::centre`] (integers and halves are exact), so fields evaluated there agree bitwise.
    #[inline]
    pub fn centre_wrapped(&self, p: usize, wrap: &[bool; D]) -> SVector<f64, D> {
        let idx = self.unravel(p);
        let mut x = self.origin;
        for d in 0..D {
            let mut g = idx[d] as isize + self.offset[d] - GHOST as isize;
            if wrap[d] {
                g = g.rem_euclid(self.global_n[d] as isize);
            }
            x[d] += (g as f64 + 0.5) * self.h[d];
        }
        x
    }

    /// Centre of the cell with padded linear index `p` (m).
    #[inline]
    pub fn centre_of(&self, p: usize) -> SVector<f64, D> {
        self.centre(self.unravel(p))
    }

    /// Interior multi-index (0-based, no padding) of the cell containing x, clamped to the mesh.
    #[inline]
    pub fn cell_of(&self, x: &SVector<f64, D>) -> [usize; D] {
        let mut out = [0; D];
        for d in 0..D {
            let f = floor((x[d] - self.origin[d]) / self.h[d]) - self.offset[d] as f64;
            out[d] = f.clamp(0.0, (self.n[d] - 1) as f64) as usize;
        }
        out
    }

    /// How the interior splits into units along the slowest axis, so that a padded field's
    /// units zip with a compact field's in parallel (see [`InteriorUnits`]).
    pub fn interior_units(&self) -> InteriorUnits {
        let np0 = self.n_pad[0];
        match D {
            1 => InteriorUnits {
                padded: self.len_pad,
                skip: 0,
                count: 1,
                rows: 1,
                row_stride: 0,
            },
            2 => InteriorUnits {
                padded: np0,
                skip: GHOST,
                count: self.n[1],
                rows: 1,
                row_stride: 0,
            },
            _ => InteriorUnits {
                padded: self.stride[D - 1],
                skip: GHOST,
                count: self.n[D - 1],
                rows: self.n[1..D - 1].iter().product(),
                row_stride: np0,
            },
        }
    }

    /// Compact index of padded cell `p`, `None` for a ghost.
    pub fn compact_of_padded(&self, p: usize) -> Option<usize> {
        let (mut k, mut s) = (0, 1);
        for d in 0..D {
            let i = (p / self.stride[d]) % self.n_pad[d];
            if i < GHOST || i >= self.n[d] + GHOST {
                return None;
            }
            k += (i - GHOST) * s;
            s *= self.n[d];
        }
        Some(k)
    }

    /// Compact (interior) linear index of an interior multi-index.
    #[inline]
    pub fn compact(&self, idx: [usize; D]) -> usize {
        let mut k = 0;
        let mut s = 1;
        for d in 0..D {
            k += idx[d] * s;
            s *= self.n[d];
        }
        k
    }
}

/// The interior by units along the slowest axis (1D: one unit, the whole field; 2D: rows; 3D:
/// planes): the padded storage in chunks of `padded` cells, of which the `skip` first and all
/// after `skip + count` are ghost units; unit `u` holds the compact rows `u rows .. (u + 1) rows`
/// (`rows n[0]` compact cells), its row `rr` at padded offset [`InteriorUnits::row_offset`].
#[derive(Clone, Copy, Debug)]
pub struct InteriorUnits {
    /// Padded cells per unit.
    pub padded: usize,
    /// Ghost units before the first interior one.
    pub skip: usize,
    /// Interior units.
    pub count: usize,
    /// Compact rows per unit.
    pub rows: usize,
    row_stride: usize,
}

impl InteriorUnits {
    /// The padded storage of the interior units.
    #[inline]
    pub fn interior_range(&self) -> std::ops::Range<usize> {
        self.skip * self.padded..(self.skip + self.count) * self.padded
    }

    /// Padded offset, within its unit, of the first interior cell of the unit's row `rr`.
    #[inline]
    pub fn row_offset(&self, rr: usize) -> usize {
        (GHOST * usize::from(self.row_stride > 0) + rr) * self.row_stride + GHOST
    }
}

/// Dimension aliases, in one place.
pub type Vector<const D: usize> = SVector<f64, D>;
/// D×D matrix alias.
pub type Tensor<const D: usize> = nalgebra::SMatrix<f64, D, D>;

/// `v.floor()`, the same value for every `v` (NaN, infinities and the sign of zero included),
/// without a call to libm's `floor` (x86-64's baseline has no rounding instruction): below 2⁵²
/// in magnitude the truncation to an integer is exact and one less where it rounded up; from
/// 2⁵² on every double is whole. [`Mesh::cell_of`]'s; the marker stencils, whose bounds allow
/// a cheaper form, use [`floor_clamped`].
#[inline(always)]
pub fn floor(v: f64) -> f64 {
    if v.abs() < 4_503_599_627_370_496.0 {
        let t = v as i64 as f64;
        (if t > v { t - 1.0 } else { t }).copysign(v)
    } else {
        v
    }
}

/// `s.floor().clamp(lo, hi)` for whole bounds `1 ≤ lo ≤ hi`, without libm's `floor`: clamping
/// first and truncating the positive result is the same value (the floor is monotone and the
/// bounds are whole; `lo ≥ 1` leaves no −0), and a NaN `s` gives 0 as the floor's NaN cast to
/// an index does.
#[inline(always)]
pub fn floor_clamped(s: f64, lo: f64, hi: f64) -> f64 {
    debug_assert!(lo >= 1.0 && lo.fract() == 0.0 && hi.fract() == 0.0 && lo <= hi);
    s.clamp(lo, hi) as i64 as f64
}

/// `s.round().clamp(lo, hi)` (halves away from zero) for whole bounds `1 ≤ lo ≤ hi`, without
/// libm's `round`: the clamped value's floor f, plus one where its fraction (exact: f ≥ 1 and
/// the value are within a factor of two) is at least ½.
#[inline(always)]
pub fn round_clamped(s: f64, lo: f64, hi: f64) -> f64 {
    debug_assert!(lo >= 1.0 && lo.fract() == 0.0 && hi.fract() == 0.0 && lo <= hi);
    let t = s.clamp(lo, hi);
    let f = t as i64 as f64;
    if t - f >= 0.5 {
        f + 1.0
    } else {
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The inline floor is `f64::floor`, bit for bit, and the clamped floor and round are the
    /// library's clamped: whole numbers, halves and their neighbours, both zeros, the 2^52
    /// threshold, infinities, NaN, and a spread of magnitudes.
    #[test]
    fn floor_is_the_library_floor() {
        let mut values = vec![
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MAX,
        ];
        for k in -6..=6 {
            let k = k as f64;
            for v in [k, k + 0.5, k - 0.5, k + 1e-16, k - 1e-16] {
                values.extend([
                    v,
                    f64::from_bits(v.to_bits().wrapping_add(1)),
                    f64::from_bits(v.to_bits().wrapping_sub(1)),
                ]);
            }
        }
        for e in [-40, -3, 0, 10, 31, 51, 52, 53, 62, 63, 64, 200] {
            let big = 2f64.powi(e);
            for v in [big, big + 0.5, big * 1.7, big - 1.0] {
                values.extend([
                    v,
                    -v,
                    f64::from_bits(v.to_bits().wrapping_sub(1)),
                    -f64::from_bits(v.to_bits().wrapping_sub(1)),
                ]);
            }
        }
        for v in values {
            assert_eq!(floor(v).to_bits(), v.floor().to_bits(), "floor({v:e})");
            for (lo, hi) in [
                (1.0, 9.0),
                (1.0, 253.0),
                (3.0, 3.0),
                (1.0, 4_503_599_627_370_496.0),
            ] {
                let (f, r) = (v.floor().clamp(lo, hi), v.round().clamp(lo, hi));
                // Both are used as an index, where NaN and 0 are the same.
                let index = |x: f64| x as usize;
                assert_eq!(
                    index(floor_clamped(v, lo, hi)),
                    index(f),
                    "floor({v:e}) in [{lo}, {hi}]"
                );
                assert_eq!(
                    index(round_clamped(v, lo, hi)),
                    index(r),
                    "round({v:e}) in [{lo}, {hi}]"
                );
                if !v.is_nan() {
                    assert_eq!(
                        floor_clamped(v, lo, hi).to_bits(),
                        f.to_bits(),
                        "floor({v:e})"
                    );
                    assert_eq!(
                        round_clamped(v, lo, hi).to_bits(),
                        r.to_bits(),
                        "round({v:e})"
                    );
                }
            }
        }
    }

    /// `interior_row` gives the compact index of every interior cell from its padded row, in 1D,
    /// 2D and 3D, and `None` exactly for the rows without interior cells; `compact_of_padded`
    /// inverts `interior` and gives `None` for every ghost.
    #[test]
    fn interior_rows_map_to_compact_indices() {
        fn check<const D: usize>(n: [usize; D]) {
            let mesh = Mesh::<D>::new(n, SVector::zeros(), SVector::repeat(0.1));
            let np0 = mesh.n_pad[0];
            let mut rows_with_interior = vec![false; mesh.len_pad / np0];
            for (k, p) in mesh.interior_cells().enumerate() {
                assert_eq!(mesh.compact_of_padded(p), Some(k), "{D}D cell {k}");
                let (r, i) = (p / np0, p % np0 - GHOST);
                assert_eq!(mesh.interior_row(r), Some(k - i), "{D}D cell {k}");
                rows_with_interior[r] = true;
            }
            for (r, has) in rows_with_interior.iter().enumerate() {
                assert_eq!(mesh.interior_row(r).is_some(), *has, "{D}D row {r}");
            }
            let interior = (0..mesh.len_pad)
                .filter(|&p| mesh.compact_of_padded(p).is_some())
                .count();
            // The units cover the interior in compact order.
            let u = mesh.interior_units();
            let mut k = 0;
            for unit in u.skip..u.skip + u.count {
                for rr in 0..u.rows {
                    for i in 0..mesh.n[0] {
                        let p = unit * u.padded + u.row_offset(rr) + i;
                        assert_eq!(mesh.padded(k), p, "{D}D unit {unit} row {rr} cell {i}");
                        k += 1;
                    }
                }
            }
            assert_eq!(k, mesh.num_cells());
            assert_eq!(
                interior,
                mesh.num_cells(),
                "{D}D: ghosts have no compact index"
            );
        }
        check::<1>([7]);
        check::<2>([5, 3]);
        check::<3>([4, 3, 2]);
    }
}
