//! Option `rusanov_speed`: the signal speed of the Rusanov flux, one type per option (each a
//! line, so the two share this file): `s = max(|v_L,a|, |v_R,a|)` (the paper's) or
//! `max(|v_L,a| + c_L, |v_R,a| + c_R)` (ours).

use super::FluxState;
use crate::scene::RusanovSpeed;

/// One signal speed.
pub trait SignalSpeed: 'static {
    /// The speed across a face normal to `axis` between states `l` and `r`.
    fn of<const D: usize>(axis: usize, l: &FluxState<D>, r: &FluxState<D>) -> f64;
}

/// The advective speed (the paper's).
pub struct Advective;

impl SignalSpeed for Advective {
    #[inline(always)]
    fn of<const D: usize>(axis: usize, l: &FluxState<D>, r: &FluxState<D>) -> f64 {
        l.v[axis].abs().max(r.v[axis].abs())
    }
}

/// The advective speed plus the sound speed.
pub struct AdvectivePlusSound;

impl SignalSpeed for AdvectivePlusSound {
    #[inline(always)]
    fn of<const D: usize>(axis: usize, l: &FluxState<D>, r: &FluxState<D>) -> f64 {
        (l.v[axis].abs() + l.c).max(r.v[axis].abs() + r.c)
    }
}

/// Something to run with the speed's type ([`RusanovSpeed::dispatch`]).
pub trait WithSpeed {
    /// The result.
    type Output;
    /// Runs with speed `S`.
    fn run<S: SignalSpeed>(self) -> Self::Output;
}

impl RusanovSpeed {
    /// Runs `job` with this option's type: the one place it is matched.
    #[inline]
    pub fn dispatch<W: WithSpeed>(self, job: W) -> W::Output {
        match self {
            RusanovSpeed::Advective => job.run::<Advective>(),
            RusanovSpeed::AdvectivePlusSound => job.run::<AdvectivePlusSound>(),
        }
    }
}
