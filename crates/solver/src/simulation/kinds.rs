//! The one place the step's option kinds become types: the stress force and the face
//! reconstruction of the scheme (and, for the pass that also updates, its density handling),
//! matched once per pass, so that the pass's loops over cells are compiled per combination with
//! each inlined (docs/decisions.md, "The face reconstruction as a type per option").

use crate::density::{DensityHandling, DensityRule, WithDensity};
use crate::flux::{Reconstruct, WithReconstruction};
use crate::force::{StressForceKind, WithForce};
use crate::scene::SchemeOptions;

/// A computation that needs the scheme's option kinds as types ([`dispatch`]).
pub(super) trait WithKinds {
    /// What the computation returns.
    type Output;
    /// Runs with stress force `F` and reconstruction `R`.
    fn run<F: StressForceKind, R: Reconstruct>(self) -> Self::Output;
}

/// Runs `job` with the types of `scheme`'s stress force and face reconstruction.
pub(super) fn dispatch<W: WithKinds>(scheme: &SchemeOptions, job: W) -> W::Output {
    struct Force<W> {
        job: W,
        recon: crate::flux::Reconstruction,
    }
    impl<W: WithKinds> WithForce for Force<W> {
        type Output = W::Output;
        fn run<F: StressForceKind>(self) -> W::Output {
            self.recon.dispatch(Recon::<W, F> {
                job: self.job,
                force: std::marker::PhantomData,
            })
        }
    }
    struct Recon<W, F> {
        job: W,
        force: std::marker::PhantomData<fn() -> F>,
    }
    impl<W: WithKinds, F: StressForceKind> WithReconstruction for Recon<W, F> {
        type Output = W::Output;
        fn run<R: Reconstruct>(self) -> W::Output {
            self.job.run::<F, R>()
        }
    }
    scheme.stress_force.dispatch(Force {
        job,
        recon: scheme.reconstruction,
    })
}

/// A computation that needs the scheme's option kinds and its density handling as types
/// ([`dispatch_update`]).
pub(super) trait WithUpdateKinds {
    /// What the computation returns.
    type Output;
    /// Runs with stress force `F`, reconstruction `R` and density rule `Rho`.
    fn run<F: StressForceKind, R: Reconstruct, Rho: DensityRule>(self) -> Self::Output;
}

/// Runs `job` with the types of `scheme`'s stress force, face reconstruction and density handling.
pub(super) fn dispatch_update<W: WithUpdateKinds>(scheme: &SchemeOptions, job: W) -> W::Output {
    struct Kinds<W> {
        job: W,
        density: DensityHandling,
    }
    impl<W: WithUpdateKinds> WithKinds for Kinds<W> {
        type Output = W::Output;
        fn run<F: StressForceKind, R: Reconstruct>(self) -> W::Output {
            self.density.dispatch(Density::<W, F, R> {
                job: self.job,
                kinds: std::marker::PhantomData,
            })
        }
    }
    struct Density<W, F, R> {
        job: W,
        kinds: std::marker::PhantomData<fn() -> (F, R)>,
    }
    impl<W: WithUpdateKinds, F: StressForceKind, R: Reconstruct> WithDensity for Density<W, F, R> {
        type Output = W::Output;
        fn run<Rho: DensityRule>(self) -> W::Output {
            self.job.run::<F, R, Rho>()
        }
    }
    dispatch(
        scheme,
        Kinds {
            job,
            density: scheme.density,
        },
    )
}
