//! Development probe for a body in void: runs the suite's cantilever scene at `N` cells across the beam
//! for a number of FE periods, with scheme overrides, and prints the damped-sinusoid fit of the
//! tip (period, centre, decay, residual) against the FE reference, with the energy budget.
//!
//!   cargo run --release -p mpfv-stability --example beam_probe -- N PERIODS '{"stress_force":"adjoint"}' ['{scene overrides}']

use mpfv_analytic::fe::convergence_study;
use mpfv_stability::driver::{run_through, simulate_then};
use mpfv_stability::scene_from;
use mpfv_verify::analysis::oscillation::fit_damped_sinusoid;
use serde_json::Value;

fn merge(a: &mut Value, b: &Value) {
    match (a, b) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, v) in b {
                merge(a.entry(k.clone()).or_insert(Value::Null), v);
            }
        }
        (a, b) => *a = b.clone(),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let periods: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3.2);
    let scheme: Value = serde_json::from_str(args.get(3).map(String::as_str).unwrap_or("{}"))
        .expect("scheme overrides: JSON object");
    let extra: Value = serde_json::from_str(args.get(4).map(String::as_str).unwrap_or("{}"))
        .expect("scene overrides: JSON object");
    let case: Value = serde_json::from_str(
        &std::fs::read_to_string("verification/cantilever_2d.json").expect("run from the root"),
    )
    .unwrap();
    let mut scene = case["scene"].clone();
    scene["domain"]["cells"] = serde_json::json!([14 * n, 6 * n]);
    merge(&mut scene["scheme"], &scheme);
    merge(&mut scene, &extra);
    let beam = mpfv_stability::beam(&scene).unwrap();
    let fe = convergence_study(
        &beam,
        2,
        0.0,
        -scene["body_force"]["gravity"][1].as_f64().unwrap(),
        true,
    )
    .unwrap();
    let envf = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    let (fe_tip, fe_t) = (
        envf("PROBE_REF_U").unwrap_or(fe.extrapolated_tip),
        envf("PROBE_REF_T").unwrap_or(1.0 / fe.extrapolated_frequency.unwrap()),
    );
    let comp = envf("PROBE_COMP").unwrap_or(1.0) as usize;
    scene["end_time"] = serde_json::json!(periods * fe_t);
    let s = scene_from(&scene).unwrap();
    let mut shape = Vec::new();
    let tr = simulate_then(
        &s,
        fe_t / 40.0,
        Some([1.0, 0.0, 0.0]),
        &run_through,
        &mut |sim| {
            for k in 0..=20 {
                let x = k as f64 * 0.05;
                shape.push((
                    x,
                    mpfv_verify::solver::marker_displacement(sim, &[x, 0.0, 0.0]),
                ));
            }
        },
    )
    .unwrap();
    let t: Vec<f64> = tr.samples.iter().map(|s| s.t).collect();
    let u: Vec<f64> = tr.samples.iter().map(|s| s.probe.unwrap()[comp]).collect();
    let energy: Vec<f64> = tr.samples.iter().map(|s| s.energy()).collect();
    println!(
        "n={n} cells={:?} markers={} steps={} wall={:.1}s error={:?}",
        tr.sizes.0, tr.sizes.1, tr.steps, tr.wall, tr.error
    );
    println!(
        "energy (kinetic + strain + gravity potential): max {:.4e} min {:.4e} last {:.4e}",
        energy.iter().copied().fold(f64::NAN, f64::max),
        energy.iter().copied().fold(f64::NAN, f64::min),
        energy.last().copied().unwrap_or(f64::NAN)
    );
    match fit_damped_sinusoid(&t, &u) {
        Some(f) => println!(
            "fit: period {:.5} s ({:+.2}% of FE {:.5}), centre {:.5e} m ({:.4}x FE static {:.5e}), decay {:.3e}/s, residual {:.4}, periods {:.2}",
            f.period,
            100.0 * (f.period / fe_t - 1.0),
            fe_t,
            f.centre,
            -f.centre / fe_tip,
            fe_tip,
            f.decay,
            f.residual,
            f.periods
        ),
        None => println!("no fit"),
    }
    println!(
        "last tip {:.5e} ({:.4}x ref)",
        u.last().unwrap(),
        -u.last().unwrap() / fe_tip
    );
    if std::env::var("PROBE_SHAPE").is_ok() {
        let tip = shape.last().unwrap().1[1];
        for (x, d) in &shape {
            let xi = x / 1.0;
            let eb = xi * xi * (6.0 - 4.0 * xi + xi * xi) / 3.0;
            println!(
                "x {x:.2} w {:.5e} w/tip {:.4} EB {:.4} ux {:.3e}",
                d[1],
                d[1] / tip,
                eb,
                d[0]
            );
        }
    }
    if std::env::var("PROBE_ENERGY").is_ok() {
        // The budget between samples: the markers' strain energy (stress power on the markers),
        // the mesh's kinetic + gravity potential (work of the mesh force and gravity), and their
        // sum, which a conservative scheme can only lose (Rusanov dissipation).
        println!("t  d(strain)  d(kinetic+potential)  d(total)  total  (J per unit depth)");
        for w in tr.samples.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            println!(
                "{:.5} {:+.4e} {:+.4e} {:+.4e} {:.4e}",
                b.t,
                b.strain - a.strain,
                (b.kinetic + b.potential) - (a.kinetic + a.potential),
                b.energy() - a.energy(),
                b.energy()
            );
        }
    }
    if std::env::var("PROBE_HISTORY").is_ok() {
        for (a, b) in t.iter().zip(&u) {
            println!("{a:.5} {b:.6e}");
        }
    }
}
