//! The quick suite end to end: every gate passes, and the table of observed orders (rounded to
//! one decimal) matches the reviewed snapshot, so a change in accuracy shows up in review.
use mpfv_verify::{report, run_suite, SuiteOptions};

#[test]
fn quick_suite_passes_and_matches_snapshot() {
    let out = std::env::temp_dir().join(format!("mpfv-quick-{}", std::process::id()));
    let opts = SuiteOptions {
        cases_dir: concat!(env!("CARGO_MANIFEST_DIR"), "/../../verification").into(),
        out_dir: out.clone(),
        quick: true,
        case: None,
        threads: 2,
        progress: false,
        cancel: None,
    };
    let summary = run_suite(&opts).unwrap();
    assert!(out.join("summary.json").is_file() && out.join("index.html").is_file());
    assert!(summary.missing.is_empty());
    let failed = report::failed_gates(&summary);
    assert!(failed.is_empty(), "failed gates:\n{}", failed.join("\n"));
    // Every built-in case compares the paper's scheme with the improved options (issue 8).
    for c in &summary.cases {
        let cmp = c
            .comparison
            .as_ref()
            .unwrap_or_else(|| panic!("{}: no comparison", c.name));
        assert!(!cmp.measures.is_empty(), "{}: nothing compared", c.name);
        assert!(
            out.join(&c.name).join("paper_vs_improved.svg").is_file(),
            "{}",
            c.name
        );
        assert!(
            out.join(&c.name)
                .join("paper_vs_improved_time.svg")
                .is_file(),
            "{}",
            c.name
        );
    }
    let index = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert_eq!(
        index.matches("### Paper vs improved").count(),
        summary.cases.len()
    );
    insta::assert_snapshot!("quick_suite_orders", report::snapshot_table(&summary));
    let _ = std::fs::remove_dir_all(&out);
}
