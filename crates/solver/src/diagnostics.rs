//! Diagnostics reported every output step (docs/design.md §3): mass on markers and mesh, momentum,
//! kinetic, strain and body-force potential energy, J range, max |v|, Δt, and wall time per phase.

use serde::Serialize;

/// Global quantities at one output time. Extensive quantities are per unit out-of-plane extent
/// in 1D and 2D (kg/m² or kg/m, J/m² or J/m).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Diagnostics {
    /// Steps taken.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Last time step (s).
    pub dt: f64,
    /// Number of markers.
    pub markers: usize,
    /// Σ ρ0 V0 over markers (exactly conserved unless markers enter or leave).
    pub marker_mass: f64,
    /// Σ ρ_c V_c over cells (not conserved exactly: the markers carry mass).
    pub mesh_mass: f64,
    /// Σ ρ_c v_c V_c over cells.
    pub momentum: Vec<f64>,
    /// ½ Σ ρ_c |v_c|² V_c over cells.
    pub kinetic_energy: f64,
    /// Σ V0 W(F) over markers.
    pub strain_energy: f64,
    /// Potential of a uniform body force g over markers, `−Σ m_p g·(x_p − X_p)` (zero in the
    /// reference configuration; 0 without a body force, NaN for a body-force field b(x, t),
    /// which has no potential in general). Kinetic + strain + potential is the total energy an
    /// elastic body in fixed walls conserves.
    pub potential_energy: f64,
    /// Smallest J = det F over markers.
    pub min_j: f64,
    /// Largest J over markers.
    pub max_j: f64,
    /// Largest |v| over cells (m/s).
    pub max_speed: f64,
    /// Mass of markers seeded through prescribed faces so far.
    pub inflow_mass: f64,
    /// Mass of markers removed through outflow or prescribed faces so far.
    pub outflow_mass: f64,
}

/// Accumulated wall time per phase of the step (s).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PhaseTimes {
    /// Marker sort by cell.
    pub sort: f64,
    /// Markers → mesh transfer.
    pub transfer: f64,
    /// Ghost filling, band classification, regions, extension.
    pub boundaries: f64,
    /// Advection + stress divergence residual; for the `ab2` step in 2D and 3D, where one pass
    /// computes each cell's residual and updates it, that whole pass (the update included).
    pub residual: f64,
    /// AB2 + body force + density handling (the `verlet` kicks; `ab2` where it is not fused
    /// into the residual's pass: 1D, meshes of a few cells per axis, skipping off).
    pub update: f64,
    /// Velocity gradient and marker update, crossing, seeding.
    pub markers: f64,
    /// Diagnostics.
    pub diagnostics: f64,
}

impl PhaseTimes {
    /// Total of all phases.
    pub fn total(&self) -> f64 {
        self.sort
            + self.transfer
            + self.boundaries
            + self.residual
            + self.update
            + self.markers
            + self.diagnostics
    }
}

/// Heap bytes of a simulation's own structures (capacities), split by what they scale with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MemoryUse {
    /// Marker state (x, X, F, V0, material, ρ, σ, c, cell).
    pub marker_state: usize,
    /// The marker sort's scratch (permutation and one reorder buffer per field type).
    pub marker_scratch: usize,
    /// Per-cell arrays: padded fields, residual and AB2 history (or the `verlet` half step), status, scratch, the
    /// per-cell marker index and the ghost map.
    pub cells: usize,
    /// Everything else (region cells, removal flags, transfer offsets, diagnostics history).
    pub other: usize,
}

impl MemoryUse {
    /// All of it.
    pub fn total(&self) -> usize {
        self.marker_state + self.marker_scratch + self.cells + self.other
    }
}
