//! One rank's part of a distributed run: [`DistributedSimulation`], its block and halo, the step
//! with its agreement on failures, the combined diagnostics, and the exchange after a step.

use rayon::prelude::*;
use std::time::Instant;

use super::comm::all_f64;
use super::image::{assemble_image, local_records};
use super::wire::{pack_markers, unpack_markers};
use super::*;
use crate::simulation::Halo;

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

impl<const D: usize> Part<D> {
    /// The part of the rank at grid position of `rank`, and the global index of its first owned
    /// cell per axis: owned slabs of nearly equal size, a halo of `layout.halo` cells towards
    /// every neighbour (none at a face of the whole mesh that is not periodic).
    fn new(
        layout: &Decomposition<D>,
        rank: usize,
        n: [usize; D],
        periodic: [bool; D],
    ) -> (Self, [usize; D]) {
        let c = layout.coords(rank);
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
                part.halo[a][side] = layout.halo;
            }
        }
        (part, owned_lo)
    }

    /// The scene of the block and halo on `mesh`: every face towards a neighbour is an outflow
    /// face at the halo's edge; and which faces are cut.
    fn local_scene(
        &self,
        scene: &ValidScene<D>,
        mesh: &Mesh<D>,
    ) -> (ValidScene<D>, [[bool; 2]; D]) {
        let mut local = scene.clone();
        local.cells = mesh.n;
        let mut cuts = [[false; 2]; D];
        for a in 0..D {
            for side in 0..2 {
                if self.neighbour[a][side].is_none() {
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
        (local, cuts)
    }

    /// Whether each compact cell of `mesh` is owned (not halo).
    fn owned_mask(&self, mesh: &Mesh<D>) -> Vec<bool> {
        (0..mesh.num_cells())
            .map(|k| {
                let idx = unravel_compact(mesh, k);
                (0..D).all(|a| {
                    idx[a] >= self.halo[a][0] && idx[a] < self.halo[a][0] + self.owned_n[a]
                })
            })
            .collect()
    }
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
    pub fn new(
        scene: ValidScene<D>,
        comm: C,
        halo: Option<usize>,
    ) -> Result<Self, DistributedError> {
        let periodic: [bool; D] =
            std::array::from_fn(|a| matches!(scene.faces[a][0], Face::Periodic));
        let halo = halo.unwrap_or_else(|| halo_depth(&scene));
        let layout = Decomposition::new(scene.cells, periodic, comm.size(), halo)?;
        let (part, owned_lo) = Part::new(&layout, comm.rank(), scene.cells, periodic);
        let offset: [isize; D] =
            std::array::from_fn(|a| owned_lo[a] as isize - part.halo[a][0] as isize);
        let local_n: [usize; D] =
            std::array::from_fn(|a| part.owned_n[a] + part.halo[a][0] + part.halo[a][1]);
        let mesh = Mesh::part(
            scene.cells,
            scene.domain_min,
            scene.cell_size(),
            offset,
            local_n,
        );
        let (local, cuts) = part.local_scene(&scene, &mesh);
        let owned = part.owned_mask(&mesh);
        let sim = Simulation::build(local, mesh, Some(owned), cuts, periodic);
        let mut this = Self {
            sim,
            comm,
            layout,
            part,
            sent: (0, 0),
            comm_time: 0.0,
        };
        this.first_exchange();
        if periodic.iter().zip(&layout.dims).any(|(&p, &k)| p && k > 1) {
            // A cut periodic face: the part's halo beyond it lies outside the domain, where no
            // marker is seeded, so the first transfer missed the markers across the face in the
            // owned cells next to it (their density, status and hence initial velocity; the
            // carried density of `mesh_density` keeps the error). The exchange has brought those
            // markers: initialise again with them, and make the halo whole again.
            this.sim.initialise_mesh();
            this.first_exchange();
        }
        let speed = all_max(&this.comm, this.sim.signal_speed());
        this.sim.set_signal_speed(speed, true);
        let d = this.diagnostics(0.0);
        // The reference record: never an error (see `Watchdog::observe`).
        let _reference = this.sim.push_history(d);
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
            let result = self.step(dt);
            self.agree(&result)?;
            let tc = Instant::now();
            let speed = all_max(&self.comm, self.sim.signal_speed());
            self.comm_time += tc.elapsed().as_secs_f64();
            self.sim.set_signal_speed(speed, false);
            // The same speeds on every rank: every rank passes or fails this check together.
            self.sim.check_runaway(t)?;
            if self.sim.output_due(target, next_output) {
                let td = Instant::now();
                let d = self.diagnostics(dt);
                // The same combined record on every rank: every rank stops together.
                let checked = self.sim.push_history(d);
                self.sim.add_diagnostics_time(td.elapsed().as_secs_f64());
                checked?;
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
            d.potential_energy,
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
        d.potential_energy = sum(10);
        for (a, m) in d.momentum.iter_mut().enumerate() {
            *m = sum(11 + a);
        }
        self.comm_time += tc.elapsed().as_secs_f64();
        d
    }

    /// The exchange at the start (see the module doc): every halo cell's whole state and the
    /// markers, then sorted by cell as after a transfer.
    fn first_exchange(&mut self) {
        let tc = Instant::now();
        swap(
            &mut self.sim,
            &self.comm,
            &self.part,
            self.layout,
            &mut self.sent,
            What::Everything,
        );
        self.sim.resort_markers();
        self.comm_time += tc.elapsed().as_secs_f64();
    }

    /// One step, its halo refreshed at every stage (see the module doc).
    fn step(&mut self, dt: f64) -> Result<(), SolverError> {
        let (comm, part, layout) = (&self.comm, &self.part, self.layout);
        let (sent, comm_time) = (&mut self.sent, &mut self.comm_time);
        self.sim.step_with(dt, &mut |stage, sim| {
            let tc = Instant::now();
            let what = match stage {
                Halo::Moved => What::Markers,
                _ => What::Halo(stage),
            };
            swap(sim, comm, part, layout, sent, what);
            *comm_time += tc.elapsed().as_secs_f64();
        })
    }

    /// The state image of the whole run ([`state_image`]'s bytes), assembled on rank 0 (`None`
    /// on the others).
    pub fn state_image(&self) -> Option<Vec<u8>> {
        let mine = local_records(&self.sim);
        let all = self.comm.all_gather(&mine);
        (self.comm.rank() == 0).then(|| assemble_image(&self.sim, self.sim.mesh().global_n, &all))
    }
}

/// What an exchange sends per halo cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum What {
    /// The state a step carries ([`Simulation::pack_cell`]) and the markers.
    Everything,
    /// The markers only (after the markers move).
    Markers,
    /// The fields a stage of the step wrote ([`Simulation::pack_halo`]), no markers.
    Halo(Halo),
}

/// Refreshes `sim`'s halo from the neighbours' owned cells: axis by axis, towards the lower
/// neighbour and then the upper one, the `layout.halo` owned layers next to each (including the
/// halo layers of the axes before, so that edges and corners come along). With the markers:
/// first only the owned cells' markers stay, then the neighbours' come in as ghosts (a marker
/// that moved into a neighbour's owned cell is in this part's halo: dropped here, kept there).
fn swap<const D: usize, C: Comm>(
    sim: &mut Simulation<D>,
    comm: &C,
    part: &Part<D>,
    layout: Decomposition<D>,
    sent: &mut (u64, u64),
    what: What,
) {
    let halo = layout.halo;
    let markers = !matches!(what, What::Halo(_));
    if markers {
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
    for a in 0..D {
        if layout.dims[a] == 1 {
            continue;
        }
        let (lo, n) = (part.halo[a][0], part.owned_n[a]);
        for dir in 0..2 {
            let to = part.neighbour[a][dir];
            let from = part.neighbour[a][1 - dir];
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
                let mesh = sim.mesh();
                let put = &mut |x| message.put(x);
                match what {
                    What::Everything => {
                        slab_cells(mesh, a, &send).for_each(|k| sim.pack_cell(k, put))
                    }
                    What::Halo(stage) => {
                        slab_cells(mesh, a, &send).for_each(|k| sim.pack_halo(stage, k, put))
                    }
                    What::Markers => {}
                }
                let cell_bytes = message.0.len() - 8;
                message.0[..8].copy_from_slice(&(cell_bytes as u64).to_le_bytes());
                if markers {
                    // Sent below across the lower periodic face: the receiver's halo is a
                    // period up; and the other way round.
                    let shift = match (part.wraps[a][dir], dir) {
                        (false, _) => 0.0,
                        (true, 0) => 1.0,
                        (true, _) => -1.0,
                    } * mesh.h[a]
                        * mesh.global_n[a] as f64;
                    pack_markers(mesh, sim.markers(), a, &send, shift, &mut message);
                }
                sent.0 += cell_bytes as u64;
                sent.1 += (message.0.len() - 8 - cell_bytes) as u64;
            }
            if let Some(got) = comm.send_receive(to, &message.0, from) {
                let split = 8 + u64::from_le_bytes(got[..8].try_into().expect("8 bytes")) as usize;
                let mut r = WireReader::new(&got[8..split]);
                let get = &mut || r.get();
                match what {
                    What::Everything => {
                        slab_cells(sim.mesh(), a, &recv).for_each(|k| sim.unpack_cell(k, get))
                    }
                    What::Halo(stage) => slab_cells(sim.mesh(), a, &recv)
                        .for_each(|k| sim.unpack_halo(stage, k, get)),
                    What::Markers => {}
                }
                debug_assert!(r.done(), "halo slab sizes agree");
                if markers {
                    let (m, materials, density) = sim.markers_to_receive();
                    unpack_markers(m, materials, density, &got[split..]);
                }
            }
        }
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
