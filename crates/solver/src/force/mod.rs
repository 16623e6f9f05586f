//! Step 2b, the stress force on the mesh: one type per option, each in its own file, and one
//! registry ([`stress_forces!`] below) that names them to scenes.
//!
//! A force is a [`StressForceKind`]: what the transfer must gather for it, an optional pass over
//! the markers before the residual ([`StressForceKind::prepare`], the adjoint's scatter), and the
//! force per volume on one cell ([`StressForceKind::at`]). The residual's loop over cells is
//! generic over the kind, so each force has its own monomorphised loop and no cell asks which
//! force it is; the one `match` over [`StressForce`] is [`StressForce::dispatch`], called once
//! per residual pass.
//!
//! Adding a force: a new file here with a unit type implementing [`StressForceKind`], and one
//! line in the registry (`tests/new_force.rs` in this crate shows that nothing else is needed
//! for a scene to run it).

use serde::{Deserialize, Serialize};

use crate::boundary::{GhostMap, PeriodicGhosts};
use crate::extension::CellStatus;
use crate::flux::PaddedField;
use crate::markers::Markers;
use crate::mesh::{Mesh, Tensor, Vector};
use crate::scene::{Face, MarkerKernel};

pub use adjoint::{AdjointScratch, RegionWalls};

/// What a force's pass over the markers reads ([`StressForceKind::prepare`]).
#[derive(Clone, Copy)]
pub struct MarkerInputs<'a, const D: usize> {
    /// The markers' velocity kernel (the adjoint transposes it).
    pub kernel: MarkerKernel,
    /// The mesh.
    pub mesh: &'a Mesh<D>,
    /// The markers, sorted by cell.
    pub markers: &'a Markers<D>,
    /// Every padded cell's status.
    pub status: &'a [CellStatus],
    /// Whether a padded cell is a ghost.
    pub is_ghost: &'a [bool],
    /// The ghost cells' sources.
    pub ghosts: &'a GhostMap,
    /// The periodic faces' ghosts (the band's extension continues across them).
    pub periodic: &'a PeriodicGhosts,
    /// The domain's faces.
    pub faces: &'a [[Face<D>; 2]; D],
    /// The clamps as walls (`region_boundary: wall`), if any.
    pub walls: Option<RegionWalls<'a, D>>,
}

/// What the force on one cell reads ([`StressForceKind::at`]): the padded mesh fields after the
/// transfer and, for a force with a marker pass, its result.
pub struct CellInputs<'a, const D: usize> {
    /// The mesh.
    pub mesh: &'a Mesh<D>,
    /// Cell stress φ σ̄ (zero unless the force reads it, [`StressForceKind::READS_CELL_STRESS`]).
    pub sigma: &'a [Tensor<D>],
    /// Density.
    pub rho: &'a [f64],
    /// Sound speed bound.
    pub c: &'a [f64],
    /// Status.
    pub status: &'a [CellStatus],
    /// The marker pass's force per cell (N; empty for a force without one).
    pub force: &'a [Vector<D>],
    /// 1 / cell volume.
    pub inv_vc: f64,
}

/// One stress force (step 2b).
pub trait StressForceKind: 'static {
    /// Whether the transfer gathers the cell stress φ σ̄ for it (else σ is left at zero when
    /// unneeded work is skipped).
    const READS_CELL_STRESS: bool;
    /// Whether it has a pass over the markers before the residual ([`Self::prepare`]), whose
    /// result depends only on the markers and the status (so a step may keep it).
    const MARKER_PASS: bool;
    /// Whether it is the transpose of the marker kernels' velocity (`linear`,
    /// `quadratic_bspline`), which then need it; its marker pass forms each marker's kernel
    /// stencil, which the marker update may reuse.
    const TRANSPOSES_KERNELS: bool;
    /// How many cells along each axis [`Self::at`] reads the velocity (0: it does not).
    const VELOCITY_REACH: usize = 0;
    /// Whether it adds the null-mode control of `force/hourglass.rs`, which reads the cells'
    /// sound speed at a free surface.
    const CONTROLS_NULL_MODE: bool = false;

    /// The pass over the markers, into `force` (one value per padded cell).
    fn prepare<const D: usize>(
        _inputs: &MarkerInputs<'_, D>,
        _scratch: &mut AdjointScratch<D>,
        _force: &mut Vec<Vector<D>>,
    ) {
    }

    /// The force per volume on padded cell `p` (N/m³), with the velocity `v`.
    fn at<const D: usize, V: PaddedField<Vector<D>> + ?Sized>(
        cell: &CellInputs<'_, D>,
        p: usize,
        v: &V,
    ) -> Vector<D>;
}

