//! The solver's integration tests, one binary: each module is one file of tests (one concern),
//! compiled together so that the solver's generic code (the step for each dimension and option
//! type) is instantiated once for all of them. A binary per file instantiated it once per file:
//! about 13 minutes of CPU in a cold release build of `cargo test` (docs/decisions.md, "One test
//! binary per crate"). Run one file's tests with `cargo test -p mpfv-solver --test solver
//! <module>::`.

mod common;

mod bad_scenes;
mod determinism;
mod distributed;
mod force_reuse;
mod fuzz;
mod new_force;
mod no_alloc;
mod probes;
mod rotation;
mod second_order;
mod skip;
mod standing_wave;
mod surface_gradient;
mod transfer;
mod translation;
