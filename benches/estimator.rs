//! `cargo bench --bench estimator`: simulated steps per second for the estimator alone and for
//! the built-in simulator + estimator (default arena scene), each integrator. What it measures
//! is the build it was built in, and its first line says which: `cargo bench` builds the bench
//! profile (release's optimisations, every dependency too); `cargo bench --profile dev` reuses
//! the dev build (odolab at opt-level 1 with debug assertions), slower but without a release
//! build of every dependency. The load average is printed too: on a shared machine it moves the
//! figures.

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

    println!(
        "odolab benchmark ({}, one core, load average {}), {N} steps of the `arena` scene",
        build(),
        load_average()
    );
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

/// How this benchmark was built, as far as the code can tell: `cargo bench` builds the bench
/// profile (release's optimisations, no debug assertions); `--profile dev` keeps odolab's debug
/// assertions at opt-level 1 (Cargo.toml), which is slower.
fn build() -> &'static str {
    if cfg!(debug_assertions) {
        "dev build: debug assertions on, not release"
    } else {
        "optimised build: no debug assertions (bench/release profile)"
    }
}

/// The 1, 5 and 15-minute load averages (/proc/loadavg): a shared machine's figures vary with it.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|| "unknown".to_owned())
}
