//! Constitutive laws (docs/design.md §2). Every law sees the embedded 3×3 deformation gradient
//! `F`; 1D is uniaxial strain (`F = diag(F11, 1, 1)`) and 2D is plane strain (`F33 = 1`).
//!
//! Units: Young's modulus `E` and Lamé parameters in Pa, density in kg/m³, wave speeds in m/s.

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// The constitutive model of a body.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MaterialModel {
    /// Small-strain linear elasticity: `σ = λ tr(ε) I + 2μ ε`, `ε = ½(F + Fᵀ) − I`.
    Hookean,
    /// Saint Venant–Kirchhoff: `σ = J⁻¹ F S Fᵀ`, `S = λ tr(E) I + 2μ E`, `E = ½(FᵀF − I)`.
    /// Loses hyperbolicity when a principal stretch falls below `1/√3`; the solver stops there.
    SaintVenantKirchhoff,
    /// Compressible neo-Hookean (the default): `σ = (μ/J)(B − I) + (λ/J) ln J · I`, `B = F Fᵀ`.
    #[default]
    NeoHookean,
}

/// A validated elastic material: the model, `E`, `ν`, `ρ0`, and the derived Lamé parameters.
///
/// Build it with [`Material::new`], which checks `E > 0`, `−1 < ν < 0.5`, `ρ0 > 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Constitutive model.
    pub model: MaterialModel,
    /// Young's modulus E (Pa).
    pub youngs_modulus: f64,
    /// Poisson's ratio ν (–).
    pub poisson_ratio: f64,
    /// Reference density ρ0 (kg/m³).
    pub rho0: f64,
    /// First Lamé parameter λ = Eν / ((1 + ν)(1 − 2ν)) (Pa).
    pub lambda: f64,
    /// Shear modulus μ = E / (2(1 + ν)) (Pa).
    pub mu: f64,
}

/// Why material parameters were rejected: the parameter name, its value and the allowed range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{name}: {value} is not in {allowed}")]
pub struct MaterialError {
    /// The parameter (`E`, `nu`, `rho0`).
    pub name: &'static str,
    /// The rejected value.
    pub value: f64,
    /// The allowed range, as text.
    pub allowed: &'static str,
}

/// Whether `F` is a plane-strain deformation gradient: its third row and column those of the
/// identity (`F13 = F23 = F31 = F32 = 0`, either sign of zero, and `F33 = 1`), as the 2D marker
/// update keeps them.
#[allow(non_snake_case)]
#[inline]
pub fn is_plane_strain(F: &Matrix3<f64>) -> bool {
    F[(0, 2)] == 0.0 && F[(1, 2)] == 0.0 && F[(2, 0)] == 0.0 && F[(2, 1)] == 0.0 && F[(2, 2)] == 1.0
}

/// Smallest squared principal stretch at which Saint Venant–Kirchhoff stays hyperbolic in
/// uniaxial compression: `dP11/dλ1 = (λ + 2μ)(3λ1² − 1)/2 > 0` needs `λ1² > 1/3`.
pub const SVK_MIN_STRETCH_SQUARED: f64 = 1.0 / 3.0;

/// `J = det F`, `B = F Fᵀ` and `ln J` (neo-Hookean only; NaN for the other models), shared by
/// the stress and the wave speed.
#[allow(non_snake_case)]
struct Invariants {
    J: f64,
    B: Matrix3<f64>,
    ln_J: f64,
}

impl Material {
    #[allow(non_snake_case)]
    #[inline]
    fn invariants(&self, F: &Matrix3<f64>) -> Invariants {
        let J = F.determinant();
        Invariants {
            J,
            B: F * F.transpose(),
            ln_J: if self.model == MaterialModel::NeoHookean {
                J.ln()
            } else {
                f64::NAN
            },
        }
    }

    /// Validates `E > 0`, `−1 < ν < 0.5`, `ρ0 > 0` (all finite) and derives λ and μ.
    pub fn new(model: MaterialModel, e: f64, nu: f64, rho0: f64) -> Result<Self, MaterialError> {
        if !(e.is_finite() && e > 0.0) {
            return Err(MaterialError {
                name: "E",
                value: e,
                allowed: "(0, inf)",
            });
        }
        if !(nu.is_finite() && nu > -1.0 && nu < 0.5) {
            return Err(MaterialError {
                name: "nu",
                value: nu,
                allowed: "(-1, 0.5)",
            });
        }
        if !(rho0.is_finite() && rho0 > 0.0) {
            return Err(MaterialError {
                name: "rho0",
                value: rho0,
                allowed: "(0, inf)",
            });
        }
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let mu = e / (2.0 * (1.0 + nu));
        Ok(Self {
            model,
            youngs_modulus: e,
            poisson_ratio: nu,
            rho0,
            lambda,
            mu,
        })
    }

