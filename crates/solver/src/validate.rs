//! [`Scene::validate`]: a scene checked part by part (`scene::valid`), then as a whole against
//! the memory available ([`crate::memory`]) and the marker lattice (every body gets markers, no
//! two bodies share one: [`crate::markers::check_bodies`]). Above `scene`, `memory` and
//! `markers`, which know only the scene's types.

use crate::scene::{Resolver, Scene, SceneError, ValidScene};

impl Scene {
    /// Checks the scene for dimension D and resolves named fields. `D` must equal `dimension`.
    pub fn validate<const D: usize>(
        &self,
        resolver: &dyn Resolver<D>,
    ) -> Result<ValidScene<D>, SceneError> {
        let (domain_min, domain_max, cells) = self.valid_domain::<D>()?;
        let faces = self.valid_faces(resolver)?;
        let bodies = self.valid_bodies(&domain_min, &domain_max, resolver)?;
        let probes = self.valid_probes(&domain_min, &domain_max)?;
        let regions = self.valid_regions(&domain_min, &domain_max)?;
        self.check_markers()?;
        let (initial, body_force) = self.valid_fields(resolver)?;
        let (scheme, output_interval) = self.check_scheme_and_output()?;
        let valid = ValidScene {
            domain_min,
            domain_max,
            cells,
            faces,
            bodies,
            regions,
            markers_per_cell: self.markers_per_cell,
            marker_jitter: self.marker_jitter,
            initial,
            body_force,
            scheme,
            preset: self.scheme.preset_in_force(),
            probes,
            end_time: self.end_time,
            output_interval,
            invariants: self.output.invariants,
        };
        // The material and the initial motion first (an absurd sound speed also implies an
        // absurd number of steps, and the field to name is then the material's), the run's
        // length next (a long end_time or a short output interval also costs
        // memory, and the memory guard would name the cells), then memory: the body checks
        // walk the marker lattice.
        crate::sanity::check(&valid)?;
        crate::limits::check(&valid)?;
        crate::memory::check(&valid)?;
        crate::markers::check_bodies(&valid)?;
        Ok(valid)
    }
}
