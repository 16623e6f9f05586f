//! Step 2: the residual of every cell with solid or band, R = −∇·F + ∇·σ (the Rusanov advection
//! and the stress force), and what one cell's residual reads.

use crate::active::ActiveCells;
use crate::extension::CellStatus;
use crate::flux::{advection_residual, PaddedField, Reconstruct};
use crate::force::{CellInputs, MarkerInputs, RegionWalls, StressForceKind};
use crate::markers::Markers;
use crate::mesh::{Mesh, Vector};
use crate::scene::RusanovSpeed;

use super::iterate::for_active_cells;
use super::kinds::WithKinds;
use super::scratch::ResidualScratch;
use super::{MeshFields, Setup, Simulation};

impl<const D: usize> Simulation<D> {
    /// Step 2's preparation: a force with a pass over the markers (the adjoint) runs it, when
    /// `stress`, on the current markers and status unless its result is kept from before.
    pub(super) fn prepare_residual<F: StressForceKind>(&mut self, stress: bool) {
        let (setup, markers) = (&self.setup, &self.state.markers);
        self.scratch
            .residual
            .prepare::<F>(setup, markers, &self.fields, stress);
    }

    /// Step 2, the residual of every cell with solid or band (zero far from every marker): the
    /// Rusanov advection residual and the stress force, into the residual field (allocated here
    /// if the step does not keep one). The scheme's force and reconstruction are dispatched here,
    /// once (`kinds.rs`).
    pub(super) fn compute_residual(&mut self, advection: bool, stress: bool) {
        struct Job<'s, const D: usize> {
            sim: &'s mut Simulation<D>,
            advection: bool,
            stress: bool,
        }
        impl<const D: usize> WithKinds for Job<'_, D> {
            type Output = ();
            fn run<F: StressForceKind, R: Reconstruct>(self) {
                let Simulation {
                    setup,
                    state,
                    fields,
                    scratch,
                    ..
                } = self.sim;
                let active = &scratch.band.extension.active;
                let residual = &mut scratch.residual;
                residual.prepare::<F>(setup, &state.markers, fields, self.stress);
                let ResidualScratch { values, force, .. } = residual;
                let cell =
                    CellResidual::<D, F, R>::new(setup, fields, force, self.advection, self.stress);
                stored_residual(&cell, &setup.mesh, &state.v, active, values);
            }
        }
        let scheme = self.setup.scene.scheme;
        super::kinds::dispatch(
            &scheme,
            Job {
                sim: self,
                advection,
                stress,
            },
        );
    }
}

impl<const D: usize> ResidualScratch<D> {
    /// A force with a pass over the markers (the adjoint) runs it, when `stress`, on `markers`
    /// and the cells' status unless its result is current.
    fn prepare<F: StressForceKind>(
        &mut self,
        setup: &Setup<D>,
        markers: &Markers<D>,
        fields: &MeshFields<D>,
        stress: bool,
    ) {
        if F::MARKER_PASS && stress && !self.force_current {
            self.force_current = true;
            let inputs = MarkerInputs {
                kernel: setup.scene.scheme.marker_kernel,
                mesh: &setup.mesh,
                markers,
                status: &fields.status,
                is_ghost: &setup.is_ghost,
                ghosts: &setup.ghosts,
                periodic: &setup.periodic,
                faces: &setup.scene.faces,
                walls: RegionWalls::of(&setup.scene.scheme, &setup.regions, &setup.region_cells),
            };
            F::prepare(&inputs, &mut self.adjoint, &mut self.force);
        }
    }
}

/// The residual of every active cell with velocity `v` into `values` (sized here), each cell's
/// [`CellResidual::at`].
fn stored_residual<const D: usize, F: StressForceKind, R: Reconstruct>(
    cell: &CellResidual<'_, D, F, R>,
    mesh: &Mesh<D>,
    v: &[Vector<D>],
    active: &ActiveCells,
    values: &mut Vec<(f64, Vector<D>)>,
) {
    values.resize(mesh.num_cells(), (0.0, Vector::<D>::zeros()));
    for_active_cells(active, mesh.n[0], values, |k, r| {
        *r = cell.at(mesh.padded(k), v);
    });
}

/// What the residual of one cell reads besides the velocity: the padded mesh fields, the
/// force's inputs and the scheme's options (step 2), for stress force `F` and reconstruction `R`.
pub(super) struct CellResidual<'a, const D: usize, F, R> {
    cell: CellInputs<'a, D>,
    near: &'a [bool],
    speed: RusanovSpeed,
    advection: bool,
    stress: bool,
    kinds: std::marker::PhantomData<fn() -> (F, R)>,
}

impl<'a, const D: usize, F: StressForceKind, R: Reconstruct> CellResidual<'a, D, F, R> {
    /// What one cell's residual reads besides the velocity ([`CellResidual::at`]), under force
    /// `F` (`force`: its values per cell, after [`Simulation::prepare_residual`]).
    pub(super) fn new(
        setup: &'a Setup<D>,
        fields: &'a MeshFields<D>,
        force: &'a [Vector<D>],
        advection: bool,
        stress: bool,
    ) -> Self {
        CellResidual {
            cell: CellInputs {
                mesh: &setup.mesh,
                sigma: &fields.sigma,
                rho: &fields.rho,
                c: &fields.c,
                status: &fields.status,
                force,
                inv_vc: 1.0 / setup.mesh.cell_volume(),
            },
            near: &fields.near,
            speed: setup.scene.scheme.rusanov_speed,
            advection,
            stress,
            kinds: std::marker::PhantomData,
        }
    }

    /// The (mass, momentum) residual of padded cell `p` with velocity field `v`: zero in void
    /// far from every marker, else the advection residual (if asked) plus the stress force
    /// (if asked).
    #[inline(always)]
    pub(super) fn at<V: PaddedField<Vector<D>> + ?Sized>(
        &self,
        p: usize,
        v: &V,
    ) -> (f64, Vector<D>) {
        let c = &self.cell;
        if c.status[p] == CellStatus::Void && !self.near[p] {
            return (0.0, Vector::<D>::zeros());
        }
        let (r_mass, r_adv) = if self.advection {
            advection_residual::<D, R, V>(c.mesh, p, self.speed, c.rho, v, c.c)
        } else {
            (0.0, Vector::<D>::zeros())
        };
        let r_stress = if self.stress {
            F::at(c, p, v)
        } else {
            Vector::<D>::zeros()
        };
        (r_mass, r_adv + r_stress)
    }
    /// [`CellResidual::at`] as a call of its own, for the fused pass: its slabs are compiled
    /// once per density rule as well, and the residual, the bulk of their code, is then compiled
    /// once for all the rules instead of once per rule.
    #[inline(never)]
    pub(super) fn at_shared<V: PaddedField<Vector<D>> + ?Sized>(
        &self,
        p: usize,
        v: &V,
    ) -> (f64, Vector<D>) {
        self.at(p, v)
    }
}
