//! Line coverage of a crate by a run, read from the JSON that `llvm-cov export` writes
//! (`cargo llvm-cov … --json`, driven by `scripts/coverage`): the lines executed per source
//! file of the crate, their total against a target, and every function no instantiation of
//! which ran.
//!
//! A generic function (the solver is const-generic over the dimension) has one record per
//! instantiation; it counts as run when any of them ran, so a 2D-only path is not listed as
//! uncovered because its 1D instantiation was never called. Line counts are llvm-cov's own
//! per-file summaries (which already merge the instantiations).

use crate::error::At;
use crate::Error;
use std::collections::BTreeMap;

use serde_json::Value;

/// Coverage of one source file.
#[derive(Clone, Debug, PartialEq)]
pub struct FileLines {
    /// Path relative to the crate folder given to [`summarize`].
    pub path: String,
    /// Lines with code.
    pub lines: u64,
    /// Lines executed at least once.
    pub covered: u64,
}

/// A function none of whose instantiations ran.
#[derive(Clone, Debug, PartialEq)]
pub struct Unrun {
    /// Path relative to the crate folder.
    pub path: String,
    /// First line of the function.
    pub line: u64,
    /// Demangled name (llvm-cov's, with the hash suffix dropped).
    pub name: String,
}

/// Line coverage of one crate.
#[derive(Clone, Debug, PartialEq)]
pub struct LineCoverage {
    /// Per file, sorted by path.
    pub files: Vec<FileLines>,
    /// Functions that never ran, by path and line.
    pub unrun: Vec<Unrun>,
}

impl LineCoverage {
    /// Lines with code, over every file.
    pub fn lines(&self) -> u64 {
        self.files.iter().map(|f| f.lines).sum()
    }

    /// Lines executed, over every file.
    pub fn covered(&self) -> u64 {
        self.files.iter().map(|f| f.covered).sum()
    }

    /// Executed fraction of the lines (NaN for a crate with no lines).
    pub fn fraction(&self) -> f64 {
        self.covered() as f64 / self.lines() as f64
    }
}

/// Why an export could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CoverageError {
    /// Not JSON.
    #[error("not an llvm-cov export (JSON): {0}")]
    Json(#[from] serde_json::Error),
    /// JSON, but not shaped like an export.
    #[error("not an llvm-cov export: {0}")]
    Shape(String),
    /// No file of the crate in the export.
    #[error(
        "no source file under '{0}' in the export: was the crate built with coverage and run?"
    )]
    NoFiles(String),
}

fn shape(what: &str) -> CoverageError {
    CoverageError::Shape(what.into())
}

/// The coverage of the files whose path contains `crate_dir` (for example `crates/solver/src/`),
/// from the text of an `llvm-cov export` JSON.
pub fn summarize(export: &str, crate_dir: &str) -> Result<LineCoverage, CoverageError> {
    let v: Value = serde_json::from_str(export)?;
    let data = v
        .get("data")
        .and_then(Value::as_array)
        .and_then(|d| d.first())
        .ok_or_else(|| shape("no 'data' array"))?;
    let relative = |f: &str| -> Option<String> {
        f.find(crate_dir)
            .map(|i| f[i + crate_dir.len()..].to_string())
    };
    let mut files = Vec::new();
    for f in data
        .get("files")
        .and_then(Value::as_array)
        .ok_or_else(|| shape("no 'files' array"))?
    {
        let name = f
            .get("filename")
            .and_then(Value::as_str)
            .ok_or_else(|| shape("a file without 'filename'"))?;
        let Some(path) = relative(name) else { continue };
        let lines = &f["summary"]["lines"];
        let (Some(count), Some(covered)) = (lines["count"].as_u64(), lines["covered"].as_u64())
        else {
            return Err(shape(&format!("{name}: no summary.lines.count/covered")));
        };
        files.push(FileLines {
            path,
            lines: count,
            covered,
        });
    }
    if files.is_empty() {
        return Err(CoverageError::NoFiles(crate_dir.into()));
    }
    files.sort_by(|a, b| a.path.cmp(&b.path));
    // (path, line) → (largest count over the instantiations, a name).
    let mut functions: BTreeMap<(String, u64), (u64, String)> = BTreeMap::new();
    for f in data
        .get("functions")
        .and_then(Value::as_array)
        .ok_or_else(|| shape("no 'functions' array"))?
    {
        let count = f["count"].as_u64().unwrap_or(0);
        let Some(first) = f["regions"].as_array().and_then(|r| r.first()) else {
            continue;
        };
        let (Some(line), Some(file_id)) = (first[0].as_u64(), first[5].as_u64()) else {
            continue;
        };
        let Some(path) = f["filenames"]
            .get(file_id as usize)
            .and_then(Value::as_str)
            .and_then(relative)
        else {
            continue;
        };
        let name = tidy_name(f["name"].as_str().unwrap_or("?"));
        let e = functions.entry((path, line)).or_insert((0, name));
        e.0 = e.0.max(count);
    }
    let unrun: Vec<Unrun> = functions
        .into_iter()
        .filter(|(_, (count, _))| *count == 0)
        .map(|((path, line), (_, name))| Unrun { path, line, name })
        .collect();
    // A closure inside a function that never ran says nothing more: list the function only.
    let parents: std::collections::BTreeSet<&str> = unrun.iter().map(|u| u.name.as_str()).collect();
    let unrun = unrun
        .iter()
        .filter(|u| {
            u.name
                .rfind("::{closure")
                .is_none_or(|i| !parents.contains(&u.name[..i]))
        })
        .cloned()
        .collect();
    Ok(LineCoverage { files, unrun })
}