    /// P-wave (uniaxial-strain) modulus `M = λ + 2μ` (Pa).
    pub fn p_wave_modulus(&self) -> f64 {
        self.lambda + 2.0 * self.mu
    }

    /// Small-strain P-wave speed `c_p = sqrt((λ + 2μ)/ρ0)` (m/s).
    pub fn p_wave_speed_small_strain(&self) -> f64 {
        (self.p_wave_modulus() / self.rho0).sqrt()
    }

    /// Cauchy stress `σ(F)` (Pa) of the model.
    #[allow(non_snake_case)]
    #[inline]
    pub fn cauchy_stress(&self, F: &Matrix3<f64>) -> Matrix3<f64> {
        self.stress_from(F, &self.invariants(F))
    }

    /// Cauchy stress and P-wave speed bound together, `(σ(F), c(F))`: the same values as
    /// [`Material::cauchy_stress`] and [`Material::wave_speed_bound`], with `J`, `B = F Fᵀ` and
    /// `ln J` computed once (the marker update calls this for every marker every step).
    #[allow(non_snake_case)]
    #[inline]
    pub fn stress_and_wave_speed(&self, F: &Matrix3<f64>) -> (Matrix3<f64>, f64) {
        let inv = self.invariants(F);
        (self.stress_from(F, &inv), self.wave_speed_from(&inv))
    }

    /// [`Material::stress_and_wave_speed`] of a plane-strain `F` (third row and column those of
    /// the identity, [`is_plane_strain`]) with `J = det F` given: σ's 2×2 block `(σ11, σ12, σ22)`
    /// (σ21 = σ12) and c, for the neo-Hookean model (`None` for the others). The same operations
    /// on the same values as the 3×3 path, minus the ones whose results the plane structure fixes
    /// (a product with an exact zero added to a sum that stays the same, B33 = 1), so the same
    /// bits (`plane_strain_path_is_bitwise_the_general_one`): the 2D marker update's stress at a
    /// third of the 3×3 arithmetic.
    #[allow(non_snake_case)]
    #[inline]
    pub fn plane_neo_hookean(&self, F: &Matrix3<f64>, J: f64) -> Option<([f64; 3], f64)> {
        if self.model != MaterialModel::NeoHookean {
            return None;
        }
        let (f00, f01, f02) = (F[(0, 0)], F[(0, 1)], F[(0, 2)]);
        let (f10, f11, f12) = (F[(1, 0)], F[(1, 1)], F[(1, 2)]);
        // B = F Fᵀ, summed over k = 1, 2, 3 as the matrix product does. The k = 3 terms of the
        // diagonal are squares of a zero (+0, which leaves a sum ≥ +0 unchanged); the one of
        // B12 is kept, since it can decide the sign of a zero.
        let b00 = f00 * f00 + f01 * f01;
        let b01 = f00 * f10 + f01 * f11 + f02 * f12;
        let b11 = f10 * f10 + f11 * f11;
        let ln_J = J.ln();
        let (k, s) = (self.mu / J, self.lambda * ln_J / J);
        // (B − I)·μ/J + I·λ ln J/J entry by entry, the identity's zeros included: they decide
        // the sign of a zero σ12 as in the 3×3 path.
        let sigma = [
            (b00 - 1.0) * k + s,
            (b01 - 0.0) * k + 0.0 * s,
            (b11 - 1.0) * k + s,
        ];
        // Gershgorin's row sums of |B|: the third row's is 1 (B33 = 1, the others ±0), the
        // first two's third terms are +0.
        let b_max = [b00.abs() + b01.abs(), b01.abs() + b11.abs(), 1.0]
            .into_iter()
            .fold(0.0_f64, f64::max);
        let c2 = (self.mu * (1.0 + b_max) + self.lambda * (1.0 - ln_J).abs()) / self.rho0;
        Some((sigma, c2.sqrt()))
    }

