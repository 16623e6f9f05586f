//! Development probe for the disc in void: runs `verification/disc_vortex_2d.json`'s
//! scene at `N` cells a side with scheme overrides, and prints at every output time the markers'
//! displacement error against the exact motion, RMS by band of reference radius, relative to the
//! largest exact displacement.
//!
//!   cargo run --release -p mpfv-stability --example disc_probe -- N '{"stress_force":"adjoint"}'

use mpfv_solver::AnySimulation;
use mpfv_stability::scene_from;
use mpfv_verify::fields::{solution, AnalyticFields};
use serde_json::Value;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(80);
    let scheme: Value = serde_json::from_str(args.get(2).map(String::as_str).unwrap_or("{}"))
        .expect("scheme overrides: JSON object");
    let case: Value = serde_json::from_str(
        &std::fs::read_to_string("verification/disc_vortex_2d.json").expect("run from the root"),
    )
    .unwrap();
    let mut j = case["scene"].clone();
    j["domain"]["cells"] = serde_json::json!([n, n]);
    j["scheme"] = serde_json::json!({"density": "compressible"});
    if let Some(mpc) = std::env::var("MPC")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        j["markers_per_cell"] = serde_json::json!(mpc);
    }
    if let (Value::Object(s), Value::Object(o)) = (&mut j["scheme"], &scheme) {
        for (k, v) in o {
            s.insert(k.clone(), v.clone());
        }
    }
    let scene = scene_from(&j).unwrap();
    let reference: mpfv_solver::scene::NamedField =
        serde_json::from_value(case["reference"].clone()).unwrap();
    let exact = solution::<2>(&reference, &scene).unwrap();
    let mut any = AnySimulation::new(&scene, &AnalyticFields).unwrap();
    let end = scene.end_time;
    let every = 0.0075;
    let bands = [0.0, 0.75, 0.9, 0.95, 0.98, 1.01];
    let mut t = 0.0;
    println!(
        "h {:.5}; RMS displacement error / 0.01 m by band of R:",
        sim(&any).mesh().h[0]
    );
    println!("   t      {:?}   max", &bands[1..]);
    while t < end - 1e-12 {
        t = (t + every).min(end);
        any.advance_to(t, &mut |_| {}).unwrap();
        let m = sim(&any).markers();
        let mut acc = vec![(0.0, 0usize); bands.len() - 1];
        let mut worst: (f64, f64) = (0.0, 0.0);
        let mut core = [0.0f64; 4];
        for i in 0..m.len() {
            let e = exact.state_at_reference(&[m.X[i][0], m.X[i][1]], t);
            let err = ((m.x[i][0] - e.x[0]).powi(2) + (m.x[i][1] - e.x[1]).powi(2)).sqrt();
            let r = (m.X[i][0].powi(2) + m.X[i][1].powi(2)).sqrt();
            let b = bands
                .windows(2)
                .position(|w| r >= w[0] && r < w[1])
                .unwrap_or(bands.len() - 2);
            acc[b].0 += err * err;
            acc[b].1 += 1;
            if r < 0.7 {
                let (dx, dy) = (m.x[i][0] - m.X[i][0], m.x[i][1] - m.X[i][1]);
                core[0] += dx;
                core[1] += dy;
                core[2] += (m.X[i][0] * dy - m.X[i][1] * dx) / (r * r).max(1e-12);
                core[3] += 1.0;
            }
            if err > worst.0 {
                worst = (err, r);
            }
        }
        let rms: Vec<String> = acc
            .iter()
            .map(|(s, c)| format!("{:.2e}", (s / (*c).max(1) as f64).sqrt() / 0.01))
            .collect();
        println!(
            "{t:.4}  {}  max {:.2e} at R {:.3}  core shift [{:.2e}, {:.2e}] m, turn {:.2e} rad",
            rms.join(" "),
            worst.0 / 0.01,
            worst.1,
            core[0] / core[3],
            core[1] / core[3],
            core[2] / core[3]
        );
    }
}

/// The run's simulation, stepped through [`AnySimulation::advance_to`] (compiled once in the
/// solver, so this example does not compile the step again).
fn sim(any: &AnySimulation) -> &mpfv_solver::Simulation<2> {
    match any {
        AnySimulation::D2(s) => s,
        _ => unreachable!("a 2D scene"),
    }
}
