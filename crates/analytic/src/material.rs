//! Elastic laws for the exact solutions, written over any [`Real`] scalar so the manufactured
//! solutions can differentiate through them. Independent of mpfv-solver's implementation on
//! purpose: the harness compares two implementations, not one with itself.

use crate::dual::Real;
use crate::tensor::M3;

/// Constitutive model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    /// `σ = λ tr(ε) I + 2μ ε`, `ε = sym(F) − I`.
    Hookean,
    /// `σ = J⁻¹ F (λ tr(E) I + 2μ E) Fᵀ`, `E = ½(FᵀF − I)`.
    SaintVenantKirchhoff,
    /// `σ = (μ/J)(F Fᵀ − I) + (λ/J) ln J I`.
    NeoHookean,
}

impl Model {
    /// Parses the scene name (`hookean`, `saint_venant_kirchhoff`, `neo_hookean`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "hookean" => Some(Model::Hookean),
            "saint_venant_kirchhoff" => Some(Model::SaintVenantKirchhoff),
            "neo_hookean" => Some(Model::NeoHookean),
            _ => None,
        }
    }
}

/// An elastic material: model, Lamé parameters λ, μ (Pa), reference density ρ0 (kg/m³).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Elastic {
    /// Model.
    pub model: Model,
    /// λ (Pa).
    pub lambda: f64,
    /// μ (Pa).
    pub mu: f64,
    /// ρ0 (kg/m³).
    pub rho0: f64,
}

impl Elastic {
    /// From Young's modulus E (Pa) and Poisson's ratio ν.
    pub fn from_e_nu(model: Model, e: f64, nu: f64, rho0: f64) -> Self {
        Self {
            model,
            lambda: e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
            mu: e / (2.0 * (1.0 + nu)),
            rho0,
        }
    }
    /// P-wave modulus M = λ + 2μ (Pa).
    pub fn p_wave_modulus(&self) -> f64 {
        self.lambda + 2.0 * self.mu
    }
    /// Small-strain P-wave speed sqrt(M/ρ0) (m/s).
    pub fn p_wave_speed(&self) -> f64 {
        (self.p_wave_modulus() / self.rho0).sqrt()
    }
    /// Young's modulus E = μ(3λ + 2μ)/(λ + μ) (Pa).
    pub fn youngs_modulus(&self) -> f64 {
        self.mu * (3.0 * self.lambda + 2.0 * self.mu) / (self.lambda + self.mu)
    }
    /// Poisson's ratio ν = λ / (2(λ + μ)).
    pub fn poisson_ratio(&self) -> f64 {
        self.lambda / (2.0 * (self.lambda + self.mu))
    }

    /// Cauchy stress σ(F) (Pa).
    #[allow(non_snake_case)]
    pub fn cauchy<T: Real>(&self, F: &M3<T>) -> M3<T> {
        let (l, m) = (T::cst(self.lambda), T::cst(self.mu));
        let I = M3::<T>::identity();
        match self.model {
            Model::Hookean => {
                let eps = F.add(&F.t()).scale(T::cst(0.5)).sub(&I);
                I.scale(l * eps.trace()).add(&eps.scale(T::cst(2.0) * m))
            }
            Model::SaintVenantKirchhoff => {
                let J = F.det();
                let E = F.t().mul(F).sub(&I).scale(T::cst(0.5));
                let S = I.scale(l * E.trace()).add(&E.scale(T::cst(2.0) * m));
                F.mul(&S).mul(&F.t()).scale(T::cst(1.0) / J)
            }
            Model::NeoHookean => {
                let J = F.det();
                F.mul(&F.t())
                    .sub(&I)
                    .scale(m / J)
                    .add(&I.scale(l * J.ln() / J))
            }
        }
    }

    /// First Piola stress in uniaxial strain, `P11(a)` for `F = diag(a, 1, 1)` (Pa).
    #[allow(non_snake_case)]
    pub fn uniaxial_p11<T: Real>(&self, a: T) -> T {
        let o = T::cst(1.0);
        let z = T::cst(0.0);
        let F = M3([[a, z, z], [z, o, z], [z, z, o]]);
        // P = J σ F⁻ᵀ; with J = a and F⁻ᵀ_11 = 1/a, P11 = σ11.
        self.cauchy(&F).at(0, 0)
    }
}
