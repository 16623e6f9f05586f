//! The time integrator as a type per option (issue 41): what a step under it is made of and
//! what it carries between steps. `ab2.rs` holds the paper's (`time_integrator: ab2`), `verlet.rs`
//! ours (`verlet`), each with its schedule and its phases; everything outside those files asks
//! the integrator through [`TimeIntegrator::traits`] (what to allocate, which phases, what a
//! halo cell holds, which scheme combinations are refused), never by matching its name.

use crate::scene::TimeIntegrator;

use super::ab2::Ab2Step;
use super::schedule::Phase;
use super::verlet::VerletStep;

/// One time integrator.
pub trait TimeIntegratorKind: 'static {
    /// Its scene name (`scheme.time_integrator`).
    const NAME: &'static str;
    /// Whether it keeps each cell's previous residual between steps (AB2's history).
    const CARRIES_HISTORY: bool;
    /// Whether a step keeps a half-step state per cell (the kick's ρ and ρv at `n + ½`).
    const HALF_STEP_STATE: bool;
    /// Whether the markers move along the midpoint of their path, with the half-step velocity
    /// read there (`marker_update/path/midpoint_path.rs`).
    const MIDPOINT_PATH: bool;
    /// Whether its residual and update may run in one pass (`fused.rs`).
    const FUSES_UPDATE: bool;
    /// Whether its stability region holds an undamped oscillation (a purely imaginary
    /// eigenvalue of the semi-discrete system below its limit): what a scheme without the sound
    /// speed's dissipation at the free surfaces needs.
    const HOLDS_UNDAMPED_OSCILLATION: bool;
    /// Every schedule a step of it may run (for [`IntegratorTraits::schedules`]).
    const SCHEDULES: &'static [&'static [Phase]];
    /// The phases of a step in order: with its residual and update in one pass (`fused`), and
    /// starting from mesh fields that are not those of the current markers (`opening`).
    fn schedule(fused: bool, opening: bool) -> &'static [Phase];
}

/// An integrator's constants, for the decisions outside the step.
#[derive(Clone, Copy, Debug)]
pub struct IntegratorTraits {
    /// [`TimeIntegratorKind::NAME`].
    pub name: &'static str,
    /// [`TimeIntegratorKind::CARRIES_HISTORY`].
    pub carries_history: bool,
    /// [`TimeIntegratorKind::HALF_STEP_STATE`].
    pub half_step_state: bool,
    /// [`TimeIntegratorKind::MIDPOINT_PATH`].
    pub midpoint_path: bool,
    /// [`TimeIntegratorKind::FUSES_UPDATE`].
    pub fuses_update: bool,
    /// [`TimeIntegratorKind::HOLDS_UNDAMPED_OSCILLATION`].
    pub holds_undamped_oscillation: bool,
    /// [`TimeIntegratorKind::SCHEDULES`].
    pub(crate) schedules: &'static [&'static [Phase]],
    /// [`TimeIntegratorKind::schedule`].
    pub(crate) schedule: fn(bool, bool) -> &'static [Phase],
}

impl IntegratorTraits {
    fn of<T: TimeIntegratorKind>() -> Self {
        Self {
            name: T::NAME,
            carries_history: T::CARRIES_HISTORY,
            half_step_state: T::HALF_STEP_STATE,
            midpoint_path: T::MIDPOINT_PATH,
            fuses_update: T::FUSES_UPDATE,
            holds_undamped_oscillation: T::HOLDS_UNDAMPED_OSCILLATION,
            schedules: T::SCHEDULES,
            schedule: T::schedule,
        }
    }
}

impl TimeIntegrator {
    /// The integrator's constants: the one place the option is matched.
    pub fn traits(self) -> IntegratorTraits {
        match self {
            TimeIntegrator::Ab2 => IntegratorTraits::of::<Ab2Step>(),
            TimeIntegrator::Verlet => IntegratorTraits::of::<VerletStep>(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names are the scene's (serde's) names, so messages and reports can use them.
    #[test]
    fn names_are_the_scene_names() {
        for t in [TimeIntegrator::Ab2, TimeIntegrator::Verlet] {
            let serde = serde_json::to_value(t).unwrap();
            assert_eq!(serde.as_str(), Some(t.traits().name));
        }
    }

    /// Every schedule a step picks is among the integrator's schedules.
    #[test]
    fn each_schedule_is_listed() {
        for t in [TimeIntegrator::Ab2, TimeIntegrator::Verlet] {
            let tr = t.traits();
            for fused in [false, true] {
                for opening in [false, true] {
                    let s = (tr.schedule)(fused, opening);
                    assert!(
                        tr.schedules.iter().any(|l| l.ends_with(s)),
                        "{} fused {fused} opening {opening}",
                        tr.name
                    );
                }
            }
        }
    }
}
