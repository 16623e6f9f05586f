//! Functionals of a probe's displacement history: its time mean, the period (crossings of the
//! mean, or a damped-sinusoid fit), the fitted centre and decay (and the decay a second way,
//! from the peaks), the amplitude kept per period, the energy drift per period, the settled
//! final value, and the wave speed between two probes.

use crate::case::FunctionalKind;

/// Trapezoid time mean of u(t).
fn time_mean(t: &[f64], u: &[f64]) -> f64 {
    t.windows(2)
        .zip(u.windows(2))
        .map(|(tw, uw)| 0.5 * (uw[0] + uw[1]) * (tw[1] - tw[0]))
        .sum::<f64>()
        / (t[t.len() - 1] - t[0])
}

/// Times at which `u` crosses its own time mean upwards, linearly interpolated.
fn up_crossings(t: &[f64], u: &[f64]) -> Vec<f64> {
    let mean = time_mean(t, u);
    (1..t.len())
        .filter(|&i| u[i - 1] < mean && u[i] >= mean)
        .map(|i| t[i - 1] + (mean - u[i - 1]) / (u[i] - u[i - 1]) * (t[i] - t[i - 1]))
        .collect()
}

/// The least-squares slope of y against x.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// The energy drift per `period` relative to the largest kinetic energy, from records
/// (t, total, kinetic); NaN with fewer than 3 finite records.
fn energy_drift(energy: &[[f64; 3]], period: f64) -> f64 {
    let finite: Vec<&[f64; 3]> = energy
        .iter()
        .filter(|e| e.iter().all(|x| x.is_finite()))
        .collect();
    let kinetic_max = finite.iter().fold(0.0f64, |m, e| m.max(e[2]));
    if finite.len() < 3 || finite.len() < energy.len() || kinetic_max <= 0.0 {
        return f64::NAN;
    }
    let t: Vec<f64> = finite.iter().map(|e| e[0]).collect();
    let total: Vec<f64> = finite.iter().map(|e| e[1]).collect();
    slope(&t, &total) * period / kinetic_max
}

