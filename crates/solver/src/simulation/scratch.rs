//! The phases' working storage, each phase's in a struct of its own (docs/design.md §3): what a
//! phase writes for itself, or for the phases after it within the same step. Nothing here
//! outlives a step except what a field's comment says (the force kept for `verlet`'s next kick).
//! The step's kernels borrow one phase's scratch mutably beside the others' and the state
//! (`Simulation`'s fields split), so no phase takes another's storage out to run.

use crate::extension::{CellStatus, ExtensionScratch};
use crate::force::AdjointScratch;
use crate::mesh::{Tensor, Vector};
use crate::scene::TimeIntegrator;

use super::fused::FusedScratch;

/// Every phase's scratch.
#[derive(Clone)]
pub(super) struct Scratch<const D: usize> {
    /// Step 1: the active set (the sort's) and the void band's classification.
    pub(super) band: BandScratch,
    /// Step 2: the residual and the stress force's.
    pub(super) residual: ResidualScratch<D>,
    /// Steps 3–4: the time update's (`ab2`'s fused pass, `verlet`'s half step).
    pub(super) update: UpdateScratch<D>,
    /// Step 6: what the markers read from the mesh, and the face crossings'.
    pub(super) markers: MarkerScratch<D>,
}

/// Step 1's: the cells the passes visit and the band's layers.
#[derive(Clone, Default)]
pub(super) struct BandScratch {
    /// The band's layers and queue, and the active set every later phase iterates.
    pub(super) extension: ExtensionScratch,
    /// The classification's copy of the status.
    pub(super) status: Vec<CellStatus>,
}

/// Step 2's: the residual it hands to the update, and the stress force's own pass.
#[derive(Clone)]
pub(super) struct ResidualScratch<const D: usize> {
    /// The residual (mass, momentum) per compact cell; after a `verlet` first kick, the
    /// predicted velocity. Empty until a step stores one: the `ab2` step in 2D and 3D fuses
    /// the residual into the time update (`fused.rs`).
    pub(super) values: Vec<(f64, Vector<D>)>,
    /// Adjoint stress force per padded cell (option `stress_force: adjoint`).
    pub(super) force: Vec<Vector<D>>,
    /// Whether `force` is that of the current markers and cell status: it depends on nothing
    /// else (not on the velocity), so the `verlet` step's first kick reuses the previous step's
    /// second-kick force. Cleared by everything that changes the markers or the status.
    pub(super) force_current: bool,
    /// The adjoint force's stencils and per-marker values.
    pub(super) adjoint: AdjointScratch<D>,
}

/// Steps 3–4's.
#[derive(Clone)]
pub(super) struct UpdateScratch<const D: usize> {
    /// The fused `ab2` update's buffers.
    pub(super) fused: FusedScratch<D>,
    /// The `verlet` half-step state (empty for `ab2`).
    pub(super) half: Vec<(f64, Vector<D>)>,
    /// One value per unit that nothing reads: the stand-in for the carried density in the loops
    /// over units outside `mesh_density` (kept, so that a step allocates nothing).
    pub(super) unit_dummy: Vec<f64>,
}

/// Step 6's.
#[derive(Clone, Default)]
pub(super) struct MarkerScratch<const D: usize> {
    /// ∇v at the cells (`marker_kernel: cell_central`).
    pub(super) grad_v: Vec<Tensor<D>>,
    /// The velocity the marker kernels read (`marker_kernel` other than `cell_central`): `v`
    /// with the band next to the solid extrapolated linearly, ghosts filled.
    pub(super) v_kernel: Vec<Vector<D>>,
    /// Markers flagged for removal by the face crossings.
    pub(super) remove: Vec<bool>,
}

impl<const D: usize> Scratch<D> {
    /// Scratch for `len` padded and `n` interior cells; the half-step state only for `verlet`.
    pub(super) fn new(len: usize, n: usize, integrator: TimeIntegrator) -> Self {
        Self {
            band: BandScratch::default(),
            residual: ResidualScratch {
                values: Vec::new(),
                force: Vec::new(),
                force_current: false,
                adjoint: AdjointScratch::default(),
            },
            update: UpdateScratch {
                fused: FusedScratch::default(),
                half: if integrator.traits().half_step_state {
                    vec![(0.0, Vector::<D>::zeros()); n]
                } else {
                    Vec::new()
                },
                unit_dummy: Vec::new(),
            },
            markers: MarkerScratch {
                grad_v: vec![Tensor::<D>::zeros(); len],
                ..MarkerScratch::default()
            },
        }
    }
}
