//! The checked scene the solver runs on (the checks that make it are in `checks.rs`).

use super::*;

/// Largest ratio of the longest to the shortest cell edge.
pub const MAX_CELL_ASPECT: f64 = 16.0;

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
#[derive(Clone)]
pub struct ValidBody<const D: usize> {
    /// Geometry in the reference configuration.
    pub shape: ValidShape<D>,
    /// Material.
    pub material: Material,
    /// Uniform initial velocity (zero when a field gives it).
    pub velocity: SVector<f64, D>,
    /// The initial velocity as a field of the position (an expression or a named field), if
    /// the scene gives one.
    pub velocity_field: Option<VectorFn<D>>,
}

impl<const D: usize> std::fmt::Debug for ValidBody<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ValidBody")
            .field("shape", &self.shape)
            .field("material", &self.material)
            .field("velocity", &self.velocity)
            .field("velocity_field", &self.velocity_field.is_some())
            .finish()
    }
}

/// A checked probe.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidProbe<const D: usize> {
    /// Name.
    pub name: String,
    /// The point (m).
    pub at: SVector<f64, D>,
    /// Marker or point.
    pub kind: ProbeKind,
    /// What it records, in the scene's order.
    pub quantities: Vec<ProbeQuantity>,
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
    /// Scheme options, resolved from the scene's preset and single options.
    pub scheme: SchemeOptions,
    /// The preset the scene's options start from.
    pub preset: Preset,
    /// Probes.
    pub probes: Vec<ValidProbe<D>>,
    /// End time (s).
    pub end_time: f64,
    /// Output interval (s).
    pub output_interval: f64,
    /// What a broken invariant does (`output.invariants`).
    pub invariants: InvariantAction,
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

    /// Whether a body borders void at the start: some cell centre lies in no body (the scan
    /// stops at the first such cell).
    pub fn has_body_in_void(&self) -> bool {
        if self.bodies.is_empty() {
            return false;
        }
        let h = self.cell_size();
        let total: usize = self.cells.iter().product();
        (0..total).any(|mut i| {
            let mut x = self.domain_min;
            for d in 0..D {
                x[d] += ((i % self.cells[d]) as f64 + 0.5) * h[d];
                i /= self.cells[d];
            }
            !self.bodies.iter().any(|b| b.shape.contains(&x))
        })
    }
}
