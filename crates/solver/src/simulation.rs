//! The step pipeline (DESIGN.md §3): [`Simulation::step`] calls the scheme's kernels in the
//! paper's order, top to bottom.
//!
//! State carried between steps: the markers (x, X, F, V0, material; ρ, σ, c derived), the mesh
//! velocity v^n, the previous residual R^{n−1} for AB2 and, for `mesh_density`, the mesh density.
//! Our reading of the paper §3(1): the mesh density at the start of a step comes from the markers,
//! so `U^n = (ρ^n, ρ^n v^n)` is rebuilt every step from ρ^n (markers) and v^n (mesh).
//!
//! With `time_integrator: verlet` (ours) a step is kick–drift–kick: half a step of the mesh
//! residual and body force at `t^n`, the markers over the whole step with the half-step velocity,
//! the transfer of the moved markers, then the second half kick with their stress (trapezoidal in
//! the force, velocity Verlet) and the advection of the Euler-predicted velocity (Heun). The
//! closing transfer serves the next step, so a step still transfers once; no history is carried.

use std::time::Instant;

use nalgebra::Matrix3;
use rayon::prelude::*;

use crate::active::ActiveCells;
use crate::boundary::{mirror_scalar, mirror_stress, mirror_velocity, GhostMap, RegionCells};
use crate::density::{convective_residual, new_velocity, start_density};
use crate::diagnostics::{Diagnostics, MemoryUse, PhaseTimes};
use crate::distributed::{Wire, WireReader};
use crate::error::{SolverError, RUNAWAY_FACTOR};
use crate::extension::{
    classify_band, extend_velocity, extrapolate_band, ExtensionScratch, BAND_LAYERS, OCCUPIED,
    SOLID, VOID,
};
use crate::flux::advection_residual;
use crate::inflow::InflowFace;
use crate::marker_update::{update_markers, velocity_gradient, MarkerUpdateInput};
use crate::markers::{block, unravel_compact, Markers};
use crate::material::Material;
use crate::mesh::{Mesh, Tensor, Vector, GHOST};
use crate::par;
use crate::scene::{
    BodyForce, DensityHandling, Face, MarkerKernel, RegionBoundary, StressForce, TimeIntegrator,
    ValidScene, ValidShape, FACE_NAMES,
};
use crate::stress_divergence::stress_divergence;
use crate::stress_force::{adjoint_force, AdjointScratch, RegionWalls};
use crate::time_integration::{Ab2, Ab2History, HistoryCell};
use crate::transfer::{
    markers_to_mesh, markers_to_mesh_rows, neighbour_blocks, CellSample, NeighbourBlock,
    TransferContext,
};

/// Copies a compact per-cell velocity into the active interior of the padded velocity field.
fn commit_velocity<const D: usize>(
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
fn for_active_cells<T: Send>(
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

/// Compact cells per unit of [`Mesh::interior_units`].
fn unit_cells<const D: usize>(mesh: &Mesh<D>) -> usize {
    mesh.interior_units().rows * mesh.n[0]
}

/// An active cell inside a unit of [`InteriorUnits`]: its compact index `k`, its index `kc` in
/// the unit's compact chunk and `q` in the unit's padded chunk.
#[derive(Clone, Copy)]
struct UnitCell {
    k: usize,
    kc: usize,
    q: usize,
}

/// Runs `f(padded_unit, compact_chunks, cell)` for every active cell, unit by unit in parallel:
/// the interior units of the padded field `v` zipped with `compact`, one item per unit (chunks
/// of [`unit_cells`] compact cells).
fn for_active_in_units<const D: usize, T, C>(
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

/// Progress of a running simulation, handed to the caller's callback after every step.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Steps taken.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Target time of the current advance (s).
    pub target: f64,
    /// Last step (s).
    pub dt: f64,
}

/// Cell-centred fields at the current time (compact ordering).
#[derive(Clone, Debug)]
pub struct CellFields<const D: usize> {
    /// Cell centres (m).
    pub x: Vec<Vector<D>>,
    /// Volume fraction.
    pub phi: Vec<f64>,
    /// Mesh density (kg/m³).
    pub rho: Vec<f64>,
    /// Velocity (m/s).
    pub v: Vec<Vector<D>>,
    /// Stress (Pa), D×D.
    pub sigma: Vec<Tensor<D>>,
    /// Whether the cell counts as solid (φ ≥ void fraction).
    pub solid: Vec<bool>,
    /// Volume ratio `J = ρ̄0 / ρ̄` of the IDW averages; NaN where no marker is within reach.
    pub j: Vec<f64>,
}

fn transfer_context<'a, const D: usize>(
    mesh: &'a Mesh<D>,
    scene: &ValidScene<D>,
    blocks: &'a [NeighbourBlock<D>],
    active: Option<&'a ActiveCells>,
) -> TransferContext<'a, D> {
    TransferContext {
        mesh,
        periodic: std::array::from_fn(|a| matches!(scene.faces[a][0], Face::Periodic)),
        options: scene.scheme.transfer,
        volume_fraction: scene.scheme.volume_fraction,
        markers_per_cell: scene.markers_per_cell,
        blocks,
        active,
    }
}

/// The marker nearest to `x` (ties: the lowest index), searching the sorted markers in growing
/// boxes of cells around `cell` until the box holds a marker, then the box that can hold any
/// closer one: the same answer as a search over all markers, without its O(cells × markers).
fn nearest_marker<const D: usize>(
    mesh: &Mesh<D>,
    markers: &Markers<D>,
    cell: [usize; D],
    x: &Vector<D>,
) -> Option<usize> {
    let in_box = |r: usize| {
        let lo: [usize; D] = std::array::from_fn(|d| cell[d].saturating_sub(r));
        let hi: [usize; D] = std::array::from_fn(|d| (cell[d] + r).min(mesh.n[d] - 1));
        let span: [usize; D] = std::array::from_fn(|d| hi[d] - lo[d] + 1);
        let total: usize = span.iter().product();
        let mut best: Option<(f64, usize)> = None;
        for b in 0..total {
            let mut rem = b;
            let idx: [usize; D] = std::array::from_fn(|d| {
                let i = lo[d] + rem % span[d];
                rem /= span[d];
                i
            });
            let kc = mesh.compact(idx);
            for i in markers.cell_start[kc] as usize..markers.cell_start[kc + 1] as usize {
                let d2 = (markers.x[i] - x).norm_squared();
                if best.is_none_or(|(bd, bi)| d2.total_cmp(&bd).then(i.cmp(&bi)).is_lt()) {
                    best = Some((d2, i));
                }
            }
        }
        best
    };
    let reach = mesh.n.iter().copied().max().unwrap_or(1);
    let mut r = 0;
    loop {
        if let Some((d2, _)) = in_box(r) {
            // Every marker outside the box of radius R cells is at least (R + 1/2) h_min away.
            let cover = (d2.sqrt() / mesh.h_min() + 1.0).ceil() as usize;
            return in_box(cover.max(r)).map(|(_, i)| i);
        }
        if r >= reach {
            return None;
        }
        r += 1;
    }
}

/// A phase of the step, for [`Simulation::run_phase`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Markers re-sorted by cell.
    Sort,
    /// Markers → mesh transfer (IDW averages and volume fraction).
    Transfer,
    /// Rusanov advection residual.
    Advection,
    /// Stress divergence (central, or the adjoint force).
    StressDivergence,
    /// AB2 time update with the body force and the density handling.
    TimeUpdate,
    /// Velocity gradient and marker update (F, x, J, ρ, σ).
    MarkerUpdate,
}

