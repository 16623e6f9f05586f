//! What a part of a decomposed mesh (`crate::distributed`) exchanges and sets: its cells' state
//! on the wire, its markers, the signal speed and the combined diagnostics.

use crate::diagnostics::Diagnostics;
use crate::error::SolverError;
use crate::extension::CellStatus;
use crate::markers::Markers;
use crate::time_integration::Ab2History;

use crate::scene::{DensityHandling, MarkerKernel};

use super::{Halo, Simulation};

/// A stream of values: `put` side (pack) or `get` side (unpack).
struct Values<F>(F);

impl<F: FnMut(f64)> Values<F> {
    fn put(&mut self, x: f64) {
        (self.0)(x)
    }
    fn put_all<'a>(&mut self, xs: impl Iterator<Item = &'a f64>) {
        xs.for_each(|x| (self.0)(*x));
    }
}

impl<F: FnMut() -> f64> Values<F> {
    fn get(&mut self) -> f64 {
        (self.0)()
    }
    fn get_into<'a>(&mut self, xs: impl Iterator<Item = &'a mut f64>) {
        xs.for_each(|x| *x = (self.0)());
    }
}

impl<const D: usize> Simulation<D> {
    /// Hands the state a step carries in compact cell `k` to `put`, value by value, in a fixed
    /// order (the wire format of `crate::distributed` writes them): velocity, the last
    /// transfer's ρ, σ, c, status and marker proximity (a `verlet` step starts from them), the
    /// carried density (`mesh_density` only) and the AB2 history.
    pub(crate) fn pack_cell(&self, k: usize, put: &mut impl FnMut(f64)) {
        let mut out = Values(put);
        let p = self.setup.mesh.padded(k);
        out.put_all(self.state.v[p].iter());
        out.put(self.fields.rho[p]);
        out.put_all(self.fields.sigma[p].iter());
        out.put(self.fields.c[p]);
        out.put(self.fields.status[p].to_wire());
        out.put(f64::from(u8::from(self.fields.near[p])));
        if let Some(&rho) = self.state.rho_carried.get(k) {
            out.put(rho);
        }
        match &self.state.ab2_history {
            Ab2History::Full(h) => {
                out.put(h[k].0);
                out.put_all(h[k].1.iter());
            }
            Ab2History::Momentum(h) => out.put_all(h[k].iter()),
            Ab2History::None => {}
        }
    }

    /// Sets compact cell `k` from the values [`Simulation::pack_cell`] handed out, taken from
    /// `get` in the same order.
    pub(crate) fn unpack_cell(&mut self, k: usize, get: &mut impl FnMut() -> f64) {
        self.scratch.residual.force_current = false;
        let mut input = Values(get);
        let p = self.setup.mesh.padded(k);
        input.get_into(self.state.v[p].iter_mut());
        self.fields.rho[p] = input.get();
        input.get_into(self.fields.sigma[p].iter_mut());
        self.fields.c[p] = input.get();
        self.fields.status[p] = CellStatus::from_wire(input.get());
        self.fields.near[p] = input.get() != 0.0;
        if let Some(rho) = self.state.rho_carried.get_mut(k) {
            *rho = input.get();
        }
        match &mut self.state.ab2_history {
            Ab2History::Full(h) => {
                h[k].0 = input.get();
                input.get_into(h[k].1.iter_mut());
            }
            Ab2History::Momentum(h) => input.get_into(h[k].iter_mut()),
            Ab2History::None => {}
        }
    }

    /// Hands the fields stage `stage` of a step wrote in compact cell `k` to `put` ([`Halo`]).
    pub(crate) fn pack_halo(&self, stage: Halo, k: usize, put: &mut impl FnMut(f64)) {
        let mut out = Values(put);
        let p = self.setup.mesh.padded(k);
        match stage {
            Halo::Transferred => {
                out.put(self.fields.rho[p]);
                out.put_all(self.fields.sigma[p].iter());
                out.put(self.fields.c[p]);
                out.put(self.fields.status[p].to_wire());
                out.put(f64::from(u8::from(self.fields.near[p])));
            }
            Halo::Classified => out.put(self.fields.status[p].to_wire()),
            Halo::Updated => {
                out.put_all(self.state.v[p].iter());
                if let Some(&rho) = self.state.rho_carried.get(k) {
                    out.put(rho);
                }
            }
            Halo::HalfKicked => {
                out.put_all(self.state.v[p].iter());
                out.put_all(self.scratch.residual.values[k].1.iter());
                if let Some(&rho) = self.state.rho_carried.get(k) {
                    out.put(rho);
                }
            }
            Halo::Bounded => out.put_all(self.state.v[p].iter()),
            Halo::Gradient => match self.setup.scene.scheme.marker_kernel {
                MarkerKernel::CellCentral => out.put_all(self.scratch.markers.grad_v[p].iter()),
                _ => out.put_all(self.scratch.markers.v_kernel[p].iter()),
            },
            // The markers, not a cell's fields (`crate::distributed` sends them).
            Halo::Moved => {}
        }
    }

