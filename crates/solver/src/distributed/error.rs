//! Why a distributed run cannot be set up or run, or two runs' records cannot be compared.

use crate::error::SolverError;

/// A distributed run's failure outside the physics ([`SolverError`] is the physics').
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DistributedError {
    /// Zero ranks asked for.
    #[error("a distributed run needs at least one rank")]
    NoRanks,
    /// The mesh does not split into the ranks with parts as long as the halo.
    #[error(
        "the mesh ({cells:?} cells) is too small for {ranks} ranks: every part needs at least \
         {halo} cells (the halo depth) along a cut axis"
    )]
    MeshTooSmall {
        /// Cells per axis.
        cells: Vec<usize>,
        /// Ranks asked for.
        ranks: usize,
        /// The halo depth (cells).
        halo: usize,
    },
    /// Bytes that are not a state image (`state_image`).
    #[error("not a state image ({0})")]
    NotAnImage(&'static str),
    /// Two state images of different runs (their headers: sizes, step, time).
    #[error("different runs: '{0}' against '{1}'")]
    DifferentRuns(String, String),
    /// Two diagnostics histories of different lengths.
    #[error("{0} output rows against {1}")]
    RowCount(usize, usize),
    /// Two diagnostics histories whose rows are at different steps or marker counts.
    #[error("output at step {0} with {1} markers against step {2} with {3}")]
    Rows(u64, usize, u64, usize),
    /// A rank's run stopped (the lowest rank's error: every rank stops at the same step).
    #[error("rank {rank}: {source}")]
    Run {
        /// The rank.
        rank: usize,
        /// Its error.
        source: SolverError,
    },
    /// A rank could not start (its thread pool) or its thread panicked.
    #[error("rank {rank}: {what}")]
    Rank {
        /// The rank.
        rank: usize,
        /// What went wrong.
        what: String,
    },
    /// No rank handed back rank 0's state image.
    #[error("no rank assembled the state image")]
    NoImage,
}
