//! The [`Solver`] trait (docs/design.md §5) and its implementations: the Eulerian marker scheme
//! (mpfv-solver) and an independent 1D Lagrangian finite-element reference for uniaxial strain,
//! which runs in the same studies to show the harness is pluggable on real work.

mod eulerian;
mod lagrangian1d;

pub use self::eulerian::{marker_displacement, EulerianMarker};
pub use self::lagrangian1d::Lagrangian1d;

use mpfv_solver::{AnySimulation, PhaseTimes, Scene};
use serde::Serialize;

use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock, RwLock};

use crate::fields::AnalyticFields;

/// A field sample at a point (cell centre or element midpoint). Unused dimensions are zero.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Sample {
    /// Position (m).
    pub x: [f64; 3],
    /// Quadrature weight (cell or element volume) for the norms.
    pub weight: f64,
    /// Solid volume fraction (1 for a Lagrangian element).
    pub phi: f64,
    /// Density (kg/m³): the cell's, its mass over its volume (φ times the solid's density).
    pub rho: f64,
    /// Velocity (m/s).
    pub v: [f64; 3],
    /// Cauchy stress (Pa), D×D block: the cell's (φ times the solid's).
    pub sigma: [[f64; 3]; 3],
}

impl Sample {
    /// A sample fully inside the solid (φ = 1): what a solver without volume fractions (a
    /// particle or finite-element code) reports.
    pub fn inside(x: [f64; 3], weight: f64, rho: f64, v: [f64; 3], sigma: [[f64; 3]; 3]) -> Self {
        Self {
            x,
            weight,
            phi: 1.0,
            rho,
            v,
            sigma,
        }
    }
}

/// A material-point sample (marker or node): reference and current position.
#[derive(Clone, Copy, Debug, Serialize)]
#[allow(non_snake_case)]
pub struct PointSample {
    /// Reference position X (m).
    pub X: [f64; 3],
    /// Current position x (m).
    pub x: [f64; 3],
    /// Weight for the norms (reference volume).
    pub weight: f64,
    /// Von Mises stress of the full 3×3 Cauchy stress (Pa); NaN where the solver has no full
    /// stress (the 1D Lagrangian reference).
    pub von_mises: f64,
}

pub use crate::error::{RunError, RunErrorKind};

/// A solver the harness can drive. Six methods are needed (`name`, `step_toward`, `time`,
/// `steps`, `field_samples`, and for the displacement measures and probes `point_samples`); the
/// rest have defaults. See [`register_solver`] to plug one in, and
/// `crates/verify/examples/own_solver.rs` for a whole outside solver run through a case.
pub trait Solver {
    /// Short name for reports.
    fn name(&self) -> &'static str;
    /// Advances to time `t` (s), calling `progress(time)` now and then. Default: steps with
    /// [`Solver::step_toward`] until it returns false.
    fn advance_to(&mut self, t: f64, progress: &mut dyn FnMut(f64)) -> Result<(), RunError> {
        while self.step_toward(t, progress)? {}
        Ok(())
    }
    /// Takes one of the steps `advance_to(t)` would take; false, taking none, once `t` is
    /// reached (so that probes can be read after every step without cutting steps short).
    fn step_toward(&mut self, t: f64, progress: &mut dyn FnMut(f64)) -> Result<bool, RunError>;
    /// Simulated time (s).
    fn time(&self) -> f64;
    /// Steps taken.
    fn steps(&self) -> u64;
    /// Field samples where the solid is (cells with φ ≥ the void fraction, or elements).
    fn field_samples(&self) -> Vec<Sample>;
    /// Material points (markers or nodes). Default: none (displacement measures are then NaN).
    fn point_samples(&self) -> Vec<PointSample> {
        Vec::new()
    }
    /// Displacement (m) of the material point whose reference position is nearest `reference`.
    /// Default: from [`Solver::point_samples`] (NaN without points).
    fn probe_displacement(&self, reference: &[f64; 3]) -> [f64; 3] {
        nearest_point(&self.point_samples(), reference)
            .map(|p| std::array::from_fn(|d| p.x[d] - p.X[d]))
            .unwrap_or([f64::NAN; 3])
    }
    /// Reference position (m) of the material point [`Solver::probe_displacement`] reads for
    /// `reference`, where a functional's reference is evaluated. Default: from
    /// [`Solver::point_samples`] (NaN without points).
    fn probe_position(&self, reference: &[f64; 3]) -> [f64; 3] {
        nearest_point(&self.point_samples(), reference)
            .map(|p| p.X)
            .unwrap_or([f64::NAN; 3])
    }
    /// Wall time per phase (s), where the solver measures it. Default: none.
    fn timings(&self) -> Option<PhaseTimes> {
        None
    }
    /// Diagnostics history as JSON: an array of records, each with `kinetic_energy` and
    /// `strain_energy` (J) for the energy columns. Default: none.
    fn diagnostics(&self) -> serde_json::Value {
        serde_json::Value::Array(Vec::new())
    }
    /// After a failed step: the state after the last step that succeeded (see [`crate::guard`]).
    fn last_good_state(&self) -> Option<serde_json::Value> {
        None
    }
    /// The worst value of each invariant the solver watches, if it watches any (mpfv-solver:
    /// `mpfv_solver::watchdog::Worst`).
    fn invariants(&self) -> Option<serde_json::Value> {
        None
    }
}

pub use crate::case::SolverKind;

