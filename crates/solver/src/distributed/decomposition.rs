//! The Cartesian grid of ranks, the halo depth a step needs, and the values per cell and per
//! marker an exchange sends (the communication model).

use super::*;
use crate::scene::ValidScene;
use crate::simulation::step_schedule;

/// The halo depth (cells) a step needs, so that what the cut faces get wrong (the transfer
/// misses the markers beyond them, the ghosts beyond them are outflow copies) never reaches an
/// owned cell before the halo is refreshed. The halo is refreshed after each phase with one
/// (`Phase::halo`, the step's schedule), so
/// the depth is the deepest single phase's stencil: the transfer's neighbour blocks
/// (`transfer::block_reach`), the band's classification and the extension into it (its
/// layers, `extension::band_layers`: 2, or 3 for the B-spline kernel read at a path's
/// midpoint), the residual's reconstruction (2), the gradient and its extension (1 + the
/// layers); the markers that may enter the owned cells (within one cell of them at C ≤ 1)
/// interpolate within one cell more (`verlet`: at their path's midpoint, half a cell on), from
/// refreshed fields. `tests/distributed.rs` finds the results differ with a shallower halo; with
/// the third band layer and the old depth of 3, `scripts/mpi-check`'s `ball_2d_verlet_adjoint`
/// on 4 ranks differed from the single process by 2.4e-17 of its largest value.
pub fn halo_depth<const D: usize>(scene: &ValidScene<D>) -> usize {
    let layers = crate::extension::scheme_band_layers(&scene.scheme);
    crate::transfer::block_reach(scene).max(1 + layers)
}

/// Values (`f64`, 8 bytes each) the halo refreshes of one step send per halo cell, all of them
/// together: each phase's of the step's schedule ([`crate::simulation::Halo::values`]). `ab2`:
/// after the transfer ρ, σ (D²), c, status and marker proximity, after the classification the
/// status, the velocity (D) and the carried density (`mesh_density` only) after the update, the
/// velocity after the boundaries, ∇v (D², or the kernels' velocity, D) after the gradient.
/// `verlet`: after the half kick the half-step and the predicted velocity and the carried
/// density, the velocity after the boundaries, the gradient's, the closing transfer's and
/// classification's, the velocity after the boundaries, after the second kick and after the
/// boundaries again. A `verlet` step whose mesh fields are not current (the first) adds an
/// opening transfer's ([`opening_transfer_values`]).
pub fn stage_values(dimension: usize, scheme: &crate::scene::SchemeOptions) -> usize {
    halo_values(
        step_schedule(scheme.time_integrator, true, false),
        dimension,
        scheme,
    )
}

/// What the halo refreshes after the phases of `phases` send per halo cell.
fn halo_values(
    phases: &[crate::simulation::Phase],
    dimension: usize,
    scheme: &crate::scene::SchemeOptions,
) -> usize {
    phases
        .iter()
        .filter_map(|p| p.halo())
        .map(|h| h.values(dimension, scheme))
        .sum()
}

/// Values per halo cell a `verlet` step starting without current mesh fields adds to
/// [`stage_values`]: its opening transfer's and classification's.
pub fn opening_transfer_values(dimension: usize) -> usize {
    let scheme = crate::scene::SchemeOptions {
        time_integrator: TimeIntegrator::Verlet,
        ..Default::default()
    };
    let all = halo_values(
        step_schedule(TimeIntegrator::Verlet, true, true),
        dimension,
        &scheme,
    );
    all - stage_values(dimension, &scheme)
}

/// Exchanges (each one message per neighbour) a step makes: its schedule's halo refreshes, the
/// markers' among them (`ab2` 6, `verlet` 9, 11 on a step with an opening transfer).
pub fn exchanges_per_step(integrator: TimeIntegrator) -> usize {
    step_schedule(integrator, true, false)
        .iter()
        .filter(|p| p.halo().is_some())
        .count()
}

/// Values (`f64`, 8 bytes each) the first exchange sends per halo cell under `scheme`, the state
/// a step carries in a cell: velocity (D),
/// ρ, σ (D²), c, status, marker proximity, the carried density (`mesh_density` only) and the AB2
/// history (1 + D for the conservative handlings, D for the velocity forms, none under `verlet`).
pub fn cell_values(dimension: usize, scheme: &crate::scene::SchemeOptions) -> usize {
    let d = dimension;
    let history = match (
        scheme.time_integrator.traits().carries_history,
        scheme.density.is_conservative(),
    ) {
        (false, _) => 0,
        (true, true) => 1 + d,
        (true, false) => d,
    };
    let carried = usize::from(scheme.density.carries_density());
    d + 1 + d * d + 1 + 1 + 1 + carried + history
}