/// A running simulation in D dimensions.
#[derive(Clone)]
pub struct Simulation<const D: usize> {
    scene: ValidScene<D>,
    mesh: Mesh<D>,
    ghosts: GhostMap,
    materials: Vec<Material>,
    face_material: Material,
    regions: Vec<(ValidShape<D>, Vector<D>)>,
    region_cells: RegionCells<D>,
    markers: Markers<D>,
    transfer_blocks: Vec<NeighbourBlock<D>>,
    inflow: Vec<InflowFace<D>>,
    // Padded mesh fields.
    rho: Vec<f64>,
    v: Vec<Vector<D>>,
    sigma: Vec<Tensor<D>>,
    c: Vec<f64>,
    status: Vec<u8>,
    grad_v: Vec<Tensor<D>>,
    /// The velocity the marker kernels read (`marker_kernel` other than `cell_central`): `v`
    /// with the band next to the solid extrapolated linearly, ghosts filled.
    v_kernel: Vec<Vector<D>>,
    /// Whether a marker is within the transfer's reach of the cell.
    near: Vec<bool>,
    // Compact scratch and history.
    residual: Vec<(f64, Vector<D>)>,
    /// The previous residual for AB2, only what the handling reads (none for `verlet`).
    ab2_history: Ab2History<D>,
    /// The `verlet` half-step state (empty for `ab2`).
    half: Vec<(f64, Vector<D>)>,
    rho_carried: Vec<f64>,
    status_scratch: Vec<u8>,
    extension_scratch: ExtensionScratch,
    is_ghost: Vec<bool>,
    /// Adjoint stress force per padded cell (option `stress_force: adjoint`).
    force: Vec<Vector<D>>,
    adjoint_scratch: AdjointScratch<D>,
    remove: Vec<bool>,
    /// Compact cells always in the active set (fixed-velocity regions).
    fixed_cells: Vec<usize>,
    /// Cells of reach of the active set around a marker's cell (transfer blocks, void band).
    active_reach: usize,
    // Time.
    time: f64,
    step: u64,
    dt_prev: Option<f64>,
    signal_speed: f64,
    /// The signal speed at the start (for the runaway check).
    initial_signal_speed: f64,
    /// The periodic axes of the whole domain: fields (body force, initial velocity) are
    /// evaluated at cell centres taken back into it (a part's halo beyond a periodic face).
    field_wrap: [bool; D],
    inflow_mass: f64,
    outflow_mass: f64,
    timings: PhaseTimes,
    history: Vec<Diagnostics>,
    /// Skip the passes a scene does not need (default); off only to measure what it saves.
    skip_unneeded: bool,
    /// Whether the mesh fields (ρ, σ, c, status, samples) are those of the current markers
    /// (after a `verlet` step, whose closing transfer then starts the next step).
    mesh_current: bool,
    /// For a part of a decomposed mesh (`crate::distributed`): the compact cells it owns (the
    /// rest is halo, the neighbours' copy). Only owned cells and the markers in them count in
    /// the signal speed, the mass through the faces, the checks and the diagnostics.
    pub(crate) owned: Option<Vec<bool>>,
    /// Faces of a part that cut the whole mesh (halo edges): markers leave through them
    /// uncounted.
    pub(crate) cuts: [[bool; 2]; D],
}

impl<const D: usize> Simulation<D> {
    /// Builds the mesh, seeds the markers and sets the initial velocity.
    pub fn new(scene: ValidScene<D>) -> Self {
        let h = scene.cell_size();
        let mesh = Mesh::new(scene.cells, scene.domain_min, h);
        let periodic = std::array::from_fn(|a| matches!(scene.faces[a][0], Face::Periodic));
        Self::build(scene, mesh, None, [[false; 2]; D], periodic)
    }

    /// A simulation on `mesh`, the whole scene's or (with `owned`, see [`Simulation::owned`])
    /// a part's; `scene` is then the part's (its domain and faces, `cuts` marking the faces that
    /// are halo edges, `field_wrap` the whole domain's periodic axes).
    pub(crate) fn build(
        scene: ValidScene<D>,
        mesh: Mesh<D>,
        owned: Option<Vec<bool>>,
        cuts: [[bool; 2]; D],
        field_wrap: [bool; D],
    ) -> Self {
        let ghosts = GhostMap::new(&mesh, &scene.faces);
        let materials: Vec<Material> = scene.bodies.iter().map(|b| b.material).collect();
        let face_material = materials[0];
        let regions: Vec<(ValidShape<D>, Vector<D>)> = scene
            .regions
            .iter()
            .map(|r| (r.shape, r.velocity))
            .collect();
        let wall = scene.scheme.region_boundary == RegionBoundary::Wall;
        let region_cells = RegionCells::new(&mesh, &regions, wall);
        let mut markers = Markers::seed(&scene, &mesh, &materials);
        let mut inflow = Vec::new();
        for a in 0..D {
            for side in 0..2 {
                if let (Face::Prescribed(f), false) = (&scene.faces[a][side], cuts[a][side]) {
                    inflow.push(InflowFace::new(
                        &mesh,
                        a,
                        side,
                        scene.markers_per_cell,
                        &markers,
                        f.clone(),
                    ));
                }
            }
        }
        markers.sort_by_cell(&mesh);
        let transfer_blocks = neighbour_blocks(&mesh, &scene.scheme.transfer);
        let block_reach = transfer_blocks
            .iter()
            .flat_map(|(o, _)| o.iter().map(|x| x.unsigned_abs()))
            .max()
            .unwrap_or(0);
        // A marker makes cells within the transfer's blocks near, its hat's 3^D block hold
        // solid, and the void band BAND_LAYERS beyond those.
        let active_reach = block_reach.max(1 + BAND_LAYERS);
        let fixed_cells: Vec<usize> = region_cells
            .cells
            .iter()
            .filter_map(|(p, _)| mesh.compact_of_padded(*p))
            .collect();
        let n = mesh.num_cells();
        let len = mesh.len_pad;
        let mut sim = Self {
            mesh,
            ghosts,
            materials,
            face_material,
            regions,
            region_cells,
            transfer_blocks,
            markers,
            inflow,
            rho: vec![0.0; len],
            v: vec![Vector::<D>::zeros(); len],
            sigma: vec![Tensor::<D>::zeros(); len],
            c: vec![0.0; len],
            status: vec![VOID; len],
            grad_v: vec![Tensor::<D>::zeros(); len],
            v_kernel: Vec::new(),
            near: vec![false; len],
            residual: vec![(0.0, Vector::<D>::zeros()); n],
            ab2_history: Ab2History::new(n, scene.scheme.time_integrator, scene.scheme.density),
            half: match scene.scheme.time_integrator {
                TimeIntegrator::Verlet => vec![(0.0, Vector::<D>::zeros()); n],
                TimeIntegrator::Ab2 => Vec::new(),
            },
            rho_carried: vec![0.0; n],
            status_scratch: Vec::new(),
            extension_scratch: ExtensionScratch::default(),
            is_ghost: vec![true; len],
            force: Vec::new(),
            adjoint_scratch: AdjointScratch::default(),
            remove: Vec::new(),
            fixed_cells,
            active_reach,
            time: 0.0,
            step: 0,
            dt_prev: None,
            signal_speed: 0.0,
            initial_signal_speed: 0.0,
            field_wrap,
            inflow_mass: 0.0,
            outflow_mass: 0.0,
            timings: PhaseTimes::default(),
            history: Vec::new(),
            // A part computes every cell: its active set would differ from the whole mesh's in
            // the halo (results are the same either way, `tests/skip.rs`).
            skip_unneeded: owned.is_none(),
            mesh_current: false,
            owned,
            cuts,
            scene,
        };
        for &p in &sim.mesh.interior {
            sim.is_ghost[p] = false;
        }
        sim.initialise_mesh();
        sim
    }

