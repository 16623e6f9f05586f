//! Scenes (DESIGN.md §4): the raw JSON form ([`Scene`], serde with `deny_unknown_fields`)
//! and the checked form ([`ValidScene`]) the solver runs on. The solver never sees raw input.
//!
//! Names in a scene that refer to exact solutions (a `prescribed` face, a body-force field,
//! initial fields) are resolved by a [`Resolver`] supplied by the caller (mpfv-verify, or a
//! [`FieldMap`] of closures in the Rust API): mpfv-solver itself knows no solutions.

use std::collections::BTreeMap;
use std::sync::Arc;

use nalgebra::{Matrix3, SVector};
use serde::{Deserialize, Serialize};

use crate::material::{Material, MaterialModel};

/// A scene as written in JSON. The fields are documented in `verification/README.md`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Spatial dimension: 1 (uniaxial strain), 2 (plane strain) or 3.
    pub dimension: usize,
    /// The fixed Cartesian mesh.
    pub domain: Domain,
    /// Boundary condition per domain face.
    pub boundaries: Boundaries,
    /// Solid bodies, in their reference configuration.
    pub bodies: Vec<Body>,
    /// Fixed or prescribed-velocity regions inside the domain (a clamp).
    #[serde(default)]
    pub regions: Vec<Region>,
    /// Markers per cell per axis (default 2).
    #[serde(default = "default_markers_per_cell")]
    pub markers_per_cell: usize,
    /// Random (seeded) displacement of each marker from its lattice site, for robustness studies.
    #[serde(default)]
    pub marker_jitter: Option<MarkerJitter>,
    /// Initial placement, deformation and velocity from a named field (overrides body velocities).
    #[serde(default)]
    pub initial: Option<NamedField>,
    /// Body force per unit mass (m/s²).
    #[serde(default)]
    pub body_force: Option<BodyForceSpec>,
    /// Scheme options (DESIGN.md §3); every field has the paper's default.
    #[serde(default)]
    pub scheme: SchemeOptions,
    /// End time (s).
    pub end_time: f64,
    /// Output control.
    #[serde(default)]
    pub output: OutputSpec,
}

fn default_markers_per_cell() -> usize {
    2
}

/// Marker lattice jitter: each reference position moves by `fraction × spacing × u` per axis,
/// u uniform in [−1, 1) from a hash of (seed, cell, marker, axis), so the lattice is the same
/// for any thread count and run. The marker volume stays the lattice's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerJitter {
    /// Largest offset as a fraction of the marker spacing, in [0, 0.5) (markers stay in their
    /// sub-cell).
    pub fraction: f64,
    /// Seed.
    #[serde(default)]
    pub seed: u64,
}

/// Domain box `[min, max]` (m) and cells per axis.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner (m), one entry per dimension.
    pub min: Vec<f64>,
    /// Upper corner (m), one entry per dimension.
    pub max: Vec<f64>,
    /// Cells per axis, one entry per dimension.
    pub cells: Vec<usize>,
}

/// Boundary per domain face; faces beyond the scene's dimension must be absent.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Boundaries {
    /// Face x = min.
    pub x_min: Option<BoundarySpec>,
    /// Face x = max.
    pub x_max: Option<BoundarySpec>,
    /// Face y = min.
    pub y_min: Option<BoundarySpec>,
    /// Face y = max.
    pub y_max: Option<BoundarySpec>,
    /// Face z = min.
    pub z_min: Option<BoundarySpec>,
    /// Face z = max.
    pub z_max: Option<BoundarySpec>,
}

/// Names of the faces, `[axis][side]`.
pub const FACE_NAMES: [[&str; 2]; 3] = [["x_min", "x_max"], ["y_min", "y_max"], ["z_min", "z_max"]];

impl Boundaries {
    fn face(&self, axis: usize, side: usize) -> &Option<BoundarySpec> {
        match (axis, side) {
            (0, 0) => &self.x_min,
            (0, _) => &self.x_max,
            (1, 0) => &self.y_min,
            (1, _) => &self.y_max,
            (2, 0) => &self.z_min,
            _ => &self.z_max,
        }
    }
}

/// A domain-face boundary condition.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum BoundarySpec {
    /// Opposite faces are identified (both faces of the axis must say so).
    Periodic,
    /// Rigid wall, zero velocity.
    NoSlip,
    /// Rigid wall, zero normal velocity, zero shear traction.
    Slip,
    /// Zero-gradient; markers that leave are removed and counted.
    Outflow,
    /// Zero traction `σ·n = 0`.
    TractionFree,
    /// Values (ρ, v, F, σ) from an exact solution; markers that enter are seeded with the exact state.
    Prescribed(NamedField),
}

