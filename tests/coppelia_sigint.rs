//! A storm of signals — what Ctrl-C pressed again and again, or SIGTERM, delivers — while a
//! client steps the twin and reads from it. libzmq's send, receive and connect first look at
//! the socket's command mailbox with a `poll` that a signal interrupts (EINTR); that used to
//! surface as a transport error, a call "failed for want of an answer", after which odolab's
//! finish left CoppeliaSim running (issue 19: state 17 after "interrupted; everything acquired
//! so far was kept"), and the twin's serving loop ended. Every call here must succeed.
//!
//! Not a `#[test]` (`harness = false` in Cargo.toml): a signal sent to the process goes to its
//! main thread when that is running, and only without the harness do the calls run there — as
//! odolab's acquisition loop does.

mod common;

use odolab::coppelia::api::SimApi;
use odolab::coppelia::client::Call;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

fn main() {
    let handled = Arc::new(AtomicU64::new(0));
    let count = handled.clone();
    ctrlc::set_handler(move || {
        count.fetch_add(1, Ordering::SeqCst);
    })
    .expect("a SIGINT handler");
    let twin = common::twin("circle");
    let mut api = SimApi::new(common::client(twin.endpoint()));
    api.set_stepping(true).unwrap();
    api.start_simulation().unwrap();

    let done = Arc::new(AtomicBool::new(false));
    let stop_storm = done.clone();
    let pid = std::process::id().to_string();
    let storm = std::thread::spawn(move || {
        let mut sent = 0u64;
        while !stop_storm.load(Ordering::SeqCst) {
            // `kill` itself: as a user's or a supervisor's signal arrives (a few hundred a
            // second, as fast as it can be started).
            let status = std::process::Command::new("kill")
                .args(["-INT", &pid])
                .status()
                .expect("kill");
            assert!(status.success());
            sent += 1;
        }
        sent
    });
    let reads = [
        SimApi::time_call(),
        Call::new("sim.getSimulationState", vec![]),
        SimApi::time_call(),
    ];
    let t0 = Instant::now();
    let mut steps = 0u64;
    // At least 3 s and 2000 handled signals (capped: a slow machine handles fewer).
    while t0.elapsed() < Duration::from_secs(3)
        || (handled.load(Ordering::SeqCst) < 2000 && t0.elapsed() < Duration::from_secs(30))
    {
        let step = api.step();
        let batch = api.pipelined(&reads);
        let fail = |what: String| {
            done.store(true, Ordering::SeqCst);
            panic!(
                "after {steps} steps and {} handled signals: {what}",
                handled.load(Ordering::SeqCst)
            )
        };
        if let Err(e) = step {
            fail(format!("sim.step failed: {e}"));
        }
        match batch {
            Ok(results) => {
                for r in results {
                    if let Err(e) = r {
                        fail(format!("a read failed: {e}"));
                    }
                }
            }
            Err(e) => fail(format!("the batch of reads failed: {e}")),
        }
        steps += 1;
    }
    done.store(true, Ordering::SeqCst);
    let sent = storm.join().unwrap();
    let handled = handled.load(Ordering::SeqCst);
    let (time, dt) = (
        api.get_simulation_time().unwrap(),
        api.get_simulation_time_step().unwrap(),
    );
    assert!(
        (time - dt * steps as f64).abs() < 1e-6,
        "{steps} steps, time {time}"
    );
    assert!(
        handled > 100,
        "only {handled} of {sent} signals were handled"
    );
    println!(
        "coppelia_sigint: {steps} steps with their reads, {sent} SIGINTs sent, {handled} \
         handled (the rest coalesced): no call failed"
    );
}
