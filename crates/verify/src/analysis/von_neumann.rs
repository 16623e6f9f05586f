//! Linear (von Neumann) stability of the scheme's step for an elastic wave about rest.
//!
//! Linearised about v = 0 and F = I, one step of the scheme for a Fourier mode is, with the
//! velocity `a`, the stress scaled by the impedance `b = σ/(ρc)`, `w = i C s` and `δ = κ C d`:
//!
//! ```text
//!   a^{n+1} = a^n + (3/2) R^n − (1/2) R^{n−1},   R^n = w b^n − δ a^n    (AB2 on the mesh)
//!   b^{n+1} = b^n + w a^{n+1}                                          (markers: F from ∇v^{n+1})
//! ```
//!
//! `C = c Δt / h` is the Courant number on the P-wave speed c. The stress force and the markers'
//! velocity gradient are both central differences, so `s = sin θ` in 1D and `s = |(sin θx,
//! sin θy)|` for the 2D P wave (`(c_s/c_p)|·|` for the S wave). The Rusanov flux adds `δ` with
//! `d = Σ_axes (1 − cos θ)`, `κ = 1` for `advective_plus_sound` and `κ = 0` for `advective` (its
//! speed |v| vanishes at rest: no damping at all). The marker → mesh transfer and the
//! interpolation back are taken as exact (symbol 1): the prediction is for the mesh operator,
//! not for the filtering of the transfer. Density handling and the F update (Cayley or explicit
//! Euler) agree to first order, so they share one prediction. With `g` the growth of a mode per
//! step, `(A, B) g^n` solves
//!
//! ```text
//!   2g³ − (4 + 3(w² − δ)) g² + (2 − 4δ + w²) g + δ = 0.
//! ```
//!
//! Without damping (δ = 0) the non-trivial roots have `|g|² = 1 − C²s²/2` while they are
//! complex: the AB2 velocity update does damp this split scheme (energy per step falls by about
//! C²s²/2), and the roots turn real, one reaching −1 at C s = √2. Hence the limits C = √2 (1D)
//! and C = 1 (2D, |s| ≤ √2) with the default `advective` Rusanov speed; with
//! `advective_plus_sound` the damping itself limits the step (AB2 is stable on the negative real
//! axis to −1 only): C = 1/2 (1D) and 1/4 (2D).

use nalgebra::Matrix3;

