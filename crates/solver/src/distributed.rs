//! Distributed runs: the mesh split into blocks, one per rank, each run by an ordinary
//! [`Simulation`] on its block and a halo, and made whole after every step by one exchange.
//!
//! # The decomposition
//!
//! The ranks form a Cartesian grid ([`Decomposition`]): each axis is cut into `dims[a]` nearly
//! equal slabs, so rank `r` owns a box of cells. Its simulation runs on that box widened by
//! `halo` cells towards every neighbour (a deep halo), with the whole mesh's origin, cell size
//! and global cell indices ([`Mesh::part`]), so that every coordinate, every seeded marker and
//! every stencil in the owned cells is computed from the same numbers as on the whole mesh.
//!
//! # One exchange per step
//!
//! Inside a step the halo is computed like any other cell, but its outer cells miss what lies
//! beyond the block (the cut faces act as outflow faces, and markers leaving through them are
//! dropped uncounted). The error this makes travels at most one stencil reach per phase, so it
//! stays inside the halo for the whole step when the halo is deep enough ([`halo_depth`]: every
//! phase's reach added up). After the step the owners overwrite it:
//!
//! 1. every rank drops the markers outside its owned cells;
//! 2. axis by axis (so that edges and corners come along in the later axes), each rank sends
//!    the `halo` layers of cells next to each neighbour — the state a step carries in a cell
//!    ([`Simulation::pack_cell`]) and the markers in those cells, ghost markers in the
//!    receiver's halo — and takes the neighbour's into its halo; markers that moved into a
//!    neighbour's owned cells migrate this way too, since they are in its halo here;
//! 3. the markers are sorted by cell again.
//!
//! Across a periodic face that is cut, the markers are sent shifted by the period.
//! At the start, a part whose halo crosses a cut periodic face has no markers there (it lies
//! outside the domain, where none is seeded): it initialises its mesh again after the first
//! exchange has brought them.
//! Fields given as functions of position (a body force, an initial velocity) are evaluated at the
//! centre of the cell a halo cell beyond a periodic face images, not where it lies
//! ([`Mesh::centre_wrapped`]): the field need not be periodic beyond the domain.
//!
//! # Identical results
//!
//! Within a cell the markers keep the order they have on the whole mesh (the list is the whole
//! list restricted to the block, sorted by the same stable sort), the time step is the largest
//! signal speed over the owned cells and markers of all ranks (a maximum, exact), and the
//! owned cells' arithmetic is the whole mesh's, so the state of every cell and marker is the same
//! bit for bit as the single-process run — except where a periodic axis is cut. There the halo
//! holds the cells and markers of the other end of the domain one period away (markers shifted by
//! the period, so `x − L` where the single process keeps `x` and wraps after the move), and the
//! markers that cross the periodic face reach their new owner in another order within their cell:
//! the results differ by rounding, amplified as any rounding is (9.0e-13 relative in
//! `verification/scenes/distributed/periodic_ball_2d.json`, exactly what a one-ulp change of the
//! ball's initial velocity makes on one process); `scripts/mpi-check` allows 1e-10.
//! [`Decomposition::new`] cuts non-periodic axes first. The diagnostics are sums over the owned
//! cells of each rank added in rank order: the same to rounding (1e-12 relative), not bitwise,
//! since the whole-mesh sums add in fixed chunks of the global order.
//!
//! Parts compute every cell (the active-cell skip of [`crate::active`] is per process and would
//! differ in the halo; skipping changes no result, `tests/skip.rs`).
//!
//! The transport is a [`Comm`]: MPI (`MpiComm`, cargo feature `mpi`) or threads in one process
//! ([`ThreadComm`], for the tests).

use std::sync::mpsc::{channel, Receiver, Sender};

use rayon::prelude::*;
use std::time::Instant;

use crate::diagnostics::Diagnostics;
use crate::error::SolverError;
use crate::markers::{unravel_compact, Markers};
use crate::mesh::{Mesh, Vector};
use crate::scene::{Face, TimeIntegrator, ValidScene};
use crate::simulation::{Progress, Simulation};

/// What the ranks of a distributed run exchange: point-to-point byte messages and all-gathers.
/// Every rank makes the same calls in the same order.
pub trait Comm {
    /// This rank, `0..size`.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Sends `data` (not empty) to rank `to` and receives the message rank `from` sends this
    /// rank (either may be absent; both may be the same rank).
    fn send_receive(&self, to: Option<usize>, data: &[u8], from: Option<usize>) -> Option<Vec<u8>>;
    /// Every rank's `data`, in rank order, on every rank.
    fn all_gather(&self, data: &[u8]) -> Vec<Vec<u8>>;
}

