//! Step 4, density handling (docs/design.md §3.4, option `density`): what the mesh density is at
//! the start of a step, how the new velocity is recovered from the updated conserved variables,
//! and the markers' density. One type per option in its own file, named by the registry below:
//! the one place the option is matched ([`DensityHandling::dispatch`]), so that the time
//! update's loops over cells and the transfer's are compiled once per handling with the rule
//! inlined.

use serde::{Deserialize, Serialize};

use crate::mesh::Vector;
use crate::time_integration::HistoryCell;
use crate::transfer::CellSample;

// Declared here rather than by the registry so that cargo-mutants, which does not follow
// modules a macro declares, samples them (scripts/mutants).
pub mod compressible;
pub mod incompressible;
pub mod mesh_density;
pub mod nonconservative;
pub mod velocity_form;

/// One density handling.
pub trait DensityRule: Send + Sync + 'static {
    /// Whether the mesh solves a mass equation beside the momentum one and recovers
    /// `v = (ρv)^{n+1} / ρ*` with the updated density ρ* (the conservative handlings), rather
    /// than dividing by ρ^n.
    const CONSERVATIVE: bool;
    /// Whether the mesh density is carried from step to step (the markers set it at t = 0 only).
    const CARRIES_DENSITY: bool;
    /// Whether the start density is the markers' density averaged into the cell (`φ ρ̄`), so
    /// that the mesh's mass is a reconstruction of the markers' (what the watchdog checks).
    const MESH_DENSITY_OF_MARKERS: bool;
    /// What a cell's AB2 history keeps: the mass and momentum residuals under a mesh mass
    /// equation, the momentum residual alone otherwise.
    type History<const D: usize>: HistoryCell<D>;
    /// A marker's density from its material's reference density and `J = det F`: `ρ0 / J`
    /// (mass conservation, `ρJ = ρ0`) unless the rule says otherwise.
    #[inline(always)]
    fn marker_density(rho0: f64, j: f64) -> f64 {
        rho0 / j
    }
    /// The mesh density ρ^n at the start of a step, from a cell's transfer sample and the
    /// density carried on the mesh (read only by the rule that carries one): `φ ρ̄`, the
    /// markers' density averaged into the cell (paper §3(1)), unless the rule says otherwise.
    #[inline(always)]
    fn start_density<const D: usize>(s: &CellSample<D>, carried: f64) -> f64 {
        let _ = carried;
        s.phi * s.rho_bar
    }
    /// The momentum residual the rule integrates, from the conservative one `r_m`, the mass
    /// residual `r_mass` and the velocity `v` it is taken at: `r_m` itself unless the rule says
    /// otherwise.
    #[inline(always)]
    fn momentum_residual<const D: usize>(v: &Vector<D>, r_mass: f64, r_m: &Vector<D>) -> Vector<D> {
        let _ = (v, r_mass);
        *r_m
    }
}

/// A computation that needs the density handling as a type ([`DensityHandling::dispatch`]).
pub trait WithDensity {
    /// What the computation returns.
    type Output;
    /// Runs with density rule `H`.
    fn run<H: DensityRule>(self) -> Self::Output;
}

/// The new velocity from the updated momentum `m* = (ρv)^{n+1}` and, for the conservative
/// rules, the updated mesh density `ρ* = ρ^{n+1}` of the mesh mass equation; the others divide by
/// the start density `ρ^n`.
#[inline(always)]
pub fn recover_velocity<H: DensityRule, const D: usize>(
    rho_n: f64,
    rho_star: f64,
    m_star: &Vector<D>,
) -> Vector<D> {
    if H::CONSERVATIVE {
        m_star / rho_star
    } else {
        m_star / rho_n
    }
}

