//! Results are bitwise identical for 1 and 2 threads, and from run to run.
use mpfv_solver::{AnySimulation, NoFields, Scene};

fn run(threads: usize) -> (Vec<u64>, Vec<u64>) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../verification/scenes/cantilever_2d.json"
    ))
    .unwrap();
    let mut scene = Scene::from_json(&text).unwrap();
    scene.end_time = 0.004;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = AnySimulation::new(&scene, &NoFields).unwrap();
        sim.run(&mut |_| {}).unwrap();
        match sim {
            AnySimulation::D2(s) => {
                let x: Vec<u64> = s
                    .markers()
                    .x
                    .iter()
                    .flat_map(|x| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
                    .collect();
                let d = s.history().last().unwrap();
                let diag = vec![
                    d.kinetic_energy.to_bits(),
                    d.strain_energy.to_bits(),
                    d.mesh_mass.to_bits(),
                    d.momentum[1].to_bits(),
                ];
                (x, diag)
            }
            _ => unreachable!(),
        }
    })
}

#[test]
fn one_and_two_threads_are_bitwise_identical() {
    let one = run(1);
    let two = run(2);
    let again = run(2);
    assert!(!one.0.is_empty());
    assert_eq!(one, two);
    assert_eq!(two, again);
}
