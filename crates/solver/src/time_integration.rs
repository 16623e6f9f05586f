//! Step 3, time integration (paper §3(1)): second-order Adams–Bashforth on advection and stress
//! divergence, explicit Euler on the body-force term.
//!
//! `U^{n+1} = U^n + Δt_n (β0 R^n + β1 R^{n−1}) + Δt_n S^n`, with the variable-step coefficients
//! `β0 = 1 + r/2`, `β1 = −r/2`, `r = Δt_n / Δt_{n−1}`; forward Euler (`β0 = 1`, `β1 = 0`) on the
//! first step.

use crate::density::DensityRule;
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
    /// The cells of `history` if it holds this kind.
    fn cells(history: &mut Ab2History<D>) -> Option<&mut [Self]>;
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
    fn cells(history: &mut Ab2History<D>) -> Option<&mut [Self]> {
        match history {
            Ab2History::Full(h) => Some(h),
            _ => None,
        }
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
    fn cells(history: &mut Ab2History<D>) -> Option<&mut [Self]> {
        match history {
            Ab2History::Momentum(h) => Some(h),
            _ => None,
        }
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
        match (
            integrator.traits().carries_history,
            handling.is_conservative(),
        ) {
            (false, _) => Self::None,
            (true, true) => Self::Full(vec![(0.0, Vector::<D>::zeros()); n]),
            (true, false) => Self::Momentum(vec![Vector::<D>::zeros(); n]),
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

/// One cell's conserved variables after the AB2 update of steps 3–4 ([`ab2_update`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ab2Cell<const D: usize> {
    /// `ρ*`: the updated mesh density for the conservative handlings, `ρ^n` for the others.
    pub rho_star: f64,
    /// `m* = (ρv)^{n+1}`.
    pub m_star: Vector<D>,
    /// Whether the densities the new velocity divides by are positive (else `v` is kept).
    pub divisor_ok: bool,
}

/// Steps 3–4 for one cell (paper §3(1)): `m* = ρ^n v^n + Δt (β0 R_m + β1 R′_m) + Δt ρ^n b` and,
/// for the handlings with a mesh mass equation, `ρ* = ρ^n + Δt (β0 R_ρ + β1 R′_ρ)`. `r` and
/// `r_prev` are this step's and the previous step's (mass, momentum) residuals, the momentum
/// part already in the handling's form ([`DensityRule::momentum_residual`]); `b` is the
/// body acceleration at the cell (`None` without a body force).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn ab2_update<H: DensityRule, const D: usize>(
    ab: Ab2,
    dt: f64,
    rho_n: f64,
    v_n: &Vector<D>,
    r: &(f64, Vector<D>),
    r_prev: &(f64, Vector<D>),
    b: Option<Vector<D>>,
) -> Ab2Cell<D> {
    let mut m_star = v_n * rho_n + (r.1 * ab.now + r_prev.1 * ab.prev) * dt;
    if let Some(b) = b {
        m_star += b * (rho_n * dt);
    }
    let (rho_star, divisor_ok) = if H::CONSERVATIVE {
        let rho_star = rho_n + dt * (ab.now * r.0 + ab.prev * r_prev.0);
        (rho_star, rho_n > 0.0 && rho_star > 0.0)
    } else {
        (rho_n, rho_n > 0.0)
    };
    Ab2Cell {
        rho_star,
        m_star,
        divisor_ok,
    }
}

/// What the `verlet` first half kick ([`first_kick`]) gives one solid cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FirstKick<const D: usize> {
    /// The half-step state the second kick starts from: (ρ^{n+½}, (ρv)^{n+½}) for the
    /// conservative handlings, (ρ^n, v^{n+½}) for the velocity-form ones.
    pub half: (f64, Vector<D>),
    /// `v^{n+½}`, the velocity the markers drift with.
    pub v_half: Vector<D>,
    /// The Euler-predicted `v^{n+1}`, whose advection the second kick takes.
    pub v_predicted: Vector<D>,
    /// The Euler-predicted density (`ρ^n` for the velocity-form handlings).
    pub rho_predicted: f64,
}

