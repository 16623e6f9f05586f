//! The one place where the residual's options become types: [`residual`] matches the stress
//! force, the face reconstruction and the signal speed once each and runs the job with the
//! three types, so the loops over cells (`fields.rs`, `fused.rs`) are monomorphised for the
//! scheme and ask no option per cell. Each phase is monomorphised over only the options it
//! reads: the residual over these three (3 × 3 × 2 copies), not over every combination of the
//! scheme's eleven options.

use std::marker::PhantomData;

use crate::flux::{FaceReconstruction, SignalSpeed, WithReconstruction, WithSpeed};
use crate::force::{StressForceKind, WithForce};
use crate::scene::SchemeOptions;

/// The residual's option types carried by a value (no data; `Send` and `Sync` whatever they are).
pub(super) type Kinds<F, R, S> = PhantomData<fn() -> (F, R, S)>;

/// Something to run with the residual's option types.
pub(super) trait WithResidual {
    /// The result.
    type Output;
    /// Runs with stress force `F`, reconstruction `R` and signal speed `S`.
    fn run<F: StressForceKind, R: FaceReconstruction, S: SignalSpeed>(self) -> Self::Output;
}

/// Runs `job` with the types of `scheme`'s stress force, reconstruction and Rusanov speed.
pub(super) fn residual<W: WithResidual>(scheme: &SchemeOptions, job: W) -> W::Output {
    struct ByForce<W>(W, SchemeOptions);
    struct ByRecon<W, F>(W, SchemeOptions, PhantomData<fn() -> F>);
    struct BySpeed<W, F, R>(W, PhantomData<fn() -> (F, R)>);
    impl<W: WithResidual> WithForce for ByForce<W> {
        type Output = W::Output;
        fn run<F: StressForceKind>(self) -> W::Output {
            let recon = self.1.reconstruction;
            recon.dispatch(ByRecon::<W, F>(self.0, self.1, PhantomData))
        }
    }
    impl<W: WithResidual, F: StressForceKind> WithReconstruction for ByRecon<W, F> {
        type Output = W::Output;
        fn run<R: FaceReconstruction>(self) -> W::Output {
            let speed = self.1.rusanov_speed;
            speed.dispatch(BySpeed::<W, F, R>(self.0, PhantomData))
        }
    }
    impl<W: WithResidual, F: StressForceKind, R: FaceReconstruction> WithSpeed for BySpeed<W, F, R> {
        type Output = W::Output;
        fn run<S: SignalSpeed>(self) -> W::Output {
            self.0.run::<F, R, S>()
        }
    }
    scheme.stress_force.dispatch(ByForce(job, *scheme))
}
