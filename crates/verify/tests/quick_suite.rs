//! The quick suite end to end: no gate fails, the table of observed orders (rounded to one
//! decimal) matches the reviewed snapshot, and every finest-level error is within
//! `REGRESSION_TOLERANCE` of the stored one (`tests/reference/quick_finest_errors.json`), so a
//! loss of accuracy at the same order fails. `MPFV_UPDATE_REFERENCE=1` rewrites the stored
//! errors after an intended change (review the diff).
use std::collections::BTreeMap;

use mpfv_verify::{report, run_suite, SuiteOptions};

const REFERENCE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/reference/quick_finest_errors.json"
);

#[test]
fn quick_suite_passes_and_matches_snapshot() {
    // `MPFV_QUICK_SUITE_OUT` keeps the run's report there (CI hands it to the quick gate,
    // `cargo xtask verify --quick --gate --resume`, which then reruns no level).
    let kept = std::env::var_os("MPFV_QUICK_SUITE_OUT").map(std::path::PathBuf::from);
    let out = kept
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join(format!("mpfv-quick-{}", std::process::id())));
    let opts = SuiteOptions {
        suite: mpfv_verify::Suite::Quick,
        threads: 1,
        jobs: 2,
        ..SuiteOptions::new(
            concat!(env!("CARGO_MANIFEST_DIR"), "/../../verification"),
            &out,
        )
    };
    let summary = run_suite(&opts).unwrap();
    assert!(out.join("summary.json").is_file() && out.join("index.html").is_file());
    assert!(summary.missing.is_empty());
    let failed = report::gate_failures(&summary, false);
    assert!(failed.is_empty(), "failed gates:\n{}", failed.join("\n"));
    every_path_has_a_quick_gate(&summary);
    // Every built-in case compares the paper's scheme with the recommended options.
    for c in &summary.cases {
        let cmp = c
            .comparison
            .as_ref()
            .unwrap_or_else(|| panic!("{}: no comparison", c.name));
        assert!(!cmp.measures.is_empty(), "{}: nothing compared", c.name);
        assert!(
            out.join(&c.name).join("paper_vs_recommended.svg").is_file(),
            "{}",
            c.name
        );
        assert!(
            out.join(&c.name)
                .join("paper_vs_recommended_time.svg")
                .is_file(),
            "{}",
            c.name
        );
    }
    let index = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert_eq!(
        index.matches("### Paper vs recommended").count(),
        summary.cases.len()
    );
    insta::assert_snapshot!("quick_suite_orders", report::snapshot_table(&summary));
    every_chart_has_its_data(&out, &summary);
    // The HTML index table: as many cells in each row as headings, the verdict coloured.
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let table = &html[html.find("<table>").unwrap()..html.find("</table>").unwrap()];
    let headings = table.matches("<th>").count();
    for row in table.split("<tr>").skip(2) {
        assert_eq!(row.matches("<td").count(), headings, "row {row}");
    }
    assert!(table.contains("<td class=\"pass\">pass</td>"));

    let now = report::finest_errors(&summary);
    if std::env::var_os("MPFV_UPDATE_REFERENCE").is_some() {
        std::fs::write(
            REFERENCE,
            serde_json::to_string_pretty(&now).unwrap() + "\n",
        )
        .unwrap();
    }
    let stored: BTreeMap<String, f64> =
        serde_json::from_str(&std::fs::read_to_string(REFERENCE).unwrap()).unwrap();
    let diff = report::compare_finest_errors(&stored, &now, report::REGRESSION_TOLERANCE);
    assert!(
        diff.is_empty(),
        "finest-level errors changed (MPFV_UPDATE_REFERENCE=1 to accept):\n{}",
        diff.join("\n")
    );
    if kept.is_none() {
        let _ = std::fs::remove_dir_all(&out);
    }
}

/// Physics paths (rows of the coverage matrix: every option value, material law, face kind,
/// body force, the free surface, partly filled cells, region kinds, each law at finite strain)
/// that no quick gate checks today, each with why. Any other row without a gated quick variant
/// fails; a row listed here that a gate has come to check fails too, so that the list stays true.
const UNCHECKED: [(&str, &str); 2] = [
    (
        "region = moving",
        "no built-in case moves a region (every clamp is at rest); a prescribed-motion region needs an exact solution to gate against",
    ),
    (
        "scheme.stress_force = divergence_hourglass",
        "the hourglass control of the paper's force (issue 42 item 3) delays the cantilever's odd-even instability but does not yet make it stable, so no case gates it",
    ),
];

