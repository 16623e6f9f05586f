//! The checks that make a [`ValidScene`] from a [`Scene`]: each names the field it refuses and
//! what is allowed (`Scene::validate`, `crates/solver/src/validate.rs`, runs them in order).

use super::*;

fn vector<const D: usize>(path: &str, v: &[f64]) -> Result<SVector<f64, D>, SceneError> {
    if v.len() != D {
        return Err(SceneError::new(
            path,
            format!("has {} entries; the scene's dimension is {D}", v.len()),
        ));
    }
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(SceneError::new(
                format!("{path}[{i}]"),
                format!("{x} is not a finite number"),
            ));
        }
    }
    Ok(SVector::from_iterator(v.iter().copied()))
}

fn shape<const D: usize>(path: &str, s: &Shape) -> Result<ValidShape<D>, SceneError> {
    match s {
        Shape::Box { min, max } => {
            let lo = vector::<D>(&format!("{path}.box.min"), min)?;
            let hi = vector::<D>(&format!("{path}.box.max"), max)?;
            for d in 0..D {
                if hi[d] <= lo[d] {
                    return Err(SceneError::new(
                        format!("{path}.box.max[{d}]"),
                        format!("{} must be greater than min[{d}] = {}", hi[d], lo[d]),
                    ));
                }
            }
            Ok(ValidShape::Box { min: lo, max: hi })
        }
        Shape::Ball { centre, radius } => {
            let c = vector::<D>(&format!("{path}.ball.centre"), centre)?;
            if !(radius.is_finite() && *radius > 0.0) {
                return Err(SceneError::new(
                    format!("{path}.ball.radius"),
                    format!("{radius} is not in (0, inf)"),
                ));
            }
            Ok(ValidShape::Ball {
                centre: c,
                radius: *radius,
            })
        }
    }
}

impl Scene {
    /// The dimension, the domain's corners and cells, and the cells' aspect ratio.
    #[allow(clippy::type_complexity)]
    pub(crate) fn valid_domain<const D: usize>(
        &self,
    ) -> Result<(SVector<f64, D>, SVector<f64, D>, [usize; D]), SceneError> {
        if self.dimension != D {
            return Err(SceneError::new(
                "dimension",
                format!(
                    "{} does not match the requested dimension {D}",
                    self.dimension
                ),
            ));
        }
        let domain_min = vector::<D>("domain.min", &self.domain.min)?;
        let domain_max = vector::<D>("domain.max", &self.domain.max)?;
        if self.domain.cells.len() != D {
            return Err(SceneError::new(
                "domain.cells",
                format!(
                    "has {} entries; the scene's dimension is {D}",
                    self.domain.cells.len()
                ),
            ));
        }
        let mut cells = [0usize; D];
        for d in 0..D {
            let n = self.domain.cells[d];
            if !(1..=1 << 16).contains(&n) {
                return Err(SceneError::new(
                    format!("domain.cells[{d}]"),
                    format!("{n} is not in [1, 65536]"),
                ));
            }
            cells[d] = n;
            if domain_max[d] <= domain_min[d] {
                return Err(SceneError::new(
                    format!("domain.max[{d}]"),
                    format!(
                        "{} must be greater than domain.min[{d}] = {}",
                        domain_max[d], domain_min[d]
                    ),
                ));
            }
        }
        if cells.iter().product::<usize>() > 1 << 28 {
            return Err(SceneError::new(
                "domain.cells",
                "more than 2^28 cells in total",
            ));
        }
        // The transfer reaches R·h_max along every axis: a thin, long cell would make it sweep
        // (R h_max / h_min)^D neighbours per cell.
        let h: [f64; D] =
            std::array::from_fn(|d| (domain_max[d] - domain_min[d]) / cells[d] as f64);
        let (h_lo, h_hi) = h
            .iter()
            .fold((f64::MAX, 0.0f64), |a, &x| (a.0.min(x), a.1.max(x)));
        if !(h_hi.is_finite() && h_hi / h_lo <= MAX_CELL_ASPECT) {
            return Err(SceneError::new(
                "domain",
                format!(
                    "cell sizes {h:?} have an aspect ratio of {:.3e}; at most {MAX_CELL_ASPECT} is allowed (the marker transfer reaches R·h_max along every axis)",
                    h_hi / h_lo
                ),
            ));
        }
        Ok((domain_min, domain_max, cells))
    }

