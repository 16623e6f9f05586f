//! An independent 1D Lagrangian finite-element reference for uniaxial strain behind the
//! [`Solver`] trait: it runs in the same studies as mpfv-solver to show the harness is pluggable
//! on real work.

use mpfv_analytic::Elastic;
use mpfv_solver::scene::{BoundarySpec, Shape};
use mpfv_solver::{PhaseTimes, Scene};

use super::{PointSample, RunError, RunErrorKind, Sample, Solver};
use crate::fields::{scene_material, solution};

/// A 1D Lagrangian finite-element solver for uniaxial strain, independent of mpfv-solver's scheme:
/// linear elements on the body's markers-per-cell lattice, lumped mass, the exact uniaxial
/// `P11(F)` of mpfv-analytic's material, and explicit central differences (leapfrog,
/// second order in time) at Courant number 0.5 on the element wave speed.
///
/// Supports one box body; ends that touch a `no_slip`/`slip` wall are fixed, `prescribed` ends
/// follow the named solution, periodic domains wrap, every other end is traction-free. Body force
/// from the scene (gravity or a named field). Initial placement and velocity from the scene's
/// `initial` field or the body velocity.
#[allow(non_snake_case)]
pub struct Lagrangian1d {
    material: Elastic,
    X: Vec<f64>,
    x: Vec<f64>,
    v: Vec<f64>,
    mass: Vec<f64>,
    periodic: Option<f64>,
    fixed: [Option<FixedEnd>; 2],
    body_force: Option<crate::fields::Exact<1>>,
    gravity: f64,
    dt: f64,
    time: f64,
    steps: u64,
    accel: Vec<f64>,
}

#[derive(Clone)]
enum FixedEnd {
    Wall,
    Prescribed(crate::fields::Exact<1>),
}

/// The nodes' initial positions and velocities: the scene's initial solution at each reference
/// position, else the reference position and the body's velocity.
#[allow(non_snake_case)]
fn initial_nodes(scene: &Scene, X: &[f64]) -> Result<(Vec<f64>, Vec<f64>), RunError> {
    let ic = match &scene.initial {
        Some(f) => Some(solution::<1>(f, scene)?),
        None => None,
    };
    let uniform = match &scene.bodies[0].velocity {
        None => 0.0,
        Some(mpfv_solver::scene::VelocitySpec::Uniform(v)) => v.first().copied().unwrap_or(0.0),
        Some(_) => {
            return Err(RunError::scene(
                "bodies[0].velocity: the 1D Lagrangian reference takes a uniform velocity only",
            ))
        }
    };
    Ok(X.iter()
        .map(|&xr| match &ic {
            Some(s) => {
                let p = s.state_at_reference(&[xr], 0.0);
                (p.x[0], p.v[0])
            }
            None => (xr, uniform),
        })
        .collect())
}

/// The fixed ends of a non-periodic bar from `a` to `b`: a wall or a prescribed motion where
/// the bar's end touches a `no_slip`/`slip` or `prescribed` domain face.
fn fixed_ends(scene: &Scene, a: f64, b: f64) -> Result<[Option<FixedEnd>; 2], RunError> {
    let tol = 1e-9 * (b - a);
    let end = |spec: &Option<BoundarySpec>, at_wall: bool| -> Result<Option<FixedEnd>, RunError> {
        Ok(match spec {
            Some(BoundarySpec::NoSlip | BoundarySpec::Slip) if at_wall => Some(FixedEnd::Wall),
            Some(BoundarySpec::Prescribed(f)) if at_wall => {
                Some(FixedEnd::Prescribed(solution::<1>(f, scene)?))
            }
            _ => None,
        })
    };
    Ok([
        end(
            &scene.boundaries.x_min,
            (a - scene.domain.min[0]).abs() < tol,
        )?,
        end(
            &scene.boundaries.x_max,
            (b - scene.domain.max[0]).abs() < tol,
        )?,
    ])
}

impl Lagrangian1d {
    /// The node whose reference position is nearest `reference` (the lowest index on ties).
    fn nearest_node(&self, reference: &[f64; 3]) -> usize {
        (0..self.X.len())
            .min_by(|&a, &b| {
                (self.X[a] - reference[0])
                    .abs()
                    .total_cmp(&(self.X[b] - reference[0]).abs())
            })
            .unwrap_or(0)
    }

