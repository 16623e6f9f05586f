//! Skipping what a scene does not need changes nothing: the same run with
//! `set_skip_unneeded(false)` (every pass runs) and with the default gives bitwise identical
//! markers and velocities, for a domain filled with solid (the band and the extensions are
//! skipped) and for a body in void (nothing is skipped), in 2D and 3D.

use mpfv_solver::{with_sim, AnySimulation, NoFields, Scene};

mod common;
use common::{filled_periodic_2d, marker_bits, scene_file};

fn state(scene: &Scene, skip: bool) -> (Vec<u64>, bool) {
    let mut sim = AnySimulation::new(scene, &NoFields).unwrap();
    sim.set_skip_unneeded(skip);
    sim.run(&mut |_| {}).unwrap();
    let mut bits = marker_bits(&sim);
    with_sim!(&sim, s => {
        for v in s.marker_velocities() {
            bits.extend(v.iter().map(|x| x.to_bits()));
        }
        bits.push(s.steps());
        (bits, s.band_skipped())
    })
}

#[test]
fn skipping_unneeded_passes_changes_no_bit() {
    for (name, scene, filled) in [
        ("filled periodic 2D", filled_periodic_2d(0.02), true),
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
    ] {
        let ((on, skipped), (off, skipped_off)) = (state(&scene, true), state(&scene, false));
        assert!(on.len() > 10, "{name}: the run did something");
        assert_eq!(
            skipped, filled,
            "{name}: the band was skipped exactly when there is no void"
        );
        assert!(!skipped_off, "{name}: skipping off skips nothing");
        assert_eq!(on, off, "{name}: skipping changed the result");
    }
}
