//! A distributed run gives the single-process run's results: the same scene on 1, 2 and 4 ranks
//! (threads exchanging over channels, [`ThreadComm`]: the driver MPI runs, without the MPI
//! library) against `Simulation::run`. The state image — every cell's velocity and every
//! marker's full state — is compared byte for byte where no periodic axis is cut, and to 1e-10
//! relative where one is (the halo then sits a period away from the cells it copies, see
//! `mpfv_solver::distributed`: rounding, amplified like a one-ulp change of the initial state);
//! the diagnostics to 1e-12 relative (sums in another order).
//! A halo shallower than the scheme needs is caught: the same comparison then fails.

use mpfv_solver::distributed::{
    self, state_image, Decomposition, DistributedSimulation, ThreadComm,
};

use mpfv_solver::{Diagnostics, NoFields, Scene, Simulation, ValidScene};

use crate::common;
use common::scene_file;

/// The serial run's image and history.
fn serial<const D: usize>(scene: &ValidScene<D>) -> (Vec<u8>, Vec<Diagnostics>) {
    let mut sim = Simulation::new(scene.clone());
    sim.run(&mut |_| {}).expect("serial run");
    (state_image(&sim), sim.history().to_vec())
}

/// The run on `ranks` threads: rank 0's image, its history and the decomposition.
fn distributed<const D: usize>(
    scene: &ValidScene<D>,
    ranks: usize,
    halo: Option<usize>,
) -> (Vec<u8>, Vec<Diagnostics>, Decomposition<D>) {
    distributed::run_on_threads(scene, ranks, halo).expect("distributed run")
}

/// How the distributed run differs from the serial one: `None` if bitwise, else the largest
/// relative difference (the images must describe the same run: sizes, steps, time).
fn image_difference(a: &[u8], b: &[u8], name: &str) -> Option<f64> {
    distributed::image_difference(a, b).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The diagnostics agree: Δt and the extrema bitwise (with `exact`), the sums to 1e-12.
fn assert_same_diagnostics(a: &[Diagnostics], b: &[Diagnostics], name: &str, exact: bool) {
    assert_eq!(a.len(), b.len(), "{name}: output times");
    for (x, y) in a.iter().zip(b) {
        assert_eq!((x.step, x.markers), (y.step, y.markers), "{name}");
        let close = |p: f64, q: f64, what: &str| {
            let s = p.abs().max(q.abs()).max(1e-300);
            assert!(
                (p - q).abs() <= 1e-12 * s,
                "{name}: {what} {p:e} against {q:e} at step {}",
                x.step
            );
        };
        let extremum = |p: f64, q: f64, what: &str| {
            if exact {
                assert_eq!(
                    p.to_bits(),
                    q.to_bits(),
                    "{name}: {what} at step {}",
                    x.step
                );
            } else {
                close(p, q, what);
            }
        };
        close(x.marker_mass, y.marker_mass, "marker mass");
        close(x.mesh_mass, y.mesh_mass, "mesh mass");
        close(x.kinetic_energy, y.kinetic_energy, "kinetic energy");
        close(x.strain_energy, y.strain_energy, "strain energy");
        close(x.inflow_mass, y.inflow_mass, "inflow mass");
        close(x.outflow_mass, y.outflow_mass, "outflow mass");
        extremum(x.dt, y.dt, "Δt");
        extremum(x.min_j, y.min_j, "min J");
        extremum(x.max_j, y.max_j, "max J");
        extremum(x.max_speed, y.max_speed, "max speed");
        let pscale = x
            .momentum
            .iter()
            .chain(&y.momentum)
            .fold(0.0_f64, |m, p| m.max(p.abs()));
        for (p, q) in x.momentum.iter().zip(&y.momentum) {
            assert!(
                (p - q).abs() <= 1e-12 * pscale,
                "{name}: momentum {p:e} against {q:e}"
            );
        }
    }
}

/// The image differences on each number of ranks (`None`: bitwise), the diagnostics checked.
fn check<const D: usize>(name: &str, scene: &Scene, ranks: &[usize]) -> Vec<Option<f64>> {
    let valid = scene.validate::<D>(&NoFields).expect("scene");
    let (image, history) = serial(&valid);
    ranks
        .iter()
        .map(|&n| {
            let (img, hist, layout) = distributed(&valid, n, None);
            let label = format!("{name} on {n} ranks ({:?})", layout.dims);
            let diff = image_difference(&image, &img, &label);
            assert_same_diagnostics(&history, &hist, &label, diff.is_none());
            eprintln!("{label}: {diff:?}");
            diff
        })
        .collect()
}

/// `f` of each rank's part of `valid` on `ranks` thread ranks, in rank order.
fn on_ranks<const D: usize, T: Send + 'static>(
    valid: &ValidScene<D>,
    ranks: usize,
    f: fn(DistributedSimulation<D, ThreadComm>) -> T,
) -> Vec<T> {
    let handles: Vec<_> = ThreadComm::group(ranks)
        .into_iter()
        .map(|comm| {
            let valid = valid.clone();
            std::thread::spawn(move || {
                f(DistributedSimulation::new(valid, comm, None).expect("part"))
            })
        })
        .collect();
    handles
        .into_iter()
        .map(|h| h.join().expect("a rank"))
        .collect()
}

