//! A fixed amount of work for A/B timing of a hot-path change: `STEPS` steps of the benchmark
//! block (`verification/scenes/bench_block_<DIM>d.json`, `N` cells per axis) on `THREADS`
//! threads, three warm-up steps first, and the time per step printed. Wall time on this machine
//! moves by 10–30% between runs (and this virtual machine has no hardware cycle counters), so
//! run the two builds alternately several times and compare the fastest of each:
//!
//! ```sh
//! cargo build --release -p mpfv-solver --example fixed_steps   # on each build, copied aside
//! for i in 1 2 3 4 5; do ./fixed_steps_a 2 256 30 1; ./fixed_steps_b 2 256 30 1; done
//! ```
//!
//! With `PHASES=1` set it also prints the residual and update, marker and transfer phases'
//! time per step (the simulation's own timers).

#[path = "../benches/common/mod.rs"]
mod common;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let number = |i: usize, name: &str, default: usize| -> usize {
        match args.get(i) {
            None => default,
            Some(s) => s.parse().unwrap_or_else(|_| {
                eprintln!("{name} must be a whole number, got {s:?} (usage: fixed_steps DIM N STEPS THREADS)");
                std::process::exit(2)
            }),
        }
    };
    let (dim, n, steps, threads) = (
        number(0, "DIM", 2),
        number(1, "N", 256),
        number(2, "STEPS", 40),
        number(3, "THREADS", 1),
    );
    if !(1..=3).contains(&dim) || n == 0 || threads == 0 {
        eprintln!("DIM is 1, 2 or 3; N and THREADS at least 1 (got {dim}, {n}, {threads})");
        std::process::exit(2);
    }
    let scene = common::scene(dim, n);
    let (pool, mut sim) = common::warmed(&scene, threads);
    let before = sim.timings();
    let start = std::time::Instant::now();
    pool.install(|| {
        for _ in 0..steps {
            sim.step_toward(1.0, &mut |_| {})
                .expect("the benchmark block steps");
        }
    });
    let dt = start.elapsed().as_secs_f64();
    println!(
        "{dim}D {n}^{dim}, {steps} steps on {threads} thread(s): {:.3} ms per step",
        1e3 * dt / steps.max(1) as f64
    );
    if std::env::var_os("PHASES").is_some() {
        let t = sim.timings();
        let per = |a: f64, b: f64| 1e3 * (a - b) / steps.max(1) as f64;
        println!(
            "  residual+update {:.3} ms (residual {:.3}, update {:.3}), markers {:.3}, transfer {:.3}",
            per(t.residual + t.update, before.residual + before.update),
            per(t.residual, before.residual),
            per(t.update, before.update),
            per(t.markers, before.markers),
            per(t.transfer, before.transfer)
        );
    }
}
