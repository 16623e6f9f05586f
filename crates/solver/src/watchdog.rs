//! A run watches its own invariants at every output record: the markers' mass budget (what
//! entered and left through the faces included), the mesh's mass against the markers', the total
//! energy where its budget is closed, and the range of J. Past a stop tolerance the run stops
//! like a divergence ([`SolverError::InvariantBroken`], with what, when and the tolerance); past
//! a warning tolerance it records a warning; the worst value of each invariant is kept for the
//! run's summary ([`Watchdog::worst`]).
//!
//! The tolerances are set from the worst values the built-in suites and scenes reach, with a
//! margin (`docs/invariants.md` has the measurements); they catch a run that has gone wrong
//! while its numbers stay finite.

use serde::Serialize;

use crate::diagnostics::Diagnostics;
use crate::error::SolverError;

/// A warning and a stop level for one invariant (the invariant's own units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Tolerance {
    /// Past this, a warning.
    pub warn: f64,
    /// Past this, the run stops.
    pub stop: f64,
}

/// `|M(t) − M(0) − inflow + outflow| / M(0)` of the markers: exact to rounding (a marker
/// carries its mass), so anything beyond a few hundred roundings is a lost or doubled marker.
pub const MARKER_MASS: Tolerance = Tolerance {
    warn: 1e-10,
    stop: 1e-8,
};

/// `|M_mesh / M_markers − 1|`: the transfer's mass against the markers' (not exact: the mesh
/// mass is a reconstruction, smeared over the partly filled cells of a free surface).
pub const MESH_MASS: Tolerance = Tolerance {
    warn: 0.1,
    stop: 0.3,
};

/// `(E(t) − E(0)) / max(K + W)` with E = kinetic + strain + potential of a uniform body force,
/// where the budget is closed (walls and periodic faces, fixed regions, no body-force field): the
/// exact motion keeps E, the scheme's dissipation lowers it, and growth is an instability.
pub const ENERGY_GROWTH: Tolerance = Tolerance {
    warn: 0.05,
    stop: 0.5,
};

/// The smallest J = det F: a hyperelastic solid compressed to a tenth of its volume is past any
/// law in [`crate::material`] being a model of it (warning), to a hundredth is a broken run.
pub const MIN_J: Tolerance = Tolerance {
    warn: 0.1,
    stop: 0.01,
};

/// The largest J, the same in expansion.
pub const MAX_J: Tolerance = Tolerance {
    warn: 10.0,
    stop: 100.0,
};

/// The worst value each invariant reached (NaN where not checked).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Worst {
    /// Largest marker mass budget error (relative).
    pub marker_mass: f64,
    /// Largest mesh-against-marker mass gap (relative).
    pub mesh_mass: f64,
    /// Largest energy growth over the largest mechanical energy (NaN: budget not closed).
    pub energy_growth: f64,
    /// Smallest J.
    pub min_j: f64,
    /// Largest J.
    pub max_j: f64,
}

impl Default for Worst {
    fn default() -> Self {
        Self {
            marker_mass: 0.0,
            mesh_mass: 0.0,
            energy_growth: f64::NAN,
            min_j: f64::INFINITY,
            max_j: f64::NEG_INFINITY,
        }
    }
}

/// The watch over one run's records.
#[derive(Clone, Debug, Default)]
pub struct Watchdog {
    first: Option<Diagnostics>,
    /// Whether the energy budget is closed (see [`ENERGY_GROWTH`]).
    energy_closed: bool,
    /// Whether the mesh mass reconstructs the markers' (not under `incompressible`, which
    /// holds the mesh density at ρ0 whatever the markers' J, nor under `mesh_density`, which
    /// carries a density of its own on the mesh: their mesh mass is not the markers').
    mesh_mass_checked: bool,
    /// Whether a stop level only warns (`output.invariants: warn`).
    warn_only: bool,
    /// Largest kinetic + strain energy so far.
    mechanical_max: f64,
    worst: Worst,
    warnings: Vec<String>,
}

impl Watchdog {
    /// A watch; `energy_closed` when no face, region or body-force field does work on the body,
    /// `mesh_mass_checked` when the mesh density is a reconstruction of the markers'.
    pub fn new(energy_closed: bool, mesh_mass_checked: bool) -> Self {
        Self {
            energy_closed,
            mesh_mass_checked,
            ..Self::default()
        }
    }

    /// Past a stop level, only a warning (`output.invariants: warn`).
    pub fn warn_only(mut self) -> Self {
        self.warn_only = true;
        self
    }

    /// The worst values so far.
    pub fn worst(&self) -> Worst {
        self.worst
    }

