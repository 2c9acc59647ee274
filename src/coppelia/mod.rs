//! CoppeliaSim's ZMQ Remote API, protocol version 2 (facts: `coppeliasim-zmq-protocol.md`).
//!
//! - [`codec`]: CBOR requests and replies, shared by both sides.
//! - [`client`]: REQ sockets with timeouts, wait/repeat handling, pipelined reads.
//! - [`api`]: typed `sim.*` calls for the experiment, and a generic call.
//! - [`plausible`]: what odolab believes of the numbers a step brings (speeds, angles, poses).
//! - [`backend`]: [`backend::CoppeliaSim`], the [`crate::sim::Simulator`] behind
//!   `odolab run --sim coppelia`.
//! - [`server`]: the twin behind `odolab serve-sim`: the built-in simulator answering the same
//!   protocol, so the backend and existing Python programs run against it unchanged.

pub mod api;
pub mod backend;
pub mod client;
pub mod codec;
pub mod plausible;
pub mod server;
pub mod sim_names;

/// CoppeliaSim's constants (`simConst.h`) that the experiment and the twin use.
pub mod consts {
    pub const SIMULATION_STOPPED: i64 = 0;
    pub const SIMULATION_PAUSED: i64 = 8;
    pub const SIMULATION_ADVANCING: i64 = 16;
    pub const SIMULATION_ADVANCING_FIRSTAFTERSTOP: i64 = 16;
    pub const SIMULATION_ADVANCING_RUNNING: i64 = 17;
    pub const SIMULATION_ADVANCING_LASTBEFOREPAUSE: i64 = 19;
    pub const SIMULATION_ADVANCING_FIRSTAFTERPAUSE: i64 = 20;
    pub const SIMULATION_ADVANCING_ABOUTTOSTOP: i64 = 21;
    pub const SIMULATION_ADVANCING_LASTBEFORESTOP: i64 = 22;

    pub const HANDLE_WORLD: i64 = -1;
    pub const HANDLE_ALL: i64 = -2;
    pub const HANDLE_SELF: i64 = -4;
    pub const HANDLE_PARENT: i64 = -11;
    pub const HANDLE_SCENE: i64 = -12;
    pub const HANDLE_APP: i64 = -13;

    pub const JOINTFLOATPARAM_VELOCITY: i64 = 2012;

    pub const PRIMITIVESHAPE_NONE: i64 = 0;
    pub const PRIMITIVESHAPE_CYLINDER: i64 = 5;

    pub const VERBOSITY_ERRORS: i64 = 200;
    pub const VERBOSITY_WARNINGS: i64 = 300;
    pub const VERBOSITY_SCRIPTINFOS: i64 = 450;
    pub const VERBOSITY_INFOS: i64 = 500;

    /// Every constant above under its `sim.` name, for `zmqRemoteApi.info`.
    pub const ALL: &[(&str, i64)] = &[
        ("simulation_stopped", SIMULATION_STOPPED),
        ("simulation_paused", SIMULATION_PAUSED),
        ("simulation_advancing", SIMULATION_ADVANCING),
        (
            "simulation_advancing_firstafterstop",
            SIMULATION_ADVANCING_FIRSTAFTERSTOP,
        ),
        ("simulation_advancing_running", SIMULATION_ADVANCING_RUNNING),
        (
            "simulation_advancing_lastbeforepause",
            SIMULATION_ADVANCING_LASTBEFOREPAUSE,
        ),
        (
            "simulation_advancing_firstafterpause",
            SIMULATION_ADVANCING_FIRSTAFTERPAUSE,
        ),
        (
            "simulation_advancing_abouttostop",
            SIMULATION_ADVANCING_ABOUTTOSTOP,
        ),
        (
            "simulation_advancing_lastbeforestop",
            SIMULATION_ADVANCING_LASTBEFORESTOP,
        ),
        ("handle_world", HANDLE_WORLD),
        ("handle_all", HANDLE_ALL),
        ("handle_self", HANDLE_SELF),
        ("handle_parent", HANDLE_PARENT),
        ("handle_scene", HANDLE_SCENE),
        ("handle_app", HANDLE_APP),
        ("jointfloatparam_velocity", JOINTFLOATPARAM_VELOCITY),
        ("primitiveshape_none", PRIMITIVESHAPE_NONE),
        ("primitiveshape_cylinder", PRIMITIVESHAPE_CYLINDER),
        // The name before CoppeliaSim 4.6, still used by course code.
        ("pure_primitive_cylinder", PRIMITIVESHAPE_CYLINDER),
        ("verbosity_errors", VERBOSITY_ERRORS),
        ("verbosity_warnings", VERBOSITY_WARNINGS),
        ("verbosity_scriptinfos", VERBOSITY_SCRIPTINFOS),
    ];
}