/// Values (`f64`) the exchange sends per ghost or migrating marker, its independent state: x and
/// X (D each), F (9), V0 and the material. The receiver computes the rest from F as the marker
/// update does (the current volume J V0, ρ, σ and c: `Markers::push`), the same bytes.
pub fn marker_values(dimension: usize) -> usize {
    2 * dimension + 9 + 2
}

/// Values (`f64`) of a marker's record in a state image, its whole state: x and X (D each), F
/// (9), V0, the current volume, the material, ρ, σ (D²) and c.
pub fn record_values(dimension: usize) -> usize {
    2 * dimension + 9 + 5 + dimension * dimension
}

/// How the ranks split the mesh: `dims[a]` slabs along axis `a` (rank `r` at grid coordinates
/// `r = c0 + dims0 (c1 + dims1 c2)`), with `halo` cells of halo.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Decomposition<const D: usize> {
    /// Ranks along each axis.
    pub dims: [usize; D],
    /// Halo depth (cells).
    pub halo: usize,
}

impl<const D: usize> Decomposition<D> {
    /// The grid for `ranks` ranks: each prime factor of `ranks` (largest first) cuts the axis
    /// whose parts are then longest, a non-periodic axis whenever one has parts at least as
    /// long as `2 halo` after the cut (bitwise results, see the module doc), so that every part
    /// keeps at least `halo` cells along a cut axis. An error when the mesh is too small.
    pub fn new(
        cells: [usize; D],
        periodic: [bool; D],
        ranks: usize,
        halo: usize,
    ) -> Result<Self, DistributedError> {
        if ranks == 0 {
            return Err(DistributedError::NoRanks);
        }
        let mut primes = Vec::new();
        let mut m = ranks;
        let mut f = 2;
        while m > 1 {
            while m.is_multiple_of(f) {
                primes.push(f);
                m /= f;
            }
            f += 1;
        }
        primes.reverse();
        let mut dims = [1usize; D];
        for p in primes {
            let part = |a: usize| cells[a] / (dims[a] * p);
            let longest = |pred: &dyn Fn(usize) -> bool| {
                (0..D)
                    .filter(|&a| pred(a))
                    .max_by_key(|&a| (part(a), a))
                    .filter(|&a| part(a) >= halo.max(1))
            };
            let axis = longest(&|a| !periodic[a] && part(a) >= 2 * halo)
                .or_else(|| longest(&|_| true))
                .ok_or_else(|| DistributedError::MeshTooSmall {
                    cells: cells.to_vec(),
                    ranks,
                    halo,
                })?;
            dims[axis] *= p;
        }
        Ok(Self { dims, halo })
    }

    /// Grid coordinates of `rank`.
    pub(super) fn coords(&self, rank: usize) -> [usize; D] {
        let mut rem = rank;
        std::array::from_fn(|a| {
            let c = rem % self.dims[a];
            rem /= self.dims[a];
            c
        })
    }

    /// Rank at grid coordinates `c`.
    pub(super) fn rank_of(&self, c: [usize; D]) -> usize {
        let (mut r, mut s) = (0, 1);
        for a in 0..D {
            r += c[a] * s;
            s *= self.dims[a];
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The grid: prime factors largest first onto the longest parts, non-periodic axes first
    /// while their parts stay at least 2H long, and a clear error when parts would be shorter
    /// than the halo.
    #[test]
    fn decomposition_cuts_long_non_periodic_axes_first() {
        let grid = |cells, periodic, ranks| Decomposition::<2>::new(cells, periodic, ranks, 13);
        assert_eq!(grid([64, 48], [false; 2], 2).unwrap().dims, [2, 1]);
        assert_eq!(grid([64, 64], [false; 2], 4).unwrap().dims, [2, 2]);
        assert_eq!(grid([64, 64], [false; 2], 1).unwrap().dims, [1, 1]);
        // x periodic: y is cut though x is longer.
        assert_eq!(grid([96, 64], [true, false], 2).unwrap().dims, [1, 2]);
        // y's parts would be shorter than 2H: the periodic x is cut instead.
        assert_eq!(grid([96, 40], [true, false], 2).unwrap().dims, [2, 1]);
        assert_eq!(grid([96, 96], [false; 2], 6).unwrap().dims, [2, 3]);
        let e = grid([20, 20], [false; 2], 4).unwrap_err().to_string();
        assert!(
            e.contains("too small for 4 ranks") && e.contains("13 cells"),
            "{e}"
        );
        assert_eq!(
            grid([64, 64], [false; 2], 0).unwrap_err(),
            DistributedError::NoRanks
        );
        let d = Decomposition::<3> {
            dims: [2, 3, 2],
            halo: 1,
        };
        for r in 0..12 {
            assert_eq!(d.rank_of(d.coords(r)), r);
        }
    }
}
