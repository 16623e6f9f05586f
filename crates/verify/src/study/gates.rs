//! From the levels to verdicts: observed orders and GCI per measure, and every gate's check
//! (gate policy: [`crate::case::Gate`]).

use std::collections::BTreeMap;

use super::{error_series, series, CaseResult, GateResult, MeasureAnalysis, VariantResult};
use crate::analysis::{
    describe_convergence, fitted_order, gci, order_verdict, pairwise_orders, Verdict,
};
use crate::case::Case;

/// The error of one value against its reference: relative, or absolute when the reference is 0.
pub(crate) fn functional_error_of(value: f64, reference: f64) -> f64 {
    if reference == 0.0 {
        value.abs()
    } else {
        ((value - reference) / reference).abs()
    }
}

/// Observed orders of every measure, and GCI of every functional, of one variant.
pub(super) fn analyse(
    case: &Case,
    v: &VariantResult,
    references: &BTreeMap<String, (f64, String)>,
) -> Vec<MeasureAnalysis> {
    let mut out = Vec::new();
    for m in &case.measures {
        let (h, e) = series(v, case.study.kind, m);
        if e.len() < 2 {
            continue;
        }
        out.push(MeasureAnalysis {
            measure: m.clone(),
            pairwise: pairwise_orders(&h, &e),
            fitted: fitted_order(&h, &e, 3),
            description: describe_convergence(&h, &e),
            gci: None,
        });
    }
    for f in &case.functionals {
        let (h, vals) = series(v, case.study.kind, &f.name);
        if vals.len() < 2 {
            continue;
        }
        let g = gci(&vals, &h);
        let (pairwise, fitted, description) = match g {
            Some(g) => (
                Vec::new(),
                g.order,
                format!(
                    "GCI order {:.2}, extrapolated {:.5e}, GCI_fine {:.2}% (asymptotic ratio {:.3}){}",
                    g.order,
                    g.extrapolated,
                    100.0 * g.gci_fine,
                    g.asymptotic_ratio,
                    references
                        .get(&f.name)
                        .map(|(r, _)| gci_band_note(*r, *vals.last().unwrap(), &g))
                        .unwrap_or_default()
                ),
            ),
            None => (Vec::new(), f64::NAN, "GCI needs three levels".into()),
        };
        out.push(MeasureAnalysis {
            measure: f.name.clone(),
            pairwise,
            fitted,
            description,
            gci: g,
        });
    }
    out
}

/// Whether the reference lies in the fine level's GCI band `f1 (1 ± GCI_fine)`: the band that,
/// by Roache's construction, holds the mesh-converged value; a reference outside it means the
/// levels do not converge toward it (or not yet at the observed order).
fn gci_band_note(reference: f64, finest: f64, g: &crate::analysis::Gci) -> String {
    let half = g.gci_fine * finest.abs();
    let off = (reference - finest).abs();
    format!(
        "; the reference {reference:.5e} is {} the fine band {finest:.5e} ± {half:.2e} (|reference − finest| = {off:.2e})",
        if off <= half { "inside" } else { "OUTSIDE" }
    )
}

/// The verdict of every gate of the case (gate policy: [`crate::case::Gate`]).
pub(super) fn gates(case: &Case, result: &CaseResult) -> Vec<GateResult> {
    case.gates
        .iter()
        .map(|g| {
            let mut out = GateResult {
                measure: g.measure.clone(),
                variant: g.variant.clone(),
                expected_order: g.expected_order,
                exact: g.exact,
                reason: g.reason.clone(),
                tolerance: g.order_tolerance(),
                threshold: g.threshold(),
                observed_order: f64::NAN,
                pairwise: Vec::new(),
                finest_error: f64::NAN,
                max_error: g
                    .max_error
                    .map(|m| (m, g.max_error_source.clone().unwrap_or_default())),
                known_failure: g.known_failure.clone(),
                verdict: Verdict::NotRun,
                detail: String::new(),
            };
            let (verdict, detail) = gate_check(case, result, g, &mut out);
            out.verdict = match g.known_failure {
                Some(_) => verdict.as_known_failure(),
                None => verdict,
            };
            out.detail = detail;
            out
        })
        .collect()
}

