//! Step 2b, options `stress_force: divergence_hourglass` and `adjoint_hourglass` (ours): a force
//! plus a control of the odd–even null mode of central differences.
//!
//! The central divergence of a cell stress formed from central velocity differences sees every
//! other cell only (its stencil is `2h` wide), so the odd–even (checkerboard) velocity mode
//! costs no stress and nothing holds it. The cell-central marker gradient has the same mode (it
//! moves markers without straining them), and so has its exact transpose, the adjoint force with
//! `marker_kernel: cell_central`. The control is the lowest-order dissipation that acts on that
//! mode and on almost nothing else, a fourth difference of the velocity in conservative form, per
//! axis `a`:
//!
//! `f_i = −(1 / 4h) (w_{i+1} − 2 w_i + w_{i−1})`, `w_j = α ρ_j c_j (v_{j+1} − 2 v_j + v_{j−1})`,
//!
//! with `w_j = 0` unless cells `j − 1`, `j`, `j + 1` are all solid (no stencil reaches into the
//! band or the void, and every cell it moves is solid). Summing by parts twice,
//! `Σ_i v_i · f_i = −(1 / 4h) Σ_j α ρ_j c_j |δ²v_j|² ≤ 0`: it only dissipates, and `Σ_i f_i = 0`:
//! it conserves momentum. On the checkerboard `δ²v = −4v`, so the mode decays at `4 α c / h`
//! per axis; on a resolved mode of `θ = k h` radians per cell the rate is
//! `α c / h · 4 sin⁴(θ/2) ≈ α c h³ k⁴ / 4`, and on a linear velocity field (pure bending across
//! the thickness) it is zero. This is the idea of the hourglass control of one-point finite
//! elements and of the fourth-difference artificial dissipation of central finite-volume
//! schemes: damp the mode the central stencil cannot see, at an order above the scheme's.
//!
//! [`Controlled<F>`] adds it to any force `F`: `divergence_hourglass` is the paper's divergence
//! with it, `adjoint_hourglass` the adjoint force with it (docs/decisions.md, "The paper's force
//! stable on bodies").
//!
//! `α` = [`ALPHA`]: the checkerboard then loses about 12% per step per axis at C = 0.3; AB2
//! stays stable for `α < 1 / (D C · 4)`.

use std::marker::PhantomData;

use super::adjoint::Adjoint;
use super::divergence::Divergence;
use super::{AdjointScratch, CellInputs, MarkerInputs, StressForceKind};
use crate::extension::CellStatus;
use crate::flux::PaddedField;
use crate::mesh::Vector;

/// The control's strength (dimensionless; its rate on the checkerboard is `4 α c / h`).
pub const ALPHA: f64 = 0.1;

/// Force `F` with the null-mode control added.
pub struct Controlled<F>(PhantomData<F>);

/// The paper's divergence with the null-mode control.
pub type DivergenceHourglass = Controlled<Divergence>;

/// The adjoint force with the null-mode control.
pub type AdjointHourglass = Controlled<Adjoint>;

impl<F: StressForceKind> StressForceKind for Controlled<F> {
    const READS_CELL_STRESS: bool = F::READS_CELL_STRESS;
    const MARKER_PASS: bool = F::MARKER_PASS;
    const TRANSPOSES_KERNELS: bool = F::TRANSPOSES_KERNELS;
    const VELOCITY_REACH: usize = if F::VELOCITY_REACH > 2 {
        F::VELOCITY_REACH
    } else {
        2
    };
    const CONTROLS_NULL_MODE: bool = true;

    fn prepare<const D: usize>(
        inputs: &MarkerInputs<'_, D>,
        scratch: &mut AdjointScratch<D>,
        force: &mut Vec<Vector<D>>,
    ) {
        F::prepare(inputs, scratch, force);
    }

