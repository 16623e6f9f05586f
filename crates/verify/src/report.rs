//! Reports (DESIGN.md §5): `summary.json`, `index.md`, `index.html`, and per case
//! `results.json` and plots. Every file is written atomically (write, then rename).

use std::path::Path;

use serde::Serialize;

use crate::analysis::Verdict;
use crate::files::{to_json, write_atomic};
use crate::study::CaseResult;

/// Where and how the suite ran.
#[derive(Clone, Debug, Serialize)]
pub struct Provenance {
    /// `git rev-parse HEAD`, if available.
    pub commit: Option<String>,
    /// Cores the machine reports.
    pub cores: usize,
    /// Threads the solver used.
    pub threads: usize,
    /// `--quick`.
    pub quick: bool,
    /// UNIX time of the start (s).
    pub started: u64,
}

/// The whole suite.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Provenance.
    pub provenance: Provenance,
    /// Cases, in suite order.
    pub cases: Vec<CaseResult>,
    /// Cases that were requested but have not finished (interrupted runs).
    pub missing: Vec<String>,
    /// The user interrupted the run (Ctrl-C).
    pub interrupted: bool,
    /// Which scene choices the suite's gated variants run with.
    pub coverage: crate::coverage::Matrix,
    /// The example scenes and refused inputs (whole-suite runs; absent for `--case`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scene_checks: Option<crate::scene_checks::SceneChecks>,
}

fn verdict_word(v: Verdict) -> &'static str {
    v.word()
}

fn fmt(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else {
        "–".into()
    }
}

/// Rows of the index table: case, variant, measure, observed order, expected, checked
/// threshold, verdict, run time.
pub fn table_rows(s: &Summary) -> Vec<[String; 8]> {
    let mut rows = Vec::new();
    for c in &s.cases {
        for v in &c.variants {
            let time: f64 = v.levels.iter().map(|l| l.run_time).sum();
            let failed = v.levels.iter().find(|l| l.error.is_some());
            for a in &v.analyses {
                let gate = c
                    .gates
                    .iter()
                    .find(|g| g.variant == v.name && g.measure == a.measure);
                rows.push([
                    c.name.clone(),
                    v.name.clone(),
                    a.measure.clone(),
                    fmt(a.fitted),
                    gate.map(|g| fmt(g.expected_order))
                        .unwrap_or_else(|| "–".into()),
                    gate.map(|g| format!("≥ {}", fmt(g.threshold)))
                        .unwrap_or_else(|| "–".into()),
                    gate.map(|g| verdict_word(g.verdict).to_string())
                        .unwrap_or_else(|| "(no gate)".into()),
                    format!("{time:.1} s"),
                ]);
            }
            // A gate whose measure has no analysis (no finite value on enough levels) is still
            // a row: a failed gate is never missing from the table.
            for g in c.gates.iter().filter(|g| {
                g.variant == v.name && !v.analyses.iter().any(|a| a.measure == g.measure)
            }) {
                rows.push([
                    c.name.clone(),
                    v.name.clone(),
                    g.measure.clone(),
                    "–".into(),
                    fmt(g.expected_order),
                    format!("≥ {}", fmt(g.threshold)),
                    verdict_word(g.verdict).to_string(),
                    format!("{time:.1} s"),
                ]);
            }
            if let Some(l) = failed {
                rows.push([
                    c.name.clone(),
                    v.name.clone(),
                    format!("level x{}", l.refinement),
                    "–".into(),
                    "–".into(),
                    "–".into(),
                    match (&l.diverged, &l.last_good_file) {
                        (true, Some(f)) => format!(
                            "diverged: {} (last good state: {}/{f})",
                            l.error.clone().unwrap_or_default(),
                            c.name
                        ),
                        (true, None) => {
                            format!("diverged: {}", l.error.clone().unwrap_or_default())
                        }
                        _ if l.interrupted => l.error.clone().unwrap_or_default(),
                        _ => format!("error: {}", l.error.clone().unwrap_or_default()),
                    },
                    format!("{time:.1} s"),
                ]);
            }
        }
        for r in &c.decomposition {
            rows.push(crate::decomposition::table_row(&c.name, r));
        }
    }
    rows
}

