//! Observed orders, Richardson extrapolation, the Grid Convergence Index, and gate verdicts.

pub mod oscillation;
pub mod von_neumann;

use serde::Serialize;

/// Pairwise observed orders `p_i = ln(e_i / e_{i+1}) / ln(h_i / h_{i+1})`.
pub fn pairwise_orders(h: &[f64], e: &[f64]) -> Vec<f64> {
    h.windows(2)
        .zip(e.windows(2))
        .map(|(h, e)| (e[0] / e[1]).ln() / (h[0] / h[1]).ln())
        .collect()
}

/// Least-squares slope of ln e against ln h over the last (finest) `k` levels.
pub fn fitted_order(h: &[f64], e: &[f64], k: usize) -> f64 {
    let n = h.len();
    let k = k.min(n);
    let (xs, ys): (Vec<f64>, Vec<f64>) = (n - k..n).map(|i| (h[i].ln(), e[i].ln())).unzip();
    let mx = xs.iter().sum::<f64>() / k as f64;
    let my = ys.iter().sum::<f64>() / k as f64;
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

/// Richardson extrapolation and GCI (Roache 1998) from the three finest levels of a functional.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Gci {
    /// Observed order `p = ln|(f3 − f2)/(f2 − f1)| / ln r` (f1 finest).
    pub order: f64,
    /// Extrapolated value `f1 + (f1 − f2)/(r^p − 1)`.
    pub extrapolated: f64,
    /// Fine-grid GCI `F_s |(f1 − f2)/f1| / (r^p − 1)`, F_s = 1.25.
    pub gci_fine: f64,
    /// Coarse-grid GCI (same with f2, f3).
    pub gci_coarse: f64,
    /// Asymptotic-range ratio `GCI_coarse / (r^p GCI_fine)`; near 1 in the asymptotic range.
    pub asymptotic_ratio: f64,
}

/// GCI from the three finest levels, values and mesh sizes ordered coarse → fine. With a
/// constant ratio r the order is `ln|(f3 − f2)/(f2 − f1)| / ln r`; with `r21 = h2/h1 ≠
/// r32 = h3/h2` it is the fixed point of `p = |ln|ε32/ε21| + ln((r21^p − s)/(r32^p − s))| /
/// ln r21`, `s = sign(ε32/ε21)` (Celik et al. 2008, the ASME procedure built on Roache's GCI).
pub fn gci(values: &[f64], h: &[f64]) -> Option<Gci> {
    if values.len() < 3 || h.len() != values.len() {
        return None;
    }
    let n = values.len();
    let (f3, f2, f1) = (values[n - 3], values[n - 2], values[n - 1]);
    let (r21, r32) = (h[n - 2] / h[n - 1], h[n - 3] / h[n - 2]);
    let (e21, e32) = (f2 - f1, f3 - f2);
    if e21 == 0.0 || e32 == 0.0 || !(r21 > 1.0 && r32 > 1.0) {
        return None;
    }
    let sign = (e32 / e21).signum();
    let base = (e32 / e21).abs().ln();
    let mut order = base.abs() / r21.ln();
    for _ in 0..100 {
        let q = ((r21.powf(order) - sign) / (r32.powf(order) - sign)).ln();
        let next = (base + q).abs() / r21.ln();
        if !next.is_finite() {
            return None;
        }
        let done = (next - order).abs() < 1e-12 * next.max(1.0);
        order = next;
        if done {
            break;
        }
    }
    let (rp21, rp32) = (r21.powf(order), r32.powf(order));
    let fs = 1.25;
    let gci_fine = fs * (e21 / f1).abs() / (rp21 - 1.0);
    let gci_coarse = fs * (e32 / f2).abs() / (rp32 - 1.0);
    Some(Gci {
        order,
        extrapolated: f1 + (f1 - f2) / (rp21 - 1.0),
        gci_fine,
        gci_coarse,
        asymptotic_ratio: gci_coarse / (rp21 * gci_fine),
    })
}

/// A gate's outcome.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Met.
    Pass,
    /// Not met.
    Fail,
    /// Cannot be decided: not in the asymptotic range, errors at round-off, or too few levels.
    Inconclusive,
    /// Not met, as the gate's `known_failure` says (xfail): does not fail `--gate`, fails
    /// `--strict`.
    KnownFailure,
    /// A known failure that now passes (xpass): promote it (remove `known_failure`). Fails
    /// `--strict`.
    UnexpectedPass,
    /// The gated variant or its levels did not run (not in this suite, or interrupted). Fails
    /// `--gate`.
    NotRun,
}

