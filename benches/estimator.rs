//! `cargo bench --bench estimator`: simulated steps per second for the estimator alone and for
//! the built-in simulator + estimator (default arena scene), each integrator.

use odolab::estimator::{Estimator, EstimatorConfig};
use odolab::frames::Experiments;
use odolab::odometry::{InputMode, Integrator, WheelGeometry};
use odolab::sim::BuiltinSim;
use odolab::sim::Scene;
use odolab::sim::{Sample, Simulator};
use std::hint::black_box;
use std::time::Instant;

fn config(integrator: Integrator, wheels: WheelGeometry) -> EstimatorConfig {
    EstimatorConfig {
        wheels,
        noise: odolab::uncertainty::WheelNoise::default(),
        integrator,
        input: InputMode::Velocity,
        experiments: Experiments::new(90.0, 2.0, 3.0),
    }
}

/// Best of three runs, in steps per second.
fn best_of_three(steps: usize, mut f: impl FnMut()) -> f64 {
    (0..3)
        .map(|_| {
            let t = Instant::now();
            f();
            steps as f64 / t.elapsed().as_secs_f64()
        })
        .fold(0.0, f64::max)
}

fn main() {
    let scene = Scene::load("arena").expect("embedded arena scene");
    // Pre-recorded samples so the first figure measures the estimator only.
    const N: usize = 200_000;
    let mut sim = BuiltinSim::new(scene.clone(), None);
    let first = sim.initial().unwrap();
    let samples: Vec<Sample> = (0..N).map(|_| sim.advance()).collect();
    let geometry = sim.geometry();

    println!("odolab benchmark (release build, one core), {N} steps of the `arena` scene");
    for integrator in [Integrator::Euler, Integrator::Rk2, Integrator::Exact] {
        let est_only = best_of_three(N, || {
            let (mut est, _) = Estimator::start(config(integrator, geometry.wheels()), &first);
            for s in &samples {
                black_box(est.update(black_box(s)));
            }
        });
        let sim_and_est = best_of_three(N, || {
            let mut sim = BuiltinSim::new(scene.clone(), None);
            let first = sim.initial().unwrap();
            let (mut est, _) = Estimator::start(config(integrator, geometry.wheels()), &first);
            for _ in 0..N {
                black_box(est.update(&sim.advance()));
            }
        });
        println!(
            "  {:<6} estimator alone: {:>12.0} steps/s   simulator + estimator: {:>10.0} steps/s ({:.0}x real time at 20 Hz)",
            integrator.name(),
            est_only,
            sim_and_est,
            sim_and_est / 20.0
        );
    }
}
