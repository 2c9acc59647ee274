//! The built-in simulator end to end: determinism, the ideal robot, and the default arena.

use odolab::estimator::{Estimator, EstimatorConfig, StepRecord};
use odolab::frames::Experiments;
use odolab::odometry::{InputMode, Integrator};
use odolab::sim::BuiltinSim;
use odolab::sim::Scene;
use odolab::sim::{Sample, Simulator};

fn samples(scene: &Scene, seed: Option<u64>, steps: usize) -> Vec<Sample> {
    let mut sim = BuiltinSim::new(scene.clone(), seed);
    (0..steps).map(|_| sim.advance()).collect()
}

fn records(
    scene: Scene,
    seconds: f64,
    integrator: Integrator,
    input: InputMode,
) -> Vec<StepRecord> {
    let mut sim = BuiltinSim::new(scene, None);
    let config = EstimatorConfig {
        wheels: sim.geometry().wheels(),
        noise: odolab::uncertainty::WheelNoise::default(),
        integrator,
        input,
        experiments: Experiments::new(90.0, 2.0, 3.0),
    };
    let first = sim.initial().unwrap();
    let (mut est, rec0) = Estimator::start(config, &first);
    let steps = (seconds / sim.geometry().dt).round() as usize;
    let mut out = vec![rec0];
    out.extend((0..steps).map(|_| est.update(&sim.advance())));
    out
}

#[test]
fn same_seed_same_samples_different_seed_different_noise() {
    let scene = Scene::load("arena").unwrap();
    let a = samples(&scene, Some(7), 400);
    let b = samples(&scene, Some(7), 400);
    assert_eq!(a, b);
    let c = samples(&scene, Some(8), 400);
    assert_ne!(a, c);
    // The seed changes the measurement noise, not the physics of the first step: the very first
    // ground-truth pose is identical while the reported velocities differ.
    assert_eq!(a[0].gt_world, c[0].gt_world);
    assert_ne!(a[0].omega_l, c[0].omega_l);
    // The scene's own seed is used when none is given.
    assert_eq!(
        samples(&scene, None, 50),
        samples(&scene, Some(scene.seed), 50)
    );
}

#[test]
fn ideal_robot_driving_straight_has_odometry_equal_to_gt() {
    // Nominal = true parameters, no lag effects on a straight line, no slip, no noise.
    let scene = Scene::parse(
        concat!(
            "[truth]\nwheel_radius_left = 0.0975\nwheel_radius_right = 0.0975\n",
            "half_track = 0.1655\nmotor_time_constant = 0.1\nvelocity_noise = 0.0\n",
            "[start]\nx = -2.0\ny = 1.0\nyaw_deg = 160.0\n",
            "[arena]\nwalls = false\n",
            "[drive]\nprogram = \"straight\"\nspeed = 3.0\n",
        ),
        "ideal.toml",
        "ideal",
    )
    .unwrap();
    for integrator in [Integrator::Euler, Integrator::Rk2, Integrator::Exact] {
        for input in [InputMode::Velocity, InputMode::Encoder] {
            let recs = records(scene.clone(), 30.0, integrator, input);
            let last = recs.last().unwrap();
            // 3 rad/s with a lagging motor: it really moved, several metres.
            assert!(last.gt.x > 8.0, "{:?}", last.gt);
            for r in &recs {
                assert!(
                    r.error.x.abs() < 1e-9 && r.error.y.abs() < 1e-9 && r.error.yaw.abs() < 1e-9,
                    "{integrator:?}/{input:?} step {}: {:?}",
                    r.step,
                    r.error
                );
            }
        }
    }
}

