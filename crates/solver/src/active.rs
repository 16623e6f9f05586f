//! The active-cell set: the cells a step's per-cell passes visit, updated as the
//! markers move, so that a small body in a large domain costs what the body needs.
//!
//! A cell far from every marker is *inert*: no marker within the transfer's reach, so its sample
//! is empty, it is `Void`, carries no stress, density (but the `mesh_density` handling's carried
//! mass, which stays constant there) or velocity, and its residual is zero. Every pass over such
//! a cell rewrites the values it already has, so a pass may skip it. The set is kept per line of
//! cells along axis 0 (a *row*) as one interval of columns `[lo, hi)`: the hull of the cells
//! within `reach` cells (per axis, a box) of a cell holding a marker or a fixed-velocity region
//! cell, where `reach` covers the transfer's neighbour blocks and the void band.
//!
//! Two rules keep the result the same bit for bit as visiting every cell (`tests/skip.rs`):
//! - a cell leaving the set is visited once more: the passes use the hull of the current and the
//!   previous update's intervals, and that visit makes it inert;
//! - a cell entering the set was inert, but the compact scratch the passes alternate between
//!   (the AB2 residual history, the `verlet` half-step state) may hold what it had when it left:
//!   the caller resets those to their inert values for the entered columns ([`ActiveCells::update`]
//!   names them).
//!
//! One interval per row is exact for a convex body and over-covers the gap between bodies side
//! by side along axis 0 (still correct, only less saved).

use std::ops::Range;

use crate::markers::Markers;
use crate::mesh::Mesh;

/// An empty interval (the hull's identity).
const EMPTY: [u32; 2] = [u32::MAX, 0];

#[inline]
fn hull(a: [u32; 2], b: [u32; 2]) -> [u32; 2] {
    [a[0].min(b[0]), a[1].max(b[1])]
}

/// The active cells, one interval of columns per row (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct ActiveCells {
    /// Per compact row (`k / n[0]`), the columns the passes visit.
    spans: Vec<[u32; 2]>,
    /// The rows' intervals from the markers alone at the last update.
    prev: Vec<[u32; 2]>,
    /// Scratch of the dilation.
    now: Vec<[u32; 2]>,
    tmp: Vec<[u32; 2]>,
    /// Columns per row.
    n0: u32,
}

impl ActiveCells {
    /// Every cell active, sized for `mesh` (the default set is every cell of any mesh, and is
    /// sized so at its first update).
    pub fn full<const D: usize>(mesh: &Mesh<D>) -> Self {
        let rows = mesh.num_cells() / mesh.n[0];
        let n0 = mesh.n[0] as u32;
        Self {
            spans: vec![[0, n0]; rows],
            prev: vec![[0, n0]; rows],
            now: Vec::with_capacity(rows),
            tmp: Vec::with_capacity(rows),
            n0,
        }
    }

    /// The active columns of compact row `row` (cells `row n0 + cols`) on a mesh of `n0` cells
    /// per row; every column of a set that was never updated (the default).
    #[inline]
    pub fn cols(&self, row: usize, n0: usize) -> Range<usize> {
        let Some(&[lo, hi]) = self.spans.get(row) else {
            return 0..n0;
        };
        if lo >= hi {
            0..0
        } else {
            lo as usize..hi as usize
        }
    }

    /// Whether every cell is active.
    pub fn is_full(&self) -> bool {
        self.spans.iter().all(|s| s[0] == 0 && s[1] == self.n0)
    }

    /// Active cells in all.
    pub fn count(&self) -> usize {
        let n0 = self.n0 as usize;
        (0..self.spans.len()).map(|r| self.cols(r, n0).len()).sum()
    }

    /// Heap bytes.
    pub fn heap_bytes(&self) -> usize {
        (self.spans.capacity() + self.prev.capacity() + self.now.capacity() + self.tmp.capacity())
            * std::mem::size_of::<[u32; 2]>()
    }

