//! `transfer.fit: constant` (the paper's; the default): the IDW average `Σ w f / Σ w`, exact for
//! constant fields only, first order where the markers are not symmetric about the centre.

use super::TransferFitKind;
use crate::scene::TransferFit;

/// The IDW average.
pub struct Constant;

impl TransferFitKind for Constant {
    const OPTION: TransferFit = TransferFit::Constant;
    const LINEAR: bool = false;
}
