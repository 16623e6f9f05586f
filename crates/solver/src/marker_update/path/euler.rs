//! `advection: euler` (the default): v and L at x, `x ← x + Δt v^{n+1}(x)` (the
//! [`MarkerPath`] defaults).

use super::MarkerPath;

/// The forward Euler position update.
pub struct Euler;

impl MarkerPath for Euler {}
