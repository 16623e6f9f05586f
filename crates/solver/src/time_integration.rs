//! Step 3, time integration (paper §3(1)): second-order Adams–Bashforth on advection and stress
//! divergence, explicit Euler on the body-force term.
//!
//! `U^{n+1} = U^n + Δt_n (β0 R^n + β1 R^{n−1}) + Δt_n S^n`, with the variable-step coefficients
//! `β0 = 1 + r/2`, `β1 = −r/2`, `r = Δt_n / Δt_{n−1}`; forward Euler (`β0 = 1`, `β1 = 0`) on the
//! first step.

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
