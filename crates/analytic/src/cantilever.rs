//! Cantilever beam references: Euler–Bernoulli deflection (tip load and self-weight), plane
//! strain / plane stress / 3D moduli, the Timoshenko shear correction, natural frequencies from
//! the roots of `1 + cos x cosh x = 0` (computed), the first mode shape and the initial velocity
//! of the Gray, Monaghan & Swift (2001) oscillating plate, and the large-deflection elastica by
//! shooting. A beam of length L along x, clamped at x = 0, height H, width b; loads act along −y.

/// Which modulus the beam sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Section {
    /// Plane strain (2D, unit width): `E' = E / (1 − ν²)`.
    PlaneStrain,
    /// Plane stress (2D thin plate, unit width): `E' = E`.
    PlaneStress,
    /// 3D beam of width b: `E' = E`.
    ThreeD,
}

/// A cantilever's geometry and material (SI units).
#[derive(Clone, Copy, Debug)]
pub struct Cantilever {
    /// Length L (m).
    pub length: f64,
    /// Height H (m).
    pub height: f64,
    /// Width b (m); 1 for the 2D sections (quantities per unit width).
    pub width: f64,
    /// Young's modulus E (Pa).
    pub youngs_modulus: f64,
    /// Poisson's ratio ν.
    pub poisson_ratio: f64,
    /// Density ρ0 (kg/m³).
    pub rho0: f64,
    /// Section kind.
    pub section: Section,
}

impl Cantilever {
    /// Bending modulus E' (Pa).
    pub fn effective_modulus(&self) -> f64 {
        match self.section {
            Section::PlaneStrain => self.youngs_modulus / (1.0 - self.poisson_ratio.powi(2)),
            Section::PlaneStress | Section::ThreeD => self.youngs_modulus,
        }
    }
    /// Second moment of area I = b H³ / 12 (m⁴).
    pub fn second_moment(&self) -> f64 {
        self.width * self.height.powi(3) / 12.0
    }
    /// Cross-section area A = b H (m²).
    pub fn area(&self) -> f64 {
        self.width * self.height
    }
    /// Bending stiffness E'I (N m²).
    pub fn bending_stiffness(&self) -> f64 {
        self.effective_modulus() * self.second_moment()
    }
    /// Shear modulus G = E / (2(1 + ν)) (Pa).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
    /// Timoshenko shear coefficient of a rectangle, Cowper (1966): κ = 10(1 + ν)/(12 + 11ν).
    pub fn shear_coefficient(&self) -> f64 {
        10.0 * (1.0 + self.poisson_ratio) / (12.0 + 11.0 * self.poisson_ratio)
    }
    /// Line load of self-weight q = ρ g A (N/m) for gravity g (m/s², positive down).
    pub fn self_weight_load(&self, g: f64) -> f64 {
        self.rho0 * g * self.area()
    }

    /// Euler–Bernoulli deflection under tip load P (N, down): `w(x) = P x² (3L − x) / (6 E'I)`.
    pub fn tip_load_deflection(&self, p: f64, x: f64) -> f64 {
        p * x * x * (3.0 * self.length - x) / (6.0 * self.bending_stiffness())
    }
    /// Euler–Bernoulli tip deflection under tip load: `P L³ / (3 E'I)`.
    pub fn tip_load_tip_deflection(&self, p: f64) -> f64 {
        p * self.length.powi(3) / (3.0 * self.bending_stiffness())
    }
    /// Euler–Bernoulli deflection under self-weight:
    /// `w(x) = q x² (6L² − 4Lx + x²) / (24 E'I)`.
    pub fn self_weight_deflection(&self, g: f64, x: f64) -> f64 {
        let l = self.length;
        self.self_weight_load(g) * x * x * (6.0 * l * l - 4.0 * l * x + x * x)
            / (24.0 * self.bending_stiffness())
    }
    /// Euler–Bernoulli tip deflection under self-weight: `q L⁴ / (8 E'I)`.
    pub fn self_weight_tip_deflection(&self, g: f64) -> f64 {
        self.self_weight_load(g) * self.length.powi(4) / (8.0 * self.bending_stiffness())
    }
    /// Timoshenko tip deflection under tip load: EB + `P L / (κ G A)`.
    pub fn timoshenko_tip_load(&self, p: f64) -> f64 {
        self.tip_load_tip_deflection(p)
            + p * self.length / (self.shear_coefficient() * self.shear_modulus() * self.area())
    }
    /// Timoshenko tip deflection under self-weight: EB + `q L² / (2 κ G A)`.
    pub fn timoshenko_self_weight(&self, g: f64) -> f64 {
        let q = self.self_weight_load(g);
        self.self_weight_tip_deflection(g)
            + q * self.length.powi(2)
                / (2.0 * self.shear_coefficient() * self.shear_modulus() * self.area())
    }

    /// Natural frequency of bending mode n ≥ 1 (Hz): `f_n = (β_n L)² / (2π L²) sqrt(E'I / (ρ A))`.
    pub fn natural_frequency(&self, n: usize) -> f64 {
        let bl = beta_l_roots(n)[n - 1];
        bl * bl / (2.0 * std::f64::consts::PI * self.length.powi(2))
            * (self.bending_stiffness() / (self.rho0 * self.area())).sqrt()
    }

