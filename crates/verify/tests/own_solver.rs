//! An outside solver gets a full report through library calls alone: the worked example
//! (`examples/own_solver.rs`, a Lax–Wendroff solver written for it) is registered, run through
//! the standing-wave case beside the paper's scheme, and its observed orders are the ones its
//! analysis gives (second order), the paper's scheme's first.

#[path = "../examples/own_solver.rs"]
mod own_solver;

#[test]
fn an_outside_solver_runs_through_a_case_and_reports_its_orders() {
    let out = std::env::temp_dir().join(format!("mpfv-own-solver-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let result = own_solver::run(&out, true).unwrap();
    let lw = own_solver::orders(&result, "lax_wendroff");
    assert_eq!(lw.len(), 2, "{lw:?}");
    for (measure, order) in &lw {
        // Lax–Wendroff is second order in h at a fixed Courant number.
        assert!(
            (order - 2.0).abs() < 0.2,
            "lax_wendroff {measure}: order {order}"
        );
    }
    for (measure, order) in own_solver::orders(&result, "compressible") {
        assert!(
            order > 0.8 && order < 1.5,
            "compressible {measure}: order {order}"
        );
    }
    let dir = out.join("wave_standing_1d");
    for f in [
        "results.json",
        "convergence.png",
        "convergence.csv",
        "convergence.tex",
        "errors.tex",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let results = std::fs::read_to_string(dir.join("results.json")).unwrap();
    assert!(results.contains("\"lax_wendroff_1d\""));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_case_naming_an_unknown_solver_is_refused_with_the_known_ones() {
    let text = include_str!("../../../verification/wave_standing_1d.json");
    let mut case: serde_json::Value = serde_json::from_str(text).unwrap();
    case["variants"] = serde_json::json!([{ "name": "x", "solver": "no_such_solver" }]);
    case["gates"] = serde_json::json!([]);
    case["comparison"] = serde_json::Value::Null;
    case["decomposition"] = serde_json::Value::Null;
    let e = mpfv_verify::load_case("t.json", &case.to_string())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown solver 'no_such_solver'") && e.contains("eulerian_marker"),
        "{e}"
    );
}
