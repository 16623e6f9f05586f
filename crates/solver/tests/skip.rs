//! Skipping what a scene does not need changes nothing: the same run with
//! `set_skip_unneeded(false)` (every pass runs) and with the default gives bitwise identical
//! markers, mesh velocities and diagnostics, for a domain filled with solid (the band and the
//! extensions are skipped) and for bodies in void (the cells far from the body are left out of
//! the active set): blocks in 2D and 3D, a clamped cantilever, and a ball flying across a
//! periodic domain (cells enter and leave the set, the set wraps) with the paper's scheme, the
//! improved options, the adjoint force with the B-spline kernel (whose transfer leaves σ out)
//! and every density handling.

use mpfv_solver::{with_sim, AnySimulation, NoFields, Scene};

use crate::common;
use common::{filled_periodic_2d, flying_ball, marker_bits, scene_file};

/// Everything a run leaves: markers (x, F), the mesh velocity of every cell, the step count and
/// the diagnostics history, as bits.
fn state(scene: &Scene, skip: bool) -> (Vec<u64>, bool, usize, usize) {
    let mut sim = AnySimulation::new(scene, &NoFields).unwrap();
    sim.set_skip_unneeded(skip);
    sim.run(&mut |_| {}).unwrap();
    let cells = sim.sizes().0;
    let mut bits = marker_bits(&sim);
    with_sim!(&sim, s => {
        for v in s.marker_velocities() {
            bits.extend(v.iter().map(|x| x.to_bits()));
        }
        for v in s.cell_fields().v {
            bits.extend(v.iter().map(|x| x.to_bits()));
        }
        for d in s.history() {
            bits.extend(
                [d.mesh_mass, d.kinetic_energy, d.max_speed, d.dt]
                    .iter()
                    .chain(&d.momentum)
                    .map(|x| x.to_bits()),
            );
        }
        bits.push(s.steps());
        (bits, s.band_skipped(), s.active_cells(), cells)
    })
}

#[test]
fn skipping_unneeded_passes_changes_no_bit() {
    let improved = serde_json::json!({
        "time_integrator": "verlet", "reconstruction": "van_leer",
        "rusanov_speed": "advective_plus_sound", "transfer": { "fit": "linear" }
    });
    let mut cases = vec![
        ("filled periodic 2D", filled_periodic_2d(0.02), true),
        // Bodies within the active set's reach of every face: every cell is active.
        (
            "2D block in void",
            scene_file("bench_block_2d.json", Some(24), Some(0.002)),
            false,
        ),
        (
            "3D block in void",
            scene_file("bench_block_3d.json", Some(10), Some(0.002)),
            false,
        ),
        // Large enough that the ab2 step fuses its residual into the update in 3D.
        (
            "3D block in void, fused update",
            scene_file("bench_block_3d.json", Some(24), Some(0.0004)),
            false,
        ),
    ];
    // Bodies far from some face: the active set leaves cells out.
    let sparse_from = cases.len();
    cases.extend([
        (
            "2D cantilever (clamp region)",
            scene_file("cantilever_2d.json", Some(40), Some(0.002)),
            false,
        ),
        (
            "flying ball",
            flying_ball(serde_json::json!({}), 0.04),
            false,
        ),
        (
            "flying ball, improved",
            flying_ball(improved.clone(), 0.04),
            false,
        ),
    ]);
    // The adjoint force (σ is not gathered into the cells when skipping), with the B-spline
    // kernel and the improved options.
    let mut adjoint = improved;
    adjoint["stress_force"] = "adjoint".into();
    adjoint["marker_kernel"] = "quadratic_bspline".into();
    cases.push((
        "flying ball, adjoint B-spline, improved",
        flying_ball(adjoint, 0.04),
        false,
    ));
    // The ab2 step's fused update with the linear reconstruction (reaching two cells).
    for recon in ["van_leer", "unlimited"] {
        cases.push((
            "flying ball, ab2 with a linear reconstruction",
            flying_ball(
                serde_json::json!({ "reconstruction": recon, "density": "mesh_density" }),
                0.04,
            ),
            false,
        ));
    }
    for density in [
        "nonconservative",
        "velocity_form",
        "incompressible",
        "mesh_density",
    ] {
        cases.push((
            "flying ball, density handling",
            flying_ball(serde_json::json!({ "density": density }), 0.04),
            false,
        ));
    }
    for (c, (name, scene, filled)) in cases.into_iter().enumerate() {
        let ((on, skipped, active_on, cells), (off, skipped_off, active_off, _)) =
            (state(&scene, true), state(&scene, false));
        assert!(on.len() > 10, "{name}: the run did something");
        assert_eq!(
            skipped, filled,
            "{name}: the band was skipped exactly when there is no void"
        );
        assert!(!skipped_off, "{name}: skipping off skips nothing");
        assert_eq!(active_off, cells, "{name}: skipping off visits every cell");
        if c >= sparse_from {
            assert!(
                active_on < cells,
                "{name}: the active set left out the cells far from the body ({active_on} of {cells})"
            );
        }
        assert_eq!(
            on.len(),
            off.len(),
            "{name}: skipping changed the state's size"
        );
        if let Some(i) = (0..on.len()).find(|&i| on[i] != off[i]) {
            panic!(
                "{name}: skipping changed the result, first at entry {i} of {} ({:e} against {:e})",
                on.len(),
                f64::from_bits(on[i]),
                f64::from_bits(off[i])
            );
        }
    }
}

