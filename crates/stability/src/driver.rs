//! Runs one stress scene and samples what the studies judge by: energy (kinetic on the mesh,
//! strain on the markers, potential of a uniform gravity), J range, density deviation, and a
//! probe displacement.

use mpfv_verify::Error;
use std::time::Instant;

use mpfv_solver::scene::BodyForceSpec;
use mpfv_solver::{with_sim, AnySimulation, Scene};
use serde::Serialize;

use mpfv_verify::fields::AnalyticFields;

/// One sample of a run.
#[derive(Clone, Debug, Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Kinetic energy on the mesh (J, per unit out-of-plane extent).
    pub kinetic: f64,
    /// Strain energy on the markers.
    pub strain: f64,
    /// Potential energy of the scene's uniform gravity, −Σ m_p g·(x_p − X_p).
    pub potential: f64,
    /// Smallest and largest J over markers.
    pub j_range: [f64; 2],
    /// Largest |ρ_p/ρ0 − 1| over markers.
    pub marker_rho_dev: f64,
    /// Largest |ρ_c/ρ0 − 1| over full cells (φ ≥ 0.99) of the first material.
    pub cell_rho_dev: f64,
    /// Probe displacement (m), when the run has a probe.
    pub probe: Option<[f64; 3]>,
}

impl Sample {
    /// Kinetic + strain + potential.
    pub fn energy(&self) -> f64 {
        self.kinetic + self.strain + self.potential
    }
}

/// A finished (or stopped) run.
#[derive(Clone, Debug, Serialize)]
pub struct Trace {
    /// Samples at every sampling interval.
    pub samples: Vec<Sample>,
    /// The solver's error if the run stopped on one (what, where, when), or why it was cut short.
    pub error: Option<String>,
    /// Steps taken.
    pub steps: u64,
    /// Wall time (s).
    pub wall: f64,
    /// Cells and markers.
    pub sizes: (usize, usize),
}

impl Trace {
    /// The largest energy over the run relative to the first sample's.
    pub fn max_energy_ratio(&self) -> f64 {
        let Some(first) = self.samples.first() else {
            return f64::NAN;
        };
        let e0 = first.energy();
        self.samples
            .iter()
            .map(|s| s.energy() / e0)
            .fold(f64::NAN, f64::max)
    }
}

fn sample(sim: &AnySimulation, gravity: Option<&[f64]>, probe: Option<&[f64; 3]>) -> Sample {
    with_sim!(sim, s => {
        let d = s.diagnostics_now(0.0);
        let m = s.markers();
        let mats = s.materials();
        let mut potential = 0.0;
        let mut marker_rho_dev = 0.0f64;
        for i in 0..m.len() {
            let mat = &mats[m.material[i] as usize];
            if let Some(g) = gravity {
                let mass = mat.rho0 * m.V0[i];
                for (a, ga) in g.iter().enumerate().take(m.x[i].len()) {
                    potential -= mass * ga * (m.x[i][a] - m.X[i][a]);
                }
            }
            marker_rho_dev = marker_rho_dev.max((m.rho[i] / mat.rho0 - 1.0).abs());
        }
        let f = s.cell_fields();
        let rho0 = mats.first().map(|m| m.rho0).unwrap_or(1.0);
        let cell_rho_dev = (0..f.rho.len())
            .filter(|&k| f.phi[k] >= 0.99)
            .map(|k| (f.rho[k] / rho0 - 1.0).abs())
            .fold(0.0, f64::max);
        let probe = probe.map(|r| mpfv_verify::solver::marker_displacement(sim, r));
        Sample {
            t: s.time(),
            kinetic: d.kinetic_energy,
            strain: d.strain_energy,
            potential,
            j_range: [d.min_j, d.max_j],
            marker_rho_dev,
            cell_rho_dev,
            probe,
        }
    })
}

/// Runs `scene` to its end time, sampling every `every` seconds (and at the end). `stop` sees
/// the first and the latest sample and may cut the run short (for example once the energy has
/// clearly blown up); the reason is recorded as the trace's error. A scene that does not
/// validate is an `Err`.
pub fn simulate(
    scene: &Scene,
    every: f64,
    probe: Option<[f64; 3]>,
    stop: &dyn Fn(&Sample, &Sample) -> Option<String>,
) -> Result<Trace, Error> {
    simulate_then(scene, every, probe, stop, &mut |_| {})
}

/// [`simulate`], then `at_end` sees the simulation as it stopped (finished or not).
pub fn simulate_then(
    scene: &Scene,
    every: f64,
    probe: Option<[f64; 3]>,
    stop: &dyn Fn(&Sample, &Sample) -> Option<String>,
    at_end: &mut dyn FnMut(&AnySimulation),
) -> Result<Trace, Error> {
    let mut sim = AnySimulation::new(scene, &AnalyticFields)?;
    let gravity = match &scene.body_force {
        Some(BodyForceSpec::Gravity(g)) => Some(g.clone()),
        _ => None,
    };
    let sizes = sim.sizes();
    let start = Instant::now();
    let end = scene.end_time;
    let mut samples = Vec::new();
    let mut error = None;
    let mut k = 1u64;
    loop {
        let target = (every * k as f64).min(end);
        let r = sim.advance_to(target, &mut |_| {});
        if let Err(e) = r {
            error = Some(e.to_string());
            break;
        }
        let s = sample(&sim, gravity.as_deref(), probe.as_ref());
        let verdict = samples.first().and_then(|first| stop(first, &s));
        samples.push(s);
        if let Some(why) = verdict {
            error = Some(why);
            break;
        }
        if target >= end {
            break;
        }
        k += 1;
    }
    at_end(&sim);
    Ok(Trace {
        samples,
        error,
        steps: sim.steps(),
        wall: start.elapsed().as_secs_f64(),
        sizes,
    })
}

/// A stop rule: energy above `factor` times the first sample's.
pub fn energy_above(factor: f64) -> impl Fn(&Sample, &Sample) -> Option<String> {
    move |first, now| {
        let r = now.energy() / first.energy();
        (!r.is_finite() || r > factor).then(|| {
            format!(
                "stopped at t = {:.4e} s: energy {r:.3e} times the first sample's (> {factor})",
                now.t
            )
        })
    }
}

/// Never stops early.
pub fn run_through(_: &Sample, _: &Sample) -> Option<String> {
    None
}