    /// Builds from a 1D scene; the error says what of the scene this solver cannot take.
    pub fn new(scene: &Scene) -> Result<Self, RunError> {
        if scene.dimension != 1 {
            return Err(RunError::scene(format!(
                "lagrangian_1d needs a 1D scene, got {}D",
                scene.dimension
            )));
        }
        if scene.bodies.len() != 1 {
            return Err(RunError::scene("lagrangian_1d supports exactly one body"));
        }
        let material = scene_material(scene)?;
        let (a, b) = match &scene.bodies[0].shape {
            Shape::Box { min, max } if min.len() == 1 && max.len() == 1 => (min[0], max[0]),
            _ => return Err(RunError::scene("lagrangian_1d needs a box body")),
        };
        let h = (scene.domain.max[0] - scene.domain.min[0]) / scene.domain.cells[0] as f64;
        let n_el = (((b - a) / h) * scene.markers_per_cell as f64)
            .round()
            .max(1.0) as usize;
        let lx = b - a;
        let periodic = matches!(scene.boundaries.x_min, Some(BoundarySpec::Periodic)).then_some(lx);
        let n_nodes = if periodic.is_some() { n_el } else { n_el + 1 };
        #[allow(non_snake_case)]
        let X: Vec<f64> = (0..n_nodes)
            .map(|i| a + lx * i as f64 / n_el as f64)
            .collect();
        let (x, v) = initial_nodes(scene, &X)?;
        let dx0 = lx / n_el as f64;
        let mass: Vec<f64> = (0..n_nodes)
            .map(|i| if periodic.is_none() && (i == 0 || i + 1 == n_nodes) { 0.5 } else { 1.0 } * material.rho0 * dx0)
            .collect();
        let fixed = if periodic.is_some() {
            [None, None]
        } else {
            fixed_ends(scene, a, b)?
        };
        let (body_force, gravity) = match &scene.body_force {
            None => (None, 0.0),
            Some(mpfv_solver::scene::BodyForceSpec::Gravity(g)) => (None, g[0]),
            Some(mpfv_solver::scene::BodyForceSpec::Field(f)) => {
                (Some(solution::<1>(f, scene)?), 0.0)
            }
        };
        // Leapfrog is stable for c Δt / Δx ≤ 1; 0.5 leaves room for finite-strain stiffening.
        let fixed_dt = scene.scheme.dt.unwrap_or(f64::INFINITY);
        let dt = (0.5 * dx0 / material.p_wave_speed()).min(fixed_dt);
        let mut s = Self {
            material,
            X,
            x,
            v,
            mass,
            periodic,
            fixed,
            body_force,
            gravity,
            dt,
            time: 0.0,
            steps: 0,
            accel: vec![0.0; n_nodes],
        };
        s.apply_ends(0.0);
        s.accel = s.acceleration(0.0);
        Ok(s)
    }

    fn n_el(&self) -> usize {
        if self.periodic.is_some() {
            self.X.len()
        } else {
            self.X.len() - 1
        }
    }

    /// Element (F, X-length, current length) of element e.
    fn element(&self, e: usize) -> (f64, f64) {
        let n = self.X.len();
        let (i, j) = (e, (e + 1) % n);
        let wrap = if j < i {
            self.periodic.unwrap_or(0.0)
        } else {
            0.0
        };
        let dxr = self.X[j] + wrap - self.X[i];
        let dxc = self.x[j] + wrap - self.x[i];
        (dxc / dxr, dxr)
    }

    fn acceleration(&self, t: f64) -> Vec<f64> {
        let n = self.X.len();
        let mut f = vec![0.0; n];
        for e in 0..self.n_el() {
            let (fe, _) = self.element(e);
            let p = self.material.uniaxial_p11(fe);
            f[e] += p;
            f[(e + 1) % n] -= p;
        }
        (0..n)
            .map(|i| {
                let b = match &self.body_force {
                    Some(s) => s.body_force(&[self.x[i]], t)[0],
                    None => self.gravity,
                };
                f[i] / self.mass[i] + b
            })
            .collect()
    }