/// Mean of the probe history (trapezoid); the period from crossings of the mean; the wave speed
/// `distance / lag` from each up-crossing at the first probe to the next at the second; the
/// energy drift from `energy`, records (t, total energy, kinetic energy) at the output times.
pub(super) fn functional_value(
    kind: FunctionalKind,
    history: &[(f64, f64, f64)],
    distance: f64,
    energy: &[[f64; 3]],
) -> f64 {
    if history.len() < 2 {
        return f64::NAN;
    }
    let t: Vec<f64> = history.iter().map(|h| h.0).collect();
    let u: Vec<f64> = history.iter().map(|h| h.1).collect();
    let mean = time_mean(&t, &u);
    match kind {
        FunctionalKind::MeanDisplacement => mean,
        FunctionalKind::Period => {
            let crossings: Vec<f64> = history
                .windows(2)
                .filter(|w| (w[0].1 - mean) * (w[1].1 - mean) < 0.0)
                .map(|w| w[0].0 + (mean - w[0].1) / (w[1].1 - w[0].1) * (w[1].0 - w[0].0))
                .collect();
            if crossings.len() < 2 {
                return f64::NAN;
            }
            2.0 * (crossings.last().unwrap() - crossings[0]) / (crossings.len() - 1) as f64
        }
        FunctionalKind::PeriodFit
        | FunctionalKind::CentreFit
        | FunctionalKind::DecayFit
        | FunctionalKind::AmplitudeKept
        | FunctionalKind::EnergyDrift => {
            match crate::analysis::oscillation::fit_damped_sinusoid(&t, &u) {
                Some(f) if f.periods >= crate::analysis::oscillation::MIN_PERIODS => match kind {
                    FunctionalKind::PeriodFit => f.period,
                    FunctionalKind::CentreFit => f.centre,
                    FunctionalKind::DecayFit => f.decay,
                    FunctionalKind::AmplitudeKept => (-f.decay * f.period).exp(),
                    _ => energy_drift(energy, f.period),
                },
                _ => f64::NAN,
            }
        }
        FunctionalKind::DecayPeaks => {
            crate::analysis::oscillation::peak_decay(&t, &u).unwrap_or(f64::NAN)
        }
        FunctionalKind::FinalDisplacement => {
            let (t_end, u_end) = (t[t.len() - 1], u[u.len() - 1]);
            let from = t[0] + 0.8 * (t_end - t[0]);
            let still = t
                .iter()
                .zip(&u)
                .filter(|(ti, _)| **ti >= from)
                .all(|(_, ui)| (ui - u_end).abs() <= crate::case::SETTLED_TOL * u_end.abs());
            if still {
                u_end
            } else {
                f64::NAN
            }
        }
        FunctionalKind::WaveSpeed => {
            let u2: Vec<f64> = history.iter().map(|h| h.2).collect();
            if !distance.is_finite() || u2.iter().any(|x| !x.is_finite()) {
                return f64::NAN;
            }
            let (c1, c2) = (up_crossings(&t, &u), up_crossings(&t, &u2));
            let lags: Vec<f64> = c1
                .iter()
                .filter_map(|a| c2.iter().find(|&&b| b > *a).map(|b| b - a))
                .collect();
            if lags.is_empty() {
                return f64::NAN;
            }
            distance / (lags.iter().sum::<f64>() / lags.len() as f64)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Functionals of synthetic probe histories: a sine about an offset, and the same sine
    /// delayed by d/c at a second probe d downstream.
    #[test]
    fn functionals_of_known_histories() {
        let (period, offset, c, d) = (0.2, -0.3, 40.0, 0.25);
        let w = 2.0 * std::f64::consts::PI / period;
        let history: Vec<(f64, f64, f64)> = (0..=4000)
            .map(|k| {
                let t = 0.8 * k as f64 / 4000.0;
                (t, offset + (w * t).sin(), offset + (w * (t - d / c)).sin())
            })
            .collect();
        let mean = functional_value(FunctionalKind::MeanDisplacement, &history, f64::NAN, &[]);
        assert!((mean - offset).abs() < 1e-6, "{mean}");
        let p = functional_value(FunctionalKind::Period, &history, f64::NAN, &[]);
        assert!((p - period).abs() < 1e-6, "{p}");
        // The fit: over 4 periods (0.8 s) exact; over one period (the first 0.2 s) refused.
        let pf = functional_value(FunctionalKind::PeriodFit, &history, f64::NAN, &[]);
        assert!((pf - period).abs() < 1e-8, "{pf}");
        let cf = functional_value(FunctionalKind::CentreFit, &history, f64::NAN, &[]);
        assert!((cf - offset).abs() < 1e-8, "{cf}");
        let short: Vec<_> = history.iter().take(1001).copied().collect();
        assert!(functional_value(FunctionalKind::PeriodFit, &short, f64::NAN, &[]).is_nan());
        // Undamped: no decay either way, the whole amplitude kept, and the energy drift of
        // records whose total falls by 1% of the largest kinetic energy per second is that
        // times the period.
        let decay = functional_value(FunctionalKind::DecayFit, &history, f64::NAN, &[]);
        assert!(decay.abs() < 1e-8, "{decay}");
        let peaks = functional_value(FunctionalKind::DecayPeaks, &history, f64::NAN, &[]);
        assert!(peaks.abs() < 1e-3, "{peaks}");
        let kept = functional_value(FunctionalKind::AmplitudeKept, &history, f64::NAN, &[]);
        assert!((kept - 1.0).abs() < 1e-8, "{kept}");
        let energy: Vec<[f64; 3]> = (0..=80)
            .map(|k| {
                let t = 0.01 * k as f64;
                [t, 3.0 - 0.02 * t, 2.0 * (w * t).sin().powi(2)]
            })
            .collect();
        let drift = functional_value(FunctionalKind::EnergyDrift, &history, f64::NAN, &energy);
        assert!((drift + 0.01 * period).abs() < 1e-9, "{drift}");
        let speed = functional_value(FunctionalKind::WaveSpeed, &history, d, &[]);
        assert!((speed - c).abs() < 1e-4 * c, "{speed}");
        // Without a second probe there is no speed.
        let single: Vec<_> = history.iter().map(|h| (h.0, h.1, f64::NAN)).collect();
        assert!(functional_value(FunctionalKind::WaveSpeed, &single, d, &[]).is_nan());
    }
}
