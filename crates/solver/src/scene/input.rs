//! The scene as written in JSON (serde, `deny_unknown_fields`): domain, faces, bodies,
//! regions, body force, output. The scheme options are in [`super::options`].

use super::*;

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
    /// The scheme: a preset (default `recommended`) and single options over it.
    #[serde(default)]
    pub scheme: SchemeSpec,
    /// End time (s).
    pub end_time: f64,
    /// Output control.
    #[serde(default)]
    pub output: OutputSpec,
    /// Point histories: `cargo xtask run` writes one CSV per probe at every output time.
    #[serde(default)]
    pub probes: Vec<ProbeSpec>,
}

/// A probe: where, how, and what it records at every output time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSpec {
    /// Name (letters, digits, `_`, `-`): the CSV is `<out stem>_probe_<name>.csv`.
    pub name: String,
    /// The point (m): a reference position for a `marker` probe, a spatial one for `point`.
    pub at: Vec<f64>,
    /// `marker` (default): the marker whose reference position is nearest `at`, followed as
    /// it moves; `point`: the fixed spatial point, read from the mesh.
    #[serde(default)]
    pub kind: ProbeKind,
    /// What to record.
    pub quantities: Vec<ProbeQuantity>,
}

/// How a probe reads the state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProbeKind {
    /// The marker nearest the reference point, followed.
    #[default]
    Marker,
    /// A fixed spatial point of the mesh.
    Point,
}

/// A quantity a probe records.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ProbeQuantity {
    /// Displacement x − X (m); a marker probe only.
    #[serde(rename = "displacement")]
    Displacement,
    /// Velocity (m/s): the mesh velocity at the marker or point (multilinear).
    #[serde(rename = "velocity")]
    Velocity,
    /// Cauchy stress (Pa): the marker's, or the cell's (φ σ̄) at a point.
    #[serde(rename = "stress")]
    Stress,
    /// Volume ratio J = det F: the marker's, or the cell's ρ̄0/ρ̄ at a point.
    #[serde(rename = "J")]
    J,
    /// Density (kg/m³): the marker's ρ0/J, or the cell's at a point.
    #[serde(rename = "density")]
    Density,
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
    pub(super) fn face(&self, axis: usize, side: usize) -> &Option<BoundarySpec> {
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
    /// Initial velocity (m/s), default zero: uniform (`[vx, vy]`), an expression of the
    /// position per component (`{"expression": ["0", "0.01 * math::sin(pi * x)"]}`), or the
    /// velocity of a named field with its parameters (`{"field": {"name": "cantilever_mode",
    /// "params": {...}}}`).
    #[serde(default)]
    pub velocity: Option<VelocitySpec>,
}

/// A body's initial velocity as written.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum VelocitySpec {
    /// Uniform (m/s).
    Uniform(Vec<f64>),
    /// One expression per component, of the position `x`, `y`, `z` (m) and the constant `pi`
    /// (the `evalexpr` crate's syntax: `math::sin`, `math::cos`, `math::exp`, `^` for powers).
    Expression {
        /// The components.
        expression: Vec<String>,
    },
    /// The velocity of a named initial field.
    Field {
        /// The field.
        field: NamedField,
    },
}

impl<'de> Deserialize<'de> for VelocitySpec {
    fn deserialize<De: serde::Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        use serde::de::Error as _;
        let v = serde_json::Value::deserialize(d)?;
        const ALLOWED: &str = "expected a vector [vx, ...], {\"expression\": [\"...\", ...]} or {\"field\": {\"name\": ..., \"params\": {...}}}";
        match &v {
            serde_json::Value::Array(_) => serde_json::from_value(v)
                .map(VelocitySpec::Uniform)
                .map_err(|e| De::Error::custom(format!("{e}; {ALLOWED}"))),
            serde_json::Value::Object(o) if o.len() == 1 && o.contains_key("expression") => {
                serde_json::from_value(o["expression"].clone())
                    .map(|expression| VelocitySpec::Expression { expression })
                    .map_err(|e| De::Error::custom(format!("expression: {e}; {ALLOWED}")))
            }
            serde_json::Value::Object(o) if o.len() == 1 && o.contains_key("field") => {
                serde_json::from_value(o["field"].clone())
                    .map(|field| VelocitySpec::Field { field })
                    .map_err(|e| De::Error::custom(format!("field: {e}; {ALLOWED}")))
            }
            other => Err(De::Error::custom(format!(
                "{other} is not an initial velocity; {ALLOWED}"
            ))),
        }
    }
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

/// Output control.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Simulated time between diagnostics outputs (s); default end_time / 10.
    pub interval: Option<f64>,
    /// Folder for a VTK time series at every output interval (relative to the working
    /// directory). The solver only validates it; `cargo xtask run` writes the files.
    pub vtk: Option<String>,
    /// What a broken invariant does at an output (`crate::watchdog`): `stop` the run (default)
    /// or only `warn`, to watch a known-broken run evolve.
    pub invariants: InvariantAction,
}

/// What the watchdog does when an invariant passes its stop level.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InvariantAction {
    /// Stop the run like a divergence (the default).
    #[default]
    Stop,
    /// Record a warning and go on.
    Warn,
}