/// A reference to a field that the caller's [`Resolver`] knows by name.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NamedField {
    /// Name of the solution or field (for example `uniaxial_compression`).
    pub name: String,
    /// Parameters, interpreted by the resolver.
    #[serde(default)]
    pub params: serde_json::Value,
}

/// A solid body in its reference configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    /// Geometry.
    pub shape: Shape,
    /// Material.
    pub material: MaterialSpec,
    /// Uniform initial velocity (m/s), default zero.
    #[serde(default)]
    pub velocity: Option<Vec<f64>>,
}

/// A geometric shape.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// Axis-aligned box `[min, max]` (m).
    Box {
        /// Lower corner.
        min: Vec<f64>,
        /// Upper corner.
        max: Vec<f64>,
    },
    /// Ball of a centre and radius (m).
    Ball {
        /// Centre.
        centre: Vec<f64>,
        /// Radius (m).
        radius: f64,
    },
}

/// Material parameters as written.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Model, default `neo_hookean`.
    #[serde(default)]
    pub model: MaterialModel,
    /// Young's modulus (Pa).
    #[serde(rename = "E")]
    pub youngs_modulus: f64,
    /// Poisson's ratio.
    pub nu: f64,
    /// Reference density (kg/m³).
    pub rho0: f64,
}

/// A region whose cells and markers have a fixed velocity (zero for a clamp).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Geometry (in the fixed Eulerian frame).
    pub shape: Shape,
    /// Velocity (m/s), default zero.
    #[serde(default)]
    pub velocity: Option<Vec<f64>>,
}

/// Body force per unit mass.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum BodyForceSpec {
    /// Uniform acceleration (m/s²), for example `[0, -9.81]`.
    Gravity(Vec<f64>),
    /// A named field b(x, t), for example a manufactured source.
    Field(NamedField),
}

/// Density handling (DESIGN.md §3 step 4): the study the harness exists for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DensityHandling {
    /// The paper's proposal: conservative mass and momentum on the mesh; the mesh density only
    /// recovers `v = (ρv)/ρ`; the next density comes from the markers (`ρ = ρ0/J`).
    #[default]
    Compressible,
    /// The earlier paper (ref. [5]), first reading: the conservative momentum update with the
    /// density change within a step neglected, `v^{n+1} = (ρv)^{n+1} / ρ^n`. Where the density
    /// changes this keeps an O(1) term `v ∂ρ/∂t / ρ` in the acceleration (it does not converge on
    /// a compression).
    Nonconservative,
    /// The earlier paper (ref. [5]), second reading: the velocity form
    /// `ρ^n (v^{n+1} − v^n)/Δt = −ρ(v·∇)v + ∇·σ + ρb`, with the convective term from the same
    /// Rusanov fluxes, `ρ(v·∇)v = ∇·(ρv⊗v) − v ∇·(ρv)`: the momentum residual less `v` times the
    /// mass residual, divided by ρ^n. No mesh mass equation; ρ^n from the markers.
    VelocityForm,
    /// Density held at ρ0 everywhere (mesh and markers); stress still from F.
    Incompressible,
    /// Pure Eulerian baseline: density advected on the mesh and never reset from markers.
    MeshDensity,
}

impl DensityHandling {
    /// All five, in report order.
    pub const ALL: [DensityHandling; 5] = [
        DensityHandling::Compressible,
        DensityHandling::Nonconservative,
        DensityHandling::VelocityForm,
        DensityHandling::Incompressible,
        DensityHandling::MeshDensity,
    ];

    /// Whether the mesh solves mass and momentum conservatively and recovers `v = (ρv)/ρ*`
    /// (`compressible`, `mesh_density`), rather than the velocity form with ρ^n.
    pub fn is_conservative(self) -> bool {
        matches!(
            self,
            DensityHandling::Compressible | DensityHandling::MeshDensity
        )
    }

    /// The snake_case name used in scenes and reports.
    pub fn name(self) -> &'static str {
        match self {
            DensityHandling::Compressible => "compressible",
            DensityHandling::Nonconservative => "nonconservative",
            DensityHandling::VelocityForm => "velocity_form",
            DensityHandling::Incompressible => "incompressible",
            DensityHandling::MeshDensity => "mesh_density",
        }
    }
}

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
}

