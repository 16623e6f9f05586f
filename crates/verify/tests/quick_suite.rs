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
    insta::assert_snapshot!("quick_suite_orders", report::snapshot_table(&summary));
    let _ = std::fs::remove_dir_all(&out);
}
