//! Reports (docs/design.md §5): `summary.json`, `index.md`, `index.html`, and per case
//! `results.json` and plots. Every file is written atomically (write, then rename).

use std::path::Path;

use serde::Serialize;

use crate::analysis::Verdict;
use crate::error::{At, Drawn};
use crate::files::{to_json, write_atomic};
use crate::study::CaseResult;
use crate::Error;

/// Where and how the suite ran.
#[derive(Clone, Debug, Serialize)]
pub struct Provenance {
    /// `git rev-parse HEAD`, if available.
    pub commit: Option<String>,
    /// Cores the machine reports.
    pub cores: usize,
    /// Threads the solver used, per case.
    pub threads: usize,
    /// Cases run side by side.
    pub jobs: usize,
    /// The work tree had uncommitted changes (`None`: not a git checkout).
    pub dirty: Option<bool>,
    /// The command line.
    pub command: String,
    /// The suite (`--quick`, default, `--full`).
    pub suite: crate::case::Suite,
    /// UNIX time of the start (s).
    pub started: u64,
}

/// The whole suite.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Provenance.
    pub provenance: Provenance,
    /// Cases, in suite order.
    pub cases: Vec<CaseResult>,
    /// Cases that were requested but have not finished (interrupted runs).
    pub missing: Vec<String>,
    /// The user interrupted the run (Ctrl-C).
    pub interrupted: bool,
    /// Which scene choices the suite's gated variants run with.
    pub coverage: crate::coverage::Matrix,
    /// The example scenes and refused inputs (whole-suite runs; absent for `--case`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scene_checks: Option<crate::scene_checks::SceneChecks>,
}

/// Writes one case's results and plots into `dir/<case>/`.
pub fn write_case(dir: &Path, c: &CaseResult) -> Result<(), Error> {
    write_results(dir, c)?;
    let d = dir.join(&c.name);
    write_named(&d.join("errors.tex"), latex::case_errors_tex(c).as_bytes())?;
    crate::plot::case_plots(&d, c).figure(format!("plots in {}", d.display()))
}

/// [`write_atomic`] with the file named in its error.
fn write_named(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    write_atomic(path, bytes).at(path)
}

/// Writes one case's `results.json` and the last good state of every diverged level into
/// `dir/<case>/` (each atomically), without the plots: after every level.
pub fn write_results(dir: &Path, c: &CaseResult) -> Result<(), Error> {
    let d = dir.join(&c.name);
    write_named(&d.join("results.json"), to_json(c).as_bytes())?;
    for (file, state) in &c.last_good {
        write_named(&d.join(file), to_json(state).as_bytes())?;
    }
    Ok(())
}

/// Writes the summary files into `dir`.
pub fn write_summary(dir: &Path, s: &Summary) -> Result<(), Error> {
    write_named(&dir.join("summary.json"), to_json(s).as_bytes())?;
    write_named(&dir.join("index.md"), index_md(s).as_bytes())?;
    write_named(&dir.join("orders.tex"), latex::orders_tex(s).as_bytes())?;
    write_named(&dir.join("index.html"), index_html(s).as_bytes())
}

fn verdict_word(v: Verdict) -> &'static str {
    v.word()
}

fn fmt(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else {
        "–".into()
    }
}

mod gates;
mod html;
mod latex;
mod markdown;
mod text;

pub use gates::{gate_failures, known_failures};
pub use html::index_html;
pub use latex::{case_errors_tex, orders_tex};
pub use markdown::{comparison_md, index_md, table_rows};
pub use text::{
    compare_finest_errors, finest_errors, index_table_text, order_to_tenth, snapshot_table,
    REGRESSION_TOLERANCE,
};

/// What the reports say of the files beside each chart.
pub const FIGURE_DATA: &str = "Beside every chart `<name>.png`/`.svg` of this folder: `<name>.csv`, the points it draws (header: axes with units, series, commit and command), and `<name>.tex`, a pgfplots picture that draws the same chart from that CSV.";