    /// Initial mesh state: transfer, solid status, velocity from the initial condition (or the
    /// body of the nearest marker), mesh density for `mesh_density`.
    pub(crate) fn initialise_mesh(&mut self) {
        self.markers.sort_by_cell(&self.mesh);
        self.update_active();
        // The carried density starts as the markers' (φ ρ̄, or φ ρ̄0 when incompressible).
        let handling = self.scene.scheme.density;
        self.transfer(match handling {
            DensityHandling::MeshDensity => DensityHandling::Compressible,
            h => h,
        });
        self.classify();
        for (k, &p) in self.mesh.interior.iter().enumerate() {
            self.rho_carried[k] = self.rho[p];
        }
        let mesh = &self.mesh;
        for (k, &p) in mesh.interior.iter().enumerate() {
            if self.status[p] != SOLID {
                continue;
            }
            let x = mesh.centre_wrapped(p, &self.field_wrap);
            self.v[p] = match &self.scene.initial {
                Some(ic) => ic.velocity(&x),
                None => {
                    // Uniform body velocity of the body owning the nearest marker.
                    nearest_marker(mesh, &self.markers, unravel_compact(mesh, k), &x)
                        .map(|i| self.scene.bodies[self.markers.material[i] as usize].velocity)
                        .unwrap_or_else(Vector::<D>::zeros)
                }
            };
        }
        for (p, v) in &self.region_cells.cells {
            self.v[*p] = *v;
        }
        let status = &self.status;
        self.region_cells
            .mirror_velocity(&mut self.v, |q| status[q] == SOLID);
        extend_velocity(
            &self.mesh,
            &self.status,
            &mut self.v,
            &mut self.extension_scratch,
        );
        self.fill_velocity_ghosts(0.0);
        let max_v = par::max(self.mesh.num_cells(), |k| {
            if self.owns_cell(k) {
                self.v[self.mesh.interior[k]].norm()
            } else {
                0.0
            }
        });
        let max_c = par::max(self.markers.len(), |i| {
            if self.owns_cell(self.markers.cell[i] as usize) {
                self.markers.c[i]
            } else {
                0.0
            }
        });
        self.signal_speed = max_v.max(0.0) + max_c.max(0.0);
        self.initial_signal_speed = self.signal_speed;
        if self.owned.is_none() {
            self.history.push(self.diagnostics_now(0.0));
        }
    }

    /// Whether this simulation owns compact cell `k` (always, unless it is a part).
    #[inline]
    pub(crate) fn owns_cell(&self, k: usize) -> bool {
        self.owned.as_ref().is_none_or(|o| o[k])
    }

    /// Sorts the markers, transfers them to the mesh (the active cells' status, ρ, σ, c), and
    /// classifies solid, band and void cells.
    fn transfer_and_classify(&mut self) {
        let t0 = Instant::now();
        self.markers.sort_by_cell(&self.mesh);
        self.update_active();
        let t1 = Instant::now();
        self.transfer(self.scene.scheme.density);
        let t2 = Instant::now();
        self.classify();
        self.timings.sort += (t1 - t0).as_secs_f64();
        self.timings.transfer += (t2 - t1).as_secs_f64();
        self.timings.boundaries += t2.elapsed().as_secs_f64();
    }

    /// After the transfer: the ghosts' status and the void band (nothing to classify when every
    /// cell is solid).
    fn classify(&mut self) {
        let all_solid = {
            let (mesh, status) = (&self.mesh, &self.status);
            self.extension_scratch.active.is_full()
                && (0..mesh.num_cells())
                    .into_par_iter()
                    .all(|k| status[mesh.interior[k]] == SOLID)
        };
        // No void: no band to classify and nothing to extend (both would be the identity).
        let skip_band = all_solid && self.skip_unneeded;
        self.extension_scratch.all_solid = skip_band;
        // Ghost status: copied across periodic faces, void elsewhere.
        self.ghosts.fill(
            &self.mesh,
            &self.scene.faces,
            &mut self.status,
            |_, _, _| VOID,
            |_, _| VOID,
        );
        if !skip_band {
            classify_band(
                &self.mesh,
                &self.extension_scratch.active,
                &mut self.status,
                &mut self.status_scratch,
            );
        }
    }

    /// The active-cell set for the markers as sorted now; the compact scratch of the cells that
    /// enter it gets its inert values (see [`crate::active`]).
    fn update_active(&mut self) {
        let periodic = std::array::from_fn(|a| matches!(self.scene.faces[a][0], Face::Periodic));
        let n0 = self.mesh.n[0];
        let (residual, history, half) = (&mut self.residual, &mut self.ab2_history, &mut self.half);
        self.extension_scratch.active.update(
            &self.mesh,
            &self.markers,
            &self.fixed_cells,
            self.active_reach,
            periodic,
            self.skip_unneeded,
            |r, cols| {
                for k in r * n0 + cols.start..r * n0 + cols.end {
                    residual[k] = (0.0, Vector::<D>::zeros());
                    history.clear(k);
                    if let Some(h) = half.get_mut(k) {
                        *h = (0.0, Vector::<D>::zeros());
                    }
                }
            },
        );
    }

    fn fill_velocity_ghosts(&mut self, t: f64) {
        self.ghosts.fill(
            &self.mesh,
            &self.scene.faces,
            &mut self.v,
            mirror_velocity,
            |f, x| f(x, t).v,
        );
    }

    /// One step of size `dt` (s) with the scene's time integrator: DESIGN.md §3 steps 1–6 in
    /// order (`ab2`, the paper's), or kick–drift–kick (`verlet`, see [`TimeIntegrator`]).
    pub fn step(&mut self, dt: f64) -> Result<(), SolverError> {
        let t = self.time;
        let speed = match self.scene.scheme.time_integrator {
            TimeIntegrator::Ab2 => self.step_ab2(t, dt)?,
            TimeIntegrator::Verlet => self.step_verlet(t, dt)?,
        };
        self.finish_step(t, dt, speed)
    }

    /// The paper's step; returns the markers' largest signal speed.
    fn step_ab2(&mut self, t: f64, dt: f64) -> Result<f64, SolverError> {
        // 1. Markers → mesh: σ_c = φ σ̄, ρ_c = φ ρ̄ (or the handling's density), status.
        self.markers_to_mesh_fields(t);

        // 2. Mesh residual R = −∇·F (Rusanov, piecewise constant) + ∇·D (central), where
        //    there is solid or band; cells far from every marker are skipped.
        self.timed_residual();

        // 3.–4. AB2 on the residual, Euler on ρb; the density handling recovers v^{n+1}.
        let tu = Instant::now();
        self.time_update(t, dt);
        self.timings.update += tu.elapsed().as_secs_f64();

        // 5. Boundaries on the new velocity: fixed regions, extension into the void band, ghosts.
        let tb = Instant::now();
        self.damp(dt);
        self.velocity_boundaries(t, dt)?;
        self.timings.boundaries += tb.elapsed().as_secs_f64();

        // 6. Markers: interpolate v^{n+1} and ∇v^{n+1}, update F and x, then J, ρ, σ.
        self.mesh_current = false;
        self.move_markers(t, dt)
    }

    /// The `verlet` step (kick–drift–kick); returns the markers' largest signal speed. The mesh
    /// fields at the start are those the previous step's closing transfer left (or a fresh
    /// transfer on the first step and after an `ab2` step).
    fn step_verlet(&mut self, t: f64, dt: f64) -> Result<f64, SolverError> {
        if !self.mesh_current {
            self.markers_to_mesh_fields(t);
        }
        // Kick: R^n, then the half-step velocity (to drift with), the half-step state (kept in
        // `half`) and the Euler-predicted velocity (kept in `residual`, for the second advection
        // residual).
        self.timed_residual();
        let tu = Instant::now();
        self.half_kick(t, dt);
        self.timings.update += tu.elapsed().as_secs_f64();
        let tb = Instant::now();
        self.velocity_boundaries(t, 0.5 * dt)?;
        self.timings.boundaries += tb.elapsed().as_secs_f64();

        // Drift: the markers move over Δt with the half-step velocity at their path's midpoint.
        let speed = self.move_markers(t, dt)?;

        // The moved markers on the mesh (this transfer also starts the next step).
        self.transfer_and_classify();
        let tb = Instant::now();
        self.fill_mesh_ghosts(t + dt);
        commit_velocity(
            &self.mesh,
            &self.extension_scratch.active,
            &mut self.v,
            |k| self.residual[k].1,
        );
        self.velocity_boundaries(t, dt)?;
        self.timings.boundaries += tb.elapsed().as_secs_f64();

        // Kick: the residual with the new stress and the predicted velocity's advection.
        self.timed_residual();
        let tu = Instant::now();
        self.second_kick(t + dt, dt);
        self.timings.update += tu.elapsed().as_secs_f64();
        let tb = Instant::now();
        if self.scene.scheme.density == DensityHandling::MeshDensity {
            // The mesh density was the predictor's for the second residual; now the new one.
            self.reload_carried_density();
            self.fill_mesh_ghosts(t + dt);
        }
        self.damp(dt);
        self.velocity_boundaries(t, dt)?;
        self.timings.boundaries += tb.elapsed().as_secs_f64();
        self.mesh_current = true;
        Ok(speed)
    }

