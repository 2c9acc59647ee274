//! `odolab run`: resolve the configuration, build the simulator and the sinks, run the loop,
//! report.

use crate::cli::RunArgs;
use crate::config::{RunConfig, SimKind};
use crate::coppelia::backend::CoppeliaSim;
use crate::error::{EXIT_INTERRUPTED, bad_input};
use crate::estimator::EstimatorConfig;
use crate::frames::Experiments;
use crate::pipeline::{self, Ending, LoopOptions, NullSink, Pacing};
use crate::sim::Simulator;
use crate::sim::builtin::BuiltinSim;
use crate::sim::builtin::scene::Scene;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Runs the experiment; returns the process exit code.
pub fn run(args: &RunArgs) -> anyhow::Result<u8> {
    let cfg = RunConfig::resolve(args)?;
    let stop = install_ctrl_c()?;
    let mut sim = build_simulator(&cfg, stop.clone())?;
    let estimator = EstimatorConfig {
        integrator: cfg.integrator,
        input: cfg.input,
        experiments: Experiments::new(cfg.rot_deg, cfg.tx, cfg.ty),
    };
    let geometry = sim.geometry();
    println!("odolab {} — {}", env!("CARGO_PKG_VERSION"), sim.describe());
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
    let options = LoopOptions {
        duration: Some(cfg.duration),
        pacing: Pacing::Fast,
        stop: stop.clone(),
    };
    let outcome = pipeline::run(sim.as_mut(), estimator, &options, Box::new(NullSink))?;
    println!("\nsummary:\n{}", outcome.summary);
    if let Some(path) = &cfg.summary {
        let json = serde_json::to_string_pretty(&outcome.summary)?;
        std::fs::write(path, json + "\n")
            .map_err(|e| anyhow::anyhow!("cannot write the summary to {}: {e}", path.display()))?;
        println!("summary written to {}", path.display());
    }
    if let Some(fault) = outcome.fault {
        return Err(fault);
    }
    Ok(match outcome.ending {
        Ending::Interrupted => {
            eprintln!("odolab: interrupted; everything acquired so far was kept");
            EXIT_INTERRUPTED
        }
        _ => 0,
    })
}

/// The simulator `cfg` asks for; `stop` (Ctrl-C) can end its waits.
fn build_simulator(cfg: &RunConfig, stop: Arc<AtomicBool>) -> anyhow::Result<Box<dyn Simulator>> {
    match cfg.sim {
        SimKind::Builtin => {
            if cfg.coppelia.drive.is_some() {
                return Err(bad_input(
                    "--drive commands a CoppeliaSim robot (--sim coppelia); the built-in \
                     simulator drives with its scene's program: choose one with --scene",
                ));
            }
            let scene = Scene::load(&cfg.scene).map_err(|e| bad_input(e.to_string()))?;
            Ok(Box::new(BuiltinSim::new(scene, cfg.seed)))
        }
        SimKind::Coppelia => Ok(Box::new(CoppeliaSim::connect(&cfg.coppelia, stop)?)),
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