/// Largest |g| over the three roots for given `w² = −(C s)²` and `δ`.
pub fn growth(cs: f64, delta: f64) -> f64 {
    roots(cs, delta)
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// The physical root for a resolved wave: of largest modulus, with arg(g) ≥ 0 (the wave's
/// phase advance per step; the exact one is C s for s = θ small).
pub fn principal_root(cs: f64, delta: f64) -> nalgebra::Complex<f64> {
    roots(cs, delta)
        .iter()
        .map(|z| if z.im < 0.0 { z.conj() } else { *z })
        .fold(nalgebra::Complex::new(0.0, 0.0), |a, z| {
            if z.norm() > a.norm() {
                z
            } else {
                a
            }
        })
}

fn roots(cs: f64, delta: f64) -> [nalgebra::Complex<f64>; 3] {
    let w2 = -cs * cs;
    // Monic companion matrix of g³ + p g² + q g + r.
    let p = -(4.0 + 3.0 * (w2 - delta)) / 2.0;
    let q = (2.0 - 4.0 * delta + w2) / 2.0;
    let r = delta / 2.0;
    let m = Matrix3::new(0.0, 0.0, -r, 1.0, 0.0, -q, 0.0, 1.0, -p);
    let e = m.complex_eigenvalues();
    [e[0], e[1], e[2]]
}

/// Which operator a prediction is for.
#[derive(Clone, Copy, Debug)]
pub struct Operator {
    /// Dimension (1 or 2; 2 scans the P and S branches).
    pub dimension: usize,
    /// Rusanov damping κ (0 or 1).
    pub kappa: f64,
    /// c_s / c_p (2D only).
    pub shear_ratio: f64,
}

/// Largest growth per step over all resolvable wave numbers at Courant number `c`.
pub fn max_growth(op: &Operator, c: f64) -> f64 {
    const N: usize = 64;
    let theta = |k: usize| std::f64::consts::PI * k as f64 / N as f64;
    let mut worst = 0.0f64;
    match op.dimension {
        1 => {
            for k in 1..=N {
                let t = theta(k);
                worst = worst.max(growth(c * t.sin().abs(), op.kappa * c * (1.0 - t.cos())));
            }
        }
        _ => {
            for i in 0..=N {
                for j in 0..=N {
                    if i + j == 0 {
                        continue;
                    }
                    let (tx, ty) = (theta(i), theta(j));
                    let s = (tx.sin().powi(2) + ty.sin().powi(2)).sqrt();
                    let d = (1.0 - tx.cos()) + (1.0 - ty.cos());
                    for ratio in [1.0, op.shear_ratio] {
                        worst = worst.max(growth(c * ratio * s, op.kappa * c * d));
                    }
                }
            }
        }
    }
    worst
}

/// The largest Courant number with every mode's growth at most `1 + tol`: the first failure
/// scanning C upward from 0 in steps of 0.01 (growth need not be monotone in C), refined by
/// bisection to 1e-4; `c_max` if none up to it.
pub fn max_stable_courant(op: &Operator, tol: f64, c_max: f64) -> f64 {
    let fails = |c: f64| max_growth(op, c) > 1.0 + tol;
    let mut c = 0.0;
    while c < c_max {
        let next = c + 1e-2;
        if fails(next) {
            let (mut lo, mut hi) = (c, next);
            while hi - lo > 1e-4 {
                let mid = 0.5 * (lo + hi);
                if fails(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return lo;
        }
        c = next;
    }
    c_max
}

/// What the linear analysis predicts for one resolved Fourier mode under the AB2 step: its
/// decay rate λ = −ln|g|/Δt and its frequency arg(g)/Δt, from the principal root `g` with the
/// central-difference symbol `s = sin θ` (θ = k h) at Courant number `C = c Δt / h`, and the
/// Rusanov damping κ (0 for `advective`).
///
/// The decay's leading term, λ ≈ ω² Δt / 4 for κ = 0, comes from `|g|² = 1 − C²s²/2` and needs
/// only `s² = θ²(1 + O(θ²))`, so it holds for any consistent pair of gradient and force (the
/// B-spline kernel with its adjoint as well as central differences) to a relative O(θ²). The
/// frequency's error is the central differences' dispersion (−θ²/6); another kernel's differs at
/// that order, which is second order and, on the suite's resolved waves, below a hundredth of the
/// decay's contribution to a field error.
#[derive(Clone, Copy, Debug)]
pub struct ModeForecast {
    /// λ (1/s): the mode's amplitude falls as e^(−λt).
    pub decay_rate: f64,
    /// ω of the discrete mode (rad/s).
    pub frequency: f64,
}

/// The forecast for a mode of angle `theta = k h` at Courant number `courant`, damping `kappa`,
/// step `dt` (s).
pub fn resolved_mode(courant: f64, theta: f64, kappa: f64, dt: f64) -> ModeForecast {
    let g = principal_root(courant * theta.sin(), kappa * courant * (1.0 - theta.cos()));
    ModeForecast {
        decay_rate: -g.norm().ln() / dt,
        frequency: g.arg() / dt,
    }
}

impl ModeForecast {
    /// The relative L2 error at time `t` of a travelling mode of exact frequency `omega`: the RMS
    /// over a wavelength of the difference of the two sines, over the amplitude,
    /// `|e^(−λt + i(ω_h − ω)t) − 1| / √2`.
    pub fn travelling_error(&self, omega: f64, t: f64) -> f64 {
        let a = (-self.decay_rate * t).exp();
        let dphi = (self.frequency - omega) * t;
        (a * dphi.cos() - 1.0).hypot(a * dphi.sin()) / std::f64::consts::SQRT_2
    }

    /// The relative L2 error at time `t` of a standing mode whose time factor is
    /// `cos(ωt + phase)`: `|e^(−λt) cos(ω_h t + phase) − cos(ωt + phase)| / √2`.
    pub fn standing_error(&self, omega: f64, phase: f64, t: f64) -> f64 {
        let a = (-self.decay_rate * t).exp();
        (a * (self.frequency * t + phase).cos() - (omega * t + phase).cos()).abs()
            / std::f64::consts::SQRT_2
    }
}

/// The RMS over `times` of `error(t)` as the harness's time-integrated measures take it
/// (trapezoid from t = 0, where the error is zero, divided by the last time).
pub fn time_rms(times: &[f64], error: impl Fn(f64) -> f64) -> f64 {
    let (mut acc, mut prev) = (0.0, (0.0, 0.0));
    for &t in times {
        let e = error(t);
        acc += 0.5 * (prev.1 * prev.1 + e * e) * (t - prev.0);
        prev = (t, e);
    }
    (acc / prev.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resolved_mode_decays_at_omega_squared_dt_over_four() {
        // |g|² = 1 − C²s²/2 gives λ = ω²Δt/4 (1 + O(θ²)) with κ = 0, and the dispersion of
        // central differences gives ω_h = ω (1 − θ²/6 + O(θ⁴, C²θ²)).
        let (c, h, courant) = (36.7, 1.0 / 128.0, 0.3);
        let k = 2.0 * std::f64::consts::PI;
        let dt = courant * h / c;
        let f = resolved_mode(courant, k * h, 0.0, dt);
        let omega = c * k;
        let leading = omega * omega * dt / 4.0;
        assert!(
            (f.decay_rate / leading - 1.0).abs() < 5e-3,
            "{f:?} vs {leading}"
        );
        let theta = k * h;
        assert!(
            (f.frequency / omega - 1.0 + theta * theta / 6.0).abs() < 2e-4,
            "{f:?}"
        );
    }

    #[test]
    fn time_rms_of_a_constant_error_is_that_error_weighted_by_the_first_interval() {
        // Zero at t = 0, e after: the trapezoid gives e²(T − t1/2)/T.
        let times = [0.25, 0.5, 0.75, 1.0];
        let rms = time_rms(&times, |_| 2.0);
        assert!((rms - (4.0f64 * (1.0 - 0.125)).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn undamped_complex_roots_have_the_closed_form_modulus() {
        for cs in [0.1, 0.3, 0.7] {
            let g = growth(cs, 0.0);
            let expected = (1.0 - cs * cs / 2.0).sqrt();
            assert!(
                (g - expected).abs() < 1e-12,
                "C s = {cs}: {g} vs {expected}"
            );
        }
    }

    #[test]
    fn limits_have_their_closed_forms() {
        // Undamped: the real root −(3q − 4 + √(9q² − 16q))/4 reaches −1 at q = (C s)² = 2, so
        // C = √2 in 1D (s ≤ 1) and C = 1 in 2D (|s| ≤ √2). Rusanov on the sound speed: AB2 on
        // the real axis is stable to z = −1, δ = C d ≤ 2C (1D) or 4C (2D): C = 1/2 and 1/4.
        let cases = [
            (1, 0.0, 2f64.sqrt()),
            (2, 0.0, 1.0),
            (1, 1.0, 0.5),
            (2, 1.0, 0.25),
        ];
        for (dimension, kappa, expected) in cases {
            let op = Operator {
                dimension,
                kappa,
                shear_ratio: 0.5,
            };
            let c = max_stable_courant(&op, 1e-6, 3.0);
            assert!(
                (c - expected).abs() < 2e-3,
                "{dimension}D κ = {kappa}: {c} vs {expected}"
            );
        }
    }

    #[test]
    fn no_wave_no_damping_is_neutral() {
        assert!((growth(0.0, 0.0) - 1.0).abs() < 1e-7);
    }

    #[test]
    fn a_step_matches_the_roots() {
        // Iterate the recurrence itself and compare the asymptotic growth with the largest root.
        // Complex arithmetic by hand, w = i cs.
        let (cs, delta) = (1.3, 0.2);
        let (mut ar, mut ai, mut br, mut bi, mut rpr, mut rpi) =
            (1.0f64, 0.0f64, 0.3f64, 0.0f64, 0.0f64, 0.0f64);
        let mut norms = Vec::new();
        for _ in 0..400 {
            // R = i cs b − δ a
            let (rr, ri) = (-cs * bi - delta * ar, cs * br - delta * ai);
            let (nar, nai) = (ar + 1.5 * rr - 0.5 * rpr, ai + 1.5 * ri - 0.5 * rpi);
            let (nbr, nbi) = (br - cs * nai, bi + cs * nar);
            (ar, ai, br, bi, rpr, rpi) = (nar, nai, nbr, nbi, rr, ri);
            norms.push((ar * ar + ai * ai + br * br + bi * bi).sqrt());
        }
        let measured = (norms[399] / norms[299]).powf(0.01);
        let predicted = growth(cs, delta);
        assert!(
            (measured - predicted).abs() < 1e-3 * predicted,
            "{measured} vs {predicted}"
        );
    }
}
