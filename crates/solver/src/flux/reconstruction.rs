//! Option `reconstruction` (ours; the paper's is `constant`): the face states of the Rusanov
//! flux, one type per option. A limiter is a slope from a cell's two one-sided differences
//! `a = u_i − u_{i−1}`, `b = u_{i+1} − u_i`; each is a few lines, so the three share this file.

use crate::scene::Reconstruction;

/// One face reconstruction.
pub trait FaceReconstruction: 'static {
    /// Whether the face states are the cell states (no slope is formed).
    const CONSTANT: bool;
    /// How many cells along each axis the advection residual then reads on either side.
    const REACH: usize;
    /// The cell's slope from its one-sided differences `a`, `b`.
    fn slope(a: f64, b: f64) -> f64;
}

/// Piecewise constant (the paper's).
pub struct Constant;

impl FaceReconstruction for Constant {
    const CONSTANT: bool = true;
    const REACH: usize = 1;
    #[inline(always)]
    fn slope(_a: f64, _b: f64) -> f64 {
        0.0
    }
}

/// MUSCL with Van Leer's harmonic limiter `δ = 2ab/(a+b)` for `ab > 0`, else 0.
pub struct VanLeer;

impl FaceReconstruction for VanLeer {
    const CONSTANT: bool = false;
    const REACH: usize = 2;
    #[inline(always)]
    fn slope(a: f64, b: f64) -> f64 {
        if a * b > 0.0 {
            2.0 * a * b / (a + b)
        } else {
            0.0
        }
    }
}

/// MUSCL with the unlimited central slope `δ = (a+b)/2` (Fromm's scheme).
pub struct Unlimited;

impl FaceReconstruction for Unlimited {
    const CONSTANT: bool = false;
    const REACH: usize = 2;
    #[inline(always)]
    fn slope(a: f64, b: f64) -> f64 {
        0.5 * (a + b)
    }
}

/// Something to run with the reconstruction's type ([`Reconstruction::dispatch`]).
pub trait WithReconstruction {
    /// The result.
    type Output;
    /// Runs with reconstruction `R`.
    fn run<R: FaceReconstruction>(self) -> Self::Output;
}

impl Reconstruction {
    /// Runs `job` with this option's type: the one place it is matched.
    #[inline]
    pub fn dispatch<W: WithReconstruction>(self, job: W) -> W::Output {
        match self {
            Reconstruction::Constant => job.run::<Constant>(),
            Reconstruction::VanLeer => job.run::<VanLeer>(),
            Reconstruction::Unlimited => job.run::<Unlimited>(),
        }
    }
}
