//! Step 2a, advection `∇·F_i` by the Rusanov flux with piecewise-constant reconstruction
//! (paper §3(1): "Rusanov scheme [7] with piecewise constant interpolation [8]").
//!
//! For `U = (ρ, ρv)` and `F_a(U) = (ρ v_a, ρ v_a v)` the face flux between left state L and right
//! state R along axis a is `F̂ = ½(F_a(U_L) + F_a(U_R)) − ½ s (U_R − U_L)` with the signal speed
//! `s = max(|v_L,a|, |v_R,a|)` (default) or `max(|v_L,a| + c_L, |v_R,a| + c_R)`.

use crate::mesh::{Mesh, Vector};
use crate::scene::RusanovSpeed;

/// A cell state seen by the flux: density ρ (kg/m³), velocity v (m/s), P-wave speed c (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluxState<const D: usize> {
    /// ρ.
    pub rho: f64,
    /// v.
    pub v: Vector<D>,
    /// c.
    pub c: f64,
}

/// The physical flux `F_a(U) = (ρ v_a, ρ v_a v)`.
#[inline]
pub fn physical_flux<const D: usize>(axis: usize, s: &FluxState<D>) -> (f64, Vector<D>) {
    let mass = s.rho * s.v[axis];
    (mass, s.v * mass)
}

/// The Rusanov numerical flux across a face normal to `axis`, left state `l`, right state `r`.
#[inline]
pub fn rusanov<const D: usize>(
    axis: usize,
    speed: RusanovSpeed,
    l: &FluxState<D>,
    r: &FluxState<D>,
) -> (f64, Vector<D>) {
    let s = match speed {
        RusanovSpeed::Advective => l.v[axis].abs().max(r.v[axis].abs()),
        RusanovSpeed::AdvectivePlusSound => (l.v[axis].abs() + l.c).max(r.v[axis].abs() + r.c),
    };
    let (ml, pl) = physical_flux(axis, l);
    let (mr, pr) = physical_flux(axis, r);
    (
        0.5 * (ml + mr) - 0.5 * s * (r.rho - l.rho),
        (pl + pr) * 0.5 - (r.v * r.rho - l.v * l.rho) * (0.5 * s),
    )
}

/// The advection part of the residual at padded cell `p`: `−Σ_a (F̂_{a,+½} − F̂_{a,−½}) / h_a`,
/// for mass and momentum. `rho`, `v`, `c` are padded fields with ghosts filled.
#[inline]
pub fn advection_residual<const D: usize>(
    mesh: &Mesh<D>,
    p: usize,
    speed: RusanovSpeed,
    rho: &[f64],
    v: &[Vector<D>],
    c: &[f64],
) -> (f64, Vector<D>) {
    let state = |q: usize| FluxState {
        rho: rho[q],
        v: v[q],
        c: c[q],
    };
    let centre = state(p);
    let mut r_mass = 0.0;
    let mut r_mom = Vector::<D>::zeros();
    for a in 0..D {
        let s = mesh.stride[a];
        let (m_lo, p_lo) = rusanov(a, speed, &state(p - s), &centre);
        let (m_hi, p_hi) = rusanov(a, speed, &centre, &state(p + s));
        let inv_h = 1.0 / mesh.h[a];
        r_mass -= (m_hi - m_lo) * inv_h;
        r_mom -= (p_hi - p_lo) * inv_h;
    }
    (r_mass, r_mom)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Consistency: the Rusanov flux of a uniform state is exactly F(U), for either speed.
    #[test]
    fn rusanov_of_uniform_state_is_physical_flux() {
        let s = FluxState::<3> {
            rho: 1234.5,
            v: Vector::<3>::new(0.3, -1.7, 2.2),
            c: 50.0,
        };
        for speed in [RusanovSpeed::Advective, RusanovSpeed::AdvectivePlusSound] {
            for a in 0..3 {
                let (m, p) = rusanov(a, speed, &s, &s);
                let (me, pe) = physical_flux(a, &s);
                assert_eq!(m, me);
                assert_eq!(p, pe);
                assert_eq!(m, s.rho * s.v[a]);
            }
        }
    }

    /// Upwinding: for a single-signed normal velocity the mass flux is the upwind value.
    #[test]
    fn rusanov_mass_flux_is_upwind_for_advective_speed() {
        let l = FluxState::<1> {
            rho: 2.0,
            v: Vector::<1>::new(1.0),
            c: 0.0,
        };
        let r = FluxState::<1> {
            rho: 1.0,
            v: Vector::<1>::new(1.0),
            c: 0.0,
        };
        let (m, _) = rusanov(0, RusanovSpeed::Advective, &l, &r);
        assert_eq!(m, 2.0);
    }
}