    #[allow(non_snake_case)]
    #[inline]
    fn stress_from(&self, F: &Matrix3<f64>, inv: &Invariants) -> Matrix3<f64> {
        let (lambda, mu) = (self.lambda, self.mu);
        let I = Matrix3::identity();
        let J = inv.J;
        match self.model {
            MaterialModel::Hookean => {
                let eps = 0.5 * (F + F.transpose()) - I;
                I * (lambda * eps.trace()) + eps * (2.0 * mu)
            }
            MaterialModel::SaintVenantKirchhoff => {
                let E = 0.5 * (F.transpose() * F - I);
                let S = I * (lambda * E.trace()) + E * (2.0 * mu);
                F * S * F.transpose() / J
            }
            MaterialModel::NeoHookean => (inv.B - I) * (mu / J) + I * (lambda * inv.ln_J / J),
        }
    }

    /// Strain energy per unit reference volume `W(F)` (J/m³), the potential whose derivative
    /// `P = ∂W/∂F` gives the first Piola stress `P = J σ F⁻ᵀ` (for Hookean, the small-strain
    /// energy whose derivative is σ itself).
    #[allow(non_snake_case)]
    pub fn strain_energy_density(&self, F: &Matrix3<f64>) -> f64 {
        let (lambda, mu) = (self.lambda, self.mu);
        let I = Matrix3::identity();
        match self.model {
            MaterialModel::Hookean => {
                let eps = 0.5 * (F + F.transpose()) - I;
                0.5 * lambda * eps.trace().powi(2) + mu * eps.component_mul(&eps).sum()
            }
            MaterialModel::SaintVenantKirchhoff => {
                let E = 0.5 * (F.transpose() * F - I);
                0.5 * lambda * E.trace().powi(2) + mu * E.component_mul(&E).sum()
            }
            MaterialModel::NeoHookean => {
                let J = F.determinant();
                let lnJ = J.ln();
                0.5 * mu * ((F.transpose() * F).trace() - 3.0) - mu * lnJ + 0.5 * lambda * lnJ * lnJ
            }
        }
    }

    /// An upper bound on the P-wave speed (m/s) relative to the material at deformation `F`,
    /// used by the CFL time step. At `F = I` it equals `sqrt((λ+2μ)/ρ0)` for every model.
    ///
    /// Our choice (the paper is silent): the exact uniaxial-strain speed `c = λ1 c0(λ1)` with the
    /// largest principal stretch bounded by a Gershgorin bound `b_max` on the eigenvalues of
    /// `B = F Fᵀ` (exact for diagonal `F`):
    /// - neo-Hookean: `c² = (μ(1 + b_max) + λ|1 − ln J|)/ρ0`;
    /// - Saint Venant–Kirchhoff: `c² = (λ+2μ) b_max max(3 b_max − 1, 1) / (2ρ0)`;
    /// - Hookean (constant tangent): `c² = (λ+2μ) max(J, 1)/ρ0`.
    #[allow(non_snake_case)]
    #[inline]
    pub fn wave_speed_bound(&self, F: &Matrix3<f64>) -> f64 {
        self.wave_speed_from(&self.invariants(F))
    }

    #[allow(non_snake_case)]
    #[inline]
    fn wave_speed_from(&self, inv: &Invariants) -> f64 {
        let M = self.p_wave_modulus();
        let (J, B) = (inv.J, &inv.B);
        let b_max = (0..3)
            .map(|i| (0..3).map(|j| B[(i, j)].abs()).sum::<f64>())
            .fold(0.0_f64, f64::max);
        let c2 = match self.model {
            MaterialModel::Hookean => M * J.max(1.0) / self.rho0,
            MaterialModel::SaintVenantKirchhoff => {
                M * b_max * (3.0 * b_max - 1.0).max(1.0) / (2.0 * self.rho0)
            }
            MaterialModel::NeoHookean => {
                (self.mu * (1.0 + b_max) + self.lambda * (1.0 - inv.ln_J).abs()) / self.rho0
            }
        };
        c2.sqrt()
    }

    /// Smallest eigenvalue of `C = FᵀF` for Saint Venant–Kirchhoff, which must stay above
    /// [`SVK_MIN_STRETCH_SQUARED`]; `None` for the models that have no such limit.
    #[allow(non_snake_case)]
    #[inline]
    pub fn hyperbolicity_margin(&self, F: &Matrix3<f64>) -> Option<f64> {
        match self.model {
            MaterialModel::SaintVenantKirchhoff => {
                let C = F.transpose() * F;
                Some(C.symmetric_eigenvalues().min())
            }
            _ => None,
        }
    }
}

#[cfg(test)]
#[allow(non_snake_case)]
mod tests {
    use super::*;

    fn mat(model: MaterialModel) -> Material {
        Material::new(model, 1.0e6, 0.3, 1000.0).unwrap()
    }

