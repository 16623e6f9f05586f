//! Sorting the markers by cell: a stable counting sort whose reordering moves only the markers
//! that change place, along the permutation's cycles, in parallel.

use rayon::prelude::*;

use crate::mesh::Mesh;

use super::Markers;

/// The sort's scratch: per marker only the permutation and a visited flag; the reordering
/// moves the markers that changed place along the permutation's cycles, in place.
#[derive(Clone, Debug, Default)]
pub(super) struct SortScratch {
    pub(super) count: Vec<u32>,
    pub(super) perm: Vec<u32>,
    pub(super) visited: Vec<bool>,
    /// The non-trivial cycles of the permutation, concatenated; `cycle_start` delimits them.
    pub(super) cycles: Vec<u32>,
    pub(super) cycle_start: Vec<u32>,
}

impl<const D: usize> Markers<D> {
    /// Recomputes each marker's cell and reorders all arrays by cell (a stable counting sort), so
    /// gathers read contiguous memory and `cell_start` indexes the markers of every cell. The
    /// cells and the reordering run in parallel (a gather by the permutation, the same for any
    /// thread count); when no marker changed place in the order, nothing is moved.
    pub fn sort_by_cell(&mut self, mesh: &Mesh<D>) {
        let ncell = mesh.num_cells();
        let n = self.len();
        {
            let x = &self.x;
            self.cell
                .par_iter_mut()
                .enumerate()
                .for_each(|(i, c)| *c = mesh.compact(mesh.cell_of(&x[i])) as u32);
        }
        let s = &mut self.scratch;
        s.count.clear();
        s.count.resize(ncell + 1, 0);
        for &c in &self.cell {
            s.count[c as usize + 1] += 1;
        }
        for k in 0..ncell {
            s.count[k + 1] += s.count[k];
        }
        self.cell_start.clear();
        self.cell_start.extend_from_slice(&s.count);
        s.perm.resize(n, 0);
        // The reorder's buffers at their largest (every marker on a cycle) from the first sort:
        // a step never allocates (7 bytes per marker).
        reserve_total(&mut s.visited, n);
        reserve_total(&mut s.cycles, n);
        reserve_total(&mut s.cycle_start, n / 2 + 1);
        let mut identity = true;
        for i in 0..n {
            let c = self.cell[i] as usize;
            let to = s.count[c] as usize;
            identity &= to == i;
            s.perm[to] = i as u32;
            s.count[c] += 1;
        }
        if identity {
            return;
        }
        // new[j] = old[perm[j]]: walk each cycle of the permutation once.
        s.visited.clear();
        s.visited.resize(n, false);
        s.cycles.clear();
        s.cycle_start.clear();
        for i in 0..n {
            if s.visited[i] || s.perm[i] as usize == i {
                continue;
            }
            s.cycle_start.push(s.cycles.len() as u32);
            let mut j = i;
            while !s.visited[j] {
                s.visited[j] = true;
                s.cycles.push(j as u32);
                j = s.perm[j] as usize;
            }
        }
        s.cycle_start.push(s.cycles.len() as u32);
        let (cycles, starts) = (&s.cycles, &s.cycle_start);
        permute_cycles(&mut self.x, cycles, starts);
        permute_cycles(&mut self.X, cycles, starts);
        permute_cycles(&mut self.F, cycles, starts);
        permute_cycles(&mut self.V0, cycles, starts);
        permute_cycles(&mut self.volume, cycles, starts);
        permute_cycles(&mut self.rho, cycles, starts);
        permute_cycles(&mut self.c, cycles, starts);
        permute_cycles(&mut self.material, cycles, starts);
        permute_cycles(&mut self.sigma, cycles, starts);
        permute_cycles(&mut self.cell, cycles, starts);
    }
}

/// Capacity for at least `n` elements in all.
fn reserve_total<T>(v: &mut Vec<T>, n: usize) {
    if v.capacity() < n {
        v.reserve_exact(n - v.len());
    }
}

/// `v ← v[perm]` in place along the permutation's cycles (`cycles[starts[c]..starts[c+1]]` is
/// the cycle j0 → perm[j0] → …): only the markers that change place move. The cycles are
/// disjoint, so they run in parallel; the result does not depend on the thread count.
fn permute_cycles<T: Copy + Send + Sync>(v: &mut [T], cycles: &[u32], starts: &[u32]) {
    let ncycles = starts.len().saturating_sub(1);
    let shared = SharedSlice(v.as_mut_ptr(), v.len());
    (0..ncycles).into_par_iter().for_each(|c| {
        let cycle = &cycles[starts[c] as usize..starts[c + 1] as usize];
        // SAFETY: the cycles are disjoint sets of indices < len, so no two tasks touch the same
        // element, and `v` outlives the loop.
        unsafe {
            let first = shared.read(cycle[0] as usize);
            for w in cycle.windows(2) {
                shared.write(w[0] as usize, shared.read(w[1] as usize));
            }
            shared.write(cycle[cycle.len() - 1] as usize, first);
        }
    });
}

/// A slice shared by tasks that write disjoint indices ([`permute_cycles`]).
struct SharedSlice<T>(*mut T, usize);

// SAFETY: used only for disjoint-index access from `permute_cycles`.
unsafe impl<T: Send> Send for SharedSlice<T> {}
unsafe impl<T: Send> Sync for SharedSlice<T> {}

impl<T: Copy> SharedSlice<T> {
    /// # Safety
    /// `i < len` and no other task writes index `i` concurrently.
    unsafe fn read(&self, i: usize) -> T {
        assert!(i < self.1);
        *self.0.add(i)
    }

    /// # Safety
    /// `i < len` and no other task reads or writes index `i` concurrently.
    unsafe fn write(&self, i: usize, x: T) {
        assert!(i < self.1);
        *self.0.add(i) = x;
    }
}