    fn apply_ends(&mut self, t: f64) {
        let last = self.X.len() - 1;
        for (k, node) in [(0, 0), (1, last)] {
            match &self.fixed[k] {
                Some(FixedEnd::Wall) => {
                    self.x[node] = self.X[node];
                    self.v[node] = 0.0;
                }
                Some(FixedEnd::Prescribed(s)) => {
                    let p = s.state_at_reference(&[self.X[node]], t);
                    self.x[node] = p.x[0];
                    self.v[node] = p.v[0];
                }
                None => {}
            }
        }
    }

    fn step(&mut self, dt: f64) -> Result<(), RunError> {
        // Velocity Verlet: v½ = v + ½Δt a(x); x += Δt v½; v = v½ + ½Δt a(x_new).
        for i in 0..self.X.len() {
            self.v[i] += 0.5 * dt * self.accel[i];
            self.x[i] += dt * self.v[i];
        }
        let t = self.time + dt;
        self.apply_ends(t);
        let a = self.acceleration(t);
        for i in 0..self.X.len() {
            self.v[i] += 0.5 * dt * a[i];
        }
        self.apply_ends(t);
        self.accel = a;
        self.time = t;
        self.steps += 1;
        for e in 0..self.n_el() {
            let (fe, _) = self.element(e);
            if !(fe.is_finite() && fe > 0.0) {
                return Err(RunError {
                    kind: RunErrorKind::NonPositiveJacobian,
                    message: format!(
                        "step {}, t = {t:.6e} s: F = {fe:.4e} in element {e}",
                        self.steps
                    ),
                });
            }
        }
        Ok(())
    }
}

impl Solver for Lagrangian1d {
    fn name(&self) -> &'static str {
        "lagrangian_1d"
    }
    fn advance_to(&mut self, t: f64, progress: &mut dyn FnMut(f64)) -> Result<(), RunError> {
        while self.step_toward(t, progress)? {}
        Ok(())
    }
    fn step_toward(&mut self, t: f64, progress: &mut dyn FnMut(f64)) -> Result<bool, RunError> {
        if t - self.time <= 1e-12 * t.abs().max(1e-300) {
            return Ok(false);
        }
        let remaining = t - self.time;
        let dt = if remaining <= self.dt * (1.0 + 1e-9) {
            remaining
        } else {
            self.dt
        };
        self.step(dt)?;
        progress(self.time);
        Ok(true)
    }
    fn time(&self) -> f64 {
        self.time
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn field_samples(&self) -> Vec<Sample> {
        let n = self.X.len();
        (0..self.n_el())
            .map(|e| {
                let (f, dxr) = self.element(e);
                let j = (e + 1) % n;
                let wrap = if j < e {
                    self.periodic.unwrap_or(0.0)
                } else {
                    0.0
                };
                let xm = 0.5 * (self.x[e] + self.x[j] + wrap);
                let xm = match self.periodic {
                    Some(l) if xm >= self.X[0] + l => xm - l,
                    _ => xm,
                };
                let p11 = self.material.uniaxial_p11(f);
                let lateral = mpfv_analytic::compression::uniaxial_strain_stress(&self.material, f);
                let mut sigma = [[0.0; 3]; 3];
                sigma[0][0] = p11;
                sigma[1][1] = lateral[1][1];
                sigma[2][2] = lateral[2][2];
                Sample {
                    x: [xm, 0.0, 0.0],
                    weight: f * dxr,
                    phi: 1.0,
                    rho: self.material.rho0 / f,
                    v: [0.5 * (self.v[e] + self.v[j]), 0.0, 0.0],
                    sigma,
                }
            })
            .collect()
    }
    fn point_samples(&self) -> Vec<PointSample> {
        (0..self.X.len())
            .map(|i| PointSample {
                X: [self.X[i], 0.0, 0.0],
                x: [self.x[i], 0.0, 0.0],
                weight: self.mass[i] / self.material.rho0,
                von_mises: f64::NAN,
            })
            .collect()
    }
    fn probe_displacement(&self, reference: &[f64; 3]) -> [f64; 3] {
        let i = self.nearest_node(reference);
        [self.x[i] - self.X[i], 0.0, 0.0]
    }
    fn probe_position(&self, reference: &[f64; 3]) -> [f64; 3] {
        [self.X[self.nearest_node(reference)], 0.0, 0.0]
    }
    fn timings(&self) -> Option<PhaseTimes> {
        None
    }
    fn diagnostics(&self) -> serde_json::Value {
        serde_json::json!({ "steps": self.steps, "dt": self.dt })
    }
}