    /// Sets compact cell `k`'s fields of stage `stage` from the values
    /// [`Simulation::pack_halo`] handed out. The markers do not change: a force computed from
    /// them stays current.
    pub(crate) fn unpack_halo(&mut self, stage: Halo, k: usize, get: &mut impl FnMut() -> f64) {
        let mut input = Values(get);
        let p = self.setup.mesh.padded(k);
        match stage {
            Halo::Transferred => {
                self.fields.rho[p] = input.get();
                input.get_into(self.fields.sigma[p].iter_mut());
                self.fields.c[p] = input.get();
                self.fields.status[p] = CellStatus::from_wire(input.get());
                self.fields.near[p] = input.get() != 0.0;
            }
            Halo::Classified => self.fields.status[p] = CellStatus::from_wire(input.get()),
            Halo::Updated => {
                input.get_into(self.state.v[p].iter_mut());
                if let Some(rho) = self.state.rho_carried.get_mut(k) {
                    *rho = input.get();
                }
            }
            Halo::HalfKicked => {
                input.get_into(self.state.v[p].iter_mut());
                input.get_into(self.scratch.residual.values[k].1.iter_mut());
                if let Some(rho) = self.state.rho_carried.get_mut(k) {
                    *rho = input.get();
                }
            }
            Halo::Bounded => input.get_into(self.state.v[p].iter_mut()),
            Halo::Gradient => match self.setup.scene.scheme.marker_kernel {
                MarkerKernel::CellCentral => {
                    input.get_into(self.scratch.markers.grad_v[p].iter_mut())
                }
                _ => input.get_into(self.scratch.markers.v_kernel[p].iter_mut()),
            },
            Halo::Moved => {}
        }
    }

    /// The markers with what a received marker's derived state is computed from: the materials
    /// and the density handling.
    pub(crate) fn markers_to_receive(
        &mut self,
    ) -> (
        &mut Markers<D>,
        &[crate::material::Material],
        DensityHandling,
    ) {
        self.scratch.residual.force_current = false;
        (
            &mut self.state.markers,
            &self.setup.materials,
            self.setup.scene.scheme.density,
        )
    }

    /// The markers, to exchange them (then [`Simulation::resort_markers`]).
    pub(crate) fn markers_mut(&mut self) -> &mut Markers<D> {
        self.scratch.residual.force_current = false;
        &mut self.state.markers
    }

    /// Sorts the markers by cell again after an exchange changed the list.
    pub(crate) fn resort_markers(&mut self) {
        self.scratch.residual.force_current = false;
        self.state.markers.sort_by_cell(&self.setup.mesh);
    }

    /// The signal speed the next Δt is computed from (m/s).
    pub(crate) fn signal_speed(&self) -> f64 {
        self.state.signal_speed
    }

    /// Sets the signal speed (a distributed run's largest over all ranks); `initial` also sets
    /// the start value the runaway check compares with.
    pub(crate) fn set_signal_speed(&mut self, speed: f64, initial: bool) {
        self.state.signal_speed = speed;
        if initial {
            self.state.initial_signal_speed = speed;
        }
    }

    /// Records diagnostics (a distributed run's combined ones) and checks their invariants
    /// ([`crate::watchdog`]); the record is kept when one breaks.
    pub(crate) fn push_history(&mut self, d: Diagnostics) -> Result<(), SolverError> {
        let checked = self.state.watchdog.observe(&d);
        self.state.history.push(d);
        checked.map_err(|e| self.locate(e))
    }

    /// A broken invariant with where the run is worst: the marker of the extreme J, else the
    /// fastest cell (where an energy or mass error grows). A part of a distributed run names
    /// its own.
    fn locate(&self, e: SolverError) -> SolverError {
        let SolverError::InvariantBroken {
            step,
            time,
            invariant,
            value,
            tolerance,
            ..
        } = e
        else {
            return e;
        };
        let m = &self.state.markers;
        let at = if invariant.ends_with(" J") && !m.is_empty() {
            let j = |i: usize| m.F[i].determinant();
            let smallest = invariant.starts_with("smallest");
            let i = (0..m.len())
                .min_by(|&a, &b| {
                    let o = j(a).total_cmp(&j(b));
                    if smallest {
                        o
                    } else {
                        o.reverse()
                    }
                })
                .unwrap_or(0);
            format!(
                "; on marker {i} at x = {:?} (J = {:.3e})",
                m.x[i].iter().collect::<Vec<_>>(),
                j(i)
            )
        } else {
            let mesh = &self.setup.mesh;
            let speed = |k: usize| {
                if self.owns_cell(k) {
                    self.state.v[mesh.padded(k)].norm()
                } else {
                    -1.0
                }
            };
            let k = (0..mesh.num_cells())
                .max_by(|&a, &b| speed(a).total_cmp(&speed(b)).then(b.cmp(&a)))
                .unwrap_or(0);
            format!(
                "; the fastest cell {:?} at x = {:?} (|v| = {:.3e} m/s)",
                self.global_cell(k),
                mesh.centre_of(mesh.padded(k)).iter().collect::<Vec<_>>(),
                speed(k)
            )
        };
        SolverError::InvariantBroken {
            step,
            time,
            invariant,
            value,
            tolerance,
            at,
        }
    }

    /// The watchdog's worst values so far.
    pub fn invariants(&self) -> crate::watchdog::Worst {
        self.state.watchdog.worst()
    }

    /// The watchdog's warnings so far.
    pub fn invariant_warnings(&self) -> &[String] {
        self.state.watchdog.warnings()
    }

    /// Adds to the diagnostics' wall time (s).
    pub(crate) fn add_diagnostics_time(&mut self, s: f64) {
        self.timings.diagnostics += s;
    }
}