/// The unmarked verdict of one gate and why; fills the observed numbers into `out`.
fn gate_check(
    case: &Case,
    result: &CaseResult,
    g: &crate::case::Gate,
    out: &mut GateResult,
) -> (Verdict, String) {
    let Some(v) = result.variants.iter().find(|v| v.name == g.variant) else {
        return (Verdict::NotRun, "the variant did not run".into());
    };
    if v.levels.iter().any(|l| l.interrupted)
        || result
            .missing_levels
            .iter()
            .any(|m| m.starts_with(&format!("{} x", g.variant)))
    {
        return (
            Verdict::NotRun,
            "not run: interrupted by the user before its levels finished".into(),
        );
    }
    if let Some(l) = v.levels.iter().find(|l| l.error.is_some()) {
        return (
            Verdict::Fail,
            format!(
                "level x{} failed: {}",
                l.refinement,
                l.error.clone().unwrap_or_default()
            ),
        );
    }
    let reference = result.functional_references.get(&g.measure).map(|r| r.0);
    let (h, errs) = error_series(v, case.study.kind, &g.measure, reference);
    if errs.len() < v.levels.len() {
        return (
            Verdict::Fail,
            format!(
                "{} of {} levels have no finite value of {}",
                v.levels.len() - errs.len(),
                v.levels.len(),
                g.measure
            ),
        );
    }
    if g.exact {
        return exact_check(&h, &errs, g, out);
    }
    let (mut verdict, p, order_detail) = order_verdict(
        &h,
        &errs,
        g.fit_levels,
        g.threshold(),
        g.asymptotic_spread(),
    );
    out.observed_order = p;
    // The levels the verdict fitted (at least three where there are three).
    let k = g.fit_levels.max(3).min(h.len());
    if k >= 2 {
        out.pairwise = pairwise_orders(&h[h.len() - k..], &errs[errs.len() - k..]);
    }
    let mut detail = vec![format!(
        "order: {order_detail} (expected {:.2} − tolerance {:.2})",
        g.expected_order,
        g.order_tolerance()
    )];
    let last = errs.last().copied().unwrap_or(f64::NAN);
    out.finest_error = last;
    if let Some(max) = g.max_error {
        let met = last <= max;
        if !met {
            verdict = Verdict::Fail;
        }
        let what = match result.functional_references.get(&g.measure) {
            Some((r, _)) if *r == 0.0 => "finest error (absolute: the exact value is 0)",
            _ => "finest relative error",
        };
        detail.push(format!(
            "{what} {last:.3e} {} {max:.3e} ({})",
            if met { "<=" } else { ">" },
            g.max_error_source.as_deref().unwrap_or("")
        ));
    }
    (verdict, detail.join("; "))
}

/// An exact gate: every level's error within `max_error` (its round-off limit); the largest
/// and its level in the detail.
fn exact_check(
    h: &[f64],
    errs: &[f64],
    g: &crate::case::Gate,
    out: &mut GateResult,
) -> (Verdict, String) {
    let max = g.max_error.unwrap_or(0.0);
    out.finest_error = errs.last().copied().unwrap_or(f64::NAN);
    // The level with the largest error (a NaN counts as the largest).
    let k = (0..errs.len())
        .max_by(|&a, &b| errs[a].total_cmp(&errs[b]))
        .unwrap_or(0);
    let worst = errs.get(k).copied().unwrap_or(f64::NAN);
    let met = errs.iter().all(|e| *e <= max);
    let detail = format!(
        "exact: the largest error over the {} levels {worst:.3e} (h = {:.4e}) {} {max:.3e} ({})",
        errs.len(),
        h.get(k).copied().unwrap_or(f64::NAN),
        if met { "<=" } else { ">" },
        g.max_error_source.as_deref().unwrap_or("")
    );
    (if met { Verdict::Pass } else { Verdict::Fail }, detail)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A first-order series f = 1 + h: the reference 1 lies in the fine band (half-width
    /// 1.25 × 0.1 / (2 − 1) = 0.125 around 1.1); a reference of 0.5 does not.
    #[test]
    fn gci_band_holds_the_limit_of_a_converging_series() {
        let h = [0.4, 0.2, 0.1];
        let vals: Vec<f64> = h.iter().map(|h| 1.0 + h).collect();
        let g = crate::analysis::gci(&vals, &h).unwrap();
        assert!(gci_band_note(1.0, vals[2], &g).contains(" inside "));
        assert!(gci_band_note(0.5, vals[2], &g).contains(" OUTSIDE "));
    }

    /// Against a reference of 0 (a decay rate, an energy drift) the error is the value's
    /// magnitude, a growth counting like a decay; against any other, the relative error.
    #[test]
    fn a_zero_reference_is_measured_absolutely() {
        assert_eq!(functional_error_of(0.0074, 0.0), 0.0074);
        assert_eq!(functional_error_of(-0.002, 0.0), 0.002);
        assert!((functional_error_of(0.99, 1.0) - 0.01).abs() < 1e-15);
        assert!((functional_error_of(-0.0134, -0.0135) - 0.1 / 13.5).abs() < 1e-12);
    }
}
