//! The paper's time integrator (`time_integrator: ab2`): its type, its schedule (the step's
//! phases in order) and its update (steps 3–4).

use rayon::prelude::*;

use crate::active::ActiveCells;
use crate::density::{recover_velocity, DensityRule, WithDensity};
use crate::extension::CellStatus;
use crate::mesh::{Mesh, Vector};
use crate::scene::BodyForce;
use crate::time_integration::{ab2_update, Ab2, Ab2History, HistoryCell};

use super::integrator::TimeIntegratorKind;
use super::iterate::{for_active_in_units, unit_cells, unit_chunks_or_dummy};
use super::schedule::{At, Phase};
use super::scratch::UpdateScratch;
use super::{MeshFields, Setup, Simulation};

/// `time_integrator: ab2`, the paper's: Adams–Bashforth 2 on the residual with each cell's
/// previous residual kept, Euler on the body force, the markers moved with `v^{n+1}`.
pub(super) struct Ab2Step;

impl TimeIntegratorKind for Ab2Step {
    const NAME: &'static str = "ab2";
    const CARRIES_HISTORY: bool = true;
    const HALF_STEP_STATE: bool = false;
    const MIDPOINT_PATH: bool = false;
    const FUSES_UPDATE: bool = true;
    const HOLDS_UNDAMPED_OSCILLATION: bool = false;
    const SCHEDULES: &'static [&'static [Phase]] = &[AB2, AB2_FUSED];

    fn schedule(fused: bool, _opening: bool) -> &'static [Phase] {
        if fused {
            AB2_FUSED
        } else {
            AB2
        }
    }
}

/// The `ab2` step (the paper's), its residual and update in one pass.
const AB2_FUSED: &[Phase] = &[
    Phase::Sort,
    Phase::Transfer,
    Phase::Classify,
    Phase::MeshGhosts(At::Start),
    Phase::ResidualAndUpdate,
    Phase::Damp,
    Phase::Boundaries(At::End),
    Phase::Gradient,
    Phase::MarkerUpdate,
];

/// The `ab2` step, its residual stored (1D, meshes of a few cells per axis, skipping off).
const AB2: &[Phase] = &[
    Phase::Sort,
    Phase::Transfer,
    Phase::Classify,
    Phase::MeshGhosts(At::Start),
    Phase::Residual,
    Phase::TimeUpdate,
    Phase::Damp,
    Phase::Boundaries(At::End),
    Phase::Gradient,
    Phase::MarkerUpdate,
];

impl<const D: usize> Simulation<D> {
    /// Steps 3–4: AB2 on the residual, Euler on the body force, the density handling's new
    /// velocity into `v` in place (every cell reads only its own velocity) and the carried
    /// density into `rho_carried`; the history takes the current residual. The density handling
    /// is dispatched here, once.
    pub(super) fn time_update(&mut self, t: f64, dt: f64) {
        struct Job<'s, const D: usize> {
            sim: &'s mut Simulation<D>,
            t: f64,
            dt: f64,
        }
        impl<const D: usize> WithDensity for Job<'_, D> {
            type Output = ();
            fn run<Rho: DensityRule>(self) {
                self.sim.time_update_by::<Rho>(self.t, self.dt);
            }
        }
        let density = self.setup.scene.scheme.density;
        density.dispatch(Job { sim: self, t, dt });
    }

    fn time_update_by<Rho: DensityRule>(&mut self, t: f64, dt: f64) {
        let kept = !matches!(self.state.ab2_history, Ab2History::None);
        let cell = CellUpdate::<D, Rho>::new(
            &self.setup,
            &self.fields,
            kept.then_some(self.state.dt_prev).flatten(),
            kept,
            t,
            dt,
        );
        let active = &self.scratch.band.extension.active;
        let residual = &self.scratch.residual.values;
        let (v, carried) = (&mut self.state.v, &mut self.state.rho_carried);
        let update = &mut self.scratch.update;
        match <Rho::History<D> as HistoryCell<D>>::cells(&mut self.state.ab2_history) {
            Some(h) => update.ab2(&cell, active, residual, v, carried, h),
            // `verlet` steps never come here; `run_phase(TimeUpdate)` may: Euler, no history
            // (and a per-unit dummy allocated for it).
            None => {
                assert!(!kept, "the AB2 history is of the density handling's kind");
                let mut none = vec![Rho::History::<D>::zero(); cell.mesh.interior_units().count];
                update.ab2(&cell, active, residual, v, carried, &mut none)
            }
        }
    }
}