    /// The plane-strain neo-Hookean path gives the general 3×3 path's bits, σ's block and c, on
    /// random plane F (stretches, shears, rotations past 90°) and on the ones whose zeros have
    /// signs to lose: diagonal F with negative entries, -0 in the third row and column.
    #[test]
    #[allow(non_snake_case)]
    fn plane_strain_path_is_bitwise_the_general_one() {
        let m = mat(MaterialModel::NeoHookean);
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut cases = Vec::new();
        for _ in 0..20_000 {
            let (a, t) = (0.5 + uniform(), 7.0 * uniform());
            let (sx, sy, g) = (
                0.6 + 0.8 * uniform(),
                0.6 + 0.8 * uniform(),
                uniform() - 0.5,
            );
            let (c, s) = (t.cos(), t.sin());
            // A rotation by t of a stretch with shear g, scaled by a.
            let u = [[a * sx, a * g], [0.0, a * sy]];
            let f = |i: usize, j: usize| {
                let r = [[c, -s], [s, c]];
                r[i][0] * u[0][j] + r[i][1] * u[1][j]
            };
            cases.push(Matrix3::new(
                f(0, 0),
                f(0, 1),
                0.0,
                f(1, 0),
                f(1, 1),
                0.0,
                0.0,
                0.0,
                1.0,
            ));
        }
        for (a, b) in [
            (1.0, 1.0),
            (-1.0, -1.0),
            (-0.9, -1.2),
            (1.1, 0.9),
            (0.8, 1.3),
        ] {
            for z in [0.0, -0.0] {
                cases.push(Matrix3::new(a, z, z, z, b, -0.0, z, -0.0, 1.0));
                cases.push(Matrix3::new(z, a, 0.0, -b, z, z, -0.0, z, 1.0));
            }
        }
        for F in cases {
            assert!(is_plane_strain(&F));
            let J = F.determinant();
            let (sigma, c) = m.stress_and_wave_speed(&F);
            let (plane, c_plane) = m.plane_neo_hookean(&F, J).unwrap();
            let general = [
                sigma[(0, 0)],
                sigma[(0, 1)],
                sigma[(1, 1)],
                sigma[(1, 0)],
                c,
            ];
            let fast = [plane[0], plane[1], plane[2], plane[1], c_plane];
            for (g, p) in general.iter().zip(&fast) {
                assert_eq!(g.to_bits(), p.to_bits(), "F = {F}: {general:?} vs {fast:?}");
            }
        }
        assert!(mat(MaterialModel::Hookean)
            .plane_neo_hookean(&Matrix3::identity(), 1.0)
            .is_none());
        assert!(!is_plane_strain(&Matrix3::new(
            1.0, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        )));
        assert!(!is_plane_strain(&Matrix3::new(
            1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.1
        )));
    }

    /// Uniaxial strain F = diag(a, 1, 1): hand-derived closed forms, independent of the
    /// matrix code above.
    #[test]
    fn uniaxial_strain_stress_matches_hand_computation() {
        let a: f64 = 0.9;
        let F = Matrix3::from_diagonal(&nalgebra::Vector3::new(a, 1.0, 1.0));
        for model in [
            MaterialModel::Hookean,
            MaterialModel::SaintVenantKirchhoff,
            MaterialModel::NeoHookean,
        ] {
            let m = mat(model);
            let (l, mu) = (m.lambda, m.mu);
            let (s11, s22) = match model {
                MaterialModel::Hookean => ((l + 2.0 * mu) * (a - 1.0), l * (a - 1.0)),
                MaterialModel::SaintVenantKirchhoff => {
                    let e = 0.5 * (a * a - 1.0);
                    ((l + 2.0 * mu) * e * a, l * e / a)
                }
                MaterialModel::NeoHookean => {
                    (mu / a * (a * a - 1.0) + l * a.ln() / a, l * a.ln() / a)
                }
            };
            let s = m.cauchy_stress(&F);
            assert!(
                (s[(0, 0)] - s11).abs() < 1e-9 * s11.abs(),
                "{model:?} s11 {} vs {s11}",
                s[(0, 0)]
            );
            assert!((s[(1, 1)] - s22).abs() < 1e-9 * s22.abs(), "{model:?} s22");
            assert!((s[(2, 2)] - s22).abs() < 1e-9 * s22.abs(), "{model:?} s33");
            assert!(s[(0, 1)].abs() < 1e-9 && s[(1, 2)].abs() < 1e-9);
        }
    }