/// The largest `x` over all ranks (exact).
pub fn all_max(comm: &dyn Comm, x: f64) -> f64 {
    all_f64(comm, &[x])
        .iter()
        .map(|v| v[0])
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Every rank's values, in rank order.
fn all_f64(comm: &dyn Comm, x: &[f64]) -> Vec<Vec<f64>> {
    let mut w = Wire::default();
    w.put_all(x.iter());
    comm.all_gather(&w.0)
        .iter()
        .map(|b| {
            let mut r = WireReader::new(b);
            (0..x.len()).map(|_| r.get()).collect()
        })
        .collect()
}

/// Ranks as threads of one process, exchanging over channels: the distributed driver without an
/// MPI library (the tests run it against the single-process run).
pub struct ThreadComm {
    rank: usize,
    to: Vec<Sender<Vec<u8>>>,
    from: Vec<Receiver<Vec<u8>>>,
}

impl ThreadComm {
    /// `n` connected ranks, one per thread to move to.
    pub fn group(n: usize) -> Vec<ThreadComm> {
        // channels[i][j] carries rank i's messages to rank j.
        let (mut to, mut from): (Vec<Vec<_>>, Vec<Vec<_>>) = (0..n)
            .map(|_| (0..n).map(|_| channel::<Vec<u8>>()).unzip())
            .unzip();
        // Rank j receives from every i: column j of the receivers.
        let mut columns: Vec<Vec<Receiver<Vec<u8>>>> = (0..n).map(|_| Vec::new()).collect();
        for row in &mut from {
            for (j, r) in row.drain(..).enumerate() {
                columns[j].push(r);
            }
        }
        to.drain(..)
            .zip(columns)
            .enumerate()
            .map(|(rank, (to, from))| ThreadComm { rank, to, from })
            .collect()
    }

    fn recv(&self, from: usize) -> Vec<u8> {
        self.from[from]
            .recv()
            .unwrap_or_else(|_| panic!("rank {} lost rank {from}", self.rank))
    }
}

impl Comm for ThreadComm {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.to.len()
    }

    fn send_receive(&self, to: Option<usize>, data: &[u8], from: Option<usize>) -> Option<Vec<u8>> {
        if let Some(t) = to {
            // A peer that already stopped (after an error) no longer listens.
            let _ = self.to[t].send(data.to_vec());
        }
        from.map(|f| self.recv(f))
    }

    fn all_gather(&self, data: &[u8]) -> Vec<Vec<u8>> {
        for (r, t) in self.to.iter().enumerate() {
            if r != self.rank {
                let _ = t.send(data.to_vec());
            }
        }
        (0..self.size())
            .map(|r| {
                if r == self.rank {
                    data.to_vec()
                } else {
                    self.recv(r)
                }
            })
            .collect()
    }
}

/// What a run on thread ranks gives back: rank 0's state image, its diagnostics and the
/// decomposition.
pub type ThreadRun<const D: usize> = (Vec<u8>, Vec<Diagnostics>, Decomposition<D>);

/// Runs `scene` on `ranks` ranks, each a thread with a one-thread rayon pool, exchanging over
/// [`ThreadComm`] (halo depth `halo`, the scheme's own when `None`). An error when the mesh does
/// not split into `ranks` parts, when the run stops (rank 0's error: every rank stops at the same
/// step) or when a rank's thread panics.
pub fn run_on_threads<const D: usize>(
    scene: &ValidScene<D>,
    ranks: usize,
    halo: Option<usize>,
) -> Result<ThreadRun<D>, String> {
    let handles: Vec<_> = ThreadComm::group(ranks)
        .into_iter()
        .map(|comm| {
            let scene = scene.clone();
            std::thread::spawn(move || -> Result<Option<ThreadRun<D>>, String> {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(1)
                    .build()
                    .map_err(|e| format!("a rank's thread pool: {e}"))?;
                pool.install(|| {
                    let mut d = DistributedSimulation::new(scene, comm, halo)?;
                    d.run(&mut |_| {}).map_err(|e| e.to_string())?;
                    let layout = d.decomposition();
                    Ok(d.state_image()
                        .map(|image| (image, d.history().to_vec(), layout)))
                })
            })
        })
        .collect();
    let mut out = None;
    let mut first_error = None;
    for (rank, h) in handles.into_iter().enumerate() {
        match h.join() {
            Ok(Ok(Some(run))) => out = Some(run),
            Ok(Ok(None)) => {}
            Ok(Err(e)) => {
                first_error.get_or_insert(format!("rank {rank}: {e}"));
            }
            Err(_) => {
                first_error.get_or_insert(format!("rank {rank}: its thread panicked"));
            }
        }
    }
    match (first_error, out) {
        (Some(e), _) => Err(e),
        (None, Some(run)) => Ok(run),
        (None, None) => Err("no rank assembled the state image".into()),
    }
}

