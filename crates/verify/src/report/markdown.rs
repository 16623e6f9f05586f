//! `index.md`: the gated table, coverage, scene files, known failures and every case's
//! section, and the paper-vs-recommended section of a case.

use super::*;

/// The expected column of a gate: its order, or `exact`.
fn expected_cell(g: &crate::study::GateResult) -> String {
    if g.exact {
        "exact".into()
    } else {
        fmt(g.expected_order)
    }
}

/// The checked column: the order threshold, an exact gate's error limit, or both when an order
/// gate also limits the finest level's error.
fn checked_cell(g: &crate::study::GateResult) -> String {
    match (&g.max_error, g.exact) {
        (Some((m, _)), true) => format!("≤ {m:.0e}"),
        (Some((m, _)), false) => format!("≥ {}, error ≤ {m:.2e}", fmt(g.threshold)),
        _ => format!("≥ {}", fmt(g.threshold)),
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
                    // A gate's row shows the order its verdict read (a functional's: of its
                    // errors against the reference, not the GCI order of its values).
                    fmt(gate
                        .filter(|g| !g.exact && g.observed_order.is_finite())
                        .map_or(a.fitted, |g| g.observed_order)),
                    gate.map(expected_cell).unwrap_or_else(|| "–".into()),
                    gate.map(checked_cell).unwrap_or_else(|| "–".into()),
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
                    expected_cell(g),
                    checked_cell(g),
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
        "Commit `{}`{}, {} cores, {} case(s) side by side on {} solver thread(s) each, {} suite; command `{}`; started {}. Orders are least-squares slopes of the relative error against h over the finest three levels.\n\n",
        s.provenance.commit.clone().unwrap_or_else(|| "unknown".into()),
        if s.provenance.dirty == Some(true) { " (with uncommitted changes)" } else { "" },
        s.provenance.cores,
        s.provenance.jobs,
        s.provenance.threads,
        s.provenance.suite.name(),
        s.provenance.command,
        crate::provenance::utc_of(s.provenance.started)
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
        out.push_str(&case_md(c));
    }
    out
}

/// One case's section of `index.md`: its description, plots, comparison, decomposition,
/// references, analyses and gates.
fn case_md(c: &CaseResult) -> String {
    let mut out = String::new();
    out.push_str(&format!("\n## {}\n\n{}\n\n", c.name, c.description));
    out.push_str(&format!(
        "![convergence]({0}/convergence.svg) ![work-precision]({0}/error_vs_time.svg)\n\n",
        c.name
    ));
    let others = c.other_measures();
    if !others.is_empty() {
        let imgs: Vec<String> = others
            .iter()
            .map(|m| format!("![{m}]({}/convergence_{m}.svg)", c.name))
            .collect();
        out.push_str(&format!("{}\n\n", imgs.join(" ")));
    }
    out.push_str(&format!("{FIGURE_DATA}\n\n"));
    if !c.profiles.is_empty() {
        out.push_str(&format!("![profile]({}/profile.svg)\n\n", c.name));
    }
    if !c.histories.is_empty() {
        out.push_str(&format!("![probe history]({}/history.svg)\n\n", c.name));
    }
    if !c.energies.is_empty() {
        out.push_str(&format!("![energy]({}/energy.svg)\n\n", c.name));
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
        out.push_str(&probe_references_md(c, name));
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
            "- Gate {} / {}: **{}** — {} ({}: {}){}\n",
            g.variant,
            g.measure,
            verdict_word(g.verdict),
            g.detail,
            if g.exact {
                "exact".to_string()
            } else {
                format!("expected order {:.1}", g.expected_order)
            },
            g.reason,
            g.known_failure
                .as_ref()
                .map(|k| format!(" Known failure: {k}"))
                .unwrap_or_default()
        ));
    }
    out
}

/// A case's "paper vs recommended" section (empty when it has none).
pub fn comparison_md(c: &CaseResult) -> String {
    let Some(cmp) = &c.comparison else {
        return String::new();
    };
    let [paper, recommended] = &cmp.variants;
    let mut out = format!(
        "### Paper vs recommended: `{paper}` against `{recommended}`\n\n![paper vs recommended]({0}/paper_vs_recommended.svg) ![error against run time]({0}/paper_vs_recommended_time.svg)\n\n",
        c.name
    );
    out.push_str(&format!(
        "| measure | order {paper} | order {recommended} | finest error {paper} | finest error {recommended} | at least as fast below {:.0e} |\n|---|---|---|---|---|---|\n",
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
            "\nLargest stable Courant number: `{paper}` {}, `{recommended}` {} ({}).\n\n",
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

/// The references of a functional at the material points its probe read, by level (the first
/// variant that has them; every variant probes the same markers), as one line; empty without.
fn probe_references_md(c: &CaseResult, name: &str) -> String {
    let by_level: Vec<String> = c
        .variants
        .iter()
        .map(|v| {
            v.levels
                .iter()
                .filter_map(|l| {
                    Some(format!(
                        "x{} {:.5e}",
                        l.refinement,
                        l.probe_references.get(name)?
                    ))
                })
                .collect::<Vec<_>>()
        })
        .find(|l| !l.is_empty())
        .unwrap_or_default();
    if by_level.is_empty() {
        return String::new();
    }
    format!(
        "  - its errors are against the reference at the material point the probe reads (the marker nearest the nominal point), by level: {}\n",
        by_level.join(", ")
    )
}

/// The finest level's relative error of a measure, or of a functional against its reference.
fn finest_relative(c: &CaseResult, variant: usize, measure: &str) -> f64 {
    c.error_series(variant, measure)
        .1
        .last()
        .copied()
        .unwrap_or(f64::NAN)
}

/// Each option alone: the observed order and finest error of every compared measure for the
/// paper's scheme, each single-option variant and the recommended one, and the finest error over
/// the paper's.
fn single_options_md(c: &CaseResult, cmp: &crate::compare::ComparisonResult) -> String {
    let names: Vec<&String> = std::iter::once(&cmp.variants[0])
        .chain(&cmp.options)
        .chain(std::iter::once(&cmp.variants[1]))
        .collect();
    let index = |n: &str| c.variants.iter().position(|v| v.name == n);
    let mut out = String::from("\nThe paper's scheme, each option alone on top of it, the second-order options together and the recommended preset (order / finest error, and the finest error over the paper's):\n\n| measure |");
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
