//! Steps 2–4 of the `ab2` step in one pass (2D and 3D): each cell's residual goes straight into
//! its time update, so no residual field is stored (24 bytes a cell in 2D).
//!
//! The update writes the velocity in place, while the residual of a cell reads its neighbours'
//! old velocities up to [`Reconstruct::REACH`] cells away. The active slabs (rows in 2D, planes in 3D: one
//! index of the last axis) are split into at most [`BLOCKS`] blocks of consecutive slabs, one
//! task each, and a block's first `g = reach` slabs are its edge:
//! 1. the old velocities of every block's edge (and of the `g` slabs above the last block) are
//!    copied aside;
//! 2. the edges are updated, every block reading the velocity field as it was; their new
//!    velocities wait in the block's buffer;
//! 3. the edges' new velocities are written;
//! 4. each block updates the rest of its slabs in order, reading its own slabs from the field
//!    and the slabs outside it (its edge and the next block's) from the copies. A slab's new
//!    velocities wait in a ring of `g + 1` slabs until the last slab that reads it is done.
//!
//! Every cell thus reads exactly the velocities the two-pass update reads and does the same
//! arithmetic: the results are the two-pass ones bit for bit, for any thread count
//! (`tests/skip.rs` compares them through `set_skip_unneeded(false)`, which takes the
//! two-pass path).

use rayon::prelude::*;

use crate::active::ActiveCells;
use crate::density::DensityRule;
use crate::flux::{PaddedField, Reconstruct};
use crate::force::StressForceKind;
use crate::mesh::{InteriorUnits, Mesh, Vector, GHOST};
use crate::time_integration::HistoryCell;

use super::ab2::CellUpdate;
use super::kinds::WithUpdateKinds;
use super::residual::CellResidual;
use super::scratch::UpdateScratch;
use super::Simulation;

/// At most this many blocks (tasks) per pass: enough for two cores to share the work of a body
/// that fills only part of the mesh, few enough that the edges' buffers stay small.
pub(super) const BLOCKS: usize = 8;

/// The blocks of one pass: `count` blocks of `len` slabs (the last one possibly shorter) from
/// active slab `first` to `end`.
#[derive(Clone, Copy)]
struct Layout {
    first: usize,
    end: usize,
    len: usize,
    count: usize,
}

impl Layout {
    /// The blocks for the active slabs `first..end`, a stencil reaching `g` slabs.
    fn new(first: usize, end: usize, g: usize) -> Self {
        let len = (end - first).div_ceil(BLOCKS).max(g + 1);
        Self {
            first,
            end,
            len,
            count: (end - first).div_ceil(len),
        }
    }

    /// Slabs `s0..s1` of block `b`.
    fn block(&self, b: usize) -> (usize, usize) {
        let s0 = self.first + b * self.len;
        (s0, (s0 + self.len).min(self.end))
    }

    /// The most blocks any pass on `n_last` slabs has.
    fn max_blocks(n_last: usize, g: usize) -> usize {
        BLOCKS.min(n_last.div_ceil(g + 1))
    }
}

/// The fused pass's buffers: old velocities of the edges (`g` padded slabs per block and one
/// more) and each block's new velocities (`g + 1` compact slabs).
#[derive(Clone, Debug, Default)]
pub(super) struct FusedScratch<const D: usize> {
    old: Vec<Vector<D>>,
    new: Vec<Vector<D>>,
}

impl<const D: usize> FusedScratch<D> {
    /// Heap bytes.
    pub(super) fn heap_bytes(&self) -> usize {
        (self.old.capacity() + self.new.capacity()) * std::mem::size_of::<Vector<D>>()
    }

    /// The buffer lengths (old, new) for any pass on `mesh` with a stencil reaching `g`.
    fn lengths(mesh: &Mesh<D>, g: usize) -> (usize, usize) {
        let (slabs, blocks) = (Slabs::of(mesh), Layout::max_blocks(mesh.n[D - 1], g));
        ((blocks + 1) * g * slabs.sp, blocks * (g + 1) * slabs.sc)
    }

    /// Sizes the buffers for `mesh` and reach `g` (nothing is allocated once they are).
    pub(super) fn size_for(&mut self, mesh: &Mesh<D>, g: usize) {
        let (old, new) = Self::lengths(mesh, g);
        self.old.resize(old, Vector::<D>::zeros());
        self.new.resize(new, Vector::<D>::zeros());
    }

