//! `transfer.weight: shepard`: the plain Shepard weight `w = d^(−p)` within radius R (it does
//! not fall to zero at R, so the average jumps as a marker crosses the radius).

use super::IdwWeightKind;
use crate::scene::IdwWeight;

/// Shepard's inverse-distance weight.
pub struct Shepard;

impl IdwWeightKind for Shepard {
    const OPTION: IdwWeight = IdwWeight::Shepard;

    #[inline(always)]
    fn base(d: f64, _r: f64) -> f64 {
        1.0 / d
    }
}
