//! `odolab check -- COMMAND`: a student's own odometry program, checked.
//!
//! The twin is put where the program expects CoppeliaSim (in-process, on `--bind`), the program
//! is started and drives it, and odolab observes every step (`observe`): GT, the wheel readings
//! the program was served — from which the run's own loop, estimator and sinks make the
//! reference odometry and the recording, exactly as `run` does — and what the program published
//! (`signal.odolab.pose`, E1–E3), shown as a track of its own (`sink`, `viz::check`). At the end
//! the trace is diagnosed and judged (`diagnosis`, `verdict`: pure), and the summary, the JSON
//! and the exit code say how it went.

pub mod observe;
pub mod program;
pub mod sink;
pub mod summary;
pub mod watch;

pub mod diagnosis;
pub mod each;
pub mod grade;
pub mod reports;
pub mod rubric;
pub mod trace;
pub mod verdict;

use crate::cli::{CheckArgs, ReferenceArgs, ThresholdArgs};
use crate::config::flags::OutputArgs;
use crate::coppelia::server::{self, TwinOptions};
use crate::error::{EXIT_INTERRUPTED, bad_input};
use crate::estimator::EstimatorConfig;
use crate::frames::ExperimentParams;
use crate::odometry::{InputMode, Integrator};
use crate::pipeline::{self, Ending, LoopOptions, Pacing};
use crate::sim::{Geometry, Simulator, SourceProvenance};
use crate::source::{Source, load_scene};
use crate::viz::check::CheckView;
use crate::viz::experiment_doc::RunDescription;
use crate::viz::outputs::{self, OutputOptions};
use crate::viz::scenery::Scenery;
use crate::viz::sink::RerunSink;
use observe::{EndCause, Observed, ObservedSetup, PressStop};
use program::{Clock, Program};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use summary::{CheckReport, Conclusion};
use trace::{CheckTrace, ObservedStep};
use verdict::Thresholds;

/// The environment variables the program gets: where the twin serves (`tcp://HOST:PORT`) and
/// its port — for a program (or a grading script) that serves on another port than 23000.
pub const ENV_ENDPOINT: &str = "ODOLAB_CHECK_ENDPOINT";
pub const ENV_PORT: &str = "ODOLAB_CHECK_PORT";

/// Where `check` saves when no output is chosen.
pub const DEFAULT_CHECK_SAVE: &str = "check.rrd";

/// How long the program may take to exit after the check is over (the simulation stopped).
pub const EXIT_GRACE: Duration = Duration::from_secs(5);

/// The default `--max-deviation-from-reference`, metres.
pub const DEFAULT_MAX_DEVIATION_M: f64 = 1e-6;

/// The reference's settings and the experiments' parameters.
pub fn reference_settings(args: &ReferenceArgs) -> (Integrator, InputMode, ExperimentParams) {
    (
        args.integrator.unwrap_or_default(),
        args.input.unwrap_or_default(),
        ExperimentParams {
            rot_deg: args.rot_deg.map_or(crate::config::DEFAULT_ROT_DEG, |v| v.0),
            tx: args.tx.map_or(crate::config::DEFAULT_TX, |v| v.0),
            ty: args.ty.map_or(crate::config::DEFAULT_TY, |v| v.0),
        },
    )
}

pub fn thresholds(args: &ThresholdArgs) -> Thresholds {
    Thresholds {
        max_deviation_from_reference_m: args
            .max_deviation_from_reference
            .map_or(DEFAULT_MAX_DEVIATION_M, |m| m.0),
        max_ape_rmse_m: args.max_ape_rmse.map(|m| m.0),
        require_experiments: args.require_experiments,
    }
}

/// The outputs: as `run`'s, saving to `default_save` when nothing else is chosen, opening on
/// the Check tab unless `--tab` says otherwise.
pub fn output_options(args: &OutputArgs, default_save: &str) -> OutputOptions {
    args.options(crate::viz::blueprint::TAB_NAMES.len(), default_save)
}

