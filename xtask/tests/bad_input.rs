//! The bad-input table (issue 6): every way a scene, a case file or a command line can plausibly
//! be wrong gets one line on stderr naming the file, the JSON path and what is allowed, a
//! non-zero exit code, and no panic. Each row runs the real `xtask` binary.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::{json, Value};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mpfv-bad-input-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn good_scene() -> Value {
    json!({
        "dimension": 1,
        "domain": { "min": [0.0], "max": [1.0], "cells": [8] },
        "boundaries": { "x_min": "no_slip", "x_max": "traction_free" },
        "bodies": [{ "shape": { "box": { "min": [0.0], "max": [1.0] } },
                     "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 } }],
        "end_time": 0.001
    })
}

/// Runs xtask; returns (exit code, stderr).
fn xtask(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("xtask runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Asserts a clean failure: non-zero, no panic, one `error:` line containing every fragment.
fn assert_clean_error(what: &str, (code, err): (i32, String), fragments: &[&str]) {
    assert_ne!(code, 0, "{what}: accepted\n{err}");
    assert!(!err.contains("panicked"), "{what}: panicked\n{err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{what}: not one line:\n{err}");
    assert!(lines[0].starts_with("error: "), "{what}: {err}");
    for f in fragments {
        assert!(
            lines[0].contains(f),
            "{what}: `{f}` missing from\n  {}",
            lines[0]
        );
    }
}

type Edit = fn(&mut Value);

#[test]
fn bad_scenes_fail_cleanly_naming_path_and_allowed() {
    let dir = scratch("scenes");
    let edits: &[(&str, Edit, &[&str])] = &[
        (
            "wrong type",
            |s| s["end_time"] = json!("soon"),
            &["end_time: invalid type: string \"soon\", expected f64"],
        ),
        (
            "unknown field",
            |s| s["colour"] = json!(1),
            &["colour: unknown field `colour`, expected one of"],
        ),
        (
            "missing field",
            |s| {
                s.as_object_mut().unwrap().remove("end_time");
            },
            &["(root): missing field `end_time`"],
        ),
        (
            "missing boundary",
            |s| {
                s["boundaries"].as_object_mut().unwrap().remove("x_max");
            },
            &["boundaries.x_max"],
        ),
        (
            "out-of-range nu",
            |s| s["bodies"][0]["material"]["nu"] = json!(0.7),
            &["bodies[0].material.nu: 0.7 is not in (-1, 0.5)"],
        ),
        (
            "out-of-range cfl",
            |s| s["scheme"] = json!({ "cfl": 5.0 }),
            &["scheme.cfl: 5 is not in (0, 2]"],
        ),
        (
            "unknown option value",
            |s| s["scheme"] = json!({ "density": "fluffy" }),
            &["scheme.density: unknown variant `fluffy`, expected one of `compressible`"],
        ),
        (
            "inconsistent dimension",
            |s| s["domain"]["min"] = json!([0.0, 0.0]),
            &["domain.min: has 2 entries; the scene's dimension is 1"],
        ),
        (
            "gravity of another dimension",
            |s| s["body_force"] = json!({ "gravity": [0.0, -9.81] }),
            &["body_force.gravity: has 2 entries"],
        ),
        (
            "body outside the domain",
            |s| s["bodies"][0]["shape"]["box"] = json!({ "min": [2.0], "max": [3.0] }),
            &["bodies[0].shape: extends over [2, 3] on axis 0, outside the domain [0, 1]"],
        ),
        (
            "region outside the domain",
            |s| s["regions"] = json!([{ "shape": { "box": { "min": [5.0], "max": [6.0] } } }]),
            &["regions[0].shape: spans [5, 6] on axis 0, entirely outside the domain"],
        ),
        (
            "no bodies",
            |s| s["bodies"] = json!([]),
            &["bodies: is empty"],
        ),
        (
            "prescribed face without a solution",
            |s| s["boundaries"]["x_max"] = json!({ "prescribed": {} }),
            &["boundaries.x_max.prescribed: missing field `name`"],
        ),
        (
            "prescribed face with an unknown solution",
            |s| s["boundaries"]["x_max"] = json!({ "prescribed": { "name": "nope" } }),
            &["boundaries.x_max.prescribed.name: unknown solution 'nope'; known:"],
        ),
        (
            "initial field of another dimension",
            |s| s["initial"] = json!({ "name": "rigid_rotation", "params": { "omega": 1.0 } }),
            &["initial.name: 'rigid_rotation' is defined in 2D, not in 1D"],
        ),
        (
            "zero domain size",
            |s| s["domain"]["max"] = json!([0.0]),
            &["domain.max[0]: 0 must be greater than domain.min[0] = 0"],
        ),
        (
            "negative domain size",
            |s| s["domain"]["max"] = json!([-1.0]),
            &["domain.max[0]: -1 must be greater than"],
        ),
        (
            "zero cells",
            |s| s["domain"]["cells"] = json!([0]),
            &["domain.cells[0]: 0 is not in [1, 65536]"],
        ),
        (
            "negative cells",
            |s| s["domain"]["cells"] = json!([-3]),
            &["domain.cells[0]: -3 is negative; expected a whole number ≥ 0"],
        ),
        (
            "negative radius",
            |s| s["bodies"][0]["shape"] = json!({ "ball": { "centre": [0.5], "radius": -0.1 } }),
            &["bodies[0].shape.ball.radius: -0.1 is not in (0, inf)"],
        ),
        (
            "zero end time",
            |s| s["end_time"] = json!(0.0),
            &["end_time: 0 is not in (0, inf)"],
        ),
        (
            "negative output interval",
            |s| s["output"] = json!({ "interval": -1.0 }),
            &["output.interval: -1 is not in (0, inf)"],
        ),
        (
            "markers per cell 0",
            |s| s["markers_per_cell"] = json!(0),
            &["markers_per_cell: 0 is not in [1, 8]"],
        ),
        (
            "jitter too large",
            |s| s["marker_jitter"] = json!({ "fraction": 0.7 }),
            &["marker_jitter.fraction: 0.7 is not in [0, 0.5)"],
        ),
        (
            "more bodies than the 16-bit body index holds",
            |s| {
                let b = s["bodies"][0].clone();
                s["bodies"] = Value::Array(vec![b; 65_537]);
            },
            &["bodies: 65537 bodies; at most 65536"],
        ),
        (
            "a second body overlapping the first",
            |s| {
                let mut b = s["bodies"][0].clone();
                b["shape"] = json!({ "box": { "min": [0.5], "max": [0.75] } });
                s["bodies"].as_array_mut().unwrap().push(b);
            },
            &[
                "bodies[1].shape: overlaps bodies[0]",
                "bodies must not overlap",
            ],
        ),
        (
            "a body too small to get a marker",
            |s| {
                s["bodies"][0]["shape"] = json!({ "box": { "min": [0.0], "max": [0.5] } });
                let mut b = s["bodies"][0].clone();
                b["shape"] = json!({ "box": { "min": [0.51], "max": [0.52] } });
                s["bodies"].as_array_mut().unwrap().push(b);
            },
            &["bodies[1].shape: no marker falls inside it"],
        ),
        (
            "a mesh larger than the memory available",
            |s| {
                s["dimension"] = json!(3);
                s["domain"] = json!({ "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0], "cells": [645, 645, 645] });
                s["boundaries"] = json!({ "x_min": "no_slip", "x_max": "traction_free", "y_min": "slip", "y_max": "slip", "z_min": "slip", "z_max": "slip" });
                s["bodies"][0]["shape"] =
                    json!({ "box": { "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0] } });
            },
            &[
                "markers_per_cell: the scene needs about",
                "2.683e8 cells",
                "(domain.cells)",
                "GiB available",
                "--allow-large-memory",
            ],
        ),
        (
            "an end time that implies 1e12 steps",
            |s| s["end_time"] = json!(1.0e9),
            &[
                "end_time: 1e9 s at the Courant number",
                "steps, more than the limit of 1e8",
                "--allow-long-run",
            ],
        ),
        (
            "an output interval of 1e-12 s",
            |s| s["output"] = json!({ "interval": 1.0e-12 }),
            &[
                "output.interval: 1e-12 s with end_time",
                "frames, more than the limit of 1e6",
                "--allow-long-run",
            ],
        ),
        (
            "a number in quotes",
            |s| s["end_time"] = json!("NaN"),
            &[
                "end_time: invalid type: string \"NaN\"",
                "write a finite number",
            ],
        ),
    ];
    for (what, edit, fragments) in edits {
        let mut s = good_scene();
        edit(&mut s);
        let f = dir.join("scene.json");
        std::fs::write(&f, s.to_string()).unwrap();
        let out = dir.join("out.json");
        let r = xtask(&[
            "run",
            f.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        let mut all = vec![f.to_str().unwrap()];
        all.extend_from_slice(fragments);
        assert_clean_error(what, r, &all);
    }
    // Texts that are not a scene at all.
    let with = |bad: &str| {
        let mut s = good_scene();
        s["bodies"][0]["material"]["rho0"] = json!("__BAD__");
        s.to_string().replace("\"__BAD__\"", bad)
    };
    let texts: &[(&str, String, &str)] = &[
        (
            "NaN in JSON",
            with("NaN"),
            "bodies[0].material.rho0: `NaN` is not a JSON number",
        ),
        (
            "infinity in JSON",
            with("Infinity"),
            "bodies[0].material.rho0: `Infinity` is not a JSON number",
        ),
        ("empty file", String::new(), "(file): empty input"),
        ("whitespace only", "  \n ".into(), "(file): empty input"),
        (
            "an array",
            "[1, 2]".into(),
            "(file): a scene is a JSON object",
        ),
        (
            "truncated",
            good_scene().to_string()[..40].to_string(),
            "EOF while parsing",
        ),
        (
            "a number beyond f64",
            with("1e999"),
            "bodies[0].material.rho0: a number out of the range of a 64-bit float",
        ),
        (
            "a second, invalid scene after the first",
            format!("{}\n{{\"dimension\": 9}}", good_scene()),
            "(file): text after the JSON object at line 2 column 1",
        ),
    ];
    for (what, text, fragment) in texts {
        let f = dir.join("scene.json");
        std::fs::write(&f, text).unwrap();
        let r = xtask(&[
            "run",
            f.to_str().unwrap(),
            "--quiet",
            "--out",
            dir.join("o.json").to_str().unwrap(),
        ]);
        assert_clean_error(what, r, &[fragment]);
    }
    // Not UTF-8: the byte where it stops being text.
    let f = dir.join("latin1.json");
    let mut bytes = good_scene().to_string().into_bytes();
    bytes.splice(2..2, [0xE9u8]);
    std::fs::write(&f, bytes).unwrap();
    assert_clean_error(
        "a scene that is not UTF-8",
        xtask(&["run", f.to_str().unwrap(), "--quiet"]),
        &["not UTF-8 text: invalid byte at offset 2"],
    );
    // An absurd thread count.
    assert_clean_error(
        "--threads far beyond the cores",
        xtask(&[
            "run",
            "../verification/scenes/standing_wave_1d.json",
            "--quiet",
            "--threads",
            "100000",
        ]),
        &["--threads 100000: at most", "0 uses every core"],
    );
    // A directory, and a missing file.
    let d = dir.join("folder.json");
    std::fs::create_dir_all(&d).unwrap();
    assert_clean_error(
        "a directory",
        xtask(&["run", d.to_str().unwrap(), "--quiet"]),
        &["is a directory"],
    );
    assert_clean_error(
        "a missing file",
        xtask(&["run", "no/such/scene.json", "--quiet"]),
        &["no/such/scene.json"],
    );
}

/// `xtask verify` on a folder holding one case file with `text` (`None`: a directory named
/// `x.json` instead); returns the case file's path and the outcome.
fn verify_one(name: &str, text: Option<&str>) -> (String, (i32, String)) {
    let dir = scratch(name);
    let f = match text {
        Some(t) => {
            let f = dir.join("case.json");
            std::fs::write(&f, t).unwrap();
            f
        }
        None => {
            let f = dir.join("x.json");
            std::fs::create_dir_all(&f).unwrap();
            f
        }
    };
    let out = dir.join("out");
    let r = xtask(&[
        "verify",
        "--cases",
        dir.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    (f.display().to_string(), r)
}

fn good_case() -> Value {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../verification/wave_standing_1d.json"),
    )
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn bad_case_files_fail_cleanly_naming_path_and_allowed() {
    let edits: &[(&str, Edit, &[&str])] = &[
        (
            "unknown field",
            |c| c["colour"] = json!(1),
            &["colour: unknown field `colour`"],
        ),
        (
            "missing scene",
            |c| {
                c.as_object_mut().unwrap().remove("scene");
            },
            &["(root): missing field `scene`"],
        ),
        (
            "bad measure",
            |c| c["measures"] = json!(["rho_l7"]),
            &["measures[0]: field 'rho' is not one of"],
        ),
        (
            "gate on an unknown measure",
            |c| c["gates"][0]["measure"] = json!("foo"),
            &["gates[0].measure: 'foo' is not one of the case's measures"],
        ),
        (
            "gate on an unknown variant",
            |c| c["gates"][0]["variant"] = json!("foo"),
            &["gates[0].variant: 'foo' is not one of the case's variants"],
        ),
        (
            "comparison of an unknown variant",
            |c| c["comparison"]["recommended"] = json!("better"),
            &["comparison.recommended: 'better' is not one of the case's variants"],
        ),
        (
            "comparison with an unknown key",
            |c| c["comparison"]["baseline"] = json!("compressible"),
            &["comparison.baseline: unknown field `baseline`, expected one of `paper`, `recommended`, `options`"],
        ),
        (
            "wrong type",
            |c| c["gates"][0]["expected_order"] = json!("high"),
            &["gates[0].expected_order: invalid type: string \"high\""],
        ),
        (
            "a gate with the old min_order",
            |c| c["gates"][0]["min_order"] = json!(0.9),
            &["gates[0].min_order: unknown field `min_order`"],
        ),
        (
            "an error limit without its source",
            |c| {
                c["gates"][0]["max_error"] = json!(0.01);
                let gate = c["gates"][0].as_object_mut().unwrap();
                gate.remove("max_error_source");
            },
            &["gates[0].max_error_source: missing: a max_error must come from an outside reference"],
        ),
        (
            "a tolerance without its reason",
            |c| c["gates"][0]["tolerance"] = json!(0.5),
            &["gates[0].tolerance_reason: missing"],
        ),
        (
            "an empty known-failure reason",
            |c| c["gates"][0]["known_failure"] = json!(" "),
            &["gates[0].known_failure: empty"],
        ),
        (
            "variant with a bad option",
            |c| c["variants"][0]["scheme"]["density"] = json!("fluffy"),
            &["variants[0].scheme", "unknown variant `fluffy`"],
        ),
        (
            "descending refinements",
            |c| c["study"]["refinements"] = json!([2, 1]),
            &["study.refinements: [2, 1] must be at least two ascending"],
        ),
        (
            "too many quick levels",
            |c| c["study"]["quick_levels"] = json!(9),
            &["study.quick_levels: 9 is not in [2, 4]"],
        ),
        (
            "unknown study kind",
            |c| c["study"]["kind"] = json!("sideways"),
            &["study.kind: unknown variant `sideways`"],
        ),
        (
            "unknown reference",
            |c| c["reference"]["name"] = json!("nope"),
            &["reference: unknown solution 'nope'"],
        ),
        (
            "bad scene inside",
            |c| c["scene"]["bodies"][0]["material"]["nu"] = json!(0.7),
            &["scene: bodies[0].material.nu: 0.7 is not in (-1, 0.5)"],
        ),
    ];
    for (i, (what, edit, fragments)) in edits.iter().enumerate() {
        let mut c = good_case();
        edit(&mut c);
        let (f, r) = verify_one(&format!("case{i}"), Some(&c.to_string()));
        let mut all = vec![f.as_str()];
        all.extend_from_slice(fragments);
        assert_clean_error(what, r, &all);
    }
    let mut c = good_case();
    c["scene"]["initial"]["params"]["amplitude"] = json!("__BAD__");
    let nan = c.to_string().replace("\"__BAD__\"", "NaN");
    let (_, r) = verify_one("case_nan", Some(&nan));
    assert_clean_error(
        "NaN in a case",
        r,
        &["scene.initial.params.amplitude: `NaN` is not a JSON number"],
    );
    let (_, r) = verify_one("case_empty", Some(""));
    assert_clean_error("empty case", r, &["(file): empty"]);
    let (_, r) = verify_one("case_dir", None);
    assert_clean_error(
        "a directory named like a case",
        r,
        &["x.json", "is a directory"],
    );
    let empty = std::env::temp_dir().join(format!("mpfv-empty-cases-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    let r = xtask(&[
        "verify",
        "--cases",
        empty.to_str().unwrap(),
        "--quiet",
        "--gate",
    ]);
    assert_clean_error(
        "a case folder with no case files, with --gate",
        r,
        &["no case files (*.json)"],
    );
    let _ = std::fs::remove_dir_all(&empty);
    // A report that cannot be written: the error names the file, not only the case.
    let blocked = scratch("blocked");
    std::fs::write(
        blocked.join("wave_standing_1d"),
        "a file where the case folder goes",
    )
    .unwrap();
    let r = xtask(&[
        "verify",
        "--case",
        "wave_standing_1d",
        "--quick",
        "--quiet",
        "--cases",
        "../verification",
        "--out",
        blocked.to_str().unwrap(),
    ]);
    assert_clean_error(
        "a report folder that cannot be created",
        r,
        &[
            "writing the report of case wave_standing_1d",
            "wave_standing_1d/results.json",
        ],
    );
    let r = xtask(&["verify", "--cases", "no/such/folder", "--quiet"]);
    assert_clean_error(
        "a missing case folder",
        r,
        &["no/such/folder", "cannot read the case folder"],
    );
    let r = xtask(&[
        "verify",
        "--case",
        "nope",
        "--quiet",
        "--cases",
        "../verification",
    ]);
    assert_clean_error(
        "an unknown case",
        r,
        &[
            "--case nope: no such case; known: ",
            "cantilever_2d,",
            "wave_travelling_1d",
        ],
    );
}

#[test]
fn bad_command_lines_fail_without_panic() {
    for args in [
        &["verify", "--threads", "many"][..],
        &["stress", "--study", "nope", "--quiet"],
        &["run"],
        &["bench-nothing"],
        &["verify", "--readme", "sideways"],
        &["bench", "--threads", "0"],
    ] {
        let (code, err) = xtask(args);
        assert_ne!(code, 0, "{args:?} accepted");
        assert!(!err.contains("panicked"), "{args:?} panicked:\n{err}");
        assert!(
            err.lines().next().is_some_and(|l| l.starts_with("error:")),
            "{args:?}:\n{err}"
        );
    }
    let (_, err) = xtask(&["stress", "--study", "nope", "--quiet"]);
    assert!(
        err.contains("--study nope: no such study; known: cfl_sweep"),
        "{err}"
    );
    let out = scratch("bench");
    let r = xtask(&[
        "bench",
        "--no-suite",
        "--quiet",
        "--scenes",
        "no/such/folder",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_clean_error(
        "bench without its scenes",
        r,
        &["no/such/folder/bench_block_2d.json"],
    );
}