    /// The warnings so far (one per invariant, the first time it passed its warning level).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Checks one record; an error past a stop tolerance. The first record (t = 0) is the
    /// reference: its values count towards the worst ones, and it is not checked (a scene whose
    /// start is already past a tolerance stops at its first output).
    pub fn observe(&mut self, d: &Diagnostics) -> Result<(), SolverError> {
        let is_first = self.first.is_none();
        let first = self.first.get_or_insert_with(|| d.clone()).clone();
        let m0 = first.marker_mass;
        let checks = [
            (
                "marker mass budget |M - M(0) - inflow + outflow| / M(0)",
                if m0 > 0.0 {
                    (d.marker_mass - m0 - d.inflow_mass + d.outflow_mass).abs() / m0
                } else {
                    0.0
                },
                MARKER_MASS,
                true,
            ),
            (
                "mesh mass against the markers' |M_mesh / M_markers - 1|",
                if d.marker_mass > 0.0 && self.mesh_mass_checked {
                    (d.mesh_mass / d.marker_mass - 1.0).abs()
                } else {
                    0.0
                },
                MESH_MASS,
                true,
            ),
            ("smallest J", d.min_j, MIN_J, false),
            ("largest J", d.max_j, MAX_J, true),
        ];
        self.mechanical_max = self.mechanical_max.max(d.kinetic_energy + d.strain_energy);
        let total = |r: &Diagnostics| r.kinetic_energy + r.strain_energy + r.potential_energy;
        let growth = (self.energy_closed && self.mechanical_max > 0.0)
            .then(|| (total(d) - total(&first)) / self.mechanical_max)
            .filter(|g| g.is_finite());
        if let Some(g) = growth {
            self.worst.energy_growth = if self.worst.energy_growth.is_nan() {
                g
            } else {
                self.worst.energy_growth.max(g)
            };
        }
        self.worst.marker_mass = self.worst.marker_mass.max(checks[0].1);
        self.worst.mesh_mass = self.worst.mesh_mass.max(checks[1].1);
        self.worst.min_j = self.worst.min_j.min(d.min_j);
        self.worst.max_j = self.worst.max_j.max(d.max_j);
        let energy = growth.map(|g| {
            (
                "energy growth (E - E(0)) / max(kinetic + strain)",
                g,
                ENERGY_GROWTH,
                true,
            )
        });
        if is_first {
            return Ok(());
        }
        for (what, value, tol, above) in checks.into_iter().chain(energy) {
            // `above`: the invariant is bad when large (else when small, J's lower end).
            let past = |limit: f64| if above { value > limit } else { value < limit };
            if past(tol.stop) && self.warn_only {
                if !self
                    .warnings
                    .iter()
                    .any(|w| w.starts_with(what) && w.contains("STOP"))
                {
                    self.warnings.push(format!(
                        "{what} = {value:.3e} at step {}, t = {:.6e} s: past the STOP level {:e} (output.invariants: warn lets the run go on)",
                        d.step, d.time, tol.stop
                    ));
                }
                continue;
            }
            if past(tol.stop) {
                return Err(SolverError::InvariantBroken {
                    step: d.step,
                    time: d.time,
                    invariant: what,
                    value,
                    tolerance: tol.stop,
                    at: String::new(),
                });
            }
            if past(tol.warn) && !self.warnings.iter().any(|w| w.starts_with(what)) {
                self.warnings.push(format!(
                    "{what} = {value:.3e} at step {}, t = {:.6e} s (warning level {:e}, stop level {:e})",
                    d.step, d.time, tol.warn, tol.stop
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(step: u64, mesh_mass: f64, energy: [f64; 3], min_j: f64) -> Diagnostics {
        Diagnostics {
            step,
            time: step as f64 * 1e-3,
            dt: 1e-3,
            markers: 100,
            marker_mass: 1.0,
            mesh_mass,
            momentum: vec![0.0, 0.0],
            kinetic_energy: energy[0],
            strain_energy: energy[1],
            potential_energy: energy[2],
            min_j,
            max_j: 1.0,
            max_speed: 0.0,
            inflow_mass: 0.0,
            outflow_mass: 0.0,
        }
    }

    /// A clean run trips nothing and keeps its worst values; a mesh mass 85% over the
    /// markers', J at 2.5e-5 and an energy that doubles each stop the run, naming the
    /// invariant; a J of 0.05 only warns, once. An open budget checks no energy.
    #[test]
    fn trips_at_the_stop_levels_and_warns_below() {
        let mut w = Watchdog::new(true, true);
        w.observe(&record(0, 1.0, [0.0, 0.0, 0.0], 1.0)).unwrap();
        w.observe(&record(1, 1.02, [1.0, 1.0, -2.0], 0.99)).unwrap();
        assert_eq!(w.worst().min_j, 0.99);
        assert!((w.worst().mesh_mass - 0.02).abs() < 1e-12);
        assert!(w.worst().energy_growth.abs() < 1e-12);
        assert!(w.warnings().is_empty());
        for _ in 0..2 {
            w.observe(&record(2, 1.0, [1.0, 1.0, -2.0], 0.05)).unwrap();
        }
        assert_eq!(w.warnings().len(), 1, "{:?}", w.warnings());
        assert!(w.warnings()[0].starts_with("smallest J"));
        let broken = |r: Diagnostics| {
            let mut w = w.clone();
            match w.observe(&r) {
                Err(SolverError::InvariantBroken { invariant, .. }) => invariant,
                other => panic!("{other:?}"),
            }
        };
        assert!(broken(record(3, 1.85, [1.0, 1.0, -2.0], 1.0)).starts_with("mesh mass"));
        assert!(broken(record(3, 1.0, [1.0, 1.0, -2.0], 2.5e-5)).starts_with("smallest J"));
        assert!(broken(record(3, 1.0, [3.0, 2.0, -2.0], 1.0)).starts_with("energy growth"));
        // An open budget does not check the energy.
        let mut open = Watchdog::new(false, false);
        open.observe(&record(0, 1.0, [0.0, 0.0, 0.0], 1.0)).unwrap();
        open.observe(&record(1, 1.0, [3.0, 2.0, 0.0], 1.0)).unwrap();
        assert!(open.worst().energy_growth.is_nan());
        // `warn` only warns past a stop level.
        let mut warn = Watchdog::new(true, true).warn_only();
        warn.observe(&record(0, 1.0, [0.0, 0.0, 0.0], 1.0)).unwrap();
        warn.observe(&record(1, 1.85, [1.0, 1.0, -2.0], 1.0))
            .unwrap();
        assert!(
            warn.warnings().iter().any(|w| w.contains("STOP")),
            "{:?}",
            warn.warnings()
        );
        // Nor, under `incompressible`, the mesh mass.
        open.observe(&record(2, 1.85, [3.0, 2.0, 0.0], 1.0))
            .unwrap();
        assert_eq!(open.worst().mesh_mass, 0.0);
    }
}