/// How the mesh force of the stress is formed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StressForce {
    /// Central divergence of the transferred cell stress (the paper's; default).
    #[default]
    Divergence,
    /// The exact adjoint of the markers' velocity gradient: `f_c = −∂/∂v_c Σ_p V_p σ_p : L_p`
    /// (our addition; conserves the semi-discrete energy, see `stress_force`).
    Adjoint,
}

/// How a fixed-velocity region (a clamp) meets the body's free cells.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RegionBoundary {
    /// Every cell whose centre lies in the region takes its velocity; the markers inside keep
    /// the region's velocity but strain with the interpolated mesh gradient, so the clamp acts
    /// about a cell inside the region (default; the paper is silent on clamps).
    #[default]
    Cells,
    /// The region's surface is a no-slip wall between cells: the region cells within two
    /// layers of a free solid cell take its image across the region's face (velocity
    /// `2 v_r − v`, stress even, as a `no_slip` domain face does), and the markers inside move
    /// rigidly with the region (`L = 0`), so the clamp acts at the region's face (our addition).
    Wall,
}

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

/// Reconstruction of the face states in the Rusanov flux.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reconstruction {
    /// Piecewise constant: the cell values (the paper's; default).
    #[default]
    Constant,
    /// Piecewise linear (MUSCL) in ρ and each velocity component, slopes limited by Van Leer's
    /// harmonic limiter (second order where smooth, no new extrema).
    VanLeer,
    /// Piecewise linear with the unlimited central slope (Fromm's scheme: second order, may
    /// overshoot at jumps).
    Unlimited,
}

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

/// Scheme options (DESIGN.md §3). Defaults are the paper's choices where it makes one and ours,
/// documented, where it is silent.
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

impl Default for SchemeOptions {
    fn default() -> Self {
        Self {
            density: DensityHandling::default(),
            transfer: TransferOptions::default(),
            volume_fraction: VolumeFraction::default(),
            rusanov_speed: RusanovSpeed::default(),
            stress_force: StressForce::default(),
            region_boundary: RegionBoundary::default(),
            marker_kernel: MarkerKernel::default(),
            f_update: FUpdate::default(),
            advection: MarkerAdvection::default(),
            time_integrator: TimeIntegrator::default(),
            reconstruction: Reconstruction::default(),
            cfl: 0.3,
            dt: None,
            void_fraction: 0.1,
            damping: 0.0,
        }
    }
}

/// Output control.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Simulated time between diagnostics outputs (s); default end_time / 10.
    pub interval: Option<f64>,
    /// Folder for a VTK time series at every output interval (relative to the working
    /// directory). The solver only validates it; `cargo xtask run` writes the files.
    pub vtk: Option<String>,
}

/// A scene that failed to parse or validate: the JSON path and what is wrong / allowed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct SceneError {
    /// JSON path of the offending value (`bodies[0].material.nu`), or `(file)`.
    pub path: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl SceneError {
    /// An error at `path`.
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            message: message.into(),
        }
    }
}

impl Scene {
    /// Parses a scene from JSON text; errors name the JSON path (via serde_path_to_error).
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        if text.trim().is_empty() {
            return Err(SceneError::new(
                "(file)",
                "empty input; a scene is a JSON object",
            ));
        }
        if !text.trim_start().starts_with('{') {
            return Err(SceneError::new(
                "(file)",
                "a scene is a JSON object `{ ... }`; this text does not start with `{`",
            ));
        }
        let de = &mut serde_json::Deserializer::from_str(text);
        let scene = serde_path_to_error::deserialize(&mut *de).map_err(|e| {
            let path = match e.path().to_string().as_str() {
                "." => "(root)".to_string(),
                "?" => "(file)".to_string(),
                p => p.trim_end_matches(".?").to_string(),
            };
            let inner = e.into_inner();
            SceneError::new(path, json_message(text, &inner))
        })?;
        de.end()
            .map_err(|e| SceneError::new("(file)", trailing_message(&e)))?;
        Ok(scene)
    }
}

/// Largest ratio of the longest to the shortest cell edge.
pub const MAX_CELL_ASPECT: f64 = 16.0;

/// What follows a complete JSON object, as an error: a file holds one scene (or case) and
/// nothing after it, not even a second object.
pub fn trailing_message(e: &serde_json::Error) -> String {
    format!(
        "text after the JSON object at line {} column {}; a file holds exactly one object (remove what follows the closing `}}`)",
        e.line(),
        e.column()
    )
}

