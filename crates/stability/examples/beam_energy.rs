//! Development probe for a body in void: the cantilever's energy over time for several schemes, on one
//! figure. Runs the suite's cantilever at `N` cells across the beam for `PERIODS` FE periods,
//! once per scheme override given, and plots kinetic + strain energy (log scale) against time;
//! a run that stops (J ≤ 0, speed runaway) ends its curve there.
//!
//!   cargo run --release -p mpfv-stability --example beam_energy -- N PERIODS OUT_DIR '{}' '{"stress_force":"adjoint"}'

use mpfv_analytic::fe::convergence_study;
use mpfv_stability::driver::{run_through, simulate_then};
use mpfv_stability::scene_from;
use mpfv_verify::plot::{xy_plot, Curve, CurveStyle, XyPlot};
use serde_json::Value;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let periods: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3.2);
    let out = std::path::PathBuf::from(args.get(3).map(String::as_str).unwrap_or("."));
    let case: Value = serde_json::from_str(
        &std::fs::read_to_string("verification/cantilever_2d.json").expect("run from the root"),
    )
    .unwrap();
    let mut base = case["scene"].clone();
    base["domain"]["cells"] = serde_json::json!([14 * n, 6 * n]);
    let beam = mpfv_stability::beam(&base).unwrap();
    let g = -base["body_force"]["gravity"][1].as_f64().unwrap();
    let fe = convergence_study(&beam, 2, 0.0, g, true).unwrap();
    let period = 1.0 / fe.extrapolated_frequency.unwrap();
    base["end_time"] = serde_json::json!(periods * period);
    let mut curves = Vec::new();
    for over in &args[4.min(args.len())..] {
        let o: Value = serde_json::from_str(over).expect("scheme overrides: JSON object");
        let mut j = base.clone();
        if let (Value::Object(s), Value::Object(o)) = (&mut j["scheme"], &o) {
            for (k, v) in o {
                s.insert(k.clone(), v.clone());
            }
        }
        let scene = scene_from(&j).unwrap();
        let tr = simulate_then(&scene, period / 40.0, None, &run_through, &mut |_| {}).unwrap();
        println!(
            "{over}: {} samples, steps {}, error {:?}",
            tr.samples.len(),
            tr.steps,
            tr.error
        );
        curves.push(Curve {
            label: if over == "{}" {
                "paper's scheme".into()
            } else {
                over.clone()
            },
            points: tr
                .samples
                .iter()
                .map(|s| (s.t / period, s.kinetic + s.strain))
                .collect(),
            style: CurveStyle::Line,
        });
    }
    let plot = XyPlot {
        title: format!("cantilever, {n} cells across: kinetic + strain energy"),
        x_label: "t / FE period".into(),
        y_label: "kinetic + strain energy (J per m of depth)".into(),
        log_y: true,
        curves,
    };
    xy_plot(&out, "cantilever_energy", &plot).unwrap();
}
