//! `transfer.weight: franke` (the default; Franke 1982): the modified Shepard weight
//! `w = ((R − d)₊ / (R d))^p`, which falls to zero at the radius.

use super::IdwWeightKind;
use crate::scene::IdwWeight;

/// Franke's modified Shepard weight.
pub struct Franke;

impl IdwWeightKind for Franke {
    const OPTION: IdwWeight = IdwWeight::Franke;

    #[inline(always)]
    fn base(d: f64, r: f64) -> f64 {
        (r - d) / (r * d)
    }
}