/// serde_json's message, with the one case it words badly made plain: JSON has no NaN or
/// infinity, so `NaN`, `Infinity` and `-Infinity` are "expected value" errors.
pub fn json_message(text: &str, e: &serde_json::Error) -> String {
    let msg = e.to_string();
    let at = format!("at line {} column {}", e.line(), e.column());
    if msg.starts_with("number out of range") {
        return format!("a number out of the range of a 64-bit float (|x| < 1.8e308); write a finite number {at}");
    }
    if let Some(rest) = msg.strip_prefix("invalid value: integer `") {
        if let Some((value, expected)) = rest.split_once("`, expected ") {
            if value.starts_with('-') && expected.starts_with('u') {
                return format!(
                    "{value} is negative; expected a whole number ≥ 0 ({}) {at}",
                    expected.split(' ').next().unwrap_or(expected)
                );
            }
        }
    }
    if msg.starts_with("invalid type: string") && msg.contains("expected f64") {
        return format!("{}; a number is written without quotes, and JSON has no NaN or infinity: write a finite number", msg);
    }
    if e.is_syntax() && msg.starts_with("expected value") {
        let line = text.lines().nth(e.line().saturating_sub(1)).unwrap_or("");
        let at = line.get(e.column().saturating_sub(1)..).unwrap_or("");
        for bad in ["NaN", "Infinity", "-Infinity", "inf", "nan"] {
            if at.trim_start().starts_with(bad) {
                return format!(
                    "`{bad}` is not a JSON number (JSON has no NaN or infinity; write a finite number) at line {} column {}",
                    e.line(),
                    e.column()
                );
            }
        }
    }
    msg
}

/// Exact state handed to the solver by a `prescribed` face: velocity and deformation gradient
/// at (x, t). Density `ρ0/J` and stress `σ(F)` follow from the face's material.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(non_snake_case)]
pub struct ExactState<const D: usize> {
    /// Velocity (m/s).
    pub v: SVector<f64, D>,
    /// Embedded 3×3 deformation gradient.
    pub F: Matrix3<f64>,
}

/// A vector field `f(x, t)`.
pub type VectorFn<const D: usize> =
    Arc<dyn Fn(&SVector<f64, D>, f64) -> SVector<f64, D> + Send + Sync>;
/// An exact state `s(x, t)` for prescribed faces.
pub type StateFn<const D: usize> =
    Arc<dyn Fn(&SVector<f64, D>, f64) -> ExactState<D> + Send + Sync>;

/// Initial fields from a named solution: placement and deformation of the material point X, and
/// the Eulerian velocity at a point x, both at t = 0.
pub trait InitialCondition<const D: usize>: Send + Sync {
    /// Current position x and embedded deformation gradient F of the material point X.
    fn placement(&self, reference: &SVector<f64, D>) -> (SVector<f64, D>, Matrix3<f64>);
    /// Velocity at the spatial point x.
    fn velocity(&self, x: &SVector<f64, D>) -> SVector<f64, D>;
}

/// Resolves named fields into plain functions. Errors are messages; the caller adds the path.
pub trait Resolver<const D: usize> {
    /// A body force per unit mass b(x, t).
    fn body_force(&self, field: &NamedField, scene: &Scene) -> Result<VectorFn<D>, String>;
    /// An exact state for a prescribed face.
    fn exact_state(&self, field: &NamedField, scene: &Scene) -> Result<StateFn<D>, String>;
    /// Initial fields.
    fn initial_condition(
        &self,
        field: &NamedField,
        scene: &Scene,
    ) -> Result<Arc<dyn InitialCondition<D>>, String>;
}

/// A [`Resolver`] of closures registered by name: the Rust API's way to supply fields.
pub struct FieldMap<const D: usize> {
    /// Body forces by name.
    pub body_forces: BTreeMap<String, VectorFn<D>>,
    /// Exact states by name.
    pub exact_states: BTreeMap<String, StateFn<D>>,
    /// Initial conditions by name.
    pub initial_conditions: BTreeMap<String, Arc<dyn InitialCondition<D>>>,
}

impl<const D: usize> Default for FieldMap<D> {
    fn default() -> Self {
        Self {
            body_forces: BTreeMap::new(),
            exact_states: BTreeMap::new(),
            initial_conditions: BTreeMap::new(),
        }
    }
}

fn unknown<T>(kind: &str, name: &str, known: impl Iterator<Item = String>) -> Result<T, String> {
    let known: Vec<String> = known.collect();
    Err(format!(
        "unknown {kind} '{name}'; known: [{}]",
        if known.is_empty() {
            "none".to_string()
        } else {
            known.join(", ")
        }
    ))
}

