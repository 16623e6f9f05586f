//! Named fields (a `prescribed` face, a body-force field, initial fields) resolved by the
//! caller: mpfv-solver knows no solutions.

use super::*;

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
