//! Opening the source a command reads, from its settings: the built-in simulator on a scene,
//! CoppeliaSim (or `odolab serve-sim`) over the ZMQ Remote API, or a recording replayed. The one
//! place above `sim/` (the shared words) and the backends that knows them all: `run`, `replay`,
//! `calibrate` and `serve-sim` build what they read here, and talk to it through
//! [`Simulator`] only.

use crate::coppelia::backend::{BackendOptions, CoppeliaSim};
use crate::error::bad_input;
use crate::recording::RawRun;
use crate::replay::Replay;
use crate::sim::drive::Drive;
use crate::sim::{BuiltinSim, Scene, Simulator};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Which simulator a run reads, with what only that simulator needs.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// The built-in simulator on a scene (a file or a built-in name), with the noise seed (the
    /// scene's own when None) and the drive program (the scene's own when None; `calibrate`
    /// drives its squares).
    Builtin {
        scene: String,
        seed: Option<u64>,
        drive: Option<Drive>,
    },
    /// CoppeliaSim (or `odolab serve-sim`) over the ZMQ Remote API.
    Coppelia(BackendOptions),
}

/// Builds the simulator `source` names; `stop` (Ctrl-C) can end its waits while connecting.
pub fn open(source: &Source, stop: Arc<AtomicBool>) -> anyhow::Result<Box<dyn Simulator>> {
    match source {
        Source::Builtin { scene, seed, drive } => {
            let mut scene = load_scene(scene)?;
            if let Some(drive) = drive {
                scene.drive = *drive;
            }
            Ok(Box::new(BuiltinSim::new(scene, *seed)))
        }
        Source::Coppelia(options) => Ok(Box::new(CoppeliaSim::connect(options, stop)?)),
    }
}

/// A recording as a source (`odolab replay`): its samples, restarts and, when
/// `follow_parameters`, its live parameter changes; `name` is how reports call it.
pub fn open_recording(run: RawRun, name: String, follow_parameters: bool) -> Box<dyn Simulator> {
    Box::new(Replay::new(run, name, follow_parameters))
}

/// The built-in simulator's scene `spec` (a .toml file or a built-in name); bad input when it
/// does not load. `serve-sim` serves it.
pub fn load_scene(spec: &str) -> anyhow::Result<Scene> {
    Scene::load(spec).map_err(bad_input)
}
