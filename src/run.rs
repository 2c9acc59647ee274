//! `odolab run`: wires the resolved settings to a source, the estimator and the sinks, runs the
//! loop, reports. Every decision about the settings is made in `config`.

use crate::cli::ReplayArgs;
use crate::compare::Compare;
use crate::config::RunSettings;
use crate::config::flags::RunArgs;
use crate::config::geometry::Origin;
use crate::config::values::Finite;
use crate::controls::{Keyboard, LEGEND};
use crate::error::EXIT_INTERRUPTED;
use crate::estimator::EstimatorConfig;
use crate::estimator::StepRecord;
use crate::export::{ExportSink, ExportWriter, RUN_FORMATS};
use crate::frames::ExperimentParams;
use crate::metrics::RunSummary;
use crate::pipeline::{self, Ending, LoopOptions, Pacing, Sink};
use crate::progress::Progress;
use crate::report::{Provenance, Report};
use crate::steering::Position;
use crate::terminal;
use crate::viz::compare::CompareView;
use crate::viz::experiment_doc::RunDescription;
use crate::viz::outputs::{self, RERUN_VERSION, VIEWER_INSTALL};
use crate::viz::scenery::Scenery;
use crate::viz::sink::RerunSink;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Runs the experiment; returns the process exit code.
pub fn run(args: &RunArgs) -> anyhow::Result<u8> {
    let settings = RunSettings::resolve(args)?;
    let stop = install_ctrl_c()?;
    let sim = crate::source::open(&settings.source, stop.clone())?;
    execute(&settings, sim, stop)
}

/// `odolab replay RUN.rrd [settings]`: the recording's samples through the estimator and sinks
/// of a run. What the replay does not set is the recording's: integrator, input, odometry
/// geometry, ROT_DEG, TX, TY (and their live changes, unless any of the three is set).
pub fn replay(args: &ReplayArgs) -> anyhow::Result<u8> {
    // A --config file counts as given settings, as in `run`.
    let mut flags = crate::config::with_config_file(&args.run)?;
    let refused = [
        ("--scene", flags.scene.is_some()),
        ("--seed", flags.seed.is_some()),
        ("--sim", flags.simulator.sim.is_some()),
        ("--sim-url", flags.simulator.sim_url.is_some()),
        ("--sim-timeout", flags.simulator.sim_timeout.is_some()),
        ("--no-stepping", flags.no_stepping),
        ("--sim-queue-window", flags.sim_queue_window.is_some()),
        ("--drive", flags.drive.is_some()),
        ("--base-path", flags.base_path.is_some()),
        ("--left-motor-path", flags.left_motor_path.is_some()),
        ("--right-motor-path", flags.right_motor_path.is_some()),
        ("--right-wheel-path", flags.right_wheel_path.is_some()),
    ];
    if let Some((flag, _)) = refused.iter().find(|(_, given)| *given) {
        return Err(crate::error::bad_input(format!(
            "replay takes its samples from the recording: {flag} (or its --config key) is not \
             accepted (replay accepts the estimator's settings, ROT_DEG/TX/TY, the outputs, \
             --summary, --export, --compare, pacing)"
        )));
    }
    let raw = crate::recording::read_raw_run(&args.recording)?;
    if let Some(why) = &raw.cut_short {
        crate::outln!(
            "odolab: {} ends early ({}): replaying the initial state and {} steps",
            args.recording.display(),
            crate::untrusted::for_terminal(why),
            raw.steps.len() - 1
        );
    }
    let first = raw.steps[0].params;
    let follow_parameters = flags.rot_deg.is_none() && flags.tx.is_none() && flags.ty.is_none();
    flags.integrator = flags.integrator.or(Some(raw.integrator));
    flags.input = flags.input.or(Some(raw.input));
    flags.rot_deg = flags.rot_deg.or(Some(Finite(first.rot_deg)));
    flags.tx = flags.tx.or(Some(Finite(first.tx)));
    flags.ty = flags.ty.or(Some(Finite(first.ty)));
    let mut settings = RunSettings::resolve(&flags)?;
    if flags.duration.is_none() {
        // The whole recording: its simulated seconds over every segment.
        settings.duration = raw.elapsed();
    }
    // The odometry geometry the recording used, where the replay sets none.
    let recorded = Origin::Setting("the recording");
    let g = &mut settings.geometry;
    let w = raw.wheels;
    g.wheel_radius_left = g
        .wheel_radius_left
        .take()
        .or(Some((w.wheel_radius_left, recorded.clone())));
    g.wheel_radius_right = g
        .wheel_radius_right
        .take()
        .or(Some((w.wheel_radius_right, recorded.clone())));
    g.half_track = g
        .half_track
        .take()
        .or(Some((w.half_track, recorded.clone())));
    // And its error model's constants, so the covariance (ellipses, band, NEES) is the same.
    g.noise_k_left = g
        .noise_k_left
        .take()
        .or(Some((raw.noise.k_l, recorded.clone())));
    g.noise_k_right = g.noise_k_right.take().or(Some((raw.noise.k_r, recorded)));
    let stop = install_ctrl_c()?;
    let sim =
        crate::source::open_recording(raw, args.recording.display().to_string(), follow_parameters);
    execute(&settings, sim, stop)
}

