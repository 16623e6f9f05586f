//! The results tables as LaTeX, for papers: `orders.tex` (every observed order and verdict of
//! the run, the index table) and `<case>/errors.tex` (each variant's errors level by level with
//! the pairwise orders). Both are `booktabs` + `longtable` tables: `\usepackage{booktabs,
//! longtable}`, then `\input` them.

use super::*;
use crate::provenance::line as provenance_line;
use crate::tex::latex_text;

/// A number for a table: 3 significant digits, `--` when not finite.
fn num(x: f64) -> String {
    if x.is_finite() {
        let s = format!("{x:.2e}");
        // 1.23e-4 → 1.23\times10^{-4}
        match s.split_once('e') {
            Some((m, "0")) => format!("${m}$"),
            Some((m, e)) => format!("${m}\\times10^{{{e}}}$"),
            None => format!("${s}$"),
        }
    } else {
        "--".into()
    }
}

/// An order for a table: one decimal, `--` when not finite.
fn order(x: f64) -> String {
    if x.is_finite() {
        format!("${x:.2}$")
    } else {
        "--".into()
    }
}

/// The header comment of a table written by this run.
fn header(what: &str) -> String {
    format!(
        "% {what}\n% Needs \\usepackage{{booktabs,longtable}}. Written by {}\n",
        provenance_line()
    )
}

/// `orders.tex`: the index table (case, variant, measure, observed order, expected, checked,
/// verdict), without run times.
pub fn orders_tex(s: &Summary) -> String {
    let mut out = header("Observed orders of accuracy and gate verdicts");
    out.push_str(
        "\\begin{longtable}{llllrrl}\n\\toprule\ncase & variant & measure & observed & expected & checked & verdict \\\\\n\\midrule\n\\endhead\n\\bottomrule\n\\endfoot\n",
    );
    let mut last_case = String::new();
    for r in table_rows(s) {
        if !last_case.is_empty() && r[0] != last_case {
            out.push_str("\\midrule\n");
        }
        last_case = r[0].clone();
        let cells: Vec<String> = r[..7].iter().map(|c| latex_text(c)).collect();
        out.push_str(&cells.join(" & "));
        out.push_str(" \\\\\n");
    }
    out.push_str("\\end{longtable}\n");
    out
}

/// `<case>/errors.tex`: per variant and measure, every level's h (or Δt), error and the
/// pairwise order from the level before.
pub fn case_errors_tex(c: &CaseResult) -> String {
    let step = match c.study {
        crate::case::StudyKind::Time => "$\\Delta t$ (s)",
        _ => "$h$ (m)",
    };
    let mut out = header(&format!("{}: errors by level", c.name));
    out.push_str(&format!(
        "\\begin{{longtable}}{{lllrr}}\n\\caption{{{}: relative errors (functionals: values) by level, and the observed order between successive levels}}\\\\\n\\toprule\nvariant & measure & {step} & error & order \\\\\n\\midrule\n\\endhead\n\\bottomrule\n\\endfoot\n",
        latex_text(&c.name)
    ));
    for (k, v) in c.variants.iter().enumerate() {
        if k > 0 {
            out.push_str("\\midrule\n");
        }
        for a in &v.analyses {
            let (h, e) = c.measure_series(k, &a.measure);
            for (i, (h, e)) in h.iter().zip(&e).enumerate() {
                let o = if i == 0 {
                    "".to_string()
                } else {
                    a.pairwise.get(i - 1).map(|&p| order(p)).unwrap_or_default()
                };
                let (vn, mn) = if i == 0 {
                    (latex_text(&v.name), latex_text(&a.measure))
                } else {
                    (String::new(), String::new())
                };
                out.push_str(&format!(
                    "{vn} & {mn} & {} & {} & {o} \\\\\n",
                    num(*h),
                    num(*e)
                ));
            }
        }
    }
    out.push_str("\\end{longtable}\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_math_with_powers_of_ten() {
        assert_eq!(num(1.234e-4), "$1.23\\times10^{-4}$");
        assert_eq!(num(2.5), "$2.50$");
        assert_eq!(num(f64::NAN), "--");
        assert_eq!(order(1.987), "$1.99$");
    }
}
