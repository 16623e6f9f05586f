//! `xtask run` interrupted with SIGINT (Ctrl-C): it stops after the current step, writes the
//! results up to then (marked interrupted) and exits 130; nothing under the output folder is a
//! truncated file that a reader would take for a complete one.
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn ctrl_c_keeps_the_results_so_far() {
    let dir = std::env::temp_dir().join(format!("mpfv-run-interrupt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // A 1D wave run for long enough that the interrupt lands inside it.
    let mut scene: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../verification/scenes/standing_wave_1d.json"
        ))
        .unwrap(),
    )
    .unwrap();
    scene["domain"]["cells"] = serde_json::json!([4096]);
    scene["end_time"] = serde_json::json!(10.0);
    scene["output"] = serde_json::json!({ "interval": 1.0e-3 });
    let f = dir.join("long.json");
    std::fs::write(&f, scene.to_string()).unwrap();
    let out = dir.join("out.json");
    let vtk = dir.join("vtk");
    let child = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["run", f.to_str().unwrap(), "--quiet", "--threads", "1"])
        .args([
            "--out",
            out.to_str().unwrap(),
            "--vtk",
            vtk.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run has written a few VTK frames, then interrupt it.
    let start = Instant::now();
    while std::fs::read_dir(&vtk).map(|d| d.count()).unwrap_or(0) < 6 {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the run wrote no frames"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
    let output = child.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(130), "{:?}", output.status);
    // About 5e6 steps at the initial time step: the estimate is printed at the start.
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        err.contains("note: about") && err.contains("steps"),
        "{err}"
    );
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(result["interrupted"], serde_json::json!(true));
    assert!(result["steps"].as_u64().unwrap() > 0);
    assert!(!result["diagnostics"].as_array().unwrap().is_empty());
    // Every visible VTK file is complete (temporary files are hidden and only ever renamed).
    for e in std::fs::read_dir(&vtk).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.trim_end().ends_with("</VTKFile>"),
            "{name} is truncated"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
