//! The step pipeline (docs/design.md §3): [`Simulation::step`] runs the phases of its schedule
//! (`schedule.rs`, one list per time integrator) in the paper's order.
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

mod ab2;
mod boundaries;
mod driver;
mod fields;
mod fused;
mod initial;
mod integrator;
mod iterate;
mod kinds;
mod motion;
mod observe;
mod part;
mod partition;
pub mod probe;
mod schedule;
mod verlet;

use crate::boundary::{GhostMap, PeriodicGhosts, RegionCells};
use crate::diagnostics::{Diagnostics, PhaseTimes};
use crate::error::SolverError;
use crate::extension::{scheme_band_layers, CellStatus, ExtensionScratch};
use crate::force::AdjointScratch;
use crate::inflow::InflowFace;
use crate::markers::Markers;
use crate::material::Material;
use crate::mesh::{Mesh, Tensor, Vector};
use crate::scene::{BodyForce, Face, InvariantAction, TimeIntegrator, ValidScene, ValidShape};
use crate::time_integration::Ab2History;
use crate::transfer::{neighbour_blocks, NeighbourBlock};
use crate::watchdog::Watchdog;

pub use self::integrator::{IntegratorTraits, TimeIntegratorKind};
use self::partition::Partition;
pub(crate) use self::schedule::{step_schedule, Halo};
pub use self::schedule::{At, Phase};

/// Where a running advance is, handed to the progress callback.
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

/// A running simulation in D dimensions: what the scene fixed at the start (`Setup`), which
/// cells it owns (`Partition`), the state a step carries to the next (`State`), the mesh
/// fields of the last transfer (`MeshFields`), the per-step scratch (`Scratch`) and the wall
/// time per phase.
#[derive(Clone)]
pub struct Simulation<const D: usize> {
    setup: Setup<D>,
    part: Partition<D>,
    state: State<D>,
    fields: MeshFields<D>,
    scratch: Scratch<D>,
    timings: PhaseTimes,
}

/// What the scene fixes at the start and no step changes.
#[derive(Clone)]
struct Setup<const D: usize> {
    scene: ValidScene<D>,
    mesh: Mesh<D>,
    ghosts: GhostMap,
    /// The periodic faces' ghosts (the void band continues across them).
    periodic: PeriodicGhosts,
    materials: Vec<Material>,
    /// The material of the prescribed faces' states (the first body's).
    face_material: Material,
    regions: Vec<(ValidShape<D>, Vector<D>)>,
    region_cells: RegionCells<D>,
    transfer_blocks: Vec<NeighbourBlock<D>>,
    /// Compact cells always in the active set (fixed-velocity regions).
    fixed_cells: Vec<usize>,
    /// The void band's depth in face layers (`crate::extension::band_layers`).
    band_layers: usize,
    /// Cells of reach of the active set around a marker's cell (transfer blocks, void band).
    active_reach: usize,
    /// Whether a padded cell is a ghost.
    is_ghost: Vec<bool>,
    /// The periodic axes of the whole domain: fields (body force, initial velocity) are
    /// evaluated at cell centres taken back into it (a part's halo beyond a periodic face).
    field_wrap: [bool; D],
    /// Skip the passes a scene does not need (default); off only to measure what it saves.
    skip_unneeded: bool,
}

/// What a step carries to the next.
#[derive(Clone)]
struct State<const D: usize> {
    markers: Markers<D>,
    /// The mesh velocity v^n (padded).
    v: Vec<Vector<D>>,
    /// The mesh density `mesh_density` carries (compact; the start density of the others).
    rho_carried: Vec<f64>,
    /// The previous residual for AB2, only what the handling reads (none for `verlet`).
    ab2_history: Ab2History<D>,
    /// The inflow faces and the markers they will seed.
    inflow: Vec<InflowFace<D>>,
    time: f64,
    step: u64,
    dt_prev: Option<f64>,
    signal_speed: f64,
    /// The signal speed at the start (for the runaway check).
    initial_signal_speed: f64,
    inflow_mass: f64,
    outflow_mass: f64,
    history: Vec<Diagnostics>,
    /// The watch over the records' invariants.
    watchdog: Watchdog,
    /// Whether the mesh fields are those of the current markers (after a `verlet` step, whose
    /// closing transfer then starts the next step).
    mesh_current: bool,
}

/// The padded mesh fields of the last transfer.
#[derive(Clone)]
struct MeshFields<const D: usize> {
    rho: Vec<f64>,
    sigma: Vec<Tensor<D>>,
    c: Vec<f64>,
    status: Vec<CellStatus>,
    /// Whether a marker is within the transfer's reach of the cell.
    near: Vec<bool>,
}

