//! The suite's progress bar: one bar over every selected case, its position the work done
//! weighted by each case's estimated work (so that its rate, and its ETA, are the measured cost
//! of the work already run), its prefix the cases and levels finished.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::case::{Case, Suite};
use crate::error::Error;
use crate::schedule;
use crate::study::CaseResult;

/// The bar and what it counts, shared by the suite's workers.
pub(crate) struct SuiteProgress {
    bar: indicatif::ProgressBar,
    /// Each case's fraction done.
    fractions: Mutex<Vec<f64>>,
    /// Each case's estimated work, and their sum.
    work: Vec<f64>,
    total_work: f64,
    /// Cases finished.
    done: AtomicUsize,
    /// Levels (one variant on one refinement) finished per case, and in the whole selection.
    levels_done: Mutex<Vec<usize>>,
    total_levels: usize,
}

impl SuiteProgress {
    /// A bar over `cases` run in `suite`, hidden unless `shown`.
    pub(crate) fn new(cases: &[&Case], suite: Suite, shown: bool) -> Result<Self, Error> {
        let work: Vec<f64> = cases
            .iter()
            .map(|c| schedule::estimated_work(c, suite).max(1e-9))
            .collect();
        let total_levels = cases
            .iter()
            .map(|c| {
                c.variants.iter().filter(|v| v.in_suite(suite)).count()
                    * c.study.levels(suite).len()
            })
            .sum();
        let progress = Self {
            bar: progress_bar(shown)?,
            fractions: Mutex::new(vec![0.0; cases.len()]),
            total_work: work.iter().sum(),
            work,
            done: AtomicUsize::new(0),
            levels_done: Mutex::new(vec![0; cases.len()]),
            total_levels,
        };
        progress.set_prefix(0);
        Ok(progress)
    }

    /// Case `i` (named `name`) is `fraction` done, now at `label`.
    pub(crate) fn case_at(&self, i: usize, name: &str, label: &str, fraction: f64) {
        let sum: f64 = {
            let mut f = self.fractions.lock().unwrap_or_else(|p| p.into_inner());
            f[i] = fraction.clamp(0.0, 1.0);
            f.iter().zip(&self.work).map(|(f, w)| f * w).sum()
        };
        self.bar.set_message(format!("{name}: {label}"));
        self.bar
            .set_position((1000.0 * sum / self.total_work) as u64);
    }

    /// Case `i` has the levels of `partial` finished.
    pub(crate) fn case_levels(&self, i: usize, partial: &CaseResult) {
        {
            let mut l = self.levels_done.lock().unwrap_or_else(|p| p.into_inner());
            l[i] = partial.variants.iter().map(|v| v.levels.len()).sum();
        }
        self.set_prefix(self.done.load(Ordering::Relaxed));
    }

    /// One more case finished.
    pub(crate) fn case_done(&self) {
        self.set_prefix(self.done.fetch_add(1, Ordering::Relaxed) + 1);
    }

    /// The bar cleared from the terminal.
    pub(crate) fn finish(&self) {
        self.bar.finish_and_clear();
    }

    fn set_prefix(&self, cases_done: usize) {
        let levels: usize = self
            .levels_done
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .iter()
            .sum();
        let n = self.work.len();
        self.bar.set_prefix(format!(
            "{cases_done}/{n}, level {levels}/{}",
            self.total_levels
        ));
    }
}

/// The bar (hidden unless `shown`) with the suite's template.
fn progress_bar(shown: bool) -> Result<indicatif::ProgressBar, Error> {
    let bar = if shown {
        indicatif::ProgressBar::new(1000)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {percent:>3}% ETA {eta} case {prefix} {msg}",
        )
        .map_err(|e| Error::Plot {
            figure: "the progress bar".into(),
            message: e.to_string(),
        })?
        .progress_chars("=> "),
    );
    Ok(bar)
}
