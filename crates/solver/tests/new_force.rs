//! A stress force added as one file in `crates/solver/src/force/` and one registry line
//! (`divergence_hourglass`, `force/hourglass.rs`) is a scene option with nothing else written
//! for it: the scene names it, validation accepts it, the step runs it (the stored-residual path
//! in 1D, the fused `ab2` pass in 2D and the `verlet` kicks), and the result is the same for one
//! and two threads. Its defining properties are tested beside it; the distributed exchange in
//! `tests/distributed.rs`.

use mpfv_solver::force::StressForce;
use mpfv_solver::{AnySimulation, NoFields, Scene};

use crate::common;
use common::{flying_ball, marker_bits, scene_file};

fn run(scene: &Scene, threads: usize) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim =
            AnySimulation::new(scene, &NoFields).expect("the scene names a registered force");
        sim.run(&mut |_| {}).expect("run");
        marker_bits(&sim)
    })
}

#[test]
fn a_registered_force_is_a_scene_option() {
    assert!(StressForce::ALL.contains(&StressForce::DivergenceHourglass));
    let scheme = serde_json::json!({ "preset": "paper", "stress_force": "divergence_hourglass" });
    // 1D: a bar hitting a wall.
    let mut impact = scene_file("distributed/impact_1d.json", None, Some(0.015));
    impact.scheme = serde_json::from_value(scheme.clone()).unwrap();
    let mut verlet = scheme.clone();
    verlet["time_integrator"] = "verlet".into();
    for scene in [
        impact,
        flying_ball(scheme, 0.004),
        flying_ball(verlet, 0.004),
    ] {
        let one = run(&scene, 1);
        assert!(!one.is_empty());
        assert_eq!(one, run(&scene, 2), "1 and 2 threads differ");
    }
    // And it is the force that ran: the paper's divergence alone gives other bits.
    let paper = serde_json::json!({ "preset": "paper" });
    let ours = serde_json::json!({ "preset": "paper", "stress_force": "divergence_hourglass" });
    assert_ne!(
        run(&flying_ball(paper, 0.004), 1),
        run(&flying_ball(ours, 0.004), 1)
    );
}