/// How two runs' diagnostics differ: the largest difference relative to the scale of its kind
/// over both histories (the energies share one scale, as do the masses; the momentum components
/// share the largest of their magnitudes and of the mass times the largest speed; Δt, the J
/// range and the largest speed are each their own), 0 when they are the same values; an error
/// when they are not the same rows (output steps and marker counts).
pub fn diagnostics_difference(a: &[Diagnostics], b: &[Diagnostics]) -> Result<f64, String> {
    if a.len() != b.len() {
        return Err(format!("{} output rows against {}", a.len(), b.len()));
    }
    for (x, y) in a.iter().zip(b) {
        if (x.step, x.markers) != (y.step, y.markers) {
            return Err(format!(
                "output at step {} with {} markers against step {} with {}",
                x.step, x.markers, y.step, y.markers
            ));
        }
    }
    // (values, the smallest scale of their kind): momentum is measured against the total
    // mass times the largest speed (it is zero to rounding in a standing or manufactured motion).
    type Kind = fn(&Diagnostics) -> (Vec<f64>, f64);
    let kinds: [Kind; 7] = [
        |d| (vec![d.kinetic_energy, d.strain_energy], 0.0),
        |d| {
            (
                vec![d.marker_mass, d.mesh_mass, d.inflow_mass, d.outflow_mass],
                0.0,
            )
        },
        |d| {
            (
                d.momentum.clone(),
                d.marker_mass.max(d.mesh_mass) * d.max_speed,
            )
        },
        |d| (vec![d.dt], 0.0),
        |d| (vec![d.min_j, d.max_j], 0.0),
        |d| (vec![d.max_speed], 0.0),
        |d| (vec![d.time], 0.0),
    ];
    let mut worst = 0.0_f64;
    for kind in kinds {
        let (mut va, mut vb, mut scale) = (Vec::new(), Vec::new(), f64::MIN_POSITIVE);
        for (x, y) in a.iter().zip(b) {
            let ((p, sp), (q, sq)) = (kind(x), kind(y));
            scale = scale.max(sp).max(sq);
            va.extend(p);
            vb.extend(q);
        }
        scale = va.iter().chain(&vb).fold(scale, |m, x| m.max(x.abs()));
        for (p, q) in va.iter().zip(&vb) {
            if p.to_bits() != q.to_bits() {
                let d = (p - q).abs() / scale;
                worst = worst.max(if d.is_nan() { f64::INFINITY } else { d });
            }
        }
    }
    Ok(worst)
}

/// A little-endian byte buffer of `f64`s.
#[derive(Default)]
pub struct Wire(pub Vec<u8>);

impl Wire {
    /// Appends one value.
    #[inline]
    pub fn put(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }

    /// Appends every value.
    #[inline]
    pub fn put_all<'a>(&mut self, xs: impl Iterator<Item = &'a f64>) {
        for x in xs {
            self.put(*x);
        }
    }
}

/// Reads a [`Wire`]'s values in order.
pub struct WireReader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> WireReader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, at: 0 }
    }

    /// The next value.
    #[inline]
    pub fn get(&mut self) -> f64 {
        let b: [u8; 8] = self.bytes[self.at..self.at + 8]
            .try_into()
            .expect("8 bytes");
        self.at += 8;
        f64::from_le_bytes(b)
    }

    /// The next values into `xs`.
    #[inline]
    pub fn get_into<'b>(&mut self, xs: impl Iterator<Item = &'b mut f64>) {
        for x in xs {
            *x = self.get();
        }
    }

    /// Whether every value was read.
    pub fn done(&self) -> bool {
        self.at == self.bytes.len()
    }
}

/// The halo depth (cells) a step needs: the longest chain of stencils a step applies, so that
/// what the cut faces get wrong (the transfer misses the markers beyond them, the ghosts beyond
/// them are outflow copies) never reaches an owned cell before the exchange. In cells from the
/// cut: the transfer's neighbour blocks (`transfer_reach`), the void band's classification (2),
/// the reconstruction of the residual (2), the velocity extension into the band (2), the
/// gradient and its extension (1 + 2), the markers' interpolation stencil (1) and their motion
/// within the step (under one cell at C ≤ 1). `verlet` starts from exchanged mesh fields but adds
/// a second residual after its drift: residual (2), extension (2), gradient (3), markers (2),
/// transfer, band (2), residual (2), extension (2). `tests/distributed.rs` finds the results
/// differ with a shallower halo.
pub fn halo_depth(integrator: TimeIntegrator, transfer_reach: usize) -> usize {
    match integrator {
        TimeIntegrator::Ab2 => transfer_reach + 2 + 2 + 2 + 3 + 2,
        TimeIntegrator::Verlet => 2 + 2 + 3 + 2 + transfer_reach + 2 + 2 + 2,
    }
}

/// Values (`f64`, 8 bytes each) the exchange sends per halo cell under `scheme`: velocity (D),
/// ρ, σ (D²), c, status, marker proximity, the carried density and the AB2 history (1 + D for the
/// conservative handlings, D for the velocity forms, none under `verlet`).
pub fn cell_values(dimension: usize, scheme: &crate::scene::SchemeOptions) -> usize {
    let d = dimension;
    let history = match (scheme.time_integrator, scheme.density.is_conservative()) {
        (TimeIntegrator::Verlet, _) => 0,
        (TimeIntegrator::Ab2, true) => 1 + d,
        (TimeIntegrator::Ab2, false) => d,
    };
    d + 1 + d * d + 1 + 1 + 1 + 1 + history
}

/// Values (`f64`) the exchange sends per ghost or migrating marker: x and X (D each), F (9), V0,
/// the current volume, the material, ρ, σ (D²) and c.
pub fn marker_values(dimension: usize) -> usize {
    2 * dimension + 9 + 5 + dimension * dimension
}

/// How the ranks split the mesh: `dims[a]` slabs along axis `a` (rank `r` at grid coordinates
/// `r = c0 + dims0 (c1 + dims1 c2)`), with `halo` cells of halo.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Decomposition<const D: usize> {
    /// Ranks along each axis.
    pub dims: [usize; D],
    /// Halo depth (cells).
    pub halo: usize,
}