/// The AB2 history holds only what the density handling reads: mass and momentum for the
/// conservative handlings, momentum alone (8 bytes a cell less in 2D) for the velocity forms,
/// none for `verlet` (whose half-step state takes its place); only `mesh_density` keeps a
/// carried density (8 bytes a cell). Counted on the two-pass step (skipping off). The verlet
/// comparison reads the `linear` kernel under both integrators: the B-spline kernel read at a
/// path's midpoint also keeps a third void-band layer (`extension::band_layers`), whose
/// extension scratch is counted with the cells.
#[test]
fn ab2_history_holds_only_what_the_handling_reads() {
    let cells_bytes = |density: &str, integrator: &str, kernel: &str| {
        let scene = flying_ball(
            serde_json::json!({
                "density": density, "time_integrator": integrator, "marker_kernel": kernel
            }),
            0.04,
        );
        let mut sim = AnySimulation::new(&scene, &NoFields).unwrap();
        // The two-pass step: both integrators store the residual.
        sim.set_skip_unneeded(false);
        (sim.memory().cells, sim.sizes().0)
    };
    let bspline = "quadratic_bspline";
    let (full, n) = cells_bytes("compressible", "ab2", bspline);
    for density in ["nonconservative", "incompressible"] {
        let (momentum, _) = cells_bytes(density, "ab2", bspline);
        assert_eq!(full - momentum, 8 * n, "{density}: no mass history");
    }
    // mesh_density: the full history and its carried density, which no other handling keeps.
    assert_eq!(cells_bytes("mesh_density", "ab2", bspline).0, full + 8 * n);
    // verlet: no history, a half-step state of the same size as the full history.
    assert_eq!(
        cells_bytes("compressible", "verlet", "linear").0,
        cells_bytes("compressible", "ab2", "linear").0
    );
    // With the B-spline kernel, the third band layer's scratch on top (less than a byte a cell).
    let extra = cells_bytes("compressible", "verlet", bspline).0 - full;
    assert!(extra < n, "{extra} bytes more than ab2 for {n} cells");
}

/// The `ab2` step in 2D fuses the residual into the time update and stores no residual field:
/// on the 2D 256² benchmark block the cells hold at least 20 of the residual's 24 bytes a cell
/// less than the two-pass step (the rest is the edges' and the ring's buffers), from the start
/// and after steps; `verlet` stores it either way.
#[test]
fn the_fused_ab2_step_stores_no_residual() {
    let scene = scene_file("bench_block_2d.json", None, None);
    let bytes = |skip: bool| {
        let mut sim = AnySimulation::new(&scene, &NoFields).unwrap();
        sim.set_skip_unneeded(skip);
        let start = sim.memory().cells;
        for _ in 0..2 {
            sim.step_toward(1.0, &mut |_| {}).unwrap();
        }
        assert_eq!(
            sim.memory().cells,
            start,
            "a step allocates no cell storage"
        );
        (start, sim.sizes().0)
    };
    let ((fused, n), (two_pass, _)) = (bytes(true), bytes(false));
    let saved = (two_pass - fused) as f64 / n as f64;
    assert!(
        (20.0..=24.0).contains(&saved),
        "the fused step saves {saved:.2} B a cell (two-pass {two_pass} B, fused {fused} B, {n} cells)"
    );
    let mut verlet = serde_json::to_value(&scene).unwrap();
    verlet["scheme"]["time_integrator"] = "verlet".into();
    let verlet: mpfv_solver::Scene = serde_json::from_value(verlet).unwrap();
    let held = |skip: bool| {
        let mut sim = AnySimulation::new(&verlet, &NoFields).unwrap();
        sim.set_skip_unneeded(skip);
        sim.memory().cells
    };
    assert_eq!(
        held(true),
        held(false),
        "verlet stores its residual either way"
    );
}
