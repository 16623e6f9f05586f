//! Uniaxial compression: homogeneous compression at a constant stretch rate, a 1D block hitting
//! a rigid wall (Rankine–Hugoniot), and static uniaxial-strain / uniaxial-stress states.

use crate::dual::{derivatives2, Dual, Real};

use crate::material::Elastic;
use crate::tensor::M3;
use crate::{ExactSolution, PointState};

/// Homogeneous uniaxial-strain compression along x at constant stretch rate `rate` (1/s):
/// `λ1(t) = 1 + rate t`, `x = x0 + λ1 (X − x0)`, `v = rate (X − x0)`, `F = diag(λ1, 1, 1)`,
/// `ρ = ρ0/λ1`, `σ = σ(F)`. Exact for every material (σ is uniform and Dv/Dt = 0, so mass and
/// momentum hold identically); valid while λ1 > 0, i.e. `t < −1/rate` for compression.
#[derive(Clone, Copy, Debug)]
pub struct HomogeneousCompression {
    /// Stretch rate dλ1/dt (1/s), negative to compress.
    pub rate: f64,
    /// The fixed point x0 (m), for example a wall.
    pub fixed_point: f64,
    /// Material.
    pub material: Elastic,
}

impl HomogeneousCompression {
    /// Stretch λ1(t).
    pub fn stretch(&self, t: f64) -> f64 {
        1.0 + self.rate * t
    }
}

impl<const D: usize> ExactSolution<D> for HomogeneousCompression {
    fn state(&self, x: &[f64; D], t: f64) -> PointState<D> {
        let l = self.stretch(t);
        let xr0 = self.fixed_point + (x[0] - self.fixed_point) / l;
        let mut reference = *x;
        reference[0] = xr0;
        let mut v = [0.0; D];
        v[0] = self.rate * (xr0 - self.fixed_point);
        PointState::uniaxial_nd(&self.material, *x, reference, v, l)
    }
    #[allow(non_snake_case)]
    fn state_at_reference(&self, X: &[f64; D], t: f64) -> PointState<D> {
        let mut x = *X;
        x[0] = self.fixed_point + self.stretch(t) * (X[0] - self.fixed_point);
        self.state(&x, t)
    }
    fn material(&self) -> Elastic {
        self.material
    }
}

/// A 1D block on `[0, L]` moving at speed V towards a rigid wall at x = 0, in contact at t = 0.
/// A compression shock runs from the wall at Lagrangian speed U solving the Rankine–Hugoniot
/// conditions `F1 = 1 − V/U`, `P11(F1) = −ρ0 U V` (for Hookean U = c exactly). Behind it
/// (x < (U − V) t) the material rests at F1; ahead it moves at −V undeformed. Valid until the shock
/// reaches the free end, t < L/U (then a release wave starts).
#[derive(Clone, Copy, Debug)]
pub struct WallImpact {
    /// Impact speed V > 0 (m/s).
    pub speed: f64,
    /// Block length L (m).
    pub length: f64,
    /// Material.
    pub material: Elastic,
}

impl WallImpact {
    /// Lagrangian shock speed U (m/s): root of `P11(1 − V/U) + ρ0 U V = 0` for U > V, by
    /// bisection then Newton.
    pub fn shock_speed(&self) -> f64 {
        let (v, rho0) = (self.speed, self.material.rho0);
        let g = |u: f64| self.material.uniaxial_p11(1.0 - v / u) + rho0 * u * v;
        let (mut lo, mut hi) = (v * (1.0 + 1e-9), 100.0 * self.material.p_wave_speed() + v);
        // g(lo) < 0 (huge compression), g(hi) > 0.
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if g(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
            if hi - lo < 1e-14 * hi {
                break;
            }
        }
        0.5 * (lo + hi)
    }
    /// Compressed stretch F1 = 1 − V/U behind the shock.
    pub fn compressed_stretch(&self) -> f64 {
        1.0 - self.speed / self.shock_speed()
    }
    /// Time at which the shock reaches the free end (s).
    pub fn valid_until(&self) -> f64 {
        self.length / self.shock_speed()
    }
}

