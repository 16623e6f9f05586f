//! `cargo xtask stress` (docs/design.md §7): numerical-stability studies of the scheme, each
//! with a stated pass criterion, results and plots in `reports/stress/<study>/`, and a summary in
//! `reports/stress/index.md` and `stress.json`. Scenes are built from the user-facing scenes in
//! `verification/scenes/` with the study's changes applied; every scene a study ran can be
//! re-run alone from the `scenes/` folder of its report with `cargo xtask run`.

pub mod cfl;
pub mod deformation;
pub mod driver;
pub mod hard;
pub mod long;

use mpfv_verify::error::At;
use mpfv_verify::Error;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use mpfv_analytic::cantilever::{Cantilever, Section};
use mpfv_analytic::{Elastic, Model};
use mpfv_solver::Scene;
use serde::Serialize;
use serde_json::Value;

use mpfv_verify::files::{to_json, write_atomic};

/// Options of `cargo xtask stress`.
#[derive(Clone, Debug)]
pub struct StressOptions {
    /// Folder of the base scenes (`verification/scenes`).
    pub scenes_dir: PathBuf,
    /// Folder of the case files whose scenes some studies start from (`verification`).
    pub cases_dir: PathBuf,
    /// Output folder (`reports/stress`).
    pub out_dir: PathBuf,
    /// The CI-sized studies.
    pub quick: bool,
    /// Only this study.
    pub study: Option<String>,
    /// Threads (0: all cores).
    pub threads: usize,
    /// Progress lines on stderr.
    pub progress: bool,
    /// Set when the user interrupts: finished studies are kept, the rest reported missing.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// What a study sees.
pub struct Ctx {
    quick: bool,
    scenes_dir: PathBuf,
    cases_dir: PathBuf,
    out_dir: PathBuf,
    progress: bool,
}

impl Ctx {
    /// A progress line (stderr), unless quiet.
    pub fn say(&self, line: &str) {
        if self.progress {
            eprintln!("{line}");
        }
    }

    /// A base scene from the scenes folder, as JSON to modify: on the preset `paper` unless it
    /// names one (the studies' variants add options to the paper's scheme, as the case files'
    /// do), and without its probes (a study reads its own).
    pub fn base_scene(&self, file: &str) -> Result<Value, Error> {
        let path = self.scenes_dir.join(file);
        let text = mpfv_verify::read_text(&path)?;
        let mut scene: Value = serde_json::from_str(&text).at(&path)?;
        if let Some(o) = scene.as_object_mut() {
            o.remove("probes");
            let scheme = o
                .entry("scheme")
                .or_insert_with(|| Value::Object(Default::default()));
            if let Some(s) = scheme.as_object_mut() {
                s.entry("preset").or_insert_with(|| Value::from("paper"));
            }
        }
        Ok(scene)
    }

    /// The built-in cantilever (`cantilever_2d.json`) on the scheme the studies were designed
    /// on: the paper's with the adjoint stress force at C = 0.3 (the scene itself names no
    /// option, so that `cargo xtask run` shows the default preset; the studies keep theirs).
    pub fn cantilever_scene(&self) -> Result<Value, Error> {
        let mut cant = self.base_scene("cantilever_2d.json")?;
        cant["scheme"] =
            serde_json::json!({ "preset": "paper", "stress_force": "adjoint", "cfl": 0.3 });
        Ok(cant)
    }

    /// The scene of a case file in the cases folder, as JSON to modify.
    pub fn case_scene(&self, file: &str) -> Result<Value, Error> {
        let path = self.cases_dir.join(file);
        let text = mpfv_verify::read_text(&path)?;
        let case: Value = serde_json::from_str(&text).at(&path)?;
        match case.get("scene") {
            Some(s) => Ok(s.clone()),
            None => Err(Error::Input(format!("{}: no `scene`", path.display()))),
        }
    }

    /// A study's output folder.
    pub fn dir(&self, study: &str) -> PathBuf {
        self.out_dir.join(study)
    }

    /// Quick (CI-sized) mode.
    pub fn quick(&self) -> bool {
        self.quick
    }