    /// The domain faces of a D-dimensional scene (and none beyond D), periodic in pairs.
    pub(crate) fn valid_faces<const D: usize>(
        &self,
        resolver: &dyn Resolver<D>,
    ) -> Result<[[Face<D>; 2]; D], SceneError> {
        for (axis, names) in FACE_NAMES.iter().enumerate().skip(D) {
            for (side, name) in names.iter().enumerate() {
                if self.boundaries.face(axis, side).is_some() {
                    return Err(SceneError::new(
                        format!("boundaries.{name}"),
                        format!("a {D}D scene has no face {name}"),
                    ));
                }
            }
        }
        let faces: [[Face<D>; 2]; D] = {
            let mut out: Vec<[Face<D>; 2]> = Vec::with_capacity(D);
            for (axis, names) in FACE_NAMES.iter().enumerate().take(D) {
                let mut pair: Vec<Face<D>> = Vec::with_capacity(2);
                for (side, name) in names.iter().enumerate() {
                    let path = format!("boundaries.{name}");
                    let spec = self.boundaries.face(axis, side).as_ref().ok_or_else(|| {
                        SceneError::new(
                            &path,
                            "missing; one of periodic, no_slip, slip, outflow, traction_free, {\"prescribed\": {...}}",
                        )
                    })?;
                    pair.push(match spec {
                        BoundarySpec::Periodic => Face::Periodic,
                        BoundarySpec::NoSlip => Face::NoSlip,
                        BoundarySpec::Slip => Face::Slip,
                        BoundarySpec::Outflow => Face::Outflow,
                        BoundarySpec::TractionFree => Face::TractionFree,
                        BoundarySpec::Prescribed(f) => {
                            Face::Prescribed(resolver.exact_state(f, self).map_err(|m| {
                                SceneError::new(format!("{path}.prescribed.name"), m.to_string())
                            })?)
                        }
                    });
                }
                let periodic: Vec<bool> =
                    pair.iter().map(|f| matches!(f, Face::Periodic)).collect();
                if periodic[0] != periodic[1] {
                    return Err(SceneError::new(
                        format!("boundaries.{}", names[if periodic[0] { 1 } else { 0 }]),
                        format!(
                            "must be periodic because boundaries.{} is",
                            names[if periodic[0] { 0 } else { 1 }]
                        ),
                    ));
                }
                let b = pair.pop().unwrap();
                let a = pair.pop().unwrap();
                out.push([a, b]);
            }
            match out.try_into() {
                Ok(f) => f,
                Err(_) => unreachable!("exactly D face pairs were built"),
            }
        };
        Ok(faces)
    }

