//! The harness's errors: one enum, each variant saying what kind of thing went wrong and
//! carrying what names it (the file, the parameter, the run), so a caller can tell a missing
//! file from a bad parameter from a run that diverged without reading the message.
//!
//! A plain `String` stays where a message is folded into a larger error rather than returned
//! as one: a [`CaseError`]'s message, the answer of the [`mpfv_solver::Resolver`] the solver
//! defines, the reason the 1D Lagrangian reference cannot take a scene (a [`RunError`] of kind
//! `scene`), and the private path helpers of the refused-input checks.

use std::fmt::Display;
use std::path::{Path, PathBuf};

use mpfv_solver::{SceneError, SolverError};
use serde::Serialize;

/// An error of the harness. The messages name what is wrong and, for input, what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file or folder that could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// A file that is not the JSON expected.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// Where the JSON stops being what was expected.
        #[source]
        source: serde_json::Error,
    },
    /// A scene that does not validate: the path in the scene and what is allowed there.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A case file that does not validate.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// A run that stopped: what, where and when.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The solver's own error (a step that failed), as it said it.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// A run of a scene file that stopped; what it had written stays on disk.
    #[error(
        "the run stopped: {} (diagnostics up to then are in {}{})",
        error.message,
        out.display(),
        last_good.as_ref().map(|f| format!(", the last good state in {}", f.display())).unwrap_or_default()
    )]
    Stopped {
        /// Why it stopped.
        error: RunError,
        /// The results file with the diagnostics up to the stop.
        out: PathBuf,
        /// The last good state, when one was kept.
        last_good: Option<PathBuf>,
    },
    /// An argument, option or parameter outside what is allowed (the message says both).
    #[error("{0}")]
    Input(String),
    /// A named field (an exact solution, a body force, an initial field) that does not resolve.
    #[error("{0}")]
    Field(#[from] mpfv_solver::scene::FieldError),
    /// A check that did not pass: two runs that differ, a README table out of date.
    #[error("{0}")]
    Mismatch(String),
    /// A figure that could not be drawn.
    #[error("{figure}: {message}")]
    Plot {
        /// Which figure.
        figure: String,
        /// What the plotting library said.
        message: String,
    },
    /// A reference solution (the finite-element beam) that could not be computed.
    #[error("{0}")]
    Reference(String),
    /// A distributed run (ranks as threads) that failed, or whose state image could not be
    /// read.
    #[error("{0}")]
    Distributed(String),
    /// The solver's own distributed failure (set-up, a rank's run, comparing two runs).
    #[error(transparent)]
    DistributedRun(#[from] mpfv_solver::distributed::DistributedError),
    /// An outside program (`mpirun`) that could not start or failed.
    #[error("{0}")]
    Process(String),
    /// An error with what was being done when it happened.
    #[error("{context}: {source}")]
    Context {
        /// What was being done.
        context: String,
        /// What went wrong.
        #[source]
        source: Box<Error>,
    },
}

impl Error {
    /// The error with what was being done in front of it (`{context}: {self}`).
    pub fn context(self, context: impl Display) -> Self {
        Error::Context {
            context: context.to_string(),
            source: Box::new(self),
        }
    }
}

/// A case file that failed to parse or validate.
#[derive(Clone, Debug, thiserror::Error)]
#[error("{file}: {path}: {message}")]
pub struct CaseError {
    /// File.
    pub file: String,
    /// JSON path.
    pub path: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

/// What stopped a run (written into reports as its snake_case name).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunErrorKind {
    /// The scene did not build.
    Scene,
    /// A NaN or infinity in a cell or on a marker.
    NonFinite,
    /// det F ≤ 0 on a marker or an element.
    NonPositiveJacobian,
    /// The material's acoustic tensor lost positive definiteness.
    LossOfHyperbolicity,
    /// A marker left the domain.
    MarkerLeftDomain,
    /// The stable time step collapsed (or the step budget ran out).
    TimeStepCollapsed,
    /// The largest speed grew without bound.
    SpeedRunaway,
    /// A watched invariant (mass, energy, J) passed its stop tolerance.
    InvariantBroken,
    /// A distributed run failed.
    Distributed,
}

impl RunErrorKind {
    /// The name written into reports.
    pub fn name(self) -> &'static str {
        match self {
            RunErrorKind::Scene => "scene",
            RunErrorKind::NonFinite => "non_finite",
            RunErrorKind::NonPositiveJacobian => "non_positive_jacobian",
            RunErrorKind::LossOfHyperbolicity => "loss_of_hyperbolicity",
            RunErrorKind::MarkerLeftDomain => "marker_left_domain",
            RunErrorKind::TimeStepCollapsed => "time_step_collapsed",
            RunErrorKind::SpeedRunaway => "speed_runaway",
            RunErrorKind::InvariantBroken => "invariant_broken",
            RunErrorKind::Distributed => "distributed",
        }
    }
}

impl std::fmt::Display for RunErrorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A failed run: its kind and the full message (what, where, when).
#[derive(Clone, Debug, Serialize, thiserror::Error)]
#[error("{kind}: {message}")]
pub struct RunError {
    /// What stopped it.
    pub kind: RunErrorKind,
    /// Full message.
    pub message: String,
}