/// Per-step working storage: nothing in it outlives a step.
#[derive(Clone)]
struct Scratch<const D: usize> {
    grad_v: Vec<Tensor<D>>,
    /// The velocity the marker kernels read (`marker_kernel` other than `cell_central`): `v`
    /// with the band next to the solid extrapolated linearly, ghosts filled.
    v_kernel: Vec<Vector<D>>,
    /// The residual (mass, momentum) per compact cell; after a `verlet` first kick, the
    /// predicted velocity. Empty until a step stores one: the `ab2` step in 2D and 3D fuses
    /// the residual into the time update (`fused.rs`).
    residual: Vec<(f64, Vector<D>)>,
    /// The fused `ab2` update's buffers.
    fused: fused::FusedScratch<D>,
    /// The `verlet` half-step state (empty for `ab2`).
    half: Vec<(f64, Vector<D>)>,
    status_scratch: Vec<CellStatus>,
    extension_scratch: ExtensionScratch,
    /// Adjoint stress force per padded cell (option `stress_force: adjoint`).
    force: Vec<Vector<D>>,
    /// Whether `force` is that of the current markers and cell status: it depends on nothing
    /// else (not on the velocity), so the `verlet` step's first kick reuses the previous step's
    /// second-kick force. Cleared by everything that changes the markers or the status.
    force_current: bool,
    adjoint_scratch: AdjointScratch<D>,
    /// Markers flagged for removal by the face crossings.
    remove: Vec<bool>,
    /// One value per unit that nothing reads: the stand-in for the carried density in the loops
    /// over units outside `mesh_density` (kept, so that a step allocates nothing).
    unit_dummy: Vec<f64>,
}

impl<const D: usize> Simulation<D> {
    /// Builds the mesh, seeds the markers and sets the initial velocity.
    pub fn new(scene: ValidScene<D>) -> Self {
        let h = scene.cell_size();
        let mesh = Mesh::new(scene.cells, scene.domain_min, h);
        let periodic = std::array::from_fn(|a| matches!(scene.faces[a][0], Face::Periodic));
        Self::build(scene, mesh, None, [[false; 2]; D], periodic)
    }

    /// A simulation on `mesh`, the whole scene's or (with `owned`, see `Partition`)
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
        let periodic = ghosts.periodic(&scene.faces);
        let materials: Vec<Material> = scene.bodies.iter().map(|b| b.material).collect();
        let face_material = materials[0];
        let regions: Vec<(ValidShape<D>, Vector<D>)> = scene
            .regions
            .iter()
            .map(|r| (r.shape, r.velocity))
            .collect();
        let wall = scene.scheme.region_boundary.traits().wall;
        let region_cells = RegionCells::new(&mesh, &regions, wall);
        let mut markers = Markers::seed(&scene, &mesh, &materials);
        let inflow = inflow_faces(&scene, &mesh, &markers, &cuts);
        markers.sort_by_cell(&mesh);
        let transfer_blocks = neighbour_blocks(&mesh, &scene.scheme.transfer);
        let band_layers = scheme_band_layers(&scene.scheme);
        let active_reach = active_reach(&transfer_blocks, band_layers);
        let fixed_cells: Vec<usize> = region_cells
            .cells
            .iter()
            .filter_map(|(p, _)| mesh.compact_of_padded(*p))
            .collect();
        let n = mesh.num_cells();
        let len = mesh.len_pad;
        let skip_unneeded = owned.is_none();
        let v = vec![Vector::<D>::zeros(); len];
        let ab2_history = Ab2History::new(n, scene.scheme.time_integrator, scene.scheme.density);
        // Only `mesh_density` carries a density of its own (8 bytes a cell).
        let rho_carried = if scene.scheme.density.carries_density() {
            vec![0.0; n]
        } else {
            Vec::new()
        };
        let is_ghost = vec![true; len];
        let mut sim = Self {
            state: State {
                markers,
                v,
                rho_carried,
                ab2_history,
                inflow,
                time: 0.0,
                step: 0,
                dt_prev: None,
                signal_speed: 0.0,
                initial_signal_speed: 0.0,
                inflow_mass: 0.0,
                outflow_mass: 0.0,
                history: Vec::new(),
                watchdog: {
                    let w = Watchdog::new(
                        energy_budget_closed(&scene),
                        scene.scheme.density.traits().mesh_density_of_markers,
                    );
                    match scene.invariants {
                        InvariantAction::Stop => w,
                        InvariantAction::Warn => w.warn_only(),
                    }
                },
                mesh_current: false,
            },
            fields: MeshFields::new(len),
            scratch: Scratch::new(len, n, scene.scheme.time_integrator),
            part: Partition::new(owned, cuts),
            timings: PhaseTimes::default(),
            setup: Setup {
                mesh,
                ghosts,
                periodic,
                materials,
                face_material,
                regions,
                region_cells,
                transfer_blocks,
                fixed_cells,
                band_layers,
                active_reach,
                is_ghost,
                field_wrap,
                // A part computes every cell: its active set would differ from the whole mesh's
                // in the halo (results are the same either way, `tests/skip.rs`).
                skip_unneeded,
                scene,
            },
        };
        for p in sim.setup.mesh.interior_cells() {
            sim.setup.is_ghost[p] = false;
        }
        sim.initialise_mesh();
        sim.size_step_scratch();
        sim
    }

    /// Whether this simulation owns compact cell `k` (always, unless it is a part).
    #[inline]
    pub(crate) fn owns_cell(&self, k: usize) -> bool {
        self.part.owns(k)
    }

    /// One step of size `dt` (s) with the scene's time integrator: the phases of its schedule
    /// (`schedule.rs`) in order, docs/design.md §3 steps 1–6 (`ab2`, the paper's) or
    /// kick–drift–kick (`verlet`, see [`TimeIntegrator`]).
    pub fn step(&mut self, dt: f64) -> Result<(), SolverError> {
        self.step_with(dt, &mut |_, _| {})
    }

    /// `ρ b` at padded cell `p` and time `t`.
    #[inline]
    fn body_force_at(&self, p: usize, rho: f64, t: f64) -> Vector<D> {
        match &self.setup.scene.body_force {
            BodyForce::None => Vector::<D>::zeros(),
            BodyForce::Uniform(b) => b * rho,
            BodyForce::Field(f) => {
                f(
                    &self.setup.mesh.centre_wrapped(p, &self.setup.field_wrap),
                    t,
                ) * rho
            }
        }
    }
}