    /// `ρ b` at padded cell `p` and time `t`.
    #[inline]
    fn body_force_at(&self, p: usize, rho: f64, t: f64) -> Vector<D> {
        match &self.scene.body_force {
            BodyForce::None => Vector::<D>::zeros(),
            BodyForce::Uniform(b) => b * rho,
            BodyForce::Field(f) => f(&self.mesh.centre_wrapped(p, &self.field_wrap), t) * rho,
        }
    }

    /// The `verlet` first half kick from `R^n` (in `residual`) in SOLID cells: `v` ← the
    /// half-step velocity (in place), `half` ← the half-step state (ρ, and ρv for the
    /// conservative handlings or v for the velocity-form ones; ρ = 0 marks a cell that was not
    /// updated), `residual` ← (·, the Euler-predicted velocity); elsewhere both velocities stay
    /// v^n. For `mesh_density` the carried density becomes the predicted one.
    fn half_kick(&mut self, t: f64, dt: f64) {
        let handling = self.scene.scheme.density;
        let conservative = handling.is_conservative();
        let mut residual = std::mem::take(&mut self.residual);
        let mut half = std::mem::take(&mut self.half);
        let mut v = std::mem::take(&mut self.v);
        let mut carried = std::mem::take(&mut self.rho_carried);
        let this = &*self;
        let (mesh, rho, status) = (&this.mesh, &this.rho, &this.status);
        let cu = unit_cells(mesh);
        let compact = residual
            .par_chunks_mut(cu)
            .zip(half.par_chunks_mut(cu))
            .zip(carried.par_chunks_mut(cu));
        let active = &this.extension_scratch.active;
        for_active_in_units(mesh, active, &mut v, compact, |v_unit, chunks, c| {
            let ((r_unit, h_unit), rc_unit) = chunks;
            let (r, h, vh, rc) = (
                &mut r_unit[c.kc],
                &mut h_unit[c.kc],
                &mut v_unit[c.q],
                &mut rc_unit[c.kc],
            );
            let p = mesh.interior[c.k];
            let (rho_n, v_n) = (rho[p], *vh);
            let r_m = r.1 + this.body_force_at(p, rho_n, t);
            let r_rho = r.0;
            *h = (0.0, v_n);
            *r = (0.0, v_n);
            if status[p] != SOLID || rho_n <= 0.0 {
                return;
            }
            if conservative {
                let (rho_h, rho_p) = (rho_n + 0.5 * dt * r_rho, rho_n + dt * r_rho);
                if rho_h <= 0.0 || rho_p <= 0.0 {
                    return;
                }
                let m_h = v_n * rho_n + r_m * (0.5 * dt);
                *h = (rho_h, m_h);
                *vh = m_h / rho_h;
                *r = (0.0, (v_n * rho_n + r_m * dt) / rho_p);
                if handling == DensityHandling::MeshDensity {
                    *rc = rho_p;
                }
            } else {
                let a = convective_residual(handling, &v_n, r_rho, &r_m) / rho_n;
                *h = (rho_n, v_n + a * (0.5 * dt));
                *vh = h.1;
                *r = (0.0, v_n + a * dt);
            }
        });
        self.residual = residual;
        self.half = half;
        self.v = v;
        self.rho_carried = carried;
    }

    /// The `verlet` second half kick from the half-step state (`half`) and the residual after
    /// the drift (`residual`), into `v` in place (and the carried density for `mesh_density`);
    /// cells not updated in the first kick or not SOLID keep their current velocity.
    fn second_kick(&mut self, t: f64, dt: f64) {
        let handling = self.scene.scheme.density;
        let conservative = handling.is_conservative();
        let mut v = std::mem::take(&mut self.v);
        let mut carried = std::mem::take(&mut self.rho_carried);
        let this = &*self;
        let (mesh, rho, status) = (&this.mesh, &this.rho, &this.status);
        let (res, half) = (&this.residual, &this.half);
        let active = &this.extension_scratch.active;
        let compact = carried.par_chunks_mut(unit_cells(mesh));
        for_active_in_units(mesh, active, &mut v, compact, |v_unit, rc_unit, c| {
            let (vn, rc) = (&mut v_unit[c.q], &mut rc_unit[c.kc]);
            let p = mesh.interior[c.k];
            let (r, h) = (&res[c.k], &half[c.k]);
            let rho_1 = rho[p];
            if status[p] != SOLID || h.0 <= 0.0 || rho_1 <= 0.0 {
                return;
            }
            let r_m = r.1 + this.body_force_at(p, rho_1, t);
            if conservative {
                let rho_new = h.0 + 0.5 * dt * r.0;
                if rho_new <= 0.0 {
                    return;
                }
                *vn = (h.1 + r_m * (0.5 * dt)) / rho_new;
                if handling == DensityHandling::MeshDensity {
                    *rc = rho_new;
                }
            } else {
                let r_m = convective_residual(handling, &h.1, r.0, &r_m);
                *vn = h.1 + r_m * (0.5 * dt / rho_1);
            }
        });
        self.v = v;
        self.rho_carried = carried;
    }

    /// Step 1 for a step at time `t`: sort, transfer, classify, and the mesh fields with ghosts.
    fn markers_to_mesh_fields(&mut self, t: f64) {
        self.transfer_and_classify();
        let tb = Instant::now();
        self.fill_mesh_ghosts(t);
        self.timings.boundaries += tb.elapsed().as_secs_f64();
    }

    /// Step 2, timed.
    fn timed_residual(&mut self) {
        let tr = Instant::now();
        self.compute_residual(true, true);
        self.timings.residual += tr.elapsed().as_secs_f64();
    }

    /// Step 6's marker part, shared by the integrators: ∇v and the marker update, face
    /// crossings, inflow seeding. Returns the markers' largest signal speed.
    fn move_markers(&mut self, t: f64, dt: f64) -> Result<f64, SolverError> {
        let tm = Instant::now();
        let speed = self.update_markers(t, dt)?;
        self.cross_faces(t)?;
        let handling = self.scene.scheme.density;
        let (mesh, owned) = (&self.mesh, self.owned.as_deref());
        let counts = |x: &Vector<D>| owned.is_none_or(|o| o[mesh.compact(mesh.cell_of(x))]);
        for face in &mut self.inflow {
            self.inflow_mass +=
                face.seed(t, dt, &mut self.markers, &self.materials, handling, &counts);
        }
        self.timings.markers += tm.elapsed().as_secs_f64();
        Ok(speed)
    }

    /// 7. Bookkeeping; the next step's CFL bound uses the new signal speed.
    fn finish_step(&mut self, t: f64, dt: f64, speed: f64) -> Result<(), SolverError> {
        // Inert cells have no velocity: the active ones hold the largest.
        let (mesh, active, n0) = (&self.mesh, &self.extension_scratch.active, self.mesh.n[0]);
        let max_v = (0..mesh.num_cells() / n0)
            .into_par_iter()
            .map(|r| {
                active
                    .cols(r, n0)
                    .filter(|i| self.owns_cell(r * n0 + i))
                    .map(|i| self.v[mesh.interior[r * n0 + i]].norm())
                    .fold(0.0_f64, f64::max)
            })
            .reduce(|| 0.0, f64::max);
        self.signal_speed = speed.max(max_v);
        // A part's speed is its own: the driver checks the whole mesh's after the reduction.
        if self.owned.is_none() {
            self.check_runaway(t)?;
        }
        self.time = t + dt;
        self.step += 1;
        self.dt_prev = Some(dt);
        Ok(())
    }

    /// The runaway check on the signal speed of the step from `t` (the largest owned cell speed
    /// names the place).
    pub(crate) fn check_runaway(&self, t: f64) -> Result<(), SolverError> {
        if self.signal_speed > RUNAWAY_FACTOR * self.initial_signal_speed
            && self.initial_signal_speed > 0.0
        {
            let nc = self.mesh.num_cells();
            let speed_of = |k: usize| {
                if self.owns_cell(k) {
                    self.v[self.mesh.interior[k]].norm()
                } else {
                    -1.0
                }
            };
            let k = (0..nc)
                .max_by(|&a, &b| speed_of(a).total_cmp(&speed_of(b)).then(b.cmp(&a)))
                .unwrap_or(0);
            let p = self.mesh.interior[k];
            return Err(SolverError::SpeedRunaway {
                step: self.step + 1,
                time: t,
                speed: self.signal_speed,
                initial: self.initial_signal_speed,
                factor: RUNAWAY_FACTOR,
                cell: self.global_cell(k),
                position: self.mesh.centre_of(p).iter().copied().collect(),
            });
        }
        Ok(())
    }