impl RunError {
    /// A scene the solver cannot run, with why.
    pub fn scene(message: impl Into<String>) -> Self {
        RunError {
            kind: RunErrorKind::Scene,
            message: message.into(),
        }
    }
}

impl From<mpfv_solver::scene::FieldError> for RunError {
    /// A named field the scene cannot have: the scene does not build.
    fn from(e: mpfv_solver::scene::FieldError) -> Self {
        RunError::scene(e.to_string())
    }
}

impl From<SolverError> for RunError {
    fn from(e: SolverError) -> Self {
        let kind = match &e {
            SolverError::NonFiniteCell { .. } | SolverError::NonFiniteMarker { .. } => {
                RunErrorKind::NonFinite
            }
            SolverError::NonPositiveJacobian { .. } => RunErrorKind::NonPositiveJacobian,
            SolverError::LossOfHyperbolicity { .. } => RunErrorKind::LossOfHyperbolicity,
            SolverError::MarkerLeftDomain { .. } => RunErrorKind::MarkerLeftDomain,
            SolverError::TimeStepCollapsed { .. } => RunErrorKind::TimeStepCollapsed,
            SolverError::SpeedRunaway { .. } => RunErrorKind::SpeedRunaway,
            SolverError::InvariantBroken { .. } => RunErrorKind::InvariantBroken,
            SolverError::Distributed { .. } => RunErrorKind::Distributed,
            // A phase asked of a simulation whose step does not run it: what was asked does not
            // fit the scene (runs never ask; the benchmarks do).
            SolverError::PhaseNotInStep { .. } => RunErrorKind::Scene,
        };
        RunError {
            kind,
            message: e.to_string(),
        }
    }
}

/// Names the file (or the source of a scene) on a failed read, write or parse.
pub trait At<T> {
    /// The error, tagged with `path`.
    fn at(self, path: impl AsRef<Path>) -> Result<T, Error>;
}

impl<T> At<T> for std::io::Result<T> {
    fn at(self, path: impl AsRef<Path>) -> Result<T, Error> {
        self.map_err(|source| Error::Io {
            path: path.as_ref().to_path_buf(),
            source,
        })
    }
}

impl<T> At<T> for serde_json::Result<T> {
    fn at(self, path: impl AsRef<Path>) -> Result<T, Error> {
        self.map_err(|source| Error::Json {
            path: path.as_ref().to_path_buf(),
            source,
        })
    }
}

impl<T> At<T> for Result<T, SceneError> {
    fn at(self, path: impl AsRef<Path>) -> Result<T, Error> {
        self.map_err(|e| Error::Scene(e).context(path.as_ref().display()))
    }
}

/// Names the figure on a failed plot.
pub trait Drawn<T> {
    /// The plotting error as [`Error::Plot`] for `figure`.
    fn figure(self, figure: impl Display) -> Result<T, Error>;
}

impl<T> Drawn<T> for Result<T, Box<dyn std::error::Error>> {
    fn figure(self, figure: impl Display) -> Result<T, Error> {
        self.map_err(|e| Error::Plot {
            figure: figure.to_string(),
            message: e.to_string(),
        })
    }
}

/// Puts what was being done in front of an error.
pub trait Context<T> {
    /// The error as `{context}: {error}`.
    fn context(self, context: impl Display) -> Result<T, Error>;
}

impl<T, E: Into<Error>> Context<T> for Result<T, E> {
    fn context(self, context: impl Display) -> Result<T, Error> {
        self.map_err(|e| e.into().context(context))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_file_and_keep_the_cause() {
        let e = std::fs::read("/nonexistent/mpfv/case.json").at("/nonexistent/mpfv/case.json");
        let e = e.unwrap_err();
        assert!(matches!(e, Error::Io { .. }));
        assert!(e.to_string().starts_with("/nonexistent/mpfv/case.json: "));
        assert!(std::error::Error::source(&e).is_some());

        let j: Result<serde_json::Value, _> = serde_json::from_str("{").at("x.json");
        assert!(matches!(j, Err(Error::Json { .. })));

        // The kind's report name is the solver's own.
        let e = SolverError::Distributed {
            rank: 1,
            message: "stopped".into(),
        };
        let name = e.kind();
        assert_eq!(RunError::from(e).kind.name(), name);

        // A stopped run says the solver's message once, without the kind in front of it.
        let stopped = Error::Stopped {
            error: RunError {
                kind: RunErrorKind::SpeedRunaway,
                message: "step 3: speed runaway".into(),
            },
            out: "out.json".into(),
            last_good: Some("out.diverged.json".into()),
        };
        assert_eq!(
            stopped.to_string(),
            "the run stopped: step 3: speed runaway (diagnostics up to then are in out.json, \
             the last good state in out.diverged.json)"
        );

        let c = Err::<(), _>(Error::Input("--threads 0: not in [1, 1024]".into()))
            .context("running the suite")
            .unwrap_err();
        assert_eq!(
            c.to_string(),
            "running the suite: --threads 0: not in [1, 1024]"
        );
    }
}
