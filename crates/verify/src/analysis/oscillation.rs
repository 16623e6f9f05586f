//! Functionals of an oscillation without window bias: a least-squares fit of a damped sinusoid
//! about a centre,
//!
//! ```text
//! u(t) ≈ c + e^{−λ (t − t0)} (a cos ω(t − t0) + b sin ω(t − t0)),
//! ```
//!
//! to a probe history. The model is linear in (c, a, b) for given (ω, λ), so the fit minimises
//! the projected residual over (ω, λ) alone (variable projection, Golub & Pereyra 1973) with a
//! Nelder–Mead search started from the spacing of the history's mean crossings. The period, the
//! centre (the static position an undamped or damped oscillation settles to) and the damping
//! rate come from the whole history at once, so no window edge biases them, and the fit's RMS
//! residual says how well the model describes the motion. Our choice: a fit over the run's own
//! motion rather than crossings or a trapezoid mean over a window fixed from a reference period.

use serde::Serialize;

/// The fitted oscillation.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct OscillationFit {
    /// Centre c (the probe's units).
    pub centre: f64,
    /// Amplitude sqrt(a² + b²) at the first sample.
    pub amplitude: f64,
    /// Angular frequency ω (rad/s).
    pub omega: f64,
    /// Period 2π/ω (s).
    pub period: f64,
    /// Decay rate λ (1/s); positive means damped.
    pub decay: f64,
    /// RMS residual over the amplitude.
    pub residual: f64,
    /// How many fitted periods the history spans.
    pub periods: f64,
}

/// Fewest periods of its own motion a history must span for the fit to be reported.
pub const MIN_PERIODS: f64 = 3.0;

/// The linear least-squares part: for (ω, λ), the best (c, a, b) and the residual sum of
/// squares.
fn project(t: &[f64], u: &[f64], omega: f64, decay: f64) -> ([f64; 3], f64) {
    let t0 = t[0];
    let mut ata = [[0.0f64; 3]; 3];
    let mut atb = [0.0f64; 3];
    for (&ti, &ui) in t.iter().zip(u) {
        let s = ti - t0;
        let e = (-decay * s).exp();
        let row = [1.0, e * (omega * s).cos(), e * (omega * s).sin()];
        for i in 0..3 {
            atb[i] += row[i] * ui;
            for j in 0..3 {
                ata[i][j] += row[i] * row[j];
            }
        }
    }
    let Some(x) = solve3(ata, atb) else {
        return ([f64::NAN; 3], f64::INFINITY);
    };
    let mut rss = 0.0;
    for (&ti, &ui) in t.iter().zip(u) {
        let s = ti - t0;
        let e = (-decay * s).exp();
        let r = ui - x[0] - e * (x[1] * (omega * s).cos() + x[2] * (omega * s).sin());
        rss += r * r;
    }
    (x, rss)
}