/// Builds a solver of `kind` for `scene`.
pub fn build(kind: &SolverKind, scene: &Scene) -> Result<Box<dyn Solver>, RunError> {
    match kind {
        SolverKind::EulerianMarker => Ok(Box::new(EulerianMarker(crate::guard::Guarded::new(
            AnySimulation::new(scene, &AnalyticFields)
                .map_err(|e| RunError::scene(e.to_string()))?,
        )))),
        SolverKind::Lagrangian1d => Ok(Box::new(Lagrangian1d::new(scene)?)),
        SolverKind::Registered(name) => {
            let factory = registry()
                .read()
                .unwrap_or_else(|p| p.into_inner())
                .get(name)
                .cloned();
            match factory {
                Some(f) => f(scene),
                None => Err(RunError::scene(format!(
                    "unknown solver '{name}'; known: {}",
                    solver_names().join(", ")
                ))),
            }
        }
    }
}

/// Makes a solver for a scene (a level of a case, with the variant's scheme merged in).
pub type SolverFactory = dyn Fn(&Scene) -> Result<Box<dyn Solver>, RunError> + Send + Sync;

fn registry() -> &'static RwLock<BTreeMap<String, Arc<SolverFactory>>> {
    static REGISTRY: OnceLock<RwLock<BTreeMap<String, Arc<SolverFactory>>>> = OnceLock::new();
    REGISTRY.get_or_init(|| RwLock::new(BTreeMap::new()))
}

/// Registers an outside solver under `name`, so that a case file's variant can say
/// `"solver": "<name>"` and every study, gate and report runs it like the built-in ones. Call
/// it before loading the cases (they are checked against the solvers known then). Registering
/// a name again replaces its factory; the built-in names are refused.
///
/// ```
/// use mpfv_verify::solver::{register_solver, RunError, Sample, Solver};
///
/// /// A bar at rest: no stress, no motion, whatever the time.
/// struct AtRest { n: usize, t: f64, steps: u64 }
///
/// impl Solver for AtRest {
///     fn name(&self) -> &'static str { "at_rest" }
///     fn step_toward(&mut self, t: f64, _: &mut dyn FnMut(f64)) -> Result<bool, RunError> {
///         if self.t >= t { return Ok(false); }
///         self.t = t.min(self.t + 1e-3);
///         self.steps += 1;
///         Ok(true)
///     }
///     fn time(&self) -> f64 { self.t }
///     fn steps(&self) -> u64 { self.steps }
///     fn field_samples(&self) -> Vec<Sample> {
///         let h = 1.0 / self.n as f64;
///         (0..self.n)
///             .map(|i| Sample::inside([(i as f64 + 0.5) * h, 0.0, 0.0], h, 1000.0, [0.0; 3], [[0.0; 3]; 3]))
///             .collect()
///     }
/// }
///
/// register_solver("at_rest", |scene| {
///     Ok(Box::new(AtRest { n: scene.domain.cells[0], t: 0.0, steps: 0 }) as Box<dyn Solver>)
/// })
/// .unwrap();
/// assert!(mpfv_verify::solver::solver_names().contains(&"at_rest".to_string()));
/// assert!(register_solver("eulerian_marker", |_| unreachable!()).is_err());
/// ```
pub fn register_solver(
    name: &str,
    factory: impl Fn(&Scene) -> Result<Box<dyn Solver>, RunError> + Send + Sync + 'static,
) -> Result<(), crate::Error> {
    if !matches!(SolverKind::from_name(name), SolverKind::Registered(_)) {
        return Err(crate::Error::Input(format!(
            "solver '{name}': a built-in name (eulerian_marker, lagrangian1d); register under another"
        )));
    }
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(crate::Error::Input(format!(
            "solver '{name}': a name is letters, digits, '_' and '-'"
        )));
    }
    registry()
        .write()
        .unwrap_or_else(|p| p.into_inner())
        .insert(name.to_string(), Arc::new(factory));
    Ok(())
}

/// Every solver a case file can name: the built-in ones, then the registered ones.
pub fn solver_names() -> Vec<String> {
    let mut names = vec!["eulerian_marker".to_string(), "lagrangian1d".to_string()];
    names.extend(
        registry()
            .read()
            .unwrap_or_else(|p| p.into_inner())
            .keys()
            .cloned(),
    );
    names
}

/// The scene template validates (with the analytic names resolved), and so does every variant's
/// scene at the coarsest level; field measures need the reference as an exact solution.
pub fn check_case_scenes(case: &crate::case::Case) -> Result<(), (String, String)> {
    build(&SolverKind::EulerianMarker, &case.scene)
        .map(|_| ())
        .map_err(|e| ("scene".to_string(), e.message))?;
    let coarsest = case.study.refinements[0];
    for (i, v) in case.variants.iter().enumerate() {
        let scene = crate::case::level_scene(case, v, coarsest)
            .map_err(|e| (format!("variants[{i}].scheme"), e.to_string()))?;
        build(&v.solver, &scene).map_err(|e| (format!("variants[{i}]"), e.message))?;
    }
    if !case.measures.is_empty() {
        let known = match case.scene.dimension {
            1 => crate::fields::solution::<1>(&case.reference, &case.scene).map(|_| ()),
            2 => crate::fields::solution::<2>(&case.reference, &case.scene).map(|_| ()),
            _ => crate::fields::solution::<3>(&case.reference, &case.scene).map(|_| ()),
        };
        known.map_err(|e| ("reference".to_string(), e.to_string()))?;
    }
    Ok(())
}

/// The point whose reference position is nearest `reference` (the first on ties).
fn nearest_point<'a>(points: &'a [PointSample], reference: &[f64; 3]) -> Option<&'a PointSample> {
    let d2 = |p: &PointSample| (0..3).map(|d| (p.X[d] - reference[d]).powi(2)).sum::<f64>();
    points.iter().min_by(|a, b| d2(a).total_cmp(&d2(b)))
}