    /// The whole mesh's multi-index of compact cell `k` (for reports).
    fn global_cell(&self, k: usize) -> Vec<usize> {
        self.mesh
            .global_index(unravel_compact(&self.mesh, k))
            .to_vec()
    }

    /// Appends the state a step carries in compact cell `k` to `out` (see
    /// [`crate::distributed`]): velocity, the last transfer's ρ, σ, c, status and marker
    /// proximity (a `verlet` step starts from them), the carried density and the AB2 history.
    pub(crate) fn pack_cell(&self, k: usize, out: &mut Wire) {
        let p = self.mesh.interior[k];
        out.put_all(self.v[p].iter());
        out.put(self.rho[p]);
        out.put_all(self.sigma[p].iter());
        out.put(self.c[p]);
        out.put(f64::from(self.status[p]));
        out.put(f64::from(u8::from(self.near[p])));
        out.put(self.rho_carried[k]);
        match &self.ab2_history {
            Ab2History::Full(h) => {
                out.put(h[k].0);
                out.put_all(h[k].1.iter());
            }
            Ab2History::Momentum(h) => out.put_all(h[k].iter()),
            Ab2History::None => {}
        }
    }

    /// Reads what [`Simulation::pack_cell`] wrote into compact cell `k`.
    pub(crate) fn unpack_cell(&mut self, k: usize, input: &mut WireReader<'_>) {
        let p = self.mesh.interior[k];
        input.get_into(self.v[p].iter_mut());
        self.rho[p] = input.get();
        input.get_into(self.sigma[p].iter_mut());
        self.c[p] = input.get();
        self.status[p] = input.get() as u8;
        self.near[p] = input.get() != 0.0;
        self.rho_carried[k] = input.get();
        match &mut self.ab2_history {
            Ab2History::Full(h) => {
                h[k].0 = input.get();
                input.get_into(h[k].1.iter_mut());
            }
            Ab2History::Momentum(h) => input.get_into(h[k].iter_mut()),
            Ab2History::None => {}
        }
    }

    /// The mesh velocity of every interior cell, in compact order (m/s).
    pub fn cell_velocities(&self) -> Vec<Vector<D>> {
        self.mesh.interior.iter().map(|&p| self.v[p]).collect()
    }

    /// The markers, to exchange them (then [`Simulation::resort_markers`]).
    pub(crate) fn markers_mut(&mut self) -> &mut Markers<D> {
        &mut self.markers
    }

    /// Sorts the markers by cell again after an exchange changed the list.
    pub(crate) fn resort_markers(&mut self) {
        self.markers.sort_by_cell(&self.mesh);
    }

    /// The signal speed the next Δt is computed from (m/s).
    pub(crate) fn signal_speed(&self) -> f64 {
        self.signal_speed
    }

    /// Sets the signal speed (a distributed run's largest over all ranks); `initial` also sets
    /// the start value the runaway check compares with.
    pub(crate) fn set_signal_speed(&mut self, speed: f64, initial: bool) {
        self.signal_speed = speed;
        if initial {
            self.initial_signal_speed = speed;
        }
    }

    /// Records diagnostics (a distributed run's combined ones).
    pub(crate) fn push_history(&mut self, d: Diagnostics) {
        self.history.push(d);
    }

    /// Adds to the diagnostics' wall time (s).
    pub(crate) fn add_diagnostics_time(&mut self, s: f64) {
        self.timings.diagnostics += s;
    }

    /// Whether to skip the passes a scene does not need (on by default): the cells outside the
    /// active set (far from every marker, [`crate::active`]) in every per-cell pass, and the void
    /// band's classification and the velocity and gradient extensions when every cell is solid. Off
    /// only to measure what skipping saves (`cargo bench --bench skip`); the results are the same
    /// bit for bit either way (`tests/skip.rs`).
    pub fn set_skip_unneeded(&mut self, on: bool) {
        self.skip_unneeded = on;
    }

    /// Whether the last transfer found every cell solid and so skipped the void band's
    /// classification and the extensions (see [`Simulation::set_skip_unneeded`]).
    pub fn band_skipped(&self) -> bool {
        self.extension_scratch.all_solid
    }

    /// Cells in the active set of the last transfer (every cell with
    /// [`Simulation::set_skip_unneeded`] off; see [`crate::active`]).
    pub fn active_cells(&self) -> usize {
        self.extension_scratch.active.count()
    }

    /// Heap bytes of the simulation's structures, by what they scale with (capacities).
    pub fn memory(&self) -> MemoryUse {
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        let (marker_state, marker_scratch) = self.markers.heap_bytes();
        let cells = b(&self.rho)
            + b(&self.v)
            + b(&self.sigma)
            + b(&self.c)
            + b(&self.status)
            + b(&self.grad_v)
            + b(&self.near)
            + b(&self.residual)
            + self.ab2_history.heap_bytes()
            + b(&self.half)
            + b(&self.rho_carried)
            + b(&self.status_scratch)
            + self.extension_scratch.heap_bytes()
            + b(&self.is_ghost)
            + b(&self.force)
            + b(&self.mesh.interior)
            + self.adjoint_scratch.heap_bytes()
            + self.ghosts.heap_bytes()
            + self.markers.cell_index_bytes();
        let other = b(&self.region_cells.cells)
            + b(&self.remove)
            + b(&self.transfer_blocks)
            + b(&self.history);
        MemoryUse {
            marker_state,
            marker_scratch,
            cells,
            other,
        }
    }

    /// Runs one phase of a step again on the current state, for the per-phase benchmarks: the
    /// phases the step runs, in isolation (`Sort` and `Transfer` as in step 1, `Advection` and
    /// `StressDivergence` each alone into the residual that step 2 computes fused, `TimeUpdate`
    /// as steps 3–4, `MarkerUpdate` as step 6 without the face crossings). The time update
    /// changes the mesh velocity and the AB2 history, the marker update moves the markers by
    /// `dt`; the others leave the physical state as it is. Call [`Simulation::step`] for a step.
    pub fn run_phase(&mut self, phase: Phase, dt: f64) -> Result<(), SolverError> {
        let t = self.time;
        match phase {
            Phase::Sort => self.markers.sort_by_cell(&self.mesh),
            Phase::Transfer => self.transfer(self.scene.scheme.density),
            Phase::Advection => self.compute_residual(true, false),
            Phase::StressDivergence => self.compute_residual(false, true),
            Phase::TimeUpdate => self.time_update(t, dt),
            Phase::MarkerUpdate => {
                self.update_markers(t, dt)?;
            }
        }
        Ok(())
    }