impl<const D: usize> Decomposition<D> {
    /// The grid for `ranks` ranks: each prime factor of `ranks` (largest first) cuts the axis
    /// whose parts are then longest, a non-periodic axis whenever one has parts at least as
    /// long as `2 halo` after the cut (bitwise results, see the module doc), so that every part
    /// keeps at least `halo` cells along a cut axis. An error when the mesh is too small.
    pub fn new(
        cells: [usize; D],
        periodic: [bool; D],
        ranks: usize,
        halo: usize,
    ) -> Result<Self, String> {
        if ranks == 0 {
            return Err("a distributed run needs at least one rank".into());
        }
        let mut primes = Vec::new();
        let mut m = ranks;
        let mut f = 2;
        while m > 1 {
            while m.is_multiple_of(f) {
                primes.push(f);
                m /= f;
            }
            f += 1;
        }
        primes.reverse();
        let mut dims = [1usize; D];
        for p in primes {
            let part = |a: usize| cells[a] / (dims[a] * p);
            let longest = |pred: &dyn Fn(usize) -> bool| {
                (0..D)
                    .filter(|&a| pred(a))
                    .max_by_key(|&a| (part(a), a))
                    .filter(|&a| part(a) >= halo.max(1))
            };
            let axis = longest(&|a| !periodic[a] && part(a) >= 2 * halo)
                .or_else(|| longest(&|_| true))
                .ok_or_else(|| {
                    format!(
                        "the mesh ({cells:?} cells) is too small for {ranks} ranks: every part \
                         needs at least {halo} cells (the halo depth) along a cut axis"
                    )
                })?;
            dims[axis] *= p;
        }
        Ok(Self { dims, halo })
    }

    /// Grid coordinates of `rank`.
    fn coords(&self, rank: usize) -> [usize; D] {
        let mut rem = rank;
        std::array::from_fn(|a| {
            let c = rem % self.dims[a];
            rem /= self.dims[a];
            c
        })
    }

    /// Rank at grid coordinates `c`.
    fn rank_of(&self, c: [usize; D]) -> usize {
        let (mut r, mut s) = (0, 1);
        for a in 0..D {
            r += c[a] * s;
            s *= self.dims[a];
        }
        r
    }
}

/// One rank's block: the cells it owns and its neighbours.
#[derive(Clone, Debug)]
struct Part<const D: usize> {
    /// Halo cells below and above the owned ones per axis (0 at a face of the whole mesh).
    halo: [[usize; 2]; D],
    /// Owned cells per axis.
    owned_n: [usize; D],
    /// The neighbour rank below and above per axis.
    neighbour: [[Option<usize>; 2]; D],
    /// Whether that neighbour is across a periodic face (markers sent to it shift by the period).
    wraps: [[bool; 2]; D],
}

/// A distributed run: this rank's part of the whole simulation.
pub struct DistributedSimulation<const D: usize, C: Comm> {
    sim: Simulation<D>,
    comm: C,
    layout: Decomposition<D>,
    part: Part<D>,
    /// Bytes this rank sent in halo exchanges (cells, markers).
    sent: (u64, u64),
    /// Wall time in the exchanges and reductions (s).
    comm_time: f64,
}

impl<const D: usize, C: Comm> DistributedSimulation<D, C> {
    /// This rank's part of `scene`, split over `comm`'s ranks with the halo depth `halo` (the
    /// scheme's [`halo_depth`] when `None`), seeded and made whole by a first exchange.
    pub fn new(scene: ValidScene<D>, comm: C, halo: Option<usize>) -> Result<Self, String> {
        let periodic: [bool; D] =
            std::array::from_fn(|a| matches!(scene.faces[a][0], Face::Periodic));
        let reach = crate::transfer::block_reach(&scene);
        let halo = halo.unwrap_or_else(|| halo_depth(scene.scheme.time_integrator, reach));
        let layout = Decomposition::new(scene.cells, periodic, comm.size(), halo)?;
        let c = layout.coords(comm.rank());
        let n = scene.cells;
        let mut part = Part {
            halo: [[0; 2]; D],
            owned_n: [0; D],
            neighbour: [[None; 2]; D],
            wraps: [[false; 2]; D],
        };
        let mut owned_lo = [0usize; D];
        for a in 0..D {
            let k = layout.dims[a];
            owned_lo[a] = c[a] * n[a] / k;
            part.owned_n[a] = (c[a] + 1) * n[a] / k - owned_lo[a];
            if k == 1 {
                continue;
            }
            for side in 0..2 {
                let at_face = if side == 0 { c[a] == 0 } else { c[a] + 1 == k };
                if at_face && !periodic[a] {
                    continue;
                }
                let mut nc = c;
                nc[a] = if side == 0 {
                    (c[a] + k - 1) % k
                } else {
                    (c[a] + 1) % k
                };
                part.neighbour[a][side] = Some(layout.rank_of(nc));
                part.wraps[a][side] = at_face;
                part.halo[a][side] = halo;
            }
        }
        let h = scene.cell_size();
        let offset: [isize; D] =
            std::array::from_fn(|a| owned_lo[a] as isize - part.halo[a][0] as isize);
        let local_n: [usize; D] =
            std::array::from_fn(|a| part.owned_n[a] + part.halo[a][0] + part.halo[a][1]);
        let mesh = Mesh::part(n, scene.domain_min, h, offset, local_n);
        let mut local = scene.clone();
        local.cells = local_n;
        let mut cuts = [[false; 2]; D];
        for a in 0..D {
            for side in 0..2 {
                if part.neighbour[a][side].is_none() {
                    continue;
                }
                cuts[a][side] = true;
                local.faces[a][side] = Face::Outflow;
                if side == 0 {
                    local.domain_min[a] = mesh.face_lo(a);
                } else {
                    local.domain_max[a] = mesh.face_hi(a);
                }
            }
        }
        let owned: Vec<bool> = (0..mesh.num_cells())
            .map(|k| {
                let idx = unravel_compact(&mesh, k);
                (0..D).all(|a| {
                    idx[a] >= part.halo[a][0] && idx[a] < part.halo[a][0] + part.owned_n[a]
                })
            })
            .collect();
        let sim = Simulation::build(local, mesh, Some(owned), cuts, periodic);
        let mut this = Self {
            sim,
            comm,
            layout,
            part,
            sent: (0, 0),
            comm_time: 0.0,
        };
        this.exchange();
        if periodic.iter().zip(&layout.dims).any(|(&p, &k)| p && k > 1) {
            // A cut periodic face: the part's halo beyond it lies outside the domain, where no
            // marker is seeded, so the first transfer missed the markers across the face in the
            // owned cells next to it (their density, status and hence initial velocity; the
            // carried density of `mesh_density` keeps the error). The exchange has brought those
            // markers: initialise again with them, and make the halo whole again.
            this.sim.initialise_mesh();
            this.exchange();
        }
        let speed = all_max(&this.comm, this.sim.signal_speed());
        this.sim.set_signal_speed(speed, true);
        let d = this.diagnostics(0.0);
        this.sim.push_history(d);
        Ok(this)
    }