/// `index.md`.
pub fn index_md(s: &Summary) -> String {
    let mut out = String::new();
    out.push_str("# mpfv verification report\n\n");
    out.push_str(&format!(
        "Commit `{}`, {} cores, {} threads, {} suite. Orders are least-squares slopes of the relative error against h over the finest three levels.\n\n",
        s.provenance.commit.clone().unwrap_or_else(|| "unknown".into()),
        s.provenance.cores,
        s.provenance.threads,
        if s.provenance.quick { "quick" } else { "full" }
    ));
    out.push_str(&format!("A gate checks the fitted order against its expected order minus a tolerance ({} unless the gate says why it needs another) and is inconclusive when the pairwise orders within the fit spread by more than twice the tolerance (not yet asymptotic). A *known failure* is a gate the code does not meet today, with its reason; `--gate` fails on FAIL and NOT RUN, `--strict` also on inconclusive, known failure and UNEXPECTED PASS.\n\n", crate::case::ORDER_TOLERANCE));
    out.push_str("| case | variant | measure | observed order | expected | checked | verdict | run time |\n|---|---|---|---|---|---|---|---|\n");
    for r in table_rows(s) {
        out.push_str(&format!("| {} |\n", r.join(" | ")));
    }
    out.push_str("\n## Coverage\n\nEvery choice a scene offers (rows, read from the scene types) against the cases of this run:\n\n");
    out.push_str(&s.coverage.markdown());
    if let Some(checks) = &s.scene_checks {
        out.push_str("\n## Scene files\n\n");
        out.push_str(&checks.markdown());
    }
    let known = known_failures(s);
    if !known.is_empty() {
        out.push_str("\n## Known failures\n\nGates the code does not meet today, each with its reason (they fail `--strict`):\n\n");
        for k in known {
            out.push_str(&format!("- {k}\n"));
        }
    }
    if !s.missing.is_empty() {
        out.push_str(&format!(
            "\n**Not finished{}:** {}\n",
            if s.interrupted {
                " (interrupted by the user)"
            } else {
                ""
            },
            s.missing.join(", ")
        ));
    }
    for c in s.cases.iter().filter(|c| !c.missing_levels.is_empty()) {
        out.push_str(&format!(
            "\n**{}: levels not run (interrupted):** {}\n",
            c.name,
            c.missing_levels.join(", ")
        ));
    }
    for c in &s.cases {
        out.push_str(&format!("\n## {}\n\n{}\n\n", c.name, c.description));
        out.push_str(&format!(
            "![convergence]({0}/convergence.svg) ![work-precision]({0}/error_vs_time.svg)\n\n",
            c.name
        ));
        if !c.profiles.is_empty() {
            out.push_str(&format!("![profile]({}/profile.svg)\n\n", c.name));
        }
        if !c.histories.is_empty() {
            out.push_str(&format!("![probe history]({}/history.svg)\n\n", c.name));
        }
        if !c.shapes.is_empty() {
            out.push_str(&format!("![deformed shape]({}/shape.svg)\n\n", c.name));
        }
        if !c.snapshots.is_empty() {
            out.push_str(&format!(
                "![stress in time]({0}/profiles_stress.svg) ![density in time]({0}/profiles_density.svg)\n\n",
                c.name
            ));
        }
        out.push_str(&comparison_md(c));
        out.push_str(&crate::decomposition::markdown(&c.decomposition));
        for (name, (value, source)) in &c.functional_references {
            out.push_str(&format!("- Reference `{name}` = {value:.5e}: {source}\n"));
        }
        for v in &c.variants {
            for a in &v.analyses {
                out.push_str(&format!(
                    "- **{}**, {}: {}\n",
                    v.name, a.measure, a.description
                ));
            }
        }
        for g in &c.gates {
            out.push_str(&format!(
                "- Gate {} / {}: **{}** — {} (expected order {:.1}: {}){}\n",
                g.variant,
                g.measure,
                verdict_word(g.verdict),
                g.detail,
                g.expected_order,
                g.reason,
                g.known_failure
                    .as_ref()
                    .map(|k| format!(" Known failure: {k}"))
                    .unwrap_or_default()
            ));
        }
    }
    out
}

