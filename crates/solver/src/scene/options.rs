//! The scheme options a scene chooses, each with its documented default (the paper's choice
//! where the paper makes one).

use super::*;

pub use crate::density::DensityHandling;

/// Inverse-distance weight for the marker → mesh transfer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IdwWeight {
    /// Franke's modified Shepard weight `w = ((R − d)₊ / (R d))^p` (default; Franke 1982).
    #[default]
    Franke,
    /// Plain Shepard weight `w = d^(−p)` within radius R.
    Shepard,
}

/// What the transfer fits to the weighted markers around a cell centre.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TransferFit {
    /// A constant: the IDW average `Σ w f / Σ w` (the paper's; default). Exact for constant
    /// fields only, first order where the markers are not symmetric about the centre.
    #[default]
    Constant,
    /// A linear function, by weighted least squares over the same radius R with the smooth
    /// kernel `(1 − (d/R)²)²` (moving least squares; ours): exact for linear fields, second
    /// order. Falls back to the IDW average where the markers do not span the cell's
    /// neighbourhood (a weighted spread below about h/5 along some axis given the others: too
    /// few markers, or all on one line) or the fitted density is not positive.
    Linear,
}

/// Marker → mesh transfer options.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransferOptions {
    /// Weight function.
    pub weight: IdwWeight,
    /// Constant (IDW average, default) or linear (moving least squares) fit.
    pub fit: TransferFit,
    /// Search radius R in units of the cell size h (default 1.5).
    pub radius: f64,
    /// Exponent p (default 2).
    pub exponent: f64,
}

impl Default for TransferOptions {
    fn default() -> Self {
        Self {
            weight: IdwWeight::Franke,
            fit: TransferFit::Constant,
            radius: 1.5,
            exponent: 2.0,
        }
    }
}

/// How the solid volume fraction φ of a cell is measured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VolumeFraction {
    /// `φ_c = min(1, Σ_p V_p N_c(x_p) / V_c)` with the multilinear hat N_c, and φ = 1 where the
    /// whole hat support holds markers (default; see `transfer`).
    #[default]
    Volume,
    /// Marker count in the cell over markers per full cell (noisier; there to show it).
    Count,
}

/// Signal speed `a` in the Rusanov flux.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RusanovSpeed {
    /// `a = max(|v_L·n|, |v_R·n|)` (default).
    #[default]
    Advective,
    /// `a = max(|v_L·n| + c_L, |v_R·n| + c_R)` with the P-wave speed.
    AdvectivePlusSound,
    /// `a = max(|v_L·n|, |v_R·n|) + min(c_L, c_R)` on a face between two full cells (φ = 1),
    /// the advective speed alone on every other face (ours, issue 42).
    AdvectivePlusSoundInside,
}

pub use crate::force::StressForce;

pub use crate::region_boundary::RegionBoundary;

/// Update of the marker deformation gradient from `dF/dt = L F`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FUpdate {
    /// `F ← (I − ΔtL/2)⁻¹ (I + ΔtL/2) F`: keeps det F exact under rigid rotation (default; our
    /// choice, the paper is silent).
    #[default]
    Cayley,
    /// `F ← (I + ΔtL) F`: the literal reading.
    ExplicitEuler,
}

/// Marker position update.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MarkerAdvection {
    /// `x ← x + Δt v^{n+1}(x)` (default).
    #[default]
    Euler,
    /// `x ← x + Δt v^{n+1}(x + Δt/2 v^{n+1}(x))`.
    Midpoint,
}

/// Time integration of the coupled mesh–marker system.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeIntegrator {
    /// The paper's: Adams–Bashforth 2 on the mesh residual (variable-step coefficients, Euler on
    /// the first step), Euler on the body force, then the markers move with `v^{n+1}` (default).
    #[default]
    Ab2,
    /// Ours, second order for the coupled system: velocity Verlet (kick–drift–kick) for the
    /// stress force and the body force, Heun for advection. Half kick with the residual at
    /// `t^n`, markers drift over Δt with the half-step velocity taken at the midpoint of their
    /// path (x and L = ∇v; Cayley or Euler for F as chosen), transfer, then the second half kick
    /// with the stress of the moved markers and the advection of the Euler-predicted velocity.
    /// One transfer per step as with AB2 (the end-of-step transfer serves the next step), two
    /// residuals, no history.
    Verlet,
}

pub use crate::flux::Reconstruction;