    /// This rank's simulation (its part and halo).
    pub fn local(&self) -> &Simulation<D> {
        &self.sim
    }

    /// The decomposition.
    pub fn decomposition(&self) -> Decomposition<D> {
        self.layout
    }

    /// The transport.
    pub fn comm(&self) -> &C {
        &self.comm
    }

    /// Bytes this rank sent in the halo exchanges so far: (cell state, markers).
    pub fn bytes_sent(&self) -> (u64, u64) {
        self.sent
    }

    /// Wall time this rank spent exchanging and reducing (s).
    pub fn comm_time(&self) -> f64 {
        self.comm_time
    }

    /// The whole run's diagnostics history (the same on every rank).
    pub fn history(&self) -> &[Diagnostics] {
        self.sim.history()
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.sim.steps()
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    /// Runs to the scene's end time.
    pub fn run(&mut self, progress: &mut dyn FnMut(&Progress)) -> Result<(), SolverError> {
        let end = self.sim.scene().end_time;
        self.advance_to(end, progress)
    }

    /// Advances to `target` (s) with the steps [`Simulation::advance_to`] takes. Every rank
    /// stops at the same step when one fails: that rank returns its error, the others
    /// [`SolverError::Distributed`] naming it.
    pub fn advance_to(
        &mut self,
        target: f64,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<(), SolverError> {
        // Δt and the output times follow from the time and the global signal speed, the same on
        // every rank, so every rank takes the same steps.
        while let Some((dt, next_output)) = self.sim.plan_step(target)? {
            let t = self.sim.time();
            let result = self.sim.step(dt);
            self.agree(&result)?;
            self.exchange();
            let tc = Instant::now();
            let speed = all_max(&self.comm, self.sim.signal_speed());
            self.comm_time += tc.elapsed().as_secs_f64();
            self.sim.set_signal_speed(speed, false);
            // The same speeds on every rank: every rank passes or fails this check together.
            self.sim.check_runaway(t)?;
            if self.sim.output_due(target, next_output) {
                let td = Instant::now();
                let d = self.diagnostics(dt);
                self.sim.push_history(d);
                self.sim.add_diagnostics_time(td.elapsed().as_secs_f64());
            }
            progress(&Progress {
                step: self.sim.steps(),
                time: self.sim.time(),
                target,
                dt,
            });
        }
        Ok(())
    }

    /// Whether every rank succeeded; else the lowest failing rank's error on every rank.
    fn agree(&self, result: &Result<(), SolverError>) -> Result<(), SolverError> {
        let msg = match result {
            Ok(()) => Vec::new(),
            Err(e) => e.to_string().into_bytes(),
        };
        let all = self.comm.all_gather(&msg);
        match all.iter().position(|m| !m.is_empty()) {
            None => Ok(()),
            Some(_) if result.is_err() => result.clone(),
            Some(rank) => Err(SolverError::Distributed {
                rank,
                message: String::from_utf8_lossy(&all[rank]).into_owned(),
            }),
        }
    }

    /// The whole mesh's diagnostics: each rank's over its owned cells and markers, combined in
    /// rank order.
    fn diagnostics(&mut self, dt: f64) -> Diagnostics {
        let tc = Instant::now();
        let mut d = self.sim.diagnostics_now(dt);
        let mut x = vec![
            d.markers as f64,
            d.marker_mass,
            d.mesh_mass,
            d.kinetic_energy,
            d.strain_energy,
            d.inflow_mass,
            d.outflow_mass,
            d.min_j,
            d.max_j,
            d.max_speed,
        ];
        x.extend(&d.momentum);
        let all = all_f64(&self.comm, &x);
        let sum = |i: usize| all.iter().fold(0.0, |acc, v| acc + v[i]);
        let min = |i: usize| all.iter().fold(f64::INFINITY, |acc, v| acc.min(v[i]));
        let max = |i: usize| all.iter().fold(f64::NEG_INFINITY, |acc, v| acc.max(v[i]));
        d.markers = sum(0) as usize;
        d.marker_mass = sum(1);
        d.mesh_mass = sum(2);
        d.kinetic_energy = sum(3);
        d.strain_energy = sum(4);
        d.inflow_mass = sum(5);
        d.outflow_mass = sum(6);
        d.min_j = min(7);
        d.max_j = max(8);
        d.max_speed = max(9);
        for (a, m) in d.momentum.iter_mut().enumerate() {
            *m = sum(10 + a);
        }
        self.comm_time += tc.elapsed().as_secs_f64();
        d
    }

    /// The exchange after a step (see the module doc).
    fn exchange(&mut self) {
        let tc = Instant::now();
        let halo = self.layout.halo;
        // 1. Only the owned cells' markers stay.
        {
            let sim = &mut self.sim;
            let remove: Vec<bool> = {
                let (mesh, m) = (sim.mesh(), sim.markers());
                m.x.par_iter()
                    .map(|x| !sim.owns_cell(mesh.compact(mesh.cell_of(x))))
                    .collect()
            };
            if remove.iter().any(|&r| r) {
                sim.markers_mut().remove_flagged(&remove);
            }
        }
        // 2. Axis by axis, towards the lower neighbour and then the upper one.
        for a in 0..D {
            if self.layout.dims[a] == 1 {
                continue;
            }
            let (lo, n) = (self.part.halo[a][0], self.part.owned_n[a]);
            for dir in 0..2 {
                let to = self.part.neighbour[a][dir];
                let from = self.part.neighbour[a][1 - dir];
                // The owned layers next to `to`, and the halo layers `from` fills.
                let send = if dir == 0 {
                    lo..lo + halo
                } else {
                    lo + n - halo..lo + n
                };
                let recv = if dir == 0 {
                    lo + n..lo + n + halo
                } else {
                    lo.saturating_sub(halo)..lo
                };
                // One message: the cell part's length, the cells, the markers.
                let mut message = Wire(vec![0; 8]);
                if to.is_some() {
                    let mesh = self.sim.mesh();
                    for k in slab_cells(mesh, a, &send) {
                        self.sim.pack_cell(k, &mut message);
                    }
                    let cell_bytes = message.0.len() - 8;
                    message.0[..8].copy_from_slice(&(cell_bytes as u64).to_le_bytes());
                    // Sent below across the lower periodic face: the receiver's halo is a
                    // period up; and the other way round.
                    let shift = match (self.part.wraps[a][dir], dir) {
                        (false, _) => 0.0,
                        (true, 0) => 1.0,
                        (true, _) => -1.0,
                    } * mesh.h[a]
                        * mesh.global_n[a] as f64;
                    pack_markers(mesh, self.sim.markers(), a, &send, shift, &mut message);
                    self.sent.0 += cell_bytes as u64;
                    self.sent.1 += (message.0.len() - 8 - cell_bytes) as u64;
                }
                if let Some(got) = self.comm.send_receive(to, &message.0, from) {
                    let split =
                        8 + u64::from_le_bytes(got[..8].try_into().expect("8 bytes")) as usize;
                    let mut r = WireReader::new(&got[8..split]);
                    for k in slab_cells(self.sim.mesh(), a, &recv) {
                        self.sim.unpack_cell(k, &mut r);
                    }
                    debug_assert!(r.done(), "halo slab sizes agree");
                    unpack_markers(self.sim.markers_mut(), &got[split..]);
                }
            }
        }
        // 3. `verlet` starts its next step from the mesh fields without a sort: the markers'
        //    cells for the new list now (`ab2` sorts first thing).
        if self.sim.scene().scheme.time_integrator == TimeIntegrator::Verlet {
            self.sim.resort_markers();
        }
        self.comm_time += tc.elapsed().as_secs_f64();
    }

    /// The state image of the whole run ([`state_image`]'s bytes), assembled on rank 0 (`None`
    /// on the others).
    pub fn state_image(&self) -> Option<Vec<u8>> {
        let mine = local_records(&self.sim);
        let all = self.comm.all_gather(&mine);
        (self.comm.rank() == 0).then(|| assemble_image(&self.sim, self.sim.mesh().global_n, &all))
    }
}

/// The compact cells whose index on axis `a` is in `layers`, in compact order.
fn slab_cells<const D: usize>(
    mesh: &Mesh<D>,
    a: usize,
    layers: &std::ops::Range<usize>,
) -> impl Iterator<Item = usize> {
    // Compact index k = inner + stride_a (i_a + n_a outer): whole runs of `stride_a` cells.
    let stride: usize = mesh.n[..a].iter().product();
    let outer: usize = mesh.n[a + 1..].iter().product();
    let (na, layers) = (mesh.n[a], layers.clone());
    (0..outer).flat_map(move |o| {
        let base = o * na * stride;
        (base + layers.start * stride)..(base + layers.end * stride)
    })
}

/// Appends the markers in cells whose index on axis `a` is in `layers` (list order), their
/// position on that axis shifted by `shift`.
fn pack_markers<const D: usize>(
    mesh: &Mesh<D>,
    m: &Markers<D>,
    a: usize,
    layers: &std::ops::Range<usize>,
    shift: f64,
    out: &mut Wire,
) {
    let picked: Vec<bool> =
        m.x.par_iter()
            .map(|x| layers.contains(&mesh.cell_of(x)[a]))
            .collect();
    let count = picked.iter().filter(|&&p| p).count();
    out.0.reserve(count * 8 * marker_values(D));
    for (i, _) in picked.iter().enumerate().filter(|(_, &p)| p) {
        let mut x = m.x[i];
        if shift != 0.0 {
            x[a] += shift;
        }
        put_marker(m, i, &x, out);
    }
}

/// Marker `i`'s state with position `x`.
fn put_marker<const D: usize>(m: &Markers<D>, i: usize, x: &Vector<D>, out: &mut Wire) {
    out.put_all(x.iter());
    out.put_all(m.X[i].iter());
    out.put_all(m.F[i].iter());
    out.put(m.V0[i]);
    out.put(m.volume[i]);
    out.put(f64::from(m.material[i]));
    out.put(m.rho[i]);
    out.put_all(m.sigma[i].iter());
    out.put(m.c[i]);
}

/// Appends the markers [`pack_markers`] wrote (exactly as sent: nothing is recomputed).
fn unpack_markers<const D: usize>(m: &mut Markers<D>, bytes: &[u8]) {
    let count = bytes.len() / (8 * marker_values(D));
    m.x.reserve(count);
    m.X.reserve(count);
    m.F.reserve(count);
    m.V0.reserve(count);
    m.volume.reserve(count);
    m.material.reserve(count);
    m.rho.reserve(count);
    m.sigma.reserve(count);
    m.c.reserve(count);
    m.cell.reserve(count);
    let mut r = WireReader::new(bytes);
    while !r.done() {
        let mut x = Vector::<D>::zeros();
        r.get_into(x.iter_mut());
        let mut xr = Vector::<D>::zeros();
        r.get_into(xr.iter_mut());
        let mut f = nalgebra::Matrix3::<f64>::zeros();
        r.get_into(f.iter_mut());
        m.x.push(x);
        m.X.push(xr);
        m.F.push(f);
        m.V0.push(r.get());
        m.volume.push(r.get());
        m.material.push(r.get() as u16);
        m.rho.push(r.get());
        let mut s = crate::mesh::Tensor::<D>::zeros();
        r.get_into(s.iter_mut());
        m.sigma.push(s);
        m.c.push(r.get());
        m.cell.push(0);
    }
}

/// A simulation's owned state as records: per owned cell its global compact index and velocity,
/// per marker in an owned cell (by position) its global cell and state, in list order.
fn local_records<const D: usize>(sim: &Simulation<D>) -> Vec<u8> {
    let (mesh, m) = (sim.mesh(), sim.markers());
    let v = sim.cell_velocities();
    let mut w = Wire::default();
    let cells: Vec<usize> = (0..mesh.num_cells())
        .filter(|&k| sim.owns_cell(k))
        .collect();
    w.put(cells.len() as f64);
    for &k in &cells {
        w.put(mesh.global_compact(unravel_compact(mesh, k)) as f64);
        w.put_all(v[k].iter());
    }
    for i in 0..m.len() {
        let k = mesh.compact(mesh.cell_of(&m.x[i]));
        if sim.owns_cell(k) {
            w.put(mesh.global_compact(unravel_compact(mesh, k)) as f64);
            put_marker(m, i, &m.x[i], &mut w);
        }
    }
    w.0
}

/// The state image from every rank's records: a text header line, then every cell's velocity
/// (global compact order) and every marker's state (by reference position X), little-endian
/// `f64`s.
fn assemble_image<const D: usize>(
    sim: &Simulation<D>,
    global_n: [usize; D],
    parts: &[Vec<u8>],
) -> Vec<u8> {
    let total: usize = global_n.iter().product();
    let mut v = vec![0.0; total * D];
    let mut markers: Vec<(usize, usize, usize, Vec<f64>)> = Vec::new();
    let rl = marker_values(D);
    for (rank, bytes) in parts.iter().enumerate() {
        let mut r = WireReader::new(bytes);
        let nc = r.get() as usize;
        for _ in 0..nc {
            let g = r.get() as usize;
            r.get_into(v[g * D..(g + 1) * D].iter_mut());
        }
        let mut i = 0;
        while !r.done() {
            let g = r.get() as usize;
            let rec: Vec<f64> = (0..rl).map(|_| r.get()).collect();
            markers.push((g, rank, i, rec));
            i += 1;
        }
    }
    // By reference position (a marker's label: unique, and the same in every run of the scene),
    // slowest axis first: the order of the list, which the runs share only where the results
    // are bitwise, does not enter the image.
    let label = |rec: &[f64]| -> [f64; D] { std::array::from_fn(|d| rec[D + D - 1 - d]) };
    markers.sort_by(|a, b| {
        let (la, lb) = (label(&a.3), label(&b.3));
        (0..D)
            .map(|d| la[d].total_cmp(&lb[d]))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then((a.0, a.1, a.2).cmp(&(b.0, b.1, b.2)))
    });
    let mut out = format!(
        "mpfv-state 1 dimension {D} cells {global_n:?} markers {} step {} time {:?}\n",
        markers.len(),
        sim.steps(),
        sim.time()
    )
    .into_bytes();
    let mut w = Wire::default();
    w.put_all(v.iter());
    for (_, _, _, rec) in &markers {
        w.put_all(rec.iter());
    }
    out.extend_from_slice(&w.0);
    out
}

/// The state image of a single-process run: the same bytes as
/// [`DistributedSimulation::state_image`] of the same run on any number of ranks when the
/// results are bitwise the same.
pub fn state_image<const D: usize>(sim: &Simulation<D>) -> Vec<u8> {
    assemble_image(sim, sim.mesh().n, &[local_records(sim)])
}

/// How two state images differ: `Ok(None)` when they are the same bytes, else the largest
/// difference of a value relative to the largest magnitude in its image (positions, velocities
/// and stresses alike); an error when they do not describe the same run (header: sizes, step,
/// time).
pub fn image_difference(a: &[u8], b: &[u8]) -> Result<Option<f64>, String> {
    fn split(image: &[u8]) -> Result<(&str, &[u8]), String> {
        let end = image
            .iter()
            .position(|&c| c == b'\n')
            .ok_or("not a state image (no header line)")?;
        let header = std::str::from_utf8(&image[..end]).map_err(|_| "not a state image")?;
        if !header.starts_with("mpfv-state ") || !(image.len() - end - 1).is_multiple_of(8) {
            return Err("not a state image".into());
        }
        Ok((header, &image[end + 1..]))
    }
    let ((ha, va), (hb, vb)) = (split(a)?, split(b)?);
    if ha != hb {
        return Err(format!("different runs: '{ha}' against '{hb}'"));
    }
    if va == vb {
        return Ok(None);
    }
    let values = |v: &[u8]| -> Vec<f64> {
        v.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect()
    };
    let (xa, xb) = (values(va), values(vb));
    let scale = xa.iter().fold(0.0_f64, |m, x| m.max(x.abs())).max(1e-300);
    Ok(Some(
        xa.iter()
            .zip(&xb)
            .map(|(x, y)| if x == y { 0.0 } else { (x - y).abs() / scale })
            .fold(
                0.0,
                |m: f64, d| if d.is_nan() { f64::INFINITY } else { m.max(d) },
            ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The grid: prime factors largest first onto the longest parts, non-periodic axes first
    /// while their parts stay at least 2H long, and a clear error when parts would be shorter
    /// than the halo.
    #[test]
    fn decomposition_cuts_long_non_periodic_axes_first() {
        let grid = |cells, periodic, ranks| Decomposition::<2>::new(cells, periodic, ranks, 13);
        assert_eq!(grid([64, 48], [false; 2], 2).unwrap().dims, [2, 1]);
        assert_eq!(grid([64, 64], [false; 2], 4).unwrap().dims, [2, 2]);
        assert_eq!(grid([64, 64], [false; 2], 1).unwrap().dims, [1, 1]);
        // x periodic: y is cut though x is longer.
        assert_eq!(grid([96, 64], [true, false], 2).unwrap().dims, [1, 2]);
        // y's parts would be shorter than 2H: the periodic x is cut instead.
        assert_eq!(grid([96, 40], [true, false], 2).unwrap().dims, [2, 1]);
        assert_eq!(grid([96, 96], [false; 2], 6).unwrap().dims, [2, 3]);
        let e = grid([20, 20], [false; 2], 4).unwrap_err();
        assert!(
            e.contains("too small for 4 ranks") && e.contains("13 cells"),
            "{e}"
        );
        assert!(grid([64, 64], [false; 2], 0).is_err());
        let d = Decomposition::<3> {
            dims: [2, 3, 2],
            halo: 1,
        };
        for r in 0..12 {
            assert_eq!(d.rank_of(d.coords(r)), r);
        }
    }

    /// The value counts the communication model uses are what the packers write, for every
    /// dimension, both integrators and every density handling.
    #[test]
    fn value_counts_match_the_packers() {
        fn check<const D: usize>() {
            for scheme in [
                r#"{}"#,
                r#"{"density": "nonconservative"}"#,
                r#"{"density": "mesh_density"}"#,
                r#"{"time_integrator": "verlet"}"#,
            ] {
                let j = format!(
                    r#"{{"dimension": {D}, "domain": {{"min": {min:?}, "max": {max:?}, "cells": {n:?}}},
                       "bodies": [{{"shape": {{"box": {{"min": {min:?}, "max": {max:?}}}}},
                                    "material": {{"E": 1e6, "nu": 0.3, "rho0": 1000.0}}}}],
                       "boundaries": {faces}, "scheme": {scheme}, "end_time": 0.01}}"#,
                    faces = serde_json::json!(["x", "y", "z"][..D]
                        .iter()
                        .flat_map(|a| [(format!("{a}_min"), "slip"), (format!("{a}_max"), "slip")])
                        .collect::<std::collections::BTreeMap<_, _>>()),
                    min = vec![0.0; D],
                    max = vec![1.0; D],
                    n = vec![4; D]
                );
                let scene = crate::Scene::from_json(&j).unwrap();
                let sim = Simulation::new(scene.validate::<D>(&crate::NoFields).unwrap());
                let mut w = Wire::default();
                sim.pack_cell(0, &mut w);
                assert_eq!(
                    w.0.len(),
                    8 * cell_values(D, &sim.scene().scheme),
                    "{D}D {scheme}"
                );
                let mut w = Wire::default();
                put_marker(sim.markers(), 0, &sim.markers().x[0], &mut w);
                assert_eq!(w.0.len(), 8 * marker_values(D), "{D}D");
            }
        }
        check::<1>();
        check::<2>();
        check::<3>();
    }
}