/// A function name as a reader wants it: demangled (the export keeps the symbol's mangled
/// name), without the trailing `::h<hash>` of a legacy name and without the generic arguments of
/// an instantiation.
fn tidy_name(name: &str) -> String {
    let demangled = format!("{:#}", rustc_demangle::demangle(name));
    let mut s = demangled.as_str();
    if let Some(i) = s.rfind("::h") {
        if s[i + 3..].chars().all(|c| c.is_ascii_hexdigit()) && s.len() - i == 19 {
            s = &s[..i];
        }
    }
    // Drop `<…>` groups that follow `::` (turbofish of an instantiation), keep `<T as Trait>`.
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        if c == ':' && chars.peek() == Some(&':') {
            chars.next();
            if chars.peek() == Some(&'<') {
                let mut d = 0usize;
                for c2 in chars.by_ref() {
                    match c2 {
                        '<' => d += 1,
                        '>' => {
                            d -= 1;
                            if d == 0 {
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                continue;
            }
            out.push_str("::");
            continue;
        }
        out.push(c);
    }
    out
}

/// The Markdown summary: the total against `target` (a fraction), the per-file table, and the
/// functions that never ran.
pub fn markdown(c: &LineCoverage, crate_name: &str, run: &str, target: f64) -> String {
    let mut s = format!(
        "# Line coverage of {crate_name} by {run}\n\n\
         Generated by `scripts/coverage` (cargo llvm-cov; tests excluded: only what the run executes \
         is counted; a generic function counts as run when any instantiation ran).\n\n**{:.1}%** of {crate_name}'s lines ({} of {}) ran; the target is {:.0}%: **{}**.\n\n",
        100.0 * c.fraction(),
        c.covered(),
        c.lines(),
        100.0 * target,
        if c.fraction() >= target { "met" } else { "not met" }
    );
    s.push_str("| file | lines | ran | % |\n| --- | ---: | ---: | ---: |\n");
    for f in &c.files {
        s.push_str(&format!(
            "| {} | {} | {} | {:.1} |\n",
            f.path,
            f.lines,
            f.covered,
            100.0 * f.covered as f64 / f.lines.max(1) as f64
        ));
    }
    s.push_str(&format!(
        "\n## Functions that never ran ({})\n\n",
        c.unrun.len()
    ));
    if c.unrun.is_empty() {
        s.push_str("None.\n");
    }
    for u in &c.unrun {
        s.push_str(&format!("- `{}:{}` {}\n", u.path, u.line, u.name));
    }
    s
}

/// The first file of `crate_dir` an llvm-cov export counts that is not on disk (absolute paths,
/// as llvm-cov writes them).
fn missing_sources(export: &str, crate_dir: &str) -> Option<String> {
    let v: Value = serde_json::from_str(export).ok()?;
    v["data"][0]["files"]
        .as_array()?
        .iter()
        .filter_map(|f| f["filename"].as_str())
        .filter(|name| name.contains(crate_dir) && std::path::Path::new(name).is_absolute())
        .find(|name| !std::path::Path::new(name).exists())
        .map(str::to_string)
}

/// Reads the export at `export`, writes the Markdown summary of mpfv-solver's coverage by the
/// quick gate to `out` (atomically), and returns the coverage with the summary.
pub fn summarize_solver_file(
    export: &std::path::Path,
    out: &std::path::Path,
    target: f64,
    commit: Option<&str>,
) -> Result<(LineCoverage, String), Error> {
    let text = std::fs::read_to_string(export).at(export)?;
    let c = summarize(&text, "crates/solver/src/")
        .map_err(|e| Error::Input(format!("{}: {e}", export.display())))?;
    if let Some(stale) = missing_sources(&text, "crates/solver/src/") {
        return Err(Error::Input(format!(
            "{}: the export counts {stale}, which does not exist: objects instrumented from older \
             sources are still in the coverage build (run `cargo llvm-cov clean --workspace`)",
            export.display()
        )));
    }
    let run = match commit {
        Some(c) => format!("the quick gate (`cargo xtask verify --quick --gate`) at commit {c}"),
        None => "the quick gate (`cargo xtask verify --quick --gate`)".to_string(),
    };
    let md = markdown(&c, "mpfv-solver", &run, target);
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).at(dir)?;
    }
    crate::files::write_atomic(out, md.as_bytes()).at(out)?;
    Ok((c, md))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small export in llvm-cov's shape: two solver files and one elsewhere; a generic
    /// function with one run and one unrun instantiation counts as run.
    #[test]
    fn reads_an_export() {
        let export = r#"{"data":[{"files":[
            {"filename":"/w/crates/solver/src/a.rs","summary":{"lines":{"count":10,"covered":9}}},
            {"filename":"/w/crates/solver/src/b/c.rs","summary":{"lines":{"count":4,"covered":0}}},
            {"filename":"/w/crates/verify/src/x.rs","summary":{"lines":{"count":100,"covered":1}}}],
          "functions":[
            {"name":"mpfv_solver::a::step::<1>","count":0,"filenames":["/w/crates/solver/src/a.rs"],"regions":[[5,1,9,2,0,0,0,0]]},
            {"name":"mpfv_solver::a::step::<2>","count":7,"filenames":["/w/crates/solver/src/a.rs"],"regions":[[5,1,9,2,7,0,0,0]]},
            {"name":"mpfv_solver::b::c::never::h0123456789abcdef","count":0,"filenames":["/w/crates/solver/src/b/c.rs"],"regions":[[2,1,3,2,0,0,0,0]]},
            {"name":"mpfv_verify::x::f","count":0,"filenames":["/w/crates/verify/src/x.rs"],"regions":[[1,1,1,2,0,0,0,0]]}]}]}"#;
        let c = summarize(export, "crates/solver/src/").unwrap();
        assert_eq!(c.lines(), 14);
        assert_eq!(c.covered(), 9);
        assert_eq!(c.files[1].path, "b/c.rs");
        assert_eq!(
            c.unrun,
            vec![Unrun {
                path: "b/c.rs".into(),
                line: 2,
                name: "mpfv_solver::b::c::never".into()
            }]
        );
        let md = markdown(&c, "mpfv-solver", "the quick gate", 0.9);
        assert!(md.contains("**64.3%**"), "{md}");
        assert!(md.contains("not met"));
        assert!(md.contains("`b/c.rs:2` mpfv_solver::b::c::never"));
    }

    #[test]
    fn refuses_what_is_not_an_export() {
        assert!(matches!(
            summarize("[1, 2]", "crates/solver/src/"),
            Err(CoverageError::Shape(_))
        ));
        assert!(matches!(summarize("{", "x"), Err(CoverageError::Json(_))));
        let none = r#"{"data":[{"files":[],"functions":[]}]}"#;
        assert!(matches!(
            summarize(none, "crates/solver/src/"),
            Err(CoverageError::NoFiles(_))
        ));
    }

    #[test]
    fn names_without_hash_or_instantiation() {
        assert_eq!(tidy_name("a::b::h0123456789abcdef"), "a::b");
        // A v0 symbol as the export writes it.
        assert_eq!(
            tidy_name("_RNCNvCs6xbJ2iUJHuK_5xtask14interrupt_flag0B3_"),
            "xtask::interrupt_flag::{closure#0}"
        );
        assert_eq!(tidy_name("a::step::<2>"), "a::step");
        assert_eq!(tidy_name("<a::S<2> as a::T>::f"), "<a::S<2> as a::T>::f");
    }

    /// A file the export counts but the tree no longer has (an object instrumented from older
    /// sources) is named; files that exist, and relative names, are not.
    #[test]
    fn a_stale_source_file_is_named() {
        let here = concat!(env!("CARGO_MANIFEST_DIR"), "/src/coverage/lines.rs");
        let gone = concat!(env!("CARGO_MANIFEST_DIR"), "/src/no_such_file_any_more.rs");
        let export = |names: &[&str]| {
            let files: Vec<Value> = names
                .iter()
                .map(|n| serde_json::json!({ "filename": n }))
                .collect();
            serde_json::json!({ "data": [{ "files": files }] }).to_string()
        };
        assert_eq!(
            missing_sources(
                &export(&[here, "crates/verify/src/x.rs"]),
                "crates/verify/src/"
            ),
            None
        );
        assert_eq!(
            missing_sources(&export(&[here, gone]), "crates/verify/src/").as_deref(),
            Some(gone)
        );
        assert_eq!(
            missing_sources(&export(&[gone]), "crates/solver/src/"),
            None
        );
    }
}
