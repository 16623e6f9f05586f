//! Step 3, time integration (paper §3(1)): second-order Adams–Bashforth on advection and stress
//! divergence, explicit Euler on the body-force term.
//!
//! `U^{n+1} = U^n + Δt_n (β0 R^n + β1 R^{n−1}) + Δt_n S^n`, with the variable-step coefficients
//! `β0 = 1 + r/2`, `β1 = −r/2`, `r = Δt_n / Δt_{n−1}`; forward Euler (`β0 = 1`, `β1 = 0`) on the
//! first step.

use crate::mesh::Vector;
use crate::scene::{DensityHandling, TimeIntegrator};

/// Adams–Bashforth weights of the current and the previous residual.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ab2 {
    /// Weight β0 of R^n.
    pub now: f64,
    /// Weight β1 of R^{n−1}.
    pub prev: f64,
}

impl Ab2 {
    /// Coefficients for step `dt` after a step `dt_prev` (`None` on the first step: Euler).
    pub fn new(dt: f64, dt_prev: Option<f64>) -> Self {
        match dt_prev {
            None => Self {
                now: 1.0,
                prev: 0.0,
            },
            Some(prev) => {
                let r = dt / prev;
                Self {
                    now: 1.0 + 0.5 * r,
                    prev: -0.5 * r,
                }
            }
        }
    }
}

/// What a cell's AB2 history holds: the previous residual `R^{n−1}` as (mass, momentum), or
/// its momentum alone for the handlings with no mesh mass equation (`nonconservative`,
/// `incompressible`: `v^{n+1} = (ρv)^{n+1} / ρ^n`, no ρ* to update), which then store no
/// mass history.
pub trait HistoryCell<const D: usize>: Copy + Send + Sync {
    /// The stored residual (a momentum-only cell reads mass 0).
    fn get(&self) -> (f64, Vector<D>);
    /// Stores `r`.
    fn set(&mut self, r: &(f64, Vector<D>));
    /// An empty history cell.
    fn zero() -> Self;
}

impl<const D: usize> HistoryCell<D> for (f64, Vector<D>) {
    #[inline]
    fn get(&self) -> (f64, Vector<D>) {
        *self
    }
    #[inline]
    fn set(&mut self, r: &(f64, Vector<D>)) {
        *self = *r;
    }
    fn zero() -> Self {
        (0.0, Vector::<D>::zeros())
    }
}

impl<const D: usize> HistoryCell<D> for Vector<D> {
    #[inline]
    fn get(&self) -> (f64, Vector<D>) {
        (0.0, *self)
    }
    #[inline]
    fn set(&mut self, r: &(f64, Vector<D>)) {
        *self = r.1;
    }
    fn zero() -> Self {
        Vector::<D>::zeros()
    }
}

/// The AB2 history per compact cell: only what the density handling reads, and nothing for the
/// `verlet` integrator (which carries no history).
#[derive(Clone, Debug)]
pub enum Ab2History<const D: usize> {
    /// Mass and momentum residuals (`compressible`, `mesh_density`).
    Full(Vec<(f64, Vector<D>)>),
    /// Momentum residuals only (`nonconservative`, `incompressible`).
    Momentum(Vec<Vector<D>>),
    /// No history (`verlet`).
    None,
}

impl<const D: usize> Ab2History<D> {
    /// The history `ab2` with `handling` needs for `n` cells, zero (none for `verlet`).
    pub fn new(n: usize, integrator: TimeIntegrator, handling: DensityHandling) -> Self {
        match (integrator, handling.is_conservative()) {
            (TimeIntegrator::Verlet, _) => Self::None,
            (TimeIntegrator::Ab2, true) => Self::Full(vec![(0.0, Vector::<D>::zeros()); n]),
            (TimeIntegrator::Ab2, false) => Self::Momentum(vec![Vector::<D>::zeros(); n]),
        }
    }

    /// Zeroes cell `k`'s history.
    pub fn clear(&mut self, k: usize) {
        match self {
            Self::Full(h) => h[k] = (0.0, Vector::<D>::zeros()),
            Self::Momentum(h) => h[k] = Vector::<D>::zeros(),
            Self::None => {}
        }
    }

    /// Heap bytes.
    pub fn heap_bytes(&self) -> usize {
        match self {
            Self::Full(h) => h.capacity() * std::mem::size_of::<(f64, Vector<D>)>(),
            Self::Momentum(h) => h.capacity() * std::mem::size_of::<Vector<D>>(),
            Self::None => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Ab2;

    /// Variable-step AB2 integrates a quadratic exactly: u' = 2t + 1 from t = 0 with steps that
    /// change size, after an exact first step value.
    #[test]
    fn variable_step_ab2_is_exact_for_linear_rates() {
        let f = |t: f64| 2.0 * t + 1.0;
        let exact = |t: f64| t * t + t;
        let steps = [0.1, 0.13, 0.07, 0.2, 0.05];
        let (mut t, mut u) = (0.1, exact(0.1));
        let mut prev = 0.1;
        for &dt in &steps {
            let c = Ab2::new(dt, Some(prev));
            u += dt * (c.now * f(t) + c.prev * f(t - prev));
            t += dt;
            prev = dt;
        }
        assert!((u - exact(t)).abs() < 1e-13, "{u} vs {}", exact(t));
        assert_eq!(
            Ab2::new(0.3, None),
            Ab2 {
                now: 1.0,
                prev: 0.0
            }
        );
    }
}