    /// The set for the markers as sorted now (`markers.cell`, `markers.cell_start`) and the
    /// always-active compact cells `fixed`, dilated by `reach` cells per axis (wrapping across
    /// periodic axes); `enabled: false` makes every cell active. Calls `entered(row, cols)` for
    /// the columns of each row that were not active before the update.
    #[allow(clippy::too_many_arguments)]
    pub fn update<const D: usize>(
        &mut self,
        mesh: &Mesh<D>,
        markers: &Markers<D>,
        fixed: &[usize],
        reach: usize,
        periodic: [bool; D],
        enabled: bool,
        mut entered: impl FnMut(usize, Range<usize>),
    ) {
        let n0 = mesh.n[0];
        let rows = mesh.num_cells() / n0;
        if self.spans.len() != rows || self.n0 != n0 as u32 {
            *self = Self::full(mesh);
        }
        self.now.clear();
        if enabled {
            let (cs, cell) = (&markers.cell_start, &markers.cell);
            self.now.extend((0..rows).map(|r| {
                let (a, b) = (cs[r * n0] as usize, cs[(r + 1) * n0] as usize);
                if a < b {
                    [cell[a] % n0 as u32, cell[b - 1] % n0 as u32 + 1]
                } else {
                    EMPTY
                }
            }));
            for &k in fixed {
                let (r, i) = (k / n0, (k % n0) as u32);
                self.now[r] = hull(self.now[r], [i, i + 1]);
            }
            dilate(mesh, &mut self.now, &mut self.tmp, reach, periodic);
        } else {
            self.now.resize(rows, [0, n0 as u32]);
        }
        for r in 0..rows {
            let old = self.cols(r, n0);
            let new = hull(self.now[r], self.prev[r]);
            self.spans[r] = new;
            let new = self.cols(r, n0);
            if old.is_empty() {
                if !new.is_empty() {
                    entered(r, new);
                }
                continue;
            }
            if new.start < old.start {
                entered(r, new.start..old.start.min(new.end));
            }
            if new.end > old.end {
                entered(r, old.end.max(new.start)..new.end);
            }
        }
        std::mem::swap(&mut self.prev, &mut self.now);
    }
}