/// Solves a 3×3 system by Gaussian elimination with partial pivoting; None if singular.
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    let scale = a.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    for col in 0..3 {
        let p = (col..3).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[p][col].abs() <= 1e-14 * scale {
            return None;
        }
        a.swap(col, p);
        b.swap(col, p);
        for r in col + 1..3 {
            let f = a[r][col] / a[col][col];
            for c in col..3 {
                a[r][c] -= f * a[col][c];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let s: f64 = (r + 1..3).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

/// A first guess of ω from the mean spacing of crossings of the history's mean.
fn crossing_omega(t: &[f64], u: &[f64]) -> Option<f64> {
    let mean = u.iter().sum::<f64>() / u.len() as f64;
    let crossings: Vec<f64> = (1..u.len())
        .filter(|&i| (u[i - 1] - mean) * (u[i] - mean) < 0.0)
        .map(|i| t[i - 1] + (mean - u[i - 1]) / (u[i] - u[i - 1]) * (t[i] - t[i - 1]))
        .collect();
    if crossings.len() < 2 {
        return None;
    }
    let half = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    Some(std::f64::consts::PI / half)
}

/// Minimises `f` over two variables by Nelder–Mead from `x0` with initial steps `step`.
fn nelder_mead(f: &dyn Fn([f64; 2]) -> f64, x0: [f64; 2], step: [f64; 2]) -> [f64; 2] {
    let mut s = [x0, [x0[0] + step[0], x0[1]], [x0[0], x0[1] + step[1]]];
    let mut v = s.map(f);
    for _ in 0..400 {
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
        s = idx.map(|i| s[i]);
        v = idx.map(|i| v[i]);
        let spread = (s[2][0] - s[0][0]).abs() / step[0].abs().max(1e-300)
            + (s[2][1] - s[0][1]).abs() / step[1].abs().max(1e-300);
        if spread < 1e-10 {
            break;
        }
        let c = [(s[0][0] + s[1][0]) / 2.0, (s[0][1] + s[1][1]) / 2.0];
        let at = |k: f64| [c[0] + k * (s[2][0] - c[0]), c[1] + k * (s[2][1] - c[1])];
        let r = at(-1.0);
        let fr = f(r);
        if fr < v[0] {
            let e = at(-2.0);
            let fe = f(e);
            (s[2], v[2]) = if fe < fr { (e, fe) } else { (r, fr) };
        } else if fr < v[1] {
            (s[2], v[2]) = (r, fr);
        } else {
            let k = if fr < v[2] { -0.5 } else { 0.5 };
            let cpt = at(k);
            let fc = f(cpt);
            if fc < v[2].min(fr) {
                (s[2], v[2]) = (cpt, fc);
            } else {
                for i in 1..3 {
                    s[i] = [(s[0][0] + s[i][0]) / 2.0, (s[0][1] + s[i][1]) / 2.0];
                    v[i] = f(s[i]);
                }
            }
        }
    }
    let best = (0..3).min_by(|&i, &j| v[i].total_cmp(&v[j])).unwrap_or(0);
    s[best]
}

/// Fits a damped sinusoid about a centre to the history (t, u) (at least 8 samples, t
/// increasing). None when the history does not oscillate (fewer than two mean crossings) or the
/// fit is degenerate. The caller decides whether [`OscillationFit::periods`] is enough
/// ([`MIN_PERIODS`]).
pub fn fit_damped_sinusoid(t: &[f64], u: &[f64]) -> Option<OscillationFit> {
    if t.len() < 8 || t.len() != u.len() || u.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let span = t[t.len() - 1] - t[0];
    let w0 = crossing_omega(t, u)?;
    // Scaled variables: ω/w0 and λ/w0, so that both steps are O(0.05).
    let cost = |p: [f64; 2]| {
        if p[0] <= 0.0 {
            return f64::INFINITY;
        }
        project(t, u, p[0] * w0, p[1] * w0).1
    };
    let mut best = [1.0, 0.0];
    let mut best_cost = cost(best);
    // A few starts around the crossing estimate guard against a neighbouring local minimum.
    for start in [0.9, 1.0, 1.1] {
        let p = nelder_mead(&cost, [start, 0.0], [0.05, 0.02]);
        let c = cost(p);
        if c < best_cost {
            (best, best_cost) = (p, c);
        }
    }
    let (omega, decay) = (best[0] * w0, best[1] * w0);
    let (x, rss) = project(t, u, omega, decay);
    let amplitude = x[1].hypot(x[2]);
    if !(amplitude > 0.0 && omega.is_finite() && x[0].is_finite()) {
        return None;
    }
    let period = 2.0 * std::f64::consts::PI / omega;
    Some(OscillationFit {
        centre: x[0],
        amplitude,
        omega,
        period,
        decay,
        residual: (rss / t.len() as f64).sqrt() / amplitude,
        periods: span / period,
    })
}

/// The decay rate of an oscillation from its swings, a second way beside the fit: the extreme
/// of each whole half-cycle between successive crossings of the history's mean, the swing
/// `|u_{k+1} − u_k|` between successive extremes at the mean of their times, and λ minus the
/// least-squares slope of ln(swing) against that time. Exact for a damped sinusoid about a fixed
/// centre (its swings fall as `e^{−λt}` wherever the centre is), and free of the fit's model.
/// None with fewer than 3 swings.
pub fn peak_decay(t: &[f64], u: &[f64]) -> Option<f64> {
    if t.len() != u.len() || u.iter().any(|x| !x.is_finite()) || u.is_empty() {
        return None;
    }
    let mean = u.iter().sum::<f64>() / u.len() as f64;
    let crossings: Vec<usize> = (1..u.len())
        .filter(|&i| (u[i - 1] - mean) * (u[i] - mean) < 0.0)
        .collect();
    // The extreme of each whole half-cycle (the parts before the first crossing and after the
    // last are not whole).
    let extremes: Vec<(f64, f64)> = crossings
        .windows(2)
        .filter_map(|w| {
            (w[0]..w[1])
                .max_by(|&i, &j| (u[i] - mean).abs().total_cmp(&(u[j] - mean).abs()))
                .map(|i| (t[i], u[i]))
        })
        .collect();
    let (times, logs): (Vec<f64>, Vec<f64>) = extremes
        .windows(2)
        .filter_map(|w| {
            let swing = (w[1].1 - w[0].1).abs();
            (swing > 0.0).then(|| (0.5 * (w[0].0 + w[1].0), swing.ln()))
        })
        .unzip();
    if times.len() < 3 {
        return None;
    }
    let n = times.len() as f64;
    let (mt, ml) = (times.iter().sum::<f64>() / n, logs.iter().sum::<f64>() / n);
    let sxy: f64 = times
        .iter()
        .zip(&logs)
        .map(|(a, b)| (a - mt) * (b - ml))
        .sum();
    let sxx: f64 = times.iter().map(|a| (a - mt) * (a - mt)).sum();
    Some(-sxy / sxx)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn history(n: usize, span: f64, f: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<f64>) {
        (0..n)
            .map(|k| {
                let t = span * k as f64 / (n - 1) as f64;
                (t, f(t))
            })
            .unzip()
    }

    /// A damped sinusoid over 3.3 periods that starts at its lowest point (as a beam released
    /// under a suddenly applied load does): centre, period and decay to 1e-8, residual ~0. The
    /// trapezoid mean over the same window is biased by the partial period.
    #[test]
    fn recovers_a_damped_sinusoid_exactly() {
        let (c, a, period, decay) = (-0.0134, 0.012, 0.2, 0.8);
        let w = 2.0 * std::f64::consts::PI / period;
        let (t, u) = history(3000, 3.3 * period, |t| {
            c - a * (-decay * t).exp() * (w * t).cos()
        });
        let fit = fit_damped_sinusoid(&t, &u).unwrap();
        assert!((fit.centre - c).abs() < 1e-8 * a, "{fit:?}");
        assert!((fit.period / period - 1.0).abs() < 1e-8, "{fit:?}");
        assert!((fit.decay - decay).abs() < 1e-6, "{fit:?}");
        assert!(fit.residual < 1e-8 && (fit.periods - 3.3).abs() < 1e-6);
        let mean = u.iter().sum::<f64>() / u.len() as f64;
        assert!(
            (mean - c).abs() > 1e-3 * a,
            "the window mean should be biased here"
        );
    }

    /// Noise of 2% of the amplitude: the fit stays within a fraction of a percent and reports
    /// the noise level as its residual.
    #[test]
    fn noisy_history_is_fitted_with_its_residual() {
        let (c, a, period) = (0.5, 1.0, 1.7);
        let w = 2.0 * std::f64::consts::PI / period;
        let mut state = 12345u64;
        let mut noise = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.04 * 3f64.sqrt()
        };
        let (t, u0) = history(4000, 4.2 * period, |t| c + a * (w * t + 0.3).sin());
        let u: Vec<f64> = u0.iter().map(|x| x + noise()).collect();
        let fit = fit_damped_sinusoid(&t, &u).unwrap();
        assert!((fit.period / period - 1.0).abs() < 1e-3, "{fit:?}");
        assert!((fit.centre - c).abs() < 2e-3, "{fit:?}");
        assert!((fit.residual - 0.02).abs() < 0.003, "{fit:?}");
    }

    /// The decay from the swings agrees with the fit on a damped sinusoid about an offset
    /// centre (the history's mean is not the centre), is ~0 for an undamped one and negative for
    /// a growing one; a ramp has none.
    #[test]
    fn peak_decay_measures_the_decay_a_second_way() {
        let (c, a, period) = (-0.0134, 0.012, 0.2);
        let w = 2.0 * std::f64::consts::PI / period;
        for decay in [0.8, 0.0, -0.3] {
            let (t, u) = history(6000, 6.3 * period, |t| {
                c - a * (-decay * t).exp() * (w * t).cos()
            });
            let fitted = fit_damped_sinusoid(&t, &u).unwrap().decay;
            let peaks = peak_decay(&t, &u).unwrap();
            // One sample in 950 per period: the extremes' values are exact to ~(π/950)² a.
            assert!((peaks - decay).abs() < 1e-3 * w, "{decay}: {peaks}");
            assert!(
                (peaks - fitted).abs() < 1e-3 * w,
                "{decay}: {peaks} {fitted}"
            );
        }
        let (t, u) = history(100, 1.0, |t| 2.0 * t);
        assert!(peak_decay(&t, &u).is_none());
    }

    /// Not an oscillation: no fit.
    #[test]
    fn a_ramp_has_no_fit() {
        let (t, u) = history(100, 1.0, |t| 2.0 * t);
        assert!(fit_damped_sinusoid(&t, &u).is_none());
    }
}