/// Runs `sim` with `settings`: the estimator, the outputs, the loop, the report.
fn execute(
    settings: &RunSettings,
    mut sim: Box<dyn crate::sim::Simulator>,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<u8> {
    let geometry = sim.geometry();
    let estimator = EstimatorConfig {
        wheels: settings.geometry.apply(&geometry),
        noise: settings.geometry.noise(),
        integrator: settings.integrator,
        input: settings.input,
        experiments: settings.experiment.transforms(),
    };
    let ex = settings.experiment;
    let provenance = Provenance::new(sim.provenance(), geometry, &estimator, settings.duration);
    let description = RunDescription {
        source: sim.describe(),
        geometry,
        odometry_geometry: settings.geometry.describe(&geometry),
        estimator,
        compare: settings.compare,
        check: false,
    };
    let outputs = outputs::open(
        &settings.outputs,
        crate::viz::paths::APP_ID,
        &format!("odolab · {}", sim.name()),
    )?;
    crate::outln!(
        "odolab {} — {}",
        env!("CARGO_PKG_VERSION"),
        description.source
    );
    crate::outln!(
        "geometry read: R = {} m, L_half = {} m, dt = {} s; integrator {}, input {}; ROT_DEG {}, TX {}, TY {}",
        geometry.wheel_radius,
        geometry.half_track,
        geometry.dt,
        settings.integrator.name(),
        settings.input.name(),
        ex.rot_deg,
        ex.tx,
        ex.ty
    );
    crate::outln!("odometry geometry: {}", description.odometry_geometry);
    crate::outln!(
        "odometry uncertainty: {}",
        settings.geometry.describe_noise()
    );
    for notice in &outputs.notices {
        crate::outln!("{notice}");
    }
    match settings.pacing {
        Pacing::Fast => crate::outln!(
            "running {} s of simulation as fast as possible…",
            settings.duration
        ),
        Pacing::RealTime { speed } => crate::outln!(
            "running {} s of simulation at {speed}× real time (Ctrl-C stops and keeps what was recorded)…",
            settings.duration
        ),
    }
    let scenery = sim
        .arena()
        .and_then(|arena| Scenery::of(&arena, &estimator.experiments));
    let mut sink = RerunSink::new(outputs, &description, scenery.as_ref())?;
    // A paced run on a terminal is steered by single keys; the terminal is restored when the
    // keyboard goes (before the summary is printed, and on every error path).
    let keyboard = match settings.pacing {
        Pacing::RealTime { .. } => Keyboard::open(),
        Pacing::Fast => None,
    };
    if keyboard.is_some() {
        crate::outln!("keys: {LEGEND}");
    }
    let options = LoopOptions {
        duration: Some(settings.duration),
        pacing: settings.pacing,
        stop: stop.clone(),
        controls: keyboard.as_ref().map(|k| k.controls.clone()),
    };
    let export = match &settings.export {
        Some(dir) => Some(ExportSink::new(
            ExportWriter::create(dir, &RUN_FORMATS)?,
            settings.experiment,
        )),
        None => None,
    };
    let compare = match settings.compare {
        true => {
            let (live, file) = sink.stream_handles();
            let view = CompareView::new(live, file, sink.gt_label())?;
            Some(Compare::new(estimator).with_view(view))
        }
        false => None,
    };
    let sink = Progress::new(
        RunSinks {
            recording: sink,
            export,
            compare,
        },
        settings.duration,
        keyboard.is_some(),
    );
    let outcome = pipeline::run(sim.as_mut(), estimator, &options, sink);
    drop(keyboard);
    let outcome = outcome?;

    crate::outln!("\nsummary:\n{}", outcome.summary);
    let compare = outcome.sink.inner().compare.as_ref().map(Compare::rows);
    if let Some(rows) = compare {
        crate::outln!(
            "every integrator and input on the same measurements (--compare):\n{}",
            crate::compare::table(rows)
        );
    }
    if let Some(path) = &settings.summary {
        let json = Report {
            provenance: &provenance,
            summary: &outcome.summary,
            compare,
        }
        .to_json()?;
        std::fs::write(path, json)
            .map_err(|e| anyhow::anyhow!("cannot write the summary to {}: {e}", path.display()))?;
        crate::outln!("summary written to {}", path.display());
    }
    if let Some(export) = &outcome.sink.inner().export {
        crate::outln!(
            "exported the trajectories (gt.tum, odo.tum, e1.tum, e2.tum, e3.tum) and steps.csv to {}",
            export.writer().dir().display()
        );
    }
    if let Some(file) = outcome.sink.inner().recording.saved_file() {
        // The file holds the initial state and every step after it: the summary's step count + 1.
        crate::outln!(
            "saved the initial state and {} steps to {} ({:.1} KB, {:.0} B/step); open it with \
             `rerun {}` (Rerun viewer {RERUN_VERSION}: `{VIEWER_INSTALL}`)",
            file.records.saturating_sub(1),
            file.path.display(),
            file.bytes as f64 / 1024.0,
            file.bytes as f64 / file.records.max(1) as f64,
            file.path.display()
        );
    }
    if let Some(h) = outcome.sink.inner().recording.web_history() {
        let steps = outcome.summary.steps.max(1) as f64;
        crate::outln!(
            "the web stream keeps {:.1} MB for late joiners ({:.0} B/step, {} chunks){}",
            h.bytes as f64 / 1e6,
            h.bytes as f64 / steps,
            h.chunks,
            match h.readers_dropped {
                0 => String::new(),
                n => format!("; {n} viewer(s) that fell behind were disconnected"),
            }
        );
    }
    if let Some(fault) = outcome.fault {
        return Err(fault);
    }
    if outcome.ending == Ending::Interrupted {
        eprintln!("odolab: interrupted; everything acquired so far was kept");
        return Ok(EXIT_INTERRUPTED);
    }
    if settings.outputs.web && settings.linger {
        crate::outln!(
            "the run is over; still serving the web viewer for late joiners — Ctrl-C to stop"
        );
        while !stop.load(Ordering::SeqCst) {
            std::thread::sleep(std::time::Duration::from_millis(200));
        }
    }
    drop(outcome.sink);
    Ok(0)
}

/// A run's sinks as the loop's one sink: the recording (viewer, web, file), and beside it
/// `--export`'s files and `--compare`'s variants when asked for.
struct RunSinks {
    recording: RerunSink,
    export: Option<ExportSink>,
    compare: Option<Compare>,
}

impl RunSinks {
    /// The sinks asked for, in the order every event reaches them.
    fn each(&mut self) -> impl Iterator<Item = &mut dyn Sink> {
        let recording: &mut dyn Sink = &mut self.recording;
        std::iter::once(recording)
            .chain(self.export.as_mut().map(|e| e as &mut dyn Sink))
            .chain(self.compare.as_mut().map(|c| c as &mut dyn Sink))
    }
}

impl Sink for RunSinks {
    fn record(&mut self, rec: &StepRecord) -> anyhow::Result<()> {
        self.each().try_for_each(|s| s.record(rec))
    }

    fn segment_break(&mut self) -> anyhow::Result<()> {
        self.each().try_for_each(|s| s.segment_break())
    }

    fn experiment_changed(&mut self, params: ExperimentParams, at: Position) -> anyhow::Result<()> {
        self.each()
            .try_for_each(|s| s.experiment_changed(params, at))
    }

    fn finish(&mut self, summary: &RunSummary) -> anyhow::Result<()> {
        // Each finishes even if another failed: each flushes what it holds. In reverse order:
        // `--compare` logs its last steps into the recording's streams, which close last. The
        // first failure in that order is the one reported.
        let mut sinks: Vec<&mut dyn Sink> = self.each().collect();
        sinks.reverse();
        let results: Vec<anyhow::Result<()>> =
            sinks.into_iter().map(|s| s.finish(summary)).collect();
        results.into_iter().collect()
    }
}

/// Ctrl-C (and SIGTERM) set a flag that every wait of the run checks at least every
/// [`crate::steering::STOP_CHECK`]. A second Ctrl-C does not cut the run short: what was acquired is
/// still being written, and the file must get its footer (every wait that follows is bounded).
/// A third ends the process at once (exit 130): the way out of a finish that cannot end (a
/// bug, or a simulator that stopped answering with a long `--sim-timeout`).
pub(crate) fn install_ctrl_c() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let presses = std::sync::atomic::AtomicU32::new(0);
    ctrlc::set_handler(move || {
        flag.store(true, Ordering::SeqCst);
        match presses.fetch_add(1, Ordering::SeqCst) {
            0 => {}
            1 => terminal::say(
                "odolab: stopping — closing the recording so that nothing acquired is lost \
                 (Ctrl-C once more exits at once, leaving it unfinished)",
            ),
            _ => {
                crate::controls::restore();
                terminal::say(
                    "odolab: exiting at once: the recording and the simulator were not finished",
                );
                std::process::exit(EXIT_INTERRUPTED.into());
            }
        }
    })?;
    Ok(stop)
}