/// A case's "paper vs improved" section (empty when it has none).
pub fn comparison_md(c: &CaseResult) -> String {
    let Some(cmp) = &c.comparison else {
        return String::new();
    };
    let [paper, improved] = &cmp.variants;
    let mut out = format!(
        "### Paper vs improved: `{paper}` against `{improved}`\n\n![paper vs improved]({0}/paper_vs_improved.svg) ![error against run time]({0}/paper_vs_improved_time.svg)\n\n",
        c.name
    );
    out.push_str(&format!(
        "| measure | order {paper} | order {improved} | finest error {paper} | finest error {improved} | at least as fast below {:.0e} |\n|---|---|---|---|---|---|\n",
        crate::compare::SPEED_ERRORS_BELOW
    ));
    for m in &cmp.measures {
        let speed = match m.as_fast() {
            None => "– (no error that low)".to_string(),
            Some((verdict, worst)) => {
                let how = |t: crate::compare::TimeToError| match t {
                    crate::compare::TimeToError::Interpolated => "",
                    crate::compare::TimeToError::Extrapolated => " extrapolated",
                    crate::compare::TimeToError::AtMost => " at most, its coarsest level",
                };
                format!(
                    "{} ({} point{}; largest time ratio {:.2} at {:.1e}: {:.3} s{} against {:.3} s{})",
                    match verdict {
                        crate::compare::Faster::Yes => "yes",
                        crate::compare::Faster::No => "**no**",
                        crate::compare::Faster::Inconclusive => "inconclusive",
                    },
                    m.speed.len(),
                    if m.speed.len() == 1 { "" } else { "s" },
                    worst.ratio(),
                    worst.error,
                    worst.times[1].0,
                    how(worst.times[1].1),
                    worst.times[0].0,
                    how(worst.times[0].1),
                )
            }
        };
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            m.measure,
            fmt(m.orders[0]),
            fmt(m.orders[1]),
            fmt_err(m.finest_errors[0]),
            fmt_err(m.finest_errors[1]),
            speed
        ));
    }
    if !cmp.options.is_empty() {
        out.push_str(&single_options_md(c, cmp));
    }
    match &cmp.cfl {
        Some([a, b]) => out.push_str(&format!(
            "\nLargest stable Courant number: `{paper}` {}, `{improved}` {} ({}).\n\n",
            crate::compare::fmt_cfl(a),
            crate::compare::fmt_cfl(b),
            cmp.cfl_criterion
        )),
        None => out.push_str(
            "\nLargest stable Courant number: not measured here (a time study fixes Δt, the coarsest level of a variant failed, or it took more than 2 s, so that a bisection down to C = 0.05 would take minutes); see the stress study `cfl_sweep`, which bisects the paper's and the improved scheme on the standing wave and the cantilever.\n\n",
        ),
    }
    out
}

/// The finest level's relative error of a measure, or of a functional against its reference.
fn finest_relative(c: &CaseResult, variant: usize, measure: &str) -> f64 {
    let last = c
        .measure_series(variant, measure)
        .1
        .last()
        .copied()
        .unwrap_or(f64::NAN);
    match c.functional_references.get(measure) {
        Some((r, _)) => ((last - r) / r).abs(),
        None => last,
    }
}