    /// Saves a scene a study ran, for `cargo xtask run`.
    pub fn keep_scene(&self, study: &str, name: &str, scene: &Value) -> Result<(), Error> {
        let path = self.dir(study).join("scenes").join(format!("{name}.json"));
        let text = serde_json::to_string_pretty(scene).at(&path)?;
        write_atomic(&path, text.as_bytes()).at(&path)
    }
}

/// A results table.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// An empty table with these columns.
    pub fn new(header: &[&str]) -> Self {
        Self {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row.
    pub fn push(&mut self, row: Vec<String>) {
        self.rows.push(row);
    }

    /// As a Markdown table.
    pub fn markdown(&self) -> String {
        let mut s = format!("| {} |\n", self.header.join(" | "));
        s += &format!("|{}\n", "---|".repeat(self.header.len()));
        for r in &self.rows {
            s += &format!("| {} |\n", r.join(" | "));
        }
        s
    }
}

/// One study's outcome.
#[derive(Clone, Debug, Serialize)]
pub struct StudyReport {
    /// Identifier (folder name, `--study` value).
    pub name: String,
    /// Heading.
    pub title: String,
    /// The pass criterion, stated.
    pub criterion: String,
    /// Whether every gated criterion was met.
    pub passed: bool,
    /// Targets the scheme does not meet, reported (FAIL, with the numbers and why) but not gated:
    /// `--gate` fails on `passed` only. Each is listed in the report and the README.
    pub open: Vec<String>,
    /// The results table.
    pub table: Table,
    /// Findings, one line each.
    pub notes: Vec<String>,
    /// Plot stems (`<stem>.svg` and `.png` in the study's folder).
    pub plots: Vec<String>,
    /// Everything measured, for re-analysis.
    pub data: Value,
}

/// Summary of a `stress` run.
#[derive(Clone, Debug, Serialize)]
pub struct StressSummary {
    /// Quick mode.
    pub quick: bool,
    /// Solver threads.
    pub threads: usize,
    /// Finished studies (name, passed, open targets not met, wall time in s).
    pub studies: Vec<(String, bool, usize, f64)>,
    /// Studies selected but not finished (interrupted or failed to run).
    pub missing: Vec<String>,
    /// Studies that could not run, with why.
    pub errors: Vec<(String, String)>,
}

type StudyFn = fn(&Ctx) -> Result<StudyReport, Error>;

/// Every study, in run order.
pub const STUDIES: &[(&str, StudyFn)] = &[
    ("cfl_sweep", cfl::run),
    ("long_runs", long::run),
    ("large_deformation", deformation::run),
    ("hard_parameters", hard::run),
];

/// Scene from JSON, errors as text.
/// The second-order options together, as scheme fields: Verlet, Van Leer MUSCL, the
/// linear-fit transfer, and the given Rusanov speed (the suite's `improved` variant uses
/// `advective_plus_sound`).
pub fn improved_options(rusanov: &str) -> Value {
    serde_json::json!({ "density": "compressible", "time_integrator": "verlet",
                        "reconstruction": "van_leer", "rusanov_speed": rusanov,
                        "transfer": { "fit": "linear" } })
}

/// The quadratic B-spline marker kernel with the adjoint force it needs (scheme overrides).
pub fn bspline_options() -> Value {
    serde_json::json!({ "stress_force": "adjoint", "marker_kernel": "quadratic_bspline" })
}

/// A scene from its JSON value, with the parser's message on failure.
pub fn scene_from(j: &Value) -> Result<Scene, Error> {
    Ok(Scene::from_json(&j.to_string())?)
}

fn material_of(j: &Value) -> Result<Elastic, Error> {
    let m = &j["bodies"][0]["material"];
    let num = |k: &str| {
        m[k].as_f64()
            .ok_or_else(|| Error::Input(format!("bodies[0].material.{k}: missing")))
    };
    let model = m["model"]
        .as_str()
        .and_then(Model::from_name)
        .unwrap_or(Model::NeoHookean);
    Ok(Elastic::from_e_nu(
        model,
        num("E")?,
        num("nu")?,
        num("rho0")?,
    ))
}

/// The linear P-wave speed of a scene's first body.
pub fn p_wave_speed(j: &Value) -> Result<f64, Error> {
    Ok(material_of(j)?.p_wave_speed())
}

/// The plane-strain cantilever of a cantilever scene: clamped at the first region's right edge,
/// free at the body's right end.
pub fn beam(j: &Value) -> Result<Cantilever, Error> {
    let b = &j["bodies"][0]["shape"]["box"];
    let get = |v: &Value, i: usize| {
        v[i].as_f64()
            .ok_or_else(|| Error::Input("the cantilever scene needs a box body".into()))
    };
    let clamp = j["regions"][0]["shape"]["box"]["max"][0]
        .as_f64()
        .unwrap_or(0.0);
    let m = &j["bodies"][0]["material"];
    Ok(Cantilever {
        length: get(&b["max"], 0)? - clamp,
        height: get(&b["max"], 1)? - get(&b["min"], 1)?,
        width: 1.0,
        youngs_modulus: m["E"].as_f64().unwrap_or(f64::NAN),
        poisson_ratio: m["nu"].as_f64().unwrap_or(f64::NAN),
        rho0: m["rho0"].as_f64().unwrap_or(f64::NAN),
        section: Section::PlaneStrain,
    })
}

/// The Euler–Bernoulli first period of a cantilever scene (s): sets run lengths.
pub fn beam_period(j: &Value) -> Result<f64, Error> {
    Ok(1.0 / beam(j)?.natural_frequency(1))
}

/// Runs the selected studies, writing each study's report as it finishes.
pub fn run_stress(opts: &StressOptions) -> Result<StressSummary, Error> {
    let selected: Vec<&(&str, StudyFn)> = STUDIES
        .iter()
        .filter(|(n, _)| opts.study.as_deref().is_none_or(|s| s == *n))
        .collect();
    if selected.is_empty() {
        let known: Vec<&str> = STUDIES.iter().map(|s| s.0).collect();
        return Err(Error::Input(format!(
            "--study {}: no such study; known: {}",
            opts.study.as_deref().unwrap_or(""),
            known.join(", ")
        )));
    }
    let pool = mpfv_verify::pool(opts.threads)?;
    let ctx = Ctx {
        quick: opts.quick,
        scenes_dir: opts.scenes_dir.clone(),
        cases_dir: opts.cases_dir.clone(),
        out_dir: opts.out_dir.clone(),
        progress: opts.progress,
    };
    let mut summary = StressSummary {
        quick: opts.quick,
        threads: pool.current_num_threads(),
        studies: Vec::new(),
        missing: selected.iter().map(|s| s.0.to_string()).collect(),
        errors: Vec::new(),
    };
    let mut reports = Vec::new();
    for (name, f) in selected {
        if opts
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            break;
        }
        ctx.say(&format!("stress: {name}"));
        let start = Instant::now();
        match pool.install(|| f(&ctx)) {
            Ok(r) => {
                let wall = start.elapsed().as_secs_f64();
                write_study(&ctx.dir(name), &r)?;
                summary
                    .studies
                    .push((name.to_string(), r.passed, r.open.len(), wall));
                summary.missing.retain(|m| m != name);
                reports.push(r);
            }
            Err(e) => summary.errors.push((name.to_string(), e.to_string())),
        }
        write_index(&opts.out_dir, &summary, &reports)?;
    }
    write_index(&opts.out_dir, &summary, &reports)?;
    Ok(summary)
}

fn study_md(r: &StudyReport) -> String {
    let mut s = format!(
        "## {} — {}\n\n**Criterion.** {}\n\n**Result: {}.**\n\n",
        r.name,
        r.title,
        r.criterion,
        if r.passed { "pass" } else { "FAIL" }
    );
    for o in &r.open {
        s += &format!("**Open target, not met (reported, not gated):** {o}\n\n");
    }
    s += &r.table.markdown();
    s += "\n";
    for n in &r.notes {
        s += &format!("- {n}\n");
    }
    for p in &r.plots {
        s += &format!("\n![{p}]({}/{p}.png)\n", r.name);
    }
    s
}

fn write_study(dir: &Path, r: &StudyReport) -> Result<(), Error> {
    let json = dir.join("result.json");
    write_atomic(&json, to_json(r).as_bytes()).at(&json)?;
    let md = dir.join("report.md");
    let text = study_md(r).replace(&format!("]({}/", r.name), "](");
    write_atomic(&md, text.as_bytes()).at(&md)
}

fn write_index(dir: &Path, s: &StressSummary, reports: &[StudyReport]) -> Result<(), Error> {
    let mut md = format!(
        "# Stress studies{}\n\nThreads: {}. Each study states its criterion; `cargo xtask stress --gate` fails when one is not met.\n\n",
        if s.quick { " (quick)" } else { "" },
        s.threads
    );
    md += "| study | result | open targets not met | wall time (s) |\n|---|---|---|---|\n";
    for (n, p, o, w) in &s.studies {
        md += &format!(
            "| {n} | {} | {o} | {w:.1} |\n",
            if *p { "pass" } else { "FAIL" }
        );
    }
    for (n, e) in &s.errors {
        md += &format!("| {n} | could not run: {e} | | |\n");
    }
    for m in &s.missing {
        if !s.errors.iter().any(|(n, _)| n == m) {
            md += &format!("| {m} | missing (not run or interrupted) | | |\n");
        }
    }
    md += "\n";
    for r in reports {
        md += &study_md(r);
        md += "\n";
    }
    let p = dir.join("index.md");
    write_atomic(&p, md.as_bytes()).at(&p)?;
    let p = dir.join("stress.json");
    write_atomic(&p, to_json(s).as_bytes()).at(&p)
}

/// Studies that failed their criterion or could not run, one line each.
pub fn failures(s: &StressSummary) -> Vec<String> {
    let mut out: Vec<String> = s
        .studies
        .iter()
        .filter(|x| !x.1)
        .map(|x| {
            format!(
                "{}: criterion not met (see reports/stress/{}/report.md)",
                x.0, x.0
            )
        })
        .collect();
    out.extend(
        s.errors
            .iter()
            .map(|(n, e)| format!("{n}: could not run: {e}")),
    );
    out
}