/// Something to run with the force's type ([`StressForce::dispatch`]).
pub trait WithForce {
    /// The result.
    type Output;
    /// Runs with force `F`.
    fn run<F: StressForceKind>(self) -> Self::Output;
}

/// A force's constants, for the decisions outside the step (validation, memory).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ForceTraits {
    /// [`StressForceKind::READS_CELL_STRESS`].
    pub reads_cell_stress: bool,
    /// [`StressForceKind::MARKER_PASS`].
    pub marker_pass: bool,
    /// [`StressForceKind::TRANSPOSES_KERNELS`].
    pub transposes_kernels: bool,
    /// [`StressForceKind::VELOCITY_REACH`].
    pub velocity_reach: usize,
    /// [`StressForceKind::CONTROLS_NULL_MODE`].
    pub controls_null_mode: bool,
}

pub mod adjoint;
pub mod divergence;
pub mod hourglass;

/// The registry: each line a variant of [`StressForce`] (its scene name the variant's in
/// snake case) and the file (module) and type that implement it (the modules are declared
/// above, so that one file may hold more than one force and cargo-mutants sees them).
macro_rules! stress_forces {
    ($( $(#[$meta:meta])* $variant:ident => $module:ident :: $ty:ident ),+ $(,)?) => {
        /// How the mesh force of the stress is formed (option `stress_force`).
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum StressForce {
            $( $(#[$meta])* $variant, )+
        }

        impl StressForce {
            /// Every force, in the registry's order.
            pub const ALL: &'static [StressForce] = &[$( StressForce::$variant ),+];

            /// Runs `job` with this force's type: the one place the option is matched.
            #[inline]
            pub fn dispatch<W: WithForce>(self, job: W) -> W::Output {
                match self {
                    $( StressForce::$variant => job.run::<$module::$ty>(), )+
                }
            }

            /// The force's constants.
            pub fn traits(self) -> ForceTraits {
                match self {
                    $( StressForce::$variant => ForceTraits {
                        reads_cell_stress: <$module::$ty as StressForceKind>::READS_CELL_STRESS,
                        marker_pass: <$module::$ty as StressForceKind>::MARKER_PASS,
                        transposes_kernels: <$module::$ty as StressForceKind>::TRANSPOSES_KERNELS,
                        velocity_reach: <$module::$ty as StressForceKind>::VELOCITY_REACH,
                        controls_null_mode: <$module::$ty as StressForceKind>::CONTROLS_NULL_MODE,
                    }, )+
                }
            }
        }
    };
}

stress_forces! {
    /// Central divergence of the transferred cell stress (the paper's, §3(1)).
    #[default]
    Divergence => divergence::Divergence,
    /// The exact adjoint of the markers' velocity gradient: `f_c = −∂/∂v_c Σ_p V_p σ_p : L_p`
    /// (our addition; conserves the semi-discrete energy, see `force/adjoint/mod.rs`).
    Adjoint => adjoint::Adjoint,
    /// The paper's divergence with a control of its odd–even null mode (ours, see
    /// `force/hourglass.rs`).
    DivergenceHourglass => hourglass::DivergenceHourglass,
    /// The adjoint force with the same control (ours, see `force/hourglass.rs`).
    AdjointHourglass => hourglass::AdjointHourglass,
}