    /// Whether fusing holds less than the residual field it replaces (not on meshes of a few
    /// cells per axis, where the edges are a large part of every block).
    pub(super) fn saves_memory(mesh: &Mesh<D>, g: usize) -> bool {
        let (old, new) = Self::lengths(mesh, g);
        (old + new) * std::mem::size_of::<Vector<D>>()
            < mesh.num_cells() * std::mem::size_of::<(f64, Vector<D>)>()
    }
}

/// The old velocities a block's later slabs read: the block's edge (`lo`, from padded cell
/// `lo_start`), its own slabs (`mid`, from `mid_start`: not yet written where they are read)
/// and the next block's edge (`hi`, from `hi_start`).
struct Window<'a, const D: usize> {
    lo: &'a [Vector<D>],
    mid: &'a [Vector<D>],
    hi: &'a [Vector<D>],
    lo_start: usize,
    mid_start: usize,
    hi_start: usize,
}

impl<const D: usize> PaddedField<Vector<D>> for Window<'_, D> {
    #[inline(always)]
    fn at(&self, p: usize) -> Vector<D> {
        if p >= self.mid_start {
            if p < self.hi_start {
                self.mid[p - self.mid_start]
            } else {
                self.hi[p - self.hi_start]
            }
        } else {
            self.lo[p - self.lo_start]
        }
    }
}

/// A block's own slabs alone (`data` from padded cell `start`), for the slabs whose stencil
/// stays inside them.
struct Offset<'a, const D: usize> {
    data: &'a [Vector<D>],
    start: usize,
}

impl<const D: usize> PaddedField<Vector<D>> for Offset<'_, D> {
    #[inline(always)]
    fn at(&self, p: usize) -> Vector<D> {
        self.data[p - self.start]
    }
}

/// The geometry the loops share: padded cells per slab `sp`, compact cells per slab `sc`, rows
/// per slab and cells per row.
#[derive(Clone, Copy)]
struct Slabs {
    sp: usize,
    sc: usize,
    rows: usize,
    n0: usize,
}

impl Slabs {
    fn of<const D: usize>(mesh: &Mesh<D>) -> Self {
        let u = mesh.interior_units();
        Self {
            sp: u.padded,
            sc: u.rows * mesh.n[0],
            rows: u.rows,
            n0: mesh.n[0],
        }
    }

    /// Writes the new velocities `new` (a compact slab) of the active cells of slab `s` into
    /// `v_slab` (the slab in the padded field).
    #[inline]
    fn write<const D: usize>(
        &self,
        active: &ActiveCells,
        u: &InteriorUnits,
        s: usize,
        v_slab: &mut [Vector<D>],
        new: &[Vector<D>],
    ) {
        self.for_active(active, s, |rr, i| {
            v_slab[u.row_offset(rr) + i] = new[rr * self.n0 + i];
        });
    }

    /// Calls `f(rr, i)` for every active cell of slab `s` (row `rr` of the slab, column `i`).
    #[inline(always)]
    fn for_active(&self, active: &ActiveCells, s: usize, mut f: impl FnMut(usize, usize)) {
        for rr in 0..self.rows {
            for i in active.cols(s * self.rows + rr, self.n0) {
                f(rr, i);
            }
        }
    }
}

impl<const D: usize> Simulation<D> {
    /// Whether the `ab2` step fuses steps 2–4: in 2D and 3D where that holds less memory than
    /// the residual field, unless skipping is off (then the residual is stored, as
    /// [`Simulation::set_skip_unneeded`] promises every pass).
    pub(super) fn fuses_update(&self) -> bool {
        D >= 2
            && self
                .setup
                .scene
                .scheme
                .time_integrator
                .traits()
                .fuses_update
            && self.setup.skip_unneeded
            && FusedScratch::saves_memory(&self.setup.mesh, self.velocity_reach())
    }

    /// How many cells along each axis a cell's residual reads the velocity: the advection's
    /// reach or the stress force's, the larger.
    fn velocity_reach(&self) -> usize {
        let scheme = &self.setup.scene.scheme;
        scheme
            .reconstruction
            .reach()
            .max(scheme.stress_force.traits().velocity_reach)
    }