fn every_path_has_a_quick_gate(summary: &mpfv_verify::report::Summary) {
    let empty = summary.coverage.empty_rows();
    let unchecked: Vec<&&str> = empty
        .iter()
        .filter(|r| !UNCHECKED.iter().any(|(u, _)| u == *r))
        .collect();
    assert!(
        unchecked.is_empty(),
        "physics paths no quick gate checks: {unchecked:?}"
    );
    for (row, _) in UNCHECKED {
        assert!(
            summary.coverage.rows.iter().any(|(r, _)| r == row),
            "{row}: no such row of the coverage matrix"
        );
        assert!(
            empty.contains(&row),
            "{row} is gated now: take it off UNCHECKED"
        );
    }
}

/// Every chart of the report folder has its CSV and pgfplots `.tex` beside it, each CSV holds
/// the series its header lists, each `.tex` reads its own CSV; every measure of a case has its
/// convergence chart; the LaTeX tables are written.
fn every_chart_has_its_data(out: &std::path::Path, summary: &mpfv_verify::report::Summary) {
    let mut charts = 0;
    let mut stack = vec![out.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "png") {
                continue;
            }
            charts += 1;
            let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
            let csv = std::fs::read_to_string(path.with_extension("csv"))
                .unwrap_or_else(|e| panic!("{}: no CSV beside it ({e})", path.display()));
            let tex = std::fs::read_to_string(path.with_extension("tex"))
                .unwrap_or_else(|e| panic!("{}: no .tex beside it ({e})", path.display()));
            assert!(
                csv.contains("# written by mpfv ") && csv.contains("commit"),
                "{stem}.csv: no provenance"
            );
            let series = csv.lines().filter(|l| l.starts_with("# series ")).count();
            let data: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).collect();
            assert!(
                data[0].starts_with("series,x,y"),
                "{stem}.csv: header {:?}",
                data[0]
            );
            for row in &data[1..] {
                let index: usize = row.split(',').next().unwrap().parse().unwrap();
                assert!(
                    index < series,
                    "{stem}.csv: row of series {index} of {series}"
                );
            }
            assert_eq!(
                tex.matches(&format!("{{{stem}.csv}};")).count(),
                series,
                "{stem}.tex: one \\addplot per series of {stem}.csv"
            );
        }
    }
    assert!(
        charts > 50,
        "only {charts} charts in the quick suite's report"
    );
    for c in &summary.cases {
        for m in c.other_measures() {
            assert!(
                out.join(&c.name)
                    .join(format!("convergence_{m}.png"))
                    .is_file(),
                "{}: {m}",
                c.name
            );
        }
        assert!(out.join(&c.name).join("errors.tex").is_file(), "{}", c.name);
    }
    let orders = std::fs::read_to_string(out.join("orders.tex")).unwrap();
    assert!(orders.contains("\\toprule") && orders.contains("\\end{longtable}"));
}

/// The regression guard can fail: a twofold error at the same order is caught, a change within
/// the tolerance is not, and a measure that disappears is reported.
#[test]
fn regression_guard_catches_a_twofold_error() {
    let stored: BTreeMap<String, f64> = [("a/b/velocity_l2".to_string(), 1e-3)].into();
    let same: BTreeMap<String, f64> = [("a/b/velocity_l2".to_string(), 1.02e-3)].into();
    let worse: BTreeMap<String, f64> = [("a/b/velocity_l2".to_string(), 2e-3)].into();
    let tol = report::REGRESSION_TOLERANCE;
    assert!(report::compare_finest_errors(&stored, &same, tol).is_empty());
    let d = report::compare_finest_errors(&stored, &worse, tol);
    assert_eq!(d.len(), 1);
    assert!(d[0].contains("loss of accuracy"), "{}", d[0]);
    assert_eq!(
        report::compare_finest_errors(&stored, &BTreeMap::new(), tol).len(),
        1
    );
}
