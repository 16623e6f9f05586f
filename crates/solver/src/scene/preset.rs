//! Scheme presets and the scheme as a scene writes it: a preset names a whole set of options,
//! and single options written beside it override the preset's.
//!
//! `paper` is the seed paper's scheme exactly (Shimada et al., the steps of its section 2: the
//! IDW transfer, the central divergence of the cell stress, the Rusanov flux with the advective
//! speed and piecewise-constant states, Adams–Bashforth 2). `recommended` is what the built-in
//! suite measures best on every built-in scene, bodies in void included (docs/presets.md holds
//! the measurements): the paper's steps with three of our options, the quadratic B-spline
//! marker kernel, its adjoint stress force, and the clamp as a wall. A scene that names no
//! preset gets `recommended`. `second_order` is `recommended` with the second-order options
//! (Verlet, Van Leer MUSCL, the linear-fit transfer) and the sound speed in the Rusanov wave
//! speed on faces between full cells only, which keeps a body's free vibration undamped.

use super::*;

/// A named set of scheme options.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The seed paper's scheme exactly: every option at the paper's choice (and at our
    /// documented choice where the paper is silent: Cayley F update, cell-central gradient,
    /// cell clamps).
    Paper,
    /// The options measured best on every built-in scene (the default): the paper's scheme with
    /// the quadratic B-spline marker kernel, the adjoint stress force and the wall clamp.
    #[default]
    Recommended,
    /// `recommended` with the second-order options: the Verlet integrator, Van Leer MUSCL faces,
    /// the linear-fit transfer and the sound speed in the Rusanov wave speed between full cells
    /// only (`advective_plus_sound_inside`).
    SecondOrder,
}

impl Preset {
    /// Every preset, in the order the README's table lists them.
    pub const ALL: [Preset; 3] = [Preset::Paper, Preset::Recommended, Preset::SecondOrder];

    /// The name scenes use.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Recommended => "recommended",
            Preset::SecondOrder => "second_order",
        }
    }

    /// The options of the preset.
    pub fn options(self) -> SchemeOptions {
        let paper = SchemeOptions::paper();
        let recommended = SchemeOptions {
            stress_force: StressForce::Adjoint,
            marker_kernel: MarkerKernel::QuadraticBspline,
            region_boundary: RegionBoundary::Wall,
            ..paper
        };
        match self {
            Preset::Paper => paper,
            Preset::Recommended => recommended,
            Preset::SecondOrder => SchemeOptions {
                time_integrator: TimeIntegrator::Verlet,
                reconstruction: Reconstruction::VanLeer,
                rusanov_speed: RusanovSpeed::AdvectivePlusSoundInside,
                transfer: TransferOptions {
                    fit: TransferFit::Linear,
                    ..recommended.transfer
                },
                ..recommended
            },
        }
    }

    /// Why a body in void may fail under this preset, measured, and the preset that does not;
    /// `None` where the preset is the one recommended for bodies.
    pub fn body_in_void_warning(self) -> Option<&'static str> {
        match self {
            Preset::Paper => Some(
                "a body borders void and the scheme is the preset \"paper\": the paper's scheme (divergence stress force, cell-central gradient) is unstable on \
                 a body in void under bending: on the built-in cantilever an odd-even mode of v_x \
                 grows with an e-folding time of about T/37 and the run diverges on its first \
                 return swing (verification/README.md, \"Scenes\"); the preset \"recommended\" \
                 (B-spline kernel, adjoint force, wall clamp) runs it to the end within 0.13% of \
                 the FE period and 0.6% of its static deflection at every level",
            ),
            Preset::Recommended | Preset::SecondOrder => None,
        }
    }
}

/// The transfer options as a scene writes them: each one absent takes the preset's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransferSpec {
    /// Weight function.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight: Option<IdwWeight>,
    /// Constant or linear fit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<TransferFit>,
    /// Search radius in units of h.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Exponent p.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exponent: Option<f64>,
}

/// The scheme as a scene writes it (`"scheme": {...}`): a preset (default `recommended`) and
/// any single options, which override the preset's. [`SchemeSpec::resolve`] gives the options
/// the solver runs with. Serialises only what was written, so that a case's variant can name
/// another preset over a template's options.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SchemeSpec {
    /// The preset the options start from (default `recommended`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    /// Density handling.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<DensityHandling>,
    /// Marker → mesh transfer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transfer: Option<TransferSpec>,
    /// Volume fraction measure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub volume_fraction: Option<VolumeFraction>,
    /// Rusanov signal speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rusanov_speed: Option<RusanovSpeed>,
    /// Mesh force of the stress.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stress_force: Option<StressForce>,
    /// How fixed-velocity regions meet the body.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region_boundary: Option<RegionBoundary>,
    /// How the markers read the mesh velocity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub marker_kernel: Option<MarkerKernel>,
    /// F update.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_update: Option<FUpdate>,
    /// Marker advection.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub advection: Option<MarkerAdvection>,
    /// Time integrator.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_integrator: Option<TimeIntegrator>,
    /// Face reconstruction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reconstruction: Option<Reconstruction>,
    /// Courant number.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cfl: Option<f64>,
    /// Fixed time step (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// Void threshold of φ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub void_fraction: Option<f64>,
    /// Mass-proportional damping rate (1/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
}

impl SchemeSpec {
    /// The spec of a preset with no single options.
    pub fn preset(preset: Preset) -> Self {
        Self {
            preset: Some(preset),
            ..Self::default()
        }
    }

    /// The preset in force (`recommended` when none is named).
    pub fn preset_in_force(&self) -> Preset {
        self.preset.unwrap_or_default()
    }

