//! `transfer.fit: linear` (ours): the value at the centre of the weighted least-squares linear
//! fit `f ≈ a + b·(x − x_c)` (moving least squares) with the smooth kernel `w = (1 − (d/R)²)²`,
//! exact for linear fields; the IDW average where the markers do not span the cell's
//! neighbourhood (a weighted spread below about h/5 along some axis given the others) or the
//! fitted density is not positive. With `s = Σw`, `m = Σw dx`, `Q = Σw dx dxᵀ`, `F0 = Σw f`,
//! `F1 = Σw f dx` and `u = Q⁻¹ m`, the value is `a = (F0 − u·F1) / (s − m·u)`.

use super::TransferFitKind;
use crate::mesh::{Tensor, Vector};
use crate::scene::TransferFit;

/// The moving least-squares linear fit.
pub struct Linear;

impl TransferFitKind for Linear {
    const OPTION: TransferFit = TransferFit::Linear;
    const LINEAR: bool = true;
}

/// The moments of the markers for the linear fit (distances in units of `R`), kernel weights.
#[derive(Clone, Copy)]
pub(crate) struct LinearMoments<const D: usize> {
    s: f64,
    m: Vector<D>,
    q: Tensor<D>,
    rho: (f64, Vector<D>),
    rho0: (f64, Vector<D>),
    c: (f64, Vector<D>),
    sigma: (Tensor<D>, [Tensor<D>; D]),
}

/// The linear fit's kernel `w = (1 − (d/R)²)²` of the distance in units of R (`None` outside).
#[inline]
pub(crate) fn fit_kernel(d_over_r: f64) -> Option<f64> {
    let q = 1.0 - d_over_r * d_over_r;
    (q > 0.0).then_some(q * q)
}

impl<const D: usize> LinearMoments<D> {
    pub(crate) fn zero() -> Self {
        let z = (0.0, Vector::<D>::zeros());
        Self {
            s: 0.0,
            m: Vector::<D>::zeros(),
            q: Tensor::<D>::zeros(),
            rho: z,
            rho0: z,
            c: z,
            sigma: (Tensor::<D>::zeros(), [Tensor::<D>::zeros(); D]),
        }
    }

    /// Adds one marker (its σ where given: `None` when σ̄ is not gathered).
    #[inline]
    pub(crate) fn add(
        &mut self,
        w: f64,
        dx: &Vector<D>,
        rho: f64,
        rho0: f64,
        c: f64,
        sigma: Option<&Tensor<D>>,
    ) {
        let wdx = dx * w;
        self.s += w;
        self.m += wdx;
        self.q += wdx * dx.transpose();
        for (acc, f) in [
            (&mut self.rho, rho),
            (&mut self.rho0, rho0),
            (&mut self.c, c),
        ] {
            acc.0 += w * f;
            acc.1 += wdx * f;
        }
        if let Some(sigma) = sigma {
            self.sigma.0 += sigma * w;
            for d in 0..D {
                self.sigma.1[d] += sigma * wdx[d];
            }
        }
    }

    /// The fit's value `(F0 − u·F1) / (s − m·u)` of one field's moments.
    #[inline]
    fn value(f: &(f64, Vector<D>), u: &Vector<D>, denom: f64) -> f64 {
        (f.0 - u.dot(&f.1)) / denom
    }

    /// `u = Q⁻¹ m` and `s − m·u`, or `None` where the markers do not span the neighbourhood
    /// (along some axis their weighted spread given the other axes, `1/√(C⁻¹)_ii` with the
    /// covariance C, is below `spread`).
    fn solve(&self, spread: f64) -> Option<(Vector<D>, f64)> {
        if self.s <= 0.0 {
            return None;
        }
        let mean = self.m / self.s;
        let cov = self.q / self.s - mean * mean.transpose();
        // The conditional variance along each axis given the others is 1 / (C⁻¹)_ii.
        let precision = cov.try_inverse()?;
        if !(0..D).all(|d| precision[(d, d)] > 0.0 && precision[(d, d)] * spread * spread < 1.0) {
            return None;
        }
        let u = self.q.try_inverse()? * self.m;
        let denom = self.s - self.m.dot(&u);
        (denom > 1e-9 * self.s).then_some((u, denom))
    }

    /// The fit's (ρ, ρ0, σ, c) at the centre, or `None` where it is not posed ([`Self::solve`])
    /// or its density is not positive.
    pub(crate) fn fit(&self, spread: f64) -> Option<(f64, f64, Tensor<D>, f64)> {
        let (u, denom) = self.solve(spread)?;
        let rho = Self::value(&self.rho, &u, denom);
        if rho.is_nan() || rho <= 0.0 {
            return None;
        }
        let mut sigma = self.sigma.0;
        for d in 0..D {
            sigma -= self.sigma.1[d] * u[d];
        }
        Some((
            rho,
            Self::value(&self.rho0, &u, denom),
            sigma / denom,
            Self::value(&self.c, &u, denom).max(0.0),
        ))
    }
}
