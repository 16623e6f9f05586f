//! Cases run side by side (`jobs`) give the same results as one at a time: the solver's bits do
//! not depend on its thread count, and the scheduler only changes which worker runs a case.

use mpfv_verify::{run_suite, SuiteOptions};

/// The built-in suite's case files.
const SUITE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../verification");

/// The report's JSON without what depends on the machine's timing.
fn without_timings(v: serde_json::Value) -> serde_json::Value {
    match v {
        serde_json::Value::Object(m) => m
            .into_iter()
            .filter(|(k, _)| !matches!(k.as_str(), "run_time" | "peak_memory" | "speed"))
            .map(|(k, x)| (k, without_timings(x)))
            .collect(),
        serde_json::Value::Array(a) => a.into_iter().map(without_timings).collect(),
        x => x,
    }
}

fn results(dir: &std::path::Path, case: &str) -> serde_json::Value {
    let path = dir.join(case).join("results.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    without_timings(serde_json::from_str(&text).unwrap())
}

#[test]
fn two_cases_side_by_side_give_the_results_of_one_at_a_time() {
    let root = std::env::temp_dir().join(format!("mpfv-schedule-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let cases = root.join("cases");
    std::fs::create_dir_all(&cases).unwrap();
    let names = ["mms_1d", "wave_standing_1d", "compression_1d"];
    for n in names {
        std::fs::copy(
            std::path::Path::new(SUITE).join(format!("{n}.json")),
            cases.join(format!("{n}.json")),
        )
        .unwrap();
    }
    let run = |jobs: usize, out: &str| {
        let out = root.join(out);
        let summary = run_suite(&SuiteOptions {
            suite: mpfv_verify::Suite::Quick,
            threads: 1,
            jobs,
            ..SuiteOptions::new(&cases, &out)
        })
        .unwrap();
        assert_eq!(summary.provenance.jobs, jobs);
        // The summary lists the cases in suite order (file names), whoever finished first.
        let order: Vec<&str> = summary.cases.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(order, ["compression_1d", "mms_1d", "wave_standing_1d"]);
        out
    };
    let one = run(1, "one");
    let two = run(2, "two");
    for n in names {
        assert_eq!(results(&one, n), results(&two, n), "case {n}");
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn too_many_jobs_is_refused_with_the_limit() {
    let err = run_suite(&SuiteOptions {
        suite: mpfv_verify::Suite::Quick,
        jobs: 100_000,
        ..SuiteOptions::new(SUITE, std::env::temp_dir().join("mpfv-schedule-never"))
    })
    .unwrap_err()
    .to_string();
    assert!(err.contains("--jobs 100000: at most"), "{err}");
}

fn filtered(
    variants: &[&str],
    levels: &[u32],
    out: &str,
) -> Result<mpfv_verify::report::Summary, mpfv_verify::Error> {
    run_suite(&SuiteOptions {
        suite: mpfv_verify::Suite::Quick,
        case: Some("wave_standing_1d".into()),
        threads: 1,
        variants: variants.iter().map(|s| s.to_string()).collect(),
        levels: levels.to_vec(),
        jobs: 1,
        ..SuiteOptions::new(
            SUITE,
            std::env::temp_dir().join(format!("mpfv-filter-{out}-{}", std::process::id())),
        )
    })
}

#[test]
fn variant_and_level_filters_run_only_what_they_name() {
    let s = filtered(&["improved", "compressible"], &[2, 4], "some").unwrap();
    let c = &s.cases[0];
    let names: Vec<&str> = c.variants.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["compressible", "improved"]);
    for v in &c.variants {
        let levels: Vec<u32> = v.levels.iter().map(|l| l.refinement).collect();
        assert_eq!(levels, [2, 4], "{}", v.name);
    }
    // The gates of a variant left out are NOT RUN: a filtered run cannot pass as the suite.
    let s = filtered(&["compressible"], &[1, 2], "one").unwrap();
    let failures = mpfv_verify::report::gate_failures(&s, false);
    assert!(
        failures
            .iter()
            .any(|f| f.contains("improved") && f.contains("NOT RUN")),
        "{failures:?}"
    );
}

#[test]
fn unknown_variants_and_levels_are_refused_with_what_there_is() {
    let e = filtered(&["nope"], &[], "variant").unwrap_err().to_string();
    assert!(
        e.contains("--variant nope") && e.contains("improved"),
        "{e}"
    );
    let e = filtered(&[], &[3], "level").unwrap_err().to_string();
    assert!(e.contains("--levels 3") && e.contains("1, 2, 4"), "{e}");
}

#[test]
fn resume_takes_the_finished_levels_of_the_same_run() {
    let out = std::env::temp_dir().join(format!("mpfv-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let opts = |levels: &[u32], resume: bool| SuiteOptions {
        suite: mpfv_verify::Suite::Quick,
        case: Some("wave_standing_1d".into()),
        threads: 1,
        variants: vec!["compressible".into()],
        levels: levels.to_vec(),
        jobs: 1,
        resume,
        ..SuiteOptions::new(SUITE, &out)
    };
    let first = run_suite(&opts(&[1, 2], false)).unwrap();
    let second = run_suite(&opts(&[1, 2, 4], true)).unwrap();
    let levels = |s: &mpfv_verify::report::Summary| s.cases[0].variants[0].levels.clone();
    let (a, b) = (levels(&first), levels(&second));
    assert_eq!(b.len(), 3);
    assert!(!b[2].reused, "a level the first run did not have runs");
    if a[0].key.is_some() {
        // A clean checkout: the code has an identity, and the two levels are taken as they were.
        for k in 0..2 {
            assert!(b[k].reused, "level x{}", b[k].refinement);
            assert_eq!(a[k].key, b[k].key);
            assert_eq!(a[k].errors, b[k].errors);
            assert_eq!(a[k].run_time, b[k].run_time);
        }
    } else {
        // Uncommitted changes: no code identity, so nothing can be taken.
        assert!(b.iter().all(|l| !l.reused && l.key.is_none()));
    }
    let _ = std::fs::remove_dir_all(&out);
}