    #[inline(always)]
    fn at<const D: usize, V: PaddedField<Vector<D>> + ?Sized>(
        cell: &CellInputs<'_, D>,
        p: usize,
        v: &V,
    ) -> Vector<D> {
        let mut f = F::at(cell, p, v);
        let solid = |q: usize| cell.status[q] == CellStatus::Solid;
        if !solid(p) {
            return f;
        }
        // w_j along axis with stride s, zero unless j − s, j, j + s are solid.
        let w = |j: usize, s: usize| -> Vector<D> {
            if solid(j - s) && solid(j) && solid(j + s) {
                (v.at(j + s) + v.at(j - s) - v.at(j) * 2.0) * (ALPHA * cell.rho[j] * cell.c[j])
            } else {
                Vector::<D>::zeros()
            }
        };
        for a in 0..D {
            let s = cell.mesh.stride[a];
            let d2w = w(p + s, s) + w(p - s, s) - w(p, s) * 2.0;
            f -= d2w * (0.25 / cell.mesh.h[a]);
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{Mesh, Tensor, GHOST};

    /// A 2D mesh whose interior is solid except a void rim one cell deep on every side (so the
    /// truncated stencils near a surface are exercised), ρ c varying per cell, and the force of
    /// velocity `v` with zero stress.
    fn force_of(
        v: impl FnMut([usize; 2], [f64; 2]) -> Vector<2>,
    ) -> (Mesh<2>, Vec<Vector<2>>, Vec<Vector<2>>) {
        force_of_with::<DivergenceHourglass>(&[], v)
    }

    /// [`force_of`] for force `F`, whose marker pass left `marker_force` (N per padded cell).
    fn force_of_with<F: StressForceKind>(
        marker_force: &[Vector<2>],
        mut v: impl FnMut([usize; 2], [f64; 2]) -> Vector<2>,
    ) -> (Mesh<2>, Vec<Vector<2>>, Vec<Vector<2>>) {
        let mesh = Mesh::<2>::new([12, 9], Vector::<2>::zeros(), Vector::<2>::new(0.1, 0.07));
        let mut status = vec![CellStatus::Void; mesh.len_pad];
        let (mut rho, mut c) = (vec![0.0; mesh.len_pad], vec![0.0; mesh.len_pad]);
        let mut vel = vec![Vector::<2>::zeros(); mesh.len_pad];
        for p in mesh.interior_cells() {
            let idx = mesh.unravel(p);
            let i = [idx[0] - GHOST, idx[1] - GHOST];
            if i[0] > 0 && i[0] < 11 && i[1] > 0 && i[1] < 8 {
                status[p] = CellStatus::Solid;
                rho[p] = 900.0 + 10.0 * (i[0] * 3 + i[1]) as f64;
                c[p] = 40.0 + (i[0] + 2 * i[1]) as f64;
                let x = mesh.centre_of(p);
                vel[p] = v(i, [x[0], x[1]]);
            }
        }
        let sigma = vec![Tensor::<2>::zeros(); mesh.len_pad];
        let cell = CellInputs {
            mesh: &mesh,
            sigma: &sigma,
            rho: &rho,
            c: &c,
            status: &status,
            force: marker_force,
            inv_vc: 1.0 / mesh.cell_volume(),
        };
        let f: Vec<Vector<2>> = (0..mesh.len_pad)
            .map(|p| {
                if mesh.interior_cells().any(|q| q == p) {
                    F::at(&cell, p, &vel[..])
                } else {
                    Vector::<2>::zeros()
                }
            })
            .collect();
        (mesh, vel, f)
    }

    /// It only dissipates and conserves momentum, for any velocity: `Σ v·f < 0`, `Σ f = 0`.
    #[test]
    fn the_control_dissipates_and_conserves_momentum() {
        let mut seed = 11u64;
        let (_, vel, f) = force_of(|_, _| {
            let mut r = || {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            Vector::<2>::new(r(), r())
        });
        let power: f64 = vel.iter().zip(&f).map(|(v, f)| v.dot(f)).sum();
        let total: Vector<2> = f.iter().sum();
        let scale: f64 = f.iter().map(|f| f.norm()).sum();
        assert!(power < 0.0, "Σ v·f = {power}");
        assert!(
            total.norm() < 1e-12 * scale,
            "Σ f = {total} against Σ |f| = {scale}"
        );
    }

    /// A linear velocity field (rigid rotation, pure bending across a thickness) costs nothing.
    #[test]
    fn a_linear_field_is_left_alone() {
        let (_, _, f) =
            force_of(|_, x| Vector::<2>::new(3.0 * x[1] - 1.0, -2.0 * x[0] + 0.5 * x[1]));
        let worst = f.iter().map(|f| f.norm()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "largest force {worst}");
    }

    /// The checkerboard decays at `4 α c / h` per axis, in a cell two cells from any surface
    /// (with uniform ρ c there the rate is exact; here ρ c varies, so within 25%).
    #[test]
    fn the_checkerboard_decays_at_its_rate() {
        let (mesh, vel, f) = force_of(|i, _| {
            let s = if (i[0] + i[1]) % 2 == 0 { 1.0 } else { -1.0 };
            Vector::<2>::new(s, 0.0)
        });
        let q = mesh.padded(mesh.compact([5, 4]));
        let (rho, c) = (900.0 + 10.0 * 19.0, 40.0 + 13.0);
        // Rate of v_x: f_x / (ρ v_x); both axes see the checkerboard.
        let rate = -f[q][0] / (rho * vel[q][0]);
        let expected = 4.0 * ALPHA * c * (1.0 / mesh.h[0] + 1.0 / mesh.h[1]);
        assert!(
            (rate / expected - 1.0).abs() < 0.25,
            "rate {rate} against {expected}"
        );
    }

    /// The control is added to the adjoint force as it is to the divergence: with the marker
    /// pass's force `g`, `adjoint_hourglass` is `g / V_c` plus the same control.
    #[test]
    fn the_adjoint_takes_the_same_control() {
        let field = |i: [usize; 2], _: [f64; 2]| {
            let s = if (i[0] * 7 + i[1] * 3) % 5 < 2 {
                1.0
            } else {
                -0.5
            };
            Vector::<2>::new(s, 0.3 * s + 0.01 * i[0] as f64)
        };
        let (mesh, _, control) = force_of(field);
        let g: Vec<Vector<2>> = (0..mesh.len_pad)
            .map(|p| Vector::<2>::new(1e-3 * p as f64, -2e-3 * (p % 7) as f64))
            .collect();
        let (_, _, plain) = force_of_with::<Adjoint>(&g, field);
        let (_, _, with) = force_of_with::<AdjointHourglass>(&g, field);
        let scale = control.iter().map(|f| f.norm()).fold(0.0, f64::max);
        assert!(scale > 0.0);
        for p in mesh.interior_cells() {
            let d = (with[p] - plain[p] - control[p]).norm();
            assert!(d <= 1e-12 * scale, "cell {p}: {d} against {scale}");
        }
    }
}