    /// The bodies: shapes inside the domain, materials in range.
    pub(crate) fn valid_bodies<const D: usize>(
        &self,
        domain_min: &SVector<f64, D>,
        domain_max: &SVector<f64, D>,
        resolver: &dyn Resolver<D>,
    ) -> Result<Vec<ValidBody<D>>, SceneError> {
        if self.bodies.is_empty() {
            return Err(SceneError::new(
                "bodies",
                "is empty; a scene needs at least one body",
            ));
        }
        let mut bodies = Vec::with_capacity(self.bodies.len());
        for (i, b) in self.bodies.iter().enumerate() {
            let path = format!("bodies[{i}]");
            let s = shape::<D>(&format!("{path}.shape"), &b.shape)?;
            let (lo, hi) = s.bounds();
            for d in 0..D {
                let tol = 1e-12 * (domain_max[d] - domain_min[d]);
                if lo[d] < domain_min[d] - tol || hi[d] > domain_max[d] + tol {
                    return Err(SceneError::new(
                        format!("{path}.shape"),
                        format!(
                            "extends over [{}, {}] on axis {d}, outside the domain [{}, {}]",
                            lo[d], hi[d], domain_min[d], domain_max[d]
                        ),
                    ));
                }
            }
            let m = &b.material;
            let material = Material::new(m.model, m.youngs_modulus, m.nu, m.rho0).map_err(|e| {
                SceneError::new(
                    format!("{path}.material.{}", e.name),
                    format!("{} is not in {}", e.value, e.allowed),
                )
            })?;
            let vpath = format!("{path}.velocity");
            let (velocity, velocity_field) = match &b.velocity {
                Some(VelocitySpec::Uniform(v)) => (vector::<D>(&vpath, v)?, None),
                Some(VelocitySpec::Expression { expression }) => (
                    SVector::zeros(),
                    Some(super::expression::velocity_field::<D>(
                        &format!("{vpath}.expression"),
                        expression,
                        &(0.5 * (lo + hi)),
                    )?),
                ),
                Some(VelocitySpec::Field { field }) => {
                    let ic = resolver.initial_condition(field, self).map_err(|m| {
                        SceneError::new(format!("{vpath}.field.name"), m.to_string())
                    })?;
                    let f: VectorFn<D> =
                        Arc::new(move |x: &SVector<f64, D>, _t: f64| ic.velocity(x));
                    (SVector::zeros(), Some(f))
                }
                None => (SVector::zeros(), None),
            };
            bodies.push(ValidBody {
                shape: s,
                material,
                velocity,
                velocity_field,
            });
        }
        Ok(bodies)
    }

    /// The fixed-velocity regions: each must reach into the domain.
    pub(crate) fn valid_regions<const D: usize>(
        &self,
        domain_min: &SVector<f64, D>,
        domain_max: &SVector<f64, D>,
    ) -> Result<Vec<ValidRegion<D>>, SceneError> {
        let mut regions = Vec::with_capacity(self.regions.len());
        for (i, r) in self.regions.iter().enumerate() {
            let path = format!("regions[{i}]");
            let s = shape::<D>(&format!("{path}.shape"), &r.shape)?;
            let (lo, hi) = s.bounds();
            if let Some(d) = (0..D).find(|&d| hi[d] <= domain_min[d] || lo[d] >= domain_max[d]) {
                return Err(SceneError::new(
                    format!("{path}.shape"),
                    format!(
                        "spans [{}, {}] on axis {d}, entirely outside the domain [{}, {}]: it would fix no cell",
                        lo[d], hi[d], domain_min[d], domain_max[d]
                    ),
                ));
            }
            let velocity = match &r.velocity {
                Some(v) => vector::<D>(&format!("{path}.velocity"), v)?,
                None => SVector::zeros(),
            };
            regions.push(ValidRegion { shape: s, velocity });
        }
        Ok(regions)
    }

