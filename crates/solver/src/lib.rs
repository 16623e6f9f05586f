#![warn(missing_docs)]
//! # mpfv-solver
//!
//! The Eulerian finite-volume method with Lagrangian marker particles for compressible solids
//! (Shimada, Nishiguchi, Okazawa, Tsubokura; the seed paper, `shared/seed-paper.txt`).
//!
//! Mass and momentum in conservative form on a fixed Cartesian mesh, eq. (4) of the paper:
//! `∂U/∂t + Σ_i ∂F_i/∂x_i = Σ_i ∂D_i/∂x_i + S`, `U = (ρ, ρv)`, `F_i = (ρv_i, ρv_i v)`,
//! `D_i = (0, σ_i·)`, `S = (0, ρb)`; deformation, stress and density (`ρJ = ρ0`) live on the
//! markers. One const-generic implementation serves D = 1 (uniaxial strain), 2 (plane strain) and
//! 3, dispatched once when a scene is loaded ([`AnySimulation`]).
//!
//! The step pipeline is [`Simulation::step`]; one module per step of the scheme:
//! [`transfer`] (markers → mesh), [`flux`] (Rusanov advection), [`force`] (the stress force, one type per option),
//! [`time_integration`] (AB2), [`density`] (density handling), [`boundary`] and [`extension`]
//! (faces, regions, void band), [`marker_update`] and [`inflow`] (markers).
//!
//! This crate knows nothing of exact solutions, cases or plots: named fields in a scene are
//! resolved by the caller through [`scene::Resolver`].
//!
//! A scene is JSON (docs/design.md §4); here a 1D bar moving at 1 m/s towards a free end, run for a
//! millisecond. The markers carry the mass, so it is conserved to rounding:
//!
//! ```
//! use mpfv_solver::{AnySimulation, NoFields, Scene};
//!
//! let scene = Scene::from_json(r#"{
//!     "dimension": 1,
//!     "domain": { "min": [0.0], "max": [2.0], "cells": [32] },
//!     "boundaries": { "x_min": "traction_free", "x_max": "traction_free" },
//!     "bodies": [{ "shape": { "box": { "min": [0.5], "max": [1.0] } },
//!                  "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 },
//!                  "velocity": [1.0] }],
//!     "end_time": 0.001
//! }"#)?;
//! let mut sim = AnySimulation::new(&scene, &NoFields)?;
//! sim.run(&mut |_| {})?;
//! assert_eq!(sim.time(), 0.001);
//! let (first, last) = (&sim.history()[0], sim.history().last().unwrap());
//! assert!((last.marker_mass - first.marker_mass).abs() <= 1e-12 * first.marker_mass);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod active;
pub mod boundary;
pub mod density;
pub mod diagnostics;
pub mod distributed;
pub mod error;
pub mod extension;
pub mod flux;
pub mod force;
pub mod inflow;
pub mod limits;
pub mod marker_update;
pub mod markers;
pub mod material;
pub mod memory;
pub mod mesh;
#[cfg(feature = "mpi")]
pub mod mpi_comm;
pub mod par;
pub mod region_boundary;
pub mod sanity;
pub mod scene;
pub mod simulation;
pub mod time_integration;
pub mod transfer;
mod validate;
pub mod watchdog;

pub use diagnostics::{Diagnostics, MemoryUse, PhaseTimes};
pub use error::SolverError;
pub use extension::CellStatus;
pub use material::{Material, MaterialModel};
pub use scene::{DensityHandling, Resolver, Scene, SceneError, ValidScene};
pub use simulation::{CellFields, Phase, Progress, Simulation};

/// A simulation of any dimension: the one place where the dimension is dispatched.
#[derive(Clone)]
pub enum AnySimulation {
    /// 1D, uniaxial strain.
    D1(Simulation<1>),
    /// 2D, plane strain.
    D2(Simulation<2>),
    /// 3D.
    D3(Simulation<3>),
}

