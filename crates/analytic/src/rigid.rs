//! Rigid rotation of a 2D body about a fixed centre at constant angular velocity ω, held rigid by
//! the centripetal body force: `x = c + R(ωt)(X − c)`, `v = ω ẑ × (x − c)`, `F = R(ωt)`, `σ = 0`,
//! `ρ = ρ0`, `b = −ω²(x − c)`. Without that force a spinning elastic disc would stretch
//! radially; with it the exact motion is rigid, so J = 1 and ρ = ρ0 hold exactly, for every
//! material. This is the large-rotation test of an F update: a scheme that keeps det F = 1 under
//! a skew velocity gradient keeps density to round-off.

use crate::{Elastic, ExactSolution, PointState};

/// Rigid rotation about `centre` at `omega` rad/s (counter-clockwise positive).
#[derive(Clone, Copy, Debug)]
pub struct RigidRotation {
    /// Angular velocity ω (rad/s).
    pub omega: f64,
    /// Centre of rotation c (m).
    pub centre: [f64; 2],
    /// Material (only ρ0 enters: σ = 0).
    pub material: Elastic,
}

impl RigidRotation {
    fn rotation(&self, t: f64) -> [[f64; 3]; 3] {
        let (s, c) = (self.omega * t).sin_cos();
        [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    }

    fn point(&self, x: [f64; 2], reference: [f64; 2], t: f64) -> PointState<2> {
        let r = [x[0] - self.centre[0], x[1] - self.centre[1]];
        PointState {
            x,
            X: reference,
            rho: self.material.rho0,
            v: [-self.omega * r[1], self.omega * r[0]],
            F: self.rotation(t),
            sigma: [[0.0; 3]; 3],
        }
    }

    /// The period of one revolution 2π/|ω| (s).
    pub fn revolution(&self) -> f64 {
        std::f64::consts::TAU / self.omega.abs()
    }
}

impl ExactSolution<2> for RigidRotation {
    fn state(&self, x: &[f64; 2], t: f64) -> PointState<2> {
        // X = c + R(−ωt)(x − c).
        let (s, c) = (self.omega * t).sin_cos();
        let r = [x[0] - self.centre[0], x[1] - self.centre[1]];
        let reference = [
            self.centre[0] + c * r[0] + s * r[1],
            self.centre[1] - s * r[0] + c * r[1],
        ];
        self.point(*x, reference, t)
    }

    #[allow(non_snake_case)]
    fn state_at_reference(&self, X: &[f64; 2], t: f64) -> PointState<2> {
        let (s, c) = (self.omega * t).sin_cos();
        let r = [X[0] - self.centre[0], X[1] - self.centre[1]];
        let x = [
            self.centre[0] + c * r[0] - s * r[1],
            self.centre[1] + s * r[0] + c * r[1],
        ];
        self.point(x, *X, t)
    }

    fn body_force(&self, x: &[f64; 2], _t: f64) -> [f64; 2] {
        let w2 = self.omega * self.omega;
        [-w2 * (x[0] - self.centre[0]), -w2 * (x[1] - self.centre[1])]
    }

    fn material(&self) -> Elastic {
        self.material
    }
}