/// Each option alone: the observed order and finest error of every compared measure for the
/// paper's scheme, each single-option variant and the improved one, and the finest error over
/// the paper's.
fn single_options_md(c: &CaseResult, cmp: &crate::compare::ComparisonResult) -> String {
    let names: Vec<&String> = std::iter::once(&cmp.variants[0])
        .chain(&cmp.options)
        .chain(std::iter::once(&cmp.variants[1]))
        .collect();
    let index = |n: &str| c.variants.iter().position(|v| v.name == n);
    let mut out = String::from("\nEach option alone on top of the paper's scheme (order / finest error, and the finest error over the paper's):\n\n| measure |");
    for n in &names {
        out.push_str(&format!(" `{n}` |"));
    }
    out.push_str(&format!("\n|---|{}\n", "---|".repeat(names.len())));
    for m in &cmp.measures {
        out.push_str(&format!("| {} |", m.measure));
        let paper_err = index(names[0])
            .map(|k| finest_relative(c, k, &m.measure))
            .unwrap_or(f64::NAN);
        for n in &names {
            let cell = match index(n) {
                None => "not run".to_string(),
                Some(k) => {
                    let order = c.variants[k]
                        .analyses
                        .iter()
                        .find(|a| a.measure == m.measure)
                        .map(|a| a.fitted)
                        .unwrap_or(f64::NAN);
                    let err = finest_relative(c, k, &m.measure);
                    format!(
                        "{} / {} (×{:.2})",
                        fmt(order),
                        fmt_err(err),
                        err / paper_err
                    )
                }
            };
            out.push_str(&format!(" {cell} |"));
        }
        out.push('\n');
    }
    out
}

fn fmt_err(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2e}")
    } else {
        "–".into()
    }
}