impl Verdict {
    /// The word in tables.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "FAIL",
            Verdict::Inconclusive => "inconclusive",
            Verdict::KnownFailure => "known failure",
            Verdict::UnexpectedPass => "UNEXPECTED PASS",
            Verdict::NotRun => "NOT RUN",
        }
    }

    /// Whether `--gate` fails on it (`strict`: `--strict`, which also fails on inconclusive
    /// verdicts, known failures and unexpected passes).
    pub fn fails_gate(self, strict: bool) -> bool {
        match self {
            Verdict::Pass => false,
            Verdict::Fail | Verdict::NotRun => true,
            Verdict::Inconclusive | Verdict::KnownFailure | Verdict::UnexpectedPass => strict,
        }
    }

    /// The verdict of a gate marked as a known failure, from the verdict its check gave.
    pub fn as_known_failure(self) -> Verdict {
        match self {
            Verdict::Fail => Verdict::KnownFailure,
            Verdict::Pass => Verdict::UnexpectedPass,
            other => other,
        }
    }
}

/// Decides an order gate: the fitted order over the finest `k` levels against `threshold`
/// (the gate's expected order minus its tolerance).
///
/// - a non-finite error: fail;
/// - fewer than three levels: inconclusive (the asymptotic range cannot be checked);
/// - errors at round-off (relative error below 1e-12 on the finest level): inconclusive;
/// - every pairwise order within the fit below the threshold: fail (however spread);
/// - pairwise orders within the fit spread by more than `spread`: inconclusive, the levels are
///   not in one asymptotic regime and more levels are needed;
/// - fitted order ≥ threshold: pass; otherwise fail.
pub fn order_verdict(
    h: &[f64],
    e: &[f64],
    k: usize,
    threshold: f64,
    spread: f64,
) -> (Verdict, f64, String) {
    if e.iter().any(|x| !x.is_finite()) {
        return (
            Verdict::Fail,
            f64::NAN,
            "a level has a non-finite error".into(),
        );
    }
    if e.len() < 3 {
        return (
            Verdict::Inconclusive,
            f64::NAN,
            format!(
                "{} level(s): at least three are needed to check the asymptotic range",
                e.len()
            ),
        );
    }
    if *e.last().unwrap() < 1e-12 {
        return (
            Verdict::Inconclusive,
            f64::NAN,
            "errors at round-off".into(),
        );
    }
    let k = k.clamp(3, e.len());
    let p = fitted_order(h, e, k);
    let n = e.len();
    let pw = pairwise_orders(&h[n - k..], &e[n - k..]);
    let (lo, hi) = pw
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if hi < threshold {
        (
            Verdict::Fail,
            p,
            format!(
                "fitted order {p:.2} < {threshold:.2}; every pairwise order below it ({pw:.2?})"
            ),
        )
    } else if hi - lo > spread {
        (
            Verdict::Inconclusive,
            p,
            format!("pre-asymptotic: pairwise orders {pw:.2?} spread by {:.2} > {spread:.2}; more levels are needed (fitted {p:.2}, threshold {threshold:.2})", hi - lo),
        )
    } else if p >= threshold {
        (
            Verdict::Pass,
            p,
            format!("fitted order {p:.2} >= {threshold:.2} (pairwise {pw:.2?})"),
        )
    } else {
        (
            Verdict::Fail,
            p,
            format!("fitted order {p:.2} < {threshold:.2} (pairwise {pw:.2?})"),
        )
    }
}

