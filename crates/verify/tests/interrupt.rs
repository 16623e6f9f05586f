//! Interrupting the suite (what Ctrl-C does through the cancel flag) keeps every finished level
//! on disk and reports what is missing.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use mpfv_verify::{run_suite, SuiteOptions};

fn opts(out: &std::path::Path, case: Option<&str>, cancel: Arc<AtomicBool>) -> SuiteOptions {
    SuiteOptions {
        suite: mpfv_verify::Suite::Quick,
        case: case.map(String::from),
        threads: 1,
        jobs: 1,
        cancel: Some(cancel),
        ..SuiteOptions::new(
            concat!(env!("CARGO_MANIFEST_DIR"), "/../../verification"),
            out,
        )
    }
}

#[test]
fn an_interrupt_mid_level_keeps_what_finished_and_says_what_is_missing() {
    let out = std::env::temp_dir().join(format!("mpfv-interrupt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let cancel = Arc::new(AtomicBool::new(false));
    let c = cancel.clone();
    // Interrupt once the first level has been written: the next level (seconds long) is then
    // running, whatever the machine's load (a fixed delay could land before the case starts).
    let first = out.join("cantilever_2d").join("results.json");
    let timer = std::thread::spawn(move || {
        let start = std::time::Instant::now();
        while !first.is_file() && start.elapsed() < std::time::Duration::from_secs(300) {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
        c.store(true, Ordering::SeqCst);
    });
    let summary = run_suite(&opts(&out, Some("cantilever_2d"), cancel)).unwrap();
    timer.join().unwrap();
    assert!(summary.interrupted);
    assert_eq!(summary.missing, vec!["cantilever_2d".to_string()]);
    let case = &summary.cases[0];
    let levels: Vec<_> = case.variants.iter().flat_map(|v| v.levels.iter()).collect();
    assert!(levels.iter().any(|l| l.interrupted), "{levels:?}");
    assert!(!case.missing_levels.is_empty());
    // On disk: the partial case and a summary that names what is missing.
    assert!(out.join("cantilever_2d").join("results.json").is_file());
    let index = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(
        index.contains("Not finished (interrupted by the user):** cantilever_2d"),
        "{index}"
    );
    assert!(index.contains("levels not run (interrupted)"), "{index}");
    // Its gates did not run: NOT RUN (which fails --gate), never a FAIL of the scheme.
    assert!(!case.gates.is_empty());
    for g in &case.gates {
        assert_eq!(
            g.verdict,
            mpfv_verify::analysis::Verdict::NotRun,
            "{}: {}",
            g.measure,
            g.detail
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_interrupt_before_the_start_runs_nothing_and_reports_everything_missing() {
    let out = std::env::temp_dir().join(format!("mpfv-interrupt0-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let summary = run_suite(&opts(&out, None, Arc::new(AtomicBool::new(true)))).unwrap();
    assert!(summary.interrupted && summary.cases.is_empty());
    assert!(summary.missing.len() >= 5, "{:?}", summary.missing);
    assert!(out.join("summary.json").is_file());
    let _ = std::fs::remove_dir_all(&out);
}
