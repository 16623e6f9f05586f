//! How long a scene would run, counted before anything is allocated: the frames it would record
//! (`end_time / output.interval`) and a lower bound on the steps it would take
//! (`end_time / dt`, with `dt` the fixed `scheme.dt` or the largest the Courant condition allows
//! at rest, `cfl · h_min / c_p`). A scene over either limit is refused with the count, the limit
//! and the field that drives it, unless the caller allows it ([`allow_long_runs`]): a typo in
//! `end_time` or `output.interval` then costs a message, not a day or the machine's memory.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::scene::{SceneError, ValidScene};

/// Most frames (diagnostics records, VTK frames, probe rows) a scene may ask for: a million
/// frames of a probe history is already more than any plot shows.
pub const MAX_FRAMES: f64 = 1.0e6;
/// Most steps a scene may imply: 1e8 steps of the smallest 1D scene (about a microsecond per
/// cell-step on 100 cells) are already more than a day on one core.
pub const MAX_STEPS: f64 = 1.0e8;

static ALLOW: AtomicBool = AtomicBool::new(false);

/// Lets scenes through that imply more than [`MAX_STEPS`] steps or [`MAX_FRAMES`] frames.
pub fn allow_long_runs(yes: bool) {
    ALLOW.store(yes, Ordering::Relaxed);
}

/// The frames a scene records: one per output interval, the first and the last.
pub fn frames<const D: usize>(scene: &ValidScene<D>) -> f64 {
    (scene.end_time / scene.output_interval).ceil() + 1.0
}

/// A lower bound on the steps: the run's time step never exceeds the fixed `scheme.dt`, nor
/// `cfl · h_min / c_p` with the fastest body's small-strain P-wave speed (the Courant condition
/// at rest; motion, compression and the output times only shorten it). `None` without bodies.
pub fn steps_lower_bound<const D: usize>(scene: &ValidScene<D>) -> Option<f64> {
    if let Some(dt) = scene.scheme.dt {
        return Some(scene.end_time / dt);
    }
    let c = scene
        .bodies
        .iter()
        .map(|b| b.material.p_wave_speed_small_strain())
        .fold(0.0_f64, f64::max);
    if c <= 0.0 {
        return None;
    }
    Some(scene.end_time * c / (scene.scheme.cfl * h_min(scene)))
}

/// The smallest cell size (m).
fn h_min<const D: usize>(scene: &ValidScene<D>) -> f64 {
    let h = scene.cell_size();
    (0..D).map(|d| h[d]).fold(f64::INFINITY, f64::min)
}

/// Refuses a scene over [`MAX_STEPS`] (naming `end_time`, or `scheme.dt` when it is fixed) or
/// [`MAX_FRAMES`] (naming `output.interval`), unless allowed. The steps first: an `end_time`
/// far too long also means too many frames, and the field to name is then `end_time`.
pub fn check<const D: usize>(scene: &ValidScene<D>) -> Result<(), SceneError> {
    if ALLOW.load(Ordering::Relaxed) {
        return Ok(());
    }
    if let Some(steps) = steps_lower_bound(scene) {
        if steps > MAX_STEPS {
            let (path, why) = match scene.scheme.dt {
                Some(dt) => (
                    "scheme.dt",
                    format!("{dt:e} s with end_time {:e} s means", scene.end_time),
                ),
                None => (
                    "end_time",
                    format!(
                        "{:e} s at the Courant number {} (scheme.cfl) on cells of {:.3e} m (domain.cells) means at least",
                        scene.end_time,
                        scene.scheme.cfl,
                        h_min(scene)
                    ),
                ),
            };
            return Err(SceneError::new(
                path,
                format!(
                    "{why} {steps:.3e} steps, more than the limit of {MAX_STEPS:.0e}; \
                     lower end_time, use fewer cells or a larger scheme.cfl, or allow it anyway (--allow-long-run)"
                ),
            ));
        }
    }
    let frames = frames(scene);
    if frames > MAX_FRAMES {
        return Err(SceneError::new(
            "output.interval",
            format!(
                "{:e} s with end_time {:e} s means {frames:.3e} frames, more than the limit of {MAX_FRAMES:.0e}; \
                 raise output.interval (or lower end_time), or allow it anyway (--allow-long-run)",
                scene.output_interval, scene.end_time
            ),
        ));
    }
    Ok(())
}