    /// The probes: unique names a file can carry, a point inside the domain, at least one
    /// quantity, and displacement only on a marker probe.
    pub(crate) fn valid_probes<const D: usize>(
        &self,
        domain_min: &SVector<f64, D>,
        domain_max: &SVector<f64, D>,
    ) -> Result<Vec<ValidProbe<D>>, SceneError> {
        let mut out: Vec<ValidProbe<D>> = Vec::with_capacity(self.probes.len());
        for (i, p) in self.probes.iter().enumerate() {
            let path = format!("probes[{i}]");
            if p.name.is_empty()
                || !p
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                return Err(SceneError::new(
                    format!("{path}.name"),
                    format!("'{}' is not a name: use letters, digits, '_' and '-' (it names the probe's CSV file)", p.name),
                ));
            }
            if out.iter().any(|q| q.name == p.name) {
                return Err(SceneError::new(
                    format!("{path}.name"),
                    format!(
                        "'{}' names two probes; each probe writes its own file",
                        p.name
                    ),
                ));
            }
            let at = vector::<D>(&format!("{path}.at"), &p.at)?;
            if let Some(d) = (0..D).find(|&d| at[d] < domain_min[d] || at[d] > domain_max[d]) {
                return Err(SceneError::new(
                    format!("{path}.at"),
                    format!(
                        "{} on axis {d} is outside the domain [{}, {}]",
                        at[d], domain_min[d], domain_max[d]
                    ),
                ));
            }
            if p.quantities.is_empty() {
                return Err(SceneError::new(
                    format!("{path}.quantities"),
                    "is empty; list some of \"displacement\", \"velocity\", \"stress\", \"J\", \"density\"",
                ));
            }
            if p.kind == ProbeKind::Point && p.quantities.contains(&ProbeQuantity::Displacement) {
                return Err(SceneError::new(
                    format!("{path}.quantities"),
                    "\"displacement\" needs \"kind\": \"marker\" (a fixed point of the mesh has no displacement); a point probe records \"velocity\", \"stress\", \"J\", \"density\"",
                ));
            }
            out.push(ValidProbe {
                name: p.name.clone(),
                at,
                kind: p.kind,
                quantities: p.quantities.clone(),
            });
        }
        Ok(out)
    }

    /// The marker lattice: jitter and markers per cell in range.
    pub(crate) fn check_markers(&self) -> Result<(), SceneError> {
        if let Some(j) = &self.marker_jitter {
            if !(j.fraction.is_finite() && (0.0..0.5).contains(&j.fraction)) {
                return Err(SceneError::new(
                    "marker_jitter.fraction",
                    format!("{} is not in [0, 0.5)", j.fraction),
                ));
            }
        }
        if !(1..=8).contains(&self.markers_per_cell) {
            return Err(SceneError::new(
                "markers_per_cell",
                format!("{} is not in [1, 8]", self.markers_per_cell),
            ));
        }
        Ok(())
    }

    /// The named initial fields and the body force, resolved.
    #[allow(clippy::type_complexity)]
    pub(crate) fn valid_fields<const D: usize>(
        &self,
        resolver: &dyn Resolver<D>,
    ) -> Result<(Option<Arc<dyn InitialCondition<D>>>, BodyForce<D>), SceneError> {
        let initial = match &self.initial {
            Some(f) => Some(
                resolver
                    .initial_condition(f, self)
                    .map_err(|m| SceneError::new("initial.name", m.to_string()))?,
            ),
            None => None,
        };
        let body_force = match &self.body_force {
            None => BodyForce::None,
            Some(BodyForceSpec::Gravity(g)) => {
                BodyForce::Uniform(vector::<D>("body_force.gravity", g)?)
            }
            Some(BodyForceSpec::Field(f)) => BodyForce::Field(
                resolver
                    .body_force(f, self)
                    .map_err(|m| SceneError::new("body_force.field.name", m.to_string()))?,
            ),
        };
        Ok((initial, body_force))
    }

    /// The scheme's numbers and combinations, the end time and the output; returns the resolved
    /// options and the output interval.
    pub(crate) fn check_scheme_and_output(&self) -> Result<(SchemeOptions, f64), SceneError> {
        let resolved = self.scheme.resolve();
        check_scheme_ranges(&resolved)?;
        self.check_scheme_combinations(&resolved)?;
        let output_interval = self.check_output()?;
        Ok((resolved, output_interval))
    }

    /// The combinations of the resolved scheme `s` that are refused, each naming why and what is
    /// allowed with the other option.
    fn check_scheme_combinations(&self, s: &SchemeOptions) -> Result<(), SceneError> {
        if s.marker_kernel != MarkerKernel::CellCentral
            && !s.stress_force.traits().transposes_kernels
        {
            let (path, from) = if self.scheme.marker_kernel_from_preset() {
                (
                    "scheme.stress_force",
                    format!(
                        " (the marker kernel '{}' comes from the preset '{}': with \"stress_force\": \"divergence\" also set \"marker_kernel\": \"cell_central\", or name \"preset\": \"paper\")",
                        scene_name(s.marker_kernel),
                        self.scheme.preset_in_force().name()
                    ),
                )
            } else {
                ("scheme.marker_kernel", String::new())
            };
            return Err(SceneError::new(
                path,
                format!("'linear' and 'quadratic_bspline' need \"stress_force\": \"adjoint\" or \"adjoint_hourglass\" (the force that is its transpose: with the \
                 paper's divergence force the odd-even velocity mode strains the markers and no force \
                 resists it; a self-weight column diverges within 0.5 s); allowed with the divergence force: 'cell_central'{from}"),
            ));
        }
        if s.rusanov_speed == RusanovSpeed::AdvectivePlusSoundInside
            && s.stress_force.traits().controls_null_mode
        {
            let force = scene_name(s.stress_force);
            return Err(SceneError::new(
                "scheme.rusanov_speed",
                format!(
                    "'advective_plus_sound_inside' keeps the cells' sound speed in full cells only, \
                     and '{force}' scales its null-mode control by the sound speed of the cells at \
                     the surface too; with '{force}' allowed: 'advective', 'advective_plus_sound'"
                ),
            ));
        }
        if s.rusanov_speed == RusanovSpeed::AdvectivePlusSoundInside
            && !s.time_integrator.traits().holds_undamped_oscillation
        {
            return Err(SceneError::new(
                "scheme.rusanov_speed",
                "'advective_plus_sound_inside' needs \"time_integrator\": \"verlet\": it leaves the \
                 cells next to a free surface without the sound speed's dissipation, and 'ab2' \
                 (whose stability region holds no undamped oscillation) lets their stress modes \
                 grow: a body in free flight diverges (verification/translation_2d.json at 16, 32 \
                 and 64 cells, J <= 0 by t = 0.17 s); with 'ab2' allowed: 'advective', \
                 'advective_plus_sound'",
            ));
        }
        Ok(())
    }

    /// The end time and the output options; returns the output interval (a tenth of the run
    /// unless the scene names one).
    fn check_output(&self) -> Result<f64, SceneError> {
        in_range("end_time", self.end_time, self.end_time > 0.0, "(0, inf)")?;
        let output_interval = match self.output.interval {
            Some(i) => {
                in_range("output.interval", i, i > 0.0, "(0, inf)")?;
                i
            }
            None => self.end_time / 10.0,
        };
        if let Some(dir) = &self.output.vtk {
            if dir.trim().is_empty() {
                return Err(SceneError::new(
                    "output.vtk",
                    "is empty; expected a folder path for the VTK files",
                ));
            }
        }
        Ok(output_interval)
    }
}