/// How the markers read the mesh velocity: the velocity that moves them and the gradient `L`
/// that updates their F.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MarkerKernel {
    /// Multilinear interpolation of the velocity, and of its central differences at cell
    /// centres (one-sided at a free surface, extended into the band) for L (default; our choice,
    /// the paper is silent on L). The velocity's odd-even mode has zero central difference: it
    /// moves markers without straining them.
    #[default]
    CellCentral,
    /// Multilinear interpolation of the velocity and L its exact gradient (MPM's `Σ v_i ∇N_i`
    /// with linear hats on the cell centres): two markers change their separation as their F
    /// says, but L jumps where a marker crosses a cell centre (MPM's cell-crossing error).
    Linear,
    /// Quadratic B-splines centred on the cells for the velocity and L their exact gradient
    /// (as B-spline MPM): consistent like `linear`, with a gradient continuous in x, so a
    /// marker crossing a cell centre sees no jump.
    ///
    /// Both kernels read the band next to the solid extrapolated linearly from the two solid
    /// cells behind it (`extension::extrapolate_band`), not the constant extension the momentum
    /// update uses: with the constant one, a marker near a free surface saw no normal gradient,
    /// and a bending beam a spurious shear at its outer fibres.
    QuadraticBspline,
}

/// Scheme options, resolved: what the solver runs with (a scene writes a [`SchemeSpec`], a
/// preset and single options over it). Each enum's `Default` is the paper's choice where the
/// paper makes one and ours, documented, where it is silent; [`SchemeOptions::paper`] is all of
/// them, and `SchemeOptions::default()` the `recommended` preset a scene gets when it names none.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SchemeOptions {
    /// Density handling.
    pub density: DensityHandling,
    /// Marker → mesh transfer.
    pub transfer: TransferOptions,
    /// Volume fraction measure.
    pub volume_fraction: VolumeFraction,
    /// Rusanov signal speed.
    pub rusanov_speed: RusanovSpeed,
    /// Mesh force of the stress (default `divergence`).
    pub stress_force: StressForce,
    /// How fixed-velocity regions meet the body (default `cells`).
    pub region_boundary: RegionBoundary,
    /// How the markers read the mesh velocity (default `cell_central`); `linear` and
    /// `quadratic_bspline` need `stress_force: adjoint` (our addition).
    pub marker_kernel: MarkerKernel,
    /// F update.
    pub f_update: FUpdate,
    /// Marker advection.
    pub advection: MarkerAdvection,
    /// Time integrator (default `ab2`, the paper's).
    pub time_integrator: TimeIntegrator,
    /// Face reconstruction in the Rusanov flux (default `constant`, the paper's).
    pub reconstruction: Reconstruction,
    /// Courant number C in `Δt = C h / max(|v| + c_p)` (default 0.3).
    pub cfl: f64,
    /// Fixed time step (s); the CFL step is never larger than it.
    pub dt: Option<f64>,
    /// Cells with `φ` below this are void: zero stress, velocity extended from the solid
    /// (default 0.1; our choice: a face-aligned free surface with 2 markers per cell gives
    /// φ = 0.125 in the first outside cell, which stays solid, so the surface is two cells wide).
    pub void_fraction: f64,
    /// Mass-proportional damping rate γ (1/s, default 0: none): after each step the velocity
    /// of every solid cell is multiplied by `exp(−γ Δt)`, the exact solution of `dv/dt = −γ v`
    /// (an operator split). It leaves the static equilibrium unchanged, so a damped run under a
    /// steady load settles to the scheme's static state (dynamic relaxation): the harness uses it
    /// to measure a static deflection directly. Not part of the paper's scheme.
    pub damping: f64,
}

impl SchemeOptions {
    /// The seed paper's scheme: every option at the paper's choice, and at our documented
    /// choice where the paper is silent (the `paper` preset, [`Preset::Paper`]).
    pub const fn paper() -> Self {
        Self {
            density: DensityHandling::Compressible,
            transfer: TransferOptions {
                weight: IdwWeight::Franke,
                fit: TransferFit::Constant,
                radius: 1.5,
                exponent: 2.0,
            },
            volume_fraction: VolumeFraction::Volume,
            rusanov_speed: RusanovSpeed::Advective,
            stress_force: StressForce::Divergence,
            region_boundary: RegionBoundary::Cells,
            marker_kernel: MarkerKernel::CellCentral,
            f_update: FUpdate::Cayley,
            advection: MarkerAdvection::Euler,
            time_integrator: TimeIntegrator::Ab2,
            reconstruction: Reconstruction::Constant,
            cfl: 0.3,
            dt: None,
            void_fraction: 0.1,
            damping: 0.0,
        }
    }
}

impl Default for SchemeOptions {
    /// What a scene that names nothing gets: the `recommended` preset ([`Preset::default`]).
    fn default() -> Self {
        Preset::default().options()
    }
}
