//! Distributed runs: the mesh split into blocks, one per rank, each run by an ordinary
//! [`Simulation`] on its block and a halo, the halo refreshed from its owners after each phase
//! of a step.
//!
//! # The decomposition
//!
//! The ranks form a Cartesian grid ([`Decomposition`]): each axis is cut into `dims[a]` nearly
//! equal slabs, so rank `r` owns a box of cells. Its simulation runs on that box widened by
//! `halo` cells towards every neighbour, with the whole mesh's origin, cell size
//! and global cell indices ([`Mesh::part`]), so that every coordinate, every seeded marker and
//! every stencil in the owned cells is computed from the same numbers as on the whole mesh.
//!
//! # Refreshing the halo
//!
//! Inside a step the halo is computed like any other cell, but its outer cells miss what lies
//! beyond the block (the cut faces act as outflow faces, and markers leaving through them are
//! dropped uncounted). The error this makes travels at most one stencil reach per phase.
//!
//! The step hands its state to the driver after each phase whose stencil reaches into the halo
//! (`Phase::halo` in the step's schedule, `simulation/schedule.rs`: a transfer, the band's
//! classification, an update or kick, the boundaries, the gradient, the markers' move), and the
//! owners' values of the fields that phase wrote (`Simulation::pack_halo`) overwrite the halo; the ghosts of walls and uncut
//! periodic faces are filled again from the refreshed cells. The halo need only be as deep as the
//! deepest single phase ([`halo_depth`]: 3 cells with the default transfer, 4 with the B-spline
//! kernel read at a path's midpoint). A step that fails
//! part-way still refreshes its schedule's later halos, so that every rank takes part in every
//! refresh.
//!
//! After the markers move (and with the whole cell state, `Simulation::pack_cell`, at the start):
//!
//! 1. every rank drops the markers outside its owned cells;
//! 2. axis by axis (so that edges and corners come along in the later axes), each rank sends
//!    the markers in the `halo` layers of cells next to each neighbour as their independent
//!    state ([`marker_values`]; the receiver computes the rest from F as the marker update
//!    does), ghost markers in the receiver's halo, and takes the neighbour's into its halo;
//!    markers that moved into a neighbour's owned cells migrate this way too, since they are in
//!    its halo here;
//! 3. the next transfer sorts the markers by cell again.
//!
//! Across a periodic face that is cut, the markers are sent shifted by the period.
//! At the start, a part whose halo crosses a cut periodic face has no markers there (it lies
//! outside the domain, where none is seeded): it initialises its mesh again after the first
//! exchange has brought them.
//! Fields given as functions of position (a body force, an initial velocity) are evaluated at the
//! centre of the cell a halo cell beyond a periodic face images, not where it lies
//! ([`Mesh::centre_wrapped`]): the field need not be periodic beyond the domain.
//!
//! # Identical results
//!
//! Within a cell the markers keep the order they have on the whole mesh (the list is the whole
//! list restricted to the block, sorted by the same stable sort), the time step is the largest
//! signal speed over the owned cells and markers of all ranks (a maximum, exact), and the
//! owned cells' arithmetic is the whole mesh's, so the state of every cell and marker is the same
//! bit for bit as the single-process run — except where a periodic axis is cut. There the halo
//! holds the cells and markers of the other end of the domain one period away (markers shifted by
//! the period, so `x − L` where the single process keeps `x` and wraps after the move), and the
//! markers that cross the periodic face reach their new owner in another order within their cell:
//! the results differ by rounding, amplified as any rounding is (9.0e-13 relative in
//! `verification/scenes/distributed/periodic_ball_2d.json`, exactly what a one-ulp change of the
//! ball's initial velocity makes on one process); `scripts/mpi-check` allows 1e-10.
//! [`Decomposition::new`] cuts non-periodic axes first. The diagnostics are sums over the owned
//! cells of each rank added in rank order: the same to rounding (1e-12 relative), not bitwise,
//! since the whole-mesh sums add in fixed chunks of the global order.
//!
//! Parts compute every cell (the active-cell skip of [`crate::active`] is per process and would
//! differ in the halo; skipping changes no result, `tests/skip.rs`).
//!
//! The transport is a [`Comm`]: MPI (`MpiComm`, cargo feature `mpi`) or threads in one process
//! ([`ThreadComm`], for the tests).

mod comm;
mod decomposition;
mod error;
mod image;
mod part;
mod wire;

pub use comm::{all_max, run_on_threads, Comm, ThreadComm, ThreadRun};
pub use decomposition::{
    cell_values, exchanges_per_step, halo_depth, marker_values, opening_transfer_values,
    record_values, stage_values, Decomposition,
};
pub use error::DistributedError;
pub use image::{diagnostics_difference, image_difference, state_image};
pub use part::DistributedSimulation;
pub use wire::{Wire, WireReader};

use crate::diagnostics::Diagnostics;
use crate::error::SolverError;
use crate::markers::{unravel_compact, Markers};
use crate::mesh::{Mesh, Vector};
use crate::scene::{Face, TimeIntegrator, ValidScene};
use crate::simulation::{Progress, Simulation};
