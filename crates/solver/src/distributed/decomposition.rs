//! The Cartesian grid of ranks, the halo depth a step needs, and the values per cell and per
//! marker an exchange sends (the communication model).

use super::*;

/// The halo depth (cells) a step needs: the longest chain of stencils a step applies, so that
/// what the cut faces get wrong (the transfer misses the markers beyond them, the ghosts beyond
/// them are outflow copies) never reaches an owned cell before the exchange. In cells from the
/// cut: the transfer's neighbour blocks (`transfer_reach`), the void band's classification (2),
/// the reconstruction of the residual (2), the velocity extension into the band (2), the
/// gradient and its extension (1 + 2), the markers' interpolation stencil (1) and their motion
/// within the step (under one cell at C ≤ 1). `verlet` starts from exchanged mesh fields but adds
/// a second residual after its drift: residual (2), extension (2), gradient (3), markers (2),
/// transfer, band (2), residual (2), extension (2). `tests/distributed.rs` finds the results
/// differ with a shallower halo.
pub fn halo_depth(integrator: TimeIntegrator, transfer_reach: usize) -> usize {
    match integrator {
        TimeIntegrator::Ab2 => transfer_reach + 2 + 2 + 2 + 3 + 2,
        TimeIntegrator::Verlet => 2 + 2 + 3 + 2 + transfer_reach + 2 + 2 + 2,
    }
}

/// Values (`f64`, 8 bytes each) the exchange sends per halo cell under `scheme`: velocity (D),
/// ρ, σ (D²), c, status, marker proximity, the carried density (`mesh_density` only) and the AB2
/// history (1 + D for the conservative handlings, D for the velocity forms, none under `verlet`).
pub fn cell_values(dimension: usize, scheme: &crate::scene::SchemeOptions) -> usize {
    let d = dimension;
    let history = match (scheme.time_integrator, scheme.density.is_conservative()) {
        (TimeIntegrator::Verlet, _) => 0,
        (TimeIntegrator::Ab2, true) => 1 + d,
        (TimeIntegrator::Ab2, false) => d,
    };
    let carried = usize::from(scheme.density == crate::scene::DensityHandling::MeshDensity);
    d + 1 + d * d + 1 + 1 + 1 + carried + history
}

/// Values (`f64`) the exchange sends per ghost or migrating marker: x and X (D each), F (9), V0,
/// the current volume, the material, ρ, σ (D²) and c.
pub fn marker_values(dimension: usize) -> usize {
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
    ) -> Result<Self, String> {
        if ranks == 0 {
            return Err("a distributed run needs at least one rank".into());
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
                .ok_or_else(|| {
                    format!(
                        "the mesh ({cells:?} cells) is too small for {ranks} ranks: every part \
                         needs at least {halo} cells (the halo depth) along a cut axis"
                    )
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
        let e = grid([20, 20], [false; 2], 4).unwrap_err();
        assert!(
            e.contains("too small for 4 ranks") && e.contains("13 cells"),
            "{e}"
        );
        assert!(grid([64, 64], [false; 2], 0).is_err());
        let d = Decomposition::<3> {
            dims: [2, 3, 2],
            halo: 1,
        };
        for r in 0..12 {
            assert_eq!(d.rank_of(d.coords(r)), r);
        }
    }
}