/// The `verlet` first half kick of one solid cell from `R^n`: `r_rho` the mass residual, `r_m`
/// the momentum residual with the body force `ρ^n b` added. `None` where a density it divides by
/// is not positive (the cell keeps `v^n`).
#[inline]
pub fn first_kick<H: DensityRule, const D: usize>(
    dt: f64,
    rho_n: f64,
    v_n: &Vector<D>,
    r_rho: f64,
    r_m: &Vector<D>,
) -> Option<FirstKick<D>> {
    if rho_n <= 0.0 {
        return None;
    }
    if H::CONSERVATIVE {
        let (rho_h, rho_p) = (rho_n + 0.5 * dt * r_rho, rho_n + dt * r_rho);
        if rho_h <= 0.0 || rho_p <= 0.0 {
            return None;
        }
        let m_h = v_n * rho_n + r_m * (0.5 * dt);
        Some(FirstKick {
            half: (rho_h, m_h),
            v_half: m_h / rho_h,
            v_predicted: (v_n * rho_n + r_m * dt) / rho_p,
            rho_predicted: rho_p,
        })
    } else {
        let a = H::momentum_residual(v_n, r_rho, r_m) / rho_n;
        let v_half = v_n + a * (0.5 * dt);
        Some(FirstKick {
            half: (rho_n, v_half),
            v_half,
            v_predicted: v_n + a * dt,
            rho_predicted: rho_n,
        })
    }
}

