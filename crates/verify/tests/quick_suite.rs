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
    let out = std::env::temp_dir().join(format!("mpfv-quick-{}", std::process::id()));
    let opts = SuiteOptions {
        cases_dir: concat!(env!("CARGO_MANIFEST_DIR"), "/../../verification").into(),
        out_dir: out.clone(),
        quick: true,
        case: None,
        threads: 1,
        jobs: 2,
        progress: false,
        cancel: None,
    };
    let summary = run_suite(&opts).unwrap();
    assert!(out.join("summary.json").is_file() && out.join("index.html").is_file());
    assert!(summary.missing.is_empty());
    let failed = report::gate_failures(&summary, false);
    assert!(failed.is_empty(), "failed gates:\n{}", failed.join("\n"));
    // Every built-in case compares the paper's scheme with the improved options.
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
    let _ = std::fs::remove_dir_all(&out);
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
