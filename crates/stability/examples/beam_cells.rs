//! Development probe for a body in void: where the paper's divergence force puts energy into the
//! cantilever. Runs the suite's cantilever at `N` cells across with scheme overrides to `T1`,
//! then to `T2`, and prints the cells whose kinetic energy grew most in between: position, volume
//! fraction, and how far their velocity is from the mean of their four neighbours (an odd-even
//! mode shows as a large departure).
//!
//!   cargo run --release -p mpfv-stability --example beam_cells -- N T1 T2 '{"stress_force":"adjoint"}'

use mpfv_solver::AnySimulation;
use mpfv_stability::scene_from;
use mpfv_verify::fields::AnalyticFields;
use serde_json::Value;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let t1: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.08);
    let t2: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.085);
    let scheme: Value = serde_json::from_str(args.get(4).map(String::as_str).unwrap_or("{}"))
        .expect("scheme overrides: JSON object");
    let case: Value = serde_json::from_str(
        &std::fs::read_to_string("verification/cantilever_2d.json").expect("run from the root"),
    )
    .unwrap();
    let mut j = case["scene"].clone();
    j["domain"]["cells"] = serde_json::json!([14 * n, 6 * n]);
    j["end_time"] = serde_json::json!(t2);
    if let (Value::Object(s), Value::Object(o)) = (&mut j["scheme"], &scheme) {
        for (k, v) in o {
            s.insert(k.clone(), v.clone());
        }
    }
    let scene = scene_from(&j).unwrap();
    let mut any = AnySimulation::new(&scene, &AnalyticFields).unwrap();
    let nx = 14 * n;
    let vc = sim(&any).mesh().h[0] * sim(&any).mesh().h[1];
    any.advance_to(t1, &mut |_| {}).unwrap();
    let a = sim(&any).cell_fields();
    any.advance_to(t2, &mut |_| {}).unwrap();
    let b = sim(&any).cell_fields();
    let ke = |f: &mpfv_solver::CellFields<2>, k: usize| 0.5 * f.rho[k] * f.v[k].norm_squared() * vc;
    let nc = a.x.len();
    let mut rows: Vec<(f64, usize)> = (0..nc).map(|k| (ke(&b, k) - ke(&a, k), k)).collect();
    rows.sort_by(|p, q| q.0.total_cmp(&p.0));
    let total: f64 = rows.iter().map(|r| r.0).sum();
    println!("kinetic energy change {t1} -> {t2} s over all cells: {total:+.4e} J");
    if let Ok(row) = std::env::var("ROW") {
        let jj: usize = row.parse().unwrap();
        let line: Vec<String> = (0..nx)
            .map(|i| format!("{:+.2}", b.v[jj * nx + i][0]))
            .collect();
        println!(
            "v_x on row {jj} (y {:+.3}): {}",
            b.x[jj * nx][1],
            line.join(" ")
        );
        let line: Vec<String> = (0..nx)
            .map(|i| format!("{:+.2}", b.v[jj * nx + i][1]))
            .collect();
        println!("v_y on row {jj}: {}", line.join(" "));
    }
    for &(de, k) in rows.iter().take(16) {
        let (i, jj) = (k % nx, k / nx);
        let nb: Vec<usize> = [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)]
            .iter()
            .filter_map(|&(di, dj)| {
                let (ii, jn) = (i as i64 + di, jj as i64 + dj);
                (ii >= 0 && jn >= 0 && (ii as usize) < nx && (jn as usize) < nc / nx)
                    .then(|| jn as usize * nx + ii as usize)
            })
            .collect();
        let mean = nb.iter().map(|&q| b.v[q]).sum::<nalgebra::Vector2<f64>>() / nb.len() as f64;
        println!(
            "cell [{i:3}, {jj:3}] x [{:+.3}, {:+.3}] phi {:.3} solid {} dKE {de:+.3e} v [{:+.3e}, {:+.3e}] v - mean(nbrs) [{:+.3e}, {:+.3e}]",
            b.x[k][0], b.x[k][1], b.phi[k], b.solid[k], b.v[k][0], b.v[k][1],
            b.v[k][0] - mean[0], b.v[k][1] - mean[1]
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