    /// The first Piola stress P = J σ F⁻ᵀ equals ∂W/∂F (central differences) for the finite-strain
    /// models, at a seeded general deformation.
    #[test]
    fn stress_is_derivative_of_strain_energy() {
        let F = Matrix3::new(1.05, 0.12, -0.03, -0.07, 0.93, 0.08, 0.02, -0.04, 1.1);
        for model in [
            MaterialModel::SaintVenantKirchhoff,
            MaterialModel::NeoHookean,
        ] {
            let m = mat(model);
            let J = F.determinant();
            let P = J * m.cauchy_stress(&F) * F.try_inverse().unwrap().transpose();
            let h = 1e-6;
            for i in 0..3 {
                for j in 0..3 {
                    let mut Fp = F;
                    let mut Fm = F;
                    Fp[(i, j)] += h;
                    Fm[(i, j)] -= h;
                    let dW =
                        (m.strain_energy_density(&Fp) - m.strain_energy_density(&Fm)) / (2.0 * h);
                    assert!(
                        (dW - P[(i, j)]).abs() < 1e-5 * m.mu,
                        "{model:?} ({i},{j}) {dW} vs {}",
                        P[(i, j)]
                    );
                }
            }
        }
        // Hookean: σ = ∂W/∂ε on the symmetric part.
        let m = mat(MaterialModel::Hookean);
        let s = m.cauchy_stress(&F);
        let h = 1e-6;
        let mut Fp = F;
        let mut Fm = F;
        Fp[(0, 0)] += h;
        Fm[(0, 0)] -= h;
        let dW = (m.strain_energy_density(&Fp) - m.strain_energy_density(&Fm)) / (2.0 * h);
        assert!((dW - s[(0, 0)]).abs() < 1e-5 * m.mu);
    }

    #[test]
    fn stress_free_reference_state_and_small_strain_speed() {
        for model in [
            MaterialModel::Hookean,
            MaterialModel::SaintVenantKirchhoff,
            MaterialModel::NeoHookean,
        ] {
            let m = mat(model);
            assert!(m.cauchy_stress(&Matrix3::identity()).norm() < 1e-9);
            let c = m.wave_speed_bound(&Matrix3::identity());
            assert!((c - m.p_wave_speed_small_strain()).abs() < 1e-12 * c);
        }
    }

    /// The neo-Hookean bound is the exact uniaxial speed λ1 sqrt(dP11/dλ1 / ρ0) in tension and an
    /// upper bound in compression.
    #[test]
    fn neo_hookean_speed_bound_is_exact_in_uniaxial_strain() {
        let m = mat(MaterialModel::NeoHookean);
        for a in [0.6, 0.9, 1.3] {
            let F = Matrix3::from_diagonal(&nalgebra::Vector3::new(a, 1.0, 1.0));
            let p = |a: f64| m.mu * (a - 1.0 / a) + m.lambda * a.ln() / a;
            let h = 1e-6;
            let dp = (p(a + h) - p(a - h)) / (2.0 * h);
            let exact = a * (dp / m.rho0).sqrt();
            let bound = m.wave_speed_bound(&F);
            // Exact in tension (b_max = a²); in compression the unit lateral stretches dominate
            // the Gershgorin bound, which then over-estimates, as a bound may.
            if a >= 1.0 {
                assert!(
                    (bound - exact).abs() < 1e-6 * exact,
                    "a = {a}: {bound} vs {exact}"
                );
            } else {
                assert!(
                    bound >= exact && bound < 1.2 * exact,
                    "a = {a}: {bound} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        assert_eq!(
            Material::new(MaterialModel::NeoHookean, 1e6, 0.5, 1.0)
                .unwrap_err()
                .name,
            "nu"
        );
        assert_eq!(
            Material::new(MaterialModel::NeoHookean, 0.0, 0.3, 1.0)
                .unwrap_err()
                .name,
            "E"
        );
        assert_eq!(
            Material::new(MaterialModel::NeoHookean, 1e6, 0.3, -1.0)
                .unwrap_err()
                .name,
            "rho0"
        );
        assert_eq!(
            Material::new(MaterialModel::NeoHookean, f64::NAN, 0.3, 1.0)
                .unwrap_err()
                .name,
            "E"
        );
        assert_eq!(
            Material::new(MaterialModel::NeoHookean, 1e6, 0.52, 1.0)
                .unwrap_err()
                .to_string(),
            "nu: 0.52 is not in (-1, 0.5)"
        );
    }
}