/// Applies an expression to the inner simulation whatever its dimension.
#[macro_export]
macro_rules! with_sim {
    ($any:expr, $s:ident => $body:expr) => {
        match $any {
            $crate::AnySimulation::D1($s) => $body,
            $crate::AnySimulation::D2($s) => $body,
            $crate::AnySimulation::D3($s) => $body,
        }
    };
}

/// Why the adjoint stress force may fail at a prescribed face (measured on the built-in
/// `compression_1d`).
const ADJOINT_AT_PRESCRIBED_FACE: &str = "the adjoint stress force (the preset \"recommended\") does not balance \
    the stress at a prescribed face: on the built-in uniaxial compression (verification/compression_1d.json) its \
    errors stay near 50% under refinement while the preset \"paper\" (the divergence force) converges at first \
    order (5.7e-4, 2.6e-4, 1.2e-4); use \"scheme\": {\"preset\": \"paper\"} for scenes driven through a prescribed face";

/// The markers the probes of a scene follow, by dimension ([`AnySimulation::probe_targets`]).
#[derive(Clone, Debug)]
pub enum ProbeTargets {
    /// 1D.
    D1(Vec<Option<mesh::Vector<1>>>),
    /// 2D.
    D2(Vec<Option<mesh::Vector<2>>>),
    /// 3D.
    D3(Vec<Option<mesh::Vector<3>>>),
}

impl AnySimulation {
    /// Validates `scene` for its dimension with `resolver` and builds the simulation.
    pub fn new<R>(scene: &Scene, resolver: &R) -> Result<Self, SceneError>
    where
        R: Resolver<1> + Resolver<2> + Resolver<3>,
    {
        Ok(match scene.dimension {
            1 => AnySimulation::D1(Simulation::new(scene.validate::<1>(resolver)?)),
            2 => AnySimulation::D2(Simulation::new(scene.validate::<2>(resolver)?)),
            3 => AnySimulation::D3(Simulation::new(scene.validate::<3>(resolver)?)),
            d => {
                return Err(SceneError::new(
                    "dimension",
                    format!("{d} is not one of 1, 2, 3"),
                ))
            }
        })
    }