impl ExactSolution<1> for WallImpact {
    fn state(&self, x: &[f64; 1], t: f64) -> PointState<1> {
        let u = self.shock_speed();
        let f1 = 1.0 - self.speed / u;
        let xs = (u - self.speed) * t;
        if x[0] < xs {
            PointState::uniaxial(&self.material, x[0], x[0] / f1, 0.0, f1)
        } else {
            PointState::uniaxial(
                &self.material,
                x[0],
                x[0] + self.speed * t,
                -self.speed,
                1.0,
            )
        }
    }
    #[allow(non_snake_case)]
    fn state_at_reference(&self, X: &[f64; 1], t: f64) -> PointState<1> {
        let u = self.shock_speed();
        let x = if X[0] < u * t {
            (1.0 - self.speed / u) * X[0]
        } else {
            X[0] - self.speed * t
        };
        self.state(&[x], t)
    }
    fn material(&self) -> Elastic {
        self.material
    }
}

/// Stress in homogeneous uniaxial strain, F = diag(a, 1, 1) (Pa, 3×3).
pub fn uniaxial_strain_stress(material: &Elastic, a: f64) -> [[f64; 3]; 3] {
    let f = M3([[a, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    material.cauchy(&f).values()
}

/// Homogeneous uniaxial stress: axial stretch `a`, lateral stretch b solving σ22(diag(a, b, b)) = 0
/// by Newton with an exact derivative. Returns (b, σ11).
pub fn uniaxial_stress_state(material: &Elastic, a: f64) -> (f64, f64) {
    let s22 = |b: Dual<Dual<f64>>| {
        let (aa, z) = (Dual::cst(a), Dual::cst(0.0));
        material
            .cauchy(&M3([[aa, z, z], [z, b, z], [z, z, b]]))
            .at(1, 1)
    };
    // Small-strain start: b = 1 − ν (a − 1).
    let mut b = 1.0 - material.poisson_ratio() * (a - 1.0);
    for _ in 0..60 {
        let (r, dr, _) = derivatives2(s22, b);
        let step = r / dr;
        b -= step;
        if step.abs() < 1e-15 {
            break;
        }
    }
    let f = M3([[a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, b]]);
    (b, material.cauchy(&f).values()[0][0])
}

/// A column at rest under its own weight in uniaxial strain: the material between
/// `X[axis] = base` (held: a wall or a clamp) and `base + height` (free, traction-free), gravity
/// `g` pointing to the base (−`axis`), the other axes unstrained (a 1D bar, or a body between
/// slip walls, or periodic across). Exact for every material, at finite strain.
///
/// Balance in the reference configuration, `dP/dX + ρ0 b = 0` with `b = −g` along `axis`, and
/// `P = 0` at the free top give the nominal stress `P(X) = −ρ0 g (base + height − X)`; in uniaxial
/// strain `P = σ` along the axis, so the stretch `λ(X)` solves `P11(λ) = P(X)` (Newton, exact
/// derivative) and the placement is `x = base + ∫ λ dX` (Gauss–Legendre, 8 points on 4 panels:
/// λ is analytic in X). Material below the base (inside a clamp) is at rest undeformed; above the
/// top there is none (a point there is mapped rigidly with the top).
#[derive(Clone, Copy, Debug)]
pub struct SelfWeightColumn {
    /// The axis the column stands along (0, 1 or 2).
    pub axis: usize,
    /// Reference position of the held base (m).
    pub base: f64,
    /// Reference height (m), > 0.
    pub height: f64,
    /// Gravity magnitude (m/s²), pointing from the top to the base.
    pub gravity: f64,
    /// Material.
    pub material: Elastic,
}

/// Gauss–Legendre nodes and weights on [−1, 1], 8 points.
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_2, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_2, 0.101_228_536_290_376_26),
];

impl SelfWeightColumn {
    /// Nominal (= Cauchy, in uniaxial strain) axial stress at reference height X (Pa, ≤ 0).
    pub fn axial_stress(&self, x_ref: f64) -> f64 {
        let top = self.base + self.height;
        if x_ref < self.base || x_ref >= top {
            return 0.0;
        }
        -self.material.rho0 * self.gravity * (top - x_ref)
    }

    /// Axial stretch λ at reference height X: the root of `P11(λ) = P(X)`.
    pub fn stretch(&self, x_ref: f64) -> f64 {
        let p = self.axial_stress(x_ref);
        if p == 0.0 {
            return 1.0;
        }
        let mut l = 1.0 + p / self.material.p_wave_modulus();
        for _ in 0..60 {
            let (r, dr, _) = derivatives2(|a| self.material.uniaxial_p11(a), l);
            let step = (r - p) / dr;
            l -= step;
            // Stay in λ > 0 (every model's stress is singular or meaningless beyond it).
            l = l.max(1e-6);
            if step.abs() < 1e-15 {
                break;
            }
        }
        l
    }

    /// Current axial position of the material point at reference height X (m).
    pub fn position(&self, x_ref: f64) -> f64 {
        let top = self.base + self.height;
        if x_ref <= self.base {
            return x_ref;
        }
        let upper = x_ref.min(top);
        let panels = 4;
        let w = (upper - self.base) / panels as f64;
        let mut x = self.base;
        for k in 0..panels {
            let mid = self.base + (k as f64 + 0.5) * w;
            x += GL8
                .iter()
                .map(|(s, wt)| 0.5 * w * wt * self.stretch(mid + 0.5 * w * s))
                .sum::<f64>();
        }
        x + (x_ref - upper)
    }

    /// Displacement of the top along the axis (m, < 0: the column shortens).
    pub fn top_displacement(&self) -> f64 {
        let top = self.base + self.height;
        self.position(top) - top
    }

    /// Reference height of the material now at axial position x (Newton on `position`).
    pub fn reference_of(&self, x: f64) -> f64 {
        if x <= self.base {
            return x;
        }
        let top = self.base + self.height;
        let x_top = self.position(top);
        if x >= x_top {
            return top + (x - x_top);
        }
        let mut r = self.base + (x - self.base) * self.height / (x_top - self.base);
        for _ in 0..60 {
            let step = (self.position(r) - x) / self.stretch(r);
            r = (r - step).clamp(self.base, top);
            if step.abs() < 1e-14 * self.height {
                break;
            }
        }
        r
    }

    fn point<const D: usize>(&self, x: [f64; D], reference: [f64; D]) -> PointState<D> {
        let l = self.stretch(reference[self.axis]);
        let mut f = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        f[self.axis][self.axis] = l;
        PointState {
            x,
            X: reference,
            rho: self.material.rho0 / l,
            v: [0.0; D],
            F: f,
            sigma: self.material.cauchy(&M3(f)).values(),
        }
    }
}

impl<const D: usize> ExactSolution<D> for SelfWeightColumn {
    fn state(&self, x: &[f64; D], _t: f64) -> PointState<D> {
        let mut reference = *x;
        reference[self.axis] = self.reference_of(x[self.axis]);
        self.point(*x, reference)
    }
    #[allow(non_snake_case)]
    fn state_at_reference(&self, X: &[f64; D], _t: f64) -> PointState<D> {
        let mut x = *X;
        x[self.axis] = self.position(X[self.axis]);
        self.point(x, *X)
    }
    fn body_force(&self, _x: &[f64; D], _t: f64) -> [f64; D] {
        let mut b = [0.0; D];
        b[self.axis] = -self.gravity;
        b
    }
    fn material(&self) -> Elastic {
        self.material
    }
}
