//! Loops over the active cells of the mesh fields, row by row or unit by unit in parallel.

use rayon::prelude::*;

use crate::active::ActiveCells;
use crate::mesh::{Mesh, Vector, GHOST};

/// Copies a compact per-cell velocity into the active interior of the padded velocity field.
pub(super) fn commit_velocity<const D: usize>(
    mesh: &Mesh<D>,
    active: &ActiveCells,
    v: &mut [Vector<D>],
    src: impl Fn(usize) -> Vector<D> + Sync,
) {
    let (n0, np0) = (mesh.n[0], mesh.n_pad[0]);
    v.par_chunks_mut(np0).enumerate().for_each(|(r, row)| {
        if let Some(k0) = mesh.interior_row(r) {
            for i in active.cols(k0 / n0, n0) {
                row[GHOST + i] = src(k0 + i);
            }
        }
    });
}

/// Runs `f(k, cell)` for every active cell `k` of a compact per-cell field, row by row in
/// parallel.
pub(super) fn for_active_cells<T: Send>(
    active: &ActiveCells,
    n0: usize,
    field: &mut [T],
    f: impl Fn(usize, &mut T) + Sync,
) {
    field.par_chunks_mut(n0).enumerate().for_each(|(r, row)| {
        for i in active.cols(r, n0) {
            f(r * n0 + i, &mut row[i]);
        }
    });
}

/// A compact per-cell field's chunks, one per unit of [`Mesh::interior_units`]; where the field
/// is not kept (empty: the carried density of a handling other than `mesh_density`), one
/// value per unit of `dummy`, which nothing reads.
pub(super) fn unit_chunks_or_dummy<'a, const D: usize>(
    mesh: &Mesh<D>,
    field: &'a mut [f64],
    dummy: &'a mut Vec<f64>,
) -> rayon::slice::ChunksMut<'a, f64> {
    if field.is_empty() {
        dummy.clear();
        dummy.resize(mesh.interior_units().count, 0.0);
        dummy.par_chunks_mut(1)
    } else {
        field.par_chunks_mut(unit_cells(mesh))
    }
}

/// Compact cells per unit of [`Mesh::interior_units`].
pub(super) fn unit_cells<const D: usize>(mesh: &Mesh<D>) -> usize {
    mesh.interior_units().rows * mesh.n[0]
}

/// An active cell inside a unit of [`InteriorUnits`]: its compact index `k`, its index `kc` in
/// the unit's compact chunk and `q` in the unit's padded chunk.
#[derive(Clone, Copy)]
pub(super) struct UnitCell {
    pub(super) k: usize,
    pub(super) kc: usize,
    pub(super) q: usize,
}

/// Runs `f(padded_unit, compact_chunks, cell)` for every active cell, unit by unit in parallel:
/// the interior units of the padded field `v` zipped with `compact`, one item per unit (chunks
/// of [`unit_cells`] compact cells).
pub(super) fn for_active_in_units<const D: usize, T, C>(
    mesh: &Mesh<D>,
    active: &ActiveCells,
    v: &mut [T],
    compact: C,
    f: impl Fn(&mut [T], &mut C::Item, UnitCell) + Sync,
) where
    T: Send,
    C: IndexedParallelIterator,
{
    let (n0, u) = (mesh.n[0], mesh.interior_units());
    v[u.interior_range()]
        .par_chunks_mut(u.padded)
        .zip(compact)
        .enumerate()
        .for_each(|(unit, (v_unit, mut chunks))| {
            for rr in 0..u.rows {
                let (row, off) = (unit * u.rows + rr, u.row_offset(rr));
                for i in active.cols(row, n0) {
                    let cell = UnitCell {
                        k: row * n0 + i,
                        kc: rr * n0 + i,
                        q: off + i,
                    };
                    f(v_unit, &mut chunks, cell);
                }
            }
        });
}