/// How far (cells per axis) a marker makes cells active: within the transfer's blocks near, its
/// hat's 3^D block holding solid, and the void band's `band_layers` beyond those.
fn active_reach<const D: usize>(
    transfer_blocks: &[NeighbourBlock<D>],
    band_layers: usize,
) -> usize {
    let block_reach = transfer_blocks
        .iter()
        .flat_map(|(o, _)| o.iter().map(|x| x.unsigned_abs()))
        .max()
        .unwrap_or(0);
    block_reach.max(1 + band_layers)
}

/// The inflow faces: every `prescribed` face of the scene that is not a part's halo edge.
fn inflow_faces<const D: usize>(
    scene: &ValidScene<D>,
    mesh: &Mesh<D>,
    markers: &Markers<D>,
    cuts: &[[bool; 2]; D],
) -> Vec<InflowFace<D>> {
    let mut inflow = Vec::new();
    for a in 0..D {
        for side in 0..2 {
            if let (Face::Prescribed(f), false) = (&scene.faces[a][side], cuts[a][side]) {
                inflow.push(InflowFace::new(
                    mesh,
                    a,
                    side,
                    scene.markers_per_cell,
                    markers,
                    f.clone(),
                ));
            }
        }
    }
    inflow
}

impl<const D: usize> MeshFields<D> {
    /// Every field zero (status void) on `len` padded cells.
    fn new(len: usize) -> Self {
        Self {
            rho: vec![0.0; len],
            sigma: vec![Tensor::<D>::zeros(); len],
            c: vec![0.0; len],
            status: vec![CellStatus::Void; len],
            near: vec![false; len],
        }
    }
}

impl<const D: usize> Scratch<D> {
    /// Scratch for `len` padded and `n` interior cells; the half-step residuals only for Verlet.
    fn new(len: usize, n: usize, integrator: TimeIntegrator) -> Self {
        Self {
            grad_v: vec![Tensor::<D>::zeros(); len],
            v_kernel: Vec::new(),
            residual: Vec::new(),
            fused: fused::FusedScratch::default(),
            half: if integrator.traits().half_step_state {
                vec![(0.0, Vector::<D>::zeros()); n]
            } else {
                Vec::new()
            },
            status_scratch: Vec::new(),
            extension_scratch: ExtensionScratch::default(),
            force: Vec::new(),
            force_current: false,
            adjoint_scratch: AdjointScratch::default(),
            remove: Vec::new(),
            unit_dummy: Vec::new(),
        }
    }
}

/// Whether nothing outside the bodies does work on them: walls, periodic and traction-free faces
/// only, regions at rest, no body-force field, no prescribed or outflow face (the energy the
/// watchdog checks is then the whole budget).
fn energy_budget_closed<const D: usize>(scene: &ValidScene<D>) -> bool {
    scene.faces.iter().flatten().all(|f| {
        matches!(
            f,
            Face::Periodic | Face::NoSlip | Face::Slip | Face::TractionFree
        )
    }) && scene.regions.iter().all(|r| r.velocity.norm() == 0.0)
        && !matches!(scene.body_force, BodyForce::Field(_))
}