    /// The measured reason the scene's scheme may fail, and the preset that does not: when the
    /// scene asks for the `paper` preset with its divergence stress force and a body borders
    /// void ([`scene::Preset::body_in_void_warning`]), or runs the adjoint stress force (the
    /// `recommended` preset's) with a prescribed face; `None` otherwise.
    pub fn scheme_warning(&self) -> Option<&'static str> {
        with_sim!(self, s => {
            let sc = s.scene();
            let prescribed = sc
                .faces
                .iter()
                .flatten()
                .any(|f| matches!(f, scene::Face::Prescribed(_)));
            if sc.scheme.stress_force == scene::StressForce::Divergence && sc.has_body_in_void() {
                sc.preset.body_in_void_warning()
            } else if sc.scheme.stress_force.traits().transposes_kernels && prescribed {
                Some(ADJOINT_AT_PRESCRIBED_FACE)
            } else {
                None
            }
        })
    }

    /// Each probe of the scene: its name and its columns with their units (after time).
    pub fn probe_columns(&self) -> Vec<(String, Vec<(String, &'static str)>)> {
        with_sim!(self, s => s
            .scene()
            .probes
            .iter()
            .map(|p| (p.name.clone(), simulation::probe::probe_columns(p)))
            .collect())
    }

    /// What the marker probes follow: call at the start ([`Simulation::probe_targets`]).
    pub fn probe_targets(&self) -> ProbeTargets {
        match self {
            AnySimulation::D1(s) => ProbeTargets::D1(s.probe_targets()),
            AnySimulation::D2(s) => ProbeTargets::D2(s.probe_targets()),
            AnySimulation::D3(s) => ProbeTargets::D3(s.probe_targets()),
        }
    }

    /// Every probe's values now ([`Simulation::probe_values`]); empty rows when `targets`
    /// came from a simulation of another dimension.
    pub fn probe_values(&self, targets: &ProbeTargets) -> Vec<Vec<f64>> {
        match (self, targets) {
            (AnySimulation::D1(s), ProbeTargets::D1(t)) => s.probe_values(t),
            (AnySimulation::D2(s), ProbeTargets::D2(t)) => s.probe_values(t),
            (AnySimulation::D3(s), ProbeTargets::D3(t)) => s.probe_values(t),
            _ => Vec::new(),
        }
    }

    /// The dimension.
    pub fn dimension(&self) -> usize {
        match self {
            AnySimulation::D1(_) => 1,
            AnySimulation::D2(_) => 2,
            AnySimulation::D3(_) => 3,
        }
    }

    /// Runs to the scene's end time.
    pub fn run(&mut self, progress: &mut dyn FnMut(&Progress)) -> Result<(), SolverError> {
        with_sim!(self, s => s.run(progress))
    }

    /// Advances to time `t` (s).
    pub fn advance_to(
        &mut self,
        t: f64,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<(), SolverError> {
        with_sim!(self, s => s.advance_to(t, progress))
    }

    /// One step towards `t` (s); false once `t` is reached (see [`Simulation::step_toward`]).
    pub fn step_toward(
        &mut self,
        t: f64,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<bool, SolverError> {
        with_sim!(self, s => s.step_toward(t, progress))
    }

    /// Runs one phase again on the current state (benchmarks; see [`Simulation::run_phase`]).
    pub fn run_phase(&mut self, phase: Phase, dt: f64) -> Result<(), SolverError> {
        with_sim!(self, s => s.run_phase(phase, dt))
    }

    /// Heap bytes of the simulation's structures (see [`Simulation::memory`]).
    pub fn memory(&self) -> MemoryUse {
        with_sim!(self, s => s.memory())
    }

    /// Whether to skip the passes a scene does not need (see [`Simulation::set_skip_unneeded`]).
    pub fn set_skip_unneeded(&mut self, on: bool) {
        with_sim!(self, s => s.set_skip_unneeded(on))
    }

    /// The next stable time step (s).
    pub fn stable_dt(&self) -> f64 {
        with_sim!(self, s => s.stable_dt())
    }

    /// Diagnostics recorded so far.
    pub fn history(&self) -> &[Diagnostics] {
        with_sim!(self, s => s.history())
    }

    /// The worst value each watched invariant reached so far ([`watchdog`]).
    pub fn invariants(&self) -> watchdog::Worst {
        with_sim!(self, s => s.invariants())
    }

    /// The watchdog's warnings so far.
    pub fn invariant_warnings(&self) -> &[String] {
        with_sim!(self, s => s.invariant_warnings())
    }

    /// Wall time per phase.
    pub fn timings(&self) -> PhaseTimes {
        with_sim!(self, s => s.timings())
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        with_sim!(self, s => s.time())
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        with_sim!(self, s => s.steps())
    }

    /// Number of cells and markers.
    pub fn sizes(&self) -> (usize, usize) {
        with_sim!(self, s => (s.mesh().num_cells(), s.markers().len()))
    }
}

/// A resolver that knows no named fields: scenes that name one get an error saying so.
pub struct NoFields;

impl<const D: usize> Resolver<D> for NoFields {
    fn body_force(
        &self,
        f: &scene::NamedField,
        _: &Scene,
    ) -> Result<scene::VectorFn<D>, scene::FieldError> {
        Err(scene::FieldError::NoResolver {
            kind: "field",
            name: f.name.clone(),
        })
    }
    fn exact_state(
        &self,
        f: &scene::NamedField,
        _: &Scene,
    ) -> Result<scene::StateFn<D>, scene::FieldError> {
        Err(scene::FieldError::NoResolver {
            kind: "solution",
            name: f.name.clone(),
        })
    }
    fn initial_condition(
        &self,
        f: &scene::NamedField,
        _: &Scene,
    ) -> Result<std::sync::Arc<dyn scene::InitialCondition<D>>, scene::FieldError> {
        Err(scene::FieldError::NoResolver {
            kind: "initial condition",
            name: f.name.clone(),
        })
    }
}
