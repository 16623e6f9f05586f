//! Development probe for the self-weight column: runs the 1D column of
//! `verification/column_1d.json` at `N` cells with scheme overrides to `END` seconds, and prints
//! the top marker's displacement every `EVERY` seconds, then the top cells and markers against
//! the exact static state.
//!
//!   cargo run --release -p mpfv-stability --example column_probe -- N END '{"rusanov_speed":"advective_plus_sound"}'

use mpfv_analytic::ExactSolution;
use mpfv_solver::AnySimulation;
use mpfv_stability::scene_from;
use mpfv_verify::fields::{scene_material, self_weight_column, AnalyticFields};
use serde_json::Value;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(48);
    let end: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let scheme: Value = serde_json::from_str(args.get(3).map(String::as_str).unwrap_or("{}"))
        .expect("scheme overrides: JSON object");
    let every: f64 = std::env::var("EVERY")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.1);
    let case: Value = serde_json::from_str(
        &std::fs::read_to_string("verification/column_1d.json").expect("run from the root"),
    )
    .unwrap();
    let mut j = case["scene"].clone();
    j["domain"]["cells"] = serde_json::json!([n]);
    j["end_time"] = serde_json::json!(end);
    if let (Value::Object(s), Value::Object(o)) = (&mut j["scheme"], &scheme) {
        for (k, v) in o {
            s.insert(k.clone(), v.clone());
        }
    }
    let scene = scene_from(&j).unwrap();
    let col = self_weight_column::<1>(
        &case["reference"]["params"],
        &scene,
        scene_material(&scene).unwrap(),
    )
    .unwrap();
    let mut any = AnySimulation::new(&scene, &AnalyticFields).unwrap();
    let top = |s: &mpfv_solver::Simulation<1>| {
        let m = s.markers();
        let i = (0..m.len())
            .max_by(|&a, &b| m.X[a][0].total_cmp(&m.X[b][0]))
            .unwrap();
        (m.x[i][0] - m.X[i][0], m.X[i][0])
    };
    let exact_top = col.top_displacement();
    let mut t = 0.0;
    while t < end - 1e-12 {
        t = (t + every).min(end);
        any.advance_to(t, &mut |_| {}).unwrap();
        let (u, xr) = top(sim(&any));
        let uex = col.position(xr) - xr;
        let d = sim(&any).diagnostics_now(0.0);
        println!(
            "t {t:.3} top u {u:.6e} exact {uex:.6e} ratio {:.5} KE {:.3e} max|v| {:.3e}",
            u / uex,
            d.kinetic_energy,
            d.max_speed
        );
    }
    println!("exact top displacement {exact_top:.6e}");
    let f = sim(&any).cell_fields();
    let h = sim(&any).mesh().h[0];
    let x_top = col.position(col.base + col.height);
    println!("cells near the top (exact surface at {x_top:.5}, h {h:.5}):");
    for k in 0..f.x.len() {
        let x = f.x[k][0];
        if (x - x_top).abs() < 4.0 * h {
            let e = ExactSolution::<1>::state(&col, &[x], 0.0);
            println!(
                "x {x:.5} phi {:.4} solid {} rho {:.3} (exact {:.3}) sigma {:.2} (exact {:.2}) v {:.3e}",
                f.phi[k], f.solid[k], f.rho[k], e.rho, f.sigma[k][(0, 0)], e.sigma[0][0], f.v[k][0]
            );
        }
    }
    let m = sim(&any).markers();
    println!("top markers:");
    for i in 0..m.len() {
        if std::env::var("ALL").is_ok() || m.X[i][0] > col.height - 4.0 * h {
            let e = ExactSolution::<1>::state_at_reference(&col, &[m.X[i][0]], 0.0);
            println!(
                "X {:.5} x {:.5} (exact {:.5}) F {:.5} (exact {:.5}) sigma {:.2} (exact {:.2})",
                m.X[i][0],
                m.x[i][0],
                e.x[0],
                m.F[i][(0, 0)],
                e.F[0][0],
                m.sigma[i][(0, 0)],
                e.sigma[0][0]
            );
        }
    }
}

/// The run's simulation, stepped through [`AnySimulation::advance_to`] (compiled once in the
/// solver, so this example does not compile the step again).
fn sim(any: &AnySimulation) -> &mpfv_solver::Simulation<1> {
    match any {
        AnySimulation::D1(s) => s,
        _ => unreachable!("a 1D scene"),
    }
}