/// Runs one check; returns the exit code (0 pass, 1 fail, 130 interrupted).
pub fn check(args: &CheckArgs) -> anyhow::Result<u8> {
    if args.command.is_empty() {
        return Err(bad_input(
            "no program to check: give its command after `--`, e.g. `odolab check -- python \
             my_odometry.py`",
        ));
    }
    let scene_name = args.scene.as_deref().unwrap_or(crate::sim::DEFAULT_SCENE);
    let scene = load_scene(scene_name)?;
    let seed = args.seed.map_or(scene.seed, |s| s.0);
    let bind = args
        .bind
        .clone()
        .unwrap_or_else(|| crate::coppelia::DEFAULT_URL.to_owned());
    let (integrator, input, params) = reference_settings(&args.reference);
    let thresholds = thresholds(&args.thresholds);
    let outputs_options = output_options(&args.output, DEFAULT_CHECK_SAVE);
    let stop = crate::run::install_ctrl_c()?;

    // The twin, where the program expects CoppeliaSim.
    let (events_tx, events) = crossbeam_channel::unbounded();
    let twin = server::spawn(TwinOptions {
        scene: scene.clone(),
        seed: Some(seed),
        bind: bind.clone(),
        stop_after: args.stop_after.map(|s| s.0),
        realtime: false,
        robot_alias: server::DEFAULT_ROBOT_ALIAS.to_owned(),
        log: false,
        queue_window: true,
        observer: Some(events_tx),
    })
    .map_err(|e| {
        bad_input(format!(
            "cannot serve the twin on {bind}: {e:#}; is CoppeliaSim or another odolab using \
             it? Close it, or choose another endpoint with --bind (your program must then \
             connect there: RemoteAPIClient(host, port))"
        ))
    })?;
    let endpoint = twin.endpoint().to_owned();

    let geometry = Geometry {
        wheel_radius: scene.robot.wheel_radius,
        half_track: scene.robot.half_track,
        dt: scene.robot.dt,
    };
    let estimator = EstimatorConfig {
        wheels: geometry.wheels(),
        noise: crate::uncertainty::WheelNoise::default(),
        integrator,
        input,
        experiments: params.transforms(),
    };
    let command_line = args
        .command
        .iter()
        .map(|a| crate::untrusted::for_terminal(a))
        .collect::<Vec<_>>()
        .join(" ");
    let source = format!(
        "`odolab check`: the twin on {endpoint} (scene `{}`, drive {} unless your program \
         sets the wheels, seed {seed}), driven by `{command_line}`",
        scene.name,
        scene.drive.name()
    );
    let description = RunDescription {
        source: source.clone(),
        geometry,
        odometry_geometry: format!(
            "the scene's (what a correct program reads): R = {} m, L_half = {} m",
            geometry.wheel_radius, geometry.half_track
        ),
        estimator,
        compare: false,
        check: true,
    };
    let outputs = outputs::open(
        &outputs_options,
        crate::viz::paths::APP_ID,
        "odolab · check",
    )?;
    // The first line is for scripts: where the twin serves.
    crate::outln!("odolab check: the twin serves on {endpoint}");
    crate::outln!("odolab {} check — {source}", env!("CARGO_PKG_VERSION"));
    crate::outln!(
        "the reference integrates with {} from {}; ROT_DEG {}, TX {}, TY {}; {}",
        integrator.name(),
        input.name(),
        params.rot_deg,
        params.tx,
        params.ty,
        match (args.stop_after, args.duration) {
            (Some(s), _) => format!("Stop is pressed after {} s of simulation", s.0),
            (_, Some(d)) => format!("the check ends after {} s of simulation", d.0),
            _ => "the check ends when your program exits or stops the simulation".to_owned(),
        }
    );
    for notice in &outputs.notices {
        crate::outln!("{notice}");
    }
    // The arena the twin serves, as the built-in simulator knows it (for the views' framing).
    let scenery = crate::source::open(
        &Source::Builtin {
            scene: scene_name.to_owned(),
            seed: Some(seed),
            drive: None,
        },
        stop.clone(),
    )?
    .arena()
    .and_then(|arena| Scenery::of(&arena, &estimator.experiments));
    let mut run_sink = RerunSink::new(outputs, &description, scenery.as_ref())?;
    let (live, file) = run_sink.stream_handles();
    let view = if live.is_some() || file.is_some() {
        Some(CheckView::new(live, file, run_sink.gt_label())?)
    } else {
        None
    };

    // The program.
    let clock = Arc::new(Clock::default());
    let port = endpoint.rsplit(':').next().unwrap_or_default().to_owned();
    let program = Program::spawn(
        &args.command,
        &[(ENV_ENDPOINT, endpoint.clone()), (ENV_PORT, port)],
        clock.clone(),
        true,
    )?;
    let lines = program.lines().clone();
    let program = Arc::new(Mutex::new(program));
    let press_stop: PressStop = {
        let endpoint = endpoint.clone();
        Arc::new(move || stop_twin(&endpoint))
    };

    // The end of the check, while the recording is still open: stop, wait, judge.
    let conclusion: Arc<Mutex<Option<Conclusion>>> = Arc::default();
    let conclude: sink::Conclude = {
        let program = program.clone();
        let press_stop = press_stop.clone();
        let conclusion = conclusion.clone();
        Box::new(move |steps: &[ObservedStep]| {
            press_stop();
            let exit = program
                .lock()
                .ok()
                .and_then(|mut p| p.finish_within(EXIT_GRACE).ok())
                .map_or(summary::ProgramEnd::Unknown, summary::ProgramEnd::Ended);
            let trace = CheckTrace {
                steps: steps.to_vec(),
                wheels: estimator.wheels,
                dt: geometry.dt,
                integrator,
                experiment: params,
            };
            let c = Conclusion::judge(&trace, &thresholds, exit);
            let markdown = c.to_markdown();
            if let Ok(mut slot) = conclusion.lock() {
                *slot = Some(c);
            }
            markdown
        })
    };
    let (students_tx, students) = crossbeam_channel::unbounded();
    let check_sink = sink::CheckSink::new(students, lines, view, estimator.experiments, conclude);
    let mut observed = Observed::new(
        events,
        program.clone(),
        students_tx,
        clock,
        ObservedSetup {
            geometry,
            provenance: SourceProvenance::Builtin {
                scene: scene.name.clone(),
                drive: scene.drive.name().to_owned(),
                seed,
            },
            description: source,
            stop: stop.clone(),
            timeout: args.timeout.map(|t| Duration::from_secs_f64(t.0)),
            press_stop: press_stop.clone(),
        },
    );
    let options = LoopOptions {
        duration: args.duration.map(|d| d.0),
        pacing: Pacing::Fast,
        stop: stop.clone(),
        controls: None,
    };
    let outcome = pipeline::run(
        &mut observed,
        estimator,
        &options,
        sink::CheckSinks {
            recording: run_sink,
            check: check_sink,
        },
    );
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) if e.downcast_ref::<observe::NotStarted>().is_some() => {
            drop(twin);
            crate::outln!("\nverdict: FAIL — the program never ran a step: {e}");
            eprintln!("odolab check: FAIL — program: {e}");
            return Ok(1);
        }
        Err(e) => return Err(e),
    };
    let ended = observed.ended();
    drop(twin);

    let (run_sink, check_sink) = (&outcome.sink.recording, &outcome.sink.check);
    let conclusion = conclusion
        .lock()
        .ok()
        .and_then(|mut c| c.take())
        .ok_or_else(|| anyhow::anyhow!("the check ended without a verdict"))?;
    let report = CheckReport {
        summary: &outcome.summary,
        provenance: &crate::report::Provenance::new(
            observed.provenance(),
            geometry,
            &estimator,
            args.duration.map_or(outcome.summary.sim_time_s, |d| d.0),
        ),
        student: check_sink.metrics(),
        student_poses: check_sink.poses(),
        conclusion: &conclusion,
        thresholds: &thresholds,
        command: &args.command,
        ended: ended_by(ended, outcome.ending),
        program_lines: check_sink.lines_seen(),
    };
    crate::outln!(
        "\nsummary (odolab's reference odometry):\n{}",
        outcome.summary
    );
    crate::outln!("{}", report.to_text());
    if let Some(path) = &args.summary {
        std::fs::write(path, report.to_json()?)
            .map_err(|e| anyhow::anyhow!("cannot write the summary to {}: {e}", path.display()))?;
        crate::outln!("summary written to {}", path.display());
    }
    if let Some(file) = run_sink.saved_file() {
        crate::outln!(
            "saved the check ({} steps) to {}; open it with `rerun {}` (tab \"{}\")",
            file.records.saturating_sub(1),
            file.path.display(),
            file.path.display(),
            crate::viz::blueprint::CHECK_TAB_NAME
        );
    }
    if let Some(fault) = outcome.fault {
        return Err(fault);
    }
    if outcome.ending == Ending::Interrupted || stop.load(Ordering::SeqCst) {
        eprintln!("odolab: interrupted; everything acquired so far was kept");
        return Ok(EXIT_INTERRUPTED);
    }
    let code = conclusion.exit_code();
    if let Some(line) = conclusion.failure_line() {
        eprintln!("odolab check: {line}");
    }
    if args.output.lingers() {
        crate::outln!("the check is over; still serving the web viewer — Ctrl-C to stop");
        while !stop.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(200));
        }
    }
    drop(outcome.sink);
    Ok(code)
}

