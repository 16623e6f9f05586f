//! 1D periodic standing wave u(X, t) = A sin(2πX) sin(ωt), ω = 2πc, run for one period.
use crate::common;

use common::*;
use mpfv_solver::Simulation;

/// Marker mass is conserved exactly (markers carry it), and after one period the velocity
/// returns to its initial profile: within 6% of the amplitude at 64 cells and 3% at 128, with the
/// error halving under refinement (the paper's scheme is first order in time at fixed CFL:
/// F and x are advanced with v^{n+1}).
#[test]
fn standing_wave_returns_after_one_period_and_conserves_marker_mass() {
    let a = 1e-5;
    let period = 1.0 / wave_speed();
    let vmax = a * 2.0 * std::f64::consts::PI * wave_speed();
    let mut errors = Vec::new();
    for (n, tol) in [(64usize, 0.06), (128, 0.03)] {
        let scene = periodic_bar(n, "hookean", period)
            .validate::<1>(&sine_fields(a))
            .unwrap();
        let mut sim = Simulation::new(scene);
        let v0 = sim.cell_fields().v;
        sim.run(&mut |_| {}).unwrap();
        assert!((sim.time() - period).abs() < 1e-12 * period);
        let v1 = sim.cell_fields().v;
        let err = v1
            .iter()
            .zip(&v0)
            .map(|(a, b)| (a - b)[0].abs())
            .fold(0.0, f64::max)
            / vmax;
        assert!(
            err < tol,
            "n = {n}: max velocity error {err:.3e} of the amplitude, tolerance {tol}"
        );
        let h = sim.history();
        let (m0, m1) = (h[0].marker_mass, h.last().unwrap().marker_mass);
        assert_eq!(m0, m1, "marker mass must be conserved exactly");
        errors.push(err);
    }
    let order = (errors[0] / errors[1]).log2();
    assert!(
        order > 0.8,
        "observed order {order:.2} between 64 and 128 cells"
    );
}

/// A uniform state is a fixed point: a periodic block at rest, undeformed, stays so exactly.
#[test]
fn uniform_state_is_a_fixed_point() {
    for model in ["hookean", "saint_venant_kirchhoff", "neo_hookean"] {
        let scene = periodic_bar(16, model, 0.01)
            .validate::<1>(&sine_fields(0.0))
            .unwrap();
        let mut sim = Simulation::new(scene);
        sim.run(&mut |_| {}).unwrap();
        let f = sim.cell_fields();
        assert!(f.v.iter().all(|v| v[0] == 0.0), "{model}");
        assert!(
            sim.markers()
                .F
                .iter()
                .all(|f| *f == nalgebra::Matrix3::identity()),
            "{model}"
        );
    }
}
