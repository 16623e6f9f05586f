//! What the transfer fits to the weighted markers around a cell centre, one type per
//! `transfer.fit` option ([`TransferFitKind`]): `constant` (the IDW average, the paper's and the
//! default) and `linear` (moving least squares, ours; the moments in `linear.rs`).

mod constant;
mod linear;

pub use constant::Constant;
pub use linear::Linear;
pub(super) use linear::{fit_kernel, LinearMoments};

use crate::scene::TransferFit;

/// One `transfer.fit` option.
pub trait TransferFitKind: Send + Sync + 'static {
    /// The scene option this type is.
    const OPTION: TransferFit;
    /// Whether the gather accumulates the linear fit's moments and the sample takes the fit
    /// where it is well posed.
    const LINEAR: bool;
}

/// A computation that needs the fit as a type ([`TransferFit::dispatch`]).
pub trait WithTransferFit {
    /// What the computation returns.
    type Output;
    /// Runs with fit `T`.
    fn run<T: TransferFitKind>(self) -> Self::Output;
}

impl TransferFit {
    /// Runs `job` with this fit's type: the one place the option is matched.
    #[inline]
    pub fn dispatch<J: WithTransferFit>(self, job: J) -> J::Output {
        match self {
            TransferFit::Constant => job.run::<Constant>(),
            TransferFit::Linear => job.run::<Linear>(),
        }
    }
}