/// `index.html`: the same table, with links to each case's plots.
pub fn index_html(s: &Summary) -> String {
    let esc = |t: &str| {
        t.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let mut out = String::from("<!doctype html><html><head><meta charset=\"utf-8\"><title>mpfv verification</title><style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}td,th{border:1px solid #999;padding:4px 8px}td.FAIL{background:#f99}td.pass{background:#9f9}td.inconclusive{background:#ff9}img{max-width:45%}</style></head><body><h1>mpfv verification report</h1>");
    out.push_str(&format!(
        "<p>Commit <code>{}</code>, {} cores, {} threads, {} suite.</p>",
        esc(&s.provenance.commit.clone().unwrap_or_default()),
        s.provenance.cores,
        s.provenance.threads,
        if s.provenance.quick { "quick" } else { "full" }
    ));
    out.push_str("<table><tr><th>case</th><th>variant</th><th>measure</th><th>observed order</th><th>expected</th><th>verdict</th><th>run time</th></tr>");
    for r in table_rows(s) {
        out.push_str(&format!(
            "<tr><td><a href=\"#{0}\">{0}</a></td><td>{1}</td><td>{2}</td><td>{3}</td><td>{4}</td><td class=\"{5}\">{5}</td><td>{6}</td></tr>",
            esc(&r[0]), esc(&r[1]), esc(&r[2]), esc(&r[3]), esc(&r[4]), esc(&r[5]), esc(&r[6])
        ));
    }
    out.push_str("</table>");
    if let Some(checks) = &s.scene_checks {
        out.push_str(&format!(
            "<h2>Scene files</h2><p>Example scenes: {} of {} pass. Refused inputs: {} of {} pass (tables in index.md).</p>",
            checks.examples.iter().filter(|r| r.passed).count(),
            checks.examples.len(),
            checks.refused.iter().filter(|r| r.passed).count(),
            checks.refused.len()
        ));
        for f in checks.failures() {
            out.push_str(&format!("<p class=\"FAIL\">FAIL: {}</p>", esc(&f)));
        }
    }
    for c in &s.cases {
        out.push_str(&format!("<h2 id=\"{0}\">{0}</h2><p>{1}</p><img src=\"{0}/convergence.svg\"><img src=\"{0}/error_vs_time.svg\">", esc(&c.name), esc(&c.description)));
        if !c.profiles.is_empty() {
            out.push_str(&format!("<img src=\"{}/profile.svg\">", esc(&c.name)));
        }
        if !c.histories.is_empty() {
            out.push_str(&format!("<img src=\"{}/history.svg\">", esc(&c.name)));
        }
        if !c.shapes.is_empty() {
            out.push_str(&format!("<img src=\"{}/shape.svg\">", esc(&c.name)));
        }
        if !c.snapshots.is_empty() {
            out.push_str(&format!(
                "<img src=\"{0}/profiles_stress.svg\"><img src=\"{0}/profiles_density.svg\">",
                esc(&c.name)
            ));
        }
        out.push_str("<ul>");
        for v in &c.variants {
            for a in &v.analyses {
                out.push_str(&format!(
                    "<li><b>{}</b>, {}: {}</li>",
                    esc(&v.name),
                    esc(&a.measure),
                    esc(&a.description)
                ));
            }
        }
        out.push_str("</ul>");
    }
    out.push_str("</body></html>");
    out
}

/// Writes one case's results and plots into `dir/<case>/`.
pub fn write_case(dir: &Path, c: &CaseResult) -> std::io::Result<()> {
    write_results(dir, c)?;
    let d = dir.join(&c.name);
    crate::plot::case_plots(&d, c)
        .map_err(|e| std::io::Error::other(format!("plots in {}: {e}", d.display())))
}

/// [`write_atomic`] with the file named in its error.
fn write_named(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic(path, bytes)
        .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", path.display())))
}

/// Writes one case's `results.json` and the last good state of every diverged level into
/// `dir/<case>/` (each atomically), without the plots: after every level.
pub fn write_results(dir: &Path, c: &CaseResult) -> std::io::Result<()> {
    let d = dir.join(&c.name);
    write_named(&d.join("results.json"), to_json(c).as_bytes())?;
    for (file, state) in &c.last_good {
        write_named(&d.join(file), to_json(state).as_bytes())?;
    }
    Ok(())
}

/// Writes the summary files into `dir`.
pub fn write_summary(dir: &Path, s: &Summary) -> std::io::Result<()> {
    write_named(&dir.join("summary.json"), to_json(s).as_bytes())?;
    write_named(&dir.join("index.md"), index_md(s).as_bytes())?;
    write_named(&dir.join("index.html"), index_html(s).as_bytes())
}

/// What fails the gate, one line each (empty when it passes): every gate whose verdict fails
/// `--gate` (`--strict` when `strict`), and a suite that ran no case at all.
pub fn gate_failures(s: &Summary, strict: bool) -> Vec<String> {
    let mut out = Vec::new();
    if s.cases.is_empty() {
        out.push("the suite ran no case: nothing was checked".to_string());
    }
    if let Some(checks) = &s.scene_checks {
        out.extend(checks.failures());
    }
    for c in &s.cases {
        for r in c
            .decomposition
            .iter()
            .filter(|r| r.verdict.fails_gate(strict))
        {
            let row = crate::decomposition::table_row(&c.name, r);
            out.push(format!(
                "{:<28} {:<16} {:<22} {:<15} {}",
                c.name,
                r.variant,
                row[2],
                r.verdict.word(),
                crate::decomposition::detail(r)
            ));
        }
        for g in &c.gates {
            if g.verdict.fails_gate(strict) {
                out.push(format!(
                    "{:<28} {:<16} {:<22} {:<15} {}",
                    c.name,
                    g.variant,
                    g.measure,
                    g.verdict.word(),
                    g.detail
                ));
            }
        }
    }
    out
}

/// The gates marked as known failures, with their verdict and reason, one line each.
pub fn known_failures(s: &Summary) -> Vec<String> {
    let mut out = Vec::new();
    for c in &s.cases {
        for r in &c.decomposition {
            if let Some(why) = &r.known_failure {
                let row = crate::decomposition::table_row(&c.name, r);
                out.push(format!(
                    "{} / {} / {}: {} ({}). {why}",
                    c.name,
                    r.variant,
                    row[2],
                    r.verdict.word(),
                    crate::decomposition::detail(r)
                ));
            }
        }
        for g in &c.gates {
            if let Some(why) = &g.known_failure {
                out.push(format!(
                    "{} / {} / {}: {} (observed order {}, checked ≥ {}{}). {why}",
                    c.name,
                    g.variant,
                    g.measure,
                    g.verdict.word(),
                    fmt(g.observed_order),
                    fmt(g.threshold),
                    g.max_error
                        .as_ref()
                        .map(|(m, _)| format!(
                            "; finest error {:.3e} against {m:.3e}",
                            g.finest_error
                        ))
                        .unwrap_or_default()
                ));
            }
        }
    }
    out
}

/// The index table as fixed-width text for the terminal.
pub fn index_table_text(s: &Summary) -> String {
    let mut out = format!(
        "{:<28} {:<16} {:<22} {:>8} {:>8} {:>8} {:<15} {:>9}\n",
        "case", "variant", "measure", "order", "expected", "checked", "verdict", "time"
    );
    for r in table_rows(s) {
        out.push_str(&format!(
            "{:<28} {:<16} {:<22} {:>8} {:>8} {:>8} {:<15} {:>9}\n",
            r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7]
        ));
    }
    out
}

