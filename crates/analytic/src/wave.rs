//! 1D elastic waves in uniaxial strain (modulus M = λ + 2μ), in the Lagrangian form
//! `ρ0 ∂²u/∂t² = ∂P11/∂X`, `x = X + u(X, t)`, evaluated in Eulerian coordinates by Newton
//! inversion of the motion.
//!
//! Validity: for `hookean`, `P11 = M (F11 − 1)` is linear in 1D, so these solutions are exact at
//! any amplitude that keeps F11 > 0. For the nonlinear models the residual of the linear solution
//! is `(M − P11'(F11)) ∂²u/∂X²`, relatively `Γ ε_max` with `Γ = |P11''(1)| / M` and `ε_max` the
//! strain amplitude; [`linear_validity_strain`] gives the strain amplitude below which the linear
//! solution is exact to a relative tolerance (for ν = 0.3 neo-Hookean, Γ = (3λ + 2μ)/(λ + 2μ) ≈
//! 1.86, so ε_max ≤ 5.4e-4 for 1e-3).

use crate::dual::{derivatives2, Real};
use crate::material::Elastic;
use crate::{ExactSolution, PointState};

/// Which wave.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WaveKind {
    /// Periodic standing wave `u = A sin(kX) sin(ωt)`, `k = 2π m / L`, `ω = c k`.
    Standing,
    /// Periodic travelling wave `u = A sin(k(X − ct))`.
    Travelling,
    /// Free–free bar mode `u = A cos(mπX/L) sin(ωt)`, `ω = c mπ/L`.
    FreeFree,
    /// Fixed (X = 0)–free (X = L) bar mode `u = A sin((2m−1)πX/(2L)) sin(ωt)`.
    FixedFree,
}

/// A small-amplitude 1D elastic wave on `[x0, x0 + L]`.
#[derive(Clone, Copy, Debug)]
pub struct ElasticWave1d {
    /// Kind.
    pub kind: WaveKind,
    /// Displacement amplitude A (m).
    pub amplitude: f64,
    /// Mode number m ≥ 1.
    pub mode: u32,
    /// Left end x0 (m).
    pub x0: f64,
    /// Length L (m).
    pub length: f64,
    /// Material.
    pub material: Elastic,
}

impl ElasticWave1d {
    /// Wavenumber of the displacement shape (1/m).
    pub fn wavenumber(&self) -> f64 {
        let m = self.mode as f64;
        let pi = std::f64::consts::PI;
        match self.kind {
            WaveKind::Standing | WaveKind::Travelling => 2.0 * pi * m / self.length,
            WaveKind::FreeFree => m * pi / self.length,
            WaveKind::FixedFree => (2.0 * m - 1.0) * pi / (2.0 * self.length),
        }
    }

    /// Angular frequency ω = c k (rad/s).
    pub fn omega(&self) -> f64 {
        self.material.p_wave_speed() * self.wavenumber()
    }

    /// Period 2π/ω (s).
    pub fn period(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.omega()
    }

    /// Displacement u(X, t), generic so that derivatives are exact.
    pub fn displacement<T: Real>(&self, x_ref: T, t: T) -> T {
        let a = T::cst(self.amplitude);
        let k = T::cst(self.wavenumber());
        let w = T::cst(self.omega());
        let c = T::cst(self.material.p_wave_speed());
        let xi = x_ref - T::cst(self.x0);
        match self.kind {
            WaveKind::Standing | WaveKind::FixedFree => a * (k * xi).sin() * (w * t).sin(),
            WaveKind::Travelling => a * (k * (xi - c * t)).sin(),
            WaveKind::FreeFree => a * (k * xi).cos() * (w * t).sin(),
        }
    }

    /// Reference position X of the material point at x at time t (Newton on x = X + u(X, t)).
    pub fn reference_of(&self, x: f64, t: f64) -> f64 {
        let mut xr = x;
        for _ in 0..50 {
            let (u, du, _) = derivatives2(|s| self.displacement(s, crate::dual::Dual::cst(t)), xr);
            let r = xr + u - x;
            xr -= r / (1.0 + du);
            if r.abs() < 1e-15 * (1.0 + x.abs()) {
                break;
            }
        }
        xr
    }

    /// State at the material point X (Lagrangian evaluation).
    #[allow(non_snake_case)]
    pub fn state_at_reference(&self, X: f64, t: f64) -> PointState<1> {
        let (u, du_dX, _) = derivatives2(|s| self.displacement(s, crate::dual::Dual::cst(t)), X);
        let (_, v, _) = derivatives2(|s| self.displacement(crate::dual::Dual::cst(X), s), t);
        let f11 = 1.0 + du_dX;
        PointState::uniaxial(&self.material, X + u, X, v, f11)
    }
}

impl ExactSolution<1> for ElasticWave1d {
    fn state(&self, x: &[f64; 1], t: f64) -> PointState<1> {
        self.state_at_reference(self.reference_of(x[0], t), t)
    }
    #[allow(non_snake_case)]
    fn state_at_reference(&self, X: &[f64; 1], t: f64) -> PointState<1> {
        ElasticWave1d::state_at_reference(self, X[0], t)
    }
    fn material(&self) -> Elastic {
        self.material
    }
}

/// Nonlinearity Γ = |P11''(1)| / M of the uniaxial-strain response (0 for Hookean).
pub fn nonlinearity(material: &Elastic) -> f64 {
    let (_, _, d2) = derivatives2(|a| material.uniaxial_p11(a), 1.0);
    d2.abs() / material.p_wave_modulus()
}

/// Strain amplitude below which the linear wave solves the nonlinear equations to relative
/// tolerance `tol` (infinite for Hookean).
pub fn linear_validity_strain(material: &Elastic, tol: f64) -> f64 {
    let g = nonlinearity(material);
    if g == 0.0 {
        f64::INFINITY
    } else {
        tol / g
    }
}