/// One sentence on how a sequence of errors behaves under refinement, for the report.
pub fn describe_convergence(h: &[f64], e: &[f64]) -> String {
    if e.len() < 2 || e.iter().any(|x| !x.is_finite()) {
        return "not enough finite levels to judge".into();
    }
    let p = fitted_order(h, e, e.len().min(3));
    let pw = pairwise_orders(h, e);
    let last = *pw.last().unwrap();
    if last < 0.3 {
        format!(
            "does not converge: the error levels off near {:.2e} (finest pairwise order {last:.2}), a non-zero limit",
            e.last().unwrap()
        )
    } else {
        format!("converges at observed order {p:.2} (finest pair {last:.2})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_of_a_known_power_law() {
        let h = [0.1, 0.05, 0.025, 0.0125];
        let e: Vec<f64> = h.iter().map(|h: &f64| 3.0 * h.powi(2)).collect();
        for p in pairwise_orders(&h, &e) {
            assert!((p - 2.0).abs() < 1e-12);
        }
        assert!((fitted_order(&h, &e, 3) - 2.0).abs() < 1e-12);
        assert_eq!(order_verdict(&h, &e, 3, 1.8, 0.4).0, Verdict::Pass);
        assert_eq!(order_verdict(&h, &e, 3, 2.8, 0.4).0, Verdict::Fail);
        // Two levels cannot show the asymptotic range.
        assert_eq!(
            order_verdict(&h[2..], &e[2..], 3, 1.8, 0.4).0,
            Verdict::Inconclusive
        );
    }

    /// Pairwise orders 0.4 and 1.6 fit to ~1.0: pre-asymptotic, not a pass of a first-order
    /// gate; held to second order, both pairs are below the threshold: a failure.
    #[test]
    fn spread_orders_are_inconclusive() {
        let h = [0.1, 0.05, 0.025];
        let e = [
            1.0,
            1.0 / 2f64.powf(0.4),
            1.0 / 2f64.powf(0.4) / 2f64.powf(1.6),
        ];
        let (v, p, d) = order_verdict(&h, &e, 3, 0.8, 0.4);
        assert!((p - 1.0).abs() < 1e-12);
        assert_eq!(v, Verdict::Inconclusive, "{d}");
        assert_eq!(order_verdict(&h, &e, 3, 1.8, 0.4).0, Verdict::Fail);
        // Known failures: a failing check is expected, a passing one is reported.
        assert_eq!(Verdict::Fail.as_known_failure(), Verdict::KnownFailure);
        assert_eq!(Verdict::Pass.as_known_failure(), Verdict::UnexpectedPass);
        assert!(!Verdict::KnownFailure.fails_gate(false));
        assert!(Verdict::KnownFailure.fails_gate(true));
        assert!(Verdict::NotRun.fails_gate(false));
        assert!(Verdict::Inconclusive.fails_gate(true) && !Verdict::Inconclusive.fails_gate(false));
    }

    /// GCI of f = f* + C h^p recovers p and f* exactly, with asymptotic ratio f1/f2 ≈ 1.
    #[test]
    fn gci_recovers_the_exact_limit() {
        let f: Vec<f64> = [0.4, 0.2, 0.1]
            .iter()
            .map(|h: &f64| 2.0 + 0.7 * h.powf(1.5))
            .collect();
        let g = gci(&f, &[0.4, 0.2, 0.1]).unwrap();
        assert!((g.order - 1.5).abs() < 1e-10);
        assert!((g.extrapolated - 2.0).abs() < 1e-12);
        // For a pure power law the ratio is exactly f1/f2 (the GCIs are relative to different
        // values), which is 1 to the size of the discretisation error.
        assert!((g.asymptotic_ratio - f[2] / f[1]).abs() < 1e-10);
        assert!((g.asymptotic_ratio - 1.0).abs() < 5e-2);

        // Refinement ratios 1.4 and 1.43 (meshes of 5, 7 and 10 cells across a beam): the
        // constant-ratio formula would be off; the general one recovers p and f* exactly.
        let h = [0.02, 0.1 / 7.0, 0.01];
        let f: Vec<f64> = h.iter().map(|h: &f64| 2.0 - 3.0 * h.powf(0.8)).collect();
        let g = gci(&f, &h).unwrap();
        assert!((g.order - 0.8).abs() < 1e-9, "{}", g.order);
        assert!((g.extrapolated - 2.0).abs() < 1e-10);
        assert!((g.asymptotic_ratio - f[2] / f[1]).abs() < 1e-9);
        let naive = (((f[0] - f[1]) / (f[1] - f[2])).abs()).ln() / (h[1] / h[2]).ln();
        assert!(
            (naive - 0.8).abs() > 0.01,
            "the test does not tell the two apart: {naive}"
        );
    }

    #[test]
    fn plateau_is_described_as_not_converging() {
        let h = [0.1, 0.05, 0.025];
        let e = [0.2, 0.15, 0.14];
        assert!(describe_convergence(&h, &e).starts_with("does not converge"));
    }
}