/// Dilates the rows' spans `now` by `reach` cells per axis (a box, separable): along axis 0
/// within each row (to the whole row when it wraps across a periodic axis 0), then across rows
/// one axis at a time, with `tmp` as the copy read from.
fn dilate<const D: usize>(
    mesh: &Mesh<D>,
    now: &mut [[u32; 2]],
    tmp: &mut Vec<[u32; 2]>,
    reach: usize,
    periodic: [bool; D],
) {
    let n0 = mesh.n[0];
    for s in now.iter_mut() {
        if s[0] >= s[1] {
            continue;
        }
        let (lo, hi) = (s[0] as usize, s[1] as usize);
        *s = if periodic[0] && (lo < reach || hi + reach > n0) {
            [0, n0 as u32]
        } else {
            [lo.saturating_sub(reach) as u32, (hi + reach).min(n0) as u32]
        };
    }
    // Across rows, one axis at a time (a box is separable).
    let mut stride = 1;
    for a in 1..D {
        let n = mesh.n[a];
        tmp.clear();
        tmp.extend_from_slice(now);
        for (r, s) in now.iter_mut().enumerate() {
            let j = (r / stride) % n;
            let base = r - j * stride;
            for o in 1..=reach.min(n) {
                for jj in [j as isize - o as isize, (j + o) as isize] {
                    let jj = if periodic[a] {
                        jj.rem_euclid(n as isize) as usize
                    } else if jj < 0 || jj >= n as isize {
                        continue;
                    } else {
                        jj as usize
                    };
                    *s = hull(*s, tmp[base + jj * stride]);
                }
            }
        }
        stride *= n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{Material, MaterialModel};
    use crate::mesh::Vector;
    use crate::scene::DensityHandling;
    use nalgebra::Matrix3;

    fn markers_at(mesh: &Mesh<2>, cells: &[[usize; 2]]) -> Markers<2> {
        let mat = Material::new(MaterialModel::Hookean, 1.0e6, 0.3, 1000.0).unwrap();
        let mut m = Markers::<2>::default();
        for c in cells {
            let x = Vector::<2>::new(
                (c[0] as f64 + 0.5) * mesh.h[0],
                (c[1] as f64 + 0.5) * mesh.h[1],
            );
            m.push(
                x,
                x,
                Matrix3::identity(),
                1.0,
                0,
                &mat,
                DensityHandling::Compressible,
            );
        }
        m.sort_by_cell(mesh);
        m
    }

    /// The set is the box of `reach` cells around the markers (brute force), hulled with the
    /// previous update's (so a full set stays full for one update); `entered` names exactly the cells that were not active before; periodic
    /// axes wrap.
    #[test]
    fn active_cells_are_the_dilated_markers_and_report_entries() {
        let mesh = Mesh::<2>::new([20, 16], Vector::<2>::zeros(), Vector::<2>::repeat(0.1));
        let reach = 2;
        let brute = |cells: &[[usize; 2]], periodic: [bool; 2]| {
            let mut on = vec![false; 20 * 16];
            for c in cells {
                for dj in -(reach as isize)..=reach as isize {
                    for di in -(reach as isize)..=reach as isize {
                        let (i, j) = (c[0] as isize + di, c[1] as isize + dj);
                        let wrap = |x: isize, n: isize, p: bool| {
                            if p {
                                Some(x.rem_euclid(n))
                            } else {
                                (0..n).contains(&x).then_some(x)
                            }
                        };
                        if let (Some(i), Some(j)) =
                            (wrap(i, 20, periodic[0]), wrap(j, 16, periodic[1]))
                        {
                            on[(j * 20 + i) as usize] = true;
                        }
                    }
                }
            }
            on
        };
        // Row hulls of a cell set.
        let hulls = |on: &[bool]| -> Vec<Range<usize>> {
            (0..16)
                .map(|r| {
                    let cols: Vec<usize> = (0..20).filter(|&i| on[r * 20 + i]).collect();
                    match (cols.first(), cols.last()) {
                        (Some(&a), Some(&b)) => a..b + 1,
                        _ => 0..0,
                    }
                })
                .collect()
        };
        for periodic in [[false, false], [false, true]] {
            let mut set = ActiveCells::full(&mesh);
            assert!(set.is_full());
            let first = [[5, 5], [6, 5], [7, 8]];
            let m = markers_at(&mesh, &first);
            let mut entered = Vec::new();
            for _ in 0..2 {
                set.update(&mesh, &m, &[], reach, periodic, true, |r, c| {
                    entered.push((r, c))
                });
                // The first update still visits every cell: they all leave a full set.
                assert!(entered.is_empty(), "nothing enters a full set");
            }
            let expect = hulls(&brute(&first, periodic));
            for (r, e) in expect.iter().enumerate() {
                assert_eq!(set.cols(r, 20), *e, "row {r}, first update");
            }
            // Move the markers: the set is the hull of the old and new boxes, and the entered
            // columns are the new ones.
            let second = [[12, 14], [13, 15]];
            let m = markers_at(&mesh, &second);
            let before: Vec<Range<usize>> = (0..16).map(|r| set.cols(r, 20)).collect();
            set.update(&mesh, &m, &[], reach, periodic, true, |r, c| {
                entered.push((r, c))
            });
            let now = hulls(&brute(&second, periodic));
            for r in 0..16 {
                let (a, b) = (&before[r], &now[r]);
                let union = if a.is_empty() {
                    b.clone()
                } else if b.is_empty() {
                    a.clone()
                } else {
                    a.start.min(b.start)..a.end.max(b.end)
                };
                assert_eq!(set.cols(r, 20), union, "row {r}, second update");
                for i in 0..20 {
                    let was = before[r].contains(&i);
                    let is = set.cols(r, 20).contains(&i);
                    let named = entered.iter().any(|(rr, c)| *rr == r && c.contains(&i));
                    assert_eq!(named, is && !was, "row {r} column {i}: entered");
                }
            }
            // Wrapping: markers in row 15 make row 0 active only when axis 1 is periodic.
            assert_eq!(!set.cols(0, 20).is_empty(), periodic[1], "{periodic:?}");
            // Off: every cell.
            set.update(&mesh, &m, &[], reach, periodic, false, |_, _| {});
            assert!(set.is_full());
        }
    }
}