impl<const D: usize> Resolver<D> for FieldMap<D> {
    fn body_force(&self, field: &NamedField, _: &Scene) -> Result<VectorFn<D>, String> {
        match self.body_forces.get(&field.name) {
            Some(f) => Ok(f.clone()),
            None => unknown(
                "body-force field",
                &field.name,
                self.body_forces.keys().cloned(),
            ),
        }
    }
    fn exact_state(&self, field: &NamedField, _: &Scene) -> Result<StateFn<D>, String> {
        match self.exact_states.get(&field.name) {
            Some(f) => Ok(f.clone()),
            None => unknown(
                "exact solution",
                &field.name,
                self.exact_states.keys().cloned(),
            ),
        }
    }
    fn initial_condition(
        &self,
        field: &NamedField,
        _: &Scene,
    ) -> Result<Arc<dyn InitialCondition<D>>, String> {
        match self.initial_conditions.get(&field.name) {
            Some(f) => Ok(f.clone()),
            None => unknown(
                "initial condition",
                &field.name,
                self.initial_conditions.keys().cloned(),
            ),
        }
    }
}

/// A checked domain-face condition.
#[derive(Clone)]
pub enum Face<const D: usize> {
    /// Periodic.
    Periodic,
    /// No-slip wall.
    NoSlip,
    /// Slip wall.
    Slip,
    /// Zero-gradient outflow.
    Outflow,
    /// Zero traction.
    TractionFree,
    /// Exact values.
    Prescribed(StateFn<D>),
}

impl<const D: usize> Face<D> {
    /// True for faces markers may not cross (the run stops if one does).
    pub fn is_wall(&self) -> bool {
        matches!(self, Face::NoSlip | Face::Slip | Face::TractionFree)
    }
}

/// A checked shape in D dimensions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ValidShape<const D: usize> {
    /// Axis-aligned box.
    Box {
        /// Lower corner.
        min: SVector<f64, D>,
        /// Upper corner.
        max: SVector<f64, D>,
    },
    /// Ball.
    Ball {
        /// Centre.
        centre: SVector<f64, D>,
        /// Radius.
        radius: f64,
    },
}

impl<const D: usize> ValidShape<D> {
    /// Whether x lies inside (boundary included for boxes: half-open on the upper side).
    #[inline]
    pub fn contains(&self, x: &SVector<f64, D>) -> bool {
        match self {
            ValidShape::Box { min, max } => (0..D).all(|d| x[d] >= min[d] && x[d] < max[d]),
            ValidShape::Ball { centre, radius } => (x - centre).norm_squared() < radius * radius,
        }
    }

    /// The axis-aligned bounding box (min, max).
    pub fn bounds(&self) -> (SVector<f64, D>, SVector<f64, D>) {
        match self {
            ValidShape::Box { min, max } => (*min, *max),
            ValidShape::Ball { centre, radius } => {
                (centre.add_scalar(-radius), centre.add_scalar(*radius))
            }
        }
    }
}

/// A checked body.
#[derive(Clone, Debug)]
pub struct ValidBody<const D: usize> {
    /// Geometry in the reference configuration.
    pub shape: ValidShape<D>,
    /// Material.
    pub material: Material,
    /// Uniform initial velocity.
    pub velocity: SVector<f64, D>,
}

/// A checked fixed-velocity region.
#[derive(Clone, Debug)]
pub struct ValidRegion<const D: usize> {
    /// Geometry.
    pub shape: ValidShape<D>,
    /// Velocity imposed on cells and markers inside.
    pub velocity: SVector<f64, D>,
}

/// Checked body force.
#[derive(Clone, Default)]
pub enum BodyForce<const D: usize> {
    /// No body force: the pass is skipped.
    #[default]
    None,
    /// Uniform acceleration.
    Uniform(SVector<f64, D>),
    /// A field b(x, t).
    Field(VectorFn<D>),
}

/// A validated scene for dimension D: everything the solver needs, checked.
#[derive(Clone)]
pub struct ValidScene<const D: usize> {
    /// Domain lower corner (m).
    pub domain_min: SVector<f64, D>,
    /// Domain upper corner (m).
    pub domain_max: SVector<f64, D>,
    /// Cells per axis.
    pub cells: [usize; D],
    /// Face conditions `[axis][side]`.
    pub faces: [[Face<D>; 2]; D],
    /// Bodies.
    pub bodies: Vec<ValidBody<D>>,
    /// Fixed-velocity regions.
    pub regions: Vec<ValidRegion<D>>,
    /// Markers per cell per axis.
    pub markers_per_cell: usize,
    /// Marker lattice jitter.
    pub marker_jitter: Option<MarkerJitter>,
    /// Initial fields from a solution, if any.
    pub initial: Option<Arc<dyn InitialCondition<D>>>,
    /// Body force.
    pub body_force: BodyForce<D>,
    /// Scheme options.
    pub scheme: SchemeOptions,
    /// End time (s).
    pub end_time: f64,
    /// Output interval (s).
    pub output_interval: f64,
}