    /// Sizes the step's scratch for the path it takes: the fused pass's buffers or the residual
    /// field (so that the memory accounting holds from the start and a step allocates nothing).
    pub(super) fn size_step_scratch(&mut self) {
        if self.fuses_update() {
            let g = self.velocity_reach();
            self.scratch.update.fused.size_for(&self.setup.mesh, g);
        } else {
            let n = self.setup.mesh.num_cells();
            self.scratch
                .residual
                .values
                .resize(n, (0.0, Vector::<D>::zeros()));
            self.scratch.update.fused = FusedScratch::default();
        }
    }

    /// Steps 2–4 in one pass, timed as the residual; the scheme's stress force, reconstruction
    /// and density handling are dispatched here, once (`kinds.rs`).
    pub(super) fn residual_and_update(&mut self, t: f64, dt: f64) {
        struct Job<'s, const D: usize> {
            sim: &'s mut Simulation<D>,
            t: f64,
            dt: f64,
        }
        impl<const D: usize> WithUpdateKinds for Job<'_, D> {
            type Output = ();
            fn run<F: StressForceKind, R: Reconstruct, Rho: DensityRule>(self) {
                self.sim
                    .residual_and_update_with::<F, R, Rho>(self.t, self.dt);
            }
        }
        let scheme = self.setup.scene.scheme;
        super::kinds::dispatch_update(&scheme, Job { sim: self, t, dt });
    }

    fn residual_and_update_with<F: StressForceKind, R: Reconstruct, Rho: DensityRule>(
        &mut self,
        t: f64,
        dt: f64,
    ) {
        self.prepare_residual::<F>(true);
        let g = self.velocity_reach();
        let (setup, fields) = (&self.setup, &self.fields);
        let pass = Pass::<D, F, R, Rho> {
            slabs: Slabs::of(&setup.mesh),
            active: &self.scratch.band.extension.active,
            mesh: &setup.mesh,
            cell_res: CellResidual::new(setup, fields, &self.scratch.residual.force, true, true),
            cell_upd: CellUpdate::new(setup, fields, self.state.dt_prev, true, t, dt),
        };
        let history = <Rho::History<D> as HistoryCell<D>>::cells(&mut self.state.ab2_history)
            .expect("the ab2 step keeps a history of the density handling's kind");
        let (v, carried) = (&mut self.state.v, &mut self.state.rho_carried);
        self.scratch
            .update
            .fused_pass(&pass, g, v, carried, history);
    }
}

impl<const D: usize> UpdateScratch<D> {
    /// The fused pass (the module's steps 1–4) over the active slabs with the pass's residual
    /// and update: `v` and `carried` (the carried density, empty outside `mesh_density`) in
    /// place, the history taking each cell's residual; `g` is the velocity stencil's reach.
    fn fused_pass<F: StressForceKind, R: Reconstruct, Rho: DensityRule>(
        &mut self,
        pass: &Pass<'_, D, F, R, Rho>,
        g: usize,
        v: &mut [Vector<D>],
        carried: &mut [f64],
        history: &mut [Rho::History<D>],
    ) {
        let (slabs, active) = (pass.slabs, pass.active);
        let n_last = pass.mesh.n[D - 1];
        let nonempty = |s: &usize| {
            (0..slabs.rows).any(|rr| !active.cols(s * slabs.rows + rr, slabs.n0).is_empty())
        };
        let Some(first) = (0..n_last).find(nonempty) else {
            return;
        };
        let end = (0..n_last).rev().find(nonempty).map_or(first, |s| s + 1);
        let run = Run {
            pass,
            layout: Layout::new(first, end, g),
            g,
        };
        let (buf, dummy) = (&mut self.fused, &mut self.unit_dummy);
        buf.size_for(pass.mesh, g);
        run.copy_old_edges(v, &mut buf.old);
        let chunks = block_chunks(history, carried, dummy, &run.compact(), &run.layout, slabs);
        run.update_edges(v, &mut buf.new, chunks);
        run.write_edges(v, &buf.new);
        let chunks = block_chunks(history, carried, dummy, &run.compact(), &run.layout, slabs);
        run.update_blocks(v, &buf.old, &mut buf.new, chunks);
    }
}

