//! `odolab run`: resolve the configuration, build the simulator and the sinks, run the loop,
//! report.

use crate::cli::RunArgs;
use crate::config::{RunConfig, SimKind};
use crate::coppelia::backend::CoppeliaSim;
use crate::error::{EXIT_INTERRUPTED, bad_input};
use crate::estimator::EstimatorConfig;
use crate::frames::{Experiments, Pose2};
use crate::pipeline::{self, Ending, LoopOptions, Pacing};
use crate::sim::Simulator;
use crate::sim::builtin::BuiltinSim;
use crate::sim::builtin::scene::Scene;
use crate::sim::builtin::world::World;
use crate::viz::experiment_doc::RunDescription;
use crate::viz::outputs::{self, RERUN_VERSION, VIEWER_INSTALL};
use crate::viz::scenery::Scenery;
use crate::viz::sink::RerunSink;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Where `run` saves when no output is chosen.
pub const DEFAULT_SAVE: &str = "odolab.rrd";

/// Runs the experiment; returns the process exit code.
pub fn run(args: &RunArgs) -> anyhow::Result<u8> {
    let mut cfg = RunConfig::resolve(args)?;
    let stop = install_ctrl_c()?;
    let Source {
        mut sim,
        name,
        arena,
    } = build_source(&cfg, stop.clone())?;
    if !cfg.outputs.has_live_sink() && cfg.outputs.save.is_none() {
        cfg.outputs.save = Some(PathBuf::from(DEFAULT_SAVE));
    }
    let pacing = pacing(&cfg);
    let estimator = EstimatorConfig {
        integrator: cfg.integrator,
        input: cfg.input,
        experiments: Experiments::new(cfg.rot_deg, cfg.tx, cfg.ty),
    };
    let geometry = sim.geometry();
    let description = RunDescription {
        source: sim.describe(),
        geometry,
        estimator,
        rot_deg: cfg.rot_deg,
        tx: cfg.tx,
        ty: cfg.ty,
    };
    let outputs = outputs::open(&cfg.outputs, &format!("odolab · {name}"))?;
    println!(
        "odolab {} — {}",
        env!("CARGO_PKG_VERSION"),
        description.source
    );
    println!(
        "geometry: R = {} m, L_half = {} m, dt = {} s; integrator {}, input {}; ROT_DEG {}, TX {}, TY {}",
        geometry.wheel_radius,
        geometry.half_track,
        geometry.dt,
        cfg.integrator.name(),
        cfg.input.name(),
        cfg.rot_deg,
        cfg.tx,
        cfg.ty
    );
    for notice in &outputs.notices {
        println!("{notice}");
    }
    match pacing {
        Pacing::Fast => println!(
            "running {} s of simulation as fast as possible…",
            cfg.duration
        ),
        Pacing::RealTime { speed } => println!(
            "running {} s of simulation at {speed}× real time (Ctrl-C stops and keeps what was recorded)…",
            cfg.duration
        ),
    }
    let scenery =
        arena.and_then(|(world, start)| Scenery::of(&world, start, &estimator.experiments));
    let sink = RerunSink::new(outputs, &description, scenery.as_ref())?;
    let saved = sink.saved_file();
    let options = LoopOptions {
        duration: Some(cfg.duration),
        pacing,
        stop: stop.clone(),
    };
    let sink = crate::progress::wrap(Box::new(sink), cfg.duration);
    let outcome = pipeline::run(sim.as_mut(), estimator, &options, sink)?;

    println!("\nsummary:\n{}", outcome.summary);
    if let Some(path) = &cfg.summary {
        let json = serde_json::to_string_pretty(&outcome.summary)?;
        std::fs::write(path, json + "\n")
            .map_err(|e| anyhow::anyhow!("cannot write the summary to {}: {e}", path.display()))?;
        println!("summary written to {}", path.display());
    }
    if let Some(file) = saved.lock().expect("not poisoned").as_ref() {
        println!(
            "saved {} steps to {} ({:.1} KB, {:.0} B/step); open it with `rerun {}` \
             (Rerun viewer {RERUN_VERSION}: `{VIEWER_INSTALL}`)",
            file.steps,
            file.path.display(),
            file.bytes as f64 / 1024.0,
            file.bytes as f64 / file.steps.max(1) as f64,
            file.path.display()
        );
    }
    if let Some(fault) = outcome.fault {
        return Err(fault);
    }
    if outcome.ending == Ending::Interrupted {
        eprintln!("odolab: interrupted; everything acquired so far was kept");
        return Ok(EXIT_INTERRUPTED);
    }
    if cfg.outputs.web && cfg.linger {
        println!("the run is over; still serving the web viewer for late joiners — Ctrl-C to stop");
        while !stop.load(Ordering::SeqCst) {
            std::thread::sleep(std::time::Duration::from_millis(200));
        }
    }
    drop(outcome.sink);
    Ok(0)
}

/// The simulator of a run, with what the viewer should know about it.
struct Source {
    sim: Box<dyn Simulator>,
    /// Shown as the recording's name.
    name: String,
    /// The built-in arena and the robot's start, for the viewer's scenery.
    arena: Option<(World, Pose2)>,
}

/// The simulator `cfg` asks for; `stop` (Ctrl-C) can end its waits.
fn build_source(cfg: &RunConfig, stop: Arc<AtomicBool>) -> anyhow::Result<Source> {
    match cfg.sim {
        SimKind::Builtin => {
            if cfg.coppelia.drive.is_some() {
                return Err(bad_input(
                    "--drive commands a CoppeliaSim robot (--sim coppelia); the built-in \
                     simulator drives with its scene's program: choose one with --scene",
                ));
            }
            let scene = Scene::load(&cfg.scene).map_err(|e| bad_input(e.to_string()))?;
            let sim = BuiltinSim::new(scene, cfg.seed);
            Ok(Source {
                name: sim.scene().name.clone(),
                arena: Some((sim.world().clone(), sim.current().gt_world)),
                sim: Box::new(sim),
            })
        }
        SimKind::Coppelia => Ok(Source {
            sim: Box::new(CoppeliaSim::connect(&cfg.coppelia, stop)?),
            name: "CoppeliaSim".into(),
            arena: None,
        }),
    }
}

/// Real time with a live viewer (or an explicit `--speed`), unless `--fast`; otherwise unpaced.
fn pacing(cfg: &RunConfig) -> Pacing {
    if cfg.fast {
        Pacing::Fast
    } else if cfg.outputs.has_live_sink() || cfg.speed.is_some() {
        Pacing::RealTime {
            speed: cfg.speed.unwrap_or(1.0),
        }
    } else {
        Pacing::Fast
    }
}

/// Ctrl-C (and SIGTERM) set a flag the loop checks every step; a second Ctrl-C exits at once.
fn install_ctrl_c() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
    })?;
    Ok(stop)
}