impl<const D: usize> UpdateScratch<D> {
    /// Steps 3–4 over the active cells, unit by unit: `v` and `carried` (the carried density,
    /// empty outside `mesh_density`) in place from the residual; the history, one cell per
    /// compact cell when kept (`cell.keep`), else one per unit that nothing reads.
    fn ab2<Rho: DensityRule, H: HistoryCell<D>>(
        &mut self,
        cell: &CellUpdate<'_, D, Rho>,
        active: &ActiveCells,
        residual: &[(f64, Vector<D>)],
        v: &mut [Vector<D>],
        carried: &mut [f64],
        history: &mut [H],
    ) {
        let (mesh, keep) = (cell.mesh, cell.keep);
        let cu = unit_cells(mesh);
        let compact = unit_chunks_or_dummy(mesh, carried, &mut self.unit_dummy)
            .zip(history.par_chunks_mut(if keep { cu } else { 1 }));
        for_active_in_units(mesh, active, v, compact, |v_unit, chunks, c| {
            let (rho_unit, h_unit) = chunks;
            // The dummy chunks hold one value per unit: sinks stand in for them.
            let (mut h_sink, mut c_sink) = (H::zero(), 0.0);
            let h = if keep { &mut h_unit[c.kc] } else { &mut h_sink };
            let carried = if Rho::CARRIES_DENSITY {
                &mut rho_unit[c.kc]
            } else {
                &mut c_sink
            };
            let v_cell = &mut v_unit[c.q];
            *v_cell = cell.apply(mesh.padded(c.k), v_cell, residual[c.k], h, carried);
        });
    }
}

/// Steps 3–4 of one cell under density rule `Rho`: what they read besides the cell's own
/// velocity, residual and history.
pub(super) struct CellUpdate<'a, const D: usize, Rho> {
    mesh: &'a Mesh<D>,
    rho: &'a [f64],
    status: &'a [CellStatus],
    ab: Ab2,
    keep: bool,
    t: f64,
    dt: f64,
    body_force: &'a BodyForce<D>,
    wrap: &'a [bool; D],
    rule: std::marker::PhantomData<fn() -> Rho>,
}

impl<'a, const D: usize, Rho: DensityRule> CellUpdate<'a, D, Rho> {
    /// What one cell's time update reads ([`CellUpdate::apply`]): AB2 weights from `dt` and the
    /// previous step's `dt_prev` (Euler without it), the history taking the residual if `keep`.
    pub(super) fn new(
        setup: &'a Setup<D>,
        fields: &'a MeshFields<D>,
        dt_prev: Option<f64>,
        keep: bool,
        t: f64,
        dt: f64,
    ) -> Self {
        CellUpdate {
            mesh: &setup.mesh,
            rho: &fields.rho,
            status: &fields.status,
            ab: Ab2::new(dt, dt_prev),
            keep,
            t,
            dt,
            body_force: &setup.scene.body_force,
            wrap: &setup.field_wrap,
            rule: std::marker::PhantomData,
        }
    }

    /// The new velocity of padded cell `p` from its velocity `v_n` and residual `res` (the
    /// advection part in conservative form): AB2 with the history `h` (which takes this step's
    /// residual when kept), Euler on the body force; the carried density takes ρ* under
    /// `mesh_density`. Without a mesh mass equation (the velocity-form handlings) ρ* is not
    /// formed: only ρ^n divides. `v_n` comes back where the cell is not solid or a divisor is
    /// not positive.
    #[inline(always)]
    pub(super) fn apply<H: HistoryCell<D>>(
        &self,
        p: usize,
        v_n: &Vector<D>,
        res: (f64, Vector<D>),
        h: &mut H,
        carried: &mut f64,
    ) -> Vector<D> {
        let r = &(res.0, Rho::momentum_residual(v_n, res.0, &res.1));
        let rp = if self.keep {
            let rp = h.get();
            h.set(r);
            rp
        } else {
            (0.0, Vector::<D>::zeros())
        };
        let b = match self.body_force {
            BodyForce::None => None,
            BodyForce::Uniform(b) => Some(*b),
            BodyForce::Field(f) => Some(f(&self.mesh.centre_wrapped(p, self.wrap), self.t)),
        };
        let rho_n = self.rho[p];
        let u = ab2_update::<Rho, D>(self.ab, self.dt, rho_n, v_n, r, &rp, b);
        if Rho::CARRIES_DENSITY {
            *carried = u.rho_star;
        }
        if self.status[p] == CellStatus::Solid && u.divisor_ok {
            recover_velocity::<Rho, D>(rho_n, u.rho_star, &u.m_star)
        } else {
            *v_n
        }
    }
}