    fn transfer_context(&self) -> TransferContext<'_, D> {
        transfer_context(&self.mesh, &self.scene, &self.transfer_blocks, None)
    }

    /// The markers → mesh transfer (markers sorted) straight into the active cells of the padded
    /// fields, no sample stored: status from φ (`SOLID` at φ ≥ the void fraction, `OCCUPIED`
    /// below, `VOID` at 0), whether a marker is within reach, ρ (the start density of `rule`),
    /// σ = φ σ̄ (zero outside solid: void carries no stress, DESIGN.md §3) and c.
    fn transfer(&mut self, rule: DensityHandling) {
        let ctx = transfer_context(
            &self.mesh,
            &self.scene,
            &self.transfer_blocks,
            Some(&self.extension_scratch.active),
        );
        let (mesh, carried) = (&self.mesh, &self.rho_carried);
        let vf = self.scene.scheme.void_fraction;
        let (n0, np0) = (mesh.n[0], mesh.n_pad[0]);
        let rows = self
            .rho
            .par_chunks_mut(np0)
            .zip(self.sigma.par_chunks_mut(np0))
            .zip(self.c.par_chunks_mut(np0))
            .zip(self.status.par_chunks_mut(np0))
            .zip(self.near.par_chunks_mut(np0))
            .enumerate()
            .filter_map(|(r, rows)| mesh.interior_row(r).map(|k0| (k0 / n0, rows)));
        markers_to_mesh_rows(
            &ctx,
            &self.markers,
            &self.materials,
            rows,
            |rows, i, k, s| {
                let ((((rho, sigma), c), status), near) = rows;
                let q = GHOST + i;
                let solid = s.phi >= vf;
                status[q] = if solid {
                    SOLID
                } else if s.phi > 0.0 {
                    OCCUPIED
                } else {
                    VOID
                };
                near[q] = s.near;
                rho[q] = start_density(rule, &s, carried[k]);
                sigma[q] = if solid {
                    s.sigma_bar * s.phi
                } else {
                    Tensor::<D>::zeros()
                };
                c[q] = s.c_bar;
            },
        );
    }

    /// Step 1's ghosts of ρ, σ, c and v at time `t` (the interior is the transfer's).
    fn fill_mesh_ghosts(&mut self, t: f64) {
        let status = &self.status;
        self.region_cells
            .mirror_stress(&mut self.sigma, |q| status[q] == SOLID);
        let mat = self.face_material;
        let (mesh, faces) = (&self.mesh, &self.scene.faces);
        self.ghosts
            .fill(mesh, faces, &mut self.rho, mirror_scalar, |f, x| {
                mat.rho0 / f(x, t).F.determinant()
            });
        self.ghosts
            .fill(mesh, faces, &mut self.sigma, mirror_stress, |f, x| {
                block::<D>(&mat.cauchy_stress(&f(x, t).F))
            });
        self.ghosts
            .fill(mesh, faces, &mut self.c, mirror_scalar, |f, x| {
                mat.wave_speed_bound(&f(x, t).F)
            });
        self.fill_velocity_ghosts(t);
    }

    /// `mesh_density`: the mesh density ← the carried one (after the `verlet` second kick).
    fn reload_carried_density(&mut self) {
        let (mesh, carried, active) = (
            &self.mesh,
            &self.rho_carried,
            &self.extension_scratch.active,
        );
        let (n0, np0) = (mesh.n[0], mesh.n_pad[0]);
        self.rho
            .par_chunks_mut(np0)
            .enumerate()
            .for_each(|(r, row)| {
                if let Some(k0) = mesh.interior_row(r) {
                    for i in active.cols(k0 / n0, n0) {
                        row[GHOST + i] = carried[k0 + i];
                    }
                }
            });
    }

    /// Step 2, the residual of every cell with solid or band (zero far from every marker): the
    /// Rusanov advection residual and the stress divergence (central, or the adjoint force).
    fn compute_residual(&mut self, advection: bool, stress: bool) {
        let adjoint = self.scene.scheme.stress_force == StressForce::Adjoint;
        if adjoint && stress {
            self.force.resize(self.mesh.len_pad, Vector::<D>::zeros());
            adjoint_force(
                self.scene.scheme.marker_kernel,
                &self.mesh,
                &self.markers,
                &self.status,
                &self.is_ghost,
                &self.ghosts,
                &self.scene.faces,
                RegionWalls::of(&self.scene.scheme, &self.regions, &self.region_cells),
                &mut self.adjoint_scratch,
                &mut self.force,
            );
        }
        let (force, inv_vc) = (&self.force, 1.0 / self.mesh.cell_volume());
        let (mesh, rho, v, c, sigma, status, near) = (
            &self.mesh,
            &self.rho,
            &self.v,
            &self.c,
            &self.sigma,
            &self.status,
            &self.near,
        );
        let speed = self.scene.scheme.rusanov_speed;
        let recon = self.scene.scheme.reconstruction;
        let active = &self.extension_scratch.active;
        for_active_cells(active, mesh.n[0], &mut self.residual, |k, r| {
            let p = mesh.interior[k];
            if status[p] == VOID && !near[p] {
                *r = (0.0, Vector::<D>::zeros());
                return;
            }
            let (r_mass, r_adv) = if advection {
                advection_residual(mesh, p, speed, recon, rho, v, c)
            } else {
                (0.0, Vector::<D>::zeros())
            };
            let r_stress = match (stress, adjoint) {
                (false, _) => Vector::<D>::zeros(),
                (true, true) => force[p] * inv_vc,
                (true, false) => stress_divergence(mesh, p, sigma),
            };
            *r = (r_mass, r_adv + r_stress);
        });
    }

    /// Steps 3–4: AB2 on the residual, Euler on the body force, the density handling's new
    /// velocity into `v` in place (every cell reads only its own velocity) and the carried
    /// density into `rho_carried`; the history takes the current residual.
    fn time_update(&mut self, t: f64, dt: f64) {
        let mut history = std::mem::replace(&mut self.ab2_history, Ab2History::None);
        match &mut history {
            Ab2History::Full(h) => self.time_update_with(t, dt, h),
            Ab2History::Momentum(h) => self.time_update_with(t, dt, h),
            // `verlet` steps never come here; `run_phase(TimeUpdate)` does: Euler, no history
            // (and a per-row dummy allocated for it).
            Ab2History::None => {
                let mut none: Vec<Vector<D>> = Vec::new();
                self.time_update_with(t, dt, &mut none)
            }
        }
        self.ab2_history = history;
    }

    /// [`Simulation::time_update`] over a history of either kind (empty: Euler, nothing kept).
    /// Without a mesh mass equation (the velocity-form handlings) ρ* is not formed: only ρ^n
    /// divides.
    fn time_update_with<H: HistoryCell<D>>(&mut self, t: f64, dt: f64, history: &mut [H]) {
        let handling = self.scene.scheme.density;
        let conservative = handling.is_conservative();
        let keep = !history.is_empty();
        let ab = if keep {
            Ab2::new(dt, self.dt_prev)
        } else {
            Ab2::new(dt, None)
        };
        let mut v = std::mem::take(&mut self.v);
        let mut carried = std::mem::take(&mut self.rho_carried);
        let (mesh, rho, status) = (&self.mesh, &self.rho, &self.status);
        let res = &self.residual;
        let (body_force, wrap) = (&self.scene.body_force, &self.field_wrap);
        let active = &self.extension_scratch.active;
        // One history chunk per unit either way (an empty history: chunks of a dummy cell).
        let mut dummy: Vec<H> = Vec::new();
        let hist: &mut [H] = if keep {
            history
        } else {
            dummy.resize(mesh.interior_units().count, H::zero());
            &mut dummy
        };
        let cu = unit_cells(mesh);
        let compact =
            carried
                .par_chunks_mut(cu)
                .zip(hist.par_chunks_mut(if keep { cu } else { 1 }));
        for_active_in_units(mesh, active, &mut v, compact, |v_unit, chunks, c| {
            let (rho_unit, h_unit) = chunks;
            let (v_cell, rho_out) = (&mut v_unit[c.q], &mut rho_unit[c.kc]);
            let p = mesh.interior[c.k];
            let r = &(
                res[c.k].0,
                convective_residual(handling, v_cell, res[c.k].0, &res[c.k].1),
            );
            let rp = if keep {
                let rp = h_unit[c.kc].get();
                h_unit[c.kc].set(r);
                rp
            } else {
                (0.0, Vector::<D>::zeros())
            };
            let rho_n = rho[p];
            let mut m_star = *v_cell * rho_n + (r.1 * ab.now + rp.1 * ab.prev) * dt;
            match body_force {
                BodyForce::None => {}
                BodyForce::Uniform(b) => m_star += b * (rho_n * dt),
                BodyForce::Field(f) => m_star += f(&mesh.centre_wrapped(p, wrap), t) * (rho_n * dt),
            }
            let (rho_star, divisor_ok) = if conservative {
                let rho_star = rho_n + dt * (ab.now * r.0 + ab.prev * rp.0);
                (rho_star, rho_n > 0.0 && rho_star > 0.0)
            } else {
                (rho_n, rho_n > 0.0)
            };
            if handling == DensityHandling::MeshDensity {
                *rho_out = rho_star;
            }
            if status[p] == SOLID && divisor_ok {
                *v_cell = new_velocity(handling, rho_n, rho_star, &m_star);
            }
        });
        self.v = v;
        self.rho_carried = carried;
    }

    /// The scheme's mass-proportional damping over a step (`scheme.damping`): the new velocity
    /// of every solid cell times `exp(−γ Δt)`, before the boundaries fill the rest.
    fn damp(&mut self, dt: f64) {
        let gamma = self.scene.scheme.damping;
        if gamma <= 0.0 {
            return;
        }
        let factor = (-gamma * dt).exp();
        let (status, active) = (&self.status, &self.extension_scratch.active);
        let (interior, n0) = (&self.mesh.interior, self.mesh.n[0]);
        for r in 0..self.mesh.num_cells() / n0 {
            for k in active.cols(r, n0).map(|i| r * n0 + i) {
                let p = interior[k];
                if status[p] == SOLID {
                    self.v[p] *= factor;
                }
            }
        }
    }

    /// Step 5: fixed regions, extension into the void band, ghosts; a non-finite velocity is an
    /// error naming the cell.
    fn velocity_boundaries(&mut self, t: f64, dt: f64) -> Result<(), SolverError> {
        for (p, v) in &self.region_cells.cells {
            self.v[*p] = *v;
        }
        let status = &self.status;
        self.region_cells
            .mirror_velocity(&mut self.v, |q| status[q] == SOLID);
        extend_velocity(
            &self.mesh,
            &self.status,
            &mut self.v,
            &mut self.extension_scratch,
        );
        self.fill_velocity_ghosts(t + dt);
        let (mesh, v) = (&self.mesh, &self.v);
        let (active, n0) = (&self.extension_scratch.active, mesh.n[0]);
        if let Some(k) = (0..mesh.num_cells() / n0)
            .into_par_iter()
            .find_map_first(|r| {
                active.cols(r, n0).map(|i| r * n0 + i).find(|&k| {
                    self.owns_cell(k) && !v[mesh.interior[k]].iter().all(|x| x.is_finite())
                })
            })
        {
            let p = self.mesh.interior[k];
            return Err(SolverError::NonFiniteCell {
                step: self.step + 1,
                time: t,
                field: "velocity",
                cell: self.global_cell(k),
                position: self.mesh.centre_of(p).iter().copied().collect(),
            });
        }
        Ok(())
    }

    /// Step 6 without the face crossings: ∇v^{n+1}, then every marker's v, L, F, x, J, ρ, σ;
    /// returns the largest marker signal speed |v| + c.
    fn update_markers(&mut self, t: f64, dt: f64) -> Result<f64, SolverError> {
        if self.scene.scheme.marker_kernel == MarkerKernel::CellCentral {
            velocity_gradient(
                &self.mesh,
                &self.v,
                &self.status,
                &self.is_ghost,
                &mut self.grad_v,
                &mut self.extension_scratch,
            );
        } else {
            extrapolate_band(
                &self.mesh,
                &self.status,
                &self.is_ghost,
                &self.v,
                &mut self.v_kernel,
            );
            let t1 = t + dt;
            self.ghosts.fill(
                &self.mesh,
                &self.scene.faces,
                &mut self.v_kernel,
                mirror_velocity,
                |f, x| f(x, t1).v,
            );
        }
        let input = MarkerUpdateInput {
            mesh: &self.mesh,
            v: if self.scene.scheme.marker_kernel == MarkerKernel::CellCentral {
                &self.v
            } else {
                &self.v_kernel
            },
            grad_v: &self.grad_v,
            marker_kernel: self.scene.scheme.marker_kernel,
            materials: &self.materials,
            regions: &self.regions,
            dt,
            f_update: self.scene.scheme.f_update,
            advection: self.scene.scheme.advection,
            midpoint_path: self.scene.scheme.time_integrator == TimeIntegrator::Verlet,
            rigid_regions: self.scene.scheme.region_boundary == RegionBoundary::Wall,
            density: self.scene.scheme.density,
            step: self.step + 1,
            time: t,
            owned: self.owned.as_deref(),
        };
        update_markers(&input, &mut self.markers)
    }

    /// Markers past a face: wrapped (periodic), removed (outflow, prescribed) or an error (walls).
    fn cross_faces(&mut self, t: f64) -> Result<(), SolverError> {
        let (lo, hi) = (self.scene.domain_min, self.scene.domain_max);
        let outside = |x: &Vector<D>| (0..D).any(|a| x[a] < lo[a] || x[a] >= hi[a]);
        if !self.markers.x.par_iter().any(outside) {
            return Ok(());
        }
        let n = self.markers.len();
        self.remove.clear();
        self.remove.resize(n, false);
        let mut any_removed = false;
        for i in 0..n {
            for a in 0..D {
                let x = self.markers.x[i][a];
                let side = if x < lo[a] {
                    0
                } else if x >= hi[a] {
                    1
                } else {
                    continue;
                };
                match &self.scene.faces[a][side] {
                    Face::Periodic => {
                        let l = hi[a] - lo[a];
                        let mut w = x - l * ((x - lo[a]) / l).floor();
                        if w >= hi[a] {
                            w = lo[a];
                        }
                        self.markers.x[i][a] = w;
                    }
                    // Through a part's cut: the neighbour has it (if it is still in the domain).
                    _ if self.cuts[a][side] => {
                        self.remove[i] = true;
                        any_removed = true;
                    }
                    Face::Outflow | Face::Prescribed(_) => {
                        self.remove[i] = true;
                        any_removed = true;
                    }
                    _ => {
                        return Err(SolverError::MarkerLeftDomain {
                            step: self.step + 1,
                            time: t,
                            marker: i,
                            position: self.markers.x[i].iter().copied().collect(),
                            face: FACE_NAMES[a][side],
                        })
                    }
                }
            }
        }
        if any_removed {
            for i in 0..n {
                // Out through a face of the whole mesh, counted by the owner of its cell.
                let outflow = (0..D).all(|a| {
                    let x = self.markers.x[i][a];
                    !(x < lo[a] && self.cuts[a][0] || x >= hi[a] && self.cuts[a][1])
                });
                if self.remove[i] && outflow && self.owns_cell(self.markers.cell[i] as usize) {
                    self.outflow_mass += self.markers.mass(i, &self.materials);
                }
            }
            self.markers.remove_flagged(&self.remove);
        }
        Ok(())
    }

    /// The next time step: `Δt = C h_min / max(|v| + c_p)`, never above the scene's fixed Δt.
    pub fn stable_dt(&self) -> f64 {
        let cfl = self.scene.scheme.cfl * self.mesh.h_min() / self.signal_speed;
        match self.scene.scheme.dt {
            Some(fixed) => cfl.min(fixed),
            None => cfl,
        }
    }

    /// Advances to `target` (s), calling `progress` after every step and recording diagnostics at
    /// every output interval. The last two steps share what remains so AB2 never sees a sliver.
    pub fn advance_to(
        &mut self,
        target: f64,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<(), SolverError> {
        while self.step_toward(target, progress)? {}
        Ok(())
    }

    /// Takes one step towards `target` (s), of the CFL size unless what remains is shorter (the
    /// last two steps share it), records diagnostics when an output time is reached, and calls
    /// `progress`. Returns false, taking no step, once `target` is reached; stepping this way
    /// takes the same steps as [`Simulation::advance_to`].
    pub fn step_toward(
        &mut self,
        target: f64,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<bool, SolverError> {
        let Some((dt, next_output)) = self.plan_step(target)? else {
            return Ok(false);
        };
        self.step(dt)?;
        if self.output_due(target, next_output) {
            let td = Instant::now();
            let d = self.diagnostics_now(dt);
            self.history.push(d);
            self.timings.diagnostics += td.elapsed().as_secs_f64();
        }
        progress(&Progress {
            step: self.step,
            time: self.time,
            target,
            dt,
        });
        Ok(true)
    }

    /// Whether the step just taken reached the output time `next_output` or `target`.
    pub(crate) fn output_due(&self, target: f64, next_output: f64) -> bool {
        self.time >= next_output - 1e-12 * next_output || target - self.time <= 1e-12 * target
    }

    /// The next step towards `target`: its Δt and the next output time, `None` once `target`
    /// is reached; an error when the step collapsed.
    pub(crate) fn plan_step(&self, target: f64) -> Result<Option<(f64, f64)>, SolverError> {
        if target - self.time <= 1e-12 * target.abs().max(1e-300) {
            return Ok(None);
        }
        let interval = self.scene.output_interval;
        let mut next_output = (self.history.last().map(|d| d.time).unwrap_or(0.0) + interval)
            .min(self.scene.end_time);
        while next_output <= self.time + 1e-12 * self.time {
            next_output += interval;
        }
        let mut dt = self.stable_dt();
        if !(dt.is_finite() && dt > 1e-14 * self.scene.end_time) {
            return Err(SolverError::TimeStepCollapsed {
                step: self.step,
                time: self.time,
                dt,
                speed: self.signal_speed,
            });
        }
        let remaining = target - self.time;
        if remaining <= dt * (1.0 + 1e-9) {
            dt = remaining;
        } else if remaining < 2.0 * dt {
            dt = 0.5 * remaining;
        }
        Ok(Some((dt, next_output)))
    }

    /// Runs to the scene's end time.
    pub fn run(&mut self, progress: &mut dyn FnMut(&Progress)) -> Result<(), SolverError> {
        let end = self.scene.end_time;
        self.advance_to(end, progress)
    }

    /// Diagnostics at the current state (mesh quantities from the last transfer).
    pub fn diagnostics_now(&self, dt: f64) -> Diagnostics {
        let mesh = &self.mesh;
        let vc = mesh.cell_volume();
        let m = &self.markers;
        let handling = self.scene.scheme.density;
        // The start density of the last transfer (the carried one for `mesh_density`).
        let rho_cell = |k: usize| match handling {
            DensityHandling::MeshDensity => self.rho_carried[k],
            _ => self.rho[mesh.interior[k]],
        };
        let nc = mesh.num_cells();
        // A part's own cells and markers (by the cell they are in now); all of a whole mesh's.
        let owned = self.owned.as_deref();
        let own_marker: Vec<bool> = match owned {
            None => Vec::new(),
            Some(o) => {
                m.x.iter()
                    .map(|x| o[mesh.compact(mesh.cell_of(x))])
                    .collect()
            }
        };
        let cell_in = |k: usize| owned.is_none_or(|o| o[k]);
        let marker_in = |i: usize| own_marker.is_empty() || own_marker[i];
        let cell_sum = |f: &(dyn Fn(usize) -> f64 + Sync)| {
            par::sum(nc, |k| if cell_in(k) { f(k) } else { 0.0 })
        };
        let marker_sum = |f: &(dyn Fn(usize) -> f64 + Sync)| {
            par::sum(m.len(), |i| if marker_in(i) { f(i) } else { 0.0 })
        };
        let j_or = |i: usize, none: f64| {
            if marker_in(i) {
                m.F[i].determinant()
            } else {
                none
            }
        };
        let momentum: Vec<f64> = (0..D)
            .map(|d| cell_sum(&|k| rho_cell(k) * self.v[mesh.interior[k]][d]) * vc)
            .collect();
        Diagnostics {
            step: self.step,
            time: self.time,
            dt,
            markers: (0..m.len()).filter(|&i| marker_in(i)).count(),
            marker_mass: marker_sum(&|i| m.mass(i, &self.materials)),
            mesh_mass: cell_sum(&rho_cell) * vc,
            momentum,
            kinetic_energy: 0.5
                * vc
                * cell_sum(&|k| rho_cell(k) * self.v[mesh.interior[k]].norm_squared()),
            strain_energy: marker_sum(&|i| {
                m.V0[i] * self.materials[m.material[i] as usize].strain_energy_density(&m.F[i])
            }),
            min_j: par::min(m.len(), |i| j_or(i, f64::INFINITY)),
            max_j: par::max(m.len(), |i| j_or(i, f64::NEG_INFINITY)),
            max_speed: par::max(nc, |k| {
                if cell_in(k) {
                    self.v[mesh.interior[k]].norm()
                } else {
                    0.0
                }
            }),
            inflow_mass: self.inflow_mass,
            outflow_mass: self.outflow_mass,
        }
    }

    /// Cell fields at the current time: a fresh transfer of the current markers (so density and
    /// stress belong to the same time as the velocity).
    pub fn cell_fields(&self) -> CellFields<D> {
        let mesh = &self.mesh;
        let mut markers = self.markers.clone();
        markers.sort_by_cell(mesh);
        let ctx = self.transfer_context();
        let mut samples = vec![CellSample::default(); mesh.num_cells()];
        markers_to_mesh(&ctx, &markers, &self.materials, &mut samples);
        let handling = self.scene.scheme.density;
        let vf = self.scene.scheme.void_fraction;
        CellFields {
            x: mesh.interior.iter().map(|&p| mesh.centre_of(p)).collect(),
            phi: samples.iter().map(|s| s.phi).collect(),
            rho: samples
                .iter()
                .enumerate()
                .map(|(k, s)| start_density(handling, s, self.rho_carried[k]))
                .collect(),
            v: mesh.interior.iter().map(|&p| self.v[p]).collect(),
            sigma: samples
                .iter()
                .map(|s| {
                    if s.phi >= vf {
                        s.sigma_bar * s.phi
                    } else {
                        Tensor::<D>::zeros()
                    }
                })
                .collect(),
            solid: samples.iter().map(|s| s.phi >= vf).collect(),
            j: samples
                .iter()
                .map(|s| {
                    if s.rho_bar > 0.0 {
                        s.rho0_bar / s.rho_bar
                    } else {
                        f64::NAN
                    }
                })
                .collect(),
        }
    }

    /// The markers (positions, reference positions, F, ρ, σ, ...).
    pub fn markers(&self) -> &Markers<D> {
        &self.markers
    }

    /// Marker velocities interpolated from the mesh velocity (m/s).
    pub fn marker_velocities(&self) -> Vec<Vector<D>> {
        self.markers
            .x
            .iter()
            .map(|x| crate::marker_update::interpolate(&self.mesh, &self.v, x))
            .collect()
    }

    /// The mesh.
    pub fn mesh(&self) -> &Mesh<D> {
        &self.mesh
    }

    /// The validated scene.
    pub fn scene(&self) -> &ValidScene<D> {
        &self.scene
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Diagnostics recorded so far (t = 0 first).
    pub fn history(&self) -> &[Diagnostics] {
        &self.history
    }

    /// Wall time per phase so far.
    pub fn timings(&self) -> PhaseTimes {
        self.timings
    }

    /// Materials by index.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// Embedded deformation gradient of marker i.
    pub fn marker_f(&self, i: usize) -> Matrix3<f64> {
        self.markers.F[i]
    }
}

#[cfg(test)]
mod nearest_tests {
    use super::*;
    use crate::material::MaterialModel;

    /// The box search finds the same marker as a search over all markers, ties included, for
    /// clustered markers and points far from any of them.
    #[test]
    fn nearest_marker_matches_brute_force() {
        let mesh = Mesh::<2>::new([12, 9], Vector::<2>::zeros(), Vector::<2>::new(0.1, 0.15));
        let mat = Material::new(MaterialModel::Hookean, 1.0e6, 0.3, 1000.0).unwrap();
        let mut m = Markers::<2>::default();
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..40 {
            // A cluster in one corner, and two markers at the same place (a tie).
            let x = Vector::<2>::new(0.3 * rnd(), 0.4 * rnd());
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
        for _ in 0..2 {
            let x = Vector::<2>::new(1.05, 1.2);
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
        m.sort_by_cell(&mesh);
        for (k, &p) in mesh.interior.iter().enumerate() {
            let x = mesh.centre_of(p);
            let brute = (0..m.len()).min_by(|&a, &b| {
                let da = (m.x[a] - x).norm_squared();
                let db = (m.x[b] - x).norm_squared();
                da.total_cmp(&db).then(a.cmp(&b))
            });
            assert_eq!(
                nearest_marker(&mesh, &m, unravel_compact(&mesh, k), &x),
                brute,
                "cell {k}"
            );
        }
        let empty = Markers::<2>::default();
        let mut e = empty.clone();
        e.sort_by_cell(&mesh);
        assert_eq!(
            nearest_marker(&mesh, &e, [0, 0], &mesh.centre_of(mesh.interior[0])),
            None
        );
    }
}