impl<const D: usize> ValidScene<D> {
    /// Cell size per axis (m).
    pub fn cell_size(&self) -> SVector<f64, D> {
        let mut h = self.domain_max - self.domain_min;
        for d in 0..D {
            h[d] /= self.cells[d] as f64;
        }
        h
    }
}

fn vector<const D: usize>(path: &str, v: &[f64]) -> Result<SVector<f64, D>, SceneError> {
    if v.len() != D {
        return Err(SceneError::new(
            path,
            format!("has {} entries; the scene's dimension is {D}", v.len()),
        ));
    }
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(SceneError::new(
                format!("{path}[{i}]"),
                format!("{x} is not a finite number"),
            ));
        }
    }
    Ok(SVector::from_iterator(v.iter().copied()))
}

fn shape<const D: usize>(path: &str, s: &Shape) -> Result<ValidShape<D>, SceneError> {
    match s {
        Shape::Box { min, max } => {
            let lo = vector::<D>(&format!("{path}.box.min"), min)?;
            let hi = vector::<D>(&format!("{path}.box.max"), max)?;
            for d in 0..D {
                if hi[d] <= lo[d] {
                    return Err(SceneError::new(
                        format!("{path}.box.max[{d}]"),
                        format!("{} must be greater than min[{d}] = {}", hi[d], lo[d]),
                    ));
                }
            }
            Ok(ValidShape::Box { min: lo, max: hi })
        }
        Shape::Ball { centre, radius } => {
            let c = vector::<D>(&format!("{path}.ball.centre"), centre)?;
            if !(radius.is_finite() && *radius > 0.0) {
                return Err(SceneError::new(
                    format!("{path}.ball.radius"),
                    format!("{radius} is not in (0, inf)"),
                ));
            }
            Ok(ValidShape::Ball {
                centre: c,
                radius: *radius,
            })
        }
    }
}

