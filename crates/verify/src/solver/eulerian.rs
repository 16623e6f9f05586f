//! The Eulerian marker scheme (mpfv-solver) behind the [`Solver`] trait.

use mpfv_solver::{with_sim, AnySimulation, PhaseTimes};

use super::{PointSample, RunError, Sample, Solver};

/// The marker whose reference position is nearest `reference` (the lowest index on ties): its
/// reference position X and displacement x − X (m); NaN without markers.
pub fn probed_marker(sim: &AnySimulation, reference: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
    with_sim!(sim, s => {
        let m = s.markers();
        let d2 = |i: usize| (0..m.X[i].len()).map(|d| (m.X[i][d] - reference[d]).powi(2)).sum::<f64>();
        let best = (0..m.len()).min_by(|&a, &b| d2(a).total_cmp(&d2(b)).then(a.cmp(&b)));
        match best {
            Some(i) => (pad(m.X[i].len(), |d| m.X[i][d]), pad(m.x[i].len(), |d| m.x[i][d] - m.X[i][d])),
            None => ([f64::NAN; 3], [f64::NAN; 3]),
        }
    })
}

/// Displacement x − X (m) of the marker whose reference position is nearest `reference` (the
/// lowest index on ties); NaN without markers.
pub fn marker_displacement(sim: &AnySimulation, reference: &[f64; 3]) -> [f64; 3] {
    probed_marker(sim, reference).1
}

/// The Eulerian marker scheme behind the trait.
pub struct EulerianMarker(pub crate::guard::Guarded);

/// The first `n` entries from `x`, zero-padded to three.
fn pad(n: usize, x: impl Fn(usize) -> f64) -> [f64; 3] {
    std::array::from_fn(|i| if i < n { x(i) } else { 0.0 })
}

impl Solver for EulerianMarker {
    fn name(&self) -> &'static str {
        "eulerian_marker"
    }
    fn advance_to(&mut self, t: f64, progress: &mut dyn FnMut(f64)) -> Result<(), RunError> {
        self.0
            .advance_to(t, &mut |p| progress(p.time))
            .map_err(RunError::from)
    }
    fn step_toward(&mut self, t: f64, progress: &mut dyn FnMut(f64)) -> Result<bool, RunError> {
        self.0
            .step_toward(t, &mut |p| progress(p.time))
            .map_err(RunError::from)
    }
    fn time(&self) -> f64 {
        self.0.sim.time()
    }
    fn steps(&self) -> u64 {
        self.0.sim.steps()
    }
    fn field_samples(&self) -> Vec<Sample> {
        with_sim!(&self.0.sim, s => {
            let f = s.cell_fields();
            let w = s.mesh().cell_volume();
            (0..f.x.len())
                .filter(|&k| f.solid[k])
                .map(|k| {
                    let d = f.x[k].len();
                    Sample {
                        x: pad(d, |i| f.x[k][i]),
                        weight: w,
                        phi: f.phi[k],
                        rho: f.rho[k],
                        v: pad(d, |i| f.v[k][i]),
                        sigma: std::array::from_fn(|i| pad(d, |j| if i < d { f.sigma[k][(i, j)] } else { 0.0 })),
                    }
                })
                .collect()
        })
    }
    fn point_samples(&self) -> Vec<PointSample> {
        with_sim!(&self.0.sim, s => {
            let m = s.markers();
            let mats = s.materials();
            (0..m.len())
                .map(|i| {
                    let d = m.x[i].len();
                    let sigma = mats[m.material[i] as usize].cauchy_stress(&m.F[i]);
                    PointSample {
                        X: pad(d, |k| m.X[i][k]),
                        x: pad(d, |k| m.x[i][k]),
                        weight: m.V0[i],
                        von_mises: crate::vtk::von_mises(&sigma),
                    }
                })
                .collect()
        })
    }
    fn probe_displacement(&self, reference: &[f64; 3]) -> [f64; 3] {
        marker_displacement(&self.0.sim, reference)
    }
    fn probe_position(&self, reference: &[f64; 3]) -> [f64; 3] {
        probed_marker(&self.0.sim, reference).0
    }
    fn timings(&self) -> Option<PhaseTimes> {
        Some(self.0.sim.timings())
    }
    fn last_good_state(&self) -> Option<serde_json::Value> {
        self.0.last_good().map(crate::guard::state_json)
    }
    fn diagnostics(&self) -> serde_json::Value {
        serde_json::to_value(self.0.sim.history()).unwrap_or_default()
    }
    fn invariants(&self) -> Option<serde_json::Value> {
        serde_json::to_value(self.0.sim.invariants()).ok()
    }
}