    /// Mode shape n (unnormalised, zero and flat at x = 0):
    /// `φ(x) = cosh βx − cos βx − s (sinh βx − sin βx)`, `s = (cosh βL + cos βL)/(sinh βL + sin βL)`.
    pub fn mode_shape(&self, n: usize, x: f64) -> f64 {
        let bl = beta_l_roots(n)[n - 1];
        let b = bl / self.length;
        let s = (bl.cosh() + bl.cos()) / (bl.sinh() + bl.sin());
        (b * x).cosh() - (b * x).cos() - s * ((b * x).sinh() - (b * x).sin())
    }

    /// Initial transverse velocity of the Gray, Monaghan & Swift (2001) oscillating plate: the
    /// first mode scaled to tip speed `v_tip`, `v(x) = v_tip φ1(x) / φ1(L)`.
    pub fn first_mode_velocity(&self, v_tip: f64, x: f64) -> f64 {
        v_tip * self.mode_shape(1, x) / self.mode_shape(1, self.length)
    }

    /// Large-deflection elastica under a dead tip load P and distributed load q (both down) by
    /// shooting on `E'I θ'' = −(P + q (L − s)) cos θ`, θ(0) = 0, θ'(L) = 0, with RK4 over
    /// `steps` arc-length intervals. Returns the deflected centreline (x, y) at every step.
    pub fn elastica(&self, p: f64, q: f64, steps: usize) -> Elastica {
        let (l, ei) = (self.length, self.bending_stiffness());
        let shoot = |k0: f64, keep: bool| -> (f64, Vec<[f64; 2]>) {
            let ds = l / steps as f64;
            let rhs = |s: f64, th: f64| -(p + q * (l - s)) * th.cos() / ei;
            let (mut th, mut k) = (0.0_f64, k0);
            let (mut x, mut y) = (0.0_f64, 0.0_f64);
            let mut curve = if keep { vec![[0.0, 0.0]] } else { Vec::new() };
            for i in 0..steps {
                let s = i as f64 * ds;
                // State (θ, κ, x, y); θ' = κ, κ' = rhs, x' = cos θ, y' = −sin θ.
                let f = |th: f64, k: f64, s: f64| (k, rhs(s, th), th.cos(), -th.sin());
                let k1 = f(th, k, s);
                let k2 = f(th + 0.5 * ds * k1.0, k + 0.5 * ds * k1.1, s + 0.5 * ds);
                let k3 = f(th + 0.5 * ds * k2.0, k + 0.5 * ds * k2.1, s + 0.5 * ds);
                let k4 = f(th + ds * k3.0, k + ds * k3.1, s + ds);
                th += ds / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                k += ds / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
                x += ds / 6.0 * (k1.2 + 2.0 * k2.2 + 2.0 * k3.2 + k4.2);
                y += ds / 6.0 * (k1.3 + 2.0 * k2.3 + 2.0 * k3.3 + k4.3);
                if keep {
                    curve.push([x, y]);
                }
            }
            (k, curve)
        };
        // Root-clamping curvature from linear theory, then secant on θ'(L) = 0.
        let mut k_a = (p * l + 0.5 * q * l * l) / ei;
        let mut k_b = 0.9 * k_a;
        let (mut r_a, mut r_b) = (shoot(k_a, false).0, shoot(k_b, false).0);
        for _ in 0..100 {
            if (r_b - r_a).abs() < 1e-300 || r_b.abs() < 1e-14 * k_a.abs().max(1e-300) {
                break;
            }
            let k_new = k_b - r_b * (k_b - k_a) / (r_b - r_a);
            k_a = k_b;
            r_a = r_b;
            k_b = k_new;
            r_b = shoot(k_b, false).0;
        }
        let (_, curve) = shoot(k_b, true);
        Elastica {
            root_curvature: k_b,
            curve,
        }
    }
}

/// The deflected centreline of an elastica.
#[derive(Clone, Debug)]
pub struct Elastica {
    /// θ'(0) (1/m).
    pub root_curvature: f64,
    /// Centreline points (x, y) (m), from the clamp to the tip.
    pub curve: Vec<[f64; 2]>,
}

impl Elastica {
    /// Tip deflection, positive down (m).
    pub fn tip_deflection(&self) -> f64 {
        -self.curve.last().map(|p| p[1]).unwrap_or(0.0)
    }
    /// Horizontal tip position (m): less than L under large deflection.
    pub fn tip_x(&self) -> f64 {
        self.curve.last().map(|p| p[0]).unwrap_or(0.0)
    }
}

/// The first `n` positive roots of `1 + cos x cosh x = 0`, by bisection on the equivalent
/// `cos x + 1/cosh x = 0` in `[(2k−1)π/2 − 1, (2k−1)π/2 + 1]` (root k is near (2k−1)π/2).
pub fn beta_l_roots(n: usize) -> Vec<f64> {
    let f = |x: f64| x.cos() + 1.0 / x.cosh();
    (1..=n)
        .map(|k| {
            let centre = (2 * k - 1) as f64 * std::f64::consts::FRAC_PI_2;
            let (mut lo, mut hi) = (centre - 1.0, centre + 1.0);
            let flo = f(lo);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if (f(mid) > 0.0) == (flo > 0.0) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi)
        })
        .collect()
}