/// A ball flying through a box (2D, slip walls, or periodic on every face), crossing the
/// middle of both axes, so that its markers migrate between the ranks of a 2×2 grid.
/// The scheme's options are over the paper's preset unless they name one.
fn flying_ball(mut scheme: serde_json::Value, periodic: bool) -> Scene {
    if scheme.get("preset").is_none() {
        scheme["preset"] = serde_json::json!("paper");
    }
    let face = if periodic { "periodic" } else { "slip" };
    let j = serde_json::json!({
        "dimension": 2,
        "domain": { "min": [0.0, 0.0], "max": [1.0, 0.75], "cells": [64, 48] },
        "boundaries": { "x_min": face, "x_max": face, "y_min": face, "y_max": face },
        "bodies": [{ "shape": { "ball": { "centre": [0.32, 0.26], "radius": 0.12 } },
                     "material": { "E": 1.0e6, "nu": 0.3, "rho0": 1000.0 },
                     "velocity": [30.0, 12.0] }],
        "scheme": scheme,
        "end_time": 0.01,
        // The nonconservative and incompressible handlings break this flight (J grows to 7–9,
        // the energy by 60–80%: the watchdog stops them); the exchange is checked all the same.
        "output": { "invariants": "warn" }
    });
    Scene::from_json(&j.to_string()).expect("flying ball scene")
}

fn improved() -> serde_json::Value {
    serde_json::json!({
        "time_integrator": "verlet", "reconstruction": "van_leer",
        "rusanov_speed": "advective_plus_sound", "transfer": { "fit": "linear" }
    })
}

/// Walls, a clamped region, bodies in void, markers migrating between ranks, the paper's scheme
/// and the improved one, every density handling: bitwise on 1, 2 and 4 ranks.
#[test]
fn non_periodic_scenes_are_bitwise_on_1_2_4_ranks() {
    let mut cases = vec![
        (
            "2D block in void",
            scene_file("bench_block_2d.json", Some(32), Some(0.002)),
        ),
        (
            "2D cantilever",
            scene_file("cantilever_2d.json", Some(48), Some(0.002)),
        ),
        ("flying ball", flying_ball(serde_json::json!({}), false)),
        ("flying ball, improved", flying_ball(improved(), false)),
        (
            "flying ball, recommended",
            flying_ball(serde_json::json!({ "preset": "recommended" }), false),
        ),
    ];
    for density in [
        "nonconservative",
        "velocity_form",
        "incompressible",
        "mesh_density",
    ] {
        cases.push((
            density,
            flying_ball(serde_json::json!({ "density": density }), false),
        ));
    }
    for (name, scene) in &cases {
        let diffs = check::<2>(name, scene, &[1, 2, 4]);
        assert!(
            diffs.iter().all(Option::is_none),
            "{name}: not bitwise: {diffs:?}"
        );
    }
    let block = scene_file("bench_block_3d.json", Some(28), Some(0.002));
    let diffs = check::<3>("3D block in void", &block, &[2, 4]);
    assert!(
        diffs.iter().all(Option::is_none),
        "3D: not bitwise: {diffs:?}"
    );
}

