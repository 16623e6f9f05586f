//! Typed runtime failures (docs/design.md §7): what happened, where (cell or marker, position) and
//! when (step, time).

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// A mesh field became NaN or infinite.
    #[error(
        "step {step}, t = {time:.6e} s: non-finite {field} in cell {cell:?} at x = {position:?}"
    )]
    NonFiniteCell {
        /// Step number (1-based: the step that produced the value).
        step: u64,
        /// Simulated time at the start of the step (s).
        time: f64,
        /// Which field.
        field: &'static str,
        /// Interior cell multi-index.
        cell: Vec<usize>,
        /// Cell centre (m).
        position: Vec<f64>,
    },
    /// A marker state became NaN or infinite.
    #[error(
        "step {step}, t = {time:.6e} s: non-finite {field} on marker {marker} at x = {position:?}"
    )]
    NonFiniteMarker {
        /// Step number.
        step: u64,
        /// Time (s).
        time: f64,
        /// Which quantity.
        field: &'static str,
        /// Marker index (in the current ordering).
        marker: usize,
        /// Marker position before the failing update (m).
        position: Vec<f64>,
    },
    /// det F ≤ 0 on a marker: the material was inverted.
    #[error(
        "step {step}, t = {time:.6e} s: J = {j:.6e} <= 0 on marker {marker} at x = {position:?}"
    )]
    NonPositiveJacobian {
        /// Step number.
        step: u64,
        /// Time (s).
        time: f64,
        /// Marker index.
        marker: usize,
        /// Position (m).
        position: Vec<f64>,
        /// The offending det F.
        j: f64,
    },
    /// Saint Venant–Kirchhoff compressed past stretch 1/√3, where it stops being hyperbolic.
    #[error("step {step}, t = {time:.6e} s: Saint Venant-Kirchhoff lost hyperbolicity on marker {marker} at x = {position:?} (smallest eigenvalue of C = {c_min:.4} < 1/3)")]
    LossOfHyperbolicity {
        /// Step number.
        step: u64,
        /// Time (s).
        time: f64,
        /// Marker index.
        marker: usize,
        /// Position (m).
        position: Vec<f64>,
        /// Smallest eigenvalue of C = FᵀF.
        c_min: f64,
    },
    /// A marker crossed a wall face (no_slip, slip, traction_free): the domain is too small or the
    /// run is unstable.
    #[error("step {step}, t = {time:.6e} s: marker {marker} left the domain through wall {face} at x = {position:?}")]
    MarkerLeftDomain {
        /// Step number.
        step: u64,
        /// Time (s).
        time: f64,
        /// Marker index.
        marker: usize,
        /// Position after the update (m).
        position: Vec<f64>,
        /// Face name (`x_min`, ...).
        face: &'static str,
    },
    /// The time step collapsed (non-finite or below 1e-14 of the end time).
    #[error("step {step}, t = {time:.6e} s: time step {dt:.3e} s collapsed (max signal speed {speed:.3e} m/s)")]
    TimeStepCollapsed {
        /// Step number.
        step: u64,
        /// Time (s).
        time: f64,
        /// The step (s).
        dt: f64,
        /// Max |v| + c_p (m/s).
        speed: f64,
    },
    /// The signal speed ran away ([`RUNAWAY_FACTOR`] times its initial value).
    #[error("step {step}, t = {time:.6e} s: speed runaway: max |v| + c = {speed:.3e} m/s is over {factor:.0e} times its initial {initial:.3e} m/s; fastest cell {cell:?} at x = {position:?} (the run is unstable: try a smaller scheme.cfl)")]
    SpeedRunaway {
        /// Step number.
        step: u64,
        /// Time (s).
        time: f64,
        /// Max |v| + c_p now (m/s).
        speed: f64,
        /// At the start (m/s).
        initial: f64,
        /// The factor.
        factor: f64,
        /// The cell with the largest |v|.
        cell: Vec<usize>,
        /// Its centre (m).
        position: Vec<f64>,
    },
    /// An invariant the run watches ([`crate::watchdog`]) passed its stop tolerance: the
    /// numbers are finite but wrong.
    #[error("step {step}, t = {time:.6e} s: {invariant} = {value:.3e}, past the stop tolerance {tolerance:e}{at} (the run is broken: see docs/invariants.md)")]
    InvariantBroken {
        /// Step number.
        step: u64,
        /// Time (s).
        time: f64,
        /// Which invariant, with its definition.
        invariant: &'static str,
        /// Its value.
        value: f64,
        /// The stop tolerance it passed.
        tolerance: f64,
        /// Where the run is worst (`; on marker …` or `; in cell …`), empty where unknown.
        at: String,
    },
    /// A phase run alone (`Simulation::run_phase`, the benchmarks) that no step of this
    /// simulation runs.
    #[error("phase {phase} is not in a step with time_integrator {integrator} (see the schedule in crates/solver/src/simulation/schedule.rs)")]
    PhaseNotInStep {
        /// The phase asked for.
        phase: String,
        /// The scene's time integrator.
        integrator: &'static str,
    },
    /// Another rank of a distributed run failed (every rank stops at the same step).
    #[error("rank {rank} stopped: {message}")]
    Distributed {
        /// The lowest failing rank.
        rank: usize,
        /// Its error.
        message: String,
    },
}

/// A run whose signal speed grows past this factor of its initial value is diverging: material
/// speeds of 10⁴ times the wave speed have no place in a solid (the CFL step would otherwise
/// shrink step after step, and the run look hung).
pub const RUNAWAY_FACTOR: f64 = 1e4;

impl SolverError {
    /// Short kind name for reports (`non_finite`, `non_positive_jacobian`, ...).
    pub fn kind(&self) -> &'static str {
        match self {
            SolverError::NonFiniteCell { .. } | SolverError::NonFiniteMarker { .. } => "non_finite",
            SolverError::NonPositiveJacobian { .. } => "non_positive_jacobian",
            SolverError::LossOfHyperbolicity { .. } => "loss_of_hyperbolicity",
            SolverError::MarkerLeftDomain { .. } => "marker_left_domain",
            SolverError::TimeStepCollapsed { .. } => "time_step_collapsed",
            SolverError::SpeedRunaway { .. } => "speed_runaway",
            SolverError::InvariantBroken { .. } => "invariant_broken",
            SolverError::PhaseNotInStep { .. } => "phase_not_in_step",
            SolverError::Distributed { .. } => "distributed",
        }
    }
}
