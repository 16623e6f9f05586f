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

/// Why a named field could not be resolved (the caller adds the JSON path of the name).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FieldError {
    /// No field of that name; the names the resolver knows.
    #[error("unknown {kind} '{name}'; known: {known}")]
    Unknown {
        /// What was looked up (`exact solution`, `body-force field`, ...).
        kind: &'static str,
        /// The name asked for.
        name: String,
        /// The known names, listed.
        known: String,
    },
    /// The resolver knows no named fields at all ([`crate::NoFields`]).
    #[error("named {kind} '{name}' needs a resolver (run the scene through mpfv-verify / cargo xtask run)")]
    NoResolver {
        /// What was looked up.
        kind: &'static str,
        /// The name asked for.
        name: String,
    },
    /// A parameter is missing or outside its range.
    #[error("params.{key}: {message}")]
    Param {
        /// The parameter's name inside `params`.
        key: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The field is not defined for this scene (its dimension, its bodies, its material).
    #[error("{0}")]
    Scene(String),
}

impl FieldError {
    /// A bad parameter `key` with what is wrong and allowed.
    pub fn param(key: &str, message: impl Into<String>) -> Self {
        Self::Param {
            key: key.to_string(),
            message: message.into(),
        }
    }

    /// A field the scene cannot have, with why.
    pub fn scene(message: impl Into<String>) -> Self {
        Self::Scene(message.into())
    }
}

/// Resolves named fields into plain functions; the caller adds the JSON path to an error.
pub trait Resolver<const D: usize> {
    /// A body force per unit mass b(x, t).
    fn body_force(&self, field: &NamedField, scene: &Scene) -> Result<VectorFn<D>, FieldError>;
    /// An exact state for a prescribed face.
    fn exact_state(&self, field: &NamedField, scene: &Scene) -> Result<StateFn<D>, FieldError>;
    /// Initial fields.
    fn initial_condition(
        &self,
        field: &NamedField,
        scene: &Scene,
    ) -> Result<Arc<dyn InitialCondition<D>>, FieldError>;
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

fn unknown<T>(
    kind: &'static str,
    name: &str,
    known: impl Iterator<Item = String>,
) -> Result<T, FieldError> {
    let known: Vec<String> = known.collect();
    Err(FieldError::Unknown {
        kind,
        name: name.to_string(),
        known: format!(
            "[{}]",
            if known.is_empty() {
                "none".to_string()
            } else {
                known.join(", ")
            }
        ),
    })
}

impl<const D: usize> Resolver<D> for FieldMap<D> {
    fn body_force(&self, field: &NamedField, _: &Scene) -> Result<VectorFn<D>, FieldError> {
        match self.body_forces.get(&field.name) {
            Some(f) => Ok(f.clone()),
            None => unknown(
                "body-force field",
                &field.name,
                self.body_forces.keys().cloned(),
            ),
        }
    }
    fn exact_state(&self, field: &NamedField, _: &Scene) -> Result<StateFn<D>, FieldError> {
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
    ) -> Result<Arc<dyn InitialCondition<D>>, FieldError> {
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
