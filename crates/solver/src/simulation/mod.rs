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
mod build;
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
mod residual;
mod schedule;
mod scratch;
mod verlet;

use crate::boundary::{GhostMap, PeriodicGhosts, RegionCells};
use crate::diagnostics::{Diagnostics, PhaseTimes};
use crate::error::SolverError;
use crate::extension::CellStatus;
use crate::inflow::InflowFace;
use crate::markers::Markers;
use crate::material::Material;
use crate::mesh::{Mesh, Tensor, Vector};
use crate::scene::{Face, ValidScene, ValidShape};
use crate::time_integration::Ab2History;
use crate::transfer::NeighbourBlock;
use crate::watchdog::Watchdog;

pub use self::integrator::{IntegratorTraits, TimeIntegratorKind};
use self::partition::Partition;
pub(crate) use self::schedule::{step_schedule, Halo};
pub use self::schedule::{At, Phase};
use self::scratch::Scratch;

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
        // A part computes every cell: its active set would differ from the whole mesh's in the
        // halo (results are the same either way, `tests/skip.rs`).
        let skip_unneeded = owned.is_none();
        let setup = Setup::new(scene, mesh, field_wrap, skip_unneeded);
        let (n, len) = (setup.mesh.num_cells(), setup.mesh.len_pad);
        let mut sim = Self {
            state: State::new(&setup, &cuts),
            fields: MeshFields::new(len),
            scratch: Scratch::new(len, n, setup.scene.scheme.time_integrator),
            part: Partition::new(owned, cuts),
            timings: PhaseTimes::default(),
            setup,
        };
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
    /// kick–drift–kick (`verlet`, see [`crate::scene::TimeIntegrator`]).
    pub fn step(&mut self, dt: f64) -> Result<(), SolverError> {
        self.step_with(dt, &mut |_, _| {})
    }
}