/// What ended the check, for the summary.
fn ended_by(cause: Option<EndCause>, ending: Ending) -> String {
    match (cause, ending) {
        (_, Ending::Interrupted) => "interrupted (Ctrl-C)".to_owned(),
        (_, Ending::Duration) => "--duration reached".to_owned(),
        (Some(EndCause::SimulationStopped), _) => "the simulation was stopped".to_owned(),
        (Some(EndCause::ProgramExited(_)), _) => "the program exited".to_owned(),
        (Some(EndCause::TimedOut(_)), _) => "--timeout: the program was stopped".to_owned(),
        (None, Ending::Fault) => "a fault".to_owned(),
        (None, _) => "the simulation ended".to_owned(),
    }
}

/// Presses Stop in the twin as a client would (`sim.stopSimulation`), best effort: a twin
/// that is stopped already does nothing.
fn stop_twin(endpoint: &str) {
    use crate::coppelia::api::SimApi;
    use crate::coppelia::client::{Client, ClientOptions};
    let options = ClientOptions {
        timeout: Duration::from_secs(5),
        lang: "odolab-check".to_owned(),
        ..ClientOptions::default()
    };
    if let Ok(client) = Client::connect(endpoint, options) {
        let mut api = SimApi::new(client);
        if let Ok(state) = api.get_simulation_state()
            && state != crate::coppelia::consts::SIMULATION_STOPPED
        {
            let _ = api.stop_simulation();
        }
        api.client_mut().end();
    }
}
