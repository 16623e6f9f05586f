//! The IDW weight, one type per `transfer.weight` option ([`IdwWeightKind`]): `franke` (the
//! default), `shepard`. Both are `w = q(d)^p` within radius R, with the exponent p a number.

mod franke;
mod shepard;

pub use franke::Franke;
pub use shepard::Shepard;

use crate::scene::IdwWeight;

/// One `transfer.weight` option: the base `q(d)` of the weight `w = q^p`.
pub trait IdwWeightKind: Send + Sync + 'static {
    /// The scene option this type is.
    const OPTION: IdwWeight;
    /// `q` at distance `0 < d < r` from the cell centre, radius `r`.
    fn base(d: f64, r: f64) -> f64;
}

/// A computation that needs the weight as a type ([`IdwWeight::dispatch`]).
pub trait WithIdwWeight {
    /// What the computation returns.
    type Output;
    /// Runs with weight `W`.
    fn run<W: IdwWeightKind>(self) -> Self::Output;
}

impl IdwWeight {
    /// Runs `job` with this weight's type: the one place the option is matched.
    #[inline]
    pub fn dispatch<J: WithIdwWeight>(self, job: J) -> J::Output {
        match self {
            IdwWeight::Franke => job.run::<Franke>(),
            IdwWeight::Shepard => job.run::<Shepard>(),
        }
    }
}

/// The IDW weight `W` of a marker at distance `d` from a cell centre, radius `r`, exponent `p`;
/// `None` outside the radius.
#[inline(always)]
pub fn idw_weight<W: IdwWeightKind>(d: f64, r: f64, p: f64) -> Option<f64> {
    if d >= r {
        return None;
    }
    let q = W::base(d, r);
    // The default exponent 2 as a product, not `powf`: this is the transfer's innermost loop.
    Some(if p == 2.0 { q * q } else { q.powf(p) })
}