    /// The options the solver runs with: the preset's, each written option over it.
    pub fn resolve(&self) -> SchemeOptions {
        let base = self.preset_in_force().options();
        let t = self.transfer.unwrap_or_default();
        SchemeOptions {
            density: self.density.unwrap_or(base.density),
            transfer: TransferOptions {
                weight: t.weight.unwrap_or(base.transfer.weight),
                fit: t.fit.unwrap_or(base.transfer.fit),
                radius: t.radius.unwrap_or(base.transfer.radius),
                exponent: t.exponent.unwrap_or(base.transfer.exponent),
            },
            volume_fraction: self.volume_fraction.unwrap_or(base.volume_fraction),
            rusanov_speed: self.rusanov_speed.unwrap_or(base.rusanov_speed),
            stress_force: self.stress_force.unwrap_or(base.stress_force),
            region_boundary: self.region_boundary.unwrap_or(base.region_boundary),
            marker_kernel: self.marker_kernel.unwrap_or(base.marker_kernel),
            f_update: self.f_update.unwrap_or(base.f_update),
            advection: self.advection.unwrap_or(base.advection),
            time_integrator: self.time_integrator.unwrap_or(base.time_integrator),
            reconstruction: self.reconstruction.unwrap_or(base.reconstruction),
            cfl: self.cfl.unwrap_or(base.cfl),
            dt: self.dt.or(base.dt),
            void_fraction: self.void_fraction.unwrap_or(base.void_fraction),
            damping: self.damping.unwrap_or(base.damping),
        }
    }

    /// Whether the resolved marker kernel is the preset's (not written in the scene): an error
    /// about it then names the preset.
    pub fn marker_kernel_from_preset(&self) -> bool {
        self.marker_kernel.is_none()
    }
}

impl From<SchemeOptions> for SchemeSpec {
    /// Every option written out (over the default preset, which then contributes nothing).
    fn from(o: SchemeOptions) -> Self {
        Self {
            preset: None,
            density: Some(o.density),
            transfer: Some(TransferSpec {
                weight: Some(o.transfer.weight),
                fit: Some(o.transfer.fit),
                radius: Some(o.transfer.radius),
                exponent: Some(o.transfer.exponent),
            }),
            volume_fraction: Some(o.volume_fraction),
            rusanov_speed: Some(o.rusanov_speed),
            stress_force: Some(o.stress_force),
            region_boundary: Some(o.region_boundary),
            marker_kernel: Some(o.marker_kernel),
            f_update: Some(o.f_update),
            advection: Some(o.advection),
            time_integrator: Some(o.time_integrator),
            reconstruction: Some(o.reconstruction),
            cfl: Some(o.cfl),
            dt: o.dt,
            void_fraction: Some(o.void_fraction),
            damping: Some(o.damping),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_spec_is_the_recommended_preset() {
        assert_eq!(
            SchemeSpec::default().resolve(),
            Preset::Recommended.options()
        );
    }

    #[test]
    fn the_paper_preset_is_every_paper_default() {
        let o = SchemeSpec::preset(Preset::Paper).resolve();
        assert_eq!(o, SchemeOptions::paper());
        assert_eq!(o.stress_force, StressForce::Divergence);
        assert_eq!(o.marker_kernel, MarkerKernel::CellCentral);
        assert_eq!(o.time_integrator, TimeIntegrator::Ab2);
        assert_eq!(o.reconstruction, Reconstruction::Constant);
        assert_eq!(o.rusanov_speed, RusanovSpeed::Advective);
        assert_eq!(o.transfer.fit, TransferFit::Constant);
    }

    /// `second_order` differs from `recommended` in its four second-order options only, the same
    /// as writing them beside `recommended`.
    #[test]
    fn the_second_order_preset_is_recommended_with_four_options() {
        let written: SchemeSpec = serde_json::from_str(
            r#"{"time_integrator": "verlet", "reconstruction": "van_leer",
                "rusanov_speed": "advective_plus_sound_inside", "transfer": {"fit": "linear"}}"#,
        )
        .unwrap();
        let o = SchemeSpec::preset(Preset::SecondOrder).resolve();
        assert_eq!(o, written.resolve());
        assert_ne!(o, Preset::Recommended.options());
        assert_eq!(o.stress_force, StressForce::Adjoint);
        assert_eq!(o.marker_kernel, MarkerKernel::QuadraticBspline);
    }

    #[test]
    fn a_single_option_overrides_the_preset() {
        let spec: SchemeSpec = serde_json::from_str(
            r#"{"preset": "paper", "stress_force": "adjoint", "transfer": {"fit": "linear"}}"#,
        )
        .unwrap();
        let o = spec.resolve();
        assert_eq!(o.stress_force, StressForce::Adjoint);
        assert_eq!(o.transfer.fit, TransferFit::Linear);
        assert_eq!(o.transfer.radius, SchemeOptions::paper().transfer.radius);
        assert_eq!(o.marker_kernel, MarkerKernel::CellCentral);
        // Written out again, the spec holds only what was written.
        let back = serde_json::to_value(spec).unwrap();
        assert_eq!(back.as_object().unwrap().len(), 3);
    }

    #[test]
    fn options_written_out_resolve_to_themselves_under_any_preset() {
        let mut o = Preset::Paper.options();
        o.cfl = 0.2;
        let mut spec = SchemeSpec::from(o);
        assert_eq!(spec.resolve(), o);
        spec.preset = Some(Preset::Recommended);
        assert_eq!(spec.resolve(), o);
    }
}
