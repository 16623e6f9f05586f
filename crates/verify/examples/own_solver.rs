//! Your own solver through mpfv's studies: a small, real outside solver — a Lax–Wendroff scheme
//! for 1D linear elastic waves in uniaxial strain, written here and knowing nothing of mpfv's
//! scheme — registered under a name, named by a case's variants, and run through the built-in
//! standing-wave case with its orders of accuracy in the report.
//!
//! ```sh
//! cargo run --release -p mpfv-verify --example own_solver -- [OUT_DIR]
//! ```
//!
//! writes `OUT_DIR/wave_standing_1d/` (default `target/own_solver`): `results.json`, the
//! convergence charts with their CSV and pgfplots data, `errors.tex`, and prints the orders.
//! Lax–Wendroff is second order, so the observed orders are about 2.

use mpfv_verify::solver::{register_solver, RunError, Sample, Solver};
use mpfv_verify::Error;

/// ρ0 v_t = σ_x, σ_t = M v_x on a periodic bar of `n` cells (M the P-wave modulus of uniaxial
/// strain), by Lax–Wendroff on the cell averages, Δt = CFL·h/c.
pub struct LaxWendroff {
    h: f64,
    rho0: f64,
    modulus: f64,
    dt: f64,
    t: f64,
    steps: u64,
    v: Vec<f64>,
    s: Vec<f64>,
}

impl LaxWendroff {
    /// The solver for a case's scene: 1D, periodic, one Hookean body filling the domain, its
    /// initial state the scene's named field at t = 0.
    pub fn new(scene: &mpfv_solver::Scene) -> Result<Self, RunError> {
        let refuse = |m: &str| RunError::scene(format!("lax_wendroff_1d: {m}"));
        if scene.dimension != 1 {
            return Err(refuse("1D scenes only"));
        }
        let body = scene
            .bodies
            .first()
            .ok_or_else(|| refuse("the scene has no body"))?;
        let (e, nu, rho0) = (
            body.material.youngs_modulus,
            body.material.nu,
            body.material.rho0,
        );
        let modulus = e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let n = scene.domain.cells[0];
        let (x0, x1) = (scene.domain.min[0], scene.domain.max[0]);
        let h = (x1 - x0) / n as f64;
        let initial = scene
            .initial
            .as_ref()
            .ok_or_else(|| refuse("needs a named initial field"))?;
        let exact = mpfv_verify::fields::solution::<1>(initial, scene)
            .map_err(|m| refuse(&m.to_string()))?;
        let (mut v, mut s) = (vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let state = exact.state(&[x0 + (i as f64 + 0.5) * h], 0.0);
            v[i] = state.v[0];
            s[i] = state.sigma[0][0];
        }
        let c = (modulus / rho0).sqrt();
        Ok(Self {
            h,
            rho0,
            modulus,
            dt: 0.5 * h / c,
            t: 0.0,
            steps: 0,
            v,
            s,
        })
    }

    /// One Lax–Wendroff step of length `dt` (periodic neighbours).
    fn step(&mut self, dt: f64) {
        let n = self.v.len();
        let (a, b) = (1.0 / self.rho0, self.modulus);
        let (r, r2) = (dt / (2.0 * self.h), dt * dt / (2.0 * self.h * self.h));
        let (v, s) = (&self.v, &self.s);
        let mut nv = vec![0.0; n];
        let mut ns = vec![0.0; n];
        for i in 0..n {
            let (l, rr) = ((i + n - 1) % n, (i + 1) % n);
            nv[i] = v[i] + a * r * (s[rr] - s[l]) + a * b * r2 * (v[rr] - 2.0 * v[i] + v[l]);
            ns[i] = s[i] + b * r * (v[rr] - v[l]) + a * b * r2 * (s[rr] - 2.0 * s[i] + s[l]);
        }
        self.v = nv;
        self.s = ns;
        self.t += dt;
        self.steps += 1;
    }
}

impl Solver for LaxWendroff {
    fn name(&self) -> &'static str {
        "lax_wendroff_1d"
    }
    fn step_toward(&mut self, t: f64, _progress: &mut dyn FnMut(f64)) -> Result<bool, RunError> {
        let left = t - self.t;
        if left <= 1e-12 * t.abs().max(1.0) {
            return Ok(false);
        }
        self.step(left.min(self.dt));
        Ok(true)
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn field_samples(&self) -> Vec<Sample> {
        (0..self.v.len())
            .map(|i| {
                let mut sigma = [[0.0; 3]; 3];
                sigma[0][0] = self.s[i];
                Sample::inside(
                    [(i as f64 + 0.5) * self.h, 0.0, 0.0],
                    self.h,
                    self.rho0,
                    [self.v[i], 0.0, 0.0],
                    sigma,
                )
            })
            .collect()
    }
}

/// Registers the solver and runs the standing-wave case with it beside the paper's scheme;
/// returns the case's result.
/// `quick`: the case's quick levels.
pub fn run(out: &std::path::Path, quick: bool) -> Result<mpfv_verify::study::CaseResult, Error> {
    register_solver("lax_wendroff_1d", |scene| {
        Ok(Box::new(LaxWendroff::new(scene)?) as Box<dyn Solver>)
    })?;
    let text = include_str!("../../../verification/wave_standing_1d.json");
    let mut case: serde_json::Value =
        serde_json::from_str(text).map_err(|e| Error::Input(e.to_string()))?;
    // The case's own variants and gates are the marker scheme's; this run compares the outside
    // solver with the paper's scheme.
    case["variants"] = serde_json::json!([
        { "name": "lax_wendroff", "solver": "lax_wendroff_1d" },
        { "name": "compressible", "scheme": { "density": "compressible" } }
    ]);
    case["gates"] = serde_json::json!([]);
    case["comparison"] = serde_json::Value::Null;
    case["decomposition"] = serde_json::Value::Null;
    let case = mpfv_verify::load_case("wave_standing_1d.json (own solver)", &case.to_string())?;
    let never = std::sync::atomic::AtomicBool::new(false);
    let result = mpfv_verify::run_case(
        &case,
        if quick {
            mpfv_verify::Suite::Quick
        } else {
            mpfv_verify::Suite::Default
        },
        &never,
        &mut |_, _| {},
        &mut |_| {},
    );
    mpfv_verify::report::write_case(out, &result)?;
    Ok(result)
}

/// The orders of a variant's measures in a case result.
pub fn orders(result: &mpfv_verify::study::CaseResult, variant: &str) -> Vec<(String, f64)> {
    result
        .variants
        .iter()
        .filter(|v| v.name == variant)
        .flat_map(|v| v.analyses.iter().map(|a| (a.measure.clone(), a.fitted)))
        .collect()
}

#[allow(dead_code)]
fn main() -> std::process::ExitCode {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "target/own_solver".to_string());
    match run(std::path::Path::new(&out), false) {
        Ok(result) => {
            for variant in ["lax_wendroff", "compressible"] {
                for (measure, order) in orders(&result, variant) {
                    println!("{variant:>14} {measure:<18} observed order {order:.2}");
                }
            }
            println!("report: {out}/{}/", result.name);
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