/// One fused pass over the active slabs: its blocks and the stencil's reach `g`.
struct Run<'p, 'a, const D: usize, F, R, Rho> {
    pass: &'p Pass<'a, D, F, R, Rho>,
    layout: Layout,
    g: usize,
}

/// Per block, its chunk of the history and of the carried density (or a dummy value).
type BlockChunks<'a, H> =
    rayon::iter::Zip<rayon::slice::ChunksMut<'a, H>, rayon::slice::ChunksMut<'a, f64>>;

impl<const D: usize, F: StressForceKind, R: Reconstruct, Rho: DensityRule>
    Run<'_, '_, D, F, R, Rho>
{
    /// The compact cells of the active slabs.
    fn compact(&self) -> std::ops::Range<usize> {
        let sc = self.pass.slabs.sc;
        self.layout.first * sc..self.layout.end * sc
    }

    /// The padded cells of the active slabs.
    fn padded(&self) -> std::ops::Range<usize> {
        let sp = self.pass.slabs.sp;
        (GHOST + self.layout.first) * sp..(GHOST + self.layout.end) * sp
    }

    /// Step 1: the old velocities of the edges, and of the slabs above the last block, into `old`.
    fn copy_old_edges(&self, v: &[Vector<D>], old: &mut [Vector<D>]) {
        let (layout, sp, g) = (&self.layout, self.pass.slabs.sp, self.g);
        old.par_chunks_mut(g * sp)
            .take(layout.count + 1)
            .enumerate()
            .for_each(|(b, copy)| {
                let s0 = if b == layout.count {
                    layout.end
                } else {
                    layout.block(b).0
                };
                let from = (GHOST + s0) * sp;
                copy.copy_from_slice(&v[from..from + g * sp]);
            });
    }

    /// Step 2: the edges' new velocities into the blocks' buffers `new`, from the field as it was.
    fn update_edges(
        &self,
        v: &[Vector<D>],
        new: &mut [Vector<D>],
        chunks: BlockChunks<'_, Rho::History<D>>,
    ) {
        let (layout, slabs, g) = (&self.layout, self.pass.slabs, self.g);
        new.par_chunks_mut((g + 1) * slabs.sc)
            .zip(chunks)
            .enumerate()
            .for_each(|(b, (new, (hist, carried)))| {
                let (s0, s1) = layout.block(b);
                for s in s0..(s0 + g).min(s1) {
                    let j = (s - s0) * slabs.sc;
                    self.pass
                        .slab(s, s0, v, &mut new[j..j + slabs.sc], hist, carried);
                }
            });
    }

    /// Step 3: the edges' new velocities from the blocks' buffers `new` into the field.
    fn write_edges(&self, v: &mut [Vector<D>], new: &[Vector<D>]) {
        let (layout, slabs, g) = (&self.layout, self.pass.slabs, self.g);
        let u = self.pass.mesh.interior_units();
        v[self.padded()]
            .par_chunks_mut(layout.len * slabs.sp)
            .zip(new.par_chunks((g + 1) * slabs.sc))
            .enumerate()
            .for_each(|(b, (v_block, new))| {
                let (s0, s1) = layout.block(b);
                for s in s0..(s0 + g).min(s1) {
                    let j = s - s0;
                    let (v_slab, new) = (&mut v_block[j * slabs.sp..], &new[j * slabs.sc..]);
                    slabs.write(self.pass.active, &u, s, v_slab, new);
                }
            });
    }

    /// Step 4: the rest of each block, slab by slab, through a ring of `g + 1` slabs (the blocks'
    /// buffers `ring`), reading the edges' old velocities from `old`.
    fn update_blocks(
        &self,
        v: &mut [Vector<D>],
        old: &[Vector<D>],
        ring: &mut [Vector<D>],
        chunks: BlockChunks<'_, Rho::History<D>>,
    ) {
        let (layout, slabs, g) = (&self.layout, self.pass.slabs, self.g);
        let (u, active) = (self.pass.mesh.interior_units(), self.pass.active);
        v[self.padded()]
            .par_chunks_mut(layout.len * slabs.sp)
            .zip(ring.par_chunks_mut((g + 1) * slabs.sc))
            .zip(chunks)
            .enumerate()
            .for_each(|(b, ((v_block, ring), (hist, carried)))| {
                let (s0, s1) = layout.block(b);
                if s0 + g >= s1 {
                    return;
                }
                let edge = g * slabs.sp;
                let slot = |s: usize| (s - s0 - g) % (g + 1) * slabs.sc;
                let write_back = |v_block: &mut [Vector<D>], ring: &[Vector<D>], s: usize| {
                    let j = s - s0;
                    let (v_slab, new) = (&mut v_block[j * slabs.sp..], &ring[slot(s)..]);
                    slabs.write(active, &u, s, v_slab, new);
                };
                for s in s0 + g..s1 {
                    let r = slot(s);
                    let out = &mut ring[r..r + slabs.sc];
                    if s >= s0 + 2 * g && s + g < s1 {
                        // The stencil stays in the block's own slabs.
                        let own = Offset {
                            data: &v_block[edge..],
                            start: (GHOST + s0 + g) * slabs.sp,
                        };
                        self.pass.slab(s, s0, &own, out, hist, carried);
                    } else {
                        let window = Window {
                            lo: &old[b * edge..(b + 1) * edge],
                            mid: &v_block[edge..],
                            hi: &old[(b + 1) * edge..(b + 2) * edge],
                            lo_start: (GHOST + s0) * slabs.sp,
                            mid_start: (GHOST + s0 + g) * slabs.sp,
                            hi_start: (GHOST + s1) * slabs.sp,
                        };
                        self.pass.slab(s, s0, &window, out, hist, carried);
                    }
                    if s >= s0 + 2 * g {
                        write_back(v_block, ring, s - g);
                    }
                }
                for s in (s0 + g).max(s1.saturating_sub(g))..s1 {
                    write_back(v_block, ring, s);
                }
            });
    }
}

