//! PDE residuals of an exact solution by central finite differences in x and t, for the tests
//! that prove each solution (and for anyone adding one): mass `∂ρ/∂t + ∇·(ρv)` and momentum
//! `∂(ρv)/∂t + ∇·(ρ v⊗v − σ) − ρb`. For an exact solution both vanish up to the O(δ²) truncation
//! error of the differences, so halving δ divides them by about four; for a wrong one they tend to
//! a non-zero limit.

use crate::ExactSolution;

/// Mass and momentum residuals at (x, t) with spatial step `dx` and time step `dt`.
pub fn residuals<S: ExactSolution<D> + ?Sized, const D: usize>(
    s: &S,
    x: &[f64; D],
    t: f64,
    dx: f64,
    dt: f64,
) -> (f64, [f64; D]) {
    let at = |x: &[f64; D], t: f64| s.state(x, t);
    let p = at(x, t);
    let (tp, tm) = (at(x, t + dt), at(x, t - dt));
    let mut mass = (tp.rho - tm.rho) / (2.0 * dt);
    let mut mom: [f64; D] =
        std::array::from_fn(|i| (tp.rho * tp.v[i] - tm.rho * tm.v[i]) / (2.0 * dt));
    for j in 0..D {
        let (mut xp, mut xm) = (*x, *x);
        xp[j] += dx;
        xm[j] -= dx;
        let (a, b) = (at(&xp, t), at(&xm, t));
        mass += (a.rho * a.v[j] - b.rho * b.v[j]) / (2.0 * dx);
        for i in 0..D {
            let fa = a.rho * a.v[i] * a.v[j] - a.sigma[i][j];
            let fb = b.rho * b.v[i] * b.v[j] - b.sigma[i][j];
            mom[i] += (fa - fb) / (2.0 * dx);
        }
    }
    let b = s.body_force(x, t);
    for i in 0..D {
        mom[i] -= p.rho * b[i];
    }
    (mass, mom)
}

/// The largest |residual| over a set of points, mass and momentum separately.
pub fn max_residuals<S: ExactSolution<D> + ?Sized, const D: usize>(
    s: &S,
    points: &[[f64; D]],
    t: f64,
    dx: f64,
    dt: f64,
) -> (f64, f64) {
    points.iter().fold((0.0_f64, 0.0_f64), |(m, p), x| {
        let (rm, rp) = residuals(s, x, t, dx, dt);
        (m.max(rm.abs()), rp.iter().fold(p, |a, v| a.max(v.abs())))
    })
}