/// `file` (cells per axis, end time) with `scheme`'s options set over the file's.
fn scene_with(file: &str, cells: usize, end: f64, scheme: serde_json::Value) -> Scene {
    let path = format!(
        "{}/../../verification/scenes/{file}",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut j: serde_json::Value = serde_json::from_str(&text).expect("scene JSON");
    let dim = j["dimension"].as_u64().expect("dimension") as usize;
    j["domain"]["cells"] = serde_json::json!(vec![cells; dim]);
    j["end_time"] = serde_json::json!(end);
    for (k, v) in scheme.as_object().expect("options") {
        j["scheme"][k] = v.clone();
    }
    Scene::from_json(&j.to_string()).expect("scene")
}

/// A step refreshes its halo after each phase: every option that changes a phase's stencil or
/// the fields it writes (the adjoint force read from the markers, with the marker kernels and
/// their extrapolated velocity, the face reconstructions, the linear and wider transfers,
/// midpoint marker paths, damping, fixed regions as walls; `verlet` with its half kick, drift and
/// closing transfer) gives the single process's bytes on 2 and 4 ranks with the default halo.
#[test]
fn per_phase_exchange_is_bitwise_for_every_option() {
    let ball = |o: serde_json::Value| flying_ball(o, false);
    let cases = [
        (
            "adjoint force",
            ball(serde_json::json!({ "stress_force": "adjoint" })),
        ),
        (
            "adjoint force, linear kernel",
            ball(serde_json::json!({ "stress_force": "adjoint", "marker_kernel": "linear" })),
        ),
        (
            "adjoint force, B-spline kernel",
            ball(serde_json::json!({
                "stress_force": "adjoint", "marker_kernel": "quadratic_bspline"
            })),
        ),
        (
            "divergence with the null-mode control",
            ball(serde_json::json!({
                "preset": "paper", "stress_force": "divergence_hourglass"
            })),
        ),
        (
            "van Leer",
            ball(serde_json::json!({ "reconstruction": "van_leer" })),
        ),
        (
            "unlimited",
            ball(serde_json::json!({ "reconstruction": "unlimited" })),
        ),
        (
            "linear fit, sound speed",
            ball(serde_json::json!({
                "transfer": { "fit": "linear" }, "rusanov_speed": "advective_plus_sound"
            })),
        ),
        (
            "Shepard, radius 2.6",
            ball(serde_json::json!({ "transfer": { "weight": "shepard", "radius": 2.6 } })),
        ),
        (
            "midpoint paths, damping",
            ball(serde_json::json!({
                "advection": "midpoint", "damping": 50.0, "f_update": "explicit_euler"
            })),
        ),
        (
            "cantilever, wall regions",
            scene_with(
                "cantilever_2d.json",
                48,
                0.002,
                serde_json::json!({ "region_boundary": "wall" }),
            ),
        ),
        (
            "verlet",
            ball(serde_json::json!({ "time_integrator": "verlet" })),
        ),
        (
            "verlet, improved, mesh density",
            ball({
                let mut o = improved();
                o["density"] = serde_json::json!("mesh_density");
                o
            }),
        ),
        (
            "verlet, adjoint force, B-spline kernel, damping",
            ball(serde_json::json!({
                "time_integrator": "verlet", "stress_force": "adjoint",
                "marker_kernel": "quadratic_bspline", "damping": 50.0
            })),
        ),
        (
            "cantilever, verlet, wall regions",
            scene_with(
                "cantilever_2d.json",
                48,
                0.002,
                serde_json::json!({ "time_integrator": "verlet", "region_boundary": "wall" }),
            ),
        ),
    ];
    for (name, scene) in &cases {
        let diffs = check::<2>(name, scene, &[2, 4]);
        assert!(
            diffs.iter().all(Option::is_none),
            "{name}: not bitwise: {diffs:?}"
        );
    }
}

/// The communication model counts what the exchange sends: rank 0 of a ball split in two along
/// x (one neighbour, a slab of H × 48 cells per exchange) sends `cell_values` per cell at the
/// start, then per step `stage_values` (and a `verlet` run's first step its opening transfer's).
#[test]
fn the_exchange_sends_the_modelled_cell_values() {
    use distributed::{cell_values, halo_depth, opening_transfer_values, stage_values};
    use mpfv_solver::scene::TimeIntegrator;
    let schemes = [
        serde_json::json!({}),
        serde_json::json!({ "density": "mesh_density" }),
        serde_json::json!({ "stress_force": "adjoint", "marker_kernel": "linear" }),
        improved(),
    ];
    for scheme in schemes {
        let valid = flying_ball(scheme.clone(), false)
            .validate::<2>(&NoFields)
            .expect("scene");
        let runs = on_ranks(&valid, 2, |mut d| {
            d.run(&mut |_| {}).expect("run");
            (d.bytes_sent().0, d.steps(), d.decomposition())
        });
        let (bytes, steps, layout) = runs[0];
        assert_eq!(layout.dims, [2, 1], "{scheme}");
        let h = halo_depth(&valid);
        assert_eq!(layout.halo, h);
        // The first `verlet` step also refreshes after its opening transfer.
        let opening = match valid.scheme.time_integrator {
            TimeIntegrator::Verlet => opening_transfer_values(2),
            TimeIntegrator::Ab2 => 0,
        };
        let values = cell_values(2, &valid.scheme)
            + opening
            + steps as usize * stage_values(2, &valid.scheme);
        assert_eq!(
            bytes as usize,
            8 * h * 48 * values,
            "{scheme}: {steps} steps"
        );
    }
}

/// Periodic on every face (a cut periodic axis): the same to 1e-10 relative.
#[test]
fn periodic_scenes_agree_to_rounding_on_2_4_ranks() {
    for (name, scene) in [
        (
            "periodic flying ball",
            flying_ball(serde_json::json!({}), true),
        ),
        (
            "periodic flying ball, improved",
            flying_ball(improved(), true),
        ),
    ] {
        for d in check::<2>(name, &scene, &[2, 4]) {
            assert!(d.unwrap_or(0.0) < 1e-10, "{name}: {d:?}");
        }
    }
}

/// A body across the periodic faces from the start, with the carried mesh density: the cells
/// next to a cut periodic face must see the markers across it from the first transfer on (the
/// part's halo beyond the face is outside the domain, where none is seeded), else the carried
/// density keeps the first transfer's error. Before the parts initialised again after their
/// first exchange, this block's mesh mass at t = 0 was 7.8e-3 off on 2 ranks, and mms_2d's
/// `mesh_density` state 3.9e-2 at its end.
#[test]
fn a_body_across_a_cut_periodic_face_starts_whole() {
    let j = serde_json::json!({
        "dimension": 2,
        "domain": { "min": [0.0, 0.0], "max": [1.0, 1.0], "cells": [32, 32] },
        "boundaries": { "x_min": "periodic", "x_max": "periodic",
                        "y_min": "periodic", "y_max": "periodic" },
        "bodies": [{ "shape": { "box": { "min": [0.0, 0.0], "max": [1.0, 1.0] } },
                     "material": { "model": "neo_hookean", "E": 1e6, "nu": 0.3, "rho0": 1000.0 },
                     "velocity": [1.0, 0.5] }],
        "scheme": { "density": "mesh_density" },
        "end_time": 0.01,
        "output": { "interval": 0.005 }
    });
    let scene = Scene::from_json(&j.to_string()).expect("scene");
    let valid = scene.validate::<2>(&NoFields).expect("scene");
    let (image, history) = serial(&valid);
    for ranks in [2, 4] {
        let (img, hist, layout) = distributed(&valid, ranks, None);
        let d = image_difference(&image, &img, "periodic block").unwrap_or(0.0);
        let dd = distributed::diagnostics_difference(&history, &hist).expect("same rows");
        assert!(
            d < 1e-10 && dd < 1e-10,
            "{ranks} ranks {:?}: state {d:e}, diagnostics {dd:e}",
            layout.dims
        );
    }
}

/// The diagnostics comparison finds a difference of one value, relative to its kind's scale.
#[test]
fn diagnostics_difference_measures_one_changed_value() {
    let scene = flying_ball(serde_json::json!({}), false);
    let valid = scene.validate::<2>(&NoFields).expect("scene");
    let (_, history) = serial(&valid);
    assert_eq!(
        distributed::diagnostics_difference(&history, &history),
        Ok(0.0)
    );
    let mut other = history.clone();
    let last = other.len() - 1;
    let e = other[last].kinetic_energy;
    other[last].kinetic_energy = e * (1.0 + 1e-6);
    let scale = history
        .iter()
        .flat_map(|d| [d.kinetic_energy, d.strain_energy])
        .fold(0.0_f64, f64::max);
    let d = distributed::diagnostics_difference(&history, &other).expect("same rows");
    assert!((d - e * 1e-6 / scale).abs() <= 1e-3 * d, "{d:e}");
    other.pop();
    assert!(distributed::diagnostics_difference(&history, &other).is_err());
}

/// The comparison can fail: with a halo shallower than the scheme's reach the results differ
/// (the first depth that gives bitwise results is printed, for the record).
#[test]
fn a_shallower_halo_changes_the_results() {
    for (name, scene) in [
        ("flying ball", flying_ball(serde_json::json!({}), false)),
        ("flying ball, improved", flying_ball(improved(), false)),
        (
            "flying ball, recommended",
            flying_ball(serde_json::json!({ "preset": "recommended" }), false),
        ),
    ] {
        let valid = scene.validate::<2>(&NoFields).expect("scene");
        let (image, _) = serial(&valid);
        let differs = |halo: usize| {
            let (img, _, _) = distributed(&valid, 2, Some(halo));
            image_difference(&image, &img, name).is_some()
        };
        assert!(differs(1), "{name}: a one-cell halo changes the results");
        let first_bitwise = (2..=32).find(|&h| !differs(h));
        eprintln!("{name}: bitwise from a halo of {first_bitwise:?} cells");
    }
}

/// A run that fails stops every rank at the step the single-process run stops at: the failing
/// rank with its error (where and when, the cell by its global index), the others naming it.
#[test]
fn a_failing_rank_stops_every_rank_at_the_same_step() {
    let scene = flying_ball(serde_json::json!({ "cfl": 2.0 }), false);
    let valid = scene.validate::<2>(&NoFields).expect("scene");
    let mut sim = Simulation::new(valid.clone());
    let serial = sim.run(&mut |_| {}).expect_err("C = 2 diverges");
    let when = serial.to_string();
    let when = &when[..when.find(" s:").expect("step and time")];
    let results = on_ranks(&valid, 2, |mut d| {
        let e = d.run(&mut |_| {}).expect_err("diverges on some rank");
        (d.steps(), e)
    });
    let mut own = 0;
    for (rank, (steps, e)) in results.iter().enumerate() {
        assert_eq!(
            *steps,
            sim.steps(),
            "rank {rank} stopped at the serial run's step"
        );
        let text = e.to_string();
        assert!(
            text.contains(when),
            "rank {rank}: {text} (serial: {serial})"
        );
        if e.kind() != "distributed" {
            own += 1;
            assert_eq!(e.kind(), serial.kind(), "rank {rank}: {e}");
        }
    }
    assert!(own >= 1, "a rank reported its own failure: {results:?}");
}