/// Runs a ZeroMQ call again while a signal interrupts it. libzmq's send, receive and connect
/// first look at the socket's command mailbox with a `poll` that a signal handler's return
/// interrupts (EINTR, whatever SA_RESTART says), and then did nothing: no message sent or
/// taken. A Ctrl-C landing in that instant used to be a transport error — the call "failed for
/// want of an answer" — and the run's end then left CoppeliaSim running (issue 19).
pub fn retry_interrupted<T>(mut call: impl FnMut() -> zmq::Result<T>) -> zmq::Result<T> {
    loop {
        match call() {
            Err(zmq::Error::EINTR) => continue,
            other => return other,
        }
    }
}

/// The endpoint CoppeliaSim's ZMQ remote API server listens on by default.
pub const DEFAULT_URL: &str = "tcp://127.0.0.1:23000";

/// Checks a ZeroMQ TCP endpoint `tcp://HOST:PORT`; `allow_wildcard_port` accepts `tcp://HOST:*`
/// (bind to any free port).
pub fn check_endpoint(s: &str, allow_wildcard_port: bool) -> Result<String, String> {
    let accepted = if allow_wildcard_port {
        "accepted: tcp://HOST:PORT with PORT 1-65535 or *, e.g. tcp://127.0.0.1:23000"
    } else {
        "accepted: tcp://HOST:PORT with PORT 1-65535, e.g. tcp://127.0.0.1:23000"
    };
    let rest = s
        .strip_prefix("tcp://")
        .ok_or_else(|| format!("`{s}` is not a tcp:// endpoint; {accepted}"))?;
    let (host, port) = rest
        .rsplit_once(':')
        .ok_or_else(|| format!("`{s}` has no port; {accepted}"))?;
    let host_ok = !host.is_empty()
        && host
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || ".-_[]:*".contains(c));
    if !host_ok {
        return Err(format!("`{s}` has no valid host; {accepted}"));
    }
    let port_ok = (allow_wildcard_port && port == "*") || port.parse::<u16>().is_ok_and(|p| p > 0);
    if !port_ok {
        return Err(format!("`{s}` has no valid port; {accepted}"));
    }
    Ok(s.to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked() {
        assert!(check_endpoint("tcp://127.0.0.1:23000", false).is_ok());
        assert!(check_endpoint("tcp://localhost:1", false).is_ok());
        assert!(check_endpoint("tcp://[::1]:23000", false).is_ok());
        assert!(check_endpoint("tcp://127.0.0.1:*", true).is_ok());
        for bad in [
            "127.0.0.1:23000",
            "tcp://127.0.0.1",
            "tcp://:23000",
            "tcp://127.0.0.1:0",
            "tcp://127.0.0.1:70000",
            "tcp://127.0.0.1:*",
            "udp://127.0.0.1:23000",
            "tcp://a b:1",
        ] {
            let e = check_endpoint(bad, false).unwrap_err();
            assert!(e.contains("accepted: tcp://HOST:PORT"), "{bad}: {e}");
        }
    }
}
