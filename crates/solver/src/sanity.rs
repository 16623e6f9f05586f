//! Physical sanity before the first step: a material no solid has, or an initial motion far past
//! what the scheme resolves, is refused with the fields that imply it, the number they imply and
//! the allowed range, unless the caller allows extremes ([`allow_extremes`]). Without this check
//! such a scene stops at step 0 with a collapsed time step, or runs to a silent wrong result.
//!
//! The time step itself is bounded by [`crate::limits`]: a step below `end_time / MAX_STEPS` is
//! refused there, naming `end_time` or `scheme.dt`.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::scene::{SceneError, ValidScene};

/// Largest small-strain P-wave speed a body may have (m/s). The fastest solids are near
/// 1.8e4 m/s (diamond; beryllium 1.29e4 m/s): 1e5 leaves a factor of five for stiff
/// manufactured materials, and anything beyond it is a typo in `E` or `rho0`.
pub const MAX_SOUND_SPEED: f64 = 1.0e5;

/// Largest initial speed of a body, or speed of a region, as a multiple of the slowest body's
/// P-wave speed. Hypervelocity impacts of metals reach Mach 2–3; ten is far beyond any solid
/// the scheme's Courant condition (set by the sound speed, not the advection) resolves.
pub const MAX_MACH: f64 = 10.0;

static ALLOW: AtomicBool = AtomicBool::new(false);

/// Lets scenes through that exceed [`MAX_SOUND_SPEED`] or [`MAX_MACH`].
pub fn allow_extremes(yes: bool) {
    ALLOW.store(yes, Ordering::Relaxed);
}

/// Sample points per axis of a body's bounds at which a velocity field is evaluated.
const SAMPLES_PER_AXIS: usize = 17;

/// The largest speed of body `b`'s initial velocity: the uniform one, or the field's at a grid
/// of points inside the shape (the corners and centre of its bounds included).
fn largest_initial_speed<const D: usize>(scene: &ValidScene<D>, b: usize) -> f64 {
    let body = &scene.bodies[b];
    let Some(field) = &body.velocity_field else {
        return body.velocity.norm();
    };
    let (lo, hi) = body.shape.bounds();
    let n = SAMPLES_PER_AXIS;
    let mut speed = 0.0f64;
    for k in 0..n.pow(D as u32) {
        let mut rem = k;
        let mut x = lo;
        for d in 0..D {
            x[d] = lo[d] + (hi[d] - lo[d]) * (rem % n) as f64 / (n - 1) as f64;
            rem /= n;
        }
        if body.shape.contains(&x) {
            let v = field(&x, 0.0).norm();
            // A non-finite speed counts as beyond any limit.
            speed = if v.is_nan() {
                f64::INFINITY
            } else {
                speed.max(v)
            };
        }
    }
    speed
}

/// Refuses a body whose P-wave speed exceeds [`MAX_SOUND_SPEED`] (naming its material), a body
/// whose initial speed or a region whose speed exceeds [`MAX_MACH`] times the slowest body's
/// P-wave speed (naming the velocity), unless allowed.
pub fn check<const D: usize>(scene: &ValidScene<D>) -> Result<(), SceneError> {
    if ALLOW.load(Ordering::Relaxed) || scene.bodies.is_empty() {
        return Ok(());
    }
    let allow = "or allow it explicitly (`--allow-extreme`, `mpfv_solver::sanity::allow_extremes`)";
    for (i, b) in scene.bodies.iter().enumerate() {
        let m = &b.material;
        let c = m.p_wave_speed_small_strain();
        if c.is_nan() || c > MAX_SOUND_SPEED {
            return Err(SceneError::new(
                format!("bodies[{i}].material"),
                format!(
                    "E = {:e} Pa, nu = {} and rho0 = {:e} kg/m³ imply a P-wave speed of {c:.3e} m/s; no solid exceeds about 1.8e4 m/s (diamond) and at most {MAX_SOUND_SPEED:e} m/s is allowed: check the units of E (Pa) and rho0 (kg/m³), {allow}",
                    m.youngs_modulus, m.poisson_ratio, m.rho0
                ),
            ));
        }
    }
    let (slowest, c_min) = scene
        .bodies
        .iter()
        .enumerate()
        .map(|(i, b)| (i, b.material.p_wave_speed_small_strain()))
        .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    let limit = MAX_MACH * c_min;
    for i in 0..scene.bodies.len() {
        let v = largest_initial_speed(scene, i);
        if v.is_nan() || v > limit {
            return Err(SceneError::new(
                format!("bodies[{i}].velocity"),
                format!(
                    "an initial speed of {v:.3e} m/s is {:.3e} times the P-wave speed {c_min:.3e} m/s of bodies[{slowest}]; at most {MAX_MACH} times it ({limit:.3e} m/s) is allowed: the scheme resolves motion below the sound speed's order, {allow}",
                    v / c_min
                ),
            ));
        }
    }
    for (i, r) in scene.regions.iter().enumerate() {
        let v = r.velocity.norm();
        if v.is_nan() || v > limit {
            return Err(SceneError::new(
                format!("regions[{i}].velocity"),
                format!(
                    "a speed of {v:.3e} m/s is {:.3e} times the P-wave speed {c_min:.3e} m/s of bodies[{slowest}]; at most {MAX_MACH} times it ({limit:.3e} m/s) is allowed, {allow}",
                    v / c_min
                ),
            ));
        }
    }
    Ok(())
}