/// An order column rounded to 0.1, so that tables do not change with the last digits of a
/// machine's arithmetic; non-numeric entries (`–`) as they are.
pub fn order_to_tenth(order: &str) -> String {
    order
        .parse::<f64>()
        .map(|o| format!("{o:.1}"))
        .unwrap_or_else(|_| order.to_string())
}

/// The index table for snapshot tests: orders rounded to one decimal, no run times, so it is
/// stable across machines and shows a change in accuracy in review.
pub fn snapshot_table(s: &Summary) -> String {
    let mut out = String::new();
    for r in table_rows(s) {
        let order = order_to_tenth(&r[3]);
        out.push_str(&format!(
            "{:<20} {:<16} {:<18} {:>6} {:>6} {:>7} {}\n",
            r[0], r[1], r[2], order, r[4], r[5], r[6]
        ));
    }
    out
}

/// Relative change of a finest-level error that the regression guard allows (5%): larger than
/// the run-to-run and machine-to-machine spread of these deterministic runs (bitwise equal on one
/// machine; last-digit differences elsewhere), far smaller than a loss of accuracy worth
/// catching (a twofold error at the same order).
pub const REGRESSION_TOLERANCE: f64 = 0.05;

/// The finest level's error of every analysed measure and functional, by
/// `case/variant/measure` (functionals: their value), for the regression guard.
pub fn finest_errors(s: &Summary) -> std::collections::BTreeMap<String, f64> {
    let mut out = std::collections::BTreeMap::new();
    for c in &s.cases {
        for (k, v) in c.variants.iter().enumerate() {
            for a in &v.analyses {
                let (_, e) = c.measure_series(k, &a.measure);
                if let Some(&last) = e.last() {
                    out.insert(format!("{}/{}/{}", c.name, v.name, a.measure), last);
                }
            }
        }
    }
    out
}

/// Compares finest-level errors with stored ones: every stored entry must be present and within
/// `tol` (relative) of its stored value, and no entry may be new. One line per difference.
pub fn compare_finest_errors(
    stored: &std::collections::BTreeMap<String, f64>,
    now: &std::collections::BTreeMap<String, f64>,
    tol: f64,
) -> Vec<String> {
    let mut out = Vec::new();
    for (k, &old) in stored {
        match now.get(k) {
            None => out.push(format!("{k}: stored {old:.4e}, not measured now")),
            Some(&new) => {
                let rel = (new - old).abs() / old.abs().max(f64::MIN_POSITIVE);
                if rel.is_nan() || rel > tol {
                    out.push(format!(
                        "{k}: {new:.4e} against the stored {old:.4e} ({:+.1}%, allowed ±{:.0}%){}",
                        100.0 * (new / old - 1.0),
                        100.0 * tol,
                        if new.abs() > old.abs() {
                            ": a loss of accuracy"
                        } else {
                            ": better; update the stored values if intended"
                        }
                    ));
                }
            }
        }
    }
    for (k, new) in now {
        if !stored.contains_key(k) {
            out.push(format!("{k}: {new:.4e} is not stored yet"));
        }
    }
    out
}