/// The `verlet` second half kick of one solid cell from its half-step state `half`
/// ([`FirstKick::half`]) and the residual after the drift (`r_rho`, and `r_m` with the body force
/// `ρ^{n+1} b` added; `rho_1` the density of the moved markers): `(v^{n+1}, ρ^{n+1})`, the density
/// the mesh mass equation gives (or `rho_1` for the velocity-form handlings). `None` where a
/// density is not positive (the cell keeps its velocity).
#[inline]
pub fn second_kick<H: DensityRule, const D: usize>(
    dt: f64,
    rho_1: f64,
    half: &(f64, Vector<D>),
    r_rho: f64,
    r_m: &Vector<D>,
) -> Option<(Vector<D>, f64)> {
    if half.0 <= 0.0 || rho_1 <= 0.0 {
        return None;
    }
    if H::CONSERVATIVE {
        let rho_new = half.0 + 0.5 * dt * r_rho;
        if rho_new <= 0.0 {
            return None;
        }
        Some(((half.1 + r_m * (0.5 * dt)) / rho_new, rho_new))
    } else {
        let r_m = H::momentum_residual(&half.1, r_rho, r_m);
        Some((half.1 + r_m * (0.5 * dt / rho_1), rho_1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::density::compressible::Compressible;
    use crate::density::nonconservative::Nonconservative;
    use crate::density::velocity_form::VelocityForm;
    use crate::density::{recover_velocity, WithDensity};
    use nalgebra::SVector;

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

    /// Runs the generic check `$f::<H>(handling)` for every handling, through the registry's
    /// dispatch.
    macro_rules! for_each_handling {
        ($f:ident) => {{
            struct Job(DensityHandling);
            impl WithDensity for Job {
                type Output = ();
                fn run<H: DensityRule>(self) {
                    $f::<H>(self.0)
                }
            }
            for &h in DensityHandling::ALL {
                h.dispatch(Job(h));
            }
        }};
    }

    fn close(a: &SVector<f64, 2>, b: &SVector<f64, 2>) -> bool {
        (a - b).norm() <= 1e-14 * b.norm().max(1.0)
    }

    fn adds_the_body_acceleration<H: DensityRule>(h: DensityHandling) {
        let (v_n, b, dt, rho_n) = (
            Vector::<2>::new(1.0, -2.0),
            Vector::<2>::new(0.0, -9.81),
            0.01,
            3.0,
        );
        let zero = (0.0, Vector::<2>::zeros());
        let u = ab2_update::<H, 2>(Ab2::new(dt, None), dt, rho_n, &v_n, &zero, &zero, Some(b));
        assert!(u.divisor_ok, "{h:?}");
        assert_eq!(u.rho_star, rho_n, "{h:?}");
        let v = recover_velocity::<H, 2>(rho_n, u.rho_star, &u.m_star);
        assert!(close(&v, &(v_n + b * dt)), "{h:?}: {v:?}");
    }

    /// With no residual, the time update adds `b Δt` to the velocity under every handling (Euler
    /// on the body force, paper §3(1)), and leaves the density as it is.
    #[test]
    fn ab2_update_adds_the_body_acceleration_times_dt() {
        for_each_handling!(adds_the_body_acceleration);
    }

    fn adds_dt_times_the_residual<H: DensityRule>(h: DensityHandling) {
        let (v_n, rho_n, dt) = (Vector::<2>::new(0.5, 0.25), 2.0, 0.1);
        let r = (-0.3, Vector::<2>::new(4.0, -1.0));
        let u = ab2_update::<H, 2>(Ab2::new(dt, Some(dt)), dt, rho_n, &v_n, &r, &r, None);
        assert!(close(&u.m_star, &(v_n * rho_n + r.1 * dt)), "{h:?}");
        let rho = if h.is_conservative() {
            rho_n + dt * r.0
        } else {
            rho_n
        };
        assert!((u.rho_star - rho).abs() < 1e-15, "{h:?}: {}", u.rho_star);
    }

    /// Over equal steps the AB2 weights sum to one: a constant residual adds `Δt R` to the
    /// momentum, and to the density where the handling has a mesh mass equation.
    #[test]
    fn ab2_update_adds_dt_times_a_constant_residual() {
        for_each_handling!(adds_dt_times_the_residual);
    }

    /// A density that would not be positive leaves the velocity as it is.
    #[test]
    fn ab2_update_refuses_a_non_positive_density() {
        let (v_n, dt) = (Vector::<2>::new(1.0, 0.0), 0.1);
        let zero = (0.0, Vector::<2>::zeros());
        let draining = (-20.0, Vector::<2>::zeros());
        let e = Ab2::new(dt, None);
        let u = ab2_update::<Compressible, 2>(e, dt, 1.0, &v_n, &draining, &zero, None);
        assert!(!u.divisor_ok);
        let u = ab2_update::<Nonconservative, 2>(e, dt, 0.0, &v_n, &zero, &zero, None);
        assert!(!u.divisor_ok);
    }

    fn kicks_add_a_dt<H: DensityRule>(h: DensityHandling) {
        let (v_n, rho, dt) = (Vector::<2>::new(-1.0, 3.0), 4.0, 0.02);
        let r_m = Vector::<2>::new(8.0, -2.0);
        let a = r_m / rho;
        let k = first_kick::<H, 2>(dt, rho, &v_n, 0.0, &r_m).unwrap();
        assert!(close(&k.v_half, &(v_n + a * (0.5 * dt))), "{h:?}");
        assert!(close(&k.v_predicted, &(v_n + a * dt)), "{h:?}");
        let (v, rho_1) = second_kick::<H, 2>(dt, rho, &k.half, 0.0, &r_m).unwrap();
        assert!(close(&v, &(v_n + a * dt)), "{h:?}: {v:?}");
        assert_eq!(rho_1, rho, "{h:?}");
    }

    /// A constant acceleration over kick–drift–kick: the drift velocity is `v + a Δt/2`, the
    /// predictor and the step's end `v + a Δt`, under every handling.
    #[test]
    fn verlet_kicks_under_a_constant_force_add_a_dt() {
        for_each_handling!(kicks_add_a_dt);
    }

    fn trapezoidal<H: DensityRule>(h: DensityHandling) {
        if !H::CONSERVATIVE {
            return;
        }
        let (v_n, rho_n, dt) = (Vector::<2>::new(0.3, -0.7), 1.5, 0.05);
        let (r0, m0) = (-0.4, Vector::<2>::new(1.0, 2.0));
        let (r1, m1) = (0.2, Vector::<2>::new(-3.0, 0.5));
        let k = first_kick::<H, 2>(dt, rho_n, &v_n, r0, &m0).unwrap();
        assert!((k.rho_predicted - (rho_n + dt * r0)).abs() < 1e-15);
        let (v, rho) = second_kick::<H, 2>(dt, 1.4, &k.half, r1, &m1).unwrap();
        let rho_exact = rho_n + 0.5 * dt * (r0 + r1);
        assert!((rho - rho_exact).abs() < 1e-15, "{h:?}: {rho}");
        let m_exact = v_n * rho_n + (m0 + m1) * (0.5 * dt);
        assert!(close(&(v * rho), &m_exact), "{h:?}: {v:?}");
    }

    /// With a mesh mass equation (`compressible`, `mesh_density`) the two kicks are the
    /// trapezoidal rule on mass and momentum: `ρ^{n+1} = ρ^n + Δt (R_ρ⁰ + R_ρ¹)/2`,
    /// `(ρv)^{n+1} = ρ^n v^n + Δt (R_m⁰ + R_m¹)/2`.
    #[test]
    fn conservative_verlet_kicks_are_trapezoidal_in_mass_and_momentum() {
        for_each_handling!(trapezoidal);
    }

    /// A density that is not positive before or after a kick: no kick.
    #[test]
    fn verlet_kicks_refuse_non_positive_densities() {
        let (v, m) = (Vector::<2>::zeros(), Vector::<2>::new(1.0, 0.0));
        type C = Compressible;
        assert!(first_kick::<C, 2>(0.1, 0.0, &v, 0.0, &m).is_none());
        assert!(first_kick::<C, 2>(0.1, 1.0, &v, -15.0, &m).is_none());
        assert!(second_kick::<C, 2>(0.1, 1.0, &(0.0, v), 0.0, &m).is_none());
        assert!(second_kick::<C, 2>(0.1, 1.0, &(1.0, v), -25.0, &m).is_none());
        assert!(second_kick::<VelocityForm, 2>(0.1, 0.0, &(1.0, v), 0.0, &m).is_none());
    }
}