/// `Ok` if `ok` and `v` is finite, else an error at `path` naming the `allowed` range.
fn in_range(path: &str, v: f64, ok: bool, allowed: &str) -> Result<(), SceneError> {
    if ok && v.is_finite() {
        Ok(())
    } else {
        Err(SceneError::new(path, format!("{v} is not in {allowed}")))
    }
}

/// The numeric options of the resolved scheme `s` in their ranges.
fn check_scheme_ranges(s: &SchemeOptions) -> Result<(), SceneError> {
    // Up to 2: the linear limit of the default scheme is √2 in 1D and 1 in 2D, and the stress
    // studies need to step past it to find it (`cargo xtask stress --study cfl_sweep`).
    in_range("scheme.cfl", s.cfl, s.cfl > 0.0 && s.cfl <= 2.0, "(0, 2]")?;
    in_range(
        "scheme.transfer.radius",
        s.transfer.radius,
        s.transfer.radius >= 0.5 && s.transfer.radius <= 4.0,
        "[0.5, 4]",
    )?;
    in_range(
        "scheme.transfer.exponent",
        s.transfer.exponent,
        s.transfer.exponent > 0.0 && s.transfer.exponent <= 8.0,
        "(0, 8]",
    )?;
    in_range(
        "scheme.void_fraction",
        s.void_fraction,
        s.void_fraction > 0.0 && s.void_fraction < 1.0,
        "(0, 1)",
    )?;
    in_range(
        "scheme.damping",
        s.damping,
        s.damping >= 0.0 && s.damping.is_finite(),
        "[0, inf) (1/s)",
    )?;
    if let Some(dt) = s.dt {
        in_range("scheme.dt", dt, dt > 0.0, "(0, inf)")?;
    }
    Ok(())
}

/// An option value's name as a scene writes it (its serde name; empty if it has none).
fn scene_name<T: serde::Serialize>(value: T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}