impl Scene {
    /// Checks the scene for dimension D and resolves named fields. `D` must equal `dimension`.
    pub fn validate<const D: usize>(
        &self,
        resolver: &dyn Resolver<D>,
    ) -> Result<ValidScene<D>, SceneError> {
        if self.dimension != D {
            return Err(SceneError::new(
                "dimension",
                format!(
                    "{} does not match the requested dimension {D}",
                    self.dimension
                ),
            ));
        }
        let domain_min = vector::<D>("domain.min", &self.domain.min)?;
        let domain_max = vector::<D>("domain.max", &self.domain.max)?;
        if self.domain.cells.len() != D {
            return Err(SceneError::new(
                "domain.cells",
                format!(
                    "has {} entries; the scene's dimension is {D}",
                    self.domain.cells.len()
                ),
            ));
        }
        let mut cells = [0usize; D];
        for d in 0..D {
            let n = self.domain.cells[d];
            if !(1..=1 << 16).contains(&n) {
                return Err(SceneError::new(
                    format!("domain.cells[{d}]"),
                    format!("{n} is not in [1, 65536]"),
                ));
            }
            cells[d] = n;
            if domain_max[d] <= domain_min[d] {
                return Err(SceneError::new(
                    format!("domain.max[{d}]"),
                    format!(
                        "{} must be greater than domain.min[{d}] = {}",
                        domain_max[d], domain_min[d]
                    ),
                ));
            }
        }
        if cells.iter().product::<usize>() > 1 << 28 {
            return Err(SceneError::new(
                "domain.cells",
                "more than 2^28 cells in total",
            ));
        }
        // The transfer reaches R·h_max along every axis: a thin, long cell would make it sweep
        // (R h_max / h_min)^D neighbours per cell.
        let h: [f64; D] =
            std::array::from_fn(|d| (domain_max[d] - domain_min[d]) / cells[d] as f64);
        let (h_lo, h_hi) = h
            .iter()
            .fold((f64::MAX, 0.0f64), |a, &x| (a.0.min(x), a.1.max(x)));
        if !(h_hi.is_finite() && h_hi / h_lo <= MAX_CELL_ASPECT) {
            return Err(SceneError::new(
                "domain",
                format!(
                    "cell sizes {h:?} have an aspect ratio of {:.3e}; at most {MAX_CELL_ASPECT} is allowed (the marker transfer reaches R·h_max along every axis)",
                    h_hi / h_lo
                ),
            ));
        }

        for (axis, names) in FACE_NAMES.iter().enumerate().skip(D) {
            for (side, name) in names.iter().enumerate() {
                if self.boundaries.face(axis, side).is_some() {
                    return Err(SceneError::new(
                        format!("boundaries.{name}"),
                        format!("a {D}D scene has no face {name}"),
                    ));
                }
            }
        }
        let faces: [[Face<D>; 2]; D] = {
            let mut out: Vec<[Face<D>; 2]> = Vec::with_capacity(D);
            for (axis, names) in FACE_NAMES.iter().enumerate().take(D) {
                let mut pair: Vec<Face<D>> = Vec::with_capacity(2);
                for (side, name) in names.iter().enumerate() {
                    let path = format!("boundaries.{name}");
                    let spec = self.boundaries.face(axis, side).as_ref().ok_or_else(|| {
                        SceneError::new(
                            &path,
                            "missing; one of periodic, no_slip, slip, outflow, traction_free, {\"prescribed\": {...}}",
                        )
                    })?;
                    pair.push(match spec {
                        BoundarySpec::Periodic => Face::Periodic,
                        BoundarySpec::NoSlip => Face::NoSlip,
                        BoundarySpec::Slip => Face::Slip,
                        BoundarySpec::Outflow => Face::Outflow,
                        BoundarySpec::TractionFree => Face::TractionFree,
                        BoundarySpec::Prescribed(f) => {
                            Face::Prescribed(resolver.exact_state(f, self).map_err(|m| {
                                SceneError::new(format!("{path}.prescribed.name"), m)
                            })?)
                        }
                    });
                }
                let periodic: Vec<bool> =
                    pair.iter().map(|f| matches!(f, Face::Periodic)).collect();
                if periodic[0] != periodic[1] {
                    return Err(SceneError::new(
                        format!("boundaries.{}", names[if periodic[0] { 1 } else { 0 }]),
                        format!(
                            "must be periodic because boundaries.{} is",
                            names[if periodic[0] { 0 } else { 1 }]
                        ),
                    ));
                }
                let b = pair.pop().unwrap();
                let a = pair.pop().unwrap();
                out.push([a, b]);
            }
            match out.try_into() {
                Ok(f) => f,
                Err(_) => unreachable!("exactly D face pairs were built"),
            }
        };

        if self.bodies.is_empty() {
            return Err(SceneError::new(
                "bodies",
                "is empty; a scene needs at least one body",
            ));
        }
        let mut bodies = Vec::with_capacity(self.bodies.len());
        for (i, b) in self.bodies.iter().enumerate() {
            let path = format!("bodies[{i}]");
            let s = shape::<D>(&format!("{path}.shape"), &b.shape)?;
            let (lo, hi) = s.bounds();
            for d in 0..D {
                let tol = 1e-12 * (domain_max[d] - domain_min[d]);
                if lo[d] < domain_min[d] - tol || hi[d] > domain_max[d] + tol {
                    return Err(SceneError::new(
                        format!("{path}.shape"),
                        format!(
                            "extends over [{}, {}] on axis {d}, outside the domain [{}, {}]",
                            lo[d], hi[d], domain_min[d], domain_max[d]
                        ),
                    ));
                }
            }
            let m = &b.material;
            let material = Material::new(m.model, m.youngs_modulus, m.nu, m.rho0).map_err(|e| {
                SceneError::new(
                    format!("{path}.material.{}", e.name),
                    format!("{} is not in {}", e.value, e.allowed),
                )
            })?;
            let velocity = match &b.velocity {
                Some(v) => vector::<D>(&format!("{path}.velocity"), v)?,
                None => SVector::zeros(),
            };
            bodies.push(ValidBody {
                shape: s,
                material,
                velocity,
            });
        }
        let mut regions = Vec::with_capacity(self.regions.len());
        for (i, r) in self.regions.iter().enumerate() {
            let path = format!("regions[{i}]");
            let s = shape::<D>(&format!("{path}.shape"), &r.shape)?;
            let (lo, hi) = s.bounds();
            if let Some(d) = (0..D).find(|&d| hi[d] <= domain_min[d] || lo[d] >= domain_max[d]) {
                return Err(SceneError::new(
                    format!("{path}.shape"),
                    format!(
                        "spans [{}, {}] on axis {d}, entirely outside the domain [{}, {}]: it would fix no cell",
                        lo[d], hi[d], domain_min[d], domain_max[d]
                    ),
                ));
            }
            let velocity = match &r.velocity {
                Some(v) => vector::<D>(&format!("{path}.velocity"), v)?,
                None => SVector::zeros(),
            };
            regions.push(ValidRegion { shape: s, velocity });
        }
        if let Some(j) = &self.marker_jitter {
            if !(j.fraction.is_finite() && (0.0..0.5).contains(&j.fraction)) {
                return Err(SceneError::new(
                    "marker_jitter.fraction",
                    format!("{} is not in [0, 0.5)", j.fraction),
                ));
            }
        }
        if !(1..=8).contains(&self.markers_per_cell) {
            return Err(SceneError::new(
                "markers_per_cell",
                format!("{} is not in [1, 8]", self.markers_per_cell),
            ));
        }
        let initial = match &self.initial {
            Some(f) => Some(
                resolver
                    .initial_condition(f, self)
                    .map_err(|m| SceneError::new("initial.name", m))?,
            ),
            None => None,
        };
        let body_force = match &self.body_force {
            None => BodyForce::None,
            Some(BodyForceSpec::Gravity(g)) => {
                BodyForce::Uniform(vector::<D>("body_force.gravity", g)?)
            }
            Some(BodyForceSpec::Field(f)) => BodyForce::Field(
                resolver
                    .body_force(f, self)
                    .map_err(|m| SceneError::new("body_force.field.name", m))?,
            ),
        };
        let s = &self.scheme;
        let check = |path: &str, v: f64, ok: bool, allowed: &str| -> Result<(), SceneError> {
            if ok && v.is_finite() {
                Ok(())
            } else {
                Err(SceneError::new(path, format!("{v} is not in {allowed}")))
            }
        };
        // Up to 2: the linear limit of the default scheme is √2 in 1D and 1 in 2D, and the stress
        // studies need to step past it to find it (`cargo xtask stress --study cfl_sweep`).
        check("scheme.cfl", s.cfl, s.cfl > 0.0 && s.cfl <= 2.0, "(0, 2]")?;
        check(
            "scheme.transfer.radius",
            s.transfer.radius,
            s.transfer.radius >= 0.5 && s.transfer.radius <= 4.0,
            "[0.5, 4]",
        )?;
        check(
            "scheme.transfer.exponent",
            s.transfer.exponent,
            s.transfer.exponent > 0.0 && s.transfer.exponent <= 8.0,
            "(0, 8]",
        )?;
        check(
            "scheme.void_fraction",
            s.void_fraction,
            s.void_fraction > 0.0 && s.void_fraction < 1.0,
            "(0, 1)",
        )?;
        check(
            "scheme.damping",
            s.damping,
            s.damping >= 0.0 && s.damping.is_finite(),
            "[0, inf) (1/s)",
        )?;
        if let Some(dt) = s.dt {
            check("scheme.dt", dt, dt > 0.0, "(0, inf)")?;
        }
        if s.marker_kernel != MarkerKernel::CellCentral && s.stress_force != StressForce::Adjoint {
            return Err(SceneError::new(
                "scheme.marker_kernel",
                "'linear' and 'quadratic_bspline' need \"stress_force\": \"adjoint\" (the force that is its transpose: with the \
                 paper's divergence force the odd-even velocity mode strains the markers and no force \
                 resists it; a self-weight column diverges within 0.5 s); allowed with the divergence force: 'cell_central'",
            ));
        }
        check("end_time", self.end_time, self.end_time > 0.0, "(0, inf)")?;
        let output_interval = match self.output.interval {
            Some(i) => {
                check("output.interval", i, i > 0.0, "(0, inf)")?;
                i
            }
            None => self.end_time / 10.0,
        };
        if let Some(dir) = &self.output.vtk {
            if dir.trim().is_empty() {
                return Err(SceneError::new(
                    "output.vtk",
                    "is empty; expected a folder path for the VTK files",
                ));
            }
        }
        let valid = ValidScene {
            domain_min,
            domain_max,
            cells,
            faces,
            bodies,
            regions,
            markers_per_cell: self.markers_per_cell,
            marker_jitter: self.marker_jitter,
            initial,
            body_force,
            scheme: *s,
            end_time: self.end_time,
            output_interval,
        };
        // Memory first: the body checks walk the marker lattice.
        crate::memory::check(&valid)?;
        crate::markers::check_bodies(&valid)?;
        Ok(valid)
    }
}
