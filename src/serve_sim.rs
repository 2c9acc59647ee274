//! `odolab serve-sim`: check the flags, bind, say where, serve the twin
//! (`coppelia::server`) until Ctrl-C.

use crate::cli::ServeSimArgs;
use crate::coppelia::server::{DEFAULT_ROBOT_ALIAS, Twin, TwinOptions};
use crate::error::bad_input;
use crate::sim::DEFAULT_SCENE;
use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Runs the server; returns the exit code.
pub fn serve_sim(args: &ServeSimArgs) -> anyhow::Result<u8> {
    let scene = crate::source::load_scene(args.scene.as_deref().unwrap_or(DEFAULT_SCENE))?;
    let bind = args
        .bind
        .clone()
        .unwrap_or_else(|| crate::coppelia::DEFAULT_URL.to_owned());
    let robot_alias = args
        .robot_alias
        .clone()
        .unwrap_or_else(|| DEFAULT_ROBOT_ALIAS.to_owned());
    check_alias(&robot_alias)?;
    if !is_loopback(&bind) {
        eprintln!(
            "odolab serve-sim: warning: {bind} is reachable from other machines; the twin has \
             no authentication (use tcp://127.0.0.1:PORT to stay local)"
        );
    }
    let seed = args.seed.map_or(scene.seed, |s| s.0);
    let name = scene.name.clone();
    let drive = scene.drive.name();
    let mut twin = Twin::bind(TwinOptions {
        scene,
        seed: Some(seed),
        bind,
        stop_after: args.stop_after.map(|s| s.0),
        realtime: args.realtime,
        robot_alias: robot_alias.clone(),
        log: !args.quiet,
        queue_window: !args.no_queue_window,
        observer: None,
    })
    .map_err(|e| {
        bad_input(format!(
            "{e:#}; is another server (CoppeliaSim, odolab serve-sim) using it? Choose another \
             endpoint with --bind"
        ))
    })?;
    if let Some(delay) = args.delay_held_step_reply {
        twin.delay_held_step_reply(std::time::Duration::from_secs_f64(delay.0));
    }
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = shutdown.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))?;
    // The first line is for scripts: "serving on ENDPOINT". Whoever started the twin may stop
    // reading its output: a closed stdout is no reason to stop serving.
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "odolab serve-sim: serving on {}", twin.endpoint());
    let _ = writeln!(
        out,
        "  CoppeliaSim ZMQ remote API v2 twin: scene `{name}` (drive {drive}, seed {seed}), robot \
         /{robot_alias}; {}{}",
        match args.stop_after {
            Some(s) => format!("presses Stop after {} s of simulation; ", s.0),
            None => String::new(),
        },
        if args.realtime {
            "stepped runs paced to real time; "
        } else {
            ""
        },
    );
    let _ = writeln!(
        out,
        "  {}",
        if args.no_queue_window {
            "--no-queue-window: each step happens as soon as its wait is acknowledged (faster \
             than CoppeliaSim, whose add-on serves requests for 2 ms x clients before each step)"
        } else {
            "steps after the add-on's request window (2 ms x clients, sim.setThreadSwitchTiming \
             changes it), as CoppeliaSim does"
        }
    );
    let _ = writeln!(
        out,
        "  stopped until a client calls sim.startSimulation; Ctrl-C quits"
    );
    let _ = out.flush();
    drop(out);
    twin.serve(&shutdown)?;
    let _ = writeln!(std::io::stdout(), "odolab serve-sim: stopped");
    Ok(0)
}

fn check_alias(alias: &str) -> anyhow::Result<()> {
    if !alias.is_empty()
        && alias
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        Ok(())
    } else {
        Err(bad_input(format!(
            "--robot-alias `{alias}` is not an alias; accepted: letters, digits, _ and -"
        )))
    }
}

/// Whether the endpoint's host is this machine only.
fn is_loopback(endpoint: &str) -> bool {
    let host = endpoint
        .strip_prefix("tcp://")
        .and_then(|r| r.rsplit_once(':'))
        .map_or("", |(h, _)| h);
    host == "localhost" || host == "[::1]" || host.starts_with("127.")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_is_recognised() {
        assert!(is_loopback("tcp://127.0.0.1:23000"));
        assert!(is_loopback("tcp://localhost:*"));
        assert!(is_loopback("tcp://[::1]:1"));
        assert!(!is_loopback("tcp://*:23000"));
        assert!(!is_loopback("tcp://0.0.0.0:23000"));
        assert!(!is_loopback("tcp://192.168.1.5:23000"));
    }

    #[test]
    fn aliases_are_checked() {
        assert!(check_alias("Pioneer_p3dx").is_ok());
        for bad in ["", "/Pioneer", "a b", "x/y"] {
            assert!(check_alias(bad).is_err(), "{bad}");
        }
    }
}