/// The registry: each line a variant of [`DensityHandling`] (its scene name the variant's in
/// snake case, which is also its module's name) and the file (module, declared above) and type
/// that implement it.
macro_rules! density_handlings {
    ($( $(#[$meta:meta])* $variant:ident => $module:ident :: $ty:ident ),+ $(,)?) => {
        /// Density handling (docs/design.md §3 step 4, option `density`): the study the harness
        /// exists for.
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum DensityHandling {
            $( $(#[$meta])* $variant, )+
        }

        impl DensityHandling {
            /// Every handling, in the registry's (report) order.
            pub const ALL: &'static [DensityHandling] = &[$( DensityHandling::$variant ),+];

            /// Runs `job` with this handling's type: the one place the option is matched.
            #[inline]
            pub fn dispatch<W: WithDensity>(self, job: W) -> W::Output {
                match self {
                    $( DensityHandling::$variant => job.run::<$module::$ty>(), )+
                }
            }

            /// The snake_case name used in scenes and reports.
            pub fn name(self) -> &'static str {
                match self {
                    $( DensityHandling::$variant => stringify!($module), )+
                }
            }
        }
    };
}

density_handlings! {
    /// The paper's proposal: conservative mass and momentum on the mesh; the mesh density only
    /// recovers `v = (ρv)/ρ`; the next density comes from the markers (`ρ = ρ0/J`).
    #[default]
    Compressible => compressible::Compressible,
    /// The earlier paper (ref. [5]), first reading: the conservative momentum update with the
    /// density change within a step neglected, `v^{n+1} = (ρv)^{n+1} / ρ^n`. Where the density
    /// changes this keeps an O(1) term `v ∂ρ/∂t / ρ` in the acceleration (it does not converge on
    /// a compression).
    Nonconservative => nonconservative::Nonconservative,
    /// The earlier paper (ref. [5]), second reading: the velocity form
    /// `ρ^n (v^{n+1} − v^n)/Δt = −ρ(v·∇)v + ∇·σ + ρb`, with the convective term from the same
    /// Rusanov fluxes, `ρ(v·∇)v = ∇·(ρv⊗v) − v ∇·(ρv)`: the momentum residual less `v` times the
    /// mass residual, divided by ρ^n. No mesh mass equation; ρ^n from the markers.
    VelocityForm => velocity_form::VelocityForm,
    /// Density held at ρ0 everywhere (mesh and markers); stress still from F.
    Incompressible => incompressible::Incompressible,
    /// Pure Eulerian baseline: density advected on the mesh and never reset from markers.
    MeshDensity => mesh_density::MeshDensity,
}

/// A rule's constants and functions, for the decisions outside the step's loops (set-up,
/// observers, tests).
#[derive(Clone, Copy, Debug)]
pub struct DensityTraits {
    /// [`DensityRule::CONSERVATIVE`].
    pub conservative: bool,
    /// [`DensityRule::CARRIES_DENSITY`].
    pub carries_density: bool,
    /// [`DensityRule::MESH_DENSITY_OF_MARKERS`].
    pub mesh_density_of_markers: bool,
    /// [`DensityRule::marker_density`].
    pub marker_density: fn(f64, f64) -> f64,
}

impl DensityHandling {
    /// The handling's constants.
    pub fn traits(self) -> DensityTraits {
        struct Traits;
        impl WithDensity for Traits {
            type Output = DensityTraits;
            fn run<H: DensityRule>(self) -> DensityTraits {
                DensityTraits {
                    conservative: H::CONSERVATIVE,
                    carries_density: H::CARRIES_DENSITY,
                    mesh_density_of_markers: H::MESH_DENSITY_OF_MARKERS,
                    marker_density: H::marker_density,
                }
            }
        }
        self.dispatch(Traits)
    }

    /// Whether the mesh solves mass and momentum conservatively and recovers `v = (ρv)/ρ*`
    /// ([`DensityRule::CONSERVATIVE`]: `compressible`, `mesh_density`), rather than the velocity
    /// form with ρ^n.
    pub fn is_conservative(self) -> bool {
        self.traits().conservative
    }

    /// Whether the mesh density is carried between steps ([`DensityRule::CARRIES_DENSITY`]:
    /// `mesh_density`).
    pub fn carries_density(self) -> bool {
        self.traits().carries_density
    }

    /// [`DensityRule::start_density`] of this handling (outside the step's loops).
    pub fn start_density<const D: usize>(self, s: &CellSample<D>, carried: f64) -> f64 {
        struct Start<'a, const D: usize>(&'a CellSample<D>, f64);
        impl<const D: usize> WithDensity for Start<'_, D> {
            type Output = f64;
            fn run<H: DensityRule>(self) -> f64 {
                H::start_density(self.0, self.1)
            }
        }
        self.dispatch(Start(s, carried))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names are the scene's (serde's) names, so messages and reports can use them.
    #[test]
    fn names_are_the_scene_names() {
        assert_eq!(DensityHandling::ALL.len(), 5);
        for &h in DensityHandling::ALL {
            let serde = serde_json::to_value(h).unwrap();
            assert_eq!(serde.as_str(), Some(h.name()));
        }
    }

    /// Each handling's constants are its documented ones: only `compressible` and
    /// `mesh_density` solve a mesh mass equation, only `mesh_density` carries its density, only
    /// `incompressible` keeps the markers at ρ0.
    #[test]
    fn dispatch_reaches_the_rule() {
        use DensityHandling as H;
        let s = CellSample::<2> {
            phi: 0.5,
            rho_bar: 1200.0,
            rho0_bar: 1000.0,
            ..Default::default()
        };
        for &h in H::ALL {
            let t = h.traits();
            assert_eq!(
                t.conservative,
                matches!(h, H::Compressible | H::MeshDensity)
            );
            assert_eq!(t.carries_density, h == H::MeshDensity);
            assert_eq!(
                t.mesh_density_of_markers,
                !matches!(h, H::Incompressible | H::MeshDensity)
            );
            let (rho_marker, rho_mesh) =
                ((t.marker_density)(1000.0, 0.8), h.start_density(&s, 7.0));
            match h {
                H::Incompressible => assert_eq!((rho_marker, rho_mesh), (1000.0, 500.0)),
                H::MeshDensity => assert_eq!((rho_marker, rho_mesh), (1250.0, 7.0)),
                _ => assert_eq!((rho_marker, rho_mesh), (1250.0, 600.0)),
            }
        }
    }

    /// Only the velocity form changes the momentum residual: `R_m − v R_ρ`.
    #[test]
    fn only_the_velocity_form_takes_the_convective_residual() {
        struct Residual;
        impl WithDensity for Residual {
            type Output = Vector<2>;
            fn run<H: DensityRule>(self) -> Vector<2> {
                H::momentum_residual(
                    &Vector::<2>::new(2.0, -1.0),
                    3.0,
                    &Vector::<2>::new(1.0, 1.0),
                )
            }
        }
        for &h in DensityHandling::ALL {
            let r = h.dispatch(Residual);
            let expected = if h == DensityHandling::VelocityForm {
                Vector::<2>::new(-5.0, 4.0)
            } else {
                Vector::<2>::new(1.0, 1.0)
            };
            assert_eq!(r, expected, "{}", h.name());
        }
    }
}
