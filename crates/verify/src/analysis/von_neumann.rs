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

#[cfg(test)]
mod tests {
    use super::*;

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