#[test]
fn default_arena_for_120_s_stays_inside_keeps_moving_and_drifts_plausibly() {
    let scene = Scene::load("arena").unwrap();
    let radius = scene.truth.collision_radius;
    let (hw, hh) = (scene.arena.width / 2.0, scene.arena.height / 2.0);
    let mut sim = BuiltinSim::new(scene.clone(), None);
    let world = sim.world().clone();
    let config = EstimatorConfig {
        wheels: sim.geometry().wheels(),
        noise: odolab::uncertainty::WheelNoise::default(),
        integrator: Integrator::Euler,
        input: InputMode::Velocity,
        experiments: Experiments::new(90.0, 2.0, 3.0),
    };
    let first = sim.initial().unwrap();
    let (mut est, _) = Estimator::start(config, &first);
    let mut positions = vec![first.gt_world.position()];
    let mut last = None;
    for _ in 0..2400 {
        let s = sim.advance();
        let p = s.gt_world;
        // Inside the walls and never overlapping a wall or an obstacle.
        assert!(
            p.x.abs() <= hw - radius + 1e-9 && p.y.abs() <= hh - radius + 1e-9,
            "{p:?}"
        );
        assert!(
            !world.collides(p.x, p.y, radius * (1.0 - 1e-6)),
            "inside an obstacle: {p:?}"
        );
        positions.push(p.position());
        last = Some(est.update(&s));
    }
    // Keeps moving: in every 10 s window (200 steps) the robot covers at least 0.5 m of path
    // (it drives at about 0.2 m/s when free).
    for (w, window) in positions.windows(201).step_by(200).enumerate() {
        let path: f64 = window.windows(2).map(|p| p[0].distance(p[1])).sum();
        assert!(
            path > 0.5,
            "window {w} ({}-{} s): only {path:.3} m",
            w * 10,
            w * 10 + 10
        );
    }
    // And it goes places: not circling one spot.
    let (min, max) = positions
        .iter()
        .fold((positions[0], positions[0]), |(a, b), p| {
            (a.min(*p), b.max(*p))
        });
    assert!(
        (max - min).min_element() > 2.0,
        "explored only {min} .. {max}"
    );
    let err = last.unwrap().error.position_norm();
    assert!(err > 0.01 && err < 1.0, "final odometry error {err} m");
}

#[test]
fn driving_into_a_wall_never_passes_through_it() {
    // Straight at the east wall for a minute: the robot is stopped by the wall (its wheels keep
    // turning, so odometry runs on while ground truth stays put).
    let scene = Scene::parse(
        concat!(
            "[start]\nx = 1.0\ny = 0.3\nyaw_deg = 20.0\n",
            "[arena]\nwidth = 4.0\nheight = 4.0\n",
            "[drive]\nprogram = \"straight\"\nspeed = 6.0\n",
        ),
        "wall.toml",
        "wall",
    )
    .unwrap();
    let recs = records(scene.clone(), 60.0, Integrator::Euler, InputMode::Velocity);
    let mut sim = BuiltinSim::new(scene, None);
    let mut max_x = f64::MIN;
    for _ in 0..1200 {
        max_x = max_x.max(sim.advance().gt_world.x);
    }
    assert!(
        max_x <= 2.0 - 0.26 + 1e-9,
        "crossed into the wall: x = {max_x}"
    );
    assert!(
        max_x > 2.0 - 0.26 - 0.01,
        "never reached the wall: x = {max_x}"
    );
    // Odometry believes it drove 6 × 0.0975 × 60 ≈ 35 m; ground truth is stuck at the wall.
    let last = recs.last().unwrap();
    assert!(
        last.odo.x > 30.0 && last.gt.position().length() < 3.0,
        "{last:?}"
    );
}

#[test]
fn the_arena_run_ends_where_it_always_has_bit_for_bit() {
    // The default run's ground truth after its 1200 steps (60 s), as b187ea1's `odolab run`
    // recorded it (raw/sample at step 1200). The arena's Braitenberg drive steers by its sonar,
    // so readings rounded differently move the path: 3af4ee7's sonar refactor did, from step
    // 185 on, by 1e-13 m at the end (found by tools/proof-recordings.sh).
    let mut sim = BuiltinSim::new(Scene::load("arena").unwrap(), None);
    sim.initial().unwrap();
    let last = (0..1200).map(|_| sim.advance()).last().unwrap();
    assert_eq!(last.t, 60.0);
    let gt = last.gt_world;
    assert_eq!(
        [gt.x, gt.y, gt.yaw].map(f64::to_bits),
        [
            -0.6634366591318156f64,
            1.9781524160346522,
            1.9725245133191254
        ]
        .map(f64::to_bits),
        "{gt:?}"
    );
}
