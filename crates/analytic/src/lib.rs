#![warn(missing_docs)]
//! # mpfv-analytic
//!
//! Exact and reference solutions for verifying Eulerian solid solvers (docs/design.md §5), as plain
//! functions of (x, t) in Eulerian coordinates (and of (X, t) where useful): density, velocity,
//! deformation gradient, Cauchy stress, displacement, and scalar functionals. Each is checked by
//! its own tests (PDE residuals by finite differences of the exact fields). This crate knows
//! nothing of any solver.
//!
//! - [`wave`]: 1D elastic waves (standing, travelling, free–free and fixed–free bar modes).
//! - [`compression`]: homogeneous uniaxial compression, wall impact (Rankine–Hugoniot), static
//!   uniaxial strain and stress.
//! - [`cantilever`]: Euler–Bernoulli, Timoshenko, natural frequencies, elastica; [`fe`]: a
//!   finite-element reference for the same geometry.
//! - [`mms`]: manufactured solutions from a motion map with exact derivatives ([`dual`]).
//! - [`rigid`]: rigid rotation held by its centripetal force (J = 1 and ρ = ρ0 exactly).
//!
//! For example, the clamped–free beam's first mode has βL = 1.8751 (Blevins, *Formulas for
//! Natural Frequency and Mode Shape*, table 8-1), the root of `1 + cos x cosh x = 0`:
//!
//! ```
//! let roots = mpfv_analytic::cantilever::beta_l_roots(2);
//! assert!((roots[0] - 1.875_104).abs() < 1e-6);
//! assert!((roots[1] - 4.694_091).abs() < 1e-6);
//! let x = roots[0];
//! assert!((1.0 + x.cos() * x.cosh()).abs() < 1e-12);
//! ```

pub mod banded;
pub mod cantilever;
pub mod check;
pub mod compression;
pub mod dual;
pub mod fe;
pub mod material;
pub mod mms;
pub mod rigid;
pub mod tensor;
pub mod wave;

pub use material::{Elastic, Model};

/// The exact state at a point: Eulerian position x, reference position X, density ρ (kg/m³),
/// velocity v (m/s), embedded 3×3 deformation gradient F, Cauchy stress σ (Pa).
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(non_snake_case)]
pub struct PointState<const D: usize> {
    /// Spatial position x (m).
    pub x: [f64; D],
    /// Reference position X (m); displacement is x − X.
    pub X: [f64; D],
    /// Density ρ = ρ0 / J (kg/m³).
    pub rho: f64,
    /// Velocity (m/s).
    pub v: [f64; D],
    /// Deformation gradient (embedded 3×3).
    pub F: [[f64; 3]; 3],
    /// Cauchy stress (Pa).
    pub sigma: [[f64; 3]; 3],
}

impl<const D: usize> PointState<D> {
    /// Displacement x − X (m).
    pub fn displacement(&self) -> [f64; D] {
        std::array::from_fn(|d| self.x[d] - self.X[d])
    }

    /// A uniaxial state along axis 0: F = diag(f11, 1, 1).
    pub fn uniaxial_nd(
        material: &Elastic,
        x: [f64; D],
        reference: [f64; D],
        v: [f64; D],
        f11: f64,
    ) -> Self {
        let f = [[f11, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let sigma = material.cauchy(&tensor::M3(f)).values();
        Self {
            x,
            X: reference,
            rho: material.rho0 / f11,
            v,
            F: f,
            sigma,
        }
    }
}

impl PointState<1> {
    /// A 1D uniaxial-strain state.
    pub fn uniaxial(material: &Elastic, x: f64, reference: f64, v: f64, f11: f64) -> Self {
        Self::uniaxial_nd(material, [x], [reference], [v], f11)
    }
}

/// An exact solution in D dimensions, evaluated at a spatial point.
pub trait ExactSolution<const D: usize>: Send + Sync {
    /// The state at spatial point x and time t.
    fn state(&self, x: &[f64; D], t: f64) -> PointState<D>;
    /// The state of the material point X at time t (Lagrangian evaluation).
    #[allow(non_snake_case)]
    fn state_at_reference(&self, X: &[f64; D], t: f64) -> PointState<D>;
    /// Body force per unit mass b(x, t) (m/s²) the solution needs; zero unless manufactured.
    fn body_force(&self, _x: &[f64; D], _t: f64) -> [f64; D] {
        [0.0; D]
    }
    /// The material the solution is for.
    fn material(&self) -> Elastic;
}
