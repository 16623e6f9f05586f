//! Building a simulation from a valid scene: what the scene fixes (`Setup`), the state at the
//! start (`State`: markers seeded, inflow faces, watchdog) and the mesh fields' storage.

use crate::boundary::{GhostMap, RegionCells};
use crate::extension::{scheme_band_layers, CellStatus};
use crate::inflow::InflowFace;
use crate::markers::Markers;
use crate::material::Material;
use crate::mesh::{Mesh, Tensor, Vector};
use crate::scene::{BodyForce, Face, InvariantAction, ValidScene, ValidShape};
use crate::time_integration::Ab2History;
use crate::transfer::{neighbour_blocks, NeighbourBlock};
use crate::watchdog::Watchdog;

use super::{MeshFields, Setup, State};

impl<const D: usize> Setup<D> {
    /// What `scene` on `mesh` fixes for the whole run; `field_wrap`: the whole domain's periodic
    /// axes; `skip_unneeded`: whether the passes skip what the scene does not need.
    pub(super) fn new(
        scene: ValidScene<D>,
        mesh: Mesh<D>,
        field_wrap: [bool; D],
        skip_unneeded: bool,
    ) -> Self {
        let ghosts = GhostMap::new(&mesh, &scene.faces);
        let periodic = ghosts.periodic(&scene.faces);
        let materials: Vec<Material> = scene.bodies.iter().map(|b| b.material).collect();
        let regions: Vec<(ValidShape<D>, Vector<D>)> = scene
            .regions
            .iter()
            .map(|r| (r.shape, r.velocity))
            .collect();
        let wall = scene.scheme.region_boundary.traits().wall;
        let region_cells = RegionCells::new(&mesh, &regions, wall);
        let transfer_blocks = neighbour_blocks(&mesh, &scene.scheme.transfer);
        let band_layers = scheme_band_layers(&scene.scheme);
        let fixed_cells: Vec<usize> = region_cells
            .cells
            .iter()
            .filter_map(|(p, _)| mesh.compact_of_padded(*p))
            .collect();
        let mut is_ghost = vec![true; mesh.len_pad];
        for p in mesh.interior_cells() {
            is_ghost[p] = false;
        }
        Self {
            active_reach: active_reach(&transfer_blocks, band_layers),
            face_material: materials[0],
            mesh,
            ghosts,
            periodic,
            materials,
            regions,
            region_cells,
            transfer_blocks,
            fixed_cells,
            band_layers,
            is_ghost,
            field_wrap,
            skip_unneeded,
            scene,
        }
    }

    /// `ρ b` at padded cell `p` and time `t`.
    #[inline]
    pub(super) fn body_force_at(&self, p: usize, rho: f64, t: f64) -> Vector<D> {
        match &self.scene.body_force {
            BodyForce::None => Vector::<D>::zeros(),
            BodyForce::Uniform(b) => b * rho,
            BodyForce::Field(f) => f(&self.mesh.centre_wrapped(p, &self.field_wrap), t) * rho,
        }
    }
}

impl<const D: usize> State<D> {
    /// The state at the start: the markers seeded and sorted, the inflow faces of the faces not
    /// in `cuts` (a part's halo edges), the mesh velocity zero (set by the initial fields later).
    pub(super) fn new(setup: &Setup<D>, cuts: &[[bool; 2]; D]) -> Self {
        let (scene, mesh) = (&setup.scene, &setup.mesh);
        let mut markers = Markers::seed(scene, mesh, &setup.materials);
        let inflow = inflow_faces(scene, mesh, &markers, cuts);
        markers.sort_by_cell(mesh);
        let n = mesh.num_cells();
        let watchdog = Watchdog::new(
            energy_budget_closed(scene),
            scene.scheme.density.traits().mesh_density_of_markers,
        );
        Self {
            markers,
            v: vec![Vector::<D>::zeros(); mesh.len_pad],
            // Only `mesh_density` carries a density of its own (8 bytes a cell).
            rho_carried: if scene.scheme.density.carries_density() {
                vec![0.0; n]
            } else {
                Vec::new()
            },
            ab2_history: Ab2History::new(n, scene.scheme.time_integrator, scene.scheme.density),
            inflow,
            time: 0.0,
            step: 0,
            dt_prev: None,
            signal_speed: 0.0,
            initial_signal_speed: 0.0,
            inflow_mass: 0.0,
            outflow_mass: 0.0,
            history: Vec::new(),
            watchdog: match scene.invariants {
                InvariantAction::Stop => watchdog,
                InvariantAction::Warn => watchdog.warn_only(),
            },
            mesh_current: false,
        }
    }
}

impl<const D: usize> MeshFields<D> {
    /// Every field zero (status void) on `len` padded cells.
    pub(super) fn new(len: usize) -> Self {
        Self {
            rho: vec![0.0; len],
            sigma: vec![Tensor::<D>::zeros(); len],
            c: vec![0.0; len],
            status: vec![CellStatus::Void; len],
            near: vec![false; len],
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