/// What every slab of the pass reads.
struct Pass<'a, const D: usize, F, R, Rho> {
    slabs: Slabs,
    active: &'a ActiveCells,
    mesh: &'a Mesh<D>,
    cell_res: CellResidual<'a, D, F, R>,
    cell_upd: CellUpdate<'a, D, Rho>,
}

impl<const D: usize, F: StressForceKind, R: Reconstruct, Rho: DensityRule> Pass<'_, D, F, R, Rho> {
    /// Steps 2–4 for the active cells of slab `s` of the block from slab `s0`, reading the old
    /// velocities from `v`: their new velocities into `out` (one compact slab), their history
    /// and carried density into the block's chunks `hist` and `carried` (one dummy value
    /// outside `mesh_density`).
    #[inline(always)]
    fn slab<H: HistoryCell<D>, V: PaddedField<Vector<D>> + ?Sized>(
        &self,
        s: usize,
        s0: usize,
        v: &V,
        out: &mut [Vector<D>],
        hist: &mut [H],
        carried: &mut [f64],
    ) {
        let sl = &self.slabs;
        let mut sink = 0.0;
        sl.for_active(self.active, s, |rr, i| {
            let j = rr * sl.n0 + i;
            let kc = (s - s0) * sl.sc + j;
            let p = self.mesh.padded(s * sl.sc + j);
            let res = self.cell_res.at_shared(p, v);
            let c = if Rho::CARRIES_DENSITY {
                &mut carried[kc]
            } else {
                &mut sink
            };
            out[j] = self.cell_upd.apply(p, &v.at(p), res, &mut hist[kc], c);
        });
    }
}

/// Per block of `layout`, the chunks of the history and of the carried density over the
/// `compact` range (`mesh_density`), or one dummy value per block that nothing reads (the other
/// handlings keep none).
fn block_chunks<'a, H: Send>(
    history: &'a mut [H],
    carried: &'a mut [f64],
    dummy: &'a mut Vec<f64>,
    compact: &std::ops::Range<usize>,
    layout: &Layout,
    slabs: Slabs,
) -> BlockChunks<'a, H> {
    let block = layout.len * slabs.sc;
    let carried = if carried.is_empty() {
        dummy.clear();
        dummy.resize(layout.count, 0.0);
        dummy.par_chunks_mut(1)
    } else {
        carried[compact.clone()].par_chunks_mut(block)
    };
    history[compact.clone()].par_chunks_mut(block).zip(carried)
}
